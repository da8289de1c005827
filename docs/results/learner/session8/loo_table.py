import sys, subprocess, json, glob, statistics as st, math
sys.path.insert(0, '/work/main/scripts')
from stats import t975
R='/work/runs/loo'
names=[('base','today (all four changes, actor_lr 1e-3)'),('no_view_centre','without the view centre'),('pooled_critic','pooled critic instead of the centralized one'),('raw_reward','raw cell-count reward (beta 0.2 on it)'),('all_off','all three off (even minibatches kept)'),('beta005','beta 0.05 on the normalized reward')]
def load(v, suite):
    rows=[]
    for f in sorted(glob.glob(f'{R}/{v}/fmea-net/seed*/eval_{suite}.json')):
        j=json.load(open(f)); rows.append([j['safe_coverage_percent']['mean'], j['violations']['mean'], j['true_risk']['mean'], j['length']['mean']])
    return rows
def ci(a,b):
    va,vb=st.variance(a)/len(a), st.variance(b)/len(b); se=math.sqrt(va+vb)
    df=(va+vb)**2/((va**2)/(len(a)-1)+(vb**2)/(len(b)-1)) if se>0 else 1
    t=t975(df); d=st.mean(a)-st.mean(b); return f'{d:+.2f} [{d-t*se:+.2f}, {d+t*se:+.2f}]'
for suite in ['ID','UM']:
    print(f'\n| suite | learner | seeds | safe coverage % | violations / episode | true J_risk | length |\n|---|---|---|---|---|---|---|')
    for v,label in names:
        r=load(v,suite)
        if not r: continue
        cells=[f'{st.mean(c):.2f} +- {st.stdev(c):.2f}' if len(c)>1 else f'{c[0]:.2f}' for c in zip(*r)]
        print(f'| {suite} | {label} | {len(r)} | ' + ' | '.join(cells)+' |')
print('\n| difference from today (95% Welch interval) | suite | safe coverage | violations | J_risk | length |\n|---|---|---|---|---|---|')
for suite in ['ID','UM']:
    b=load('base',suite)
    for v,label in names[1:]:
        r=load(v,suite)
        if len(r)<2: continue
        print(f'| {label} | {suite} | ' + ' | '.join(ci([x[i] for x in r],[x[i] for x in b]) for i in range(4))+' |')
for v,_ in names:
    for suite in ['ID']:
        print(v, suite, 'per seed coverage/violations/length:', ' / '.join(f'{x[0]:.1f}, {x[1]:.2f}, {x[3]:.0f}' for x in load(v,suite)))
