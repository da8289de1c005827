#!/usr/bin/env bash
# Quick setting (10x10, N = 3, T_max 200, 600k agent-steps, actor_lr 1e-3, beta 0.05), 5 seeds
# per variant, ID and UM suites (20 maps) through scripts/quick_seeds.sh. Compare with session
# 8's beta005 (same setting, no frontier features, strided state encoder).
# Usage: quick.sh VARIANT [--set key=value ...]
cd /work/main
variant=$1; shift
FMEANET=${FMEANET:-build/cli/fmeanet} scripts/quick_seeds.sh /work/runs/s9/quick/$variant fmea-net \
  600000 "1 2 3 4 5" --set actor_lr=1e-3 --set beta=0.05 "$@"
echo "$variant ALL DONE"
