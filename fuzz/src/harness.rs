//! What every fuzz target and the corpus replay test check (issue 10, Deliver 8): one public entry
//! point per input kind ([`Kind`]) is fed the bytes, and it must
//!
//! - return, never panic (a panic caught inside a reader counts too: libFuzzer's panic hook, and
//!   the replay test's, see it before any `catch_unwind` does);
//! - keep its peak live heap within the bound of the issue: 64 MiB + 8 x the input's size + the
//!   rows it returned x their columns x 8 bytes ([`check`]). The last term is the bound's
//!   `min(declared rows, limit) x columns x 8` taken at the rows the reader actually kept, which is
//!   never more, so a reader that allocates for rows a file only declares is caught. For plans
//!   the bound covers parsing and validation, not simulation.
//!
//! This file is shared: `fuzz/src/lib.rs` makes it a module of the fuzz crate, and
//! `crates/slipsense/tests/fuzz_corpus.rs` includes it by path, so it uses nothing but
//! `slipsense` and std.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

use slipsense::learn::model::Estimator;
use slipsense::recording::{self, ChannelMap, Format, Manifest, Recording, Reference, Series};
use slipsense::revolution::{Features, PreprocessConfig};
use slipsense::samples::{Sample, SampleSet, N_ANGLES};
use slipsense::sim::Plan;

/// The fixed part of the allocation bound, bytes.
pub const BASE_BYTES: usize = 64 << 20;
/// Allowed bytes per input byte.
pub const PER_INPUT_BYTE: usize = 8;
/// Beyond the bound, an allocation that would take the live heap this far over it aborts at
/// once (with a message), before the machine runs out of memory.
pub const HARD_EXTRA_BYTES: usize = 2 << 30;

/// The input kinds: each names its corpus folder `fuzz/corpus/<name>/` and its fuzz target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A recording in CSV, through `recording::read` on a `.csv` file.
    RecordingCsv,
    /// A recording in NI TDMS, through `recording::read` on a `.tdms` file.
    RecordingTdms,
    /// A recording in Parquet, through `recording::read` on a `.parquet` file.
    RecordingParquet,
    /// A LabVIEW measurement file, through `recording::read` on a `.lvm` file (an unknown format
    /// until the LabVIEW reader is merged).
    RecordingLvm,
    /// A samples CSV, through `SampleSet::read_with`.
    SamplesCsv,
    /// A samples Parquet file, through `SampleSet::read_with`.
    SamplesParquet,
    /// A model file, through `Estimator::from_json`, and when it loads, `predict` on fixed samples.
    Model,
    /// A simulation plan, through `Plan::from_toml` (parsing and validation only).
    Plan,
    /// A campaign manifest, through `Manifest::from_toml`.
    Manifest,
    /// A channel map, through `ChannelMap::from_toml`, and when it loads, reading a fixed CSV
    /// recording through it.
    ChannelMap,
}

impl Kind {
    /// Every kind.
    pub const ALL: [Kind; 10] = [
        Kind::RecordingCsv,
        Kind::RecordingTdms,
        Kind::RecordingParquet,
        Kind::RecordingLvm,
        Kind::SamplesCsv,
        Kind::SamplesParquet,
        Kind::Model,
        Kind::Plan,
        Kind::Manifest,
        Kind::ChannelMap,
    ];

    /// The target's (and corpus folder's) name.
    pub fn name(self) -> &'static str {
        match self {
            Kind::RecordingCsv => "recording_csv",
            Kind::RecordingTdms => "recording_tdms",
            Kind::RecordingParquet => "recording_parquet",
            Kind::RecordingLvm => "recording_lvm",
            Kind::SamplesCsv => "samples_csv",
            Kind::SamplesParquet => "samples_parquet",
            Kind::Model => "model",
            Kind::Plan => "plan",
            Kind::Manifest => "manifest",
            Kind::ChannelMap => "channel_map",
        }
    }

    /// The extension of the temporary file the bytes are written to, for the kinds read from a
    /// file (the readers pick the format by extension).
    fn extension(self) -> Option<&'static str> {
        match self {
            Kind::RecordingCsv | Kind::SamplesCsv => Some("csv"),
            Kind::RecordingTdms => Some("tdms"),
            Kind::RecordingParquet | Kind::SamplesParquet => Some("parquet"),
            Kind::RecordingLvm => Some("lvm"),
            Kind::Model | Kind::Plan | Kind::Manifest | Kind::ChannelMap => None,
        }
    }
}

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static CAP: AtomicUsize = AtomicUsize::new(usize::MAX);

