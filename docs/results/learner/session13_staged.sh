#!/usr/bin/env bash
# Session 13 (issue 27, part 2): one setting of the quick rooms world with mismatch doorways,
# trained in stages (600k, 1.5M, 3M agent-steps: each stage resumes the last, which gives the
# same run as training 3M at once, since nothing in the trainer depends on the total), every
# checkpoint evaluated on the PM suite (20 training maps x 2 episodes) and placed against the
# planners' frontier after each stage (fmeanet frontier: OUT/frontier-<steps>.txt/.json/.png).
# Usage: session13_staged.sh NAME "METHODS" "SEEDS" [--set k=v ...]
# Runs in $RUNS/NAME (default /work/runs/s13), two at a time, one LibTorch thread each.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
fmeanet=${FMEANET:-$here/../../../build/cli/fmeanet}
config=$here/../frontier/quick_rooms_mismatch.json
name=$1 methods=$2 seeds=$3
shift 3
out=${RUNS:-/work/runs/s13}/$name
mkdir -p "$out"
for steps in ${STAGES:-600000 1500000 3000000}; do
  for m in $methods; do
    for s in $seeds; do
      run=$out/$m-seed$s
      if [ -f "$run/stage-$steps" ]; then continue; fi
      if [ -f "$run/checkpoint/config.json" ]; then
        cmd=("$fmeanet" train --resume "$run/checkpoint" --steps "$steps")
      else
        cmd=("$fmeanet" train --method "$m" --config "$config" --set num_envs=8 --set threads=1
             --set checkpoint_every=10 "$@" --seed "$s" --steps "$steps" --out "$run")
      fi
      ( "${cmd[@]}" >> "$run.log" 2>&1 && touch "$run/stage-$steps" ) &
      if [ "$(jobs -rp | wc -l)" -ge 2 ]; then wait -n; fi
    done
  done
  wait
  learners=()
  for m in $methods; do for s in $seeds; do
    learners+=(--learner "$m-$s=$out/$m-seed$s/checkpoint")
  done; done
  "$fmeanet" frontier --config "$config" "$@" --suite PM --maps 20 --episodes-per-map 2 \
      "${learners[@]}" --out "$out/frontier-$steps" > "$out/frontier-$steps.txt"
  echo "== $name at $steps agent-steps"
  grep -A100 "coverage gap" "$out/frontier-$steps.txt"
done
