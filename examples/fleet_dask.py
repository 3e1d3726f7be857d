"""A fleet's recordings on Dask's distributed scheduler (issue 11, "Past one machine"): one task
per recording file, each running slipsense's `preprocess` and a model's `predict` on a worker,
written as a Parquet dataset partitioned by run (`run=NAME/part-0.parquet`, one samples file of
slipsense's schema per run, with the config in its metadata, plus a `slip_pred` column in
`predictions/run=NAME/part-0.parquet`). slipsense builds no scheduler: Dask places the tasks;
each task releases the GIL, so a worker's threads run in parallel.

    python examples/fleet_dask.py RECORDINGS_DIR MODEL.json OUT_DIR [--workers N]

The same pattern on Spark: `df.mapInPandas(per_file, schema)` over a DataFrame of file paths,
where `per_file` calls `slipsense.preprocess(path)` and `model.predict(samples)` for each path
of its batch and yields the samples with `slip_pred` (see the README's "From Python")."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import List

import pandas as pd

import slipsense as ss

RECORDING_SUFFIXES = (".csv", ".tdms", ".parquet", ".lvm")


def recordings(folder: Path) -> List[Path]:
    """The recording files of a folder (not truth files, samples or manifests), sorted."""
    return sorted(p for p in folder.iterdir() if p.suffix.lower() in RECORDING_SUFFIXES and ".truth." not in p.name)


def per_file(path: str, model_path: str, out: str) -> dict:
    """One task: pre-process one recording, predict its revolutions, write its partitions."""
    samples = ss.preprocess(path)
    model = ss.load_model(model_path)
    pred = model.predict(samples)
    run = samples["run"].iloc[0]
    part = Path(out) / "samples" / f"run={run}"
    part.mkdir(parents=True, exist_ok=True)
    ss.write_samples(samples, part / "part-0.parquet")
    preds = samples[["run", "dataset", "revolution", "t_s", "slip"]].assign(slip_pred=pred)
    ppart = Path(out) / "predictions" / f"run={run}"
    ppart.mkdir(parents=True, exist_ok=True)
    preds.to_parquet(ppart / "part-0.parquet", index=False)
    return {"file": os.fspath(path), "run": run, "revolutions": len(samples)}


def run_fleet(folder: Path, model_path: Path, out: Path, client) -> pd.DataFrame:
    """Submit one task per recording to `client` (a dask.distributed Client) and gather."""
    files = [os.fspath(p) for p in recordings(folder)]
    futures = client.map(per_file, files, model_path=os.fspath(model_path), out=os.fspath(out), pure=False)
    return pd.DataFrame(client.gather(futures))


def main() -> None:
    from dask.distributed import Client, LocalCluster

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("recordings", type=Path)
    ap.add_argument("model", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    with LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
        done = run_fleet(a.recordings, a.model, a.out, client)
    print(f"{len(done)} recordings, {done['revolutions'].sum()} revolutions, written to {a.out}")


if __name__ == "__main__":
    main()
