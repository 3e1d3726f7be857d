"""slipsense from Python: slip ratio from an in-tire accelerometer (Xu et al.).

The same Rust library as the ``slipsense`` command, with numpy arrays and pandas DataFrames.
The functions follow the CLI's verbs, and every CLI option is a keyword argument with the
CLI's default: :func:`simulate`, :func:`read_recording`, :func:`preprocess`, :func:`train`
(-> :class:`Model`), :func:`load_model`, :func:`evaluate`, :func:`reproduce`,
:class:`OnlineEstimator`, :func:`inspect`, :func:`convert`. scikit-learn estimators are in
:mod:`slipsense.sklearn`.

Errors are :class:`Error` or one of its subclasses, carrying the library's one-line message.
Long calls release the GIL; Ctrl-C stops an ANN, GBM or RF fit within a second (an SVR fit
finishes its libsvm call first). ``progress=`` takes a callable ``progress(done, total)``.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd

from . import _slipsense as _rs
from ._slipsense import (
    Error,
    EvalError,
    LearnError,
    ModelFileError,
    OnlineError,
    OutputError,
    PlanError,
    PreprocessError,
    RecordingError,
    SamplesError,
    UsageError,
)

__version__ = _rs.__version__

#: The default seed of every command (the CLI's).
DEFAULT_SEED = 20_221_024

#: The registry's regressor names and the input set names.
REGRESSORS, INPUT_SETS = (list(n) for n in _rs.names())

#: The key of a samples DataFrame's ``attrs`` that holds the pre-processing config document.
CONFIG_ATTR = "slipsense_preprocess"

PathLike = Union[str, "os.PathLike[str]"]
Progress = Optional[Callable[[int, int], Any]]

__all__ = [
    "DEFAULT_SEED",
    "Error",
    "EvalError",
    "LearnError",
    "Model",
    "ModelFileError",
    "OnlineError",
    "OnlineEstimator",
    "OutputError",
    "PlanError",
    "PreprocessError",
    "Recording",
    "RecordingError",
    "SamplesError",
    "Simulated",
    "UsageError",
    "convert",
    "evaluate",
    "inspect",
    "load_model",
    "preprocess",
    "read_recording",
    "read_samples",
    "reproduce",
    "simulate",
    "train",
    "write_samples",
]

_REFERENCE = ("slip", "fx_n", "fz_n", "vx_kmh")
_CHANNELS = ("t_s", "ax_g", "ay_g", "az_g", "angle_deg")


class Recording:
    """One run's raw channels: ``t_s``, ``az_g`` and optionally ``ax_g``, ``ay_g``,
    ``angle_deg`` (1-D float64 numpy arrays, g and degrees), and the rig's reference channels
    ``reference`` (a dict ``name -> (t_s, values)`` of ``slip``, ``fx_n``, ``fz_n``,
    ``vx_kmh``)."""

    def __init__(self, name, t_s, az_g, ax_g=None, ay_g=None, angle_deg=None, reference=None, warnings=()):
        self.name = str(name)
        self.t_s = t_s
        self.az_g = az_g
        self.ax_g = ax_g
        self.ay_g = ay_g
        self.angle_deg = angle_deg
        self.reference = dict(reference or {})
        #: What the reader warned about (e.g. dropped TDMS channels).
        self.warnings = list(warnings)

    @classmethod
    def from_arrays(
        cls,
        *,
        t_s,
        az_g,
        ax_g=None,
        ay_g=None,
        angle_deg=None,
        name: str = "memory",
        reference: Optional[Mapping[str, Tuple[Any, Any]]] = None,
    ) -> "Recording":
        """A recording from arrays already in memory, validated as the readers validate a file
        (equal lengths, finite values, increasing time); raises :class:`RecordingError`."""

        def f64(a):
            return None if a is None else np.ascontiguousarray(a, dtype=np.float64)

        ref = {k: (np.asarray(t, dtype=np.float64).tolist(), np.asarray(v, dtype=np.float64).tolist())
               for k, (t, v) in (reference or {}).items()}
        rec = cls(name, f64(t_s), f64(az_g), f64(ax_g), f64(ay_g), f64(angle_deg), ref)
        _rs.check_recording(rec)
        return rec

    @classmethod
    def _from_dict(cls, d: dict) -> "Recording":
        ref = {k: (np.asarray(t).tolist(), np.asarray(v).tolist()) for k, (t, v) in d["reference"].items()}
        return cls(d["name"], d["t_s"], d["az_g"], d["ax_g"], d["ay_g"], d["angle_deg"], ref, d["warnings"])

    @property
    def sample_rate_hz(self) -> float:
        """The DAQ rate, Hz, from the median time step."""
        return float(1.0 / np.median(np.diff(self.t_s)))

    def to_pandas(self) -> pd.DataFrame:
        """The DAQ channels as a DataFrame (columns ``t_s``, ``ax_g``, ``ay_g``, ``az_g``,
        ``angle_deg``, those present), without the reference channels."""
        return pd.DataFrame({c: getattr(self, c) for c in _CHANNELS if getattr(self, c) is not None})

    def write(self, path: PathLike, format: Optional[str] = None) -> None:
        """Write as CSV, TDMS or Parquet (``format``; default: by the file's extension)."""
        fmt = format or Path(path).suffix.lstrip(".").lower()
        _rs.write_recording(self, os.fspath(path), fmt)

    def __len__(self) -> int:
        return len(self.t_s)

    def __repr__(self) -> str:
        chans = [c for c in _CHANNELS if getattr(self, c) is not None]
        return f"Recording({self.name!r}, {len(self)} samples, channels {chans}, reference {sorted(self.reference)})"


def read_recording(
    path: PathLike,
    channels: Optional[PathLike] = None,
    scale: Optional[Mapping[str, float]] = None,
    rate: Optional[float] = None,
) -> Recording:
    """Read one recording (CSV, NI TDMS, LVM, Parquet or MDF4) through an optional channel map
    (``channels``, a TOML file, as ``--channels``), factors per canonical channel (``scale``, e.g.
    ``{"az_g": 1 / 9.80665}`` for m/s^2; they replace the map's ``[scale]`` for those channels)
    and sample rate (``rate``, Hz, as ``--rate``)."""
    factors = None if scale is None else {str(k): float(v) for k, v in scale.items()}
    return Recording._from_dict(_rs.read_recording(os.fspath(path), _opt_path(channels), factors, rate))


def _opt_path(p):
    return None if p is None else os.fspath(p)


def _settings(config) -> List[Tuple[str, str]]:
    """``--set KEY=VALUE`` pairs from a dict (or a list of ``"KEY=VALUE"``)."""
    if config is None:
        return []
    if isinstance(config, Mapping):
        return [(str(k), _value(v)) for k, v in config.items()]
    out = []
    for kv in config:
        k, sep, v = str(kv).partition("=")
        if not sep:
            raise UsageError(f"--set {kv}: expected KEY=VALUE")
        out.append((k, v))
    return out


def _value(v) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, (list, tuple)):
        return ",".join(_value(x) for x in v)
    return str(v)


