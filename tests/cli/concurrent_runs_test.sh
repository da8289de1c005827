#!/usr/bin/env bash
# One run per folder (issue 30, class 5), through the command line:
#  1. a second `fmeanet train` into the --out of a running one is refused (exit 1), naming the
#     running one's pid and the lock file, and changes nothing in the folder;
#  2. the running one SIGKILLed, `fmeanet train --resume` continues (the kernel dropped the lock),
#     and a second --resume of the same run while that one runs is refused too;
#  3. `fmeanet reproduce` holds its --out while its children train in OUT/runs/<run>, each holding
#     its own folder: a second reproduce, or curves or demo, into that --out is refused.
# Usage: concurrent_runs_test.sh BUILD_DIR
set -uo pipefail
bin="$1/cli/fmeanet"
work=$(mktemp -d)
pids=()
# Whatever is still running is killed: the runs started in the background, and the process
# groups of the reproduce (its children with it).
cleanup() {
  for p in "${pids[@]}"; do kill -KILL -- "-$p" 2>/dev/null; kill -KILL "$p" 2>/dev/null; done
  wait 2>/dev/null
  rm -rf "$work"
}
trap cleanup EXIT
source "$(dirname "${BASH_SOURCE[0]}")/check.sh"

tiny=(--set width=10 --set height=10 --set num_agents=2 --set r_obs=2 --set t_max=60
      --set num_envs=4 --set rollout_steps=16 --set checkpoint_every=1 --set threads=1)
# 400 iterations of 128 agent-steps: far more than the checks below wait for.
steps=$(( 400 * 128 ))

# wait_for SECONDS COMMAND...: 0 once COMMAND succeeds, 1 if it has not within SECONDS.
wait_for() {
  local deadline=$(( $(date +%s) + $1 ))
  shift
  until "$@"; do
    (( $(date +%s) < deadline )) || return 1
    sleep 0.1
  done
}
# holds FOLDER PID: FOLDER/.lock records PID (the lock is taken; the record is written with it).
holds() { grep -q "\"pid\":$2," "$1/.lock" 2>/dev/null; }
has_checkpoint() { [[ -f "$1/checkpoint/state.json" ]]; }

# 1. Two trainings into one folder.
run="$work/run"
"$bin" train --seed 1 --steps $steps --out "$run" "${tiny[@]}" >"$work/first.log" 2>&1 &
first=$!
pids+=("$first")
check first-holds-the-lock 0 "" -- wait_for 120 holds "$run" "$first"
config_before=$(cat "$run/config.json")
check second-refused 1 "fmeanet: error: $run is in use by another run \(training run \(fmea-net, seed 1\), pid $first on host [^ ]+ since 20[0-9-]+T[0-9:]+Z; lock file $run/.lock\); one run per folder" -- \
  "$bin" train --seed 2 --steps $steps --out "$run" "${tiny[@]}"
check second-changed-nothing 0 "" -- test "$(cat "$run/config.json")" == "$config_before"
check first-still-running 0 "" -- kill -0 "$first"

# 2. A crash (SIGKILL, no clean-up) leaves no stale lock: the run resumes.
check first-checkpointed 0 "" -- wait_for 120 has_checkpoint "$run"
kill -KILL "$first"
wait "$first" 2>/dev/null
check stale-record-left 0 "\"pid\":$first," -- cat "$run/.lock"
"$bin" train --resume "$run/checkpoint" >"$work/resume.log" 2>&1 &
resumed=$!
pids+=("$resumed")
check resume-after-kill-holds-the-lock 0 "" -- wait_for 120 holds "$run" "$resumed"
check second-resume-refused 1 "$run is in use by another run \(training run \(fmea-net, seed 1\), pid $resumed on host" -- \
  "$bin" train --resume "$run/checkpoint"
check resume-trains 0 "" -- wait_for 120 grep -q "iter " "$work/resume.log"
kill -KILL "$resumed"
wait "$resumed" 2>/dev/null
# One iteration further than its checkpoint, to the end.
at=$(grep -o '"agent_steps": [0-9]*' "$run/checkpoint/state.json" | grep -o '[0-9]*$')
check resume-after-two-kills 0 "done: $(( at + 128 )) agent-steps" -- \
  "$bin" train --resume "$run/checkpoint" --steps $(( at + 128 ))
check lock-file-removed-at-the-end 0 "" -- test ! -e "$run/.lock"

# 3. reproduce holds its folder, its children theirs.
repro="$work/repro"
setsid "$bin" reproduce --preset tiny --table II --seeds 1 --jobs 1 --out "$repro" \
  >"$work/repro.log" 2>&1 &
parent=$!
pids+=("$parent")
check reproduce-holds-the-lock 0 "" -- wait_for 120 holds "$repro" "$parent"
child_locked() { [[ -n "$(find "$repro/runs" -name .lock 2>/dev/null)" ]]; }
check reproduce-child-holds-its-run 0 "" -- wait_for 120 child_locked
check second-reproduce-refused 1 "$repro is in use by another run \(fmeanet reproduce --preset tiny --table II --seeds 1 --jobs 1 --out $repro, pid $parent on host" -- \
  "$bin" reproduce --preset tiny --table II --seeds 1 --jobs 1 --out "$repro"
check curves-refused 1 "$repro is in use by another run" -- \
  "$bin" curves --preset tiny --methods fmea-net --seeds 1 --jobs 1 --out "$repro"
check demo-refused 1 "$repro is in use by another run" -- "$bin" demo --out "$repro"
check reproduce-still-running 0 "" -- kill -0 "$parent"

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
