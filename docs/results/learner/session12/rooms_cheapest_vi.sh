#!/usr/bin/env bash
# Session 12: Table VI in the rooms world with mismatch doorways (as session10/rooms.sh's third
# step) with FMEA-Net shaped relative to the cheapest cause at beta 0.2, as session 11's Tables II
# and III (session11/rooms_cheapest.sh): does a corrupted prior cost more when the tables decide
# where the policy crosses? 25 runs (5 corruption operators x 5 seeds), quick preset.
set -euo pipefail
bin=${FMEANET:-build/cli/fmeanet}
out=${OUT:-/work/runs/s12/rooms-cheapest-vi}
"$bin" reproduce --preset quick --seeds 5 --jobs 2 --out "$out" --set layout=rooms \
  --set 'rooms={"doorway_causes":{"mismatch":"paper-misspecified"}}' \
  --set fmea-net:shaping_reference=cheapest-cause --set fmea-net:beta=0.2 --table VI