# ------------------------------------------------------------------------------------------
# Samples


def _frame(cols: dict, config: str) -> pd.DataFrame:
    df = pd.DataFrame(cols)
    df["dataset"] = pd.array([None if np.isnan(d) else int(d) for d in cols["dataset"]], dtype="Int64")
    df.attrs[CONFIG_ATTR] = config
    return df


def _columns(samples) -> Tuple[dict, Optional[str]]:
    """A samples DataFrame (or a path to a samples file) as the columns and config the Rust
    side takes."""
    if isinstance(samples, (str, os.PathLike)):
        return _rs.read_samples(os.fspath(samples))
    if not isinstance(samples, pd.DataFrame):
        raise UsageError(f"samples: expected a pandas DataFrame or a samples file, got {type(samples).__name__}")
    cols = {}
    for c in samples.columns:
        s = samples[c]
        if c == "run":
            cols[c] = [str(v) for v in s]
        elif c == "dataset":
            cols[c] = pd.to_numeric(s, errors="coerce").astype("float64").to_numpy(na_value=np.nan)
        elif isinstance(c, str):
            try:
                cols[c] = s.astype("float64").to_numpy(na_value=np.nan)
            except (TypeError, ValueError):
                continue  # not a numeric column: the library ignores unknown columns
    return cols, samples.attrs.get(CONFIG_ATTR)


def read_samples(path: PathLike) -> pd.DataFrame:
    """A samples file (CSV or Parquet) as a DataFrame with the config that made it in
    ``df.attrs["slipsense_preprocess"]``."""
    cols, config = _rs.read_samples(os.fspath(path))
    return _frame(cols, config)


