#!/usr/bin/env bash
# Session 12: the paired differences quoted in docs/RESULTS.md, from the run folders of
# session11/regions.sh (REGIONS) and regions_cheapest.sh (CHEAPEST).
set -euo pipefail
here=$(dirname "$0")
R=${REGIONS:-/work/runs/s11/regions}/runs/10x10-n3-medium
C=${CHEAPEST:-/work/runs/s12/regions-cheapest}/runs/10x10-n3-medium
ops="link-flip severity row-perm col-perm joint"
pm_corrupt() { echo "$1/corrupt-$2/fmea-net/seed{s}/eval-PM-corrupt-$2.json"; }  # RUNS OPERATOR
# Table VI (regions): FMEA-Net trained with each corrupted prior (PM) minus trained with the truth (ID)
args=()
for r in $ops; do args+=("$r" "$(pm_corrupt "$R" "$r")" "$R/true/fmea-net/seed{s}/eval-ID.json"); done
python3 "$here/paired_diff.py" "${args[@]}" \
  paper-misspecified "$R/mis/fmea-net/seed{s}/eval-PM-mis.json" "$R/true/fmea-net/seed{s}/eval-ID.json"
# Table II (regions): each table-shaped method with cheapest-cause shaping at beta 0.2 minus the
# same method at the default (plain shaping, beta 0.05)
python3 "$here/paired_diff.py" \
  static-fmea "$C/mis/static-fmea/seed{s}/eval-UM-split1.json" "$R/mis/static-fmea/seed{s}/eval-UM-split1.json" \
  fmea-net "$C/mis/fmea-net/seed{s}/eval-UM-split1.json" "$R/mis/fmea-net/seed{s}/eval-UM-split1.json"
# Table VI (rooms, mismatch doorways) with cheapest-cause shaping at beta 0.2 (rooms_cheapest_vi.sh):
# each corrupted prior minus the truth-trained runs of the same shaping (session11/rooms_cheapest.sh's
# ID evaluations), then minus the same operator under the default shaping (session 10's Table VI)
V=${CHEAPEST_VI:-/work/runs/s12/rooms-cheapest-vi}/runs/10x10-n3-medium-rooms
T=${ROOMS_CHEAPEST:-/work/runs/s11/rooms-cheapest}/runs/10x10-n3-medium-rooms
P=${ROOMS:-/work/runs/s9/rooms-ii}/runs/10x10-n3-medium-rooms
if [ -d "$V" ]; then
  args=()
  for r in $ops; do args+=("$r-vs-truth" "$(pm_corrupt "$V" "$r")" "$T/true/fmea-net/seed{s}/eval-ID.json"); done
  args+=(paper-misspecified-vs-truth "$T/mis/fmea-net/seed{s}/eval-PM-mis.json" "$T/true/fmea-net/seed{s}/eval-ID.json")
  for r in $ops; do args+=("$r-vs-plain" "$(pm_corrupt "$V" "$r")" "$(pm_corrupt "$P" "$r")"); done
  python3 "$here/paired_diff.py" "${args[@]}"
fi
