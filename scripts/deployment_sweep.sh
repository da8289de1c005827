#!/usr/bin/env bash
# The PM "shift at deployment" protocol (docs/reproduce.md) over test-time calibration settings:
# checkpoints trained with the right tables (paper-true) are deployed with PRIOR for ROUNDS
# rounds of MAPS maps (events accumulate, nothing is reset), fmea-net at each calibration
# interval x step bound, static-fmea once (it keeps the prior). Two evaluations at a time.
# Usage: scripts/deployment_sweep.sh RUNS OUT "SEEDS" [PRIOR] [ROUNDS] [MAPS]
#   RUNS: a reproduce run folder holding true/fmea-net/seedK and true/static-fmea/seedK,
#   e.g. /work/runs/rooms-mis-b05/runs/10x10-n3-medium-rooms
# Reports: OUT/<method>-every<E>-step<S>-seed<K>.json (static-fmea: OUT/static-fmea-seed<K>.json).
# Summarize with scripts/summarize_deployment.py OUT; draw with fmeanet deployment-figure.
# FMEANET (default build/cli/fmeanet) picks the binary; EVERY and STEPS the settings swept.
set -euo pipefail
if [[ $# -lt 3 ]]; then
  echo "usage: $0 RUNS OUT \"SEEDS\" [PRIOR] [ROUNDS] [MAPS]" >&2
  exit 2
fi
runs=$1 out=$2 seeds=$3 prior=${4:-paper-misspecified} rounds=${5:-10} maps=${6:-10}
bin=${FMEANET:-build/cli/fmeanet}
every=${EVERY:-"16 64"}
steps=${STEPS:-"0.02 0.05 0.1"}
mkdir -p "$out"
jobs=()
for seed in $seeds; do
  for e in $every; do
    for s in $steps; do
      jobs+=("fmea-net $seed $e $s")
    done
  done
  jobs+=("static-fmea $seed 64 0")
done
one() {
  local method=$1 seed=$2 e=$3 s=$4 name
  if [[ $method == static-fmea ]]; then name="static-fmea-seed$seed"; else name="$method-every$e-step$s-seed$seed"; fi
  [[ -f "$out/$name.json" ]] && return 0
  local extra=()
  [[ $method == fmea-net ]] && extra=(--calibrate-every "$e" --calib-max-step "$s")
  "$bin" eval --checkpoint "$runs/true/$method/seed$seed/checkpoint" --suite PM \
    --deployment shift --prior "$prior" --deployment-rounds "$rounds" --maps "$maps" \
    "${extra[@]}" --out "$out/$name.json" >"$out/$name.log" 2>&1
  echo "done $name"
}
running=0 total=${#jobs[@]} started=0 t0=$(date +%s)
for j in "${jobs[@]}"; do
  # shellcheck disable=SC2086
  one $j &
  running=$((running + 1)) started=$((started + 1))
  if (( running >= 2 )); then
    wait -n || true  # a failed evaluation is reported at the end
    running=$((running - 1))
    el=$(( $(date +%s) - t0 ))
    echo "[sweep] $((started - running))/$total done, ${el}s elapsed, ETA $(( el * (total - started + running) / (started - running) ))s"
  fi
done
wait || true
missing=0
for f in "$out"/*.log; do
  [[ -f "${f%.log}.json" ]] || { echo "[sweep] failed: ${f%.log} (log $f)"; missing=$((missing + 1)); }
done
echo "[sweep] $((total - missing)) of $total done in $(( $(date +%s) - t0 ))s"
[[ $missing -eq 0 ]]