def write_samples(samples: pd.DataFrame, path: PathLike) -> None:
    """Write a samples DataFrame as a samples file (``.csv`` with its config sidecar, or
    ``.parquet``), as ``slipsense preprocess --out`` writes it."""
    cols, config = _columns(samples)
    _rs.write_samples(cols, os.fspath(path), config)


def preprocess(
    inputs: Union[PathLike, Recording, Sequence[Union[PathLike, Recording]]],
    config: Optional[Union[Mapping[str, Any], Sequence[str]]] = None,
    features: bool = False,
    *,
    channels: Optional[PathLike] = None,
    rate: Optional[float] = None,
    vx: Optional[float] = None,
    fz: Optional[float] = None,
    out: Optional[PathLike] = None,
    progress: Progress = None,
) -> pd.DataFrame:
    """Pre-process recordings into one row per revolution: a DataFrame with the columns of
    ``samples.csv`` (and ``z_min, z_lp, z_tp, z_diff, patch_deg, patch_s`` when ``features``).

    ``inputs``: a campaign folder, recording files, or :class:`Recording` objects. ``config``:
    pre-processing settings (``{"cutoff_hz": 300}``, as ``--set``). ``channels``, ``rate``,
    ``vx``, ``fz``: as the CLI's options. ``out``: also write the samples file. Warnings go
    to ``df.attrs["warnings"]``, the summary line to ``df.attrs["summary"]``."""
    items = [inputs] if isinstance(inputs, (str, os.PathLike, Recording)) else list(inputs)
    recs = [i for i in items if isinstance(i, Recording)]
    if recs and len(recs) != len(items):
        raise UsageError("preprocess: give either recordings in memory or paths, not both")
    if recs:
        if channels is not None or rate is not None:
            raise UsageError("preprocess: channels and rate are for files; a Recording is already read")
        cols, doc, summary, warnings = _rs.preprocess_recordings(recs, vx, fz, _settings(config), features)
    else:
        cols, doc, summary, warnings = _rs.preprocess_paths(
            [os.fspath(p) for p in items], _opt_path(channels), rate, vx, fz, _settings(config), features, progress
        )
    df = _frame(cols, doc)
    df.attrs["summary"] = summary
    df.attrs["warnings"] = warnings
    if out is not None:
        write_samples(df, out)
    return df


# ------------------------------------------------------------------------------------------
# Models


class Model:
    """A trained model: the model file of ``slipsense train``, in memory."""

    def __init__(self, inner):
        self._m = inner

    def predict(self, samples) -> np.ndarray:
        """Predicted slip ratio of every row of ``samples`` (a DataFrame or a samples file);
        the samples must have been pre-processed with the model's config."""
        cols, config = _columns(samples)
        return self._m.predict(cols, config)

    def save(self, path: PathLike) -> None:
        """Write the model file (JSON) that ``slipsense predict --model`` reads."""
        self._m.save(os.fspath(path))

    @property
    def params(self) -> dict:
        """The regressor and its hyperparameters, as the model file holds them."""
        return self._m.params

    @property
    def report(self) -> dict:
        """How the fit stopped: ``stop`` (``converged``, ``max_steps``, ...), ``steps`` and
        ``criterion``."""
        return self._m.report

    @property
    def regressor(self) -> str:
        """``ann``, ``gbm``, ``rf`` or ``svr``."""
        return self._m.regressor

    @property
    def inputs(self) -> str:
        """The input set's name (``az``, ``ax,az``, ...)."""
        return self._m.inputs

    @property
    def seed(self) -> int:
        """The seed of the fit."""
        return self._m.seed

    def __getstate__(self):
        return {"json": self._m.to_json()}

    def __setstate__(self, state):
        self._m = _rs.model_from_json(state["json"], "(pickle)")

    def __repr__(self) -> str:
        return f"Model({self.regressor} on {self.inputs}, seed {self.seed}, {self.report})"


def train(
    samples,
    model: str = "gbm",
    inputs: str = "az",
    seed: int = DEFAULT_SEED,
    *,
    progress: Progress = None,
    out: Optional[PathLike] = None,
    **hyperparameters,
) -> Model:
    """Train one regressor (``ann``, ``gbm``, ``rf``, ``svr``) on every row of ``samples`` (a
    DataFrame or a samples file), reading input set ``inputs``, with ``seed``. Keyword
    ``hyperparameters`` are ``--set`` keys (``trees=300``). ``out``: also save the model file."""
    cols, config = _columns(samples)
    m = Model(_rs.train(cols, config, model, inputs, int(seed), _settings(hyperparameters), progress))
    if out is not None:
        m.save(out)
    return m