/// A global allocator over [`System`] that counts live bytes and their peak, and aborts when an
/// allocation would take the live heap above the current hard cap ([`HARD_EXTRA_BYTES`]).
pub struct Counting;

impl Counting {
    fn grow(size: usize) {
        let live = LIVE.fetch_add(size, Ordering::Relaxed) + size;
        PEAK.fetch_max(live, Ordering::Relaxed);
    }

    fn refuse_above_cap(size: usize) {
        let live = LIVE.load(Ordering::Relaxed).saturating_add(size);
        let cap = CAP.load(Ordering::Relaxed);
        if live > cap {
            // No more checks while reporting (the message itself may allocate).
            CAP.store(usize::MAX, Ordering::Relaxed);
            let _ = writeln!(
                std::io::stderr(),
                "slipsense-fuzz: an allocation of {size} bytes would take the live heap to {live} bytes, above the \
                 hard cap of {cap} bytes"
            );
            std::process::abort();
        }
    }
}

// SAFETY: every call is forwarded to `System` unchanged; only counters are updated around it.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        Counting::refuse_above_cap(layout.size());
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            Counting::grow(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        Counting::refuse_above_cap(layout.size());
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            Counting::grow(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // A moving realloc holds both blocks for a moment: count the new one in full.
        Counting::refuse_above_cap(new_size);
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            Counting::grow(new_size);
            LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        }
        p
    }
}

/// Whether [`Counting`] is the global allocator (else the bound cannot be checked).
fn counting_is_installed() -> bool {
    let before = LIVE.load(Ordering::Relaxed);
    let probe = std::hint::black_box(vec![0u8; 4096]);
    let seen = LIVE.load(Ordering::Relaxed) >= before + 4096;
    drop(probe);
    seen
}

/// The process's scratch folder for the inputs read from files.
fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = if Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
        let dir = base.join(format!("slipsense-fuzz-{}", std::process::id()));
        if let Err(e) = std::fs::create_dir_all(&dir) {
            panic!("slipsense-fuzz: cannot create the scratch folder {}: {e}", dir.display());
        }
        dir
    })
}

/// A small valid recording (0.1 s at 10 kHz, a slip channel on the DAQ clock) written once as
/// CSV, which a fuzzed channel map reads.
fn fixed_recording() -> &'static Path {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let n = 1000;
        let t_s: Vec<f64> = (0..n).map(|i| i as f64 * 1e-4).collect();
        let wave = |k: f64| t_s.iter().map(|t| k * (t * 400.0).sin()).collect::<Vec<f64>>();
        let rec = Recording {
            name: "fixed".into(),
            ax_g: wave(30.0),
            ay_g: wave(5.0),
            az_g: wave(200.0),
            angle_deg: Some(t_s.iter().map(|t| (t * 3600.0) % 360.0).collect()),
            reference: Reference {
                slip: Some(Series { t_s: t_s.clone(), values: vec![0.01; n] }),
                ..Reference::default()
            },
            t_s,
        };
        let path = scratch().join("fixed.csv");
        if let Err(e) = recording::write(&path, &rec, Format::Csv) {
            panic!("slipsense-fuzz: cannot write the fixed recording: {e}");
        }
        path
    })
}

/// Sixteen plausible samples made with the default pre-processing config (what the models in the
/// corpus were trained on), which a fuzzed model predicts.
fn fixed_samples() -> &'static SampleSet {
    static SAMPLES: OnceLock<SampleSet> = OnceLock::new();
    SAMPLES.get_or_init(|| {
        let rows = (0..16)
            .map(|i| {
                let k = i as f64 / 16.0;
                let window = |a: f64| -> [f64; N_ANGLES] {
                    std::array::from_fn(|j| a * (1.0 + k) * ((j as f64 - 9.5) / 3.0).cos())
                };
                Sample {
                    run: "fixed".into(),
                    dataset: Some(1),
                    revolution: i,
                    t_s: i as f64 * 0.1,
                    omega_rad_s: 50.0 + k,
                    vx_kmh: 60.0,
                    fz_n: 4020.0,
                    slip: Some(0.04 * k - 0.02),
                    fx_n: Some(1000.0 * k),
                    ax: window(30.0),
                    ay: window(3.0),
                    az: window(-150.0),
                    features: Some(Features {
                        z_min: -150.0,
                        z_lp: 10.0 + k,
                        z_tp: 12.0,
                        z_diff: 2.0 - k,
                        patch_deg: 25.0,
                        patch_s: 0.004,
                    }),
                }
            })
            .collect();
        SampleSet::new(rows, PreprocessConfig::default())
    })
}

