//! Issue 10, cause 6: `analyze` on samples whose values are finite but huge (az windows of 1e308)
//! looped for ever in the axis computation. Every figure now either draws or the command fails
//! with one line naming the figure and the range, well within a second per figure.

use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;

use slipsense::pipeline;
use slipsense::revolution::PreprocessConfig;
use slipsense::samples::SampleSet;

fn samples() -> SampleSet {
    SampleSet::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hostile/samples_53.parquet")).unwrap()
}

/// `analyze` on `set`, in a thread that must answer within 60 s.
fn analyze(set: SampleSet) -> Result<(), String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("s.csv");
        set.write(&file).unwrap();
        let r =
            pipeline::analyze(&[file], None, &PreprocessConfig::default(), &dir.path().join("out"), &pipeline::Silent);
        let _ = tx.send(r.map(|_| ()).map_err(|e| e.to_string()));
    });
    rx.recv_timeout(Duration::from_secs(60)).expect("analyze did not end within 60 s")
}

#[test]
fn az_windows_of_1e308_end_with_a_one_line_error_or_figures() {
    for case in 0..3 {
        let mut set = samples();
        for (i, s) in set.rows.iter_mut().enumerate() {
            for v in s.az.iter_mut() {
                *v = match case {
                    0 => 1e308,            // every window at 1e308
                    1 if i == 3 => -1e308, // one row at -1e308
                    1 => *v,
                    _ => {
                        if i % 2 == 0 {
                            1e308
                        } else {
                            -1e308
                        }
                    } // a span that overflows
                };
            }
        }
        match analyze(set) {
            Ok(()) => {}
            Err(e) => {
                assert_eq!(e.lines().count(), 1, "{e}");
                assert!(e.contains("cannot be drawn") && e.len() < 300, "case {case}: {e}");
            }
        }
    }
}

#[test]
fn ordinary_samples_still_draw() {
    assert_eq!(analyze(samples()), Ok(()));
}
