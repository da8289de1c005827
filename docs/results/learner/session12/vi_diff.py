#!/usr/bin/env python3
"""Table VI's difference columns in docs/RESULTS.md (regions, session 12): FMEA-Net trained with
each corrupted prior (its PM evaluation) minus FMEA-Net trained with the truth (its ID
evaluation), paired by seed and test episode (the same maps), 95% t intervals over the 50 units
and over the 5 per-seed means. Usage: vi_diff.py RUNS (a reproduce --out's runs/10x10-n3-medium;
default session 11's regions folder)."""
import json, math, os, statistics as st, sys
os.chdir(sys.argv[1] if len(sys.argv) > 1 else "/work/runs/s11/regions/runs/10x10-n3-medium")
T = {4: 2.776, 49: 2.010}  # Student t, 97.5% quantile, by degrees of freedom
def load(p): return json.load(open(p))['episodes']
ref={s:load(f'true/fmea-net/seed{s}/eval-ID.json') for s in range(1,6)}
mis={s:load(f'mis/fmea-net/seed{s}/eval-PM-mis.json') for s in range(1,6)}
print('ID maps', [e['map_seed'] for e in ref[1]]); print('PM maps', [e['map_seed'] for e in mis[1]])
def ci(x):
    m=st.mean(x); se=st.stdev(x)/math.sqrt(len(x)); t=T[len(x)-1]; return f"{m:+.2f} [{m-t*se:+.2f}, {m+t*se:+.2f}]"
for r in ['link-flip','severity','row-perm','col-perm','joint','mis']:
    ep={s:(load(f'corrupt-{r}/fmea-net/seed{s}/eval-PM-corrupt-{r}.json') if r!='mis' else mis[s]) for s in range(1,6)}
    if [e['map_seed'] for e in ep[1]]!=[e['map_seed'] for e in ref[1]]: print('maps differ', r)
    units=[a['j_risk']-b['j_risk'] for s in range(1,6) for a,b in zip(ep[s],ref[s])]
    cov=[100*(a['safe_coverage']-b['safe_coverage']) for s in range(1,6) for a,b in zip(ep[s],ref[s])]
    vio=[a['violations']-b['violations'] for s in range(1,6) for a,b in zip(ep[s],ref[s])]
    seeds=[st.mean(a['j_risk'] for a in ep[s])-st.mean(b['j_risk'] for b in ref[s]) for s in range(1,6)]
    print(r, 'J', ci(units), 'seeds', ci(seeds), '| cov', ci(cov), '| V', ci(vio))
