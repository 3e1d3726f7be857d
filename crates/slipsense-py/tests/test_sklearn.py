"""scikit-learn conventions (issue 11): check_estimator, Pipeline, and cross_val_score with
cv10's folds and an NRMS scorer giving cv10.csv's per-fold NRMS."""

import numpy as np
import pytest
from sklearn.model_selection import GridSearchCV, cross_val_score
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import FunctionTransformer
from sklearn.utils.estimator_checks import parametrize_with_checks

import slipsense as ss
from slipsense.sklearn import ANNRegressor, GBMRegressor, RFRegressor, SVRRegressor, cv10_folds, nrms_scorer

AZ = [f"az_{k:02d}" for k in range(20)]

#: Checks an estimator cannot pass, with the reason: none (all 52 of scikit-learn 1.9's
#: checks pass for each). GBM is checked with min_obs=2: the paper's min_obs=10 refuses
#: the checks' 10-20 row sets ("too few rows"), as R gbm does.
EXPECTED_FAILED = {}


@parametrize_with_checks(
    [ANNRegressor(stepmax=200), GBMRegressor(trees=20, min_obs=2), RFRegressor(trees=10), SVRRegressor()],
    expected_failed_checks=lambda est: EXPECTED_FAILED,
)
def test_check_estimator(estimator, check):
    check(estimator)


@pytest.mark.parametrize(
    "est,regressor,sets",
    [(GBMRegressor(trees=200), "gbm", {"trees": 200}), (SVRRegressor(), "svr", None)],
)
def test_cross_val_score_with_cv10_folds_gives_cv10_csv(samples, est, regressor, sets):
    seed = 5
    X, y = samples[AZ].to_numpy(), samples["slip"].to_numpy()
    folds = cv10_folds(samples, seed=seed)
    assert len(folds) == 10 and sorted(np.concatenate([te for _, te in folds])) == list(range(len(y)))
    scores = -cross_val_score(est, X, y, cv=folds, scoring=nrms_scorer)
    table = ss.evaluate(samples, protocol="cv10", regressors=[regressor], inputs=["az"], seed=seed, set=sets)
    assert list(table["fold"]) == list(range(1, 11))
    np.testing.assert_allclose(scores, table["nrms_pct"].to_numpy(), rtol=0, atol=1e-12)


def test_pipeline_and_grid_search(samples):
    X, y = samples[AZ].to_numpy(), samples["slip"].to_numpy()
    pipe = Pipeline([("neg", FunctionTransformer(lambda a: -a)), ("rf", RFRegressor(trees=20))])
    pipe.fit(X, y)
    # min-max scaling inside: a sign flip of the inputs changes nothing for the forest's splits' order
    assert np.sqrt(np.mean((pipe.predict(X) - y) ** 2)) < 0.01
    grid = GridSearchCV(GBMRegressor(), {"trees": [20, 60]}, cv=3, scoring=nrms_scorer).fit(X, y)
    assert grid.best_params_["trees"] in (20, 60)
    assert GBMRegressor(trees=5).set_params(trees=7).get_params()["trees"] == 7


def test_estimators_apply_trains_scaling(samples):
    # the same rows through train (inputs az) and the estimator: the same predictions
    X, y = samples[AZ].to_numpy(), samples["slip"].to_numpy()
    for model, est, kw in [("svr", SVRRegressor(), {}), ("ann", ANNRegressor(stepmax=500), {"stepmax": 500})]:
        m = ss.train(samples, model=model, inputs="az", seed=ss.DEFAULT_SEED, **kw)
        np.testing.assert_array_equal(est.fit(X, y).predict(X), m.predict(samples))
