#!/usr/bin/env bash
# Issue 30, classes 2 and 7, through both front ends: every command refuses an output that is one
# of its inputs (through another spelling too), lies inside an input folder (a checkpoint), holds
# an input inside an output folder, or is another output; the inputs are left byte for byte as
# they were. And a message that quotes an input's control bytes shows them escaped.
# Usage: outputs_over_inputs_test.sh BUILD_DIR
set -uo pipefail
bin="$1/cli/fmeanet"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
source "$(dirname "${BASH_SOURCE[0]}")/check.sh"
cd "$work" || exit 1

same="is the same file as"
inside="lies inside"
# unchanged NAME FILE...: the files still have the checksums taken by `snapshot`.
snapshot() { sha256sum "$@" > "$work/sums"; }
unchanged() { check "$1-inputs-unchanged" 0 "" -- sha256sum --quiet -c "$work/sums"; }

# --- the front end (fmeanet) ---------------------------------------------------------------
"$bin" simulate-events --truth paper-true --n 300 --seed 1 --out log.jsonl >/dev/null
"$bin" graph corrupt paper-true --kind joint --seed 2 --out prior.json >/dev/null
"$bin" worksheet export paper-true --out ws.csv >/dev/null
snapshot log.jsonl prior.json ws.csv

check corrupt-over-input 1 "--out 'prior.json' $same the input graph" -- \
  "$bin" graph corrupt prior.json --kind severity --out prior.json
check simulate-over-truth 1 "--out './prior.json' $same --truth 'prior.json'" -- \
  "$bin" simulate-events --truth prior.json --n 10 --out ./prior.json
check calibrate-out-over-events 1 "--out 'log.jsonl' $same --events" -- \
  "$bin" calibrate --prior prior.json --events log.jsonl --out log.jsonl
check calibrate-report-over-prior 1 "--report '$work/prior.json' $same --prior" -- \
  "$bin" calibrate --prior prior.json --events log.jsonl --out cal.json --report "$work/prior.json"
check calibrate-worksheet-over-out 1 "--worksheet 'cal.json' $same --out 'cal.json'; each output needs its own file" -- \
  "$bin" calibrate --prior prior.json --events log.jsonl --out cal.json --worksheet cal.json
ln -s log.jsonl link.jsonl
check calibrate-out-through-a-link 1 "--out 'link.jsonl' $same --events 'log.jsonl'" -- \
  "$bin" calibrate --prior prior.json --events log.jsonl --out link.jsonl
check worksheet-import-over-input 1 "--out 'ws.csv' $same worksheet" -- \
  "$bin" worksheet import ws.csv --out ws.csv
check worksheet-export-over-input 1 "--out 'prior.json' $same graph" -- \
  "$bin" worksheet export prior.json --out prior.json
check report-over-events 1 "--out 'log.jsonl' $same --events" -- \
  "$bin" report --prior prior.json --calibrated prior.json --events log.jsonl --out log.jsonl
check render-save-map-over-truth 1 "--save-map 'prior.json' $same --truth" -- \
  "$bin" render --truth prior.json --save-map prior.json --quiet
check render-two-outputs 1 "--events 'm.json' $same --save-map 'm.json'" -- \
  "$bin" render --save-map m.json --events m.json --quiet
check headroom-over-prior 1 "--out 'prior.json' $same --prior" -- \
  "$bin" headroom --prior prior.json --maps 1 --episodes-per-map 1 --out prior.json
unchanged front-end
check no-output-left 1 "" -- test -e cal.json -o -e m.json

