#!/usr/bin/env bash
# Trains one method in the quick setting (10x10, N = 3, medium density, T_max 200, 8 worlds,
# 1 LibTorch thread) for several seeds, two at a time, and evaluates each checkpoint on the ID and
# UM suites (20 maps). Summarize with scripts/summarize_seeds.py OUT/METHOD [OUT2/METHOD].
# Usage: scripts/quick_seeds.sh OUT METHOD STEPS "SEEDS" [--set key=value ...]
#   e.g. scripts/quick_seeds.sh /work/runs/new fmea-net 600000 "1 2 3 4 5"
# FMEANET (default build/cli/fmeanet) picks the binary. Runs go to OUT/METHOD/seedS (keep OUT
# outside the repository); each run's log is OUT/METHOD/seedS.log.
set -euo pipefail
if [[ $# -lt 4 ]]; then
  echo "usage: $0 OUT METHOD STEPS \"SEEDS\" [--set key=value ...]" >&2
  exit 2
fi
out=$1 method=$2 steps=$3 seeds=$4
shift 4
bin=${FMEANET:-build/cli/fmeanet}
one() {
  local seed=$1 dir="$out/$method/seed$1"
  shift
  mkdir -p "$out/$method"
  "$bin" train --method "$method" --seed "$seed" --steps "$steps" --out "$dir" \
    --set width=10 --set height=10 --set num_agents=3 --set t_max=200 --set num_envs=8 \
    --set checkpoint_every=50 --set threads=1 "$@" >"$dir.log" 2>&1
  for suite in ID UM; do
    "$bin" eval --checkpoint "$dir/checkpoint" --suite "$suite" --maps 20 \
      --out "$dir/eval_$suite.json" >>"$dir.log" 2>&1
  done
  echo "seed $seed done ($dir)"
}
running=0
for s in $seeds; do
  one "$s" "$@" &
  running=$((running + 1))
  if [[ $running -ge 2 ]]; then
    wait -n
    running=$((running - 1))
  fi
done
wait
