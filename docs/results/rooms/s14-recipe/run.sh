#!/usr/bin/env bash
# Session 14 (issue 27, part 3): the rooms tables (mismatch doorways, quick preset) with the
# learner recipe of session 13: 1,500,000 agent-steps per run, both shaping weights ramped from 0
# over the first 1,000,000 (shaping_warmup; every method alike: task-only and MACPO have no
# shaping, scalar-penalty's penalty_beta ramps like beta). 5 seeds, 2 jobs on 2 cores.
# Tables II, III (ID/UM/SN/PM), VII and VIII first, then IX, then VI; each step reuses the runs
# of the steps before. FMEANET picks the binary (session 14 ran a copy of the build of 2f391d0,
# so that the build could change under it). OUT the run folder (outside the repository).
set -euo pipefail
bin=${FMEANET:-build/cli/fmeanet}
out=${OUT:-/work/runs/s14/rooms}
R=(--set layout=rooms --set 'rooms={"doorway_causes":{"mismatch":"paper-misspecified"}}'
   --set total_agent_steps=1500000 --set shaping_warmup=1000000)
step() { "$bin" reproduce --preset quick --seeds 5 --jobs 2 --out "$out" "${R[@]}" "$@"; }
step --table II --table III --table VII --table VIII
step --table IX
step --table VI
# The RQ1 pairs against task-only, and Table VI's rows against FMEA-Net with paper-misspecified:
#   docs/results/rooms/s14-recipe/rq1.py   "$out/runs/10x10-n3-medium-rooms"
#   docs/results/rooms/s14-recipe/rq_vi.py "$out/runs/10x10-n3-medium-rooms"
