"""examples/fleet_dask.py on a dask.distributed LocalCluster over a few small recordings: the
samples and predictions it writes equal the CLI's `preprocess` and `predict` on the same files.
Skipped when dask.distributed is not installed (CI installs only the package's test needs)."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import slipsense as ss

from conftest import REPO

pytestmark = pytest.mark.skipif(importlib.util.find_spec("distributed") is None, reason="dask.distributed not installed")


def test_fleet_dask_equals_the_cli(campaign, samples, cli, tmp_path):
    from dask.distributed import Client, LocalCluster

    sys.path.insert(0, str(REPO / "examples"))
    import fleet_dask

    files = fleet_dask.recordings(campaign)
    assert len(files) == 3
    # the files alone, no manifest: nominal speed and load from the rig channels
    fleet = tmp_path / "fleet"
    fleet.mkdir()
    for f in files:
        (fleet / f.name).write_bytes(f.read_bytes())
    model = tmp_path / "m.json"
    ss.train(samples, model="gbm", trees=100).save(model)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, Client(cluster) as client:
        done = fleet_dask.run_fleet(fleet, model, tmp_path / "out", client)
    assert sorted(done["run"]) == sorted(f.stem for f in files)

    cli("preprocess", *sorted(fleet.iterdir()), "--out", tmp_path / "s.csv")
    cli("predict", "--model", model, "--samples", tmp_path / "s.csv", "--out", tmp_path / "p.csv")
    ref = ss.read_samples(tmp_path / "s.csv")
    got = pd.concat([ss.read_samples(p) for p in sorted((tmp_path / "out" / "samples").glob("run=*/part-0.parquet"))])
    key = ["run", "revolution"]
    ref, got = ref.sort_values(key).reset_index(drop=True), got.sort_values(key).reset_index(drop=True)
    assert list(got.columns) == list(ref.columns)
    for c in ref.columns:
        if c != "run":
            np.testing.assert_array_equal(got[c].astype("float64").to_numpy(), ref[c].astype("float64").to_numpy(), c)
    parts = sorted((tmp_path / "out" / "predictions").glob("run=*/part-0.parquet"))
    pred = pd.concat([pd.read_parquet(p) for p in parts]).sort_values(key).reset_index(drop=True)
    ref_pred = pd.read_csv(tmp_path / "p.csv", engine="python").sort_values(key).reset_index(drop=True)
    np.testing.assert_array_equal(pred["slip_pred"].to_numpy(), ref_pred["slip_pred"].to_numpy())
