#!/usr/bin/env python3
"""Rebuild the seed corpus of the fuzz targets (issue 10, Deliver 8): fuzz/corpus/<target>/seed-*.

The seeds are (a) files the project writes: a tiny campaign simulated in CSV, TDMS and Parquet,
its manifest, samples (CSV, Parquet, with and without --features) and one model per regressor
trained on them, the bundled plans, the committed test recordings and channel maps; and (b) the
hostile cases of issue 10's cause list 1-13 that concern a file's contents (9 and 12 are about
stdout and output paths, not input bytes, and have no seed). Every random choice comes from
SEED (printed). Files the fuzzer found (sha1 names) are left alone; old seed-* files are replaced.

Usage: fuzz/seed.py [--slipsense PATH]   (default: builds the CLI with cargo, CARGO_TARGET_DIR
honoured)
"""

import argparse
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

SEED = 20261217
ROOT = Path(__file__).resolve().parent.parent
CORPUS = ROOT / "fuzz" / "corpus"
DATA = ROOT / "crates" / "slipsense" / "tests" / "data"
TARGETS = [
    "recording_csv", "recording_tdms", "recording_parquet", "recording_lvm", "recording_mdf4", "samples_csv",
    "samples_parquet", "model", "plan", "manifest", "channel_map",
]

# A campaign small enough for seeds (a fuzzer's inputs should stay in the tens of KB): 2 kHz,
# two runs of 3 revolutions at 100 km/h.
TINY_PLAN = """daq_hz = 2000.0
rig_hz = 1000.0
[sensor]
ringing_g = 0.0
[[dataset]]
id = 1
speeds_kmh = [100.0]
loads_n = [4020.0, 5360.0]
revolutions_per_run = 3
programme = { kind = "steps", levels = [-0.02, 0.02] }
"""

# The samples' campaign: 10 kHz, three data sets, 12 revolutions each (36 samples).
SAMPLES_PLAN = """[[dataset]]
id = 1
speeds_kmh = [60.0]
loads_n = [4020.0]
revolutions = 12
programme = { kind = "steps", levels = [-0.02, 0.02] }
[[dataset]]
id = 2
speeds_kmh = [60.0]
loads_n = [4020.0]
revolutions = 12
programme = { kind = "triangle", amplitude = 0.03, periods = 1.0 }
[[dataset]]
id = 3
speeds_kmh = [30.0]
loads_n = [4020.0]
revolutions = 12
programme = { kind = "constant", slip = 0.05 }
"""


def put(target, name, data):
    if isinstance(data, str):
        data = data.encode()
    path = CORPUS / target / f"seed-{name}"
    path.write_bytes(data)


def run(cmd):
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True, stdout=subprocess.DEVNULL)


def flip_bytes(data, rng, n, lo=0, hi=None):
    """`data` with `n` bytes in [lo, hi) set to random values."""
    b = bytearray(data)
    hi = len(b) if hi is None else hi
    for _ in range(n):
        b[rng.randrange(lo, hi)] = rng.randrange(256)
    return bytes(b)


