//! `slipsense._slipsense`: the Rust half of the Python package (issue 11). Every function calls
//! the `slipsense` library ([`slipsense::pipeline`] holds the commands' orchestration, as for the
//! CLI); this crate only converts between Python objects and the library's types, maps errors to
//! `slipsense.Error` and its subclasses, releases the GIL around compute, and turns Ctrl-C and
//! the optional progress callback into [`Progress::cancelled`]. The Python half
//! (`python/slipsense/`) gives the keyword arguments their CLI defaults and builds the pandas
//! objects.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use slipsense::campaign;
use slipsense::eval::protocol::Protocol;
use slipsense::learn::model::{Estimator, Hyperparameters, RegressorKind, ScaledFit};
use slipsense::learn::{LearnError as LibLearnError, Matrix, Predict, Progress};
use slipsense::online::{Block, OnlineEstimator};
use slipsense::pipeline::{self, PipelineError, Reporter, Stage};
use slipsense::recording::{self, Format, Recording, Reference, Series};
use slipsense::revolution::{Features, PreprocessConfig, RunMeta};
use slipsense::samples::{friction_fault, InputSet, Sample, SampleSet, FEATURE_COLUMNS, MU_COLUMN, N_ANGLES};

create_exception!(slipsense, Error, PyException, "Any slipsense failure; the message is the library's one line.");
create_exception!(
    slipsense,
    RecordingError,
    Error,
    "Reading, validating or writing a recording, manifest or channel map."
);
create_exception!(slipsense, SamplesError, Error, "Reading, writing or converting samples.");
create_exception!(slipsense, ModelFileError, Error, "A model file that cannot be read, parsed or validated.");
create_exception!(slipsense, LearnError, Error, "Fitting or applying a model (hyperparameters, shapes, data).");
create_exception!(slipsense, PlanError, Error, "A simulation plan that cannot be read, parsed or afforded.");
create_exception!(slipsense, PreprocessError, Error, "Pre-processing recordings into revolutions (or its settings).");
create_exception!(slipsense, EvalError, Error, "An evaluation protocol that cannot run.");
create_exception!(slipsense, OnlineError, Error, "The online estimator's input or state.");
create_exception!(slipsense, UsageError, Error, "A request that cannot be carried out as given.");
create_exception!(slipsense, OutputError, Error, "An output file or folder that cannot be written.");

/// The exception class of a library error.
fn area_error(e: &slipsense::Error, msg: String) -> PyErr {
    use slipsense::Error as E;
    match e {
        E::Recording(_) => RecordingError::new_err(msg),
        E::Dsp(_) | E::Config(_) | E::Preprocess(_) => PreprocessError::new_err(msg),
        E::Sim(_) => PlanError::new_err(msg),
        E::Samples(_) => SamplesError::new_err(msg),
        E::Learn(l) => learn_error(l, msg),
        E::Eval(_) => EvalError::new_err(msg),
        E::Report(_) => OutputError::new_err(msg),
    }
}

fn learn_error(e: &LibLearnError, msg: String) -> PyErr {
    match e {
        LibLearnError::Version { .. }
        | LibLearnError::BadModelFile { .. }
        | LibLearnError::InvalidModel { .. }
        | LibLearnError::Io { .. } => ModelFileError::new_err(msg),
        LibLearnError::Preprocess(_) => PreprocessError::new_err(msg),
        _ => LearnError::new_err(msg),
    }
}

/// A [`PipelineError`] as its Python class, with the library's message.
fn pipeline_error(e: &PipelineError) -> PyErr {
    let msg = e.to_string().replace('\n', " ");
    match e {
        PipelineError::Area(a) => area_error(a, msg),
        PipelineError::Input { source, .. } => area_error(source, msg),
        PipelineError::Curves { .. } | PipelineError::Analysis(_) => Error::new_err(msg),
        PipelineError::PlanRead { .. } | PipelineError::Plan { .. } | PipelineError::TooCostly { .. } => {
            PlanError::new_err(msg)
        }
        PipelineError::Output { .. } => OutputError::new_err(msg),
        PipelineError::NoRevolution { .. } => PreprocessError::new_err(msg),
        PipelineError::Usage { .. } => UsageError::new_err(msg),
        PipelineError::NoSamples { .. } => SamplesError::new_err(msg),
    }
}

fn lib_err(e: impl Into<slipsense::Error>) -> PyErr {
    let e: slipsense::Error = e.into();
    area_error(&e, e.to_string().replace('\n', " "))
}

fn pipe_err(e: PipelineError) -> PyErr {
    pipeline_error(&e)
}

// ---------------------------------------------------------------------------------------------
// Progress and cancel

/// How often at most a fit takes the GIL to check for Ctrl-C and call the progress callback:
/// well under the second in which Ctrl-C must stop a fit.
const CHECK_EVERY: Duration = Duration::from_millis(50);

/// The progress hook of one call: the cancel flag, which the calling (main) thread sets when
/// Python's signal check raises (Ctrl-C) while the fit runs on a worker thread ([`run`]), and
/// the optional `progress(done, total)` callback, called with the GIL taken briefly at most
/// every [`CHECK_EVERY`]. The first Python exception (KeyboardInterrupt, or one the callback
/// raised) is kept, cancels the fit, and is raised when the call returns.
struct Hook {
    callback: Option<Py<PyAny>>,
    cancelled: AtomicBool,
    raised: Mutex<Option<PyErr>>,
    last: Mutex<Instant>,
}

impl Hook {
    fn new(callback: Option<Py<PyAny>>) -> Hook {
        Hook { callback, cancelled: AtomicBool::new(false), raised: Mutex::new(None), last: Mutex::new(Instant::now()) }
    }

