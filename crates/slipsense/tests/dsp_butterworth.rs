//! Butterworth design against scipy.signal 1.17 `butter(N, fc, output='sos', fs=fs)`
//! (fixtures copied from /work/shared/reference/).

use slipsense::dsp::{butter_lowpass_sos, DspError, MAX_ORDER};

fn fixture_designs() -> Vec<(usize, f64, f64, Vec<[f64; 6]>)> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/butter_designs.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut out = Vec::new();
    for (key, sos) in v.as_object().unwrap() {
        // key: order{N}_fc{FC}_fs{FS}
        let parts: Vec<&str> = key.split('_').collect();
        let n: usize = parts[0].trim_start_matches("order").parse().unwrap();
        let fc: f64 = parts[1].trim_start_matches("fc").parse().unwrap();
        let fs: f64 = parts[2].trim_start_matches("fs").parse().unwrap();
        let sections: Vec<[f64; 6]> = sos
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                let c: Vec<f64> = s.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
                [c[0], c[1], c[2], c[3], c[4], c[5]]
            })
            .collect();
        out.push((n, fc, fs, sections));
    }
    out
}

/// Largest absolute coefficient difference between two designs (panics on shape mismatch).
fn max_diff(a: &[[f64; 6]], b: &[[f64; 6]]) -> f64 {
    assert_eq!(a.len(), b.len(), "section count");
    a.iter().zip(b).flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs())).fold(0.0, f64::max)
}

#[test]
fn all_fixture_designs_match_scipy() {
    // scipy.signal 1.17 butter(..., output='sos', fs=10000): orders 2, 3, 4, 6; fc 200, 400, 1000 Hz.
    let designs = fixture_designs();
    assert_eq!(designs.len(), 12);
    let mut worst: f64 = 0.0;
    for (n, fc, fs, want) in &designs {
        let got = butter_lowpass_sos(*n, *fc, *fs).unwrap();
        let d = max_diff(&got, want);
        // Coefficients are O(1); 4 ulp of 1.0 is 9e-16.
        assert!(d <= 1e-15, "order {n} fc {fc}: max |diff| {d:e}\n got {got:?}\nwant {want:?}");
        // Zeros that scipy puts exactly at 0 (b2 or a2 of a first-order section) must be exact,
        // since sosfiltfilt's padlen counts them.
        for (g, w) in got.iter().zip(want) {
            assert_eq!(g[2] == 0.0, w[2] == 0.0);
            assert_eq!(g[5] == 0.0, w[5] == 0.0);
        }
        if d > 0.0 {
            eprintln!("order {n} fc {fc}: max |diff| {d:e}");
        }
        worst = worst.max(d);
    }
    eprintln!("butter designs: worst |diff| {worst:e}");
}

#[test]
fn order4_400hz_matches_the_csv_fixture() {
    // scipy.signal 1.17 butter(4, 400, output='sos', fs=10000), csv with 17 significant digits.
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/butter_sos_order4_400hz_fs10k.csv"))
            .unwrap();
    let want: Vec<[f64; 6]> = text
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [c[0], c[1], c[2], c[3], c[4], c[5]]
        })
        .collect();
    let got = butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    let d = max_diff(&got, &want);
    assert!(d <= 1e-15, "max |diff| {d:e}");
}

#[test]
fn dc_gain_is_one_and_nyquist_gain_is_zero() {
    // Butterworth low-pass: |H(1)| = 1, H(-1) = 0 (all zeros at z = -1).
    for n in [1, 2, 5, 8, 13] {
        let sos = butter_lowpass_sos(n, 400.0, 25_000.0).unwrap();
        let dc: f64 = sos.iter().map(|s| (s[0] + s[1] + s[2]) / (s[3] + s[4] + s[5])).product();
        assert!((dc - 1.0).abs() < 1e-12, "order {n}: dc gain {dc}");
        let ny: f64 = sos.iter().map(|s| (s[0] - s[1] + s[2]) / (s[3] - s[4] + s[5])).product();
        assert!(ny.abs() < 1e-12, "order {n}: nyquist gain {ny}");
        assert_eq!(sos.len(), n.div_ceil(2));
    }
}

#[test]
fn minus_3db_at_the_cutoff() {
    // |H(e^{jw})|^2 = 1/2 at w = 2 pi fc/fs for any order (Butterworth definition with prewarping).
    for n in [2, 4, 7] {
        let (fc, fs) = (400.0, 10_000.0);
        let sos = butter_lowpass_sos(n, fc, fs).unwrap();
        let w = 2.0 * std::f64::consts::PI * fc / fs;
        let (c1, s1, c2, s2) = (w.cos(), w.sin(), (2.0 * w).cos(), (2.0 * w).sin());
        let mut mag2 = 1.0;
        for s in &sos {
            let (nr, ni) = (s[0] + s[1] * c1 + s[2] * c2, -(s[1] * s1 + s[2] * s2));
            let (dr, di) = (s[3] + s[4] * c1 + s[5] * c2, -(s[4] * s1 + s[5] * s2));
            mag2 *= (nr * nr + ni * ni) / (dr * dr + di * di);
        }
        assert!((mag2 - 0.5).abs() < 1e-12, "order {n}: |H|^2 {mag2}");
    }
}

#[test]
fn invalid_designs_are_errors() {
    assert_eq!(butter_lowpass_sos(0, 400.0, 10_000.0), Err(DspError::InvalidOrder { order: 0, max: MAX_ORDER }));
    assert!(butter_lowpass_sos(1, 400.0, 10_000.0).is_ok(), "order 1 is just inside");
    assert!(butter_lowpass_sos(MAX_ORDER, 400.0, 10_000.0).is_ok(), "max order is just inside");
    assert!(matches!(butter_lowpass_sos(MAX_ORDER + 1, 400.0, 10_000.0), Err(DspError::InvalidOrder { .. })));
    for fc in [0.0, -1.0, 5000.0, 6000.0, f64::NAN, f64::INFINITY] {
        assert!(
            matches!(butter_lowpass_sos(4, fc, 10_000.0), Err(DspError::InvalidCutoff { .. })),
            "cut-off {fc} must be refused"
        );
    }
    assert!(butter_lowpass_sos(4, 4999.0, 10_000.0).is_ok(), "just below fs/2");
    assert!(butter_lowpass_sos(4, 1e-3, 10_000.0).is_ok(), "just above 0");
    for fs in [0.0, -10.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(butter_lowpass_sos(4, 400.0, fs), Err(DspError::InvalidSampleRate { .. })));
    }
    let msg = butter_lowpass_sos(4, 6000.0, 10_000.0).unwrap_err().to_string();
    assert!(msg.contains("6000") && msg.contains("5000"), "{msg}");
}
