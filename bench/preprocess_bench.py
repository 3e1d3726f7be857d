"""The equivalent pandas/npTDMS + scipy + numpy pipeline of `slipsense preprocess`, for the
throughput benchmark (issue 2). Vectorised as a careful user would write it: whole-channel reads,
scipy.signal.sosfiltfilt on whole channels, np.interp per revolution, no per-sample Python loops.

Usage: preprocess_bench.py DIR [--format csv|tdms] [--repeat N] [--csv-engine pyarrow|c]
Prints JSON: raw samples, end-to-end seconds and compute-only seconds (best of N, wall clock), and
the same as CPU time of the process (all its threads), which another job on the machine inflates
less. End to end is timed from the first read to the samples written (to /dev/null), after the
imports (interpreter start-up and `import pandas, scipy` are not counted).

CSV is read with pandas' pyarrow engine by default (multi-threaded, the fastest pandas reader
here; `--csv-engine c` selects pandas' default C parser). TDMS with npTDMS `TdmsFile.read`
(whole file, whole channels). Reference labels are interpolated at the patch-centre times from
the rig's own clock, as slipsense does.
"""
import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import signal

SOS = signal.butter(4, 400.0, output="sos", fs=10_000.0)
ANGLES = -33.25 + 3.5 * np.arange(20)


CSV_ENGINE = "pyarrow"


def read_csv(path):
    df = pd.read_csv(path, engine=CSV_ENGINE, dtype=np.float64)
    ref = {}
    for c in ("slip", "fx_n", "fz_n", "vx_kmh"):
        if c in df:
            m = df[c].notna().to_numpy()
            ref[c] = (df["t_s"].to_numpy()[m], df[c].to_numpy()[m])
    return {c: df[c].to_numpy() for c in ("t_s", "ax_g", "ay_g", "az_g", "angle_deg")}, ref


def read_tdms(path):
    from nptdms import TdmsFile

    f = TdmsFile.read(path)
    daq, rig = f["daq"], f["rig"]
    ch = {c: daq[c][:] for c in ("t_s", "ax_g", "ay_g", "az_g", "angle_deg")}
    t_rig = rig["t_s"][:]
    ref = {c: (t_rig, rig[c][:]) for c in ("slip", "fx_n", "fz_n", "vx_kmh")}
    return ch, ref


def compute(ch, ref):
    t = ch["t_s"]
    fs = 1.0 / np.median(np.diff(t))
    sos = signal.butter(4, 400.0, output="sos", fs=fs)
    ax, ay, az = (signal.sosfiltfilt(sos, ch[c]) for c in ("ax_g", "ay_g", "az_g"))
    ang = np.unwrap(np.deg2rad(ch["angle_deg"])) * 180.0 / np.pi
    turns = np.floor((ang - ang[0]) / 360.0).astype(np.int64)
    starts = np.flatnonzero(np.diff(turns)) + 1
    rows = []
    # coarse patch: the az minimum of each encoder turn
    for k in range(len(starts) - 1):
        a, b = starts[k], starts[k + 1]
        c0 = a + int(np.argmin(az[a:b]))
        period = b - a
        lo, hi = c0 - period // 2, c0 + period // 2
        if lo < 0 or hi >= len(t):
            continue
        seg = az[lo:hi] - az[lo:hi].mean()
        vz = np.concatenate(([0.0], np.cumsum(0.5 * (seg[1:] + seg[:-1]) * np.diff(t[lo:hi]))))
        mid = c0 - lo
        i_b = int(np.argmax(vz[:mid]))
        i_d = mid + int(np.argmin(vz[mid:]))
        if i_b < 1 or i_d >= len(vz) - 1:
            continue

        def vertex(i):
            y0, y1, y2 = vz[i - 1], vz[i], vz[i + 1]
            den = y0 - 2 * y1 + y2
            return i + (0.5 * (y0 - y2) / den if den != 0 else 0.0)

        tb = np.interp(vertex(i_b), np.arange(len(vz)), t[lo:hi])
        td = np.interp(vertex(i_d), np.arange(len(vz)), t[lo:hi])
        tc = 0.5 * (tb + td)
        p = np.polyfit(t[a:b], ang[a:b], 1)
        ac = np.polyval(p, tc)
        a_seg = np.polyval(p, t[lo:hi])
        win = ac + ANGLES
        row = [tc, np.deg2rad(p[0])]
        for x in (ax, ay, az):
            row.extend(np.interp(win, a_seg, x[lo:hi]))
        for c in ("slip", "fx_n"):
            row.append(np.interp(tc, *ref[c]) if c in ref else np.nan)
        rows.append(row)
    return np.array(rows)


def main():
    d = Path(sys.argv[1])
    fmt = "csv"
    repeat = 3
    if "--format" in sys.argv:
        fmt = sys.argv[sys.argv.index("--format") + 1]
    if "--repeat" in sys.argv:
        repeat = int(sys.argv[sys.argv.index("--repeat") + 1])
    if "--csv-engine" in sys.argv:
        global CSV_ENGINE
        CSV_ENGINE = sys.argv[sys.argv.index("--csv-engine") + 1]
    files = sorted(p for p in d.glob(f"*.{fmt}") if not p.name.endswith(".truth.csv"))
    reader = read_csv if fmt == "csv" else read_tdms
    best_e2e, best_compute, n_raw, n_rev = np.inf, np.inf, 0, 0
    cpu_e2e, cpu_compute = np.inf, np.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        loaded = [reader(p) for p in files]
        t1, c1 = time.perf_counter(), time.process_time()
        out = [compute(ch, ref) for ch, ref in loaded]
        t2, c2 = time.perf_counter(), time.process_time()
        pd.DataFrame(np.vstack(out)).to_csv("/dev/null", index=False)
        t3, c3 = time.perf_counter(), time.process_time()
        best_e2e = min(best_e2e, t3 - t0)
        best_compute = min(best_compute, t2 - t1)
        cpu_e2e = min(cpu_e2e, c3 - c0)
        cpu_compute = min(cpu_compute, c2 - c1)
        n_raw = sum(len(ch["t_s"]) for ch, _ in loaded)
        n_rev = sum(len(o) for o in out)
    print(json.dumps({"format": fmt, "csv_engine": CSV_ENGINE if fmt == "csv" else None, "files": len(files), "raw_samples": n_raw, "revolutions": n_rev,
                      "end_to_end_s": best_e2e, "compute_s": best_compute,
                      "end_to_end_cpu_s": cpu_e2e, "compute_cpu_s": cpu_compute}))


if __name__ == "__main__":
    main()
