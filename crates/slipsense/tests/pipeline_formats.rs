//! One simulated recording through every file format (INTERFACES.md, "Recording": CSV, NI TDMS,
//! Apache Parquet), then through the pipeline. Issue 2: "The same recording written by
//! `simulate` as CSV, TDMS and Parquet gives the same samples to 1e-12; a TDMS file whose time
//! comes from `wf_increment` rather than a `t_s` channel agrees to 1e-9."
//!
//! The run is the paper plan's `ds2_60kmh_4020n` (111 revolutions, a slip sweep). `simulate`
//! writes each recording with `recording::write` (as here); the TDMS file without `t_s`
//! channels is written by the small writer below (NI's "TDMS File Format Internal Structure":
//! one segment, lead-in, metadata, raw data), with `wf_increment = 1/10000 s` on the DAQ channels
//! and `1/1000 s` on the rig's, `wf_start_offset = 0`, so a reader must build time from the
//! waveform properties (`t_i = wf_start_offset + i * wf_increment`).

use std::path::Path;

use slipsense::campaign::meta_for_spec;
use slipsense::recording::{self, ChannelMap, Format, Recording};
use slipsense::revolution::{preprocess, Extraction, PreprocessConfig};
use slipsense::sim::{self, Plan, SimRun};

const SEED: u64 = 20_221_024;

fn run() -> SimRun {
    let plan = Plan::paper_ideal();
    let specs = plan.runs();
    let i = specs.iter().position(|s| s.name == "ds2_60kmh_4020n").unwrap();
    sim::simulate_run(&plan, &specs[i], i, SEED).unwrap()
}

/// Largest absolute difference between two extractions' samples and patches; panics when their
/// revolutions differ.
fn max_diff(a: &Extraction, b: &Extraction) -> f64 {
    assert_eq!(a.samples.len(), b.samples.len());
    assert_eq!(a.skipped, b.skipped);
    assert_eq!(a.edge, b.edge);
    let mut d = 0.0f64;
    let mut upd = |x: f64, y: f64| d = d.max((x - y).abs());
    for (s, t) in a.samples.iter().zip(&b.samples) {
        assert_eq!(s.revolution, t.revolution);
        assert_eq!(s.run, t.run);
        upd(s.t_s, t.t_s);
        upd(s.omega_rad_s, t.omega_rad_s);
        upd(s.vx_kmh, t.vx_kmh);
        upd(s.fz_n, t.fz_n);
        upd(s.slip.unwrap(), t.slip.unwrap());
        // Fx is in N (about 1e3): compare relative to 1 kN so that 1e-12 means the same as for g.
        upd(s.fx_n.unwrap() / 1e3, t.fx_n.unwrap() / 1e3);
        for k in 0..20 {
            upd(s.ax[k], t.ax[k]);
            upd(s.ay[k], t.ay[k]);
            upd(s.az[k], t.az[k]);
        }
    }
    for (p, q) in a.patches.iter().zip(&b.patches) {
        upd(p.centre_deg, q.centre_deg);
        upd(p.b_deg, q.b_deg);
        upd(p.d_deg, q.d_deg);
        upd(p.features.z_diff, q.features.z_diff);
        upd(p.features.z_min, q.features.z_min);
    }
    d
}

fn assert_same_channels(a: &Recording, b: &Recording, tol: f64, what: &str) {
    let close = |x: &[f64], y: &[f64], name: &str| {
        assert_eq!(x.len(), y.len(), "{what}: {name} length");
        let d = x.iter().zip(y).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        assert!(d <= tol, "{what}: {name} differs by {d:e}");
    };
    close(&a.t_s, &b.t_s, "t_s");
    close(a.ax_g.as_ref().unwrap(), b.ax_g.as_ref().unwrap(), "ax_g");
    close(a.ay_g.as_ref().unwrap(), b.ay_g.as_ref().unwrap(), "ay_g");
    close(&a.az_g, &b.az_g, "az_g");
    close(a.angle_deg.as_ref().unwrap(), b.angle_deg.as_ref().unwrap(), "angle_deg");
    let (ra, rb) = (&a.reference, &b.reference);
    for (name, x, y) in [
        ("slip", &ra.slip, &rb.slip),
        ("fx_n", &ra.fx_n, &rb.fx_n),
        ("fz_n", &ra.fz_n, &rb.fz_n),
        ("vx_kmh", &ra.vx_kmh, &rb.vx_kmh),
    ] {
        let (x, y) = (x.as_ref().unwrap(), y.as_ref().unwrap());
        close(&x.t_s, &y.t_s, &format!("{name} time"));
        // Reference values in N are compared relative to their magnitude.
        let scale = x.values.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let xs: Vec<f64> = x.values.iter().map(|v| v / scale).collect();
        let ys: Vec<f64> = y.values.iter().map(|v| v / scale).collect();
        close(&xs, &ys, name);
    }
}

