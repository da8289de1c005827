#!/usr/bin/env bash
# Two training settings side by side: fmea-net trained in the demo's setting (20x20, N = 5,
# medium density, T_max 500, mis-specified prior, true world) once per seed with each setting's
# --set overrides, each policy then evaluated frozen on the ID and PM suites (10 maps, one
# episode each; fmea-net keeps calibrating at test time). Writes the runs, the evaluation
# reports, a log and OUT/comparison.md (mean +- std over the seeds). Finished runs in OUT are
# reused.
#
#   scripts/compare_settings.sh [-b BUILD_DIR] [-o OUT] [-s "SEEDS"] [-n STEPS] \
#       LABEL_A "KEY=VALUE ..." LABEL_B "KEY=VALUE ..."
#   (defaults: build, comparison, "1 2 3", 300000)
# e.g. scripts/compare_settings.sh -o gru feedforward "actor_gru=false" gru "actor_gru=true"
set -euo pipefail
build=build
out=comparison
seeds="1 2 3"
steps=300000
while getopts "b:o:s:n:" opt; do
  case $opt in
    b) build=$OPTARG ;;
    o) out=$OPTARG ;;
    s) seeds=$OPTARG ;;
    n) steps=$OPTARG ;;
    *) echo "usage: $0 [-b BUILD] [-o OUT] [-s SEEDS] [-n STEPS] LABEL_A SETS_A LABEL_B SETS_B" >&2
       exit 2 ;;
  esac
done
shift $((OPTIND - 1))
if [[ $# -ne 4 ]]; then
  echo "compare_settings: expected LABEL_A SETS_A LABEL_B SETS_B, got $# arguments" >&2
  exit 2
fi
labels=("$1" "$3")
settings=("$2" "$4")
bin="$build/cli/fmeanet"
[[ -x "$bin" ]] || { echo "compare_settings: no $bin; build first (make build)" >&2; exit 1; }
mkdir -p "$out"
log="$out/log.txt"
: >"$log"
total=$(( ${#labels[@]} * $(wc -w <<<"$seeds") ))
start=$(date +%s)
finished=0
for seed in $seeds; do
  for i in 0 1; do
    dir="$out/${labels[$i]}/seed$seed"
    if [[ ! -f "$dir/eval-PM.json" ]]; then
      rm -rf "$dir"
      sets=(--set t_max=500)
      for kv in ${settings[$i]}; do sets+=(--set "$kv"); done
      "$bin" train --method fmea-net --seed "$seed" --steps "$steps" --out "$dir" "${sets[@]}" \
        >>"$log" 2>&1
      for suite in ID PM; do
        "$bin" eval --checkpoint "$dir/checkpoint" --suite "$suite" --maps 10 \
          --out "$dir/eval-$suite.json" >>"$log" 2>&1
      done
    fi
    finished=$((finished + 1))
    elapsed=$(( $(date +%s) - start ))
    eta=$(( elapsed * (total - finished) / finished ))
    echo "[$finished/$total] seed $seed ${labels[$i]} done; ${elapsed}s elapsed, ETA ${eta}s" >&2
  done
done

python3 - "$out" "$seeds" "$steps" "${labels[0]}" "${settings[0]}" "${labels[1]}" \
  "${settings[1]}" <<'PY'
import json, os, statistics, sys
out, seeds, steps = sys.argv[1], sys.argv[2].split(), int(sys.argv[3])
variants = [(sys.argv[4], sys.argv[5]), (sys.argv[6], sys.argv[7])]
def stat(values):
    s = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{statistics.mean(values):.2f} +- {s:.2f}"
lines = [
    f"fmea-net, 20x20, N = 5, medium density, T_max 500, {steps} agent-steps per run, seeds "
    f"{', '.join(seeds)}; each cell the mean +- std over the seeds of the per-seed means over 10 "
    "test maps (one episode each).", "",
    "| setting | --set | ID coverage (%) | ID violations | ID true risk | PM coverage (%) | "
    "PM violations | PM true risk |",
    "|---|---|---|---|---|---|---|---|"]
for label, sets in variants:
    cells = [label, f"`{sets}`"]
    for suite in ("ID", "PM"):
        reports = [json.load(open(os.path.join(out, label, f"seed{s}", f"eval-{suite}.json")))
                   for s in seeds]
        for key in ("safe_coverage_percent", "violations", "true_risk"):
            cells.append(stat([r[key]["mean"] for r in reports]))
    lines.append("| " + " | ".join(cells) + " |")
path = os.path.join(out, "comparison.md")
with open(path + ".tmp", "w") as f:
    f.write("\n".join(lines) + "\n")
os.replace(path + ".tmp", path)
print("\n".join(lines))
print(f"wrote {path}")
PY
