#!/usr/bin/env bash
# The paper's setting, seed 2: beta 0.2 (default) and beta 0.05, 2M agent-steps each.
cd /work/main
one() {
  local name=$1; shift
  local d=/work/runs/p20/$name
  build/cli/fmeanet train --method fmea-net --seed 2 --steps 2000000 --out $d --set actor_lr=1e-3 \
    --set threads=1 "$@" > $d.log 2>&1
  build/cli/fmeanet eval --checkpoint $d/checkpoint --suite ID --maps 10 --out $d/eval_ID.json >> $d.log 2>&1
  echo "$name done"
}
one beta020_seed2 &
one beta005_seed2 --set beta=0.05 &
wait
