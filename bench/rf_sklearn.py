#!/usr/bin/env python3
"""scikit-learn's random forest on the regression fixture, for comparison with slipsense's RF
(R randomForest semantics) and R's own figure (r_anchor.json: mean test NRMS 9.99 % over seeds 1..5).

    rf_sklearn.py [DATA_DIR]      (default crates/slipsense/tests/data)

RandomForestRegressor(n_estimators=50, max_features=1/3, min_samples_split=6): bootstrap of n
rows, floor(p/3) = 6 of the 20 inputs per node, a node with <= 5 rows is not split (that is
randomForest's nodesize = 5). NRMS = 100 * RMSE / (max(y) - min(y)) on regression_test.csv.
Prints the NRMS of each of the seeds 1..10 and their mean.
"""
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.ensemble import RandomForestRegressor


def main():
    d = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent / "crates/slipsense/tests/data"
    tr = pd.read_csv(d / "regression_train.csv")
    te = pd.read_csv(d / "regression_test.csv")
    x, y = tr.drop(columns="y").to_numpy(), tr["y"].to_numpy()
    xt, yt = te.drop(columns="y").to_numpy(), te["y"].to_numpy()
    runs = []
    for seed in range(1, 11):
        m = RandomForestRegressor(n_estimators=50, max_features=1 / 3, min_samples_split=6,
                                  random_state=seed, n_jobs=1).fit(x, y)
        rmse = np.sqrt(np.mean((m.predict(xt) - yt) ** 2))
        runs.append(100 * rmse / (yt.max() - yt.min()))
    print(json.dumps({"impl": "sklearn RandomForestRegressor", "seeds": list(range(1, 11)),
                      "test_nrms_percent": [round(r, 3) for r in runs],
                      "mean": round(float(np.mean(runs)), 4)}))


if __name__ == "__main__":
    main()
