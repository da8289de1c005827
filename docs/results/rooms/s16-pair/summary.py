#!/usr/bin/python3
"""The slippery/obstacle pair runs of run.sh: per method, mean +- std over seeds of the PM
evaluation and of the coverage gap at equal risk; FMEA-Net minus Static-FMEA paired by (seed,
test map) as docs/results/rooms/s14-recipe/rq1.py pairs.

Usage: summary.py OUT [EVAL FRONTIER]   (OUT of run.sh; EVAL the evaluation file name of each
run, eval-PM.json by default, eval-PM-1.5M.json for the 1.5M checkpoints after THREE_M=1;
FRONTIER the folder of frontier.json, frontier or frontier-1.5M)
"""
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "s14-recipe"))
from rq1 import paired  # noqa: E402

METHODS = ["fmea-net", "static-fmea"]
METRICS = {"G_safe": lambda e: 100.0 * e["safe_coverage"], "V": lambda e: e["violations"],
           "J_risk": lambda e: e["j_risk"]}


def main():
    out = Path(sys.argv[1])
    name = sys.argv[2] if len(sys.argv) > 2 else "eval-PM.json"
    folder = sys.argv[3] if len(sys.argv) > 3 else "frontier"
    runs = out / "runs/10x10-n3-medium-rooms/mis"
    frontier = json.loads((out / folder / "frontier.json").read_text())
    gaps = {p["label"]: p["gap"] for p in frontier["learners"]}
    print("| method | G_safe | V | J_risk | coverage gap | G_safe by seed |")
    print("|---|---|---|---|---|---|")
    for m in METHODS:
        per_seed = {k: [] for k in METRICS}
        for s in range(1, 6):
            j = json.loads((runs / m / f"seed{s}" / name).read_text())
            for k, f in METRICS.items():
                per_seed[k].append(np.mean([f(e) for e in j["episodes"]]))
        g = [gaps[f"{m}-seed{s}"] for s in range(1, 6)]
        cells = [f"{np.mean(v):.2f} +- {np.std(v, ddof=1):.2f}" for v in per_seed.values()]
        print(f"| {m} | " + " | ".join(cells) + f" | {np.mean(g):.2f} +- {np.std(g, ddof=1):.2f}"
              f" | {', '.join(f'{x:.1f}' for x in per_seed['G_safe'])} |")
    print()
    print("| FMEA-Net - Static-FMEA | " + " | ".join(METRICS) + " |")
    print("|---|" + "---|" * len(METRICS))
    cells = []
    files = [(runs / f"fmea-net/seed{s}" / name, runs / f"static-fmea/seed{s}" / name)
             for s in range(1, 6)]
    for f in METRICS.values():
        m, lo, hi, slo, shi = paired(files, f)
        cells.append(f"{m:+.2f} [{lo:+.2f}, {hi:+.2f}]; by seed [{slo:+.2f}, {shi:+.2f}]")
    print("| PM | " + " | ".join(cells) + " |")
    safe = frontier["oracle_safe"]
    print(f"\noracle-safe {safe['safe_coverage']['mean']:.1f}% at 0; frontier points (truth): " +
          ", ".join(f"{v['safe_coverage']:.1f}% at {v['j_risk']:.2f}"
                    for v in frontier["with_truth"]["envelope"]))


if __name__ == "__main__":
    main()
