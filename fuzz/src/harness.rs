//! What every fuzz target and the corpus replay test check (issue 10, Deliver 8): one public entry
//! point per input kind ([`Kind`]) is fed the bytes, and it must
//!
//! - return, never panic (a panic caught inside a reader counts too: libFuzzer's panic hook, and
//!   the replay test's, see it before any `catch_unwind` does);
//! - keep its peak live heap within the bound of the issue: 64 MiB + 8 x the input's size + the
//!   bytes of what it returned ([`check`]: the live heap it left, measured before the result is
//!   dropped). The last term is the bound's `min(declared rows, limit) x columns x 8` taken at the
//!   rows the reader actually kept, which is never more, so a reader that allocates for rows a
//!   file only declares is caught. For plans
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
use slipsense::recording::{self, ChannelMap, Manifest};
use slipsense::samples::SampleSet;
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
    /// A LabVIEW measurement file, through `recording::read` on a `.lvm` file.
    RecordingLvm,
    /// An ASAM MDF4 recording, through `recording::read` on a `.mf4` file (the `falcon_mdf` crate).
    RecordingMdf4,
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
    pub const ALL: [Kind; 11] = [
        Kind::RecordingCsv,
        Kind::RecordingTdms,
        Kind::RecordingParquet,
        Kind::RecordingLvm,
        Kind::RecordingMdf4,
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
            Kind::RecordingMdf4 => "recording_mdf4",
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
            Kind::RecordingMdf4 => Some("mf4"),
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

/// The fuzz folder (the fuzz crate's, or seen from the library's replay test).
fn fuzz_dir() -> PathBuf {
    let m = Path::new(env!("CARGO_MANIFEST_DIR"));
    if m.join("fuzz_targets").is_dir() {
        m.to_path_buf()
    } else {
        m.join("../../fuzz")
    }
}

/// A small valid recording (0.1 s at 10 kHz, a slip channel) written once as CSV text, which a
/// fuzzed channel map reads.
fn fixed_recording() -> &'static Path {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let mut csv = String::from("t_s,ax_g,ay_g,az_g,angle_deg,slip\n");
        for i in 0..1000 {
            let t = i as f64 * 1e-4;
            let w = (t * 400.0).sin();
            csv.push_str(&format!("{t},{},{},{},{},0.01\n", 30.0 * w, 5.0 * w, 200.0 * w, (t * 3600.0) % 360.0));
        }
        let path = scratch().join("fixed.csv");
        if let Err(e) = std::fs::write(&path, csv) {
            panic!("slipsense-fuzz: cannot write the fixed recording: {e}");
        }
        path
    })
}

/// The samples a fuzzed model predicts: the seed corpus's samples with features (from
/// `seed.py`, default pre-processing config, as the corpus's models).
fn fixed_samples() -> &'static SampleSet {
    static SAMPLES: OnceLock<SampleSet> = OnceLock::new();
    SAMPLES.get_or_init(|| {
        let path = fuzz_dir().join("corpus/samples_csv/seed-samples_features.csv");
        SampleSet::read(&path).unwrap_or_else(|e| panic!("slipsense-fuzz: the fixed samples: {e}"))
    })
}

/// Feed `data` to `kind`'s entry point (from `file` for the file kinds), and return what it
/// returned, so that the caller can count the bytes it keeps before dropping it.
fn run(kind: Kind, data: &[u8], file: Option<&Path>) -> Box<dyn std::any::Any> {
    let text = || String::from_utf8_lossy(data);
    let named = Path::new("fuzz-input");
    match (kind, file) {
        (
            Kind::RecordingCsv
            | Kind::RecordingTdms
            | Kind::RecordingParquet
            | Kind::RecordingLvm
            | Kind::RecordingMdf4,
            Some(f),
        ) => Box::new(recording::read(f, &ChannelMap::default())),
        (Kind::SamplesCsv | Kind::SamplesParquet, Some(f)) => Box::new(SampleSet::read_with(f)),
        (Kind::Model, _) => Box::new(Estimator::from_json(data, named).map(|est| est.predict(fixed_samples()))),
        (Kind::Plan, _) => Box::new(Plan::from_toml(&text()).map(|_| ())),
        (Kind::Manifest, _) => Box::new(Manifest::from_toml(&text(), named).map(|_| ())),
        (Kind::ChannelMap, _) => {
            Box::new(ChannelMap::from_toml(&text()).map(|map| recording::read(fixed_recording(), &map)))
        }
        (_, None) => Box::new(()),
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
    let result = run(kind, data, file.as_deref());
    CAP.store(usize::MAX, Ordering::Relaxed);
    // the bytes of what the entry point returned: the rows it kept (or an error, a few bytes)
    let kept = LIVE.load(Ordering::Relaxed).saturating_sub(before);
    drop(result);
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
