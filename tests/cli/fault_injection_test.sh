#!/usr/bin/env bash
# Fault injection (issue 14, part 7), through `fmeanet train` in the tiny world of cli_test.sh:
#  1. a run SIGKILLed at KILLS random moments (startup, mid-iteration, mid-checkpoint) and
#     resumed after each ends with a checkpoint identical, byte for byte, to an uninterrupted
#     run's, and with one log row per iteration;
#  2. a checkpoint write that fails mid-way (a file-size limit: `ulimit -f`, SIGXFSZ ignored so
#     that write() fails with EFBIG) is reported with the reason, and leaves the previous
#     checkpoint and the logs as they were (still resumable).
# Usage: fault_injection_test.sh BUILD_DIR [KILLS]   (FAULT_SEED=N repeats a sequence of moments)
set -uo pipefail
bin="$1/cli/fmeanet"
kills=${2:-20}
seed=${FAULT_SEED:-$(( $(date +%s) % 32768 ))}
RANDOM=$seed
echo "kill moments from FAULT_SEED=$seed"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
source "$(dirname "${BASH_SOURCE[0]}")/check.sh"

tiny=(--set width=10 --set height=10 --set num_agents=2 --set r_obs=2 --set t_max=60
      --set num_envs=4 --set rollout_steps=16 --set checkpoint_every=1 --set threads=1)
# 64 iterations of 128 agent-steps. Each attempt below advances the run by at most two logged
# iterations, so the run is still unfinished after all the kills, however fast or slow the
# start-up is on the machine at hand.
iterations=64
steps=$(( iterations * 128 ))

now_ms() { date +%s%3N; }
start=$(now_ms)
check one-iteration 0 "done: 128 agent-steps" -- "$bin" train --steps 128 --out "$work/one" "${tiny[@]}"
one_ms=$(( $(now_ms) - start ))
start=$(now_ms)
check straight 0 "done: $steps agent-steps" -- "$bin" train --steps $steps --out "$work/straight" "${tiny[@]}"
straight_ms=$(( $(now_ms) - start ))
iteration_ms=$(( (straight_ms - one_ms) / (iterations - 1) + 1 ))
echo "uninterrupted run: $straight_ms ms; start-up and one iteration $one_ms ms; $iteration_ms ms per further iteration"

# Half the attempts (at random) are killed after a random delay in [0, start-up + one
# iteration): kills in start-up and in the first iteration. The other half wait until the attempt
# has logged an iteration and are killed a random delay in [0, two iterations) later: kills in
# iterations and in checkpoint writes, with the run advancing. Any attempt is killed as soon as it
# has logged two iterations, so however fast or slow start-up is on the machine at hand, one
# attempt cannot run to the end.
log_rows() { if [[ -f "$cut/train.csv" ]]; then wc -l <"$cut/train.csv"; else echo 0; fi; }
random_ms() { echo $(( (RANDOM * 32768 + RANDOM) % $1 )); }
# kill_attempt PID: returns 0 if the kill landed (the process was still running).
kill_attempt() {
  local pid=$1 rows0 deadline
  rows0=$(log_rows)
  if (( RANDOM % 2 == 0 )); then
    deadline=$(( $(now_ms) + $(random_ms "$one_ms") ))
  else
    while (( $(log_rows) < rows0 + 1 )) && kill -0 "$pid" 2>/dev/null; do sleep 0.005; done
    deadline=$(( $(now_ms) + $(random_ms $((2 * iteration_ms))) ))
  fi
  while (( $(now_ms) < deadline )) && (( $(log_rows) < rows0 + 2 )) && kill -0 "$pid" 2>/dev/null; do
    sleep 0.005
  done
  kill -KILL "$pid" 2>/dev/null
}
cut="$work/cut"
landed=0
resumed=0
attempts=0
while (( landed < kills && attempts < 4 * kills )); do
  attempts=$((attempts + 1))
  if [[ -f "$cut/checkpoint/state.json" ]]; then
    resumed=$((resumed + 1))
    "$bin" train --resume "$cut/checkpoint" >"$work/attempt.log" 2>&1 &
  else
    "$bin" train --steps $steps --out "$cut" "${tiny[@]}" >"$work/attempt.log" 2>&1 &
  fi
  pid=$!
  if kill_attempt "$pid"; then
    wait "$pid" 2>/dev/null
    landed=$((landed + 1))
  else
    wait "$pid"
    rc=$?
    if [[ $rc -ne 0 ]]; then
      echo "FAIL attempt $attempts: exit $rc before the kill"; tail -5 "$work/attempt.log"
      failed=$((failed + 1))
      break
    fi
    if grep -q "done: $steps agent-steps\|nothing to do" "$work/attempt.log"; then break; fi
  fi
