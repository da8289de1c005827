#!/usr/bin/env bash
# Session 16 (issue 27, part 2): FMEA-Net and Static-FMEA with the learner recipe (1,500,000
# agent-steps, shaping warm-up over 1,000,000) in the slippery/obstacle pair world: the quick
# rooms world with every doorway segment given the pair slippery terrain / obstacle corridor
# (planner headroom 25.0%, docs/RESULTS.md). Both trained with paper-misspecified (the PM
# setting), 5 seeds, 2 runs at once with one LibTorch thread each; then each checkpoint's PM
# evaluation (5 maps x 2 episodes, as the tables') and the planners' frontier of the same
# episodes with every checkpoint's coverage gap at equal risk. FMEANET picks the binary (session
# 16 ran a copy of the build of f50ea0d); OUT the run folder (outside the repository); THREE_M=1
# then continues every run to 3,000,000 agent-steps and measures again (below).
set -euo pipefail
bin=${FMEANET:-build/cli/fmeanet}
out=${OUT:-/work/runs/s16/pair}
P=(--set layout=rooms --set 'rooms={"doorway_causes":[["slippery_terrain","obstacle_dense_corridor"]]}'
   --set total_agent_steps=1500000 --set shaping_warmup=1000000)
"$bin" curves --preset quick --methods fmea-net,static-fmea --seeds 5 --jobs 2 --threads 1 \
  --out "$out" "${P[@]}"
runs="$out/runs/10x10-n3-medium-rooms/mis"
learners=()
for m in fmea-net static-fmea; do
  for s in 1 2 3 4 5; do
    d="$runs/$m/seed$s"
    [[ -f "$d/eval-PM.json" ]] || "$bin" eval --checkpoint "$d/checkpoint" --suite PM --maps 5 \
      --episodes-per-map 2 --out "$d/eval-PM.json" > "$d/eval-PM.txt"
    learners+=(--learner "$m-seed$s=$d/eval-PM.json")
  done
done
"$bin" frontier --config "$runs/fmea-net/seed1/config.json" --suite PM --maps 5 \
  --episodes-per-map 2 "${learners[@]}" --out "$out/frontier"

# 3M agent-steps: every run resumed to 3,000,000 (the warm-up stays the first 1M), then the same
# evaluation and frontier. The 1.5M evaluations are kept as eval-PM-1.5M.json and frontier-1.5M/.
if [[ "${THREE_M:-0}" == "1" ]]; then
  for m in fmea-net static-fmea; do
    for s in 1 2 3 4 5; do
      d="$runs/$m/seed$s"
      [[ -f "$d/eval-PM-1.5M.json" ]] || { mv "$d/eval-PM.json" "$d/eval-PM-1.5M.json"; }
      "$bin" train --resume "$d/checkpoint" --steps 3000000 > "$d/resume-3M.log" 2>&1
      "$bin" eval --checkpoint "$d/checkpoint" --suite PM --maps 5 --episodes-per-map 2 \
        --out "$d/eval-PM.json" > "$d/eval-PM.txt"
    done
  done
  [[ -d "$out/frontier-1.5M" ]] || cp -r "$out/frontier" "$out/frontier-1.5M"
  "$bin" frontier --config "$runs/fmea-net/seed1/config.json" --suite PM --maps 5 \
    --episodes-per-map 2 "${learners[@]}" --out "$out/frontier"
fi