    /// Whether [`CHECK_EVERY`] has passed since the last callback (and restart the clock if so).
    fn due(&self) -> bool {
        let Ok(mut last) = self.last.lock() else { return false };
        if last.elapsed() < CHECK_EVERY {
            return false;
        }
        *last = Instant::now();
        true
    }

    fn keep(&self, e: PyErr) {
        self.cancelled.store(true, Ordering::Relaxed);
        if let Ok(mut r) = self.raised.lock() {
            r.get_or_insert(e);
        }
    }

    /// The kept Python exception wins over the library's error (which then only says that the
    /// fit was cancelled).
    fn finish<T>(&self, result: Result<T, PyErr>) -> PyResult<T> {
        let kept = self.raised.lock().ok().and_then(|mut r| r.take());
        match (result, kept) {
            (Err(_), Some(e)) => Err(e),
            (r, _) => r,
        }
    }
}

impl Progress for Hook {
    fn update(&self, done: u64, total: u64) {
        let Some(cb) = &self.callback else { return };
        // The last step always reaches the callback, so that a bar ends full.
        if self.cancelled.load(Ordering::Relaxed) || !(done == total || self.due()) {
            return;
        }
        Python::attach(|py| {
            if let Err(e) = cb.call1(py, (done, total)) {
                self.keep(e);
            }
        });
    }

    fn cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }
}

/// A [`Reporter`] over a [`Hook`]: each stage's steps and each fit's steps reach the callback as
/// (done, total) of the stage; every fit polls the hook's cancel flag.
struct HookReporter<'a>(&'a Hook);

struct HookStage<'a> {
    hook: &'a Hook,
    done: std::sync::atomic::AtomicU64,
    total: u64,
}

impl Reporter for HookReporter<'_> {
    fn stage(&self, _name: &str, total: u64) -> Box<dyn Stage + '_> {
        Box::new(HookStage { hook: self.0, done: Default::default(), total })
    }
}

impl Stage for HookStage<'_> {
    fn inc(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        self.hook.update(done, self.total);
    }

    fn fit(&self, _label: &str) -> Box<dyn Progress + '_> {
        Box::new(FitOfStage(self.hook))
    }
}

/// A fit within a stage: it only polls the cancel flag (the stage counts fits).
struct FitOfStage<'a>(&'a Hook);

impl Progress for FitOfStage<'_> {
    fn update(&self, _done: u64, _total: u64) {}
    fn cancelled(&self) -> bool {
        self.0.cancelled()
    }
}

/// Run `f` without the GIL on a worker thread, with a [`Hook`] on `progress`, while the calling
/// thread checks Python's signals every [`CHECK_EVERY`] (only the main thread sees them, and a
/// fit's progress may come from rayon's threads): Ctrl-C sets the cancel flag, which the fit
/// polls, and is raised as KeyboardInterrupt once `f` returns.
fn run<T: Send>(
    py: Python<'_>,
    progress: Option<Py<PyAny>>,
    f: impl FnOnce(&Hook) -> PyResult<T> + Send,
) -> PyResult<T> {
    let hook = Hook::new(progress);
    let result = py.detach(|| {
        std::thread::scope(|s| {
            let caller = std::thread::current();
            let hook = &hook;
            let worker = s.spawn(move || {
                let r = f(hook);
                caller.unpark();
                r
            });
            while !worker.is_finished() {
                std::thread::park_timeout(CHECK_EVERY);
                if !worker.is_finished() && !hook.cancelled.load(Ordering::Relaxed) {
                    Python::attach(|py| {
                        if let Err(e) = py.check_signals() {
                            hook.keep(e);
                        }
                    });
                }
            }
            worker.join().unwrap_or_else(|_| Err(Error::new_err("internal error (a bug, please report it): a panic")))
        })
    });
    let result = hook.finish(result);
    if result.is_ok() {
        // A Ctrl-C that arrived after the last check still interrupts.
        py.check_signals()?;
    }
    result
}

// ---------------------------------------------------------------------------------------------
// Recordings

fn arr<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    v.into_pyarray(py)
}

/// A recording as a dict of numpy arrays (moved, not copied) for `slipsense.Recording`.
fn recording_to_py<'py>(py: Python<'py>, rec: Recording, warnings: Vec<String>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", rec.name)?;
    d.set_item("t_s", arr(py, rec.t_s))?;
    d.set_item("ax_g", rec.ax_g.map(|v| arr(py, v)))?;
    d.set_item("ay_g", rec.ay_g.map(|v| arr(py, v)))?;
    d.set_item("az_g", arr(py, rec.az_g))?;
    d.set_item("angle_deg", rec.angle_deg.map(|v| arr(py, v)))?;
    let reference = PyDict::new(py);
    let Reference { slip, fx_n, fz_n, vx_kmh } = rec.reference;
    for (name, s) in [("slip", slip), ("fx_n", fx_n), ("fz_n", fz_n), ("vx_kmh", vx_kmh)] {
        if let Some(s) = s {
            reference.set_item(name, (arr(py, s.t_s), arr(py, s.values)))?;
        }
    }
    d.set_item("reference", reference)?;
    d.set_item("warnings", warnings)?;
    Ok(d)
}

fn sources(
    channels: Option<PathBuf>,
    rate: Option<f64>,
    vx: Option<f64>,
    fz: Option<f64>,
) -> PyResult<pipeline::Sources> {
    let s = pipeline::Sources::load(channels.as_deref(), rate).map_err(pipe_err)?;
    Ok(pipeline::Sources { vx_kmh: vx, fz_n: fz, ..s })
}

