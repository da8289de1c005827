#!/usr/bin/env bash
# The paper's setting (20x20, N = 5, T_max 2500), 2M agent-steps, beta 0.05, with the frontier
# features, seeds 1 and 2 side by side (compare with session 8's p20.sh / p20b.sh without them).
cd /work/main
one() {
  local name=$1 seed=$2; shift 2
  local d=/work/runs/s9/p20/$name
  mkdir -p /work/runs/s9/p20
  build/cli/fmeanet train --method fmea-net --seed "$seed" --steps 2000000 --out $d \
    --set actor_lr=1e-3 --set threads=1 "$@" > $d.log 2>&1
  build/cli/fmeanet eval --checkpoint $d/checkpoint --suite ID --maps 10 --out $d/eval_ID.json >> $d.log 2>&1
  echo "$name done"
}
one frontier_beta005_seed1 1 --set beta=0.05 --set frontier_features=true &
one frontier_beta005_seed2 2 --set beta=0.05 --set frontier_features=true &
wait
