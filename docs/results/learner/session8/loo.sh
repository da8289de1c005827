#!/usr/bin/env bash
# Leave-one-out of issue 12's learner changes, quick setting, 5 seeds, actor_lr 1e-3 throughout.
cd /work/main
job() {
  local variant=$1 seed=$2; shift 2
  FMEANET=build/cli/fmeanet scripts/quick_seeds.sh /work/runs/loo/$variant fmea-net 600000 "$seed" \
    --set actor_lr=1e-3 "$@"
}
export -f job
{
  for s in 1 2 3 4 5; do
    echo "base $s"
    echo "no_view_centre $s --set view_centre=false"
    echo "pooled_critic $s --set centralized_critic=false"
    echo "raw_reward $s --set normalize_reward=false"
    echo "all_off $s --set view_centre=false --set centralized_critic=false --set normalize_reward=false"
  done
} | xargs -P2 -L1 bash -c 'job $0 "$@"'
echo ALL DONE
