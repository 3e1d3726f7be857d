//! Round trips of recordings, manifests and truth files through every format, and the
//! interpolation of reference channels (INTERFACES.md, "Recording", "Manifest", "Truth").

use std::path::Path;

use slipsense::recording::{
    self, read_truth, write_truth, ChannelMap, Format, Limits, Manifest, Recording, RecordingError, Reference, RunInfo,
    Series, TruthRow,
};

/// A recording with awkward values: full-precision doubles, negative zero, tiny and huge
/// magnitudes, a dropout in time, and reference channels on a 10x slower clock (a subset of the
/// DAQ times, so all three formats can hold it).
/// Limits wide enough for the extreme values below (`f64::MAX` as an acceleration): this file
/// tests the formats, not the physical ranges (`tests/physical_ranges.rs` in the CLI does).
const WIDE: Limits = Limits { accel_g: f64::MAX, slip_warn: f64::MAX };

fn wide_map() -> ChannelMap {
    ChannelMap::default().with_limits(WIDE).unwrap()
}

fn sample_recording() -> Recording {
    let n = 5000;
    let mut t: Vec<f64> = (0..n).map(|i| 0.1 + i as f64 * 1e-4).collect();
    for x in t.iter_mut().skip(3000) {
        *x += 0.05; // a dropout: a gap, not an error
    }
    let f = |i: usize, k: f64| ((i as f64) * 0.001 * k).sin() * 85.0 + 1.0 / (i as f64 + 3.0);
    let mut ax: Vec<f64> = (0..n).map(|i| f(i, 1.3)).collect();
    ax[7] = -0.0;
    ax[8] = 5e-324;
    ax[9] = 1.7976931348623157e308;
    ax[10] = 0.1 + 0.2;
    let ay: Vec<f64> = (0..n).map(|i| f(i, 0.7) * 1e-7).collect();
    let az: Vec<f64> = (0..n).map(|i| f(i, 2.9)).collect();
    let angle: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3241) % 360.0).collect();
    let rt: Vec<f64> = t.iter().copied().step_by(10).collect();
    let series =
        |k: f64| Series { t_s: rt.clone(), values: rt.iter().map(|&x| (x * k).cos() * 1000.0 / 7.0).collect() };
    Recording {
        name: "rt".into(),
        t_s: t,
        ax_g: Some(ax),
        ay_g: Some(ay),
        az_g: az,
        angle_deg: Some(angle),
        reference: Reference {
            slip: Some(series(1.0)),
            fx_n: Some(series(2.0)),
            fz_n: None,
            vx_kmh: Some(series(0.0)),
        },
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn assert_bit_equal(a: &Recording, b: &Recording) {
    assert_eq!(bits(&a.t_s), bits(&b.t_s));
    assert_eq!(a.ax_g.as_deref().map(bits), b.ax_g.as_deref().map(bits));
    assert_eq!(a.ay_g.as_deref().map(bits), b.ay_g.as_deref().map(bits));
    assert_eq!(bits(&a.az_g), bits(&b.az_g));
    assert_eq!(a.angle_deg.as_deref().map(bits), b.angle_deg.as_deref().map(bits));
    for (x, y) in [
        (&a.reference.slip, &b.reference.slip),
        (&a.reference.fx_n, &b.reference.fx_n),
        (&a.reference.fz_n, &b.reference.fz_n),
        (&a.reference.vx_kmh, &b.reference.vx_kmh),
    ] {
        assert_eq!(x.as_ref().map(|s| bits(&s.t_s)), y.as_ref().map(|s| bits(&s.t_s)));
        assert_eq!(x.as_ref().map(|s| bits(&s.values)), y.as_ref().map(|s| bits(&s.values)));
    }
}

#[test]
fn every_format_round_trips_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let rec = sample_recording();
    rec.validate_within(&WIDE).unwrap();
    for format in [Format::Csv, Format::Tdms, Format::Parquet] {
        let p = dir.path().join(format!("rt.{}", format.extension()));
        recording::write(&p, &rec, format).unwrap();
        let back = recording::read(&p, &wide_map()).unwrap();
        assert_eq!(back.name, "rt");
        assert_bit_equal(&rec, &back);
    }
}

