//! A small safe API over libsvm 3.24 (its `svm.cpp`, vendored in `libsvm/` and compiled by
//! `build.rs`): the eps-SVR solver of METHOD.md §5, as R `e1071::svm` calls it. This is the only
//! FFI in the crate.
//!
//! The one change to libsvm's source (marked `[slipsense]` there): a kernel row of the RBF kernel
//! on dense rows is formed four dot products at a time, each still one in-order sum, so every
//! kernel value, and so the solver's path and the model, is the double libsvm's own loop gives.
//! That is what scikit-learn's dense libsvm build gains over a sparse `svm_node` walk.
//!
//! - [`Problem`] copies dense rows into libsvm's `svm_node` arrays (every column, index 1..=d, then
//!   the `-1` terminator) and owns that memory. libsvm's model points its support vectors into the
//!   problem's rows (`free_sv = 0`), so a [`Model`] borrows its [`Problem`].
//! - [`Model`] owns the `svm_model` and frees it on drop (`svm_free_and_destroy_model`).
//! - The settings are checked by `svm_check_parameter` before training; a refusal, a null model or
//!   a non-finite result is a [`LearnError::Solver`].
//! - libsvm writes its progress (`.`, `*`, `optimization finished, #iter = N`, `nSV = ...`) through
//!   one global print function. It is set once, for the whole process, to a callback that appends
//!   to a **thread-local** buffer; `svm_train` runs on the calling thread, so each fit reads back
//!   exactly its own output even when fits run side by side under rayon. The library never prints,
//!   and the `#iter` count survives as the fit's step count.
//!
//! One exception that cannot be captured: when the solver hits its iteration cap, libsvm 3.24
//! writes `WARNING: reaching max number of iterations` with `fprintf(stderr, ...)`, not through the
//! print function. The cap is known ([`max_iter`]), so the fit still reports `Stop::MaxSteps`.

use std::cell::RefCell;
use std::ffi::CStr;
use std::os::raw::{c_char, c_int};
use std::sync::Once;

/// The declarations of `libsvm/svm.h` this module calls, with its layouts.
#[allow(non_camel_case_types, non_snake_case, dead_code)]
mod sys {
    use std::os::raw::{c_char, c_double, c_int};

    pub const EPSILON_SVR: c_int = 3;
    pub const RBF: c_int = 2;

    #[repr(C)]
    #[derive(Debug, Clone, Copy)]
    pub struct svm_node {
        pub index: c_int,
        pub value: c_double,
    }

    #[repr(C)]
    pub struct svm_problem {
        pub l: c_int,
        pub y: *mut c_double,
        pub x: *mut *mut svm_node,
    }

    #[repr(C)]
    pub struct svm_parameter {
        pub svm_type: c_int,
        pub kernel_type: c_int,
        pub degree: c_int,
        pub gamma: c_double,
        pub coef0: c_double,
        pub cache_size: c_double,
        pub eps: c_double,
        pub C: c_double,
        pub nr_weight: c_int,
        pub weight_label: *mut c_int,
        pub weight: *mut c_double,
        pub nu: c_double,
        pub p: c_double,
        pub shrinking: c_int,
        pub probability: c_int,
    }

    #[repr(C)]
    pub struct svm_model {
        pub param: svm_parameter,
        pub nr_class: c_int,
        pub l: c_int,
        pub SV: *mut *mut svm_node,
        pub sv_coef: *mut *mut c_double,
        pub rho: *mut c_double,
        pub probA: *mut c_double,
        pub probB: *mut c_double,
        pub sv_indices: *mut c_int,
        pub label: *mut c_int,
        pub nSV: *mut c_int,
        pub free_sv: c_int,
    }

