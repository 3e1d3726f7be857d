#!/usr/bin/env python3
"""MDF4 test fixtures (issue 9, Deliver 6), with asammdf (pip install asammdf numpy; 8.8.35 was used).

1. For each public file in crates/slipsense/tests/data/real/mdf4/ (see SOURCES.md there), asammdf's
   reading as FILE.json: per channel group its channels (index, name, numpy dtype, count) and, for
   channels of plain numbers, every sample as a canonical string: integers exactly ("123"), other
   floats as their f64 bit pattern ("f:<16 hex digits, little-endian>"), integral floats as
   integers, invalid samples (invalidation bits) "null". Non-numeric channels (strings, bytes,
   structures, complex) keep only their dtype and count; slipsense refuses them. A file asammdf
   cannot open gets {"error": ...}. (The dump of /work/mdf4eval's evaluation, values kept only for
   numbers to keep the JSON small.)
2. tests/data/sim_small.mf4 from sim_small.csv: a recording `slipsense simulate` wrote (SEED below, plan
   SIM_PLAN), as two channel groups with the canonical names: "daq" (master t_s; ax_g, ay_g, az_g,
   angle_deg) and "rig" (master t_s, the rows where the rig sampled; slip, fx_n, fz_n, vx_kmh),
   all float64, uncompressed.

Usage: bench/mdf4_fixtures.py [--slipsense PATH]  (PATH: the CLI binary, for part 2)
"""

import argparse
import json
import math
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from asammdf import MDF, Signal

SEED = 20261217
ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "crates" / "slipsense" / "tests" / "data"
DIR = DATA / "real" / "mdf4"
SIM_PLAN = """[[dataset]]
id = 1
speeds_kmh = [100.0]
loads_n = [4020.0]
revolutions_per_run = 6
programme = { kind = "steps", levels = [-0.02, 0.02] }
"""


def canon(v, invalid=False):
    if invalid:
        return "null"
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    f = float(v)
    if math.isfinite(f) and f == int(f) and abs(f) < 2**53:
        return str(int(f))
    return "f:" + struct.pack("<d", f).hex()


def dump(path):
    res = {"groups": []}
    try:
        mdf = MDF(str(path))
    except Exception as e:  # asammdf refuses the file
        return {"error": repr(e)[:300], "groups": []}
    for gi, grp in enumerate(mdf.groups):
        g = {"index": gi, "channels": []}
        for ci, ch in enumerate(grp.channels):
            c = {"index": ci, "name": ch.name}
            try:
                s = mdf.get(group=gi, index=ci)
                samp = s.samples
                c["dtype"] = str(samp.dtype)
                c["n"] = len(samp)
                if samp.dtype.kind in "uif" and samp.ndim == 1 and not samp.dtype.names:
                    inv = s.invalidation_bits
                    inv = np.asarray(inv) if inv is not None else None
                    c["vals"] = [canon(x, bool(inv[k]) if inv is not None else False) for k, x in enumerate(samp)]
            except Exception as e:
                c["error"] = repr(e)[:300]
            g["channels"].append(c)
        res["groups"].append(g)
    return res


def sim(cli):
    with tempfile.TemporaryDirectory() as work:
        work = Path(work)
        (work / "plan.toml").write_text(SIM_PLAN)
        print(f"seed {SEED}")
        subprocess.run([cli, "simulate", "--plan", work / "plan.toml", "--format", "csv", "--seed", str(SEED),
                        "--out", work / "out"], check=True)
        csv = sorted((work / "out").glob("*.csv"))
        csv = [p for p in csv if not p.name.endswith(".truth.csv")][0]
        (DATA / "sim_small.csv").write_bytes(csv.read_bytes())
    import csv as csvmod
    rows = list(csvmod.reader(open(DATA / "sim_small.csv")))
    head, body = rows[0], rows[1:]
    col = {n: i for i, n in enumerate(head)}
    num = lambda r, n: float(r[col[n]])
    t = np.array([num(r, "t_s") for r in body])
    daq = [Signal(np.array([num(r, n) for r in body]), t, name=n) for n in ["ax_g", "ay_g", "az_g", "angle_deg"]]
    rig_rows = [r for r in body if r[col["slip"]] != ""]
    tr = np.array([num(r, "t_s") for r in rig_rows])
    rig = [Signal(np.array([num(r, n) for r in rig_rows]), tr, name=n) for n in ["slip", "fx_n", "fz_n", "vx_kmh"]]
    m = MDF(version="4.10")
    m.append(daq, acq_name="daq", common_timebase=True)
    m.append(rig, acq_name="rig", common_timebase=True)
    # asammdf names the master "time"; the canonical name is t_s.
    for g in m.groups:
        g.channels[0].name = "t_s"
    m.save(DATA / "sim_small.mf4", compression=0, overwrite=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--slipsense", default=None)
    a = ap.parse_args()
    if a.slipsense:
        sim(a.slipsense)
    for f in sorted(DIR.iterdir()):
        if f.suffix.lower() in (".mf4", ".mdf"):
            out = f.with_suffix(".json")
            json.dump(dump(f), open(out, "w"), separators=(",", ":"))
            print(f"{out.name}: {out.stat().st_size} bytes")


if __name__ == "__main__":
    sys.exit(main())
