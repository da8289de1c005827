#!/usr/bin/env python3
"""The compact form of reproduce's Tables II and III used in docs/RESULTS.md: per method, Table
II's G_safe, V, J_risk (mean +- std over seeds) and Table III's G_safe / J_risk per suite; then
FMEA-Net minus each baseline with the 95% interval over (seed, test map) units and over seeds,
in bold where the first excludes 0. Usage: summary.py DIR (a reproduce --out, or a copy of its
table_II*.csv and table_III*.csv)."""
import csv, os, sys

d = sys.argv[1]


def rows(name):
    with open(os.path.join(d, name)) as f:
        return list(csv.DictReader(f))


ii = {r["Method"]: r for r in rows("table_II.csv")}
iii = {r["Method"]: r for r in rows("table_III.csv")}
suites = ["ID", "UM", "PM", "SN"]
J = "sum rho (J_risk)"
print("| method | II: G_safe | II: V | II: J_risk | " +
      " | ".join(f"III {s}: G_safe / J_risk" for s in suites) + " |")
print("|---" * (4 + len(suites)) + "|")
for m, r in ii.items():
    cells = [f"{float(r['G_safe mean']):.1f} +- {float(r['G_safe std']):.1f}",
             f"{float(r['V mean']):.1f} +- {float(r['V std']):.1f}",
             f"{float(r[J + ' mean']):.2f} +- {float(r[J + ' std']):.2f}"]
    t = iii.get(m)
    for s in suites:
        cells.append(f"{float(t[f'{s} G_safe mean']):.1f} / {float(t[f'{s} {J} mean']):.2f}" if t else "-")
    print(f"| {m} | " + " | ".join(cells) + " |")
print()
print("| FMEA-Net minus | suite | G_safe | V | J_risk |")
print("|---|---|---|---|---|")
diffs = [("II", r) for r in rows("table_II_differences.csv")] + \
        [("III " + r["column"], r) for r in rows("table_III_differences.csv")]
out = {}
for suite, r in diffs:
    lo, hi = float(r["ci95_low"]), float(r["ci95_high"])
    text = (f"{float(r['mean']):+.2f} [{lo:+.2f}, {hi:+.2f}]; seeds "
            f"[{float(r['seed_ci95_low']):+.2f}, {float(r['seed_ci95_high']):+.2f}]")
    if lo > 0 or hi < 0:
        text = f"**{text}**"
    base = r["difference"].split(" - ")[1]
    out.setdefault((base, suite), {})[r["metric"]] = text
for (base, suite), cells in sorted(out.items(), key=lambda x: (x[0][0], x[0][1])):
    print(f"| {base} | {suite} | " + " | ".join(cells.get(k, "-") for k in ("G_safe", "V", J)) + " |")
