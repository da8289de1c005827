#!/usr/bin/env bash
# Session 12: the planner's headroom (paper-true vs paper-misspecified, 20 training maps x 10
# episodes, dwell prices) in the rooms layout with every doorway segment given ONE explicit pair
# of causes, for each of the 5 pairs the prior ranks the wrong way by dwell price, and the best
# pair in other shapes: how close any rooms world with the paper's effects comes to the issue's
# ">= 30% in a mismatch setting". Output: one text report per setting in OUT.
set -euo pipefail
bin=${FMEANET:-build/cli/fmeanet}
out=${OUT:-docs/results/headroom/s12_pairs}
mkdir -p "$out"
quick='"width": 10, "height": 10, "num_agents": 3, "t_max": 200'
run() {  # NAME ENV_JSON_FIELDS
  local cfg="$out/$1.json"
  echo "{\"layout\": \"rooms\", $2}" > "$cfg"
  "$bin" headroom --prior paper-misspecified --truth paper-true --config "$cfg" --maps 20 \
    --episodes-per-map 10 > "$out/$1.txt"
  echo "$1: $(grep -o 'headroom = .*' "$out/$1.txt")"
}
for pair in slippery_terrain,obstacle_dense_corridor loose_gravel,comm_interference \
            low_visibility,comm_interference low_visibility,low_battery comm_interference,low_battery; do
  a=${pair%,*} b=${pair#*,}
  run "quick_${a}_${b}" "$quick, \"rooms\": {\"doorway_causes\": [[\"$a\", \"$b\"]]}"
done
four='[["slippery_terrain", "obstacle_dense_corridor"], ["loose_gravel", "comm_interference"], ["low_visibility", "comm_interference"], ["comm_interference", "low_battery"]]'
run quick_four_pairs "$quick, \"rooms\": {\"doorway_causes\": $four}"
so='[["slippery_terrain", "obstacle_dense_corridor"]]'
run quick_slippery_obstacle_band2 "$quick, \"rooms\": {\"band\": 2, \"doorway_causes\": $so}"
run quick15_slippery_obstacle_3x3 '"width": 15, "height": 15, "num_agents": 3, "t_max": 400, "rooms": {"columns": 3, "rows": 3, "doorway_causes": '"$so"'}'
run paper_slippery_obstacle "\"rooms\": {\"doorway_causes\": $so}"
run paper_slippery_obstacle_3x3 "\"rooms\": {\"columns\": 3, \"rows\": 3, \"doorway_causes\": $so}"