/// Read one recording through a channel map (`channels`, a TOML file), factors per canonical
/// channel (`scale`, replacing the map's `[scale]` for those channels) and sample rate.
#[pyfunction]
#[pyo3(signature = (path, channels=None, scale=None, rate=None))]
fn read_recording<'py>(
    py: Python<'py>,
    path: PathBuf,
    channels: Option<PathBuf>,
    scale: Option<std::collections::BTreeMap<String, f64>>,
    rate: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut src = sources(channels, rate, None, None)?;
    for (channel, factor) in scale.unwrap_or_default() {
        src.map = src.map.with_scale(&channel, factor).map_err(lib_err)?;
    }
    let (rec, warnings) = py.detach(|| recording::read_with_warnings(&path, &src.map)).map_err(lib_err)?;
    recording_to_py(py, rec, warnings)
}

/// A `slipsense.Recording` (any object with its attributes) as the library's.
#[derive(FromPyObject)]
struct RecIn<'py> {
    #[pyo3(attribute)]
    name: String,
    #[pyo3(attribute)]
    t_s: PyReadonlyArray1<'py, f64>,
    #[pyo3(attribute)]
    ax_g: Option<PyReadonlyArray1<'py, f64>>,
    #[pyo3(attribute)]
    ay_g: Option<PyReadonlyArray1<'py, f64>>,
    #[pyo3(attribute)]
    az_g: PyReadonlyArray1<'py, f64>,
    #[pyo3(attribute)]
    angle_deg: Option<PyReadonlyArray1<'py, f64>>,
    #[pyo3(attribute)]
    reference: HashMap<String, (Vec<f64>, Vec<f64>)>,
}

fn vec_of(a: &PyReadonlyArray1<'_, f64>) -> Vec<f64> {
    a.as_array().to_vec()
}

impl RecIn<'_> {
    fn to_recording(&self) -> PyResult<Recording> {
        let series = |name: &str| self.reference.get(name).map(|(t, v)| Series { t_s: t.clone(), values: v.clone() });
        for name in self.reference.keys() {
            if !["slip", "fx_n", "fz_n", "vx_kmh"].contains(&name.as_str()) {
                return Err(UsageError::new_err(format!(
                    "recording {}: unknown reference channel {name}; valid: slip, fx_n, fz_n, vx_kmh",
                    self.name
                )));
            }
        }
        let rec = Recording {
            name: self.name.clone(),
            t_s: vec_of(&self.t_s),
            ax_g: self.ax_g.as_ref().map(vec_of),
            ay_g: self.ay_g.as_ref().map(vec_of),
            az_g: vec_of(&self.az_g),
            angle_deg: self.angle_deg.as_ref().map(vec_of),
            reference: Reference {
                slip: series("slip"),
                fx_n: series("fx_n"),
                fz_n: series("fz_n"),
                vx_kmh: series("vx_kmh"),
            },
        };
        rec.validate().map_err(lib_err)?;
        Ok(rec)
    }
}

/// Validate a recording's arrays as the readers do (lengths, finite values, increasing time).
#[pyfunction]
fn check_recording(rec: RecIn<'_>) -> PyResult<()> {
    rec.to_recording().map(|_| ())
}

/// Write a recording as CSV, TDMS or Parquet (by `format`).
#[pyfunction]
fn write_recording(py: Python<'_>, rec: RecIn<'_>, path: PathBuf, format: &str) -> PyResult<()> {
    let rec = rec.to_recording()?;
    let format = parse_format(format)?;
    py.detach(|| recording::write(&path, &rec, format)).map_err(lib_err)
}

fn parse_format(s: &str) -> PyResult<Format> {
    match s {
        "csv" => Ok(Format::Csv),
        "tdms" => Ok(Format::Tdms),
        "parquet" => Ok(Format::Parquet),
        _ => Err(UsageError::new_err(format!("unknown format {s}; valid: csv, tdms, parquet"))),
    }
}

// ---------------------------------------------------------------------------------------------
// Samples: a dict of columns (numpy arrays; `run` a list of str) and the config document

/// The samples as the columns of `samples.csv` (and the `--features` columns when `features`
/// are given), each a numpy array; `dataset` is float with NaN for none, `slip`, `fx_n` NaN for
/// none (the Python side makes `dataset` a nullable integer).
fn samples_to_py<'py>(py: Python<'py>, set: &SampleSet, features: Option<&[Features]>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let rows = &set.rows;
    let col = |f: &dyn Fn(&Sample) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    d.set_item("run", rows.iter().map(|s| s.run.as_str()).collect::<Vec<_>>())?;
    d.set_item("dataset", arr(py, col(&|s| s.dataset.map_or(f64::NAN, f64::from))))?;
    d.set_item("revolution", rows.iter().map(|s| s.revolution as i64).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("t_s", arr(py, col(&|s| s.t_s)))?;
    d.set_item("omega_rad_s", arr(py, col(&|s| s.omega_rad_s)))?;
    d.set_item("vx_kmh", arr(py, col(&|s| s.vx_kmh)))?;
    d.set_item("fz_n", arr(py, col(&|s| s.fz_n)))?;
    d.set_item("slip", arr(py, col(&|s| s.slip.unwrap_or(f64::NAN))))?;
    d.set_item("fx_n", arr(py, col(&|s| s.fx_n.unwrap_or(f64::NAN))))?;
    for (axis, get) in [("ax", 0usize), ("ay", 1), ("az", 2)] {
        for k in 0..N_ANGLES {
            let v = col(&|s| [&s.ax, &s.ay, &s.az][get][k]);
            d.set_item(format!("{axis}_{k:02}"), arr(py, v))?;
        }
    }
    if rows.iter().any(|s| s.mu.is_some()) {
        d.set_item(MU_COLUMN, arr(py, col(&|s| s.mu.unwrap_or(f64::NAN))))?;
    }
    if let Some(fs) = features {
        type Get = fn(&Features) -> f64;
        let gets: [Get; 6] = [|f| f.z_min, |f| f.z_lp, |f| f.z_tp, |f| f.z_diff, |f| f.patch_deg, |f| f.patch_s];
        for (name, get) in FEATURE_COLUMNS.iter().zip(gets) {
            d.set_item(*name, arr(py, fs.iter().map(get).collect()))?;
        }
    }
    Ok(d)
}