    // The layouts svm.h gives on every 64-bit target (LP64 and LLP64 alike).
    #[cfg(target_pointer_width = "64")]
    const _: () = {
        assert!(std::mem::size_of::<svm_node>() == 16);
        assert!(std::mem::size_of::<svm_problem>() == 24);
        assert!(std::mem::size_of::<svm_parameter>() == 104);
        assert!(std::mem::size_of::<svm_model>() == 184);
        assert!(std::mem::offset_of!(svm_model, sv_coef) == 120);
        assert!(std::mem::offset_of!(svm_model, rho) == 128);
    };

    extern "C" {
        pub fn svm_train(prob: *const svm_problem, param: *const svm_parameter) -> *mut svm_model;
        pub fn svm_check_parameter(prob: *const svm_problem, param: *const svm_parameter) -> *const c_char;
        pub fn svm_free_and_destroy_model(model_ptr_ptr: *mut *mut svm_model);
        pub fn svm_get_nr_sv(model: *const svm_model) -> c_int;
        pub fn svm_get_sv_indices(model: *const svm_model, sv_indices: *mut c_int);
        pub fn svm_predict(model: *const svm_model, x: *const svm_node) -> c_double;
        pub fn svm_set_print_string_function(print_func: Option<unsafe extern "C" fn(*const c_char)>);
    }
}

use super::LearnError;

/// libsvm's solver settings for an eps-SVR with the RBF kernel `exp(-gamma |u - v|^2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EpsSvr {
    /// RBF `gamma`.
    pub gamma: f64,
    /// Penalty `C`.
    pub cost: f64,
    /// Tube half-width `p` (e1071 `epsilon`).
    pub epsilon: f64,
    /// Stopping tolerance `eps` on the maximal KKT violation.
    pub tolerance: f64,
    /// Kernel cache in MB; e1071's `cachesize` default is 40.
    pub cache_mb: f64,
    /// libsvm's shrinking heuristic; e1071's `shrinking` default is on.
    pub shrinking: bool,
}

impl EpsSvr {
    /// The `svm_parameter` libsvm reads; fields an eps-SVR does not use keep e1071's defaults
    /// (degree 3, coef0 0, nu 0.5, no class weights, no probability model).
    fn parameter(&self) -> sys::svm_parameter {
        sys::svm_parameter {
            svm_type: sys::EPSILON_SVR,
            kernel_type: sys::RBF,
            degree: 3,
            gamma: self.gamma,
            coef0: 0.0,
            cache_size: self.cache_mb,
            eps: self.tolerance,
            C: self.cost,
            nr_weight: 0,
            weight_label: std::ptr::null_mut(),
            weight: std::ptr::null_mut(),
            nu: 0.5,
            p: self.epsilon,
            shrinking: c_int::from(self.shrinking),
            probability: 0,
        }
    }
}

/// libsvm 3.24's iteration cap (`Solver::Solve`: `max(10000000, l > INT_MAX/100 ? INT_MAX : 100*l)`),
/// where `l` is the solver's variable count: `2 * rows` for an eps-SVR (one `a_i`, one `a*_i` each).
pub(crate) fn max_iter(rows: usize) -> usize {
    let l = rows.saturating_mul(2);
    let int_max = c_int::MAX as usize;
    let cap = if l > int_max / 100 { int_max } else { 100 * l };
    cap.max(10_000_000)
}

thread_local! {
    /// What libsvm printed on this thread since the last [`Problem::train`] began.
    static OUTPUT: RefCell<String> = const { RefCell::new(String::new()) };
}

/// libsvm's print function: append to this thread's buffer. Never unwinds into C.
unsafe extern "C" fn capture(text: *const c_char) {
    if text.is_null() {
        return;
    }
    // SAFETY: libsvm passes a NUL-terminated buffer (`vsprintf` into a stack array) that lives
    // for the duration of this call.
    let text = unsafe { CStr::from_ptr(text) }.to_string_lossy();
    let _ = OUTPUT.try_with(|out| {
        if let Ok(mut out) = out.try_borrow_mut() {
            out.push_str(&text);
        }
    });
}

