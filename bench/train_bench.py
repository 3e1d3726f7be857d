#!/usr/bin/env python3
"""Peer side of bench/train.sh: the fit call alone of the tool a user would otherwise pick, on
the very rows `slipsense train` is given (a samples CSV), in this process.

    train_bench.py SAMPLES.csv --inputs ax,ay,az [--rows N] [--repeat R] [--only svr,lightgbm,gbr]

- svr: scikit-learn's SVR (libsvm, as e1071) with slipsense's settings (METHOD.md 5): inputs and
  target z-scored with the sample sd, as e1071 scales them; RBF gamma 0.0312, C 32, epsilon 0.1,
  tol 0.001, a 40 MB cache, shrinking on. Times `fit` only.
- lightgbm: LightGBM's default-bin fit (max_bin 255) with gbm's semantics (4 leaves, >= 10 rows
  a leaf, learning rate 0.1, 4295 trees, no subsampling), n_jobs 2. Times `fit` only.
- gbr: scikit-learn's GradientBoostingRegressor with the same semantics (exact, one thread).
Rows: the samples' first N rows (all by default), inputs as `--inputs` names them (the window
columns ax_00.., ay_00.., az_00..), target `slip`. One JSON line per tool: the least wall and
CPU seconds over the repeats.
"""
import argparse
import json
import time

import numpy as np
import pandas as pd


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("samples")
    ap.add_argument("--inputs", default="ax,ay,az")
    ap.add_argument("--rows", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", default="svr,lightgbm,gbr")
    a = ap.parse_args()

    df = pd.read_csv(a.samples)
    if a.rows:
        df = df.iloc[: a.rows]
    cols = [c for axis in a.inputs.split(",") for c in df.columns if c.startswith(axis + "_")]
    x = df[cols].to_numpy(dtype=np.float64)
    y = df["slip"].to_numpy(dtype=np.float64)

    def timed(name, make, x, y, **extra):
        best, cpu = np.inf, np.inf
        for _ in range(a.repeat):
            m = make()
            t0, c0 = time.perf_counter(), time.process_time()
            m.fit(x, y)
            best = min(best, time.perf_counter() - t0)
            cpu = min(cpu, time.process_time() - c0)
        print(json.dumps({"impl": name, "rows": x.shape[0], "inputs": x.shape[1],
                          "seconds": round(best, 4), "cpu_seconds": round(cpu, 4), **extra}),
              flush=True)

    only = a.only.split(",")
    if "svr" in only:
        from sklearn.svm import SVR
        xs = (x - x.mean(0)) / np.where(x.std(0, ddof=1) > 0, x.std(0, ddof=1), 1.0)
        ys = (y - y.mean()) / y.std(ddof=1)
        timed("sklearn_svr",
              lambda: SVR(kernel="rbf", gamma=0.0312, C=32.0, epsilon=0.1, tol=1e-3,
                          cache_size=40, shrinking=True), xs, ys)
    if "lightgbm" in only:
        import lightgbm as lgb
        timed("lightgbm_255bins_2threads",
              lambda: lgb.LGBMRegressor(
                  n_estimators=4295, num_leaves=4, max_depth=-1, min_child_samples=10,
                  learning_rate=0.1, min_child_weight=0.0, min_split_gain=0.0, reg_lambda=0.0,
                  reg_alpha=0.0, subsample=1.0, colsample_bytree=1.0, n_jobs=2,
                  force_col_wise=True, verbose=-1, max_bin=255), x, y)
    if "gbr" in only:
        from sklearn.ensemble import GradientBoostingRegressor
        timed("sklearn_gbr",
              lambda: GradientBoostingRegressor(
                  n_estimators=4295, max_leaf_nodes=4, max_depth=None, min_samples_leaf=10,
                  learning_rate=0.1, subsample=1.0, loss="squared_error", random_state=0), x, y)


if __name__ == "__main__":
    main()