/// Columns (as [`samples_to_py`] makes them) and the config document back into a sample set.
/// The cells follow samples.csv's rules: NaN is an empty cell, allowed where the file allows it.
fn samples_from_py(cols: &Bound<'_, PyDict>, config: Option<&str>) -> PyResult<SampleSet> {
    let missing = |c: &str| SamplesError::new_err(format!("samples: missing column {c}"));
    let get = |c: &str| -> PyResult<Vec<f64>> {
        let v = cols.get_item(c)?.ok_or_else(|| missing(c))?;
        v.extract::<Vec<f64>>().map_err(|_| SamplesError::new_err(format!("samples: column {c}: expected numbers")))
    };
    let opt = |c: &str| -> PyResult<Option<Vec<f64>>> {
        if cols.contains(c)? {
            get(c).map(Some)
        } else {
            Ok(None)
        }
    };
    let run: Vec<String> = cols
        .get_item("run")?
        .ok_or_else(|| missing("run"))?
        .extract()
        .map_err(|_| SamplesError::new_err("samples: column run: expected strings"))?;
    let n = run.len();
    let bad = |row: usize, c: &str, what: String| {
        SamplesError::new_err(format!("samples: row {}, column {c}: {what}", row + 1))
    };
    let required = |c: &str, may_be_empty: bool| -> PyResult<Vec<f64>> {
        let v = get(c)?;
        if v.len() != n {
            return Err(SamplesError::new_err(format!("samples: column {c} has {} values for {n} rows", v.len())));
        }
        if let Some(i) = v.iter().position(|x| if may_be_empty { x.is_infinite() } else { !x.is_finite() }) {
            return Err(bad(i, c, format!("{} is not a finite number", v[i])));
        }
        Ok(v)
    };
    let dataset = opt("dataset")?.unwrap_or_else(|| vec![f64::NAN; n]);
    let revolution = required("revolution", false)?;
    let (t_s, omega) = (required("t_s", false)?, required("omega_rad_s", false)?);
    let (vx, fz, slip, fx) =
        (required("vx_kmh", true)?, required("fz_n", true)?, required("slip", true)?, required("fx_n", true)?);
    let mut windows = Vec::with_capacity(3 * N_ANGLES);
    for axis in ["ax", "ay", "az"] {
        for k in 0..N_ANGLES {
            windows.push(required(&format!("{axis}_{k:02}"), axis != "az")?);
        }
    }
    let mu = opt(MU_COLUMN)?;
    if let Some(v) = &mu {
        if v.len() != n {
            return Err(SamplesError::new_err(format!("samples: column mu has {} values for {n} rows", v.len())));
        }
        // NaN is a row without a report; any other value must be a friction level.
        let fault =
            v.iter().enumerate().find_map(|(i, &x)| if x.is_nan() { None } else { friction_fault(x).map(|f| (i, f)) });
        if let Some((i, what)) = fault {
            return Err(bad(i, MU_COLUMN, what));
        }
    }
    let feats: Vec<Option<Vec<f64>>> = FEATURE_COLUMNS.iter().map(|c| opt(c)).collect::<PyResult<_>>()?;
    let any_feature = feats.iter().any(Option::is_some);
    let mut rows = Vec::with_capacity(n);
    for (i, run) in run.into_iter().enumerate() {
        let ds = dataset.get(i).copied().unwrap_or(f64::NAN);
        let dataset = if ds.is_nan() {
            None
        } else if ds.fract() == 0.0 && (0.0..=255.0).contains(&ds) {
            Some(ds as u8)
        } else {
            return Err(bad(i, "dataset", format!("{ds} is not a data set number")));
        };
        let r = revolution[i];
        if r.fract() != 0.0 || r < 0.0 {
            return Err(bad(i, "revolution", format!("{r} is not a revolution index")));
        }
        let window = |a: usize| -> [f64; N_ANGLES] { std::array::from_fn(|k| windows[a * N_ANGLES + k][i]) };
        let f = |k: usize| feats[k].as_ref().and_then(|v| v.get(i).copied()).unwrap_or(f64::NAN);
        rows.push(Sample {
            run,
            dataset,
            revolution: r as usize,
            t_s: t_s[i],
            omega_rad_s: omega[i],
            vx_kmh: vx[i],
            fz_n: fz[i],
            mu: mu.as_ref().and_then(|v| v.get(i).copied()).filter(|v| !v.is_nan()),
            slip: Some(slip[i]).filter(|v| !v.is_nan()),
            fx_n: Some(fx[i]).filter(|v| !v.is_nan()),
            ax: window(0),
            ay: window(1),
            az: window(2),
            features: any_feature.then(|| Features {
                z_min: f(0),
                z_lp: f(1),
                z_tp: f(2),
                z_diff: f(3),
                patch_deg: f(4),
                patch_s: f(5),
            }),
        });
    }
    let preprocess = match config {
        Some(doc) => Some(PreprocessConfig::from_document(doc).map_err(|e| PreprocessError::new_err(e.to_string()))?),
        None => None,
    };
    Ok(SampleSet { rows, preprocess, plan: None })
}

fn config_of(settings: Vec<(String, String)>) -> PyResult<PreprocessConfig> {
    let mut cfg = PreprocessConfig::default();
    for (k, v) in settings {
        cfg.set(k.trim(), v.trim()).map_err(|e| PreprocessError::new_err(e.to_string()))?;
    }
    Ok(cfg)
}

