#!/usr/bin/env bash
# Table II in the rooms layout with mismatch doorways (the demo's world), quick preset, today's
# defaults (frontier features, patch encoder, beta 0.05), 3 seeds, 2 jobs.
# FMEANET picks the binary (session 9 ran a fresh clone's build of 8d98748).
bin=${FMEANET:-build/cli/fmeanet}
"$bin" reproduce --table II --preset quick --seeds 3 --jobs 2 --out /work/runs/s9/rooms-ii \
  --set layout=rooms --set 'rooms={"doorway_causes":{"mismatch":"paper-misspecified"}}'
