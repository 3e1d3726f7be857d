#!/usr/bin/env python3
"""GBM fit benchmark, Python side of bench/gbm.sh: scikit-learn and LightGBM on the same rows.

    gbm_bench.py DATA.csv [--trees 4295] [--threads 1,2] [--repeat 1] [--pred PRED.csv]
                 [--skip-sklearn]

DATA.csv has a header x..,y (all columns but the last are inputs). Both reference models get
slipsense's GBM semantics (METHOD.md 5, R gbm): 4 leaves grown best-first, >= 10 rows per
leaf, learning rate 0.1, no subsampling.

- scikit-learn GradientBoostingRegressor(max_leaf_nodes=4, max_depth=None,
  min_samples_leaf=10, learning_rate=0.1, subsample=1): exact (every midpoint a candidate),
  single-threaded whatever the thread count (it has no n_jobs).
- LightGBM LGBMRegressor(num_leaves=4, min_child_samples=10, learning_rate=0.1,
  min_child_weight=0, min_split_gain=0, reg_lambda=0), histogram-based, in two modes:
  - "lightgbm" (default bins): max_bin=255, LightGBM's default; inexact (a cut can only sit on
    one of 254 bin edges per input), the speed to match;
  - "lightgbm_exact": max_bin=n_rows+1, min_data_in_bin=1, one bin per distinct value: it sees
    the same partitions, but its cut is a bin edge, not a midpoint, so test predictions can
    differ where a row falls between.

With --pred (slipsense's training predictions) it also prints each model's max |difference|
from slipsense's training predictions, as a check that all three fit the same model.
One JSON line per (implementation, thread count): the least wall time ("seconds") and the least
CPU time of the process, all threads ("cpu_seconds"), over --repeat fits.
"""
import argparse
import json
import time

import numpy as np
import pandas as pd


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data")
    ap.add_argument("--trees", type=int, default=4295)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--pred", default=None)
    ap.add_argument("--skip-sklearn", action="store_true")
    a = ap.parse_args()

    df = pd.read_csv(a.data)
    x = df.iloc[:, :-1].to_numpy(dtype=np.float64)
    y = df.iloc[:, -1].to_numpy(dtype=np.float64)
    ours = pd.read_csv(a.pred)["pred"].to_numpy() if a.pred else None
    threads = [int(t) for t in a.threads.split(",")]

    def report(name, t, secs, cpu, pred):
        rec = {"impl": name, "threads": t, "seconds": round(secs, 4), "cpu_seconds": round(cpu, 4),
               "ms_per_tree": round(1e3 * secs / a.trees, 4), "rows": x.shape[0],
               "inputs": x.shape[1], "trees": a.trees,
               "train_rmse": float(np.sqrt(np.mean((pred - y) ** 2)))}
        if ours is not None:
            rec["max_abs_diff_vs_slipsense"] = float(np.max(np.abs(pred - ours)))
        print(json.dumps(rec), flush=True)

    from threadpoolctl import threadpool_limits

    if not a.skip_sklearn:
        from sklearn.ensemble import GradientBoostingRegressor
        for t in threads:
            best, cpu, pred = np.inf, np.inf, None
            for _ in range(a.repeat):
                m = GradientBoostingRegressor(
                    n_estimators=a.trees, max_leaf_nodes=4, max_depth=None, min_samples_leaf=10,
                    learning_rate=0.1, subsample=1.0, loss="squared_error", random_state=0)
                with threadpool_limits(limits=t):
                    t0, c0 = time.perf_counter(), time.process_time()
                    m.fit(x, y)
                    best = min(best, time.perf_counter() - t0)
                    cpu = min(cpu, time.process_time() - c0)
                pred = m.predict(x)
            report("sklearn", t, best, cpu, pred)

    import lightgbm as lgb
    modes = [("lightgbm", dict(max_bin=255)),
             ("lightgbm_exact", dict(max_bin=x.shape[0] + 1, min_data_in_bin=1))]
    for name, bins in modes:
        for t in threads:
            best, cpu, pred = np.inf, np.inf, None
            for _ in range(a.repeat):
                m = lgb.LGBMRegressor(
                    n_estimators=a.trees, num_leaves=4, max_depth=-1, min_child_samples=10,
                    learning_rate=0.1, min_child_weight=0.0, min_split_gain=0.0, reg_lambda=0.0,
                    reg_alpha=0.0, subsample=1.0, colsample_bytree=1.0, n_jobs=t,
                    force_col_wise=True, verbose=-1, **bins)
                t0, c0 = time.perf_counter(), time.process_time()
                m.fit(x, y)
                best = min(best, time.perf_counter() - t0)
                cpu = min(cpu, time.process_time() - c0)
                pred = m.predict(x)
            report(name, t, best, cpu, pred)


if __name__ == "__main__":
    main()