/// What a pre-processing returns to Python: the columns, the config document, the summary line
/// and the warnings.
type Preprocessed<'py> = (Bound<'py, PyDict>, String, String, Vec<String>);

fn preprocessed<'py>(
    py: Python<'py>,
    processed: Vec<campaign::Processed>,
    cfg: &PreprocessConfig,
    features: bool,
) -> PyResult<Preprocessed<'py>> {
    let mut warnings: Vec<String> = processed.iter().flat_map(|p| p.warnings.clone()).collect();
    let (set, feats, summary) = campaign::combine(processed, cfg);
    if set.rows.is_empty() {
        return Err(pipe_err(PipelineError::NoRevolution { summary }));
    }
    warnings.extend(summary.warnings.iter().cloned());
    let cols = samples_to_py(py, &set, features.then_some(feats.as_slice()))?;
    Ok((cols, cfg.to_document(), summary.to_string(), warnings))
}

/// Pre-process recording files or campaign folders (as `slipsense preprocess`).
#[pyfunction]
#[pyo3(signature = (inputs, channels=None, rate=None, vx=None, fz=None, config=Vec::new(), features=false, progress=None))]
#[allow(clippy::too_many_arguments)]
fn preprocess_paths<'py>(
    py: Python<'py>,
    inputs: Vec<PathBuf>,
    channels: Option<PathBuf>,
    rate: Option<f64>,
    vx: Option<f64>,
    fz: Option<f64>,
    config: Vec<(String, String)>,
    features: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<Preprocessed<'py>> {
    let cfg = config_of(config)?;
    let src = sources(channels, rate, vx, fz)?;
    let loaded = run(py, progress, |hook| {
        pipeline::read_and_process(&inputs, &src, &cfg, &HookReporter(hook)).map_err(pipe_err)
    })?;
    preprocessed(py, loaded.processed, &cfg, features)
}

/// Pre-process recordings held in memory (`slipsense.Recording`s).
#[pyfunction]
#[pyo3(signature = (recordings, vx=None, fz=None, config=Vec::new(), features=false))]
fn preprocess_recordings<'py>(
    py: Python<'py>,
    recordings: Vec<RecIn<'py>>,
    vx: Option<f64>,
    fz: Option<f64>,
    config: Vec<(String, String)>,
    features: bool,
) -> PyResult<Preprocessed<'py>> {
    let cfg = config_of(config)?;
    pipeline::Sources { vx_kmh: vx, fz_n: fz, ..Default::default() }.check().map_err(pipe_err)?;
    cfg.validate().map_err(lib_err)?;
    let recs: Vec<Recording> = recordings.iter().map(RecIn::to_recording).collect::<PyResult<_>>()?;
    let processed = py
        .detach(|| {
            use rayon::prelude::*;
            recs.par_iter()
                .map(|rec| {
                    let meta = RunMeta { run: rec.name.clone(), vx_kmh: vx, fz_n: fz, ..RunMeta::default() };
                    campaign::process(rec, &meta, &cfg)
                })
                .collect::<Result<Vec<_>, _>>()
        })
        .map_err(lib_err)?;
    preprocessed(py, processed, &cfg, features)
}

/// Read a samples file (CSV or Parquet) into columns and its config document.
#[pyfunction]
fn read_samples<'py>(py: Python<'py>, path: PathBuf) -> PyResult<(Bound<'py, PyDict>, String)> {
    let (set, extra) = py.detach(|| SampleSet::read_with(&path)).map_err(lib_err)?;
    let d = samples_to_py(py, &set, None)?;
    for (name, col) in extra {
        d.set_item(name, arr(py, col))?;
    }
    Ok((d, set.preprocess_config().to_document()))
}

/// Write columns as a samples file (CSV or Parquet by extension), with the feature columns when
/// the columns hold them.
#[pyfunction]
#[pyo3(signature = (cols, path, config=None))]
fn write_samples(py: Python<'_>, cols: &Bound<'_, PyDict>, path: PathBuf, config: Option<&str>) -> PyResult<()> {
    let set = samples_from_py(cols, config)?;
    let feats: Option<Vec<Features>> = set.rows.iter().map(|s| s.features).collect();
    py.detach(|| campaign::write_samples(&path, &set, feats.as_ref())).map_err(lib_err)
}

// ---------------------------------------------------------------------------------------------
// Models

fn hyperparameters(model: &str, sets: Vec<(String, String)>) -> PyResult<Hyperparameters> {
    let kind = RegressorKind::from_name(model).map_err(lib_err)?;
    let mut h = Hyperparameters::paper(kind);
    for (k, v) in sets {
        h.set(k.trim(), v.trim()).map_err(lib_err)?;
    }
    Ok(h)
}

fn input_set(inputs: &str) -> PyResult<InputSet> {
    InputSet::parse(inputs).ok_or_else(|| {
        let valid: Vec<&str> = InputSet::EVERY.iter().map(|i| i.name()).collect();
        UsageError::new_err(format!("unknown input set {inputs}; valid: {}", valid.join(", ")))
    })
}

fn json_to_py(py: Python<'_>, v: &impl serde::Serialize) -> PyResult<Py<PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| Error::new_err(e.to_string()))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// A trained model (`slipsense train`'s model file in memory).
#[pyclass(module = "slipsense._slipsense", name = "Model", frozen)]
struct PyModel {
    est: Estimator,
}

