//! Issue 10, Deliver 8: `cargo test` replays the committed fuzz corpus (`fuzz/corpus/<target>/`)
//! on stable, through the same checks as the fuzz targets (`fuzz/src/harness.rs`, included
//! here): no panic, even one a reader catches with `catch_unwind` (the panic hook below counts
//! every one before any unwinding), and the peak live heap within the bound, measured by
//! the same counting allocator.
//!
//! One test, replaying every kind in turn, because the allocation counters are process-wide.

#[path = "../../../fuzz/src/harness.rs"]
#[allow(dead_code)]
mod harness;

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use harness::{check, Counting, Kind};

#[global_allocator]
static ALLOC: Counting = Counting;

/// Every panic seen, with the corpus file being replayed when it happened.
static PANICS: Mutex<Vec<String>> = Mutex::new(Vec::new());
static CURRENT: Mutex<String> = Mutex::new(String::new());

/// Corpus files that still fail, each with the reason it is not fixed here. Remove an entry once
/// its file passes.
///
/// None now. The three TDMS reproducers that fuzzing `recording_tdms` found (`crash-alloc-*`: a
/// peak of 1.1 to 1.9 GB live from a 28 KB file, or more than 2 GiB asked at once, all from
/// `tdms-rs` 2.0 allocating a segment's declared length) pass since the TDMS reader is our own
/// and checks every declared length against the bytes left in the file.
const KNOWN_FAILURES: &[&str] = &[];

fn corpus(kind: Kind) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus").join(kind.name())
}

#[test]
fn every_corpus_input_is_read_without_a_panic_and_within_the_allocation_bound() {
    std::panic::set_hook(Box::new(|info| {
        let at = CURRENT.lock().map(|c| c.clone()).unwrap_or_default();
        if let Ok(mut p) = PANICS.lock() {
            p.push(format!("{at}: {info}"));
        }
    }));
    let mut over = Vec::new();
    let mut known = 0;
    let mut replayed = 0;
    for kind in Kind::ALL {
        let dir = corpus(kind);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{}: empty corpus", dir.display());
        for f in files {
            let name = format!("{}/{}", kind.name(), f.file_name().unwrap().to_string_lossy());
            if KNOWN_FAILURES.contains(&name.as_str()) {
                known += 1;
                continue;
            }
            let data = std::fs::read(&f).unwrap();
            *CURRENT.lock().unwrap() = name.clone();
            // A panic that escapes is caught here only so that the replay goes on and reports
            // every failing file; the hook has counted it already.
            if let Ok(Err(e)) = std::panic::catch_unwind(|| check(kind, &data)) {
                over.push(format!("{name}: {e}"));
            }
            replayed += 1;
        }
    }
    let _ = std::panic::take_hook();
    let panics = PANICS.lock().unwrap();
    assert!(panics.is_empty(), "{} panics replaying the corpus:\n{}", panics.len(), panics.join("\n"));
    assert!(over.is_empty(), "{} inputs over the allocation bound:\n{}", over.len(), over.join("\n"));
    assert!(replayed > 0);
    assert_eq!(known, KNOWN_FAILURES.len(), "a known failure's file is gone: update KNOWN_FAILURES");
}