/// Route libsvm's global print function to [`capture`], once per process; `Once` orders this
/// write before every `svm_train` call that follows it on any thread.
fn install_print_hook() {
    static HOOK: Once = Once::new();
    // SAFETY: sets libsvm's static function pointer; `capture` has the C signature it expects.
    HOOK.call_once(|| unsafe { sys::svm_set_print_string_function(Some(capture)) });
}

/// The `N` of libsvm's last `#iter = N` line, if it printed one.
fn parse_iterations(output: &str) -> Option<usize> {
    let (_, rest) = output.rsplit_once("#iter = ")?;
    let digits: &str = rest.split(|c: char| !c.is_ascii_digit()).next()?;
    digits.parse().ok()
}

/// A training set in libsvm's layout: `n` rows of `d + 1` nodes (indices 1..=d, then -1).
pub(crate) struct Problem {
    nodes: Vec<sys::svm_node>,
    rows: Vec<*mut sys::svm_node>,
    y: Vec<f64>,
    n_cols: usize,
}

/// The node array of one dense row: every column, index 1..=d, then the terminator.
fn row_nodes(row: &[f64], out: &mut Vec<sys::svm_node>) {
    // d <= c_int::MAX - 1 is checked by the callers, so the index cannot wrap
    out.extend(row.iter().zip(1..).map(|(&value, index)| sys::svm_node { index, value }));
    out.push(sys::svm_node { index: -1, value: 0.0 });
}

impl Problem {
    /// Copy `y.len()` row-major rows of `d` columns from `x` (already scaled as the caller wants).
    pub(crate) fn new(x: &[f64], d: usize, y: &[f64]) -> Result<Problem, LearnError> {
        let n = y.len();
        if d == 0 || n == 0 {
            return Err(LearnError::Empty);
        }
        if x.len() != n * d {
            return Err(LearnError::Shape { what: "libsvm problem values", expected: n * d, got: x.len() });
        }
        // libsvm counts rows (2 n solver variables for an SVR) and column indices in C ints
        let int_max = c_int::MAX as usize;
        if n > int_max / 2 || d >= int_max {
            return Err(LearnError::Solver(format!("{n} rows x {d} columns exceed libsvm's int sizes")));
        }
        let mut nodes = Vec::with_capacity(n * (d + 1));
        for row in x.chunks_exact(d) {
            row_nodes(row, &mut nodes);
        }
        let base = nodes.as_mut_ptr();
        // pointers into `nodes`' heap buffer, which is never resized or moved after this
        let rows = (0..n).map(|i| base.wrapping_add(i * (d + 1))).collect();
        Ok(Problem { nodes, rows, y: y.to_vec(), n_cols: d })
    }

    /// Number of rows.
    pub(crate) fn n_rows(&self) -> usize {
        self.y.len()
    }

    /// Train an eps-SVR with `svm_train`; returns the model and libsvm's iteration count (`#iter`).
    pub(crate) fn train(&self, settings: &EpsSvr) -> Result<(Model<'_>, usize), LearnError> {
        install_print_hook();
        debug_assert_eq!(self.nodes.len(), self.rows.len() * (self.n_cols + 1));
        let param = settings.parameter();
        let l = c_int::try_from(self.n_rows()).map_err(|_| LearnError::Solver("too many rows for libsvm".into()))?;
        // libsvm declares the problem `const` and never writes through these pointers
        let prob = sys::svm_problem { l, y: self.y.as_ptr().cast_mut(), x: self.rows.as_ptr().cast_mut() };
        // SAFETY: `prob` points at `self`'s rows (each ending in a -1 node) and targets, `param`
        // has no weight arrays; the returned message, if any, is a static C string.
        let refusal = unsafe { sys::svm_check_parameter(&prob, &param) };
        if !refusal.is_null() {
            // SAFETY: non-null messages of svm_check_parameter are NUL-terminated literals.
            let why = unsafe { CStr::from_ptr(refusal) }.to_string_lossy();
            return Err(LearnError::Solver(format!("libsvm rejected the settings {settings:?}: {why}")));
        }
        OUTPUT.with(|out| out.borrow_mut().clear());
        // SAFETY: as above; svm_train copies what it keeps except the support-vector row pointers,
        // which stay valid because the returned `Model` borrows `self`.
        let ptr = unsafe { sys::svm_train(&prob, &param) };
        let output = OUTPUT.with(|out| std::mem::take(&mut *out.borrow_mut()));
        if ptr.is_null() {
            return Err(LearnError::Solver("libsvm's svm_train returned no model".into()));
        }
        let model = Model { ptr, problem: self };
        let iterations = parse_iterations(&output).ok_or_else(|| {
            LearnError::Solver(format!("libsvm printed no iteration count (output: {:?})", output.trim()))
        })?;
        Ok((model, iterations))
    }
}

