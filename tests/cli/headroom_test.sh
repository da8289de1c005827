#!/usr/bin/env bash
# `fmeanet headroom` (no LibTorch): its report on today's layout and on rooms, the JSON it writes,
# the rooms layout through `fmeanet render`, and the errors of misuse.
# Usage: headroom_test.sh BUILD_DIR
set -uo pipefail
bin="$1/cli/fmeanet"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
source "$(dirname "${BASH_SOURCE[0]}")/check.sh"

quick=(--width 10 --height 10 --agents 3 --t-max 200 --maps 4)
check regions 0 "layout regions \(density medium\)" -- "$bin" headroom --prior paper-misspecified "${quick[@]}"
check regions-no-crossing 0 "safe cells only a hazard crossing reaches: 0.0%" -- \
  "$bin" headroom --prior paper-misspecified "${quick[@]}"
check rooms-random 0 "doorway causes random" -- \
  "$bin" headroom --prior paper-misspecified --layout rooms "${quick[@]}" --out "$work/random.json"
check rooms-json 0 '"headroom":' -- cat "$work/random.json"
check rooms-json-plans 0 '"tables": "paper-misspecified"' -- cat "$work/random.json"
check rooms-mismatch 0 "doorway cause pairs: 5, of which the prior ranks 5 the wrong way" -- \
  "$bin" headroom --prior paper-misspecified --layout rooms --doorway-causes mismatch "${quick[@]}"
check mismatch-by-step 0 "doorway cause pairs: 9, of which the prior ranks 9 the wrong way" -- \
  "$bin" headroom --prior paper-misspecified --layout rooms --doorway-causes mismatch --crossing-cost step "${quick[@]}"
check bad-crossing-cost 1 "--crossing-cost: unknown crossing cost 'often', expected step or dwell" -- \
  "$bin" headroom --prior paper-misspecified --crossing-cost often "${quick[@]}"
check rooms-headroom-line 0 "headroom = \(J_prior - J_truth\) / J_prior = -?[0-9.]+%" -- \
  "$bin" headroom --prior paper-misspecified --layout rooms "${quick[@]}"
echo '{"layout": "rooms", "width": 10, "height": 10, "num_agents": 3, "t_max": 200,
 "rooms": {"columns": 2, "rows": 1, "doorway_causes": {"mismatch": "paper-misspecified"}}}' > "$work/rooms.json"
check config-file 0 "2 x 1 rooms, band 3, 2 doorways per segment, doorway causes from 5 pairs" -- \
  "$bin" headroom --prior paper-misspecified --config "$work/rooms.json" --maps 2
check render-rooms 0 "rooms layout" -- "$bin" render --layout rooms --map-seed 5 --out "$work/rooms.png"
check render-rooms-png 0 "" -- test -s "$work/rooms.png"

check prior-required 106 "--prior is required" -- "$bin" headroom "${quick[@]}"
check unknown-prior 1 "nosuch" -- "$bin" headroom --prior nosuch "${quick[@]}"
check bad-layout 1 "--layout: unknown layout 'maze', expected regions or rooms" -- \
  "$bin" headroom --prior paper-misspecified --layout maze "${quick[@]}"
check doorways-without-rooms 1 "--doorway-causes applies to the rooms layout" -- \
  "$bin" headroom --prior paper-misspecified --doorway-causes mismatch "${quick[@]}"
check bad-doorways 1 "--doorway-causes: 'some', expected random or mismatch" -- \
  "$bin" headroom --prior paper-misspecified --layout rooms --doorway-causes some "${quick[@]}"
check no-mismatch 1 "ranks no two causes the wrong way" -- \
  "$bin" headroom --prior paper-true --layout rooms --doorway-causes mismatch "${quick[@]}"
check negative-lambda 1 "lambda = -1, expected a finite number >= 0" -- \
  "$bin" headroom --prior paper-misspecified --lambda -1 "${quick[@]}"
check zero-maps 105 "--maps" -- "$bin" headroom --prior paper-misspecified --maps 0
echo '{"layout": "rooms", "width": 10, "height": 10, "num_agents": 3, "rooms": {"columns": 3}}' > "$work/small.json"
check too-small 1 "rooms: a width of 10 cells with 3 room\(s\) and bands of 3 leaves rooms narrower than 3" -- \
  "$bin" headroom --prior paper-misspecified --config "$work/small.json" --maps 1
echo '{"layout": "rooms", "rooms": {"band": 1}}' > "$work/bad.json"
check bad-config 1 "bad.json: rooms.band = 1, expected 2" -- \
  "$bin" headroom --prior paper-misspecified --config "$work/bad.json"
check out-is-input 1 "is the same file as --config" -- "$bin" headroom --prior "$work/rooms.json" --config "$work/rooms.json" --out "$work/rooms.json"
echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
