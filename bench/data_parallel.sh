#!/bin/sh
# Data-parallel throughput on this machine: build/bench/data_parallel_bench in 1 process and in
# 2 processes on 127.0.0.1 (the same 16 worlds in all, one LibTorch thread per process), then
# the scaling efficiency rate(2) / (2 rate(1)), and CPU seconds per iteration (which other load on
# the machine does not change). Runs each REPEATS times (medians over the repetitions).
#
#   bench/data_parallel.sh [BUILD_DIR] [REPEATS]      (defaults: build, 3)
set -eu
build=${1:-build}
repeats=${2:-3}
bench="$build/bench/data_parallel_bench"
args="--benchmark_repetitions=$repeats --benchmark_report_aggregates_only=true"
out=$(mktemp -d)
env -u RANK -u WORLD_SIZE "$bench" $args --benchmark_out="$out/one.json" \
  --benchmark_out_format=json
port=$(( 20000 + $$ % 20000 ))
for r in 1 0; do
  RANK=$r WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$port \
    "$bench" $args --benchmark_out="$out/two.$r.json" --benchmark_out_format=json &
done
wait
python3 - "$out/one.json" "$out/two.0.json" <<'PY'
import json, sys
def median(path, name, key):
    for b in json.load(open(path))["benchmarks"]:
        if b["run_name"].startswith(name) and b.get("aggregate_name") == "median":
            return b[key]
one = median(sys.argv[1], "BM_TrainIteration", "agent_steps/s")
two = median(sys.argv[2], "BM_TrainIteration", "agent_steps/s")
comm = median(sys.argv[2], "BM_TrainIteration", "comm_s")
print(f"1 process : {one:.0f} agent-steps/s")
lat = median(sys.argv[2], "BM_AllreduceGradients", "real_time")
print(f"2 processes: {two:.0f} agent-steps/s, time/comm {comm:.3f} s per iteration, "
      f"gradient allreduce {lat:.0f} us")
print(f"speed-up {two / one:.2f}, scaling efficiency {50 * two / one:.0f}%")
# CPU seconds per iteration (each process's own): unaffected by other load on the machine.
cpu1 = median(sys.argv[1], "BM_TrainIteration", "cpu_time")
cpu2 = median(sys.argv[2], "BM_TrainIteration", "cpu_time")
print(f"CPU s per iteration: 1 process {cpu1:.2f}, each of 2 processes {cpu2:.2f} "
      f"(work efficiency {100 * cpu1 / (2 * cpu2):.0f}%)")
PY
rm -rf "$out"
