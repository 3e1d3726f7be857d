#!/usr/bin/env python3
"""Issue 20, Deliver 2: calibrate the paper plan's unknown parameters on Table II's structure.

Each point is today's paper plan (crates/slipsense/src/sim/paper_ideal.toml, `--plan paper-ideal`) with some keys set. For each
point and each of --seeds seeds s: `simulate --seed s`, `preprocess`, `evaluate --protocol table2
--seed s`; the 64 cells' NRMS are averaged over the seeds and compared with the paper's
(table2.csv's paper_nrms_pct column). The score is the mean squared log-ratio over the 64 cells;
the aims are >= 48 cells within 0.5-2x, each data set's median ratio within 0.67-1.5, Data Set 3
the hardest (the highest median NRMS) and, held out of the fit, the 10-fold CV's best mean within
2.4-9.8 % (--cv).

    python3 bench/calibrate.py --grid NAME [--seeds 3] [--cv]   # a named grid below
    python3 bench/calibrate.py --point 'sensor.coupling="ac"' 'rig.clock_offset_sd_s=0.1' [--cv]

Every evaluated point is appended to bench/calibrate/points.csv (one row per point and seed:
the keys, the seed and the 64 NRMS), so a grid can be stopped and resumed; the summary table is
printed and written to bench/calibrate/TABLE.md. Standard library only.
"""
import argparse
import csv
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release", "slipsense")
PAPER = os.path.join(ROOT, "crates", "slipsense", "src", "sim", "paper_ideal.toml")
OUT = os.path.join(ROOT, "bench", "calibrate")
SEEDS = [20221024, 1, 2, 3, 4]
INPUTS = ["ax,ay,az", "ax,az", "ay,az", "az"]
REGS = ["ann", "gbm", "rf", "svr"]
CELLS = [(d, r, i) for d in (1, 2, 3, 4) for r in REGS for i in INPUTS]

# The mechanisms every calibrated point has (the Deliver 1, on): MF-Tyre's radius, the
# scatter on the patch only, the torsional mode, the rig's filter.
BASE = [
    'tire.rolling_radius="mf-tyre"',
    "tire.torsion_hz=70.0",
    'sensor.scatter_mode="patch"',
]


def plan_text(keys):
    """paper.toml with `section.key=value` set (a commented key is uncommented)."""
    text = open(PAPER).read().splitlines()
    for kv in keys:
        k, v = kv.split("=", 1)
        sec, key = k.split(".")
        start = next(i for i, l in enumerate(text) if l.startswith(f"[{sec}]"))
        end = next((i for i in range(start + 1, len(text)) if text[i].startswith("[")), len(text))
        pat = re.compile(rf"^#?\s*{re.escape(key)}\s*=")
        hit = [i for i in range(start, end) if pat.match(text[i])]
        if hit:
            text[hit[0]] = f"{key} = {v}"
        else:
            text.insert(start + 1, f"{key} = {v}")
    return "\n".join(text) + "\n"


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)}: {p.stderr.strip()}")
    return p.stdout


def table2(keys, seed, work, protocol="table2"):
    """{(dataset, regressor, inputs): NRMS %} for one point and seed (cv10: the folds' mean)."""
    plan = os.path.join(work, "plan.toml")
    open(plan, "w").write(plan_text(keys))
    camp, samples, ev = (os.path.join(work, x) for x in ("camp", "s.csv", "ev"))
    for p in (camp, ev):
        shutil.rmtree(p, ignore_errors=True)
    run([BIN, "simulate", "--plan", plan, "--seed", str(seed), "--out", camp])
    run([BIN, "preprocess", camp, "--out", samples])
    shutil.rmtree(camp)
    run([BIN, "evaluate", "--samples", samples, "--protocol", protocol, "--seed", str(seed), "--out", ev])
    cells = {}
    with open(os.path.join(ev, f"{protocol}.csv")) as f:
        for row in csv.DictReader(f):
            # table2: one row per cell; cv10: one per fold, averaged over the folds
            c = (int(row.get("dataset") or 4), row["regressor"], row["inputs"])
            cells.setdefault(c, []).append(float(row["nrms_pct"]))
    return {c: statistics.fmean(v) for c, v in cells.items()}


