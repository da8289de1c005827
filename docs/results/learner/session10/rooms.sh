#!/usr/bin/env bash
# Session 10: the rooms tables (mismatch doorways, the demo's world), quick preset, today's
# defaults (frontier features, patch encoder, beta 0.05), 5 seeds, 2 jobs. Extends session 9's
# folder (Table II, seeds 1-3), whose runs reproduce reuses. Each step reuses the steps before.
# FMEANET picks the binary (session 10 ran a fresh clone's build of 8f54338, whose Table IX still
# set high density in rooms, where density does not apply: its runs are under
# runs/10x10-n3-high-rooms; today's reproduce plans the same runs under 10x10-n3-medium-rooms).
set -euo pipefail
bin=${FMEANET:-build/cli/fmeanet}
out=${OUT:-/work/runs/s9/rooms-ii}
R=(--set layout=rooms --set 'rooms={"doorway_causes":{"mismatch":"paper-misspecified"}}')
step() { "$bin" reproduce --preset quick --seeds 5 --jobs 2 --out "$out" "${R[@]}" "$@"; }
step --table II --table III --table VII --table VIII
step --table IX
step --table VI
