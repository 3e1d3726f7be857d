//! Zero-phase filtering against scipy.signal 1.17 `sosfiltfilt` (fixture copied from
//! /work/shared/reference/sosfiltfilt_order4_400hz_fs10k.csv: x and scipy's y for
//! `butter(4, 400, output='sos', fs=10000)`), and its properties.

use slipsense::dsp::{butter_lowpass_sos, padlen, sosfilt_zi, sosfiltfilt, sosfiltfilt_into, DspError};

fn fixture() -> (Vec<f64>, Vec<f64>) {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sosfiltfilt_order4_400hz_fs10k.csv"))
            .unwrap();
    let mut x = Vec::new();
    let mut y = Vec::new();
    for l in text.lines().skip(1) {
        let (a, b) = l.split_once(',').unwrap();
        x.push(a.parse().unwrap());
        y.push(b.parse().unwrap());
    }
    (x, y)
}

#[test]
fn matches_scipy_sosfiltfilt() {
    // scipy.signal 1.17 sosfiltfilt(butter(4, 400, output='sos', fs=10000), x).
    let (x, want) = fixture();
    assert_eq!(x.len(), 3000);
    let sos = butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    let got = sosfiltfilt(&sos, &x).unwrap();
    let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let d = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    eprintln!("sosfiltfilt: max |diff| {d:e} (signal max |y| {scale})");
    // The signal is O(100) g; 1e-12 absolute is about 50 ulp at that scale.
    assert!(d < 1e-12, "max |diff| {d:e}");
}

#[test]
fn padlen_follows_scipy() {
    // scipy: 3 * (2*n_sections + 1 - min(#b2==0, #a2==0)).
    let s4 = butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    assert_eq!(padlen(&s4), 15);
    let s3 = butter_lowpass_sos(3, 400.0, 10_000.0).unwrap();
    assert_eq!(padlen(&s3), 12);
    let s1 = butter_lowpass_sos(1, 400.0, 10_000.0).unwrap();
    assert_eq!(padlen(&s1), 6);
}

#[test]
fn zi_is_the_step_steady_state() {
    // Filtering a constant 1 from zi must give exactly the constant DC response from sample 0.
    let sos = butter_lowpass_sos(5, 300.0, 10_000.0).unwrap();
    let mut state = sosfilt_zi(&sos);
    let mut x = vec![1.0; 200];
    slipsense::dsp::sosfilt_in_place(&sos, &mut state, &mut x);
    for v in x {
        assert!((v - 1.0).abs() < 1e-12, "{v}");
    }
}

#[test]
fn dc_passes_with_unit_gain() {
    let sos = butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    let y = sosfiltfilt(&sos, &[85.25; 100]).unwrap();
    for v in y {
        assert!((v - 85.25).abs() < 1e-11, "{v}");
    }
}

