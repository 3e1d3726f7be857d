//! Samples files (INTERFACES.md, "Samples"): CSV and Parquet round trips, None cells, extra
//! columns, and bad input.

use slipsense::revolution::PreprocessConfig;
use slipsense::samples::{sample_columns, window_angles, Sample, SampleError, SampleSet, N_ANGLES};

fn set() -> SampleSet {
    let rows = (0..40)
        .map(|i| {
            let f = i as f64;
            Sample {
                run: if i < 20 { "ds1_60kmh_4020n".into() } else { "run, \"quoted\"".into() },
                dataset: if i % 7 == 3 { None } else { Some((i % 3 + 1) as u8) },
                revolution: i * 3,
                t_s: 0.1 * f + 1.0 / 3.0,
                omega_rad_s: 52.1 + f * 1e-9,
                vx_kmh: 60.0,
                fz_n: 4020.0,
                mu: None,
                slip: if i % 5 == 0 { None } else { Some(-0.04 + f * 1e-3) },
                fx_n: if i % 4 == 0 { None } else { Some(1234.567890123 * f) },
                ax: std::array::from_fn(|k| (f + k as f64).sin()),
                ay: std::array::from_fn(|k| -0.0 + (k as f64) * 1e-300),
                az: std::array::from_fn(|k| 85.0 - (k as f64 - 9.5).powi(2) / 7.0),
                features: None,
            }
        })
        .collect();
    SampleSet { rows, preprocess: None, plan: None }
}

fn assert_bit_equal(a: &SampleSet, b: &SampleSet) {
    assert_eq!(a.rows.len(), b.rows.len());
    for (x, y) in a.rows.iter().zip(&b.rows) {
        assert_eq!(x.run, y.run);
        assert_eq!(x.dataset, y.dataset);
        assert_eq!(x.revolution, y.revolution);
        for (p, q) in [(x.t_s, y.t_s), (x.omega_rad_s, y.omega_rad_s), (x.vx_kmh, y.vx_kmh), (x.fz_n, y.fz_n)] {
            assert_eq!(p.to_bits(), q.to_bits());
        }
        assert_eq!(x.slip.map(f64::to_bits), y.slip.map(f64::to_bits));
        assert_eq!(x.fx_n.map(f64::to_bits), y.fx_n.map(f64::to_bits));
        for k in 0..N_ANGLES {
            assert_eq!(x.ax[k].to_bits(), y.ax[k].to_bits());
            assert_eq!(x.ay[k].to_bits(), y.ay[k].to_bits());
            assert_eq!(x.az[k].to_bits(), y.az[k].to_bits());
        }
    }
}

#[test]
fn csv_and_parquet_round_trip_bit_for_bit_with_none_cells() {
    let dir = tempfile::tempdir().unwrap();
    let s = set();
    for ext in ["csv", "parquet"] {
        let p = dir.path().join(format!("s.{ext}"));
        s.write(&p).unwrap();
        let back = SampleSet::read(&p).unwrap();
        assert_bit_equal(&s, &back);
        assert!(back.rows.iter().any(|r| r.slip.is_none()) && back.rows.iter().any(|r| r.dataset.is_none()));
    }
    let text = std::fs::read_to_string(dir.path().join("s.csv")).unwrap();
    assert!(text.starts_with(&sample_columns().join(",")));
    assert_eq!(sample_columns().len(), 9 + 60);
}

