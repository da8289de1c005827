#!/usr/bin/env bash
# The paper's setting (20x20, N = 5, T_max 2500), 2M agent-steps, seed 1: the shaping's strength.
cd /work/main
one() {
  local name=$1; shift
  local d=/work/runs/p20/$name
  build/cli/fmeanet train --method fmea-net --seed 1 --steps 2000000 --out $d --set actor_lr=1e-3 \
    --set threads=1 "$@" > $d.log 2>&1
  build/cli/fmeanet eval --checkpoint $d/checkpoint --suite ID --maps 10 --out $d/eval_ID.json >> $d.log 2>&1
  echo "$name done"
}
one raw_reward --set normalize_reward=false &
one beta005 --set beta=0.05 &
wait