#[test]
fn a_reversed_signal_filters_to_the_reversed_output() {
    // Away from the ends, forward-backward filtering commutes with time reversal. Near the ends
    // the two runs start from different initial states (scipy's sosfiltfilt behaves the same: its
    // own difference is 1.05 at the first sample and 1.0e-12 beyond 300 samples on this signal),
    // so the property is checked on the interior.
    let (x, _) = fixture();
    let sos = butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    let y = sosfiltfilt(&sos, &x).unwrap();
    let xr: Vec<f64> = x.iter().rev().copied().collect();
    let yr: Vec<f64> = sosfiltfilt(&sos, &xr).unwrap().into_iter().rev().collect();
    let n = y.len();
    let d = y[300..n - 300].iter().zip(&yr[300..n - 300]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(d < 1e-11, "max |diff| {d:e}");
    // ...and the ends do differ, so the test would see a reversed-input bug (e.g. a missing pass).
    assert!((y[0] - yr[0]).abs() > 1e-3);
}

#[test]
fn a_line_passes_unchanged_in_the_interior() {
    // Unit DC gain and zero phase: a ramp comes out as the same ramp once the start-up transient
    // of the steady-state-of-a-constant initial condition has decayed (scipy: 3.0e-11 beyond 200
    // samples, 6.8e-3 at the ends).
    let sos = butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    let x: Vec<f64> = (0..1000).map(|i| 3.0 + 0.01 * i as f64).collect();
    let y = sosfiltfilt(&sos, &x).unwrap();
    let d = x[200..800].iter().zip(&y[200..800]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(d < 1e-10, "max |diff| {d:e}");
}

#[test]
fn too_short_input_is_an_error_naming_the_lengths() {
    let sos = butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    assert_eq!(sosfiltfilt(&sos, &[1.0; 15]), Err(DspError::TooShort { len: 15, padlen: 15 }));
    assert!(sosfiltfilt(&sos, &[1.0; 16]).is_ok(), "padlen + 1 is just enough");
    assert_eq!(sosfiltfilt(&sos, &[]), Err(DspError::TooShort { len: 0, padlen: 15 }));
    let msg = sosfiltfilt(&sos, &[1.0; 10]).unwrap_err().to_string();
    assert!(msg.contains("10") && msg.contains("15"), "{msg}");
}

#[test]
fn bad_sections_and_lengths_are_errors() {
    assert_eq!(sosfiltfilt(&[], &[1.0; 100]), Err(DspError::EmptySos));
    let bad = [[1.0, 0.0, 0.0, 2.0, 0.0, 0.0]];
    assert!(matches!(sosfiltfilt(&bad, &[1.0; 100]), Err(DspError::InvalidSos { section: 0, .. })));
    let sos = butter_lowpass_sos(2, 400.0, 10_000.0).unwrap();
    let mut out = vec![0.0; 5];
    assert!(matches!(sosfiltfilt_into(&sos, &[1.0; 100], &mut out), Err(DspError::LengthMismatch { .. })));
}

/// This thread's CPU time, s (Linux `/proc/thread-self/schedstat`; wall time elsewhere), so
/// that the figure does not depend on how many other jobs share the machine.
fn cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
        .map(|ns| ns * 1e-9)
        .unwrap_or_else(|| std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64())
}

#[test]
#[ignore]
fn sosfiltfilt_throughput() {
    // Run with --ignored --nocapture: M samples/s of the order-4 filter, best of 5, CPU time.
    let sos = butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    let x: Vec<f64> = (0..4_000_000).map(|i| ((i as f64) * 0.001).sin() * 80.0).collect();
    let mut y = vec![0.0; x.len()];
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t0 = cpu_s();
        sosfiltfilt_into(&sos, &x, &mut y).unwrap();
        best = best.min(cpu_s() - t0);
    }
    eprintln!("sosfiltfilt order 4: {:.1} M samples/s ({:.1} ms CPU for 4 M)", 4.0 / best, best * 1e3);
    let (mut a, mut b, mut c) = (vec![0.0; x.len()], vec![0.0; x.len()], vec![0.0; x.len()]);
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t0 = cpu_s();
        slipsense::dsp::sosfiltfilt_into3(&sos, [&x, &x, &x], [&mut a, &mut b, &mut c]).unwrap();
        best = best.min(cpu_s() - t0);
    }
    eprintln!(
        "sosfiltfilt_into3 order 4: {:.1} M samples/s per channel ({:.1} ms CPU for 3 x 4 M)",
        12.0 / best,
        best * 1e3
    );
}

#[test]
fn three_channels_at_once_equal_one_at_a_time() {
    // Same arithmetic in the same order per channel: bit-identical results, for the unrolled
    // two-section path (order 4) and the general one (order 5).
    let (x, _) = fixture();
    let y: Vec<f64> = x.iter().map(|v| 0.5 * v - 3.0).rev().collect();
    let z: Vec<f64> = x.iter().map(|v| v.sin()).collect();
    for order in [4, 5] {
        let sos = butter_lowpass_sos(order, 400.0, 10_000.0).unwrap();
        let (mut a, mut b, mut c) = (vec![0.0; x.len()], vec![0.0; x.len()], vec![0.0; x.len()]);
        slipsense::dsp::sosfiltfilt_into3(&sos, [&x, &y, &z], [&mut a, &mut b, &mut c]).unwrap();
        assert_eq!(a, sosfiltfilt(&sos, &x).unwrap());
        assert_eq!(b, sosfiltfilt(&sos, &y).unwrap());
        assert_eq!(c, sosfiltfilt(&sos, &z).unwrap());
    }
    let sos = butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    let (mut a, mut b, mut c) = (vec![0.0; 10], vec![0.0; 10], vec![0.0; 9]);
    let r = slipsense::dsp::sosfiltfilt_into3(&sos, [&x[..10], &x[..10], &x[..10]], [&mut a, &mut b, &mut c]);
    assert!(matches!(r, Err(DspError::LengthMismatch { .. })));
    let mut c = vec![0.0; 10];
    let r = slipsense::dsp::sosfiltfilt_into3(&sos, [&x[..10], &x[..10], &x[..10]], [&mut a, &mut b, &mut c]);
    assert_eq!(r, Err(DspError::TooShort { len: 10, padlen: 15 }));
}