#[test]
fn reference_off_the_daq_clock_needs_tdms() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = sample_recording();
    // The rig at 1 kHz but offset by 30 us from the DAQ samples: no row holds it.
    let s = rec.reference.slip.as_mut().unwrap();
    s.t_s.iter_mut().for_each(|t| *t += 3e-5);
    for format in [Format::Csv, Format::Parquet] {
        let p = dir.path().join(format!("off.{}", format.extension()));
        let e = recording::write(&p, &rec, format).unwrap_err();
        assert!(e.to_string().contains("not on the DAQ clock"), "{e}");
        assert!(!p.exists());
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "a failed write leaves nothing");
    let p = dir.path().join("off.tdms");
    recording::write(&p, &rec, Format::Tdms).unwrap();
    let back = recording::read(&p, &wide_map()).unwrap();
    assert_bit_equal(&rec, &back);
}

#[test]
fn reference_interpolates_onto_the_daq_base() {
    // Linear interpolation of a linear function is exact up to rounding: v = 2 + 3 t.
    let s = Series { t_s: vec![0.0, 0.01, 0.02, 0.04], values: vec![2.0, 2.03, 2.06, 2.12] };
    let t: Vec<f64> = (-5..50).map(|i| i as f64 * 1e-3).collect();
    let r = Reference { slip: Some(s.clone()), ..Default::default() }.on(&t);
    let slip = r.slip.unwrap();
    assert!(r.fx_n.is_none());
    for (&ti, &v) in t.iter().zip(&slip) {
        let want = 2.0 + 3.0 * ti.clamp(0.0, 0.04); // held outside the span
        assert!((v - want).abs() < 1e-12, "t={ti}: {v} vs {want}");
        assert_eq!(v.to_bits(), s.interp(ti).to_bits());
    }
    // Sample times give the sample values exactly.
    for (&ti, &vi) in s.t_s.iter().zip(&s.values) {
        assert_eq!(s.interp(ti), vi);
    }
    assert!(Series::default().interp(1.0).is_nan());
    // Unsorted query times take the binary-search path and agree.
    let rev: Vec<f64> = t.iter().rev().copied().collect();
    let back = s.interp_many(&rev);
    for (a, b) in back.iter().rev().zip(&slip) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
}

#[test]
fn sample_rate_is_the_median_step() {
    let rec = sample_recording(); // 1e-4 s steps with one 0.05 s dropout
    assert!((rec.sample_rate_hz() - 1e4).abs() < 1e-6, "{}", rec.sample_rate_hz());
    let one = Recording { t_s: vec![0.0], ..Default::default() };
    assert!(one.sample_rate_hz().is_nan());
}

#[test]
fn validate_names_what_is_wrong() {
    let good = sample_recording();
    let mut r = good.clone();
    r.az_g.clear();
    assert!(
        matches!(r.validate_within(&WIDE), Err(RecordingError::MissingChannel { channel, .. }) if channel == "az_g")
    );
    // ax_g and ay_g are optional (a single-axis radial sensor), but present they must be whole.
    let mut r = good.clone();
    r.ay_g = None;
    r.ax_g = None;
    assert!(r.validate_within(&WIDE).is_ok());
    let mut r = good.clone();
    r.ay_g = Some(Vec::new());
    assert!(
        matches!(r.validate_within(&WIDE), Err(RecordingError::LengthMismatch { channel, len: 0, expected: 5000, .. }) if channel == "ay_g")
    );
    let mut r = good.clone();
    r.ax_g.as_mut().unwrap().pop();
    assert!(
        matches!(r.validate_within(&WIDE), Err(RecordingError::LengthMismatch { channel, len: 4999, expected: 5000, .. }) if channel == "ax_g")
    );
    let mut r = good.clone();
    r.ay_g.as_mut().unwrap()[123] = f64::INFINITY;
    assert!(
        matches!(r.validate_within(&WIDE), Err(RecordingError::NonFinite { channel, index: 123, .. }) if channel == "ay_g")
    );
    let mut r = good.clone();
    r.t_s[42] = r.t_s[41];
    assert!(matches!(r.validate_within(&WIDE), Err(RecordingError::TimeNotIncreasing { index: 42, .. })));
    let mut r = good.clone();
    r.reference.fx_n.as_mut().unwrap().values[3] = f64::NAN;
    assert!(
        matches!(r.validate_within(&WIDE), Err(RecordingError::NonFinite { channel, index: 3, .. }) if channel == "fx_n")
    );
    assert!(matches!(Recording::default().validate(), Err(RecordingError::Empty { .. })));
}

