#!/usr/bin/env bash
# beta 0.05 on the normalized reward, quick setting, 5 seeds (beside the leave-one-out's base).
cd /work/main
job() {
  local variant=$1 seed=$2; shift 2
  FMEANET=build/cli/fmeanet scripts/quick_seeds.sh /work/runs/loo/$variant fmea-net 600000 "$seed" \
    --set actor_lr=1e-3 "$@"
}
export -f job
for s in 1 2 3 4 5; do echo "beta005 $s --set beta=0.05"; done | xargs -P2 -L1 bash -c 'job $0 "$@"'
echo ALL DONE
