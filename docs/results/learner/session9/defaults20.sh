#!/usr/bin/env bash
# The paper's setting (20x20, N = 5, T_max 2500), 2M agent-steps, session 9's defaults (frontier
# features, patch state encoder, beta 0.05, actor_lr 1e-3: nothing set but the thread count),
# seeds 1 and 2 side by side, each evaluated on the ID suite (10 maps).
cd /work/main
bin=${FMEANET:-build/cli/fmeanet}
one() {
  local seed=$1 d=/work/runs/s9/p20/defaults_seed$1
  mkdir -p /work/runs/s9/p20
  "$bin" train --method fmea-net --seed "$seed" --steps 2000000 --out $d --set threads=1 > $d.log 2>&1
  "$bin" eval --checkpoint $d/checkpoint --suite ID --maps 10 --out $d/eval_ID.json >> $d.log 2>&1
  echo "seed $seed done"
}
one 1 &
one 2 &
wait