#[test]
fn failed_write_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = sample_recording();
    rec.az_g[5] = f64::NAN;
    for format in [Format::Csv, Format::Tdms, Format::Parquet] {
        let p = dir.path().join(format!("bad.{}", format.extension()));
        assert!(matches!(recording::write(&p, &rec, format), Err(RecordingError::NonFinite { index: 5, .. })));
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn manifest_round_trips_and_checks_ranges() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("manifest.toml");
    let m = Manifest {
        runs: vec![
            RunInfo {
                file: "ds1_60kmh_4020n.csv".into(),
                dataset: Some(1),
                vx_kmh: Some(60.0),
                fz_n: Some(4020.0),
                mu: None,
            },
            // a rig that reports the belt's friction
            RunInfo {
                file: "ds3_30kmh_2680n.tdms".into(),
                dataset: Some(3),
                vx_kmh: Some(30.000000000000004),
                fz_n: Some(2680.5),
                mu: Some(0.6),
            },
            // Road data: no data set, no nominal condition.
            RunInfo { file: "road.csv".into(), dataset: None, vx_kmh: None, fz_n: None, mu: None },
        ],
    };
    m.write(&p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("[[run]]"), "{text}");
    assert_eq!(Manifest::load(&p).unwrap(), m);
    assert_eq!(m.run("ds1_60kmh_4020n.csv").unwrap().dataset, Some(1));
    assert!(text.contains("[[run]]\nfile = \"road.csv\"\n") && !text.contains("nan"), "{text}");
    // The INTERFACES.md example parses.
    let ex = "[[run]]\nfile = \"ds1_60kmh_4020n.csv\"\ndataset = 1          # paper data set\nvx_kmh = 60.0\nfz_n = 4020.0\n";
    assert_eq!(Manifest::from_toml(ex, Path::new("m")).unwrap().runs.len(), 1);
    // Ranges: dataset 1..=255 except 4, as a plan's ids (3, 5 and 255 in, 4 and 0 out); speed,
    // load and friction > 0.
    for (ds, vx, fz, ok) in [
        (3, 60.0, 4020.0, true),
        (5, 60.0, 4020.0, true),
        (255, 60.0, 4020.0, true),
        (4, 60.0, 4020.0, false),
        (0, 60.0, 4020.0, false),
        (1, 0.0, 4020.0, false),
        (1, 1e-9, 4020.0, true),
        (1, 60.0, -1.0, false),
        (1, f64::NAN, 1.0, false),
    ] {
        let m = Manifest {
            runs: vec![RunInfo { file: "a.csv".into(), dataset: Some(ds), vx_kmh: Some(vx), fz_n: Some(fz), mu: None }],
        };
        assert_eq!(m.check(Path::new("m")).is_ok(), ok, "{ds} {vx} {fz}");
        if !ok {
            let q = dir.path().join("bad.toml");
            assert!(m.write(&q).is_err());
            assert!(!q.exists());
        }
    }
    for mu in [0.0, -0.6, f64::INFINITY] {
        let m = Manifest {
            runs: vec![RunInfo { file: "a.csv".into(), dataset: None, vx_kmh: None, fz_n: None, mu: Some(mu) }],
        };
        let e = m.check(Path::new("m")).unwrap_err().to_string();
        assert!(e.contains("mu"), "{e}");
    }
    let dup = "[[run]]\nfile = \"a.csv\"\ndataset = 1\nvx_kmh = 60.0\nfz_n = 1.0\n".repeat(2);
    assert!(Manifest::from_toml(&dup, Path::new("m")).unwrap_err().to_string().contains("twice"));
}

#[test]
fn truth_round_trips_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("run.truth.csv");
    let rows: Vec<TruthRow> = (0..50)
        .map(|i| TruthRow {
            revolution: i,
            t_s: 0.1 * i as f64 + 1.0 / 3.0,
            entry_deg: -10.123456789012345 + i as f64,
            exit_deg: 9.87654321,
            centre_deg: -0.0,
            slip: -0.04 + 1e-17 * i as f64,
            fx_n: 1234.5678e10,
        })
        .collect();
    write_truth(&p, &rows).unwrap();
    let back = read_truth(&p).unwrap();
    assert_eq!(back.len(), rows.len());
    for (a, b) in rows.iter().zip(&back) {
        assert_eq!(a.revolution, b.revolution);
        for (x, y) in [
            (a.t_s, b.t_s),
            (a.entry_deg, b.entry_deg),
            (a.exit_deg, b.exit_deg),
            (a.centre_deg, b.centre_deg),
            (a.slip, b.slip),
            (a.fx_n, b.fx_n),
        ] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }
    std::fs::write(&p, "revolution,t_s,entry_deg,exit_deg,centre_deg,slip,fx_n\n0,0.1,1,2,1.5,x,3\n").unwrap();
    let e = read_truth(&p).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("slip"), "{e}");
}
