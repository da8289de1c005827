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
echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
