#!/usr/bin/env python3
"""Write the small NI TDMS fixtures of crates/slipsense/tests/data/ with npTDMS (and the CSV files
the Rust tests compare them with). Run from anywhere: `python3 bench/make_tdms_fixtures.py`.
It re-runs itself under bench/.venv (made with numpy and npTDMS when absent).

Files:
  np_tchan.tdms / np_tchan.csv   (a) groups daq and rig with their own t_s channels; the rig
                                 samples every 10th DAQ time, so the CSV has empty reference cells
  np_wf.tdms / np_wf_daq.csv / np_wf_rig.csv
                                 (b) no t_s channel: time from wf_start_offset + i*wf_increment;
                                 rig group 10x slower with its own wf_increment
  np_mapped.tdms / np_mapped.toml
                                 (c') np_tchan's content under other names (group Accel, AccX..,
                                 Time) in m/s^2, with the channel map that reads it back
  np_chunks.tdms / np_chunks.csv (d) a hand-built LabVIEW-style file: one segment of 3 chunks, then
                                 a raw-data-only segment, then incremental metadata; the CSV is
                                 what npTDMS reads from it
  pd_tchan.parquet               np_tchan.csv as pandas/pyarrow write it (snappy, dictionary
                                 pages, nulls in the reference columns, an index column)
  garbage.tdms                   1 KiB of seeded random bytes
"""
import os
import struct
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
VENV_PY = os.path.join(HERE, ".venv", "bin", "python")

try:
    import numpy as np
    import nptdms
    import pandas as pd
    import pyarrow
except ImportError:
    if os.path.abspath(sys.executable) != os.path.abspath(VENV_PY):
        if not os.path.exists(VENV_PY):
            subprocess.check_call([sys.executable, "-m", "venv", os.path.join(HERE, ".venv")])
            subprocess.check_call([VENV_PY, "-m", "pip", "install", "-q", "numpy", "npTDMS", "pandas", "pyarrow"])
        os.execv(VENV_PY, [VENV_PY] + sys.argv)
    raise

from nptdms import ChannelObject, GroupObject, RootObject, TdmsFile, TdmsWriter

OUT = os.path.join(HERE, "..", "crates", "slipsense", "tests", "data")
G = 9.80665
N = 2000  # DAQ samples: 0.2 s at 10 kHz
FS = 10_000.0
RIG_EVERY = 10


def signals(t):
    """Smooth test signals of the DAQ and rig channels at times t (s)."""
    w = 2 * np.pi * 9.0  # ~9 rev/s
    ax = 3.0 * np.sin(w * t) + 0.01 * np.cos(37 * w * t)
    ay = 0.5 * np.cos(w * t)
    az = 85.0 - 80.0 * np.exp(-((np.mod(w * t, 2 * np.pi) - np.pi) ** 2) / 0.02)
    angle = np.mod(np.degrees(w * t), 360.0)
    return ax, ay, az, angle


def rig(t):
    slip = 0.01 + 0.2 * t  # a ramp, so linear interpolation is exact
    fx = 1500.0 * np.sin(3.0 * t)
    fz = 4020.0 + 5.0 * t
    vx = np.full_like(t, 60.0)
    return slip, fx, fz, vx


def fmt(v):
    return "" if v is None else repr(float(v))


def write_csv(path, cols):
    names = list(cols)
    n = len(cols[names[0]])
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for i in range(n):
            f.write(",".join(fmt(cols[k][i]) for k in names) + "\n")


def wf_props(t):
    return {"wf_increment": float(np.median(np.diff(t))), "wf_start_offset": float(t[0])}


def fixture_tchan():
    t = 0.25 + np.arange(N) / FS
    ax, ay, az, angle = signals(t)
    tr = t[::RIG_EVERY]
    slip, fx, fz, vx = rig(tr)
    with TdmsWriter(os.path.join(OUT, "np_tchan.tdms")) as w:
        daq = {"t_s": t, "ax_g": ax, "ay_g": ay, "az_g": az, "angle_deg": angle}
        rg = {"t_s": tr, "slip": slip, "fx_n": fx, "fz_n": fz, "vx_kmh": vx}
        objs = [RootObject({"name": "np_tchan"}), GroupObject("daq"), GroupObject("rig")]
        objs += [ChannelObject("daq", k, v, properties=wf_props(t)) for k, v in daq.items()]
        objs += [ChannelObject("rig", k, v, properties=wf_props(tr)) for k, v in rg.items()]
        w.write_segment(objs)
    cols = {"t_s": t, "ax_g": ax, "ay_g": ay, "az_g": az, "angle_deg": angle}
    for name, v in zip(["slip", "fx_n", "fz_n", "vx_kmh"], [slip, fx, fz, vx]):
        full = [None] * N
        full[::RIG_EVERY] = list(v)
        cols[name] = full
    write_csv(os.path.join(OUT, "np_tchan.csv"), cols)

    # (c') the same content under other names and units, plus the map that reads it back.
    with TdmsWriter(os.path.join(OUT, "np_mapped.tdms")) as w:
        objs = [GroupObject("Accel"), GroupObject("Rig")]
        objs.append(ChannelObject("Accel", "Time", t))
        for name, v in [("AccX", ax), ("AccY", ay), ("AccZ", az)]:
            objs.append(ChannelObject("Accel", name, v * G, properties={"unit_string": "m/s^2"}))
        objs.append(ChannelObject("Accel", "Encoder", angle))
        objs.append(ChannelObject("Rig", "Time", tr))
        objs.append(ChannelObject("Rig", "SlipPct", slip * 100.0))
        w.write_segment(objs)
    with open(os.path.join(OUT, "np_mapped.toml"), "w") as f:
        f.write(
            "# Reads np_mapped.tdms (bench/make_tdms_fixtures.py) as np_tchan's channels.\n"
            "[channels]\n"
            't_s = "Time"\nax_g = "AccX"\nay_g = "AccY"\naz_g = "AccZ"\nangle_deg = "Encoder"\nslip = "SlipPct"\n'
            "\n[scale]\n"
            f"ax_g = {1.0 / G!r}\nay_g = {1.0 / G!r}\naz_g = {1.0 / G!r}\nslip = 0.01\n"
        )