def load_points():
    path = os.path.join(OUT, "points.csv")
    rows = {}
    if os.path.exists(path):
        with open(path) as f:
            for r in csv.DictReader(f):
                rows.setdefault(r["keys"], {})[int(r["seed"])] = json.loads(r["nrms"])
    return rows


def save_point(keys, seed, nrms):
    os.makedirs(OUT, exist_ok=True)
    path = os.path.join(OUT, "points.csv")
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(["keys", "seed", "nrms"])
        w.writerow([";".join(keys), seed, json.dumps([nrms[c] for c in CELLS])])


def paper_table2():
    """The paper's Table II, from the constants the report shows (report/paper.rs)."""
    text = open(os.path.join(ROOT, "crates", "slipsense", "src", "report", "paper.rs")).read()
    t = {}
    for d, r, vals in re.findall(r"\((\d), RegressorKind::(\w+), \[([^\]]+)\]\)", text):
        for i, v in zip(INPUTS, vals.split(",")):
            t[(int(d), r.lower(), i)] = float(v)
    assert len(t) == 64, len(t)
    return t


PAPER_T2 = paper_table2()


def summary(per_seed):
    """The aims' figures from {seed: [64 nrms]}."""
    mean = [statistics.fmean(v[k] for v in per_seed.values()) for k in range(64)]
    ratio = [m / PAPER_T2[c] for m, c in zip(mean, CELLS)]
    logs = [math.log(r) for r in ratio]
    within = sum(0.5 <= r <= 2.0 for r in ratio)
    med = [statistics.median(ratio[16 * d : 16 * d + 16]) for d in range(4)]
    med_nrms = [statistics.median(mean[16 * d : 16 * d + 16]) for d in range(4)]
    ds3_hardest = med_nrms[2] == max(med_nrms)
    loss = statistics.fmean(x * x for x in logs)
    return dict(loss=loss, within=within, med=med, med_nrms=med_nrms, ds3=ds3_hardest, ratio=ratio, mean=mean)


def residuals(s):
    """The ratio ours / paper per data set and regressor, over the input sets (Table II's layout)."""
    lines = ["| DS | regressor | " + " | ".join(INPUTS) + " |", "|---|---|---|---|---|---|"]
    for k in range(0, 64, 4):
        d, r, _ = CELLS[k]
        lines.append(f"| {d} | {r} | " + " | ".join(f"{x:.2f}" for x in s["ratio"][k : k + 4]) + " |")
    return "\n".join(lines)


def fmt_row(keys, s, n):
    short = " ".join(k for k in keys if k not in BASE) or "(base)"
    if not all(b in keys for b in BASE):
        short = "today's plan (no base keys): " + short
    med = " / ".join(f"{m:.2f}" for m in s["med"])
    return f"| {short} | {n} | {s['loss']:.3f} | {s['within']} | {med} | {'yes' if s['ds3'] else 'no'} |"


