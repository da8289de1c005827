#!/usr/bin/env python3
"""Session 13's table: from the frontier reports of session13_staged.sh (OUT/frontier-<steps>/
frontier.json, one learner per method and seed, labelled METHOD-SEED), per method and stage the
mean +- sample std over seeds of the safe coverage, true J_risk and coverage gap, and FMEA-Net
minus Static-FMEA paired by training seed with its 95% Student-t interval (n = seeds).
Usage: session13_summary.py RUN_FOLDER [STEPS ...] (default 600000 1500000 3000000)."""
import json, math, statistics as st, sys

T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776}  # Student t, 97.5% quantile, by degrees of freedom

if len(sys.argv) < 2:
    sys.exit(__doc__)
folder = sys.argv[1]
stages = sys.argv[2:] or ["600000", "1500000", "3000000"]
print("| agent-steps | method | safe coverage (%) | true J_risk | coverage gap (points) | seeds >= 85% and gap <= 5 |")
print("|---|---|---|---|---|---|")
diffs = []
for steps in stages:
    with open(f"{folder}/frontier-{steps}/frontier.json") as f:
        learners = json.load(f)["learners"]
    by = {}
    for l in learners:
        method, seed = l["label"].rsplit("-", 1)
        by.setdefault(method, {})[int(seed)] = l
    for method in ("fmea-net", "static-fmea"):
        rows = [by[method][s] for s in sorted(by[method])]
        def ms(key):
            xs = [r[key] for r in rows]
            return f"{st.mean(xs):.1f} ± {st.stdev(xs):.1f}" if key != "j_risk" else f"{st.mean(xs):.2f} ± {st.stdev(xs):.2f}"
        met = sum(r["safe_coverage"] >= 85 and r["gap"] <= 5 for r in rows)
        print(f"| {int(steps):,} | {method} | {ms('safe_coverage')} | {ms('j_risk')} | {ms('gap')} | {met} of {len(rows)} |")
    seeds = sorted(set(by["fmea-net"]) & set(by["static-fmea"]))
    for key, unit in (("safe_coverage", "points"), ("j_risk", ""), ("gap", "points")):
        d = [by["fmea-net"][s][key] - by["static-fmea"][s][key] for s in seeds]
        m = st.mean(d)
        h = T975[len(d) - 1] * st.stdev(d) / math.sqrt(len(d))
        diffs.append(f"| {int(steps):,} | {key} | {m:+.2f} [{m - h:+.2f}, {m + h:+.2f}] |")
print()
print("| agent-steps | FMEA-Net minus Static-FMEA | mean [95% CI], paired by seed |")
print("|---|---|---|")
print("\n".join(diffs))