def load_model(path: PathLike) -> Model:
    """Load a model file written by ``slipsense train`` or :meth:`Model.save`."""
    return Model(_rs.load_model(os.fspath(path)))


# ------------------------------------------------------------------------------------------
# Commands that write folders


class Simulated:
    """What :func:`simulate` wrote: ``out`` (the folder), ``manifest`` (a DataFrame of
    ``file, dataset, vx_kmh, fz_n``) and ``samples`` (DAQ samples written)."""

    def __init__(self, out: Path, runs, samples: int):
        self.out = out
        self.manifest = pd.DataFrame(runs, columns=["file", "dataset", "vx_kmh", "fz_n"])
        self.samples = samples

    def recordings(self) -> List[Path]:
        """The recording files, in the manifest's order."""
        return [self.out / f for f in self.manifest["file"]]

    def __repr__(self) -> str:
        return f"Simulated({len(self.manifest)} recordings, {self.samples} samples, in {self.out})"


def simulate(
    plan: Union[str, PathLike, Mapping[str, Any]] = "paper",
    out: Optional[PathLike] = None,
    seed: int = DEFAULT_SEED,
    *,
    format: str = "csv",
    progress: Progress = None,
) -> Simulated:
    """Simulate a flat-belt campaign: ``plan`` is ``"paper"`` (Table I, as calibrated on Table
    II: an IEPE chain and the rig as a Flat-Trac reports it), ``"paper-mems"`` (the same on a DC
    chain), ``"paper-ideal"`` (the plan before the calibration: an ideal rig, a DC chain),
    ``"paper-iepe"`` (that one AC-coupled), a plan TOML file, or
    a plan as a dict (the TOML's tables). Writes recordings, truth files and
    ``manifest.toml`` into ``out`` (a new temporary folder when ``None``)."""
    out = Path(tempfile.mkdtemp(prefix="slipsense-sim-")) / "campaign" if out is None else Path(out)
    if isinstance(plan, Mapping):
        runs, n = _rs.simulate(_toml(plan), os.fspath(out), int(seed), format, True, progress)
    else:
        runs, n = _rs.simulate(os.fspath(plan), os.fspath(out), int(seed), format, False, progress)
    return Simulated(out, runs, n)


def _toml(d: Mapping[str, Any], prefix: str = "") -> str:
    """A plan dict as TOML text (tables, arrays of tables, scalars and arrays)."""
    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, Mapping):
            tables.append((k, v))
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, Mapping) for x in v):
            tables.append((k, list(v)))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables:
        name = f"{prefix}{k}"
        if isinstance(v, list):
            for item in v:
                out += f"\n[[{name}]]\n" + _toml(item, name + ".")
        else:
            out += f"\n[{name}]\n" + _toml(v, name + ".")
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return json.dumps(str(v))


def _samples_path(samples, tmp: str) -> str:
    if isinstance(samples, (str, os.PathLike)):
        return os.fspath(samples)
    path = os.path.join(tmp, "samples.parquet")
    write_samples(samples, path)
    return path


def evaluate(
    samples,
    protocol: str = "table2",
    *,
    test=None,
    inputs: Sequence[str] = (),
    regressors: Sequence[str] = (),
    seed: int = DEFAULT_SEED,
    set: Optional[Mapping[str, Any]] = None,
    out: Optional[PathLike] = None,
    progress: Progress = None,
) -> pd.DataFrame:
    """Run an evaluation protocol (``table2``, ``cv10``, ``loso``, ``lolo``, ``loro``,
    ``unseen``, ``holdout`` with ``test``) and return its table (``table2.csv``, ``cv10.csv``,
    ... as a DataFrame). ``inputs``, ``regressors``: as ``--inputs``/``--regressor`` (default:
    the protocol's). ``set``: hyperparameter overrides (``{"ann.stepmax": 1000}``). ``out``:
    where the tables go (a temporary folder when ``None``). The DataFrame's ``attrs`` hold
    ``written``, ``fits``, ``at_limit`` and ``warnings``."""
    if isinstance(inputs, str):
        inputs = [inputs]
    if isinstance(regressors, str):
        regressors = [regressors]
    with tempfile.TemporaryDirectory(prefix="slipsense-eval-") as tmp:
        path = _samples_path(samples, tmp)
        test_path = None
        if test is not None:
            os.makedirs(os.path.join(tmp, "test"))
            test_path = _samples_path(test, os.path.join(tmp, "test"))
        folder = Path(out) if out is not None else Path(tmp) / "out"
        written, fits, at_limit, warnings = _rs.evaluate(
            path, protocol, list(inputs), list(regressors), test_path, int(seed), _settings(set), os.fspath(folder), progress
        )
        name = "table2" if protocol == "table2" else protocol
        df = pd.read_csv(folder / f"{name}.csv", engine="python")  # float() per cell: exact
    df.attrs.update(written=written, fits=fits, at_limit=at_limit, warnings=warnings)
    return df


