#!/usr/bin/env bash
# End-to-end checks of the fmeanet command line: exit codes, error messages naming the problem,
# the hand-off of train/eval to fmeanet-learn, and a tiny train -> resume -> eval round.
# Usage: cli_test.sh BUILD_DIR [required|absent]
#   required (the default): fmeanet-learn must be there, and its checks run; absent: the build
#   has no LibTorch layers (FMEA_BUILD_POLICY=OFF), and the training checks are reported skipped.
set -uo pipefail
bin="$1/cli/fmeanet"
learn="${2:-required}"
if [[ "$learn" != required && "$learn" != absent ]]; then
  echo "cli_test.sh: second argument must be 'required' or 'absent', got '$learn'" >&2
  exit 2
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
source "$(dirname "${BASH_SOURCE[0]}")/check.sh"

check validate-preset 0 "ok \(6 causes, 5 modes, 4 effects, 50 links\)" -- "$bin" graph validate paper-true
check show 0 "FMEA worksheet" -- "$bin" graph show paper-misspecified
check dot 0 "digraph" -- "$bin" graph dot paper-true
check query-effect 0 "P\(C \| effect = damage\)" -- "$bin" graph query paper-true --observe effect=damage
check query-belief 0 "risk attribution" -- "$bin" graph query paper-true --belief slippery_terrain=1
check query-unknown 1 "unknown effect 'fire'" -- "$bin" graph query paper-true --observe effect=fire
check corrupt 0 "entries changed" -- "$bin" graph corrupt paper-true --kind joint --seed 4 --out "$work/c.json"
check corrupted-valid 0 "ok" -- "$bin" graph validate "$work/c.json"
check corrupt-kind 1 "expected link-flip, severity, row-perm, col-perm or joint" -- "$bin" graph corrupt paper-true --kind shuffle --out "$work/x.json"
printf '{"name": "x",\n  "causes": [{"id": "a"}],\n  "modes": [{"id": "m"}],\n  "effects": [{"id": "e", "severity": 1}],\n  "links": [{"from": "a", "to": "m", "p": 0.5}, {"from": "m", "to": "e", "p": 1}]}\n' > "$work/bad.json"
check row-sum 1 "cause 'a': outgoing p sum to 0.5" -- "$bin" graph validate "$work/bad.json"
printf '{"name": "x",\n "causes": [,]}' > "$work/broken.json"
check malformed 1 "broken.json:2:13: malformed JSON" -- "$bin" graph validate "$work/broken.json"
# A mistyped flag or command is named with the nearest known one (the tour's `--num` for `--n`).
check flag-typo 109 "--num: did you mean '--n'\?" -- "$bin" simulate-events --truth paper-true --num 100 --out "$work/typo.jsonl"
check command-typo 106 "calibrat: did you mean 'calibrate'\?" -- "$bin" calibrat --prior paper-true
check flag-far-from-all 109 "not expected" -- "$bin" graph validate paper-true --zzzzzzzz
check flag-far-no-guess 0 "" -- bash -c "! '$bin' graph validate paper-true --zzzzzzzz 2>&1 | grep -q 'did you mean'"
check missing 1 "no such file, and not a preset \(presets: " -- "$bin" graph validate "$work/none.json"
check preset-typo 1 "paper-tru: no such file, and not a preset \(did you mean 'paper-true'\? presets: " -- "$bin" graph validate paper-tru
check no-command 106 "" -- "$bin"
# A planner's rollout step by step (no LibTorch): GIF and HTML, one frame per step and the reset.
check render-animation-gif 0 "wrote $work/walk.gif \(21 frames\)" -- "$bin" render --width 8 \
  --height 8 --agents 2 --policy oracle-risk --steps 20 --animation "$work/walk.gif"
check render-animation-gif-bytes 0 "GIF89a" -- head -c 6 "$work/walk.gif"
check render-animation-html 0 "wrote $work/walk.html \(21 frames\)" -- "$bin" render --width 8 \
  --height 8 --agents 2 --policy oracle-risk --steps 20 --animation "$work/walk.html" --fps 8
