//! # slipsense
//!
//! Slip ratio of a tire from a triaxial accelerometer glued to its inner liner, one estimate per
//! revolution, without the vehicle's speed. This crate implements Xu, Tang, Askari, Zhou and
//! Khajepour, *A Direct Slip Ratio Estimation Method based on an Intelligent Tire and Machine
//! Learning*, as made exact by the project's `METHOD.md`.
//!
//! The modules follow the paper's flowchart, and the data flows through them in this order:
//!
//! ```text
//! Recording ──dsp──> filtered channels ──revolution──> Sample rows ──learn──> Model ──eval──> Report
//!    ^
//!  sim (flat-belt rig + tire)      io: recording (CSV, NI TDMS, Parquet, manifest, channel map)
//! ```
//!
//! - [`recording`]: one run's raw channels ([`recording::Recording`]) and their readers and
//!   writers (CSV, NI TDMS, Parquet), the campaign [`recording::Manifest`] and channel maps.
//! - [`sim`]: the built-in flat-belt test rig: a tire rolling with a slip programme, from physics,
//!   producing recordings and their truth files.
//! - [`dsp`]: the paper's 400 Hz Butterworth low-pass, applied zero-phase with scipy's
//!   `sosfiltfilt` conventions, and the integration and peak refinement used on the contact patch.
//! - [`revolution`]: split a recording into revolutions, find the contact patch (points B and D
//!   of `v_z`), sample the ±35° window at 20 angles per axis, and label it.
//! - [`samples`]: the per-revolution [`samples::SampleSet`] and its CSV/Parquet files, which
//!   record the [`revolution::PreprocessConfig`] that made them ([`config`]: the config as a
//!   versioned JSON document, set by key, compared setting by setting).
//! - [`learn`]: min-max scaling and the four regressors (ANN, GBM, RF, SVR) with the semantics of
//!   the R packages the paper used.
//! - [`eval`]: NRMS and the protocols: the paper's Table II 70/30 splits and 10-fold CV, and
//!   beyond it leave one speed, load or run out, unseen conditions and holdout.
//! - [`report`]: tables, figures and the HTML report.
//! - [`pipeline`]: the commands' orchestration over many recordings and fits (simulate,
//!   pre-process, evaluate, reproduce, analyze), with progress through [`pipeline::Reporter`].
//! - [`campaign`]: the glue of many recordings into one sample set.
//! - [`seed`]: the sub-seeds every random choice draws from the one printed seed.
//!
//! The library never prints and never exits: every failure is a typed error that names the file,
//! channel, row or value at fault, and the `slipsense` binary turns it into a one-line message.
#![deny(missing_docs)]

pub mod analysis;
pub mod campaign;
pub mod config;
pub mod cpu;
pub mod dsp;
pub mod error;
pub mod eval;
pub mod learn;
pub mod online;
pub mod pipeline;
pub mod recording;
pub mod report;
pub mod revolution;
pub mod samples;
pub mod seed;
pub mod sim;
pub mod util;

pub use error::Error;

/// Standard gravity, m/s², the unit of every acceleration channel (g).
pub const G: f64 = 9.80665;
