#!/usr/bin/env python3
"""summarize_seeds.py [--suite=ID] DIR [DIR2]: per-seed results of DIR/seed*/eval_<suite>.json (default suite ID), mean +- std
over seeds, and with DIR2 the difference DIR - DIR2 with a 95% Welch t interval."""
import glob, json, math, sys, statistics as st
from stats import t975
suite = 'ID'
args = [a for a in sys.argv[1:] if not a.startswith('--suite=')]
for a in sys.argv[1:]:
    if a.startswith('--suite='): suite = a.split('=')[1]
def load(d):
    rows = []
    for f in sorted(glob.glob(f'{d}/seed*/eval_{suite}.json')):
        j = json.load(open(f))
        rows.append((f.split('/')[-2], j['safe_coverage_percent']['mean'], j['violations']['mean'],
                     j['true_risk']['mean'], j['length']['mean']))
    return rows
def ms(x): return (st.mean(x), st.stdev(x) if len(x) > 1 else 0.0)
res = []
for d in args:
    rows = load(d); res.append(rows)
    print(f'{d} ({suite}, {len(rows)} seeds)')
    for r in rows: print(f'  {r[0]}: coverage {r[1]:.1f}%  violations {r[2]:.2f}  J_risk {r[3]:.2f}  length {r[4]:.0f}')
    if rows:
        for i, name in [(1, 'coverage %'), (2, 'violations'), (3, 'J_risk'), (4, 'length')]:
            m, s = ms([r[i] for r in rows]); print(f'  {name}: {m:.2f} +- {s:.2f}')
if len(res) == 2 and len(res[0]) > 1 and len(res[1]) > 1:
    for i, name in [(1, 'coverage %'), (2, 'violations'), (3, 'J_risk'), (4, 'length')]:
        a = [r[i] for r in res[0]]; b = [r[i] for r in res[1]]
        va, vb = st.variance(a) / len(a), st.variance(b) / len(b)
        se = math.sqrt(va + vb)
        df = (va + vb) ** 2 / ((va ** 2) / (len(a) - 1) + (vb ** 2) / (len(b) - 1)) if se > 0 else 1
        t = t975(df)
        d = st.mean(a) - st.mean(b)
        print(f'difference {name}: {d:+.2f}, 95% CI [{d - t * se:+.2f}, {d + t * se:+.2f}] (Welch, df {df:.1f})')