#[test]
fn csv_tdms_parquet_give_the_same_samples_to_1e_12() {
    let r = run();
    let meta = meta_for_spec(&r.spec);
    let cfg = PreprocessConfig::default();
    let direct = preprocess(&r.recording, &meta, &cfg).unwrap();
    assert_eq!(direct.samples.len(), 111);
    let dir = tempfile::tempdir().unwrap();
    for format in [Format::Csv, Format::Tdms, Format::Parquet] {
        let path = dir.path().join(format!("{}.{}", r.spec.name, format.extension()));
        recording::write(&path, &r.recording, format).unwrap();
        let back = recording::read(&path, &ChannelMap::default()).unwrap();
        assert_eq!(back.name, r.spec.name);
        assert_same_channels(&r.recording, &back, 0.0, format.extension());
        let ex = preprocess(&back, &meta, &cfg).unwrap();
        let d = max_diff(&direct, &ex);
        eprintln!("{}: samples differ from the in-memory recording's by at most {d:e}", format.extension());
        assert!(d <= 1e-12, "{}: {d:e}", format.extension());
    }
}

#[test]
fn tdms_with_time_from_wf_increment_agrees_to_1e_9() {
    let r = run();
    let meta = meta_for_spec(&r.spec);
    let cfg = PreprocessConfig::default();
    let direct = preprocess(&r.recording, &meta, &cfg).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("wf.tdms");
    write_tdms_waveforms(&path, &r.recording, 1e-4, 1e-3);
    let back = recording::read(&path, &ChannelMap::default()).unwrap();
    // Time from the waveform properties: i * 1e-4 against the simulator's i / 1e4.
    assert_same_channels(&r.recording, &back, 1e-12, "wf tdms");
    let ex = preprocess(&back, &meta, &cfg).unwrap();
    let d = max_diff(&direct, &ex);
    eprintln!("TDMS with wf_increment time: samples differ by at most {d:e}");
    assert!(d <= 1e-9, "{d:e}");
}

/// A TDMS file of one segment without `t_s` channels: group `daq` (ax_g, ay_g, az_g, angle_deg)
/// with `wf_increment = daq_dt`, group `rig` (slip, fx_n, fz_n, vx_kmh) with `rig_dt`, both
/// `wf_start_offset = 0` (the simulator's clocks start at 0).
fn write_tdms_waveforms(path: &Path, rec: &Recording, daq_dt: f64, rig_dt: f64) {
    let rf = &rec.reference;
    /// (group, wf_increment, channels)
    type Group<'a> = (&'a str, f64, Vec<(&'a str, &'a [f64])>);
    let groups: Vec<Group> = vec![
        (
            "daq",
            daq_dt,
            vec![
                ("ax_g", rec.ax_g.as_deref().unwrap()),
                ("ay_g", rec.ay_g.as_deref().unwrap()),
                ("az_g", &rec.az_g[..]),
                ("angle_deg", rec.angle_deg.as_deref().unwrap()),
            ],
        ),
        (
            "rig",
            rig_dt,
            vec![
                ("slip", &rf.slip.as_ref().unwrap().values[..]),
                ("fx_n", &rf.fx_n.as_ref().unwrap().values[..]),
                ("fz_n", &rf.fz_n.as_ref().unwrap().values[..]),
                ("vx_kmh", &rf.vx_kmh.as_ref().unwrap().values[..]),
            ],
        ),
    ];
    fn put_str(m: &mut Vec<u8>, s: &str) {
        m.extend_from_slice(&(s.len() as u32).to_le_bytes());
        m.extend_from_slice(s.as_bytes());
    }
    let n_obj = 1 + groups.len() + groups.iter().map(|g| g.2.len()).sum::<usize>();
    let mut meta = Vec::new();
    meta.extend_from_slice(&(n_obj as u32).to_le_bytes());
    put_str(&mut meta, "/");
    meta.extend_from_slice(&0xFFFF_FFFFu32.to_le_bytes()); // no raw data
    meta.extend_from_slice(&0u32.to_le_bytes()); // no properties
    let mut raw = Vec::new();
    for (g, dt, chans) in &groups {
        put_str(&mut meta, &format!("/'{g}'"));
        meta.extend_from_slice(&0xFFFF_FFFFu32.to_le_bytes());
        meta.extend_from_slice(&0u32.to_le_bytes());
        for (name, values) in chans {
            put_str(&mut meta, &format!("/'{g}'/'{name}'"));
            meta.extend_from_slice(&20u32.to_le_bytes()); // raw data index length
            meta.extend_from_slice(&10u32.to_le_bytes()); // tdsTypeDoubleFloat
            meta.extend_from_slice(&1u32.to_le_bytes()); // dimension
            meta.extend_from_slice(&(values.len() as u64).to_le_bytes());
            meta.extend_from_slice(&2u32.to_le_bytes());
            for (k, v) in [("wf_increment", *dt), ("wf_start_offset", 0.0)] {
                put_str(&mut meta, k);
                meta.extend_from_slice(&10u32.to_le_bytes());
                meta.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    for (_, _, chans) in &groups {
        for (_, values) in chans {
            for v in values.iter() {
                raw.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    let mut out = Vec::new();
    out.extend_from_slice(b"TDSm");
    out.extend_from_slice(&((1u32 << 1) | (1 << 2) | (1 << 3)).to_le_bytes()); // meta, new object list, raw
    out.extend_from_slice(&4713u32.to_le_bytes());
    out.extend_from_slice(&((meta.len() + raw.len()) as u64).to_le_bytes());
    out.extend_from_slice(&(meta.len() as u64).to_le_bytes());
    out.extend_from_slice(&meta);
    out.extend_from_slice(&raw);
    std::fs::write(path, out).unwrap();
}
