#!/usr/bin/env bash
# Session 13 (issue 27, part 2): one training setting of the quick rooms world with mismatch
# doorways, for the given methods and seeds, each run evaluated on the PM suite (the 20 training
# maps x 2 episodes) and placed against the planners' frontier (fmeanet frontier).
# Usage: session13_pilot.sh NAME STEPS "METHODS" "SEEDS" [--set k=v ...]
# Runs go to $RUNS/NAME (default /work/runs/s13), two at a time, one LibTorch thread each.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
fmeanet=${FMEANET:-$here/../../../build/cli/fmeanet}
config=$here/../frontier/quick_rooms_mismatch.json
name=$1 steps=$2 methods=$3 seeds=$4
shift 4
out=${RUNS:-/work/runs/s13}/$name
mkdir -p "$out"
jobs=()
for m in $methods; do
  for s in $seeds; do
    run=$out/$m-seed$s
    if [ -f "$run/checkpoint/config.json" ] && [ -f "$run/done" ]; then continue; fi
    ( "$fmeanet" train --method "$m" --config "$config" --set num_envs=8 --set threads=1 \
        --set checkpoint_every=10 "$@" --seed "$s" --steps "$steps" --out "$run" \
        > "$run.log" 2>&1 && touch "$run/done" ) &
    jobs+=($!)
    if [ "$(jobs -rp | wc -l)" -ge 2 ]; then wait -n; fi
  done
done
wait
learners=()
for m in $methods; do for s in $seeds; do learners+=(--learner "$m-$s=$out/$m-seed$s/checkpoint"); done; done
"$fmeanet" frontier --config "$config" "$@" --suite PM --maps 20 --episodes-per-map 2 \
    "${learners[@]}" --out "$out/frontier" > "$out/frontier.txt"
grep -A100 "coverage gap" "$out/frontier.txt"