done
echo "$landed kills landed in $attempts attempts (start-up and one iteration $one_ms ms), $resumed of them resumed from a checkpoint"
check kills-landed 0 "" -- test "$landed" -eq "$kills"
if [[ -f "$cut/checkpoint/state.json" ]]; then
  echo "after the kills: checkpoint at $(grep -o '"iteration": [0-9]*' "$cut/checkpoint/state.json") of $iterations"
fi
if [[ -f "$cut/checkpoint/state.json" ]]; then
  check resume-after-kills 0 "done: $steps agent-steps|nothing to do" -- "$bin" train --resume "$cut/checkpoint"
else
  check restart-after-kills 0 "done: $steps agent-steps" -- "$bin" train --steps $steps --out "$cut" "${tiny[@]}"
fi
check no-temporary-left 0 "" -- test ! -e "$cut/checkpoint.tmp"
check resumed-at-least-once 0 "" -- test "$resumed" -gt 0
check same-files 0 "" -- diff <(ls "$work/straight/checkpoint") <(ls "$cut/checkpoint")
# Bit-identical: the parameters, the worlds, the calibrated tables and buffer. optimizer.pt is
# not compared as bytes: LibTorch keys an optimizer's state by tensor addresses, which differ
# between processes; its content shows in model.pt, since every iteration after a resume
# updates the parameters with the restored Adam moments. config.json and state.json are
# compared without the output folder and without the checksums (which cover config.json).
for name in model.pt env.bin semantics.json calibration_buffer.jsonl; do
  check "bit-identical-$name" 0 "" -- cmp "$work/straight/checkpoint/$name" "$cut/checkpoint/$name"
done
check same-config 0 "" -- diff <(grep -v '"out"' "$work/straight/checkpoint/config.json") \
  <(grep -v '"out"' "$cut/checkpoint/config.json")
without_checksums() { sed '/^  "files": {/,/^  },\{0,1\}$/d; /^  "crc32": /d' "$1"; }
check same-state 0 "" -- diff <(without_checksums "$work/straight/checkpoint/state.json") \
  <(without_checksums "$cut/checkpoint/state.json")
check state-has-rng 0 '"rng"' -- without_checksums "$cut/checkpoint/state.json"
check log-rows 0 "" -- test "$(wc -l <"$cut/train.csv")" -eq "$(wc -l <"$work/straight/train.csv")"

# 2. A write that fails mid-way. Training further needs a new checkpoint, whose model.pt is larger
# than the limit; everything else the run writes first stays under it.
cp -a "$cut/checkpoint" "$work/before"
rows=$(wc -l <"$cut/train.csv")
limit_kb=$(( $(stat -c %s "$cut/checkpoint/model.pt") / 1024 / 2 ))
check full-disk 1 "checkpoint not saved \(the previous one is kept\): .*File too large" -- \
  bash -c "trap '' XFSZ; ulimit -f $limit_kb; exec \"$bin\" train --resume \"$cut/checkpoint\" --steps $((steps + 128))"
check full-disk-no-temporary 0 "" -- test ! -e "$cut/checkpoint.tmp"
for f in "$work/before"/*; do
  name=$(basename "$f")
  check "full-disk-kept-$name" 0 "" -- cmp "$f" "$cut/checkpoint/$name"
done
check full-disk-resumable 0 "done: $((steps + 128)) agent-steps" -- "$bin" train --resume "$cut/checkpoint" --steps $((steps + 128))
check full-disk-log-rows 0 "" -- test "$(wc -l <"$cut/train.csv")" -eq $((rows + 1))

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
