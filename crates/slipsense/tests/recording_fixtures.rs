//! Files written by other tools (npTDMS 1.13, bench/make_tdms_fixtures.py) read as the CSV
//! written beside them, channel maps, and the TDMS layouts tdms-rs does not read itself.

use std::path::PathBuf;

use slipsense::recording::{self, ChannelMap, Recording};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

/// Columns of a plain CSV file by name (the test's own parser: the csv crate + str::parse).
fn csv_columns(name: &str) -> Vec<(String, Vec<Option<f64>>)> {
    let mut rdr = csv::Reader::from_path(data(name)).unwrap();
    let header: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    let mut cols: Vec<(String, Vec<Option<f64>>)> = header.into_iter().map(|h| (h, Vec::new())).collect();
    for rec in rdr.records() {
        let rec = rec.unwrap();
        for (c, cell) in cols.iter_mut().zip(rec.iter()) {
            c.1.push(if cell.is_empty() { None } else { Some(cell.parse().unwrap()) });
        }
    }
    cols
}

fn col(cols: &[(String, Vec<Option<f64>>)], name: &str) -> Vec<f64> {
    cols.iter().find(|c| c.0 == name).unwrap().1.iter().map(|v| v.unwrap()).collect()
}

fn close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= tol * y.abs().max(1.0), "{what}[{i}]: {x} vs {y}");
    }
}

fn same_recording(a: &Recording, b: &Recording, tol: f64) {
    close(&a.t_s, &b.t_s, tol, "t_s");
    close(a.ax_g.as_deref().unwrap(), b.ax_g.as_deref().unwrap(), tol, "ax_g");
    close(a.ay_g.as_deref().unwrap(), b.ay_g.as_deref().unwrap(), tol, "ay_g");
    close(&a.az_g, &b.az_g, tol, "az_g");
    close(a.angle_deg.as_ref().unwrap(), b.angle_deg.as_ref().unwrap(), tol, "angle_deg");
    for (x, y, n) in [
        (&a.reference.slip, &b.reference.slip, "slip"),
        (&a.reference.fx_n, &b.reference.fx_n, "fx_n"),
        (&a.reference.fz_n, &b.reference.fz_n, "fz_n"),
        (&a.reference.vx_kmh, &b.reference.vx_kmh, "vx_kmh"),
    ] {
        assert_eq!(x.is_some(), y.is_some(), "{n}");
        if let (Some(x), Some(y)) = (x, y) {
            close(&x.t_s, &y.t_s, tol, n);
            close(&x.values, &y.values, tol, n);
        }
    }
}