#[pymethods]
impl PyModel {
    /// Predicted slip of every row of the samples (columns and config document).
    #[pyo3(signature = (cols, config=None))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        cols: &Bound<'py, PyDict>,
        config: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let set = samples_from_py(cols, config)?;
        let pred = py.detach(|| self.est.predict(&set)).map_err(lib_err)?;
        Ok(arr(py, pred))
    }

    /// Save as the model file (JSON) the CLI reads.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.est.save(&path)).map_err(lib_err)
    }

    /// The model file's JSON.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.est).map_err(|e| Error::new_err(e.to_string()))
    }

    /// The hyperparameters, as the model file holds them.
    #[getter]
    fn params(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        json_to_py(py, &self.est.hyperparameters)
    }

    /// How the fit stopped: `stop`, `steps`, `criterion`.
    #[getter]
    fn report(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        json_to_py(py, &self.est.report)
    }

    /// The regressor's name (`ann`, `gbm`, `rf`, `svr`).
    #[getter]
    fn regressor(&self) -> &'static str {
        self.est.hyperparameters.kind().name()
    }

    /// The input set's name.
    #[getter]
    fn inputs(&self) -> &'static str {
        self.est.inputs.name()
    }

    /// The seed of the fit.
    #[getter]
    fn seed(&self) -> u64 {
        self.est.seed
    }

    /// The pre-processing config the model's samples were made with (its JSON document).
    #[getter]
    fn preprocess_config(&self) -> String {
        self.est.preprocess.to_document()
    }
}

/// Train one regressor on every row (as `slipsense train`): a slip label outside -1 to 10 raises
/// `SamplesError` naming its row, as the CLI refuses it (the warning above 1 is the CLI's only).
#[pyfunction]
#[pyo3(signature = (cols, config, model, inputs, seed, sets, progress=None))]
#[allow(clippy::too_many_arguments)]
fn train(
    py: Python<'_>,
    cols: &Bound<'_, PyDict>,
    config: Option<&str>,
    model: &str,
    inputs: &str,
    seed: u64,
    sets: Vec<(String, String)>,
    progress: Option<Py<PyAny>>,
) -> PyResult<PyModel> {
    let set = samples_from_py(cols, config)?;
    set.check_slip(std::path::Path::new("samples")).map_err(lib_err)?;
    let hyper = hyperparameters(model, sets)?;
    let inputs = input_set(inputs)?;
    let est = run(py, progress, |hook| pipeline::train(&set, &hyper, inputs, seed, hook).map_err(pipe_err))?;
    Ok(PyModel { est })
}

/// Load a model file.
#[pyfunction]
fn load_model(py: Python<'_>, path: PathBuf) -> PyResult<PyModel> {
    let est = py.detach(|| Estimator::load(&path)).map_err(lib_err)?;
    Ok(PyModel { est })
}

/// A model from a model file's JSON text (`name` only names it in errors).
#[pyfunction]
fn model_from_json(json: &str, name: PathBuf) -> PyResult<PyModel> {
    Ok(PyModel { est: Estimator::from_json(json.as_bytes(), &name).map_err(lib_err)? })
}

fn matrix(x: &PyReadonlyArray2<'_, f64>) -> PyResult<Matrix> {
    let shape = x.shape();
    let (n, p) = (shape.first().copied().unwrap_or(0), shape.get(1).copied().unwrap_or(0));
    let data: Vec<f64> = x.as_array().iter().copied().collect();
    Matrix::new(data, n, p).map_err(lib_err)
}

/// A regressor fitted on a plain matrix with `train`'s scaling (scikit-learn's estimators).
#[pyclass(module = "slipsense._slipsense", name = "MatrixFit", frozen)]
struct PyMatrixFit {
    fit: ScaledFit,
    n_cols: usize,
}

#[pymethods]
impl PyMatrixFit {
    /// Predictions for the rows of `x`.
    fn predict<'py>(&self, py: Python<'py>, x: PyReadonlyArray2<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let m = matrix(&x)?;
        if m.n_cols() != self.n_cols {
            return Err(LearnError::new_err(
                LibLearnError::Shape { what: "input columns", expected: self.n_cols, got: m.n_cols() }.to_string(),
            ));
        }
        let pred = py.detach(|| self.fit.predict(&m)).map_err(lib_err)?;
        Ok(arr(py, pred))
    }

    /// How the fit stopped.
    #[getter]
    fn report(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        json_to_py(py, self.fit.fitted.report())
    }

    /// The scalers, the fitted regressor and the column count as JSON (for pickling).
    fn to_json(&self) -> PyResult<String> {
        let f = &self.fit;
        serde_json::to_string(&(&f.scaler, &f.target_scaler, &f.fitted, self.n_cols))
            .map_err(|e| Error::new_err(e.to_string()))
    }

    /// The inverse of `to_json`.
    #[staticmethod]
    fn from_json(json: &str) -> PyResult<PyMatrixFit> {
        let (scaler, target_scaler, fitted, n_cols) = serde_json::from_str(json)
            .map_err(|e| ModelFileError::new_err(format!("not a slipsense matrix fit: {e}")))?;
        Ok(PyMatrixFit { fit: ScaledFit { scaler, target_scaler, fitted }, n_cols })
    }
}

/// Fit `model` (with `--set` style `sets`) on the rows of `x` and targets `y`.
#[pyfunction]
#[pyo3(signature = (x, y, model, seed, sets, progress=None))]
fn fit_matrix(
    py: Python<'_>,
    x: PyReadonlyArray2<'_, f64>,
    y: PyReadonlyArray1<'_, f64>,
    model: &str,
    seed: u64,
    sets: Vec<(String, String)>,
    progress: Option<Py<PyAny>>,
) -> PyResult<PyMatrixFit> {
    let m = matrix(&x)?;
    let y = vec_of(&y);
    let hyper = hyperparameters(model, sets)?;
    let n_cols = m.n_cols();
    let fit = run(py, progress, |hook| ScaledFit::fit(&m, &y, &hyper, seed, hook).map_err(lib_err))?;
    Ok(PyMatrixFit { fit, n_cols })
}