fn recording_bytes(r: &Recording) -> usize {
    let series = |s: &Option<Series>| s.as_ref().map_or(0, |s| s.t_s.len() + s.values.len());
    let f = &r.reference;
    let values = r.t_s.len()
        + r.ax_g.len()
        + r.ay_g.len()
        + r.az_g.len()
        + r.angle_deg.as_ref().map_or(0, Vec::len)
        + series(&f.slip)
        + series(&f.fx_n)
        + series(&f.fz_n)
        + series(&f.vx_kmh);
    8 * values + r.name.len()
}

fn samples_bytes(s: &SampleSet, extra: &[(String, Vec<f64>)]) -> usize {
    let rows: usize = s.rows.iter().map(|r| std::mem::size_of::<Sample>() + r.run.len()).sum();
    rows + extra.iter().map(|(name, v)| name.len() + 8 * v.len()).sum::<usize>()
}

/// Feed `data` to `kind`'s entry point (from `file` for the file kinds); the bytes of data it
/// returned (its rows x columns x 8).
fn run(kind: Kind, data: &[u8], file: Option<&Path>) -> usize {
    let text = || String::from_utf8_lossy(data);
    let named = Path::new("fuzz-input");
    match (kind, file) {
        (Kind::RecordingCsv | Kind::RecordingTdms | Kind::RecordingParquet | Kind::RecordingLvm, Some(f)) => {
            recording::read(f, &ChannelMap::default()).map_or(0, |r| recording_bytes(&r))
        }
        (Kind::SamplesCsv | Kind::SamplesParquet, Some(f)) => {
            SampleSet::read_with(f).map_or(0, |(s, extra)| samples_bytes(&s, &extra))
        }
        (Kind::Model, _) => match Estimator::from_json(data, named) {
            Ok(est) => est.predict(fixed_samples()).map_or(0, |p| 8 * p.len()),
            Err(_) => 0,
        },
        (Kind::Plan, _) => {
            let _ = Plan::from_toml(&text());
            0
        }
        (Kind::Manifest, _) => {
            let _ = Manifest::from_toml(&text(), named);
            0
        }
        (Kind::ChannelMap, _) => match ChannelMap::from_toml(&text()) {
            Ok(map) => recording::read(fixed_recording(), &map).map_or(0, |r| recording_bytes(&r)),
            Err(_) => 0,
        },
        (_, None) => 0,
    }
}

/// Feed `data` to `kind`'s entry point and check its peak live heap against the bound (module
/// docs). An error says by how much it went over. Panics inside the entry point are not caught
/// here: the caller's panic hook must see them.
pub fn check(kind: Kind, data: &[u8]) -> Result<(), String> {
    if !counting_is_installed() {
        return Err("slipsense-fuzz: the counting allocator is not the global allocator".into());
    }
    // Set-up (the scratch file, the fixed inputs) is outside the measurement.
    let file = match kind.extension() {
        Some(ext) => {
            let path = scratch().join(format!("input.{ext}"));
            std::fs::write(&path, data).map_err(|e| format!("slipsense-fuzz: cannot write {}: {e}", path.display()))?;
            Some(path)
        }
        None => None,
    };
    match kind {
        Kind::Model => {
            fixed_samples();
        }
        Kind::ChannelMap => {
            fixed_recording();
        }
        _ => {}
    }
    let before = LIVE.load(Ordering::Relaxed);
    let soft = BASE_BYTES.saturating_add(PER_INPUT_BYTE.saturating_mul(data.len()));
    PEAK.store(before, Ordering::Relaxed);
    CAP.store(before.saturating_add(soft).saturating_add(HARD_EXTRA_BYTES), Ordering::Relaxed);
    let kept = run(kind, data, file.as_deref());
    CAP.store(usize::MAX, Ordering::Relaxed);
    let peak = PEAK.load(Ordering::Relaxed).saturating_sub(before);
    let bound = soft.saturating_add(kept);
    if peak > bound {
        return Err(format!(
            "{}: {} input bytes made a peak of {peak} live bytes, above the bound of {bound} bytes (64 MiB + 8 x \
             input + {kept} bytes kept)",
            kind.name(),
            data.len()
        ));
    }
    Ok(())
}
