#!/usr/bin/env python3
"""The table of bench/chains/RESULTS.md from bench/chains/{dc,ac}/PROTOCOL/ (bench/chains.sh):
per input set and protocol, DC and AC side by side, each the best regressor's pooled held-out
NRMS % [coverage of |error| <= 2 spread]; then the coverage count per chain and protocol, and
the aim of issue 19 (best beyond-paper set at most half the NRMS of az with its best regressor)."""
import csv, glob, os, sys
d = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), 'chains')
PROTOCOLS = ['loso', 'lolo', 'loro', 'holdout', 'unseen']
data, order = {}, []
for chain in ['dc', 'ac']:
    for p in PROTOCOLS:
        # PROTOCOL/rerun/ (INPUTS=... bash bench/chains.sh) comes last and replaces those sets.
        for f in sorted(glob.glob(os.path.join(d, chain, p, '*.csv'))) + sorted(glob.glob(os.path.join(d, chain, p, 'rerun', '*.csv'))):
            if f.endswith('_spread.csv') or os.path.basename(f).startswith(('table2', 'cv10')):
                continue
            for r in csv.DictReader(open(f)):
                if r['held_out'] != 'pooled':
                    continue
                if r['inputs'] not in order:
                    order.append(r['inputs'])
                data[(chain, p, r['inputs'], r['regressor'])] = (float(r['nrms_pct']), float(r['coverage']))
prots = [p for p in PROTOCOLS if any(k[1] == p for k in data)]
def best(chain, p, i):
    regs = {k[3]: v for k, v in data.items() if k[:3] == (chain, p, i)}
    if not regs: return None
    g = min(regs, key=lambda g: regs[g][0])
    return g, regs[g]
def cell(chain, p, i):
    b = best(chain, p, i)
    if b is None: return 'refused' if chain == 'ac' and '/level' in i else '-'
    g, (n, c) = b
    return f'{g.upper()} {n:.2f} [{100*c:.0f}%]'
print('| inputs | ' + ' | '.join(f'{p} DC | {p} AC' for p in prots) + ' |')
print('|---|' + '---|---|' * len(prots))
for i in order:
    print(f'| {i} | ' + ' | '.join(f'{cell("dc", p, i)} | {cell("ac", p, i)}' for p in prots) + ' |')
print()
paper = ['az', 'ax,az', 'ay,az', 'ax,ay,az']
for chain in ['dc', 'ac']:
    for p in prots:
        v = [x for k, x in data.items() if k[:2] == (chain, p)]
        if not v: continue
        met = sum(1 for x in v if x[1] >= 0.9)
        low = min(x[1] for x in v)
        az = best(chain, p, 'az')
        bp = min((best(chain, p, i)[1][0], i) for i in paper if best(chain, p, i))
        beyond = [(best(chain, p, i)[1][0], i) for i in order if i not in paper and i != 'omega' and best(chain, p, i)]
        bb = min(beyond) if beyond else (float('nan'), '-')
        om = best(chain, p, 'omega')
        print(f'- {chain.upper()} {p}: coverage >= 90 % in {met} of {len(v)} cells (lowest {100*low:.1f} %); '
              f'az best {az[1][0]:.2f}, best paper set {bp[1]} {bp[0]:.2f}, best beyond set {bb[1]} {bb[0]:.2f} '
              f'({bb[0]/az[1][0]:.2f} of az: aim <= 0.5), omega {om[1][0]:.2f}')