#[test]
fn three_channels_appended_equal_one_at_a_time_after_what_the_vectors_held() {
    // sosfiltfilt_append3 (revolution::preprocess's filter, segment after segment): each
    // channel's output appended, bit-identical to it alone, what the vector held kept; the
    // two-section path (order 4, at 10 and 20 kHz) and the general one (order 5).
    let (x, _) = fixture();
    let y: Vec<f64> = x.iter().map(|v| 0.5 * v - 3.0).rev().collect();
    let z: Vec<f64> = x.iter().map(|v| v.sin()).collect();
    for (order, fs) in [(4, 10_000.0), (4, 20_000.0), (5, 10_000.0)] {
        let sos = butter_lowpass_sos(order, 400.0, fs).unwrap();
        let (mut a, mut b, mut c) = (vec![1.5; 7], vec![f64::NAN; 3], Vec::new());
        slipsense::dsp::sosfiltfilt_append3(&sos, [&x, &y, &z], [&mut a, &mut b, &mut c]).unwrap();
        assert_eq!(a[..7], [1.5; 7]);
        assert!(b[..3].iter().all(|v| v.is_nan()));
        assert_eq!(a[7..], sosfiltfilt(&sos, &x).unwrap()[..]);
        assert_eq!(b[3..], sosfiltfilt(&sos, &y).unwrap()[..]);
        assert_eq!(c, sosfiltfilt(&sos, &z).unwrap());
    }
    let sos = butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
    let r = slipsense::dsp::sosfiltfilt_append3(&sos, [&x[..10], &x[..10], &x[..9]], [&mut a, &mut b, &mut c]);
    assert!(matches!(r, Err(DspError::LengthMismatch { .. })));
    let r = slipsense::dsp::sosfiltfilt_append3(&sos, [&x[..15], &x[..15], &x[..15]], [&mut a, &mut b, &mut c]);
    assert_eq!(r, Err(DspError::TooShort { len: 15, padlen: 15 }));
    assert!(a.is_empty() && b.is_empty() && c.is_empty(), "nothing appended on an error");
    let r = slipsense::dsp::sosfiltfilt_append3(&sos, [&x[..16], &x[..16], &x[..16]], [&mut a, &mut b, &mut c]);
    assert!(r.is_ok() && a.len() == 16, "padlen + 1 is just enough");
}

#[test]
fn other_orders_and_rates_match_scipy() {
    // scipy.signal 1.17.1 sosfiltfilt(butter(N, fc, output='sos', fs=fs), x) for order 3
    // (a first-order section: b2 = a2 = 0, padlen 12), order 6 (three sections, the general
    // kernel) and order 4 at 25 kHz; generated by bench/dsp_fixtures.py.
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sosfiltfilt_more.csv")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let col = |j: usize| rows.iter().map(|r| r[j]).collect::<Vec<f64>>();
    let x = col(0);
    for (j, (n, fc, fs)) in [(3, 400.0, 10_000.0), (6, 1000.0, 10_000.0), (4, 400.0, 25_000.0)].into_iter().enumerate()
    {
        let want = col(j + 1);
        let sos = butter_lowpass_sos(n, fc, fs).unwrap();
        let got = sosfiltfilt(&sos, &x).unwrap();
        let d = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        eprintln!("order {n} fc {fc} fs {fs}: max |diff| {d:e}");
        assert!(d < 1e-12, "order {n} fc {fc} fs {fs}: max |diff| {d:e}");
    }
}
