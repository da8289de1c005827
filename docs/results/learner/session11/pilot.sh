#!/usr/bin/env bash
# Session 11 pilot: shaping relative to the cheapest cause (shaping_reference=cheapest-cause) in
# the rooms world with mismatch doorways, trained with paper-misspecified, quick preset, as the
# rooms tables' PM runs (session 10, rooms.sh) but for the shaping. Each run: the request.json of
# the same method and seed in the rooms folder with SETS on top; then that run's PM and UM
# evaluations as reproduce makes them, and fmeanet policy-headroom as session 10 measured it
# (20 training maps x 5 episodes, truth vs paper-misspecified as the network's fixed tables).
# Usage: TAG=beta0.2 SETS="--set shaping_reference=cheapest-cause --set beta=0.2" pilot.sh SEED...
# (TAG=beta0.2-true ROOMS=.../true: the runs trained with paper-true). pilot.sh s10-true: the PM
# and UM split 1 evaluations of session 10's runs trained with paper-true, which its tables did
# not need, written under OUT/../s10-true-evals for pilot.py.
set -euo pipefail
bin=${FMEANET:-build/cli/fmeanet}
if [ "${1:-}" = s10-true ]; then
  true_runs=${ROOMS:-/work/runs/s9/rooms-ii/runs/10x10-n3-medium-rooms/true}
  for method in static-fmea fmea-net; do
    for seed in 1 2 3 4 5; do
      d="${OUT:-/work/runs/s11/pilot}/../s10-true-evals/true/$method/seed$seed"
      mkdir -p "$d"
      "$bin" eval --checkpoint "$true_runs/$method/seed$seed/checkpoint" --suite PM --maps 5 \
        --episodes-per-map 2 --split 0 --seed 2024 --prior paper-misspecified --deployment \
        trained --deployment-rounds 1 --out "$d/eval-PM-mis.json" > "$d/eval-PM-mis.log" 2>&1
      "$bin" eval --checkpoint "$true_runs/$method/seed$seed/checkpoint" --suite UM --maps 5 \
        --episodes-per-map 2 --split 1 --seed 2024 --out "$d/eval-UM-split1.json" \
        > "$d/eval-UM-split1.log" 2>&1
    done
  done
  exit 0
fi
rooms=${ROOMS:-/work/runs/s9/rooms-ii/runs/10x10-n3-medium-rooms/mis}
out=${OUT:-/work/runs/s11/pilot}/${TAG:?}
read -r -a sets <<< "${SETS:?}"
job() {
  local method=$1 seed=$2 dir="$out/$1/seed$2"
  mkdir -p "$dir"
  [ -s "$dir/checkpoint/config.json" ] ||
    "$bin" train --config "$rooms/$method/seed$seed/request.json" "${sets[@]}" \
      --set threads=1 --out "$dir" > "$dir/train.out" 2>&1
  "$bin" eval --checkpoint "$dir/checkpoint" --suite PM --maps 5 --episodes-per-map 2 --split 0 \
    --seed 2024 --prior paper-misspecified --deployment trained --deployment-rounds 1 \
    --out "$dir/eval-PM-mis.json" > "$dir/eval-PM-mis.log" 2>&1
  "$bin" eval --checkpoint "$dir/checkpoint" --suite UM --maps 5 --episodes-per-map 2 --split 1 \
    --seed 2024 --out "$dir/eval-UM-split1.json" > "$dir/eval-UM-split1.log" 2>&1
  "$bin" policy-headroom --checkpoint "$dir/checkpoint" --prior paper-misspecified --suite PM \
    --maps 20 --episodes-per-map 5 --quiet --out "$dir/policy-headroom.json"
}
export -f job
export bin out rooms
export sets_text="${sets[*]}"
for seed in "$@"; do for method in static-fmea fmea-net; do echo "$method $seed"; done; done |
  xargs -P 2 -L 1 bash -c 'read -r -a sets <<< "$sets_text"; job "$0" "$1"'
