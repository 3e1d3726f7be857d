//! Issue 10, cause 1: corrupt Parquet samples are a one-line error naming the file, with no panic
//! at all (a panic hook counts every panic, even one caught later). The committed files are
//! `samples_53.parquet` with a few bytes changed (seed 20261217); with parquet 53.4 each panicked
//! inside the crate (subtract with overflow, "not implemented" in thrift, a negative column chunk
//! range, a range end out of bounds).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use slipsense::samples::SampleSet;

static PANICS: AtomicUsize = AtomicUsize::new(0);

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hostile").join(name)
}

#[test]
fn corrupt_samples_parquet_is_an_error_naming_the_file_never_a_panic() {
    std::panic::set_hook(Box::new(|_| {
        PANICS.fetch_add(1, Ordering::SeqCst);
    }));
    for name in [
        "panic_subtract_overflow.parquet",
        "panic_not_implemented.parquet",
        "panic_negative_chunk.parquet",
        "panic_range_end.parquet",
    ] {
        let e = SampleSet::read(&data(name)).expect_err(name).to_string();
        assert!(e.contains(name) && !e.contains('\n'), "{e}");
        assert!(!e.contains("decoder failed"), "a panic was caught: {e}");
    }
    let _ = std::panic::take_hook();
    assert_eq!(PANICS.load(Ordering::SeqCst), 0, "panics inside the Parquet reader");
}
