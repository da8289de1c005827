#!/usr/bin/env bash
# `fmeanet eval --policy`: the reference policies evaluated without a checkpoint, in the world of
# training-config settings (--config / --set), their reports, and the errors of misuse.
# Usage: eval_reference_test.sh BUILD_DIR
set -uo pipefail
bin="$1/cli/fmeanet"
if [[ ! -x "$1/cli/fmeanet-learn" ]]; then
  echo "eval_reference_test.sh: $1/cli/fmeanet-learn is missing (eval needs it)" >&2
  exit 1
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
source "$(dirname "${BASH_SOURCE[0]}")/check.sh"

quick=(--set width=10 --set height=10 --set num_agents=3 --set t_max=200 --maps 4)
check oracle-safe 0 "suite ID \(4 episodes\), method oracle-safe" -- \
  "$bin" eval --policy oracle-safe "${quick[@]}" --out "$work/safe.json"
check oracle-safe-no-violations 0 "violations     0.00 \+- 0.00" -- \
  "$bin" eval --policy oracle-safe "${quick[@]}"
check oracle-safe-report 0 '"method": "oracle-safe"' -- cat "$work/safe.json"
check oracle-safe-report-reference 0 '"policy": "oracle-safe"' -- cat "$work/safe.json"
check oracle-risk 0 "planning tables paper-true \(lambda 50\)" -- \
  "$bin" eval --policy oracle-risk "${quick[@]}" --out "$work/risk.json"
check oracle-risk-report 0 '"tables": "paper-true"' -- cat "$work/risk.json"
check oracle-risk-pm-prior 0 "planning tables paper-misspecified \(lambda 2\)" -- \
  "$bin" eval --policy oracle-risk --suite PM --lambda 2 "${quick[@]}"
check oracle-risk-tables 0 "planning tables paper-misspecified" -- \
  "$bin" eval --policy oracle-risk --tables paper-misspecified "${quick[@]}"
check local-greedy 0 "method local-greedy" -- \
  "$bin" eval --policy local-greedy --suite UM "${quick[@]}" --out "$work/local.json"
check local-greedy-report 0 '"suite": "UM"' -- cat "$work/local.json"
echo '{"width": 10, "height": 10, "num_agents": 2, "t_max": 100}' > "$work/world.json"
check config-file 0 "method oracle-safe" -- \
  "$bin" eval --policy oracle-safe --config "$work/world.json" --maps 2

check unknown-policy 1 "unknown reference policy 'greedy', expected oracle-safe, oracle-risk or local-greedy" -- \
  "$bin" eval --policy greedy "${quick[@]}"
check nothing-to-evaluate 1 "eval needs --checkpoint DIR .* or --policy" -- "$bin" eval --maps 2
check tables-not-for-safe 1 "--tables and --lambda apply to oracle-risk only" -- \
  "$bin" eval --policy oracle-safe --tables paper-true "${quick[@]}"
check negative-lambda 1 "lambda = -1.0+, expected a finite number >= 0" -- \
  "$bin" eval --policy oracle-risk --lambda -1 "${quick[@]}"
check unknown-tables 1 "nosuch" -- \
  "$bin" eval --policy oracle-risk --tables nosuch "${quick[@]}"
check set-without-policy 1 "--set applies to --policy only" -- \
  "$bin" eval --checkpoint "$work" --set width=10
check greedy-flag 1 "--greedy applies to a checkpoint's network" -- \
  "$bin" eval --policy local-greedy --greedy "${quick[@]}"
# `fmeanet frontier`: the planners' frontier of the same world and episodes, and a policy's gap.
# oracle-safe's own point is on the frontier (its first vertex), so its gap is exactly 0.
rooms=(--set width=10 --set height=10 --set num_agents=3 --set t_max=200 --set layout=rooms
       --set 'rooms={"doorway_causes":{"mismatch":"paper-misspecified"}}')
"$bin" eval --policy oracle-safe "${rooms[@]}" --suite PM --maps 3 --out "$work/pm-safe.json" \
    > /dev/null
check frontier 0 "safe +coverage [0-9.]+% at J_risk 0.00; frontier [0-9.]+%, gap 0.00 points" -- \
  "$bin" frontier "${rooms[@]}" --suite PM --maps 3 --learner safe="$work/pm-safe.json" \
    --worths 0,0.05,inf --out "$work/frontier"
check frontier-json 0 '"envelope"' -- cat "$work/frontier/frontier.json"
check frontier-json-learner 0 '"label": "safe"' -- cat "$work/frontier/frontier.json"
check frontier-json-never-declines 0 '"cell_worth": null' -- cat "$work/frontier/frontier.json"
check frontier-png 0 "^PNG$" -- bash -c 'head -c 4 "$0" | tail -c 3' "$work/frontier/frontier.png"
check frontier-other-episodes 1 "options.num_maps is 3, the frontier plays 4" -- \
  "$bin" frontier "${rooms[@]}" --suite PM --maps 4 --learner safe="$work/pm-safe.json" \
    --out "$work/frontier4"
check frontier-no-world 1 "frontier needs the world" -- \
  "$bin" frontier --learner safe="$work/pm-safe.json" --out "$work/frontier5"
check frontier-bad-learner 1 "expected LABEL=CHECKPOINT_DIR or LABEL=REPORT.json" -- \
  "$bin" frontier "${rooms[@]}" --learner "$work/pm-safe.json" --out "$work/frontier6"
check frontier-negative-worth 1 "cell_worth -1, expected a number >= 0" -- \
  "$bin" frontier "${rooms[@]}" --worths 0,-1 --out "$work/frontier7"
mkdir -p "$work/ckpt"
echo '{}' > "$work/ckpt/config.json"
check frontier-out-inside-checkpoint 1 "lies inside --learner c '.*/ckpt'; refusing to write into an input folder" -- \
  "$bin" frontier "${rooms[@]}" --learner c="$work/ckpt" --out "$work/ckpt/f"
echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