#[test]
fn nptdms_file_with_time_channels_reads_as_its_csv() {
    // npTDMS 1.13 wrote both (np_tchan.tdms: float64 channels; np_tchan.csv: Python repr, the
    // shortest round-trip decimal), so they agree to 1e-12 relative, in fact bit for bit.
    let map = ChannelMap::default();
    let tdms = recording::read(&data("np_tchan.tdms"), &map).unwrap();
    let csv = recording::read(&data("np_tchan.csv"), &map).unwrap();
    assert_eq!(tdms.t_s.len(), 2000);
    assert_eq!(tdms.reference.slip.as_ref().unwrap().t_s.len(), 200);
    same_recording(&tdms, &csv, 1e-12);
    assert_eq!(
        tdms.az_g.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        csv.az_g.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    assert!((tdms.sample_rate_hz() - 1e4).abs() < 1e-6);
}

#[test]
fn waveform_time_and_a_slower_rig_clock() {
    // np_wf.tdms has no t_s channel: time = wf_start_offset + i * wf_increment, as npTDMS's
    // time_track() computes it (np_wf_daq.csv, np_wf_rig.csv), to 1e-9 s.
    let rec = recording::read(&data("np_wf.tdms"), &ChannelMap::default()).unwrap();
    let daq = csv_columns("np_wf_daq.csv");
    let rig = csv_columns("np_wf_rig.csv");
    let t = col(&daq, "t_s");
    assert_eq!(rec.t_s.len(), t.len());
    for (a, b) in rec.t_s.iter().zip(&t) {
        assert!((a - b).abs() <= 1e-9, "{a} vs {b}");
    }
    close(&rec.az_g, &col(&daq, "az_g"), 1e-12, "az_g");
    close(&rec.angle_deg.clone().unwrap(), &col(&daq, "angle_deg"), 1e-12, "angle_deg");
    let slip = rec.reference.slip.as_ref().unwrap();
    assert_eq!(slip.t_s.len(), 200);
    for (a, b) in slip.t_s.iter().zip(col(&rig, "t_s")) {
        assert!((a - b).abs() <= 1e-9, "{a} vs {b}");
    }
    close(&slip.values, &col(&rig, "slip"), 1e-12, "slip");
    // The rig's ramp slip = 0.01 + 0.2 t interpolates onto the 10x faster DAQ base exactly (up
    // to rounding), and holds its last value past the rig's last sample.
    let on = rec.reference.on(&rec.t_s);
    let last_rig_t = *slip.t_s.last().unwrap();
    for (&ti, &v) in rec.t_s.iter().zip(on.slip.as_ref().unwrap()) {
        let want = 0.01 + 0.2 * ti.min(last_rig_t);
        assert!((v - want).abs() < 1e-12, "t={ti}: {v} vs {want}");
    }
    assert_eq!(on.vx_kmh.unwrap().len(), rec.t_s.len());
}

#[test]
fn channel_map_renames_and_scales() {
    // np_mapped.tdms: np_tchan's content in group Accel as AccX/AccY/AccZ in m/s^2 (x 9.80665),
    // time channel "Time", slip in percent; np_mapped.toml maps it back (factor 1/9.80665: two
    // roundings, so 1e-15 relative).
    let map = ChannelMap::load(&data("np_mapped.toml")).unwrap();
    let mapped = recording::read(&data("np_mapped.tdms"), &map).unwrap();
    let want = recording::read(&data("np_tchan.csv"), &ChannelMap::default()).unwrap();
    close(&mapped.t_s, &want.t_s, 0.0, "t_s");
    close(&mapped.az_g, &want.az_g, 1e-15, "az_g");
    close(mapped.ax_g.as_deref().unwrap(), want.ax_g.as_deref().unwrap(), 1e-15, "ax_g");
    close(mapped.ay_g.as_deref().unwrap(), want.ay_g.as_deref().unwrap(), 1e-15, "ay_g");
    let s = mapped.reference.slip.as_ref().unwrap();
    close(&s.values, &want.reference.slip.as_ref().unwrap().values, 1e-15, "slip");
    assert!(mapped.reference.fx_n.is_none());
    // Without the map the file has no az_g.
    let e = recording::read(&data("np_mapped.tdms"), &ChannelMap::default()).unwrap_err();
    assert!(e.to_string().contains("missing channel az_g"), "{e}");
}

#[test]
fn channel_map_on_csv_ignores_the_renamed_away_column() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.csv");
    // Columns: Time, AccX, AccY, AccZ (m/s^2), and a stale az_g column the map hides.
    std::fs::write(&p, "Time,AccX,AccY,AccZ,az_g,note\n0,9.80665,0,19.6133,99,a\n0.001,0,0,9.80665,99,b\n").unwrap();
    let map = ChannelMap::from_toml(
        "[channels]\nt_s = \"Time\"\nax_g = \"AccX\"\nay_g = \"AccY\"\naz_g = \"AccZ\"\n[scale]\nax_g = 0.10197162129779283\naz_g = 0.10197162129779283\n",
    )
    .unwrap();
    let r = recording::read(&p, &map).unwrap();
    assert_eq!(r.t_s, vec![0.0, 0.001]);
    close(&r.az_g, &[2.0, 1.0], 1e-15, "az_g");
    close(r.ax_g.as_deref().unwrap(), &[1.0, 0.0], 1e-15, "ax_g");
}

#[test]
fn labview_style_chunks_and_incremental_metadata() {
    // np_chunks.tdms (hand-built, read back by npTDMS 1.13 into np_chunks.csv): 3 chunks in one
    // segment, a raw-only segment, an incremental-metadata segment. tdms-rs 2.0 indexes only the
    // first chunk of a segment, so this goes through the module's own index; values bit-equal.
    let rec = recording::read(&data("np_chunks.tdms"), &ChannelMap::default()).unwrap();
    let want = csv_columns("np_chunks.csv");
    assert_eq!(rec.t_s.len(), 300);
    for name in ["t_s", "ax_g", "ay_g", "az_g"] {
        let got = match name {
            "t_s" => &rec.t_s,
            "ax_g" => rec.ax_g.as_ref().unwrap(),
            "ay_g" => rec.ay_g.as_ref().unwrap(),
            _ => &rec.az_g,
        };
        close(got, &col(&want, name), 0.0, name);
    }
}

#[test]
fn pandas_parquet_reads_as_its_csv() {
    // pd_tchan.parquet: pandas (pyarrow) wrote np_tchan.csv as Parquet with OPTIONAL DOUBLE
    // columns, dictionary pages, snappy, nulls where the rig had no sample: bit-equal values.
    let map = ChannelMap::default();
    let pq = recording::read(&data("pd_tchan.parquet"), &map).unwrap();
    let csv = recording::read(&data("np_tchan.csv"), &map).unwrap();
    same_recording(&pq, &csv, 0.0);
    assert_eq!(pq.reference.fx_n.as_ref().unwrap().t_s.len(), 200);
}