def fixture_wf():
    start, inc = 0.5, 1.0 / FS
    i = np.arange(N)
    t = start + i * inc
    ax, ay, az, angle = signals(t)
    rinc = inc * RIG_EVERY
    nr = N // RIG_EVERY
    tr = start + np.arange(nr) * rinc
    slip, fx, fz, vx = rig(tr)
    with TdmsWriter(os.path.join(OUT, "np_wf.tdms")) as w:
        objs = [GroupObject("daq"), GroupObject("rig")]
        p = {"wf_increment": inc, "wf_start_offset": start, "wf_samples": N}
        objs += [ChannelObject("daq", k, v, properties=p) for k, v in
                 {"ax_g": ax, "ay_g": ay, "az_g": az, "angle_deg": angle}.items()]
        pr = {"wf_increment": rinc, "wf_start_offset": start, "wf_samples": nr}
        objs += [ChannelObject("rig", k, v, properties=pr) for k, v in
                 {"slip": slip, "fx_n": fx, "fz_n": fz, "vx_kmh": vx}.items()]
        w.write_segment(objs)
    # Time as npTDMS computes it (time_track: start + i * increment).
    f = TdmsFile.read(os.path.join(OUT, "np_wf.tdms"))
    td = f["daq"]["az_g"].time_track()
    trr = f["rig"]["slip"].time_track()
    write_csv(os.path.join(OUT, "np_wf_daq.csv"), {"t_s": td, "ax_g": ax, "ay_g": ay, "az_g": az, "angle_deg": angle})
    write_csv(os.path.join(OUT, "np_wf_rig.csv"), {"t_s": trr, "slip": slip, "fx_n": fx, "fz_n": fz, "vx_kmh": vx})


def raw_tdms_segment(toc, objects, raw):
    """One TDMS segment. objects: list of (path, raw_index_bytes, props_bytes)."""
    meta = struct.pack("<I", len(objects))
    for path, index, props in objects:
        meta += struct.pack("<I", len(path)) + path.encode() + index + props
    lead = b"TDSm" + struct.pack("<IIQQ", toc, 4713, len(meta) + len(raw), len(meta))
    return lead + meta + raw


def fixture_chunks():
    """LabVIEW-style layout that tdms-rs 2.0 misreads: chunks, raw-only and incremental segments."""
    META, NEWOBJ, RAW = 1 << 1, 1 << 2, 1 << 3
    k = 50  # values per chunk per channel
    t = 0.1 + np.arange(6 * k) / FS
    ax, ay, az, _ = signals(t)
    cols = {"t_s": t, "ax_g": ax, "ay_g": ay, "az_g": az}
    idx = lambda n: struct.pack("<IIIQ", 20, 10, 1, n)  # double, dim 1, n values
    no_props = struct.pack("<I", 0)
    group = ("/'daq'", struct.pack("<I", 0xFFFFFFFF), no_props)
    chans = [(f"/'daq'/'{c}'", idx(k), no_props) for c in cols]
    blob = b""
    # Segment 1: new object list, 3 chunks of k values per channel.
    raw = b"".join(cols[c][j * k:(j + 1) * k].astype("<f8").tobytes() for j in range(3) for c in cols)
    blob += raw_tdms_segment(META | NEWOBJ | RAW, [group] + chans, raw)
    # Segment 2: raw data only (same list and index), 1 chunk.
    raw = b"".join(cols[c][3 * k:4 * k].astype("<f8").tobytes() for c in cols)
    lead = b"TDSm" + struct.pack("<IIQQ", RAW, 4713, len(raw), 0)
    blob += lead + raw
    # Segment 3: incremental metadata (no new list): az_g gets a property, index reused (0);
    # 2 chunks.
    prop = struct.pack("<I", 1) + struct.pack("<I", 7) + b"comment" + struct.pack("<II", 0x20, 2) + b"ok"
    objs = [("/'daq'/'az_g'", struct.pack("<I", 0), prop)]
    raw = b"".join(cols[c][j * k:(j + 1) * k].astype("<f8").tobytes() for j in (4, 5) for c in cols)
    blob += raw_tdms_segment(META | RAW, objs, raw)
    path = os.path.join(OUT, "np_chunks.tdms")
    with open(path, "wb") as f:
        f.write(blob)
    f = TdmsFile.read(path)
    back = {c: f["daq"][c][:] for c in cols}
    for c in cols:
        assert np.array_equal(back[c], cols[c]), c
    write_csv(os.path.join(OUT, "np_chunks.csv"), back)


def main():
    os.makedirs(OUT, exist_ok=True)
    fixture_tchan()
    fixture_wf()
    fixture_chunks()
    df = pd.read_csv(os.path.join(OUT, "np_tchan.csv"))
    df.index = df.index * 2  # a non-default index, which pyarrow stores as a column
    df.to_parquet(os.path.join(OUT, "pd_tchan.parquet"), compression="snappy")
    rng = np.random.default_rng(20240601)
    with open(os.path.join(OUT, "garbage.tdms"), "wb") as f:
        f.write(rng.integers(0, 256, 1024, dtype=np.uint8).tobytes())
    for name in sorted(os.listdir(OUT)):
        print(name, os.path.getsize(os.path.join(OUT, name)))


if __name__ == "__main__":
    main()