/// The keys, defaults, valid ranges and meaning of a regressor's hyperparameters.
#[pyfunction]
fn params_doc(model: &str) -> PyResult<Vec<(&'static str, &'static str, &'static str, &'static str)>> {
    let kind = RegressorKind::from_name(model).map_err(lib_err)?;
    Ok(kind.params_doc().iter().map(|d| (d.key, d.default, d.valid, d.doc)).collect())
}

// ---------------------------------------------------------------------------------------------
// Commands that write folders

/// One run of a manifest: file, data set, nominal speed (km/h) and load (N).
type ManifestRow = (String, Option<u8>, Option<f64>, Option<f64>);

/// Simulate a plan (`paper`, a TOML file, or TOML text with `text=True`) into `out`; the
/// manifest's runs and the DAQ samples written.
#[pyfunction]
#[pyo3(signature = (plan, out, seed, format="csv", text=false, progress=None))]
fn simulate(
    py: Python<'_>,
    plan: &str,
    out: PathBuf,
    seed: u64,
    format: &str,
    text: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<(Vec<ManifestRow>, usize)> {
    let plan = if text {
        slipsense::sim::Plan::from_toml(plan)
            .map_err(|source| pipe_err(PipelineError::Plan { plan: "(dict)".into(), source }))?
    } else {
        pipeline::load_plan(plan).map_err(pipe_err)?
    };
    let format = parse_format(format)?;
    let done =
        run(py, progress, |hook| pipeline::simulate(&plan, seed, format, &out, &HookReporter(hook)).map_err(pipe_err))?;
    let runs = done.manifest.runs.into_iter().map(|r| (r.file, r.dataset, r.vx_kmh, r.fz_n)).collect();
    Ok((runs, done.samples))
}

/// Run an evaluation protocol on a samples file, writing its tables into `out`; the written
/// files' line and the warnings.
#[pyfunction]
#[pyo3(signature = (samples, protocol, inputs, regressors, test, seed, sets, out, progress=None))]
#[allow(clippy::too_many_arguments)]
fn evaluate(
    py: Python<'_>,
    samples: PathBuf,
    protocol: &str,
    inputs: Vec<String>,
    regressors: Vec<String>,
    test: Option<PathBuf>,
    seed: u64,
    sets: Vec<(String, String)>,
    out: PathBuf,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, usize, usize, Vec<String>)> {
    let mut hyperparameters = pipeline::RegressorSettings::paper();
    for (k, v) in &sets {
        hyperparameters.set(k, v).map_err(pipe_err)?;
    }
    let regressors =
        regressors.iter().map(|r| RegressorKind::from_name(r).map_err(lib_err)).collect::<PyResult<Vec<_>>>()?;
    let request = pipeline::EvaluateRequest {
        protocol: Protocol::parse(protocol).map_err(lib_err)?,
        inputs: pipeline::input_sets(&inputs).map_err(pipe_err)?,
        regressors,
        test,
        hyperparameters,
        unseen_plan: None,
    };
    let done = run(py, progress, |hook| {
        let prepared = pipeline::prepare_evaluate(&samples, &request, seed).map_err(pipe_err)?;
        let warnings = prepared.warnings.clone();
        let done = pipeline::run_evaluate(prepared, &out, &HookReporter(hook)).map_err(pipe_err)?;
        Ok((done, warnings))
    })?;
    let (done, warnings) = done;
    Ok((done.written, done.fits, done.at_limit, warnings))
}

/// The paper end to end (as `slipsense reproduce`); the summary line and the report's path.
#[pyfunction]
#[pyo3(signature = (out, seed, beyond=false, plan="paper".to_string(), progress=None))]
fn reproduce(
    py: Python<'_>,
    out: PathBuf,
    seed: u64,
    beyond: bool,
    plan: String,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, PathBuf)> {
    let plan = pipeline::load_plan_text(&plan).map_err(pipe_err)?;
    let done = run(py, progress, |hook| {
        pipeline::reproduce(&out, &plan, seed, beyond, &HookReporter(hook)).map_err(pipe_err)
    })?;
    Ok((done.summary.to_string(), done.report))
}

/// What a recording file holds (as `slipsense inspect --json`), as JSON text.
#[pyfunction]
fn inspect(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    let i = py.detach(|| recording::inspect::inspect(&path)).map_err(lib_err)?;
    serde_json::to_string(&i).map_err(|e| Error::new_err(e.to_string()))
}

/// Write recordings back as their canonical channels (as `slipsense convert`); per run: name,
/// rows, channels.
#[pyfunction]
#[pyo3(signature = (inputs, out, channels=None, rate=None))]
fn convert(
    py: Python<'_>,
    inputs: Vec<PathBuf>,
    out: PathBuf,
    channels: Option<PathBuf>,
    rate: Option<f64>,
) -> PyResult<Vec<(String, usize, Vec<String>)>> {
    let src = sources(channels, rate, None, None)?;
    let done = py.detach(|| pipeline::convert(&inputs, &src, &out, &pipeline::Silent).map_err(Box::new));
    let done = done.map_err(|e| pipe_err(*e))?;
    Ok(done.runs.into_iter().map(|r| (r.run, r.rows, r.channels.iter().map(|c| c.to_string()).collect())).collect())
}

// ---------------------------------------------------------------------------------------------
// Online

/// The online estimator (as `slipsense estimate`): blocks of samples in, one estimate per
/// revolution out.
#[pyclass(module = "slipsense._slipsense", name = "OnlineEstimator")]
struct PyOnline {
    inner: OnlineEstimator,
}

type EstimateRow = (String, usize, f64, f64, f64, f64, &'static str);

fn rows_of(it: impl Iterator<Item = slipsense::online::Estimate>) -> Vec<EstimateRow> {
    it.map(|e| (e.run, e.revolution, e.t_s, e.omega_rad_s, e.slip_pred, e.spread, e.flag)).collect()
}

fn online_err(e: slipsense::online::OnlineError) -> PyErr {
    OnlineError::new_err(e.to_string().replace('\n', " "))
}

#[pymethods]
impl PyOnline {
    #[new]
    #[pyo3(signature = (model, run=None))]
    fn new(model: &PyModel, run: Option<String>) -> PyResult<PyOnline> {
        let est = model.est.clone();
        let inner = match run {
            Some(run) => OnlineEstimator::with_meta(est, RunMeta { run, ..RunMeta::default() }),
            None => OnlineEstimator::new(est),
        }
        .map_err(online_err)?;
        Ok(PyOnline { inner })
    }

    /// Feed one block of samples; the estimates of the revolutions it completed.
    #[pyo3(signature = (t_s, az_g, ax_g=None, ay_g=None, angle_deg=None))]
    fn push(
        &mut self,
        py: Python<'_>,
        t_s: PyReadonlyArray1<'_, f64>,
        az_g: PyReadonlyArray1<'_, f64>,
        ax_g: Option<PyReadonlyArray1<'_, f64>>,
        ay_g: Option<PyReadonlyArray1<'_, f64>>,
        angle_deg: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Vec<EstimateRow>> {
        let owned = |a: &Option<PyReadonlyArray1<'_, f64>>| a.as_ref().map(vec_of);
        let (t, az, ax, ay, ang) = (vec_of(&t_s), vec_of(&az_g), owned(&ax_g), owned(&ay_g), owned(&angle_deg));
        let block = Block { t_s: &t, ax_g: ax.as_deref(), ay_g: ay.as_deref(), az_g: &az, angle_deg: ang.as_deref() };
        let inner = &mut self.inner;
        py.detach(|| inner.push(&block).map(rows_of)).map_err(online_err)
    }

    /// End of the stream: the estimates of what is left.
    fn finish(&mut self, py: Python<'_>) -> PyResult<Vec<EstimateRow>> {
        let inner = &mut self.inner;
        py.detach(|| inner.finish().map(rows_of)).map_err(online_err)
    }
}

/// The folds of `evaluate --protocol cv10` on these samples with `seed` (Data Set 4's rows):
/// per fold, the training and test row indices.
#[pyfunction]
#[pyo3(signature = (cols, seed, config=None))]
fn cv10_folds(cols: &Bound<'_, PyDict>, seed: u64, config: Option<&str>) -> PyResult<Vec<(Vec<usize>, Vec<usize>)>> {
    let set = samples_from_py(cols, config)?;
    let jobs = slipsense::eval::protocol::cv10_jobs_for(&set, seed, &[InputSet::Az]).map_err(lib_err)?;
    let first = RegressorKind::ALL.first().copied();
    Ok(jobs.into_iter().filter(|j| Some(j.regressor) == first).map(|j| (j.train, j.test)).collect())
}

/// NRMS, %, of predictions `y_hat` against `y` (METHOD.md's metric, as the tables report it).
#[pyfunction]
fn nrms(y: Vec<f64>, y_hat: Vec<f64>) -> PyResult<f64> {
    Ok(slipsense::eval::Metrics::compute(&y, &y_hat).map_err(lib_err)?.nrms_pct)
}

/// The registry's regressor names and the input set names.
#[pyfunction]
fn names() -> (Vec<&'static str>, Vec<&'static str>) {
    (RegressorKind::ALL.iter().map(|k| k.name()).collect(), InputSet::EVERY.iter().map(|i| i.name()).collect())
}

#[pymodule]
fn _slipsense(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("RecordingError", py.get_type::<RecordingError>())?;
    m.add("SamplesError", py.get_type::<SamplesError>())?;
    m.add("ModelFileError", py.get_type::<ModelFileError>())?;
    m.add("LearnError", py.get_type::<LearnError>())?;
    m.add("PlanError", py.get_type::<PlanError>())?;
    m.add("PreprocessError", py.get_type::<PreprocessError>())?;
    m.add("EvalError", py.get_type::<EvalError>())?;
    m.add("OnlineError", py.get_type::<OnlineError>())?;
    m.add("UsageError", py.get_type::<UsageError>())?;
    m.add("OutputError", py.get_type::<OutputError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyModel>()?;
    m.add_class::<PyMatrixFit>()?;
    m.add_class::<PyOnline>()?;
    m.add_function(wrap_pyfunction!(read_recording, m)?)?;
    m.add_function(wrap_pyfunction!(check_recording, m)?)?;
    m.add_function(wrap_pyfunction!(write_recording, m)?)?;
    m.add_function(wrap_pyfunction!(preprocess_paths, m)?)?;
    m.add_function(wrap_pyfunction!(preprocess_recordings, m)?)?;
    m.add_function(wrap_pyfunction!(read_samples, m)?)?;
    m.add_function(wrap_pyfunction!(write_samples, m)?)?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    m.add_function(wrap_pyfunction!(load_model, m)?)?;
    m.add_function(wrap_pyfunction!(model_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(fit_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(params_doc, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(inspect, m)?)?;
    m.add_function(wrap_pyfunction!(convert, m)?)?;
    m.add_function(wrap_pyfunction!(names, m)?)?;
    m.add_function(wrap_pyfunction!(cv10_folds, m)?)?;
    m.add_function(wrap_pyfunction!(nrms, m)?)?;
    Ok(())
}
