#!/usr/bin/env python3
"""Coverage and spread per protocol: today's figures (bench/protocols/, `reproduce --beyond` on
the plan before the calibration, DC) beside the calibrated campaign on both chains
(bench/protocols/calibrated/{dc,ac}/, bench/protocols_calibrated.sh). For each protocol, over the
pooled cells (input set x regressor): how many, the lowest coverage of |error| <= 2 spread, how
many are below 90 %, and the median mean-spread / RMSE."""
import csv, os, statistics, sys
here = os.path.dirname(os.path.abspath(__file__))
def pooled(path):
    if not os.path.exists(path):
        return None
    return [r for r in csv.DictReader(open(path)) if r['held_out'] == 'pooled']
print('| protocol | campaign | cells | lowest coverage | cells below 90 % | median mean spread / RMSE |')
print('|---|---|---|---|---|---|')
for p in ['loso', 'lolo', 'loro', 'unseen']:
    for name, path in [('today (DC)', os.path.join(here, f'{p}_spread.csv')),
                       ('calibrated DC (paper-mems)', os.path.join(here, 'calibrated', 'dc', p, f'{p}_spread.csv')),
                       ('calibrated AC (paper)', os.path.join(here, 'calibrated', 'ac', p, f'{p}_spread.csv'))]:
        rows = pooled(path)
        if not rows:
            continue
        cov = [float(r['coverage']) for r in rows]
        ratio = statistics.median(float(r['spread_rmse']) for r in rows)
        print(f'| {p} | {name} | {len(rows)} | {100 * min(cov):.0f} % | {sum(c < 0.9 for c in cov)} | {ratio:.2f} |')
