#!/bin/sh
# Data-parallel throughput on this machine: the default setting (20x20, N = 5, fmea-net,
# 16 worlds x 128 steps, 5 epochs of minibatch 1024) in 1 process and in 2 processes x 8 worlds
# (the same global batch), one LibTorch thread per process. Prints the medians over the
# iterations after the first of charts/agent_steps_per_second (all processes) and time/comm, and
# the scaling efficiency rate(2) / (2 rate(1)).
#
#   bench/data_parallel.sh [BUILD_DIR] [ITERATIONS]      (defaults: build, 6)
set -eu
build=${1:-build}
iterations=${2:-6}
learn="$build/cli/fmeanet-learn"
out=$(mktemp -d)
steps=$((iterations * 16 * 128 * 5))
common="--method fmea-net --steps $steps --set threads=1 --set checkpoint_every=0"

median() {  # column name, csv file: median over rows 2.. (the first iteration warms up)
  awk -F, -v name="$1" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == name) c = i; next }
                       NR > 2 { print $c }' "$2" | sort -g |
    awk '{ v[NR] = $1 } END { if (NR % 2) print v[(NR + 1) / 2]; else print (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"
"$learn" train $common --set num_envs=16 --out "$out/one" 2>/dev/null >/dev/null
port=$(( 20000 + $$ % 20000 ))
for r in 0 1; do
  RANK=$r WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$port \
    "$learn" train $common --set num_envs=8 --out "$out/two" 2>/dev/null >/dev/null &
done
wait
one=$(median charts/agent_steps_per_second "$out/one/train.csv")
two=$(median charts/agent_steps_per_second "$out/two/train.csv")
comm=$(median time/comm "$out/two/train.csv")
update=$(median time/update "$out/two/train.csv")
echo "1 process  x 16 worlds: $one agent-steps/s (median of $((iterations - 1)) iterations)"
echo "2 processes x 8 worlds: $two agent-steps/s; time/comm $comm s per iteration (time/update $update s)"
awk -v a="$one" -v b="$two" 'BEGIN { printf "speed-up %.2f, scaling efficiency %.0f%%\n", b / a, 50 * b / a }'
rm -rf "$out"
