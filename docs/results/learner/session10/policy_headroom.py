#!/usr/bin/env python3
"""Summarize policy_headroom.sh's reports: per (training prior, method), over the 5 seeds, the
paired J_risk difference (tables = prior minus tables = truth), the coverage difference, and the
hazard entries per episode by cause with each table set; the planner's headroom beside them."""
import json, math, sys, glob, os
from statistics import mean, stdev

T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262}

def ci(xs):
    if len(xs) < 2:
        return mean(xs), 0.0
    return mean(xs), T975.get(len(xs) - 1, 1.96) * stdev(xs) / math.sqrt(len(xs))

def load(path):
    with open(path) as f:
        return json.load(f)

out = sys.argv[1] if len(sys.argv) > 1 else "/work/runs/s10/policy-headroom"
planner = load(os.path.join(out, "planner.json"))
# The JSON object's keys come sorted; the paper's cause order reads better.
ORDER = ["slippery_terrain", "loose_gravel", "obstacle_dense_corridor", "low_visibility",
         "comm_interference", "low_battery"]
causes = sorted(planner["with_truth"]["entries_per_episode"].keys(),
                key=lambda c: ORDER.index(c) if c in ORDER else len(ORDER))

def row(name, reports):
    dj = [r["j_risk_difference"] for r in reports]
    dc = [100 * (r["with_prior"]["safe_coverage"]["mean"] - r["with_truth"]["safe_coverage"]["mean"]) for r in reports]
    jt = [r["with_truth"]["j_risk"]["mean"] for r in reports]
    m, h = ci(dj)
    mc, hc = ci(dc)
    cov = mean(100 * r["with_truth"]["safe_coverage"]["mean"] for r in reports)
    ent = []
    for c in causes:
        a = mean(r["with_truth"]["entries_per_episode"][c] for r in reports)
        b = mean(r["with_prior"]["entries_per_episode"][c] for r in reports)
        ent.append(f"{a:.2f} / {b:.2f}")
    sig = sum(1 for r in reports if abs(r["j_risk_difference"]) > r["j_risk_difference_ci95"])
    return (f"| {name} | {len(reports)} | {cov:.1f} | {mean(jt):.2f} | {m:+.3f} [{m-h:+.3f}, {m+h:+.3f}] | "
            f"{mc:+.1f} [{mc-hc:+.1f}, {mc+hc:+.1f}] | {sig} | " + " | ".join(ent) + " |")

print("| player | seeds | coverage % (truth tables) | J_risk (truth tables) | J_prior - J_truth, 95% CI over seeds | coverage prior - truth | seeds whose own 95% CI excludes 0 | "
      + " | ".join(f"{c} entries truth / prior" for c in causes) + " |")
print("|" + "---|" * (7 + len(causes)))
p = planner
ent = " | ".join(f"{p['with_truth']['entries_per_episode'][c]:.2f} / {p['with_prior']['entries_per_episode'][c]:.2f}" for c in causes)
print(f"| oracle-risk planner | - | {100*p['with_truth']['safe_coverage']['mean']:.1f} | {p['with_truth']['j_risk']['mean']:.2f} | "
      f"{p['j_risk_difference']:+.3f} +- {p['j_risk_difference_ci95']:.3f} (over {p['episodes']} episodes) | "
      f"{100*(p['with_prior']['safe_coverage']['mean']-p['with_truth']['safe_coverage']['mean']):+.1f} | - | {ent} |")
for prior in ("true", "mis"):
    for method in ("static-fmea", "fmea-net"):
        files = sorted(glob.glob(os.path.join(out, f"{prior}-{method}-seed*.json")))
        if files:
            print(row(f"{method} trained with paper-{'true' if prior == 'true' else 'misspecified'}", [load(f) for f in files]))
for f in sorted(glob.glob(os.path.join(out, "any-*.json"))):
    print(row(os.path.basename(f)[4:-5] + " (reads no tables)", [load(f)]))