def mdf4_seeds():
    """MDF4: the small public test files (issue 9, Deliver 6), whole, with flipped bytes and cut
    (their own random stream, so the other targets' seeds do not change)."""
    rng = random.Random(SEED + 6)
    for f in ["peak_simple.mf4", "peak_all_datatypes_test.mf4", "peak_asammdf_dimensional_demo.mf4",
              "mdf4rs_29-bit-wwh-obd.MF4", "mdf4rs_sample_with_hl.mf4"]:
        m = (DATA / "real" / "mdf4" / f).read_bytes()
        stem = f.rsplit(".", 1)[0]
        put("recording_mdf4", stem, m)
        for i in range(2):
            put("recording_mdf4", f"{stem}_flip_{i}", flip_bytes(m, rng, 6))
        put("recording_mdf4", stem + "_cut", m[: len(m) * 2 // 3])


def varint(n):
    out = bytearray()
    while True:
        byte = n & 0x7F
        n >>= 7
        if n:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def huge_first_page(data):
    """Cause 2: the first page header (thrift compact, right after "PAR1") with an uncompressed
    size of 2^31 - 1; the field is rewritten in place, so the rest of the file is unchanged
    only when the old varint took 5 bytes, else the file is shifted (both are seeds)."""
    assert data[:4] == b"PAR1" and data[4] == 0x15
    i = 5
    while data[i] & 0x80:
        i += 1
    i += 1  # end of field 1 (page type)
    assert data[i] == 0x15
    j = i + 1
    while data[j] & 0x80:
        j += 1
    return data[: i + 1] + varint((2**31 - 1) * 2) + data[j + 1 :]


def csv_with(text, col, value, rows=None):
    """`text` (a CSV) with column `col` set to `value` on `rows` (all data rows if None)."""
    lines = text.split("\n")
    header = lines[0].split(",")
    k = header.index(col)
    for i in range(1, len(lines)):
        if not lines[i] or (rows is not None and i - 1 not in rows):
            continue
        cells = lines[i].split(",")
        if k < len(cells):
            cells[k] = value
            lines[i] = ",".join(cells)
    return "\n".join(lines)


def recordings(cli, work, rng):
    camp = {}
    for fmt in ["csv", "tdms", "parquet"]:
        out = work / f"tiny_{fmt}"
        run([cli, "simulate", "--plan", work / "tiny.toml", "--format", fmt, "--seed", SEED, "--out", out])
        camp[fmt] = out
        for f in sorted(out.glob(f"*.{fmt}")):
            put(f"recording_{fmt}", f.name, f.read_bytes())
    put("manifest", "tiny.toml", (camp["csv"] / "manifest.toml").read_bytes())
    for f in sorted(camp["csv"].glob("*.truth.csv"))[:1]:
        put("recording_csv", f.name, f.read_bytes())  # a truth file given as a recording
    # committed test recordings (the small ones)
    for f in ["np_chunks.csv", "np_chunks.tdms", "garbage.tdms", "np_wf_rig.csv"]:
        put("recording_" + f.rsplit(".", 1)[1], f, (DATA / f).read_bytes())
    mdf4_seeds()
    pq = sorted(camp["parquet"].glob("*.parquet"))[0].read_bytes()
    # cause 1: corrupt Parquet, in the footer and anywhere
    for i in range(4):
        put("recording_parquet", f"footer_flip_{i}", flip_bytes(pq, rng, 3, max(0, len(pq) - 400), len(pq) - 8))
        put("recording_parquet", f"flip_{i}", flip_bytes(pq, rng, 8))
    put("recording_parquet", "truncated", pq[: len(pq) // 2] + pq[-8:])
    # cause 2: a page that declares 2^31 - 1 bytes
    put("recording_parquet", "huge_page", huge_first_page(pq))
    td = sorted(camp["tdms"].glob("*.tdms"))[0].read_bytes()
    for i in range(4):
        put("recording_tdms", f"flip_{i}", flip_bytes(td, rng, 4, 0, min(len(td), 2000)))
    # TDMS: a lead-in whose segment length and raw-data offset are 2^64 - 1
    put("recording_tdms", "lead_in_max", td[:12] + b"\xff" * 16 + td[28:])
    csv = sorted(camp["csv"].glob("ds*.csv"))
    csv = [f for f in csv if not f.name.endswith(".truth.csv")][0].read_text()
    # cause 11: a gap of 1e9 s, a slip channel and ax_g at 1e308
    lines = csv.split("\n")
    t0 = lines[10].split(",")
    gap = lines[:11] + [",".join([repr(float(c) + 1e9) if k == 0 else c for k, c in enumerate(l.split(","))])
                        for l in lines[11:] if l]
    put("recording_csv", "gap_1e9_s", "\n".join(gap) + "\n")
    put("recording_csv", "slip_1e308", csv_with(csv, "slip", "1e308", rows=set(range(0, 400, 2))))
    put("recording_csv", "ax_1e308", csv_with(csv, "ax_g", "1e308", rows={5}))
    put("recording_csv", "ax_1e400", csv_with(csv, "ax_g", "1e400", rows={5}))
    # cause 13: control bytes in cells and in the header
    put("recording_csv", "cr_nul_vt_cell", csv_with(csv, "az_g", "1\r2\x003\x0b", rows={3}))
    put("recording_csv", "control_header", csv.replace("ay_g", "ay\x00\r\x0b_g", 1))
    put("recording_csv", "bom_crlf", "\ufeff" + csv.replace("\n", "\r\n"))
    put("recording_csv", "header_only", lines[0] + "\n")
    put("recording_csv", "t_not_increasing", "\n".join(lines[:5] + [lines[3]] + lines[5:40]))
    del t0
    for f in sorted((camp["csv"]).glob("ds*.csv"))[:1]:
        put("recording_lvm", "csv_as_lvm", f.read_bytes())
    put("recording_lvm", "header", "LabVIEW Measurement\t\nWriter_Version\t2\nSeparator\tTab\n***End_of_Header***\t\n"
        "Channels\t2\nSamples\t3\t3\nX_Value\tax_g\taz_g\n0\t1\t2\n0.0001\t1\t2\n")
    return camp


def samples(cli, work, rng):
    out = work / "samples_camp"
    run([cli, "simulate", "--plan", work / "samples.toml", "--seed", SEED, "--out", out])
    made = {}
    for ext in ["csv", "parquet"]:
        for feat in [False, True]:
            p = work / f"samples{'_features' if feat else ''}.{ext}"
            run([cli, "preprocess", out, "--out", p] + (["--features"] if feat else []))
            put(f"samples_{ext}", p.name, p.read_bytes())
            made[(ext, feat)] = p
    put("samples_csv", "sidecar_absent", made[("csv", False)].read_bytes())
    for f in ["panic_negative_chunk.parquet", "panic_not_implemented.parquet", "panic_range_end.parquet",
              "panic_subtract_overflow.parquet", "samples_53.parquet"]:
        put("samples_parquet", f, (DATA / "hostile" / f).read_bytes())  # cause 1
    pq = made[("parquet", False)].read_bytes()
    for i in range(3):
        put("samples_parquet", f"flip_{i}", flip_bytes(pq, rng, 6))
    put("samples_parquet", "huge_page", huge_first_page(pq))  # cause 2
    text = made[("csv", False)].read_text()
    put("samples_csv", "slip_1e308", csv_with(text, "slip", "1e308"))  # cause 5
    put("samples_csv", "slip_1e19_one_row", csv_with(text, "slip", "1e19", rows={4}))
    put("samples_csv", "slip_below_minus_1", csv_with(text, "slip", "-1.5", rows={2}))
    header = text.split("\n", 1)[0].split(",")
    az = [c for c in header if c.startswith("az")]
    t = text
    for c in az:
        t = csv_with(t, c, "1e308")
    put("samples_csv", "az_1e308", t)  # cause 6
    head, rest = text.split("\n", 1)
    put("samples_csv", "duplicate_run_column", head + ",run\n" + "\n".join(l + ",x" for l in rest.split("\n") if l) + "\n")
    put("samples_csv", "control_bytes", csv_with(text, "run", "a\rb\x00c\x0b", rows={1}))  # cause 13
    return made


def models(cli, work, made, rng):
    for reg, sets in [("rf", ["trees=5"]), ("gbm", ["trees=5"]), ("svr", []), ("ann", ["stepmax=2000"])]:
        for inputs in ["az", "features"]:
            p = work / f"model_{reg}_{inputs}.json"
            cmd = [cli, "train", "--samples", made[("csv", True)], "--model", reg, "--inputs", inputs,
                   "--seed", SEED, "--out", p]
            for s in sets:
                cmd += ["--set", s]
            try:
                run(cmd)
            except subprocess.CalledProcessError:
                print(f"  (train {reg} {inputs} failed; no seed)")
                continue
            put("model", p.name, p.read_bytes())
    for m in ["ann", "gbm", "rf", "svr"]:
        put("model", f"hostile_{m}.json", (DATA / "hostile" / f"model_{m}.json").read_bytes())
    load = lambda m: json.loads((DATA / "hostile" / f"model_{m}.json").read_text())
    dump = lambda d: json.dumps(d)
    # cause 3: ANN layer sizes
    d = load("ann")
    layers = d["fitted"]["ann"]["layers"]
    d["fitted"]["ann"]["layers"] = [20, 0, 1]
    put("model", "ann_layer_0", dump(d))
    # [20, h + 2^63, ..] gives the same weight count as [20, h, ..] modulo 2^64
    w = sum((a + 1) * b for a, b in zip(layers, layers[1:]))
    d["fitted"]["ann"]["layers"] = [20, 2**63 + 10, 5, 1] if layers == [20, 10, 5, 1] else layers
    put("model", "ann_layers_wrap", dump(d))
    d["fitted"]["ann"]["layers"] = layers
    d["fitted"]["ann"]["weights"] = d["fitted"]["ann"]["weights"][: w - 1]
    put("model", "ann_weight_count", dump(d))
    d = load("ann")
    d["fitted"]["ann"]["weights"][3] = 1e308
    put("model", "ann_weight_1e308", dump(d))
    # cause 4: absurd values
    d = load("rf")
    d["fitted"]["rf"]["trees"] = []
    put("model", "rf_no_trees", dump(d))
    d = load("rf")
    d["fitted"]["rf"]["trees"][0]["nodes"][3][4] = 1e308
    put("model", "rf_leaf_1e308", dump(d))
    d = load("rf")
    d["fitted"]["rf"]["trees"][0]["nodes"][0][2] = 99
    put("model", "rf_bad_link", dump(d))
    d["fitted"]["rf"]["trees"][0]["nodes"][0][2] = 0
    put("model", "rf_self_link", dump(d))
    d = load("svr")
    d["fitted"]["svr"]["params"]["gamma"] = -1000.0
    put("model", "svr_gamma_minus_1000", dump(d))
    d = load("svr")
    d["fitted"]["svr"]["y_scale"] = 1e308
    put("model", "svr_y_scale_1e308", dump(d))
    d = load("svr")
    d["fitted"]["svr"]["coef"][0] = 1e308
    put("model", "svr_coef_1e308", dump(d))
    d = load("gbm")
    d["fitted"]["gbm"]["init"] = None
    put("model", "gbm_init_null", dump(d))  # cause 5: what a 1e308 training set wrote
    d = load("gbm")
    d["scaler"]["min"][0], d["scaler"]["max"][0] = 5.0, -5.0
    put("model", "scaler_min_above_max", dump(d))
    d = load("gbm")
    d["format_version"] = 99
    put("model", "format_version_99", dump(d))
    put("model", "control_bytes", b'{"format_version": 2, "regressor": "a\\r\\u0000b\x0b"}')


def plans(work):
    for f in sorted((ROOT / "crates" / "slipsense" / "src" / "sim").glob("*.toml")):
        put("plan", f.name, f.read_bytes())
    put("plan", "tiny.toml", TINY_PLAN)
    put("plan", "samples.toml", SAMPLES_PLAN)
    one = lambda extra: f"[[dataset]]\nid = 1\nloads_n = [4020.0]\n{extra}\nprogramme = {{ kind = \"constant\", slip = 0.01 }}\n"
    # cause 7: plans within the ranges whose cost is absurd
    put("plan", "speed_1e-9", one("speeds_kmh = [1e-9]\nrevolutions = 1"))
    put("plan", "daq_1e6_3600s", "daq_hz = 1e6\n" + one("speeds_kmh = [60.0]\nduration_s = 3600.0"))
    put("plan", "1e6_revs_1mhz", "daq_hz = 1e6\n" + one("speeds_kmh = [60.0]\nrevolutions_per_run = 1000000"))
    put("plan", "1e7_revs", one("speeds_kmh = [60.0]\nrevolutions = 10000000"))
    put("plan", "3600s_10khz", one("speeds_kmh = [60.0]\nduration_s = 3600.0"))
    # cause 8: a data set id the manifest refuses
    put("plan", "id_255", one("speeds_kmh = [60.0]\nrevolutions = 10").replace("id = 1", "id = 255"))
    # cause 10: 200 x 200 runs
    speeds = ", ".join(f"{1 + i * 0.5}" for i in range(200))
    loads = ", ".join(f"{1000 + i * 10}.0" for i in range(200))
    put("plan", "200x200_runs", f"[[dataset]]\nid = 1\nspeeds_kmh = [{speeds}]\nloads_n = [{loads}]\n"
        "revolutions_per_run = 1\nprogramme = { kind = \"constant\", slip = 0.01 }\n")
    # cause 11: four misalignment angles
    put("plan", "misalignment_4", "[sensor]\nmisalignment_deg = [0.1, 0.2, 0.3, 0.4]\n" + one("speeds_kmh = [60.0]\nrevolutions = 1"))
    # cause 13: control bytes and huge numbers
    put("plan", "control_bytes", "daq_hz = \"1\r2\x003\x0b\"\n")
    put("plan", "daq_1e308", "daq_hz = 1e308\n")
    put("plan", "speed_1e308", one("speeds_kmh = [1e308]\nrevolutions = 1"))


def manifests():
    run_ = lambda f, ds=1, vx="60.0", fz="4020.0": f'[[run]]\nfile = "{f}"\ndataset = {ds}\nvx_kmh = {vx}\nfz_n = {fz}\n'
    # cause 10: many runs (5000; the issue's 60 000 is 4.8 MB, too big for a fuzzer's seed)
    put("manifest", "5000_runs", "".join(run_(f"r{i}.csv") for i in range(5000)))
    put("manifest", "listed_twice", run_("a.csv") + run_("b.csv") + run_("a.csv"))
    put("manifest", "dataset_255", run_("a.csv", ds=255))
    put("manifest", "vx_1e308", run_("a.csv", vx="1e308"))
    put("manifest", "vx_nan", run_("a.csv", vx="nan"))
    put("manifest", "control_bytes", run_("a\\r\\u0000b\\u000b.csv") + "x = \"\r\x00\x0b\"\n")
    put("manifest", "empty", "")


def channel_maps():
    put("channel_map", "np_mapped.toml", (DATA / "np_mapped.toml").read_bytes())
    put("channel_map", "identity", "[channels]\nt_s = \"t_s\"\n")
    put("channel_map", "scale_1e308", "[scale]\naz_g = 1e308\n")
    put("channel_map", "scale_0", "[scale]\naz_g = 0.0\n")
    put("channel_map", "two_for_one", "[channels]\nax_g = \"az_g\"\n")
    put("channel_map", "unknown", "[channels]\nwheel = \"x\"\n")
    put("channel_map", "control_bytes", "[channels]\naz_g = \"a\\r\\u0000b\\u000b\"\n\x0b\r")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--slipsense", help="the slipsense binary (default: cargo build it)")
    args = ap.parse_args()
    print(f"seed {SEED}")
    rng = random.Random(SEED)
    cli = args.slipsense
    if cli is None:
        run(["cargo", "build", "-q", "-p", "slipsense-cli", "--manifest-path", ROOT / "Cargo.toml"])
        target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
        cli = target / "debug" / "slipsense"
    for t in TARGETS:
        (CORPUS / t).mkdir(parents=True, exist_ok=True)
        for old in (CORPUS / t).glob("seed-*"):
            old.unlink()
    with tempfile.TemporaryDirectory() as w:
        work = Path(w)
        (work / "tiny.toml").write_text(TINY_PLAN)
        (work / "samples.toml").write_text(SAMPLES_PLAN)
        recordings(cli, work, rng)
        made = samples(cli, work, rng)
        models(cli, work, made, rng)
    plans(None)
    manifests()
    channel_maps()
    for t in TARGETS:
        n = len(list((CORPUS / t).glob("seed-*")))
        print(f"{t}: {n} seeds")


if __name__ == "__main__":
    sys.exit(main())
