#!/usr/bin/env bash
# Session 11: Tables II and III (and VII, VIII) in the rooms world with mismatch doorways, as
# session 10's (rooms.sh) but with Static-FMEA and FMEA-Net shaped relative to the cheapest cause
# at beta 0.2 (shaping_reference=cheapest-cause); the baselines (task-only, scalar penalty,
# MACPO) have no table shaping and are session 10's runs. 5 seeds, quick preset.
# Session 11 filled the folder first with copies of session 10's baseline runs and of pilot.sh's
# runs (the same configs; reproduce checks every field of each copy against its plan and
# refuses a run trained otherwise), so this step only evaluated. Run from an empty folder it
# trains all 35 runs (the runs are deterministic per seed).
set -euo pipefail
bin=${FMEANET:-build/cli/fmeanet}
out=${OUT:-/work/runs/s11/rooms-cheapest}
rooms=${ROOMS:-/work/runs/s9/rooms-ii/runs/10x10-n3-medium-rooms}
pilot=${PILOT:-/work/runs/s11/pilot}
if [ "${COPY:-1}" = 1 ] && [ ! -d "$out/runs" ]; then
  dst="$out/runs/10x10-n3-medium-rooms"
  mkdir -p "$dst/mis" "$dst/true"
  cp -r "$rooms/any-prior" "$dst/"
  for m in static-fmea fmea-net; do
    cp -r "$pilot/beta0.2/$m" "$dst/mis/$m"
    cp -r "$pilot/beta0.2-true/$m" "$dst/true/$m"
  done
fi
R=(--set layout=rooms --set 'rooms={"doorway_causes":{"mismatch":"paper-misspecified"}}')
for m in static-fmea fmea-net; do
  R+=(--set "$m:shaping_reference=cheapest-cause" --set "$m:beta=0.2")
done
"$bin" reproduce --preset quick --seeds 5 --jobs 2 --out "$out" "${R[@]}" \
  --table II --table III --table VII --table VIII
