#!/usr/bin/env bash
# The cause belief per action target (per_target_belief=true, the default) against the paper's
# single belief about the agent's own cell (false): fmea-net trained in the demo's setting
# (20x20, N = 5, medium density, T_max 500, mis-specified prior, true world) for STEPS
# agent-steps per run over SEEDS, each policy then evaluated frozen on the ID and PM suites
# (10 maps, one episode each; fmea-net keeps calibrating at test time). Writes the runs, the
# evaluation reports, a log and OUT/belief_targets.md (mean +- std over the seeds).
#
#   scripts/measure_belief_targets.sh [BUILD_DIR] [OUT] [SEEDS] [STEPS]
#   (defaults: build, belief-targets, "1 2 3", 300000)
set -euo pipefail
build=${1:-build}
out=${2:-belief-targets}
seeds=${3:-1 2 3}
steps=${4:-300000}
bin="$build/cli/fmeanet"
[[ -x "$bin" ]] || { echo "measure_belief_targets: no $bin; build first (make build)" >&2; exit 1; }
mkdir -p "$out"
log="$out/log.txt"
: >"$log"
runs=()
for seed in $seeds; do
  for per_target in true false; do
    runs+=("$seed:$per_target")
  done
done
total=${#runs[@]}
start=$(date +%s)
done_runs=0
for run in "${runs[@]}"; do
  seed=${run%%:*}
  per_target=${run##*:}
  dir="$out/per_target_$per_target/seed$seed"
  if [[ ! -f "$dir/eval-PM.json" ]]; then
    rm -rf "$dir"
    "$bin" train --method fmea-net --seed "$seed" --steps "$steps" --out "$dir" \
      --set t_max=500 --set per_target_belief="$per_target" >>"$log" 2>&1
    for suite in ID PM; do
      "$bin" eval --checkpoint "$dir/checkpoint" --suite "$suite" --maps 10 \
        --out "$dir/eval-$suite.json" >>"$log" 2>&1
    done
  fi
  done_runs=$((done_runs + 1))
  elapsed=$(( $(date +%s) - start ))
  eta=$(( elapsed * (total - done_runs) / done_runs ))
  echo "[$done_runs/$total] seed $seed per_target_belief=$per_target done; ${elapsed}s elapsed, ETA ${eta}s" >&2
done

python3 - "$out" "$seeds" "$steps" <<'PY'
import json, os, statistics, sys
out, seeds, steps = sys.argv[1], sys.argv[2].split(), int(sys.argv[3])
def stat(values):
    m = statistics.mean(values)
    s = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{m:.2f} +- {s:.2f}"
rows = []
for per_target, name in (("true", "per action target (5 beliefs)"), ("false", "own cell (1 belief)")):
    cells = [name]
    for suite in ("ID", "PM"):
        reports = [json.load(open(os.path.join(out, f"per_target_{per_target}", f"seed{s}",
                                               f"eval-{suite}.json"))) for s in seeds]
        for key in ("safe_coverage_percent", "violations", "true_risk"):
            cells.append(stat([r[key]["mean"] for r in reports]))
    rows.append(cells)
lines = [
    f"fmea-net, 20x20, N = 5, medium density, T_max 500, {steps} agent-steps per run, seeds "
    f"{', '.join(seeds)}; each cell the mean +- std over the seeds of the per-seed means over 10 "
    "test maps (one episode each).", "",
    "| cause belief | ID coverage (%) | ID violations | ID true risk | PM coverage (%) | "
    "PM violations | PM true risk |",
    "|---|---|---|---|---|---|---|"]
lines += ["| " + " | ".join(r) + " |" for r in rows]
path = os.path.join(out, "belief_targets.md")
with open(path + ".tmp", "w") as f:
    f.write("\n".join(lines) + "\n")
os.replace(path + ".tmp", path)
print("\n".join(lines))
print(f"wrote {path}")
PY