/// A model returned by `svm_train`, freed on drop; its support vectors live in the [`Problem`].
pub(crate) struct Model<'p> {
    ptr: *mut sys::svm_model,
    problem: &'p Problem,
}

impl Drop for Model<'_> {
    fn drop(&mut self) {
        // SAFETY: `ptr` came from svm_train and is freed only here; `free_sv = 0`, so libsvm
        // leaves the problem's rows alone.
        unsafe { sys::svm_free_and_destroy_model(&mut self.ptr) };
    }
}

impl Model<'_> {
    /// Number of support vectors (rows with a non-zero coefficient).
    pub(crate) fn n_support(&self) -> usize {
        // SAFETY: `ptr` is a live model.
        usize::try_from(unsafe { sys::svm_get_nr_sv(self.ptr) }).unwrap_or(0)
    }

    /// The support vectors' training rows, 0-based and ascending (libsvm's `sv_indices` - 1).
    pub(crate) fn support_rows(&self) -> Vec<usize> {
        let l = self.n_support();
        let mut idx: Vec<c_int> = vec![0; l];
        if l > 0 {
            // SAFETY: writes exactly `l` ints, the model's support-vector count.
            unsafe { sys::svm_get_sv_indices(self.ptr, idx.as_mut_ptr()) };
        }
        let n = self.problem.n_rows();
        idx.into_iter().filter_map(|i| usize::try_from(i).ok()?.checked_sub(1)).filter(|&i| i < n).collect()
    }

    /// The coefficients `a_i - a*_i` of the support vectors, in [`Model::support_rows`] order.
    pub(crate) fn coefficients(&self) -> Vec<f64> {
        let l = self.n_support();
        if l == 0 {
            return Vec::new();
        }
        // SAFETY: for a regression model libsvm allocates `sv_coef[0]` with `l` doubles.
        unsafe {
            let coef = *(*self.ptr).sv_coef;
            if coef.is_null() {
                return Vec::new();
            }
            std::slice::from_raw_parts(coef, l).to_vec()
        }
    }

    /// The offset `rho` of the decision function `f(z) = sum coef_i K(sv_i, z) - rho`.
    pub(crate) fn rho(&self) -> f64 {
        // SAFETY: svm_train allocates `rho` with one entry for a regression model.
        unsafe {
            let rho = (*self.ptr).rho;
            if rho.is_null() {
                f64::NAN
            } else {
                *rho
            }
        }
    }

    /// libsvm's own `svm_predict` for one row of the problem's width (the check of our own kernel).
    #[cfg(test)]
    pub(crate) fn predict(&self, row: &[f64]) -> Result<f64, LearnError> {
        let d = self.problem.n_cols;
        if row.len() != d {
            return Err(LearnError::Shape { what: "libsvm predict columns", expected: d, got: row.len() });
        }
        let mut nodes = Vec::with_capacity(row.len() + 1);
        row_nodes(row, &mut nodes);
        // SAFETY: `nodes` ends in the -1 terminator; the model and its support vectors are live.
        Ok(unsafe { sys::svm_predict(self.ptr, nodes.as_ptr()) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> EpsSvr {
        EpsSvr { gamma: 0.5, cost: 10.0, epsilon: 0.01, tolerance: 1e-3, cache_mb: 40.0, shrinking: true }
    }

    /// A smooth 1-D target on 40 points.
    fn sine() -> (Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (0..40).map(|i| f64::from(i) / 8.0 - 2.5).collect();
        let y = x.iter().map(|v| v.sin()).collect();
        (x, y)
    }

    #[test]
    fn cap_follows_libsvm_source() {
        // l = 2 n solver variables: 1e7 until 2 n * 100 exceeds it, INT_MAX past INT_MAX / 100
        assert_eq!(max_iter(1996), 10_000_000);
        assert_eq!(max_iter(50_000), 10_000_000);
        assert_eq!(max_iter(50_001), 10_000_200);
        assert_eq!(max_iter(20_000_000), c_int::MAX as usize);
    }

    #[test]
    fn parses_iteration_line() {
        let out = "....*\nWARNING: using -h 0 may be faster\n*\noptimization finished, #iter = 12345\nnu = 0.3\n";
        assert_eq!(parse_iterations(out), Some(12345));
        assert_eq!(parse_iterations("obj = -1, rho = 2\n"), None);
    }

    #[test]
    fn fits_a_sine_and_reports_its_iterations() {
        let (x, y) = sine();
        let problem = Problem::new(&x, 1, &y).unwrap();
        let (model, iterations) = problem.train(&settings()).unwrap();
        assert!(iterations > 0);
        let rows = model.support_rows();
        assert_eq!(rows.len(), model.n_support());
        assert!(rows.windows(2).all(|w| w[0] < w[1]) && rows.iter().all(|&r| r < 40));
        let coef = model.coefficients();
        assert_eq!(coef.len(), rows.len());
        // the equality constraint sum (a_i - a*_i) = 0 and the box |a_i - a*_i| <= C
        assert!(coef.iter().sum::<f64>().abs() <= 1e-9 && coef.iter().all(|a| a.abs() <= 10.0 + 1e-12));
        // eps-SVR fits inside the tube up to the tolerance
        for (&xi, &yi) in x.iter().zip(&y) {
            assert!((model.predict(&[xi]).unwrap() - yi).abs() <= 0.01 + 2e-3, "x = {xi}");
        }
        assert!(matches!(model.predict(&[0.0, 1.0]), Err(LearnError::Shape { .. })));
    }

    #[test]
    fn output_is_captured_per_thread() {
        // fits on several threads at once each read their own #iter: equal to the same fit alone
        let (x, y) = sine();
        let alone = |eps: f64| {
            let problem = Problem::new(&x, 1, &y).unwrap();
            let (_, iterations) = problem.train(&EpsSvr { epsilon: eps, ..settings() }).unwrap();
            iterations
        };
        let want: Vec<usize> = [0.001, 0.01, 0.05, 0.2].iter().map(|&e| alone(e)).collect();
        assert!(want.windows(2).any(|w| w[0] != w[1]), "the fits differ in their counts: {want:?}");
        for _ in 0..5 {
            let got: Vec<usize> = std::thread::scope(|s| {
                let handles: Vec<_> = [0.001, 0.01, 0.05, 0.2].iter().map(|&e| s.spawn(move || alone(e))).collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            assert_eq!(got, want);
        }
    }

    #[test]
    fn refusals_are_errors() {
        let (x, y) = sine();
        assert!(matches!(Problem::new(&x, 2, &y), Err(LearnError::Shape { .. })));
        assert!(matches!(Problem::new(&[], 1, &[]), Err(LearnError::Empty)));
        let problem = Problem::new(&x, 1, &y).unwrap();
        // libsvm's own check: "C <= 0"
        match problem.train(&EpsSvr { cost: -1.0, ..settings() }) {
            Err(LearnError::Solver(msg)) => assert!(msg.contains("C <= 0"), "{msg}"),
            other => panic!("{:?}", other.map(|(_, i)| i)),
        };
    }
}
