#!/usr/bin/python3
"""Table VI in the rooms tables of session 14-16: FMEA-Net trained and deployed with each
corruption of the truth, minus FMEA-Net trained and deployed with `paper-misspecified` (Table
III's PM row), paired by (training seed, test map) as rq1.py pairs (the same PM test episodes).

Usage: rq_vi.py RUNS   (RUNS = OUT/runs/10x10-n3-medium-rooms of run.sh)
"""
import sys
from pathlib import Path

from rq1 import paired

OPERATORS = ["link-flip", "severity", "row-perm", "col-perm", "joint"]


def main():
    runs = Path(sys.argv[1])
    metrics = {"G_safe": lambda e: 100.0 * e["safe_coverage"], "V": lambda e: e["violations"],
               "J_risk": lambda e: e["j_risk"]}
    print("| corruption - paper-misspecified | " + " | ".join(metrics) + " |")
    print("|---|" + "---|" * len(metrics))
    for op in OPERATORS:
        cells = []
        files = [(runs / f"corrupt-{op}/fmea-net/seed{s}/eval-PM-corrupt-{op}.json",
                  runs / f"mis/fmea-net/seed{s}/eval-PM-mis.json") for s in range(1, 6)]
        for value in metrics.values():
            m, lo, hi, slo, shi = paired(files, value)
            cells.append(f"{m:+.2f} [{lo:+.2f}, {hi:+.2f}]; by seed [{slo:+.2f}, {shi:+.2f}]")
        print(f"| {op} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
