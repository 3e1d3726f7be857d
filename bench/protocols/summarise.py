#!/usr/bin/env python3
"""The NRMS table of RESULTS.md from a `slipsense reproduce --beyond` folder (default: this
directory, which holds a copy of one): per input set, the paper's regressor (ANN) / the best
regressor (lowest pooled NRMS), pooled held-out NRMS %, and for the generalisation protocols
[coverage of |error| <= 2 spread, mean spread / RMSE]; then the coverage count per protocol.
table2 and cv10 read table2.csv + table2_beyond.csv and cv10.csv + cv10_beyond.csv."""
import csv, os, sys
d = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
def load(*names):
    out = []
    for name in names:
        p = os.path.join(d, name)
        if os.path.exists(p):
            out += list(csv.DictReader(open(p)))
    return out
order = []
def key(r):
    if r['inputs'] not in order: order.append(r['inputs'])
    return (r['inputs'], r['regressor'])
t2 = {key(r): float(r['nrms_pct']) for r in load('table2.csv', 'table2_beyond.csv') if r['dataset'] == '4'}
cvf = {}
for r in load('cv10.csv', 'cv10_beyond.csv'):
    cvf.setdefault(key(r), []).append(float(r['nrms_pct']))
cv = {k: sum(v) / len(v) for k, v in cvf.items()}
PROTOCOLS = ['loso', 'lolo', 'loro', 'unseen']
prot = {}
for p in PROTOCOLS:
    ratio = {key(r): float(r['spread_rmse']) for r in load(f'{p}_spread.csv') if r['held_out'] == 'pooled'}
    prot[p] = {key(r): (float(r['nrms_pct']), float(r['coverage']), ratio.get(key(r)))
               for r in load(f'{p}.csv') if r['held_out'] == 'pooled'}
def cell(tab, inputs, spread):
    regs = {reg: v for (i, reg), v in tab.items() if i == inputs}
    if not regs: return '-'
    num = (lambda v: v[0]) if spread else (lambda v: v)
    best = min(regs, key=lambda g: num(regs[g]))
    def f(g):
        v = regs[g]
        if not spread: return f'{g.upper()} {v:.2f}'
        ratio = '-' if v[2] is None else f'{v[2]:.1f}'
        return f'{g.upper()} {v[0]:.2f} [{100*v[1]:.0f}%, {ratio}]'
    return f('ann') + ' / ' + f(best) if 'ann' in regs else f(best)
print('| inputs | table2 DS4 | cv10 | ' + ' | '.join(PROTOCOLS) + ' |')
print('|---|---|---|' + '---|' * len(PROTOCOLS))
for i in order:
    cols = [cell(t2, i, False), cell(cv, i, False)] + [cell(prot[p], i, True) for p in PROTOCOLS]
    print(f'| {i} | ' + ' | '.join(cols) + ' |')
print()
for p in PROTOCOLS:
    v = list(prot[p].values())
    if not v: continue
    met = sum(1 for x in v if x[1] >= 0.9)
    ratios = sorted(x[2] for x in v if x[2] is not None)
    rr = f'; mean spread / RMSE median {ratios[len(ratios)//2]:.2f}, range {ratios[0]:.2f}-{ratios[-1]:.2f}' if ratios else ''
    low = sorted((x[1], i, g) for (i, g), x in prot[p].items())[:3]
    lows = ', '.join(f'{g.upper()} {i} {100*c:.1f} %' for c, i, g in low)
    print(f'- {p}: coverage >= 90 % in {met} of {len(v)} cells (lowest: {lows}){rr}')
