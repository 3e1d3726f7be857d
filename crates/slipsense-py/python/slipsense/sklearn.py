"""scikit-learn estimators over slipsense's four regressors.

:class:`ANNRegressor`, :class:`GBMRegressor`, :class:`RFRegressor` and :class:`SVRRegressor`
fit any numeric matrix ``X`` with the same input and target scaling as :func:`slipsense.train`
(min-max inputs for ANN and SVR, the target scaling of the ANN), and the same algorithms and
defaults (the paper's hyperparameters; the constructor's keywords are ``--set`` keys). They work
in :class:`sklearn.pipeline.Pipeline`, :func:`sklearn.model_selection.cross_val_score` and
grid searches. :func:`nrms_scorer` scores by the paper's NRMS (lower is better).
"""

from __future__ import annotations

from typing import Optional

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.metrics import make_scorer
from sklearn.utils.validation import check_is_fitted, validate_data

from . import DEFAULT_SEED, _settings
from . import _slipsense as _rs

__all__ = ["ANNRegressor", "GBMRegressor", "RFRegressor", "SVRRegressor", "nrms", "nrms_scorer", "cv10_folds"]


class _Regressor(RegressorMixin, BaseEstimator):
    """The shared fit and predict: the hyperparameters other than ``seed`` and ``progress`` go
    to the library as ``--set`` values (``None``: the paper's default)."""

    _model = ""

    def _sets(self):
        params = self.get_params(deep=False)
        return _settings({k: v for k, v in params.items() if k not in ("seed", "progress") and v is not None})

    def fit(self, X, y):
        """Fit on the rows of ``X`` (n_samples, n_features) and targets ``y``."""
        X, y = validate_data(self, X, y, dtype=np.float64, y_numeric=True, ensure_min_samples=2)
        self._fit = _rs.fit_matrix(
            np.ascontiguousarray(X), np.ascontiguousarray(y, dtype=np.float64), self._model,
            int(self.seed), self._sets(), self.progress,
        )
        self.fit_report_ = self._fit.report
        return self

    def predict(self, X):
        """Predictions for the rows of ``X``."""
        check_is_fitted(self, "fit_report_")
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return self._fit.predict(np.ascontiguousarray(X))

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = False
        return tags

    def __getstate__(self):
        state = self.__dict__.copy()
        if "_fit" in state:
            state["_fit"] = state["_fit"].to_json()
        return state

    def __setstate__(self, state):
        if "_fit" in state:
            state["_fit"] = _rs.MatrixFit.from_json(state["_fit"])
        self.__dict__.update(state)


class ANNRegressor(_Regressor):
    """R neuralnet's feed-forward network trained by Rprop (paper: 10-5 hidden, threshold 0.01,
    stepmax 1e5). ``hidden``: hidden layer sizes (tuple or ``"10,5"``)."""

    _model = "ann"

    def __init__(self, hidden=None, algorithm=None, threshold=None, stepmax=None, init_step=None, eta_plus=None,
                 eta_minus=None, step_min=None, step_max=None, seed=DEFAULT_SEED, progress=None):
        self.hidden = hidden
        self.algorithm = algorithm
        self.threshold = threshold
        self.stepmax = stepmax
        self.init_step = init_step
        self.eta_plus = eta_plus
        self.eta_minus = eta_minus
        self.step_min = step_min
        self.step_max = step_max
        self.seed = seed
        self.progress = progress


class GBMRegressor(_Regressor):
    """R gbm's gradient boosting (paper: 4295 trees of 3 splits, shrinkage 0.1, min_obs 10)."""

    _model = "gbm"

    def __init__(self, trees=None, splits=None, shrinkage=None, min_obs=None, bag_fraction=None,
                 seed=DEFAULT_SEED, progress=None):
        self.trees = trees
        self.splits = splits
        self.shrinkage = shrinkage
        self.min_obs = min_obs
        self.bag_fraction = bag_fraction
        self.seed = seed
        self.progress = progress


class RFRegressor(_Regressor):
    """R randomForest's regression forest (paper: 50 trees, mtry p/3, nodesize 5)."""

    _model = "rf"

    def __init__(self, trees=None, mtry=None, nodesize=None, seed=DEFAULT_SEED, progress=None):
        self.trees = trees
        self.mtry = mtry
        self.nodesize = nodesize
        self.seed = seed
        self.progress = progress


class SVRRegressor(_Regressor):
    """e1071's (libsvm) eps-SVR with an RBF kernel (paper: gamma 0.0312, cost 32, epsilon
    0.1)."""

    _model = "svr"

    def __init__(self, gamma=None, cost=None, epsilon=None, tolerance=None, seed=DEFAULT_SEED, progress=None):
        self.gamma = gamma
        self.cost = cost
        self.epsilon = epsilon
        self.tolerance = tolerance
        self.seed = seed
        self.progress = progress


def nrms(y_true, y_pred) -> float:
    """NRMS, %, as slipsense's tables report it."""
    return _rs.nrms(np.asarray(y_true, dtype=np.float64).tolist(), np.asarray(y_pred, dtype=np.float64).tolist())


#: A scorer for ``cross_val_score``: minus the NRMS, % (scikit-learn maximises scores).
nrms_scorer = make_scorer(nrms, greater_is_better=False)


def cv10_folds(samples, seed: int = DEFAULT_SEED, config: Optional[str] = None):
    """The folds of ``evaluate(protocol="cv10", seed=seed)`` on a samples DataFrame, as a list
    of ``(train_rows, test_rows)`` usable as ``cv=`` (positions in the DataFrame)."""
    from . import _columns

    cols, cfg = _columns(samples)
    return [(np.asarray(tr), np.asarray(te)) for tr, te in _rs.cv10_folds(cols, int(seed), config or cfg)]