#[test]
fn road_samples_leave_the_condition_and_the_other_axes_empty() {
    // Road data from a single-axis sensor (issue 9): vx_kmh, fz_n, slip, fx_n, ax_*, ay_* empty.
    let dir = tempfile::tempdir().unwrap();
    let mut s = set();
    for r in &mut s.rows {
        (r.vx_kmh, r.fz_n, r.slip, r.fx_n) = (f64::NAN, f64::NAN, None, None);
        (r.ax, r.ay) = ([f64::NAN; N_ANGLES], [f64::NAN; N_ANGLES]);
    }
    for ext in ["csv", "parquet"] {
        let p = dir.path().join(format!("road.{ext}"));
        s.write(&p).unwrap();
        let back = SampleSet::read(&p).unwrap();
        assert_bit_equal(&s, &back);
    }
    let text = std::fs::read_to_string(dir.path().join("road.csv")).unwrap();
    assert!(!text.to_ascii_lowercase().contains("nan"), "a literal NaN is written");
    let first = text.lines().nth(1).unwrap();
    let cells: Vec<&str> = first.rsplitn(61, ',').collect();
    // The last 60 cells: az_19 .. az_00 filled, then ay and ax empty.
    assert!(cells[..20].iter().all(|c| !c.is_empty()) && cells[20..60].iter().all(|c| c.is_empty()), "{first}");
    // An infinite value is still refused, and so is an empty az or t_s cell.
    let mut bad = set();
    bad.rows[2].vx_kmh = f64::INFINITY;
    let e = bad.write(&dir.path().join("inf.csv")).unwrap_err().to_string();
    assert!(e.contains("row 3, column vx_kmh: inf is not finite"), "{e}");
    let mut bad = set();
    bad.rows[4].az[3] = f64::NAN;
    let e = bad.write(&dir.path().join("nan.csv")).unwrap_err().to_string();
    assert!(e.contains("row 5, column az_03"), "{e}");
    // Empty the first az cell holding az_19's value (az_00 holds the same: the window is
    // symmetric).
    let empty_az = text.replacen(&format!(",{}", cells[0]), ",", 1);
    std::fs::write(dir.path().join("empty_az.csv"), empty_az).unwrap();
    let e = SampleSet::read(&dir.path().join("empty_az.csv")).unwrap_err().to_string();
    assert!(e.contains("row 1, column az_") && e.ends_with(": empty"), "{e}");
}

