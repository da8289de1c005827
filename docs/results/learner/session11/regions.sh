#!/usr/bin/env bash
# Session 11: the regions tables (the default layout: hazard regions, every safe cell reachable
# through safe cells), quick preset (600k agent-steps per run), today's defaults (frontier
# features, patch encoder, beta 0.05), 5 seeds, 2 jobs: the second column set of issue 13's
# part 4, beside the rooms tables of session 10 (docs/results/learner/session10/rooms.sh).
# Each step reuses the runs of the steps before. FMEANET picks the binary (session 11 ran a copy
# of the build of a918db3).
set -euo pipefail
bin=${FMEANET:-build/cli/fmeanet}
out=${OUT:-/work/runs/s11/regions}
step() { "$bin" reproduce --preset quick --seeds 5 --jobs 2 --out "$out" "$@"; }
step --table II --table III --table VII --table VIII
step --table IX
step --table VI
