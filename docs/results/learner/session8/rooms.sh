#!/usr/bin/env bash
# The demo's world (quick setting, rooms with mismatch doorways), fmea-net seed 1, 600k agent-steps:
# does a weaker shaping let the learner cross the hazard bands?
cd /work/main
one() {
  local name=$1; shift
  local d=/work/runs/rooms/$name
  build/cli/fmeanet train --method fmea-net --seed 1 --steps 600000 --out $d \
    --set width=10 --set height=10 --set num_agents=3 --set t_max=200 --set num_envs=8 \
    --set checkpoint_every=50 --set threads=1 --set actor_lr=1e-3 --set layout=rooms \
    --set 'rooms={"doorway_causes":{"mismatch":"paper-misspecified"}}' "$@" > $d.log 2>&1
  for s in ID PM; do
    build/cli/fmeanet eval --checkpoint $d/checkpoint --suite $s --maps 10 --out $d/eval_$s.json >> $d.log 2>&1
  done
  echo "$name done"
}
one beta005 --set beta=0.05 &
one raw_reward --set normalize_reward=false &
wait