# --- the learning commands (fmeanet-learn, through the front end) -----------------------------
if [[ -x "$1/cli/fmeanet-learn" ]]; then
  tiny=(--set width=10 --set height=10 --set num_agents=2 --set r_obs=2 --set t_max=60
        --set num_envs=4 --set rollout_steps=16 --set threads=1)
  check train 0 "done: 128 agent-steps" -- "$bin" train --steps 100 --out run "${tiny[@]}"
  printf '{"width": 10, "height": 10, "num_agents": 2, "r_obs": 2, "t_max": 60}\n' > run/my.json
  cp run/checkpoint/config.json world.json
  snapshot run/checkpoint/* run/my.json world.json prior.json
  check train-out-holds-config 1 "--out 'run2/config.json' $same --config 'run2/config.json'" -- \
    bash -c "mkdir -p run2 && cp run/my.json run2/config.json && '$bin' train --config run2/config.json --steps 100 --out run2"
  check train-prior-inside-out 1 "prior_graph '.*run3/checkpoint/p.json' $inside --out '.*run3/checkpoint'" -- \
    bash -c "mkdir -p run3/checkpoint && cp prior.json run3/checkpoint/p.json && '$bin' train --config run/my.json --set prior_graph=\$PWD/run3/checkpoint/p.json --steps 100 --out run3"
  check eval-over-model 1 "--out 'run/checkpoint/model.pt' $inside --checkpoint 'run/checkpoint'" -- \
    "$bin" eval --checkpoint run/checkpoint --maps 1 --out run/checkpoint/model.pt
  check eval-over-config 1 "--out 'run/my.json' $same --config 'run/my.json'" -- \
    "$bin" eval --policy oracle-safe --config run/my.json --maps 1 --out run/my.json
  check eval-over-tables 1 "--out 'prior.json' $same --tables 'prior.json'" -- \
    "$bin" eval --policy oracle-risk --config run/my.json --tables prior.json --maps 1 --out prior.json
  check policy-headroom-inside-checkpoint 1 "$inside --checkpoint 'run/checkpoint'" -- \
    "$bin" policy-headroom --checkpoint run/checkpoint --maps 1 --episodes-per-map 1 --out run/checkpoint/h.json
  check export-over-model 1 "--out 'run/checkpoint/model.pt' $inside --checkpoint 'run/checkpoint'" -- \
    "$bin" export-torchscript --checkpoint run/checkpoint --out run/checkpoint/model.pt
  "$bin" eval --policy oracle-safe --config run/my.json --maps 1 --deployment-rounds 1 --out r.json >/dev/null 2>&1
  cp r.json fig_table_error.png
  snapshot run/checkpoint/* run/my.json world.json prior.json fig_table_error.png
  check deployment-figure-over-report 1 "--out 'fig_table_error.png' $same report a" -- \
    "$bin" deployment-figure --out fig a=fig_table_error.png
  check frontier-over-learner 1 "--out '.*frontier.json' $same --learner" -- \
    bash -c "mkdir -p fr && cp r.json fr/frontier.json && '$bin' frontier --config run/my.json --maps 1 --episodes-per-map 1 --learner x=fr/frontier.json --out fr"
  unchanged learn
  # reproduce and curves write all of --out (runs, priors, tables): no --set file may lie there,
  # a method's own --set (METHOD:key=value) included. Refused before a lock, a log or a run.
  mkdir -p rp && cp prior.json rp/mine.json && snapshot rp/mine.json
  check reproduce-set-file-inside-out 1 "--set fmea-net:prior_graph 'rp/mine.json' $inside --out 'rp'" -- \
    "$bin" reproduce --preset tiny --seeds 1 --table II --out rp --set fmea-net:prior_graph=rp/mine.json
  check curves-set-file-inside-out 1 "--set map_file '.*rp/mine.json' $inside --out 'rp'" -- \
    "$bin" curves --preset tiny --seeds 1 --out rp --set "map_file=$work/rp/mine.json"
  check reproduce-refused-wrote-nothing 0 "" -- test "$(ls -A rp)" = mine.json
  unchanged reproduce
fi

# --- class 7: control bytes of an input are shown escaped, never sent to the terminal ---------
printf '{"name": "x", "causes": [{"id": "a\\u001b[2J\\u0007"}], "modes": [], "effects": [], "links": []}\n' > esc.json
check escaped-id 1 'a\\x1B\[2J\\x07' -- "$bin" graph validate esc.json
check no-raw-escape 1 "" -- bash -c "'$bin' graph validate esc.json 2>&1 | grep -q \$'\\x1b'"
check escaped-argument 109 'bogus\\x1B\[31m' -- "$bin" graph validate paper-true --bogus$'\x1b[31m'

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
