#!/usr/bin/env python3
"""Summarizes the reports of scripts/deployment_sweep.sh: per setting, mean +- std over seeds of
safe coverage, violations and true J_risk over all rounds, the largest table error at the first
and last round, and the true J_risk of the last half of the rounds; then, per fmea-net setting, a
95% interval of its difference to static-fmea in the last half's J_risk, paired by seed.

Usage: scripts/summarize_deployment.py OUT
"""
import collections
import glob
import json
import os
import re
import statistics
import sys

from stats import mean_ci95


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    settings = collections.defaultdict(dict)  # setting -> seed -> numbers
    for path in sorted(glob.glob(os.path.join(out, "*.json"))):
        name = os.path.basename(path)[:-5]
        m = re.match(r"(.*)-seed(\d+)$", name)
        if not m:
            continue
        with open(path) as f:
            j = json.load(f)
        rounds = j["deployment"]["rounds"]
        half = rounds[len(rounds) // 2:]
        settings[m.group(1)][int(m.group(2))] = {
            "coverage": j["safe_coverage_percent"]["mean"],
            "violations": j["violations"]["mean"],
            "risk": j["true_risk"]["mean"],
            "error0": rounds[0]["max_error_to_truth"],
            "error_last": rounds[-1]["max_error_to_truth"],
            "risk_late": statistics.mean(r["true_risk"] for r in half),
            "rounds": len(rounds),
        }
    if not settings:
        sys.exit(f"no reports in {out}")

    def ms(values, digits=2):
        if len(values) < 2:
            return f"{values[0]:.{digits}f}"
        return f"{statistics.mean(values):.{digits}f} +- {statistics.stdev(values):.{digits}f}"

    print("| setting | seeds | safe coverage % | violations | true J_risk | J_risk, last half "
          "of rounds | table max error, first / last round |")
    print("|---|---|---|---|---|---|---|")
    for name, seeds in sorted(settings.items()):
        v = list(seeds.values())
        print(f"| {name} | {len(v)} | {ms([x['coverage'] for x in v])} | "
              f"{ms([x['violations'] for x in v])} | {ms([x['risk'] for x in v], 3)} | "
              f"{ms([x['risk_late'] for x in v], 3)} | "
              f"{ms([x['error0'] for x in v], 3)} / {ms([x['error_last'] for x in v], 3)} |")
    base = settings.get("static-fmea")
    if base:
        print()
        print("| fmea-net setting - static-fmea | J_risk, last half (95% CI, paired by seed) |")
        print("|---|---|")
        for name, seeds in sorted(settings.items()):
            if name == "static-fmea":
                continue
            d = [seeds[s]["risk_late"] - base[s]["risk_late"] for s in seeds if s in base]
            if not d:
                continue
            m, h = mean_ci95(d)
            print(f"| {name} | {m:+.3f} [{m - h:+.3f}, {m + h:+.3f}] (n = {len(d)}) |")


if __name__ == "__main__":
    main()
