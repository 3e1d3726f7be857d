#!/usr/bin/env python3
"""Rebuild the hand-built TDMS fixtures of npTDMS's own tests and the npTDMS reading of every
TDMS test file (issue 9, "Real third-party files as tests").

    python3 -m venv bench/.venv-tdms && bench/.venv-tdms/bin/pip install nptdms numpy pytest hypothesis
    git -C NPTDMS_MIRROR archive 824119ee0a99db33a8a442e38c8a4fd9a0d4f6de | tar -x -C /tmp/nptdms-src
    bench/.venv-tdms/bin/python bench/tdms_fixtures.py /tmp/nptdms-src crates/slipsense/tests/data/real/tdms

1. Runs npTDMS's tests `test_daqmx.py` and `test_tdms_file.py` (from the source tree given) under
   pytest with `GeneratedFile._get_contents` wrapped, and saves the bytes each test builds by hand
   as `OUT/built/<module>__<test>.tdms` (identical files once; at most two files per test, so
   hypothesis-driven tests do not flood the folder). Nothing is re-created with npTDMS's writer:
   these are the byte strings of npTDMS's tests.
2. Writes `NAME.json` beside every `.tdms` under OUT (the fetched real files too): what npTDMS
   (the source tree given) reads, as `tests/tdms_real.rs` compares it. Long channels keep their
   first and last 20 values, their count and the sequential float64 sum of all values.
"""

import hashlib
import json
import logging
import math
import os
import re
import sys

import numpy as np

HEAD = 20


def main():
    src, out = sys.argv[1], sys.argv[2]
    sys.path.insert(0, src)
    built = os.path.join(out, "built")
    os.makedirs(built, exist_ok=True)
    build_fixtures(src, built)
    for root, _, files in os.walk(out):
        for f in sorted(files):
            if f.endswith(".tdms"):
                p = os.path.join(root, f)
                with open(p[:-5] + ".json", "w") as fh:
                    json.dump(reading(p), fh, indent=1, sort_keys=True)
                    fh.write("\n")


def build_fixtures(src, built):
    import pytest
    from nptdms.test import util

    seen = {}
    per_test = {}
    original = util.GeneratedFile._get_contents

    class Recorder:
        current = None

        @pytest.hookimpl(hookwrapper=True)
        def pytest_runtest_call(self, item):
            Recorder.current = item
            yield
            Recorder.current = None

    def recording(self):
        data = original(self)
        item = Recorder.current
        if item is None or len(data) == 0:
            return data
        digest = hashlib.sha256(data).hexdigest()
        if digest in seen:
            return data
        module = os.path.basename(str(item.fspath))[:-3].replace("test_", "")
        param = getattr(item, "callspec", None)
        # A scenario parameter names the file; other parameters repeat the same bytes.
        name = item.originalname
        if param is not None and re.fullmatch(r"[a-z_0-9]+", param.id or ""):
            name = f"{name}__{param.id}"
        key = f"{module}__{name}"
        k = per_test.get(key, 0)
        if k >= 2:
            return data
        per_test[key] = k + 1
        fname = key + ("" if k == 0 else f"_{k + 1}") + ".tdms"
        seen[digest] = fname
        with open(os.path.join(built, fname), "wb") as fh:
            fh.write(data)
        return data

    util.GeneratedFile._get_contents = recording
    tests = [os.path.join(src, "nptdms", "test", t) for t in ("test_daqmx.py", "test_tdms_file.py")]
    pytest.main(["-q", "-c", os.devnull, "--rootdir", src, "-p", "no:cacheprovider", "--hypothesis-seed=0", *tests], plugins=[Recorder()])
    util.GeneratedFile._get_contents = original


def number(v):
    v = float(v)
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def value(v):
    from nptdms.timestamp import TdmsTimestamp

    if isinstance(v, TdmsTimestamp):
        return {"seconds": int(v.seconds), "fractions": int(v.second_fractions)}
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return number(v)
    if isinstance(v, str):
        return v
    return repr(v)


def summary(values):
    n = len(values)
    out = {"len": n}
    if set(values.dtype.names or ()) == {"seconds", "second_fractions"}:
        pairs = [[int(s), int(f)] for s, f in zip(values["seconds"], values["second_fractions"])]
        out["timestamps"] = pairs if n <= 2 * HEAD else pairs[:HEAD] + pairs[-HEAD:]
        return out
    if values.dtype.kind in "iufb":
        f = values.astype(np.float64)
        vals = [number(x) for x in f]
        if n > 2 * HEAD:
            out["head"], out["tail"] = vals[:HEAD], vals[-HEAD:]
            s = 0.0
            for x in f:
                s += float(x)
            out["sum"] = number(s)
        else:
            out["values"] = vals
        return out
    if values.dtype.kind in "OU":
        vals = [value(x) for x in values]
        out["strings"] = vals if n <= 2 * HEAD else vals[:HEAD] + vals[-HEAD:]
        return out
    out["unsupported"] = str(values.dtype)
    return out


def reading(path):
    from nptdms import TdmsFile

    warnings = []

    class Collect(logging.Handler):
        def emit(self, record):
            warnings.append(record.getMessage())

    handler = Collect(level=logging.WARNING)
    logging.getLogger("nptdms").addHandler(handler)
    ref = {"file": os.path.basename(path)}
    try:
        f = TdmsFile.read(path, raw_timestamps=True)
        ref["properties"] = {k: value(v) for k, v in f.properties.items()}
        groups = []
        for g in f.groups():
            chans = []
            for c in g.channels():
                ch = {"name": c.name, "properties": {k: value(v) for k, v in c.properties.items()}}
                try:
                    data = c[:]
                    ch["dtype"] = str(data.dtype)
                    ch["data"] = summary(data)
                    raw = c.raw_data
                    if raw.dtype != data.dtype or not np.array_equal(raw, data):
                        ch["raw"] = summary(raw)
                except Exception as e:  # npTDMS refuses this channel
                    ch["error"] = f"{type(e).__name__}: {e}"
                try:
                    scalers = c.raw_scaler_data
                    if scalers:
                        ch["raw_scalers"] = {str(k): summary(v) for k, v in scalers.items()}
                except Exception:
                    pass
                try:
                    ch["time_track"] = summary(c.time_track())
                except Exception:
                    ch["time_track"] = None
                chans.append(ch)
            groups.append({"name": g.name, "properties": {k: value(v) for k, v in g.properties.items()},
                           "channels": chans})
        ref["groups"] = groups
        ref["error"] = None
    except Exception as e:
        ref["error"] = f"{type(e).__name__}: {e}"
    logging.getLogger("nptdms").removeHandler(handler)
    ref["warnings"] = warnings
    return ref


if __name__ == "__main__":
    main()