check render-animation-html-fps 0 "const fps = 8;" -- cat "$work/walk.html"
check render-animation-ext 1 "has extension '.png', expected .gif or .html" -- "$bin" render \
  --animation "$work/walk.png" --quiet
check render-animation-fps 1 "fps = 100.000000, expected 0.5..60" -- "$bin" render \
  --animation "$work/walk.gif" --fps 100 --quiet
check render-animation-kept 0 "GIF89a" -- head -c 6 "$work/walk.gif"
check help-lists-train 0 "train" -- "$bin" --help

if [[ "$learn" == required && ! -x "$1/cli/fmeanet-learn" ]]; then
  echo "FAIL fmeanet-learn: $1/cli/fmeanet-learn is missing, so the training checks cannot run"
  failed=$((failed + 1))
elif [[ "$learn" == absent ]]; then
  echo "skip training checks: built without the LibTorch layers (FMEA_BUILD_POLICY=OFF)"
fi
if [[ "$learn" == required && -x "$1/cli/fmeanet-learn" ]]; then
  run="$work/run"
  tiny=(--set width=10 --set height=10 --set num_agents=2 --set r_obs=2 --set t_max=60
        --set num_envs=4 --set rollout_steps=16 --set checkpoint_every=1 --set threads=1)
  check train 0 "done: 256 agent-steps" -- "$bin" train --method fmea-net --steps 200 --out "$run" "${tiny[@]}"
  check train-log 0 "losses/approx_kl" -- head -1 "$run/train.csv"
  # The constrained baselines write the same logs (columns, one row per iteration) and the same
  # checkpoint files as the other methods, and resume and evaluate from them.
  for m in macpo mappo-lagrangian; do
    out="$work/$m"
    check "train-$m" 0 "done: 256 agent-steps" -- "$bin" train --method "$m" --steps 200 --out "$out" "${tiny[@]}"
    check "train-$m-columns" 0 "" -- cmp <(head -1 "$run/train.csv") <(head -1 "$out/train.csv")
    check "train-$m-rows" 0 "" -- cmp <(wc -l <"$run/train.csv") <(wc -l <"$out/train.csv")
    check "train-$m-jsonl" 0 "\"method\": ?\"$m\"" -- tail -1 "$out/train.jsonl"
    check "train-$m-jsonl-keys" 0 "" -- cmp <(head -1 "$run/train.jsonl" | grep -oE '"[a-z_/]+":' | sort) \
      <(head -1 "$out/train.jsonl" | grep -oE '"[a-z_/]+":' | sort)
    check "train-$m-checkpoint" 0 "" -- diff <(ls "$run/checkpoint") <(ls "$out/checkpoint")
    check "train-$m-config" 0 "\"method\": \"$m\"" -- cat "$out/checkpoint/config.json"
    check "resume-$m" 0 "resuming $m" -- "$bin" train --resume "$out/checkpoint"
    check "eval-$m" 0 "suite ID" -- "$bin" eval --checkpoint "$out/checkpoint" --suite ID --maps 2 --out "$work/$m-id.json"
  done
  check resume 0 "nothing to do: .* already has 256 agent-steps of the run's 200" -- "$bin" train --resume "$run/checkpoint"
  check resume-conflict 1 "--set cannot be combined with --resume" -- "$bin" train --resume "$run/checkpoint" --set gamma=0.9
  check resume-further 0 "done: 512 agent-steps" -- "$bin" train --resume "$run/checkpoint" --steps 500
  check resume-further-config 0 '"total_agent_steps": 500' -- cat "$run/checkpoint/config.json"
  # Header and one row per iteration of 4 worlds x 16 steps x 2 agents = 128 agent-steps.
  check resume-further-log 0 "" -- test "$(wc -l <"$run/train.csv")" -eq 5
  check eval 0 "suite PM" -- "$bin" eval --checkpoint "$run/checkpoint" --suite PM --maps 2 --out "$work/pm.json"
  check eval-report 0 '"suite": "PM"' -- cat "$work/pm.json"
  # Shift at deployment over 3 rounds, then the deployment figure of it; a report without
  # rounds and a malformed argument are refused.
  check eval-shift 0 "suite PM" -- "$bin" eval --checkpoint "$run/checkpoint" --suite PM --maps 2 \
    --deployment shift --prior paper-misspecified --deployment-rounds 3 --out "$work/shift.json"
  check deployment-figure 0 "wrote .*fig_table_error.png" -- "$bin" deployment-figure \
    --out "$work/fig" shifted="$work/shift.json" trained="$work/pm.json"
  check deployment-figure-png 0 "PNG" -- head -c 4 "$work/fig_table_error.png"
  check deployment-figure-png-risk 0 "PNG" -- head -c 4 "$work/fig_true_risk.png"
  # Watching it (the front end hands render --checkpoint on): the last step as a PNG, every step
  # as a GIF and an HTML page; eval --record draws the suite's first episodes; bad input refused.
  check render-checkpoint 0 "wrote $work/ep.gif \([0-9]+ frames\)" -- "$bin" render \
    --checkpoint "$run/checkpoint" --suite PM --episode 1 --out "$work/ep.png" --animation "$work/ep.gif"
  check render-checkpoint-png 0 "PNG" -- head -c 4 "$work/ep.png"
  check render-checkpoint-gif 0 "GIF89a" -- head -c 6 "$work/ep.gif"
  check render-checkpoint-html 0 "" -- "$bin" render \
    --checkpoint "$run/checkpoint" --animation "$work/ep.html" --quiet
  check render-checkpoint-html-title 0 "<title>fmea-net \(run/checkpoint\), ID episode 0" -- \
    cat "$work/ep.html"
  check render-checkpoint-bad-ext 1 "has extension '.mp4', expected .gif or .html" -- "$bin" render \
    --checkpoint "$run/checkpoint" --animation "$work/ep.mp4" --quiet
  check render-checkpoint-fps 1 "fps = 0.000000, expected 0.5..60" -- "$bin" render \
    --checkpoint "$run/checkpoint" --animation "$work/ep2.gif" --fps 0
  check render-checkpoint-over-input 1 "" -- "$bin" render --checkpoint "$run/checkpoint" \
    --animation "$run/checkpoint/config.json"
  check render-checkpoint-kept 0 '"method"' -- cat "$run/checkpoint/config.json"
  check eval-record 0 "recorded episode 1 \(t = [0-9]+: coverage" -- "$bin" eval \
    --checkpoint "$run/checkpoint" --suite ID --maps 2 --record "$work/rec" --record-episodes 2
  check eval-record-files 0 "" -- test -s "$work/rec/episode-1.png" -a -s "$work/rec/episode-1.gif" \
    -a -s "$work/rec/episode-1.html" -a -s "$work/rec/episode-0.html"
  check eval-record-reference 1 "--record draws a checkpoint's episodes" -- "$bin" eval \
    --policy oracle-safe --maps 1 --record "$work/rec2"
  # A reference policy's report has no deployment rounds (nothing calibrates).
  check eval-reference-report 0 "method oracle-safe" -- "$bin" eval --policy oracle-safe \
    --set width=10 --set height=10 --set num_agents=2 --set t_max=60 --maps 1 --out "$work/ref.json"
  check deployment-figure-no-rounds 1 "ref.json: no deployment rounds" -- "$bin" deployment-figure \
    --out "$work/fig2" a="$work/ref.json"
  check deployment-figure-bad-arg 1 "expected LABEL=REPORT.json" -- "$bin" deployment-figure \
    --out "$work/fig2" "$work/shift.json"
  # The GRU actor: trains, writes its carried state, resumes further and evaluates.
  gru=(--set actor_gru=true --set gru_chunk=8)
  check train-gru 0 "done: 256 agent-steps" -- "$bin" train --steps 200 --out "$work/gru" "${tiny[@]}" "${gru[@]}"
  check train-gru-state 0 "" -- test -f "$work/gru/checkpoint/actor_state.bin"
  check resume-gru 0 "done: 384 agent-steps" -- "$bin" train --resume "$work/gru/checkpoint" --steps 300
  check eval-gru 0 "suite ID" -- "$bin" eval --checkpoint "$work/gru/checkpoint" --suite ID --maps 2 --out "$work/gru-id.json"
  check train-gru-macpo 1 "actor_gru is not available with method macpo" -- "$bin" train --method macpo --out "$work/gru-macpo" "${tiny[@]}" "${gru[@]}"
  # scripts/compare_settings.sh end to end at one iteration per run (the measured comparisons
  # in docs/RESULTS.md use it with 300k agent-steps and 3 seeds).
  scripts=$(cd "$(dirname "$0")/../../scripts" && pwd)
  check compare-settings 0 "\| b \| .per_target_belief=false. \| [0-9.]+ \+- 0.00" -- \
    "$scripts/compare_settings.sh" -b "$1" -o "$work/cmp" -s 1 -n 1000 a "per_target_belief=true" \
    b "per_target_belief=false"
  check compare-settings-report 0 "ID coverage" -- cat "$work/cmp/comparison.md"
  check compare-settings-usage 2 "expected LABEL_A SETS_A LABEL_B SETS_B, got 1" -- \
    "$scripts/compare_settings.sh" -b "$1" a
  check train-bad-set 1 "did you mean 'gamma'" -- "$bin" train --set gamm=0.9 --out "$work/r2"
  check train-bad-method 1 "unknown method 'fmea'" -- "$bin" train --method fmea --out "$work/r3"
  check train-flag-typo 109 "--stepz: did you mean '--steps'\?" -- "$bin" train --stepz 10 --out "$work/r4"
  # Two processes on 127.0.0.1, rendezvous from the environment as torchrun sets it; rank 1 in the
  # background, rank 0 checked.
  port=$(( 20000 + $$ % 20000 ))
  RANK=1 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$port "$bin" train --steps 200 \
    --out "$work/dp" "${tiny[@]}" >/dev/null 2>&1 &
  check train-2-processes 0 "done: 256 agent-steps" -- env RANK=0 WORLD_SIZE=2 \
    MASTER_ADDR=127.0.0.1 MASTER_PORT=$port "$bin" train --steps 200 --out "$work/dp" "${tiny[@]}"
  wait
  check train-2-processes-checkpoint 0 "" -- test -f "$work/dp/checkpoint/env.rank1.bin"
  RANK=1 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$((port + 1)) "$bin" train --steps 200 \
    --out "$work/dp-gru" "${tiny[@]}" "${gru[@]}" >/dev/null 2>&1 &
  check train-2-processes-gru 0 "done: 256 agent-steps" -- env RANK=0 WORLD_SIZE=2 \
    MASTER_ADDR=127.0.0.1 MASTER_PORT=$((port + 1)) "$bin" train --steps 200 --out "$work/dp-gru" \
    "${tiny[@]}" "${gru[@]}"
  wait
  check train-2-processes-gru-state 0 "" -- test -f "$work/dp-gru/checkpoint/actor_state.rank1.bin"
  # Both ranks resume from their own state files and train further.
  RANK=1 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$((port + 2)) "$bin" train \
    --resume "$work/dp-gru/checkpoint" --steps 400 >/dev/null 2>&1 &
  check resume-2-processes-gru 0 "done: 512 agent-steps" -- env RANK=0 WORLD_SIZE=2 \
    MASTER_ADDR=127.0.0.1 MASTER_PORT=$((port + 2)) "$bin" train \
    --resume "$work/dp-gru/checkpoint" --steps 400
  wait
  check train-no-rank-0 1 "rank 1 of 2 \(store 127.0.0.1:$port\): rendezvous failed" -- "$bin" \
    train --rank 1 --world-size 2 --master-port $port --dist-timeout 1 --out "$work/dp2"
fi
echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