def write_table(done, n):
    """TABLE.md: every point with n seeds, best first."""
    rows = []
    for key, per_seed in done.items():
        seeds = {k: v for k, v in per_seed.items() if k in SEEDS[:n]}
        if len(seeds) == n:
            keys = key.split(";")
            rows.append((summary(seeds), keys))
    rows.sort(key=lambda r: r[0]["loss"])
    head = [
        f"# Calibration search: {len(rows)} points, {n} seeds each (bench/calibrate.py)",
        "",
        "Each point: today's paper plan (`paper_ideal.toml`) with the keys shown set; `(base)` keys",
        f"on every point where named: {', '.join(BASE)} (unless the row says otherwise). Score: mean",
        "squared log-ratio ours / paper over Table II's 64 cells, each cell averaged over the seeds;",
        "within: cells within 0.5-2x; medians: each data set's median ratio (aim 0.67-1.5); DS3",
        "hardest: Data Set 3 has the highest median NRMS.",
        "",
        "| keys | seeds | score | within 0.5-2x | median ratio DS1 / DS2 / DS3 / DS4 | DS3 hardest |",
        "|---|---|---|---|---|---|",
    ]
    lines = head + [fmt_row(keys, s, n) for s, keys in rows]
    if rows:
        lines += ["", "Ratio ours / paper per cell at the best point:", "", residuals(rows[0][0])]
    os.makedirs(OUT, exist_ok=True)
    open(os.path.join(OUT, "TABLE.md"), "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))


def compare(done, today, chosen, n):
    """Table II: the paper's, today's plan's and the chosen point's NRMS (%), seed means."""
    mean = lambda key: summary({k: v for k, v in done[key].items() if k in SEEDS[:n]})["mean"]
    a, b = mean(today), mean(chosen)
    lines = ["| DS | regressor | " + " | ".join(INPUTS) + " |", "|---|---|---|---|---|---|"]
    for k in range(0, 64, 4):
        d, r, _ = CELLS[k]
        cells = [f"{PAPER_T2[CELLS[j]]:.2f} / {a[j]:.2f} / {b[j]:.2f}" for j in range(k, k + 4)]
        lines.append(f"| {d} | {r} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--grid")
    ap.add_argument("--point", nargs="*")
    ap.add_argument("--bare", action="store_true", help="without the BASE mechanisms")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--cv", action="store_true", help="also the 10-fold CV of the points (held out)")
    ap.add_argument("--residuals", action="store_true", help="print each point's ratio table")
    ap.add_argument("--table", action="store_true", help="write TABLE.md from every point so far")
    ap.add_argument("--compare", nargs=2, metavar=("TODAY", "CHOSEN"), help="Table II of two points (keys, space-separated)")
    a = ap.parse_args()
    points = []
    if a.point is not None:
        points.append(([] if a.bare else BASE) + a.point)
    if a.grid:
        points += [BASE + p for p in GRIDS[a.grid]]
    done = load_points()
    if a.table:
        write_table(done, a.seeds)
        return
    if a.compare:
        print(compare(done, ";".join(a.compare[0].split()), ";".join(a.compare[1].split()), a.seeds))
        return
    work = tempfile.mkdtemp()
    try:
        for keys in points:
            key = ";".join(keys)
            for seed in SEEDS[: a.seeds]:
                if seed in done.get(key, {}):
                    continue
                ours = table2(keys, seed, work)
                save_point(keys, seed, ours)
                done.setdefault(key, {})[seed] = [ours[c] for c in CELLS]
            s = summary({k: v for k, v in done[key].items() if k in SEEDS[: a.seeds]})
            print(fmt_row(keys, s, a.seeds), flush=True)
            if a.residuals:
                print(residuals(s), flush=True)
            if a.cv:
                best = []
                for seed in SEEDS[: a.seeds]:
                    cv = table2(keys, seed, work, protocol="cv10")
                    b = min(cv, key=cv.get)
                    best.append(cv[b])
                    print(f"  cv10 seed {seed}: best mean {cv[b]:.2f} % ({b[1]} {b[2]})", flush=True)
                print(f"  cv10 best mean per seed: {', '.join(f'{b:.2f}' for b in best)}; mean {statistics.fmean(best):.2f} % (paper 4.88)", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)


AC = ['sensor.coupling="ac"', "sensor.highpass_hz=0.3"]
Q = AC + ["sensor.scatter=0.0", "sensor.noise_g=0.5"]
QT = Q + ["tire.torsion_damping=0.02"]
RIG = ["rig.clock_offset_sd_s=0.1", "rig.reference_radius_error_sd=0.003", "rig.belt_speed_error_sd=0.002"]
I15 = QT + ["tire.belt_inertia_kgm2=0.15"]
F = Q + ["tire.torsion_damping=0.03", "tire.belt_inertia_kgm2=0.15"] + [
    "rig.clock_offset_sd_s=0.05", "rig.reference_radius_error_sd=0.002", "rig.belt_speed_error_sd=0.001"]
GRIDS = {
    # the chosen point's torsion with a relaxation length: a limit cycle that strong (60 km/h,
    # beyond the peak) made the patch detection miss and double revolutions
    "relax": [
        F + ["tire.relaxation_length_m=0.05"],
        F + ["tire.relaxation_length_m=0.1"],
        Q + ["tire.torsion_damping=0.02", "tire.belt_inertia_kgm2=0.1", "tire.relaxation_length_m=0.05"] + F[-3:],
    ],
    # the chosen point with small rig errors, and each chain choice and the scatter around it
    "final": [
        F,
        F + ["sensor.highpass_hz=0.1"],
        F + ["sensor.highpass_hz=1.0"],
        F + ['sensor.coupling="dc"'],
        F + ["sensor.scatter=0.005"],
    ],
    # around the best point of "mode"
    "inertia": [
        QT + ["tire.belt_inertia_kgm2=0.12"],
        QT + ["tire.belt_inertia_kgm2=0.1"],
        Q + ["tire.torsion_damping=0.03", "tire.belt_inertia_kgm2=0.15"],
        I15 + ["rig.clock_offset_sd_s=0.05", "rig.reference_radius_error_sd=0.002", "rig.belt_speed_error_sd=0.001"],
        I15 + ["sensor.noise_g=0.6"],
    ],
    # the torsional mode's other two parameters (MF-Swift-style values, not published)
    "mode": [
        QT + ["tire.belt_inertia_kgm2=0.2"],
        QT + ["tire.belt_inertia_kgm2=0.15"],
        QT + ["tire.torsion_hz=60.0"],
        QT + RIG,
        AC + ["sensor.scatter=0.0", "sensor.noise_g=0.4", "tire.torsion_damping=0.02"],
    ],
    # from the quiet sensor: the mechanisms that could make Data Sets 3-4 harder, together
    "combo": [
        Q + ["tire.torsion_damping=0.02"],
        Q + ["tire.torsion_damping=0.02", "rig.clock_offset_sd_s=0.3"],
        Q + ["tire.torsion_damping=0.02", "rig.clock_offset_sd_s=0.3", "rig.reference_radius_error_sd=0.003", "rig.belt_speed_error_sd=0.002"],
        Q + ["tire.torsion_damping=0.02", "sensor.scatter=0.01"],
        Q + ["tire.torsion_damping=0.02", 'sensor.highpass_hz=1.0'],
        Q + ["tire.torsion_damping=0.02", 'sensor.highpass_hz=0.1'],
        Q + ["tire.torsion_damping=0.02", "rig.clock_offset_sd_s=1.0"],
        AC + ["sensor.scatter=0.0", "sensor.noise_g=0.7", "tire.torsion_damping=0.02"],
    ],
    # the sensor's noise and the impacts' ringing (not published either)
    "noise": [
        AC + ["sensor.scatter=0.0", "sensor.noise_g=0.5"],
        AC + ["sensor.scatter=0.0", "sensor.noise_g=1.0"],
        AC + ["sensor.scatter=0.0", "sensor.ringing_g=3.0"],
    ],
    # one mechanism at a time from the AC chain at 0.3 Hz
    "explore": [
        AC + ["sensor.scatter=0.0"],
        AC + ["sensor.scatter=0.03"],
        AC + ["rig.clock_offset_sd_s=0.1"],
        AC + ["rig.clock_offset_sd_s=0.3"],
        AC + ["tire.torsion_damping=0.02"],
        AC + ["tire.torsion_damping=0.1"],
        AC + ["rig.reference_radius_error_sd=0.003"],
        AC + ["rig.filter_hz=10.0"],
    ],
    "corner": [['sensor.coupling="ac"', f"sensor.highpass_hz={f}"] for f in (0.1, 0.3, 0.5, 1.0)] + [['sensor.coupling="dc"']],
}

if __name__ == "__main__":
    main()
