#!/usr/bin/env bash
# Session 12: Table II in the regions layout (the default: every safe cell reachable through safe
# cells, semantic headroom 0) with Static-FMEA
# and FMEA-Net shaped relative to the cheapest cause at beta 0.2, as session 11 did in rooms
# (session11/rooms_cheapest.sh): what the option costs in a world where no hazard needs entering.
# The baselines (task-only, scalar penalty, MACPO) have no table shaping; the folder starts with
# copies of session 11's regions runs of them (reproduce checks every copied run's config against
# its plan and refuses one trained otherwise), so only the two shaped methods train (10 runs).
set -euo pipefail
bin=${FMEANET:-build/cli/fmeanet}
out=${OUT:-/work/runs/s12/regions-cheapest}
regions=${REGIONS:-/work/runs/s11/regions/runs/10x10-n3-medium}
if [ "${COPY:-1}" = 1 ] && [ ! -d "$out/runs" ]; then
  mkdir -p "$out/runs/10x10-n3-medium"
  cp -r "$regions/any-prior" "$out/runs/10x10-n3-medium/"
fi
S=()
for m in static-fmea fmea-net; do
  S+=(--set "$m:shaping_reference=cheapest-cause" --set "$m:beta=0.2")
done
"$bin" reproduce --preset quick --seeds 5 --jobs 2 --out "$out" "${S[@]}" --table II
