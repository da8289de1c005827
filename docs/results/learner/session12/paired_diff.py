#!/usr/bin/env python3
"""Paired differences between two sets of evaluations of session 12's RESULTS tables: A minus B,
each an `fmeanet eval` report per training seed (a path template with {s} for the seed), both
playing the same test episodes (checked by map seed); 95% Student-t intervals over the (seed,
episode) units and over the per-seed means, for coverage (points), violations and true J_risk.
Usage: paired_diff.py LABEL A_TEMPLATE B_TEMPLATE [LABEL A B ...] (seeds 1-5)."""
import json, math, statistics as st, sys

T975 = {4: 2.776, 24: 2.064, 49: 2.010, 99: 1.984}  # Student t, 97.5% quantile, by degrees of freedom
SEEDS = range(1, 6)


def episodes(path):
    with open(path) as f:
        return json.load(f)["episodes"]


def ci(xs):
    m = st.mean(xs)
    h = T975[len(xs) - 1] * st.stdev(xs) / math.sqrt(len(xs))
    return f"{m:+.2f} [{m - h:+.2f}, {m + h:+.2f}]"


args = sys.argv[1:]
if not args or len(args) % 3:
    sys.exit(__doc__)
for label, a_path, b_path in zip(args[0::3], args[1::3], args[2::3]):
    a = {s: episodes(a_path.format(s=s)) for s in SEEDS}
    b = {s: episodes(b_path.format(s=s)) for s in SEEDS}
    for s in SEEDS:
        if [e["map_seed"] for e in a[s]] != [e["map_seed"] for e in b[s]]:
            sys.exit(f"{label}: seed {s} plays other maps in {a_path} than in {b_path}")
    cells = []
    for key, scale in (("safe_coverage", 100.0), ("violations", 1.0), ("j_risk", 1.0)):
        units = [scale * (x[key] - y[key]) for s in SEEDS for x, y in zip(a[s], b[s])]
        seeds = [scale * (st.mean(x[key] for x in a[s]) - st.mean(y[key] for y in b[s]))
                 for s in SEEDS]
        cells.append(f"{key} {ci(units)}; seeds {ci(seeds)}")
    print(f"{label}: " + " | ".join(cells))
