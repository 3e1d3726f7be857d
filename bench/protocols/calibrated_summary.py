#!/usr/bin/env python3
"""The tables of bench/protocols/calibrated/RESULTS.md: today's figures beside the calibrated
campaign on both chains (bench/protocols/calibrated/{dc,ac}/, bench/protocols_calibrated.sh).
Today's are the plan before the calibration (now `--plan paper-ideal`) on each chain, from issue
19's bench/chains/{dc,ac}/ (`paper-ideal` and `paper-iepe`, every input set; a set re-run in
PROTOCOL/rerun/ replaces the first run's).

1. Per protocol and input set: the best regressor's pooled held-out NRMS % [coverage of
   |error| <= 2 spread] on each campaign.
2. Per protocol, over the pooled cells (input set x regressor): how many, the lowest coverage,
   how many are below 90 %, and the median mean-spread / RMSE."""
import csv, os, statistics

here = os.path.dirname(os.path.abspath(__file__))
PROTOCOLS = ['loso', 'lolo', 'loro', 'unseen']
chains = os.path.join(here, '..', 'chains')
CAMPAIGNS = [('today DC (paper-ideal)', os.path.join(chains, 'dc')),
             ('calibrated DC (paper-mems)', os.path.join(here, 'calibrated', 'dc')),
             ('today AC (paper-iepe)', os.path.join(chains, 'ac')),
             ('calibrated AC (paper)', os.path.join(here, 'calibrated', 'ac'))]
ORDER = ['az', 'ax,az', 'ay,az', 'ax,ay,az', 'omega', 'az-level/omega2', 'ax,az-level/omega2', 'features/omega2']


def pooled(d, p, f):
    """The pooled rows of d/p/f, those of d/p/rerun/f replacing the sets they hold. (Issue 19's
    unseen ran as `evaluate --protocol holdout` on the unseen runs simulated apart, so
    bench/chains/*/unseen/ holds holdout*.csv.)"""
    rows = {}
    names = [f, f.replace(p, 'holdout')]
    paths = [os.path.join(d, p, sub, n) for sub in ['', 'rerun'] for n in names]
    for path in paths:
        if os.path.exists(path):
            for r in csv.DictReader(open(path)):
                if r['held_out'] == 'pooled':
                    rows[(r['inputs'], r['regressor'])] = r
    return [r for r in rows.values() if r['inputs'] in ORDER]


def best(rows, inputs):
    mine = [r for r in rows if r['inputs'] == inputs]
    if not mine:
        return None
    r = min(mine, key=lambda r: float(r['nrms_pct']))
    return f"{r['regressor'].upper()} {float(r['nrms_pct']):.2f} [{100 * float(r['coverage']):.0f}%]"


for p in PROTOCOLS:
    cols = [(name, pooled(d, p, f'{p}.csv')) for name, d in CAMPAIGNS]
    if not any(rows for _, rows in cols):
        continue
    print(f'**{p}**\n')
    print('| inputs | ' + ' | '.join(name for name, _ in cols) + ' |')
    print('|---|' + '---|' * len(cols))
    for i in ORDER:
        print(f'| {i} | ' + ' | '.join(best(rows, i) or 'not run' for _, rows in cols) + ' |')
    print()

print('| protocol | campaign | cells | lowest coverage | cells below 90 % | median mean spread / RMSE |')
print('|---|---|---|---|---|---|')
for p in PROTOCOLS:
    for name, d in CAMPAIGNS:
        rows = pooled(d, p, f'{p}_spread.csv')
        if not rows:
            continue
        cov = [float(r['coverage']) for r in rows]
        ratio = statistics.median(float(r['spread_rmse']) for r in rows)
        print(f'| {p} | {name} | {len(rows)} | {100 * min(cov):.1f} % | {sum(c < 0.9 for c in cov)} | {ratio:.2f} |')
