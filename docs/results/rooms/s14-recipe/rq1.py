#!/usr/bin/python3
"""RQ1 in the rooms tables of session 14/15: the safety-conditioned methods minus the task-only
and scalar-penalty baselines, paired by (training seed, test map) as `fmeanet reproduce` pairs
its differences (Table II/III's writer reports FMEA-Net minus scalar-penalty and Static-FMEA only).

Usage: rq1.py RUNS   (RUNS = OUT/runs/10x10-n3-medium-rooms of run.sh)
Prints a Markdown table: mean [95% Student-t interval] over the (seed, map) pairs, each map's
episodes averaged first, and, "by seed", over the per-seed mean differences. The FMEA-Net minus
scalar-penalty rows must equal the tables' (a check of this script).
"""
import json
import math
import sys
from pathlib import Path

import numpy as np


def t_quantile(df, p=0.975):
    """Student-t quantile by bisection on the CDF (the density integrated with Simpson's rule)."""
    c = math.gamma((df + 1) / 2) / (math.sqrt(df * math.pi) * math.gamma(df / 2))

    def cdf(x):
        xs = np.linspace(0.0, x, 4001)
        f = c * (1 + xs * xs / df) ** (-(df + 1) / 2)
        h = xs[1] - xs[0]
        return 0.5 + h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())

    lo, hi = 0.0, 1000.0
    for _ in range(100):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if cdf(mid) < p else (lo, mid)
    return (lo + hi) / 2


def interval(values):
    v = np.asarray(values, dtype=float)
    m = v.mean()
    if len(v) < 2:
        return m, float("nan"), float("nan")
    half = t_quantile(len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v))
    return m, m - half, m + half


def per_map(path, value):
    """The metric averaged over each test map's episodes, by (map_index, map_seed)."""
    j = json.loads(Path(path).read_text())
    maps = {}
    for e in j["episodes"]:
        maps.setdefault((e["map_index"], e["map_seed"]), []).append(value(e))
    return {k: float(np.mean(v)) for k, v in maps.items()}


def paired(file_pairs, value):
    """value(a) - value(b) paired by (seed, test map) over one (a, b) pair of evaluation files per
    seed: (mean, low, high) of the 95% interval over the pairs, then (low, high) over the per-seed
    mean differences."""
    pairs, by_seed = [], []
    for fa, fb in file_pairs:
        ea, eb = per_map(fa, value), per_map(fb, value)
        assert ea.keys() == eb.keys(), "the runs played other test maps"
        d = [ea[k] - eb[k] for k in ea]
        pairs += d
        by_seed.append(np.mean(d))
    m, lo, hi = interval(pairs)
    _, slo, shi = interval(by_seed)
    return m, lo, hi, slo, shi


def main():
    runs = Path(sys.argv[1])
    seeds = range(1, 6)
    # suite -> (folder of each method, eval file)
    suites = {
        "ID": ({"fmea-net": "true/fmea-net", "static-fmea": "true/static-fmea",
                "task-only": "any-prior/task-only", "scalar-penalty": "any-prior/scalar-penalty"},
               "eval-ID.json"),
        "PM": ({"fmea-net": "mis/fmea-net", "static-fmea": "mis/static-fmea",
                "task-only": "any-prior/task-only", "scalar-penalty": "any-prior/scalar-penalty"},
               "eval-PM-mis.json"),
    }
    metrics = {"G_safe": lambda e: 100.0 * e["safe_coverage"], "V": lambda e: e["violations"],
               "J_risk": lambda e: e["j_risk"]}
    print("| difference | suite | " + " | ".join(metrics) + " |")
    print("|---|---|" + "---|" * len(metrics))
    for suite, (folders, name) in suites.items():
        for a, b in [("fmea-net", "task-only"), ("static-fmea", "task-only"),
                     ("fmea-net", "scalar-penalty"), ("static-fmea", "scalar-penalty")]:
            cells = []
            for metric, value in metrics.items():
                files = [(runs / folders[a] / f"seed{s}" / name,
                          runs / folders[b] / f"seed{s}" / name) for s in seeds]
                m, lo, hi, slo, shi = paired(files, value)
                cells.append(f"{m:+.2f} [{lo:+.2f}, {hi:+.2f}]<br>by seed [{slo:+.2f}, {shi:+.2f}]")
            print(f"| {a} - {b} | {suite} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
