#!/usr/bin/env bash
# Training throughput: BM_TrainIteration of a build of 2901b7a (/work/base) and of this tree,
# alternated, two rounds, on an otherwise idle machine (training runs paused with SIGSTOP).
out=${1:-/work/runs/s9/bench}
mkdir -p "$out"
for round in 1 2; do
  /work/base/build/bench/train_bench --benchmark_filter=BM_TrainIteration \
    --benchmark_out="$out/base_$round.json" --benchmark_out_format=json > "$out/base_$round.txt" 2>&1
  /work/main/build/bench/train_bench --benchmark_filter=BM_TrainIteration \
    --benchmark_out="$out/now_$round.json" --benchmark_out_format=json > "$out/now_$round.txt" 2>&1
done