def reproduce(
    out: PathLike = "out/reproduce",
    seed: int = DEFAULT_SEED,
    *,
    beyond: bool = False,
    plan: Union[str, PathLike] = "paper",
    progress: Progress = None,
) -> Path:
    """The paper end to end on a simulated campaign (as ``slipsense reproduce``): ``plan`` is a
    built-in plan's name (``"paper"``, ``"paper-mems"``, ``"paper-ideal"``, ``"paper-iepe"``) or
    a plan TOML file; returns the report's path."""
    _summary, report = _rs.reproduce(os.fspath(out), int(seed), beyond, os.fspath(plan), progress)
    return Path(report)


def inspect(path: PathLike) -> dict:
    """What a recording file holds (``slipsense inspect --json``): TDMS groups, channels,
    types, rates, units and scaling; CSV and Parquet columns."""
    return json.loads(_rs.inspect(os.fspath(path)))


def convert(
    inputs: Union[PathLike, Sequence[PathLike]],
    out: PathLike,
    *,
    channels: Optional[PathLike] = None,
    rate: Optional[float] = None,
) -> pd.DataFrame:
    """Write recordings back as the canonical channels read from them: one ``.csv`` or
    ``.parquet`` file, or a Parquet dataset by run (``out`` a folder). One row per run:
    ``run, rows, channels``."""
    items = [inputs] if isinstance(inputs, (str, os.PathLike)) else list(inputs)
    runs = _rs.convert([os.fspath(p) for p in items], os.fspath(out), _opt_path(channels), rate)
    return pd.DataFrame(runs, columns=["run", "rows", "channels"])


# ------------------------------------------------------------------------------------------
# Online


class OnlineEstimator:
    """The online estimator (``slipsense estimate``): feed blocks of samples with
    :meth:`push`, get one estimate per completed revolution; :meth:`finish` ends the stream."""

    def __init__(self, model: Union[Model, PathLike], run: Optional[str] = None):
        if not isinstance(model, Model):
            model = load_model(model)
        self._e = _rs.OnlineEstimator(model._m, run)

    @staticmethod
    def _rows(rows) -> List[dict]:
        keys = ("run", "revolution", "t_s", "omega_rad_s", "slip_pred", "spread", "flag")
        return [dict(zip(keys, r)) for r in rows]

    def push(self, block=None, **arrays) -> List[dict]:
        """Feed one block: a :class:`Recording`, a DataFrame or dict with ``t_s``, ``az_g``
        (and optionally ``ax_g``, ``ay_g``, ``angle_deg``), or those as keyword arrays. Returns
        the estimates (dicts with ``run, revolution, t_s, omega_rad_s, slip_pred, spread,
        flag``) of the revolutions the block completed."""
        if block is not None:
            if isinstance(block, Recording):
                arrays = {c: getattr(block, c) for c in _CHANNELS}
            else:
                arrays = {c: block[c] for c in _CHANNELS if c in block}
        a = {c: None if arrays.get(c) is None else np.ascontiguousarray(arrays[c], dtype=np.float64) for c in _CHANNELS}
        if a["t_s"] is None or a["az_g"] is None:
            raise UsageError("push: a block needs t_s and az_g")
        return self._rows(self._e.push(a["t_s"], a["az_g"], a["ax_g"], a["ay_g"], a["angle_deg"]))

    def finish(self) -> List[dict]:
        """End of the stream: the estimates of the revolutions still pending."""
        return self._rows(self._e.finish())