#[test]
fn extra_columns_are_written_and_ignored_or_returned() {
    let dir = tempfile::tempdir().unwrap();
    let s = set();
    let z_min: Vec<f64> = (0..40).map(|i| if i == 5 { f64::NAN } else { 0.1 * i as f64 }).collect();
    let z_diff: Vec<f64> = (0..40).map(|i| -(i as f64) / 3.0).collect();
    for ext in ["csv", "parquet"] {
        let p = dir.path().join(format!("x.{ext}"));
        s.write_with(&p, &[("z_min", z_min.clone()), ("z_diff", z_diff.clone())]).unwrap();
        assert_bit_equal(&s, &SampleSet::read(&p).unwrap());
        let (back, extra) = SampleSet::read_with(&p).unwrap();
        assert_bit_equal(&s, &back);
        assert_eq!(extra.iter().map(|e| e.0.as_str()).collect::<Vec<_>>(), ["z_min", "z_diff"]);
        assert!(extra[0].1[5].is_nan());
        assert_eq!(extra[0].1[7].to_bits(), z_min[7].to_bits());
        assert_eq!(
            extra[1].1.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            z_diff.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        // A wrong length or a clash with a standard column is refused, and leaves no file.
        let q = dir.path().join(format!("bad.{ext}"));
        assert!(matches!(s.write_with(&q, &[("z_min", vec![1.0])]), Err(SampleError::Malformed { .. })));
        assert!(matches!(s.write_with(&q, &[("az_00", z_min.clone())]), Err(SampleError::Malformed { .. })));
        assert!(!q.exists());
    }
    // A reader ignores unknown columns, whatever they hold.
    let p = dir.path().join("x.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for (i, l) in lines.iter_mut().enumerate() {
        l.push_str(if i == 0 { ",comment" } else { ",some text" });
    }
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    assert_bit_equal(&s, &SampleSet::read_csv(&p).unwrap());
    assert!(matches!(SampleSet::read_csv_with(&p), Err(SampleError::BadValue { column, .. }) if column == "comment"));
}

#[test]
fn bad_samples_files() {
    let dir = tempfile::tempdir().unwrap();
    let s = set();
    let p = dir.path().join("s.csv");
    s.write_csv(&p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    // Missing column.
    let cut: Vec<String> = text.lines().map(|l| l.rsplit_once(',').unwrap().0.to_string()).collect();
    std::fs::write(&p, cut.join("\n")).unwrap();
    assert!(matches!(SampleSet::read_csv(&p), Err(SampleError::MissingColumn { column, .. }) if column == "az_19"));
    // Empty required cell: row (1-based) and column.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<&str> = lines[3].split(',').collect();
    cells[4] = ""; // omega_rad_s of data row 3 (the run name of rows < 20 has no comma)
    lines[3] = cells.join(",");
    std::fs::write(&p, lines.join("\n")).unwrap();
    assert!(
        matches!(SampleSet::read_csv(&p), Err(SampleError::BadValue { row: 3, column, .. }) if column == "omega_rad_s")
    );
    // Header only, empty file.
    std::fs::write(&p, sample_columns().join(",") + "\n").unwrap();
    assert!(matches!(SampleSet::read_csv(&p), Err(SampleError::Empty { .. })));
    std::fs::write(&p, "").unwrap();
    assert!(matches!(SampleSet::read_csv(&p), Err(SampleError::Empty { .. })));
    // Non-finite values are refused when writing.
    let mut bad = s.clone();
    bad.rows[2].az[4] = f64::NAN;
    let q = dir.path().join("nan.parquet");
    assert!(matches!(bad.write(&q), Err(SampleError::BadValue { row: 3, column, .. }) if column == "az_04"));
    assert!(!q.exists());
    // Truncated Parquet.
    let q = dir.path().join("t.parquet");
    s.write_parquet(&q).unwrap();
    let b = std::fs::read(&q).unwrap();
    std::fs::write(&q, &b[..b.len() / 2]).unwrap();
    assert!(matches!(SampleSet::read_parquet(&q), Err(SampleError::Malformed { .. })));
    assert!(matches!(SampleSet::read(&dir.path().join("s.json")), Err(SampleError::Malformed { .. })));
}

#[test]
fn the_preprocess_config_travels_with_csv_sidecar_and_parquet_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = PreprocessConfig { cutoff_hz: 0.1 + 299.9, saturation_g: Some(48.25), clip_run: 7, ..Default::default() };
    let mut s = set();
    s.preprocess = Some(cfg.clone());
    for ext in ["csv", "parquet"] {
        let p = dir.path().join(format!("c.{ext}"));
        s.write(&p).unwrap();
        let back = SampleSet::read(&p).unwrap();
        assert_bit_equal(&s, &back);
        assert_eq!(back.preprocess.as_ref(), Some(&cfg), "{ext}");
        assert_eq!(back.preprocess_config().cutoff_hz.to_bits(), cfg.cutoff_hz.to_bits());
        assert_eq!(back.window_angles_deg(), window_angles(cfg.window_half_deg));
    }
    // CSV: the sidecar SAMPLES.csv.json holds the config with its format version; Parquet holds
    // no sidecar (the config is in the file's metadata).
    let side = dir.path().join("c.csv.json");
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&side).unwrap()).unwrap();
    assert_eq!(doc["format_version"], 1);
    assert_eq!(doc["preprocess"]["clip_run"], 7);
    assert!(!dir.path().join("c.parquet.json").exists());
    // A set that records no config (an old file) writes no sidecar and removes a stale one.
    let old = set();
    let p = dir.path().join("c.csv");
    old.write(&p).unwrap();
    assert!(!side.exists());
    assert_eq!(SampleSet::read(&p).unwrap().preprocess, None);
    let q = dir.path().join("c.parquet");
    old.write(&q).unwrap();
    assert_eq!(SampleSet::read(&q).unwrap().preprocess, None);
    // A corrupt sidecar is a one-line error naming it.
    s.write(&p).unwrap();
    for bad in
        ["{\"format_version\": 1, \"preprocess\": {\"cutof_hz\": 3", "{\"format_version\": 9, \"preprocess\": {}}"]
    {
        std::fs::write(&side, bad).unwrap();
        let e = SampleSet::read(&p).unwrap_err();
        assert!(matches!(&e, SampleError::Malformed { path, .. } if path == &side), "{e}");
        let msg = e.to_string();
        assert!(msg.contains("c.csv.json") && !msg.contains('\n'), "{msg}");
    }
    // A sidecar with a setting outside its range is refused too, naming the setting.
    std::fs::write(&side, r#"{"format_version": 1, "preprocess": {"filter_order": 40}}"#).unwrap();
    let msg = SampleSet::read(&p).unwrap_err().to_string();
    assert!(msg.contains("c.csv.json") && msg.contains("filter_order"), "{msg}");
}

#[test]
fn a_duplicate_run_column_is_refused() {
    // issue 10, cause 11: a second `run` column was ignored silently
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("s.csv");
    std::fs::write(&p, "run,dataset,revolution,run\nr,1,0,q\n").unwrap();
    let e = SampleSet::read(&p).unwrap_err().to_string();
    assert!(e.contains("line 1: column run appears twice"), "{e}");
}
