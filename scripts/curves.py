#!/usr/bin/env python3
"""curves.py OUT.csv NAME=DIR [NAME=DIR ...]: learning curves of several runs' seeds.

Reads DIR/seed*/train.csv (the trainer's log), bins the iterations by agent-steps (--bin, default
30000), and writes per NAME and bin the mean over seeds of the training episodes' safe coverage
and violations (iterations in which no episode ended are left out), with the number of seeds
that had an episode in the bin."""
import csv, glob, statistics as st, sys
args = sys.argv[1:]
width = 30000
for a in list(args):
    if a.startswith('--bin='):
        width = int(a.split('=')[1]); args.remove(a)
if len(args) < 2:
    sys.exit(__doc__)
out, sets = args[0], [a.split('=', 1) for a in args[1:]]
rows = []
for name, d in sets:
    per_seed = []
    for f in sorted(glob.glob(f'{d}/seed*/train.csv')):
        bins = {}
        for r in csv.DictReader(open(f)):
            if float(r['charts/episodes']) == 0:
                continue
            b = int(float(r['agent_steps']) // width)
            bins.setdefault(b, []).append((float(r['charts/safe_coverage']),
                                           float(r['charts/violations'])))
        per_seed.append({b: (st.mean(v[0] for v in vs), st.mean(v[1] for v in vs))
                         for b, vs in bins.items()})
    for b in sorted(set().union(*per_seed)):
        vals = [s[b] for s in per_seed if b in s]
        rows.append([name, (b + 1) * width, len(vals), round(100 * st.mean(v[0] for v in vals), 2),
                     round(st.mean(v[1] for v in vals), 2)])
with open(out, 'w', newline='') as f:
    w = csv.writer(f)
    w.writerow(['run', 'agent_steps', 'seeds', 'safe_coverage_percent', 'violations'])
    w.writerows(rows)
print(f'wrote {out}: {len(rows)} rows')
