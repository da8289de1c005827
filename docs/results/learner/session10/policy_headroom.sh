#!/usr/bin/env bash
# Session 10: do the tables a trained policy is given change what it does? `fmeanet
# policy-headroom` plays each checkpoint of the rooms tables (rooms.sh) on the 20 training maps
# x 5 episodes twice, once with paper-true and once with paper-misspecified as its fixed tables,
# both scored under the truth; the planner's headroom on the same episodes beside it.
# Summary: policy_headroom.py OUT.
set -euo pipefail
bin=${FMEANET:-build/cli/fmeanet}
runs=${RUNS:-/work/runs/s9/rooms-ii/runs/10x10-n3-medium-rooms}
out=${OUT:-/work/runs/s10/policy-headroom}
mkdir -p "$out"
"$bin" headroom --prior paper-misspecified --layout rooms --doorway-causes mismatch --width 10 \
  --height 10 --agents 3 --t-max 200 --maps 20 --episodes-per-map 5 --quiet \
  --out "$out/planner.json"
for prior in true mis; do
  for method in static-fmea fmea-net; do
    for seed in 1 2 3 4 5; do
      f="$out/$prior-$method-seed$seed.json"
      [ -s "$f" ] && continue
      "$bin" policy-headroom --checkpoint "$runs/$prior/$method/seed$seed/checkpoint" \
        --prior paper-misspecified --suite PM --maps 20 --episodes-per-map 5 --quiet --out "$f"
    done
  done
done
# control: a network that reads no tables
"$bin" policy-headroom --checkpoint "$runs/any-prior/task-only/seed1/checkpoint" \
  --prior paper-misspecified --suite PM --maps 20 --episodes-per-map 5 --quiet \
  --out "$out/any-task-only-seed1.json"
