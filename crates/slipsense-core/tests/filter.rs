//! The core's filter on its own: the streamed passes against the whole-signal one, `f32`
//! against `f64`, and the errors of bad inputs (the library's tests hold it to scipy's
//! fixtures).

use slipsense_core::filter::{self, BackwardStart, FilterError};

/// The scipy fixtures the library is tested on: `butter(4, 400, fs=10000, output='sos')` (the
/// paper's filter at 10 kHz), and `sosfiltfilt` of a signal through it.
fn csv(name: &str) -> Vec<Vec<f64>> {
    let path = format!("{}/../slipsense/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    text.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect()
}

fn sos() -> [[f64; 6]; 2] {
    let rows = csv("butter_sos_order4_400hz_fs10k.csv");
    std::array::from_fn(|k| std::array::from_fn(|j| rows[k][j]))
}

fn signal(n: usize) -> Vec<f64> {
    (0..n).map(|i| (i as f64 * 0.013).sin() * 30.0 + (i as f64 * 0.31).cos() * 3.0 + 1.0).collect()
}

fn zero_phase<R: slipsense_core::Real>(sos: &[[R; 6]], x: &[R]) -> Vec<R> {
    let mut zi = vec![[R::ZERO; 2]; sos.len()];
    filter::zi(sos, &mut zi).unwrap();
    let mut out = vec![R::ZERO; x.len()];
    let mut state = vec![[R::ZERO; 2]; sos.len()];
    let mut scratch = vec![R::ZERO; filter::padlen(sos)];
    filter::filtfilt(sos, &zi, x, &mut out, &mut state, &mut scratch).unwrap();
    out
}

#[test]
fn equals_scipy_sosfiltfilt() {
    let rows = csv("sosfiltfilt_order4_400hz_fs10k.csv");
    let (x, y): (Vec<f64>, Vec<f64>) = rows.iter().map(|r| (r[0], r[1])).unzip();
    let got = zero_phase(&sos(), &x);
    let d = got.iter().zip(&y).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    // The signal is O(100) g; 1e-12 absolute is about 50 ulp at that scale (as the library's test).
    assert!(d < 1e-12, "max |diff| {d:e}");
}

#[test]
fn streamed_forward_and_end_backward_give_the_whole_signal_bits() {
    let x = signal(3000);
    let whole = zero_phase(&sos(), &x);
    let pl = filter::padlen(&sos());
    let mut zi = [[0.0; 2]; 2];
    filter::zi(&sos(), &mut zi).unwrap();
    // Forward from the state at the signal's start, in blocks of 7; then the backward pass
    // from batch's odd extension at the end.
    let mut state = [[0.0; 2]; 2];
    filter::forward_state_at_start(&sos(), &zi, &x[..pl + 1], &mut state).unwrap();
    let mut fwd = x.clone();
    for block in fwd.chunks_mut(7) {
        filter::filter_in_place(&sos(), &mut state, block);
    }
    let mut back = [[0.0; 2]; 2];
    let mut scratch = vec![0.0; pl];
    let start = BackwardStart::End { raw_tail: &x[x.len() - pl - 1..], state: &state };
    filter::backward(&sos(), &zi, &mut fwd, start, &mut back, &mut scratch).unwrap();
    assert_eq!(fwd, whole);
}

#[test]
fn a_cut_backward_pass_agrees_after_the_margin() {
    let x = signal(4000);
    let whole = zero_phase(&sos(), &x);
    let m = filter::margin(&sos());
    assert!((200..400).contains(&m), "margin {m}");
    let mut zi = [[0.0; 2]; 2];
    filter::zi(&sos(), &mut zi).unwrap();
    let mut state = [[0.0; 2]; 2];
    filter::forward_state_at_start(&sos(), &zi, &x, &mut state).unwrap();
    let cut = 2500;
    let mut fwd = x[..cut].to_vec();
    filter::filter_in_place(&sos(), &mut state, &mut fwd);
    let mut back = [[0.0; 2]; 2];
    filter::backward(&sos(), &zi, &mut fwd, BackwardStart::Cut, &mut back, &mut []).unwrap();
    let scale = whole.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let worst = (0..cut - m).map(|i| (fwd[i] - whole[i]).abs()).fold(0.0, f64::max);
    assert!(worst <= 1e-12 * scale, "worst {worst:e} of {scale}");
    // ... and not within the margin's first samples (the transient is real).
    assert!((fwd[cut - 1] - whole[cut - 1]).abs() > 1e-9 * scale);
}

#[test]
fn f32_follows_f64_within_its_precision() {
    let x = signal(5000);
    let want = zero_phase(&sos(), &x);
    let sos32: Vec<[f32; 6]> = sos().iter().map(|s| s.map(|c| c as f32)).collect();
    let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
    let got = zero_phase(&sos32, &x32);
    let scale = want.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let worst = got.iter().zip(&want).map(|(&g, &w)| (g as f64 - w).abs()).fold(0.0, f64::max);
    assert!(worst <= 1e-4 * scale, "worst {worst:e} of {scale}");
}

#[test]
fn bad_inputs_are_errors() {
    let x = signal(40);
    let mut zi = [[0.0; 2]; 2];
    filter::zi(&sos(), &mut zi).unwrap();
    let pl = filter::padlen(&sos());
    assert_eq!(pl, 15);
    let (mut out, mut state) = (vec![0.0; 40], [[0.0; 2]; 2]);
    let short = filter::filtfilt(&sos(), &zi, &x[..pl], &mut out[..pl], &mut state, &mut [0.0; 15]);
    assert_eq!(short, Err(FilterError::TooShort { len: 15, padlen: 15 }));
    let scratch = filter::filtfilt(&sos(), &zi, &x, &mut out, &mut state, &mut [0.0; 14]);
    assert_eq!(scratch, Err(FilterError::LengthMismatch { input: 15, output: 14 }));
    let empty: [[f64; 6]; 0] = [];
    assert_eq!(filter::filtfilt(&empty, &[], &x, &mut out, &mut [], &mut []), Err(FilterError::EmptySos));
    let mut a0 = sos();
    a0[1][3] = 2.0;
    assert!(matches!(filter::check(&a0), Err(FilterError::InvalidSos { section: 1, .. })));
    let mut nan = sos();
    nan[0][4] = f64::NAN;
    assert!(matches!(filter::check(&nan), Err(FilterError::InvalidSos { section: 0, .. })));
}
