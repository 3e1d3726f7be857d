#!/usr/bin/env python3
"""The NRMS table of RESULTS.md from the CSVs in this directory (default) or the one given:
per input set, the paper's regressor (ANN) / the best regressor (lowest pooled NRMS), pooled
held-out NRMS %, and for the generalisation protocols [coverage of |error| <= 2 spread, mean
spread / RMSE]. loro: the re-run subsets (loro_rf*, loro_ann*) override last session's loro.csv;
an ANN cell from loro.csv (ANN code changed since) is marked with a dagger."""
import csv, os, sys
d = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
def load(name):
    p = os.path.join(d, name)
    return list(csv.DictReader(open(p))) if os.path.exists(p) else []
order = []
def key(r):
    if r['inputs'] not in order: order.append(r['inputs'])
    return (r['inputs'], r['regressor'])
t2 = {key(r): float(r['nrms_pct']) for r in load('table2.csv') if r['dataset'] == '4'}
cvf = {}
for r in load('cv10.csv'):
    cvf.setdefault(key(r), []).append(float(r['nrms_pct']))
cv = {k: sum(v) / len(v) for k, v in cvf.items()}
prot = {}
for p in ['loso', 'lolo', 'loro', 'unseen']:
    tab = {}
    sources = [(p, '')] if p != 'loro' else [('loro', '\u2020'), ('loro_rf', ''), ('loro_ann', '')]
    for name, mark in sources:
        ratio = {key(r): float(r['spread_rmse']) for r in load(f'{name}_spread.csv') if r['held_out'] == 'pooled'}
        for r in load(f'{name}.csv'):
            if r['held_out'] != 'pooled': continue
            k = key(r)
            m = mark if k[1] == 'ann' else ''
            tab[k] = (float(r['nrms_pct']), float(r['coverage']), ratio.get(k), m)
    prot[p] = tab
def cell(tab, inputs, spread):
    regs = {reg: v for (i, reg), v in tab.items() if i == inputs}
    if not regs: return '-'
    num = (lambda v: v[0]) if spread else (lambda v: v)
    best = min(regs, key=lambda g: num(regs[g]))
    def f(g):
        v = regs[g]
        if not spread: return f'{g.upper()} {v:.2f}'
        ratio = '-' if v[2] is None else f'{v[2]:.1f}'
        return f'{g.upper()}{v[3]} {v[0]:.2f} [{100*v[1]:.0f}%, {ratio}]'
    return f('ann') + ' / ' + f(best) if 'ann' in regs else f(best)
print('| inputs | table2 DS4 | cv10 | loso | lolo | loro | unseen |')
print('|---|---|---|---|---|---|---|')
for i in order:
    cols = [cell(t2, i, False), cell(cv, i, False)] + [cell(prot[p], i, True) for p in ['loso', 'lolo', 'loro', 'unseen']]
    print(f'| {i} | ' + ' | '.join(cols) + ' |')
print()
for p in ['loso', 'lolo', 'loro', 'unseen']:
    v = [x for x in prot[p].values() if not x[3]]
    if not v: continue
    met = sum(1 for x in v if x[1] >= 0.9)
    ratios = sorted(x[2] for x in v if x[2] is not None)
    rr = f'; mean spread / RMSE median {ratios[len(ratios)//2]:.2f}, range {ratios[0]:.2f}-{ratios[-1]:.2f}' if ratios else ''
    print(f'- {p}: coverage >= 90 % in {met} of {len(v)} cells (lowest {100*min(x[1] for x in v):.1f} %){rr}')
