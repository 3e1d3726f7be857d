//! `convert` (issue 9, Deliver 5; recording::convert): the canonical channels as read, one file
//! per recording or a Parquet dataset partitioned by run (Hive layout `DIR/run=NAME/part-0.parquet`,
//! one schema in every part), written atomically.

use std::path::{Path, PathBuf};

use parquet::basic::{Repetition, Type as PhysicalType};
use parquet::file::reader::{FileReader, SerializedFileReader};
use slipsense::pipeline::{self, Silent, Sources};
use slipsense::recording::convert::ConvertTarget;
use slipsense::recording::{self, ChannelMap, Format, Recording, Reference, Series, CANONICAL};

const DT: f64 = 1e-4;

/// A recording of `n` samples at 10 kHz; its rig channels (when `rig`) at 1 kHz on a clock
/// 0.3 DAQ steps late, so they are on no DAQ time.
fn rec(name: &str, n: usize, xy: bool, rig: bool) -> Recording {
    let t: Vec<f64> = (0..n).map(|i| i as f64 * DT).collect();
    let wave = |k: f64| t.iter().map(|&x| (x * k).sin() + 0.5).collect::<Vec<f64>>();
    let rt: Vec<f64> = (0..n / 10).map(|i| (10 * i) as f64 * DT + 0.3 * DT).collect();
    let series = |k: f64| Series { t_s: rt.clone(), values: rt.iter().map(|&x| (x * k).cos() * 100.0).collect() };
    Recording {
        name: name.into(),
        ax_g: xy.then(|| wave(3.0)),
        ay_g: xy.then(|| wave(5.0)),
        az_g: wave(7.0).iter().map(|v| v * 80.0).collect(),
        angle_deg: xy.then(|| t.iter().map(|&x| (x * 3600.0) % 360.0).collect()),
        reference: if rig {
            Reference { slip: Some(series(1.0)), fx_n: None, fz_n: Some(series(2.0)), vx_kmh: None }
        } else {
            Reference::default()
        },
        t_s: t,
    }
}

fn schema(part: &Path) -> Vec<(String, PhysicalType, Repetition)> {
    let r = SerializedFileReader::new(std::fs::File::open(part).unwrap()).unwrap();
    let s = r.metadata().file_metadata().schema_descr_ptr();
    s.columns()
        .iter()
        .map(|c| (c.name().to_string(), c.physical_type(), c.self_type().get_basic_info().repetition()))
        .collect()
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// `pipeline::convert` with the identity map; the error as its message.
fn convert(inputs: &[PathBuf], out: &Path) -> Result<pipeline::Converted, String> {
    pipeline::convert(inputs, &Sources::default(), out, &Silent).map_err(|e| e.to_string())
}

#[test]
fn a_folder_becomes_a_parquet_dataset_partitioned_by_run_with_one_schema() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let inputs = d.join("in");
    std::fs::create_dir(&inputs).unwrap();
    // A TDMS run with the rig on its own clock, and an az-only CSV run without a rig.
    recording::write(&inputs.join("full run.tdms"), &rec("full run", 3000, true, true), Format::Tdms).unwrap();
    recording::write(&inputs.join("az.csv"), &rec("az", 2000, false, false), Format::Csv).unwrap();
    let out = d.join("ds");
    let done = convert(std::slice::from_ref(&inputs), Path::new(&format!("{}/", out.display()))).unwrap();
    assert!(matches!(done.target, ConvertTarget::Dataset(_)));
    assert_eq!(done.runs.len(), 2);

    // Layout: one Hive partition per run, the name percent-encoded; nothing else, and no
    // temporary directory left beside it.
    assert_eq!(entries(&out), ["run=az", "run=full%20run"]);
    for part in ["run=az", "run=full%20run"] {
        assert_eq!(entries(&out.join(part)), ["part-0.parquet"]);
    }
    assert_eq!(entries(d), ["ds", "in"]);

    // One schema: every canonical column, t_s and az_g required, the rest optional doubles; no
    // `run` column in the files (it is the partition column).
    let want: Vec<(String, PhysicalType, Repetition)> = CANONICAL
        .iter()
        .map(|&c| {
            let rep = if c == "t_s" || c == "az_g" { Repetition::REQUIRED } else { Repetition::OPTIONAL };
            (c.to_string(), PhysicalType::DOUBLE, rep)
        })
        .collect();
    assert_eq!(schema(&out.join("run=az/part-0.parquet")), want);
    assert_eq!(schema(&out.join("run=full%20run/part-0.parquet")), want);

    // The parts are recordings again: the channels as read, the rig samples on the nearest DAQ
    // row (0.3 steps early), the absent axes absent.
    let az = recording::read(&out.join("run=az/part-0.parquet"), &ChannelMap::default()).unwrap();
    let src = rec("az", 2000, false, false);
    assert_eq!((az.ax_g, az.ay_g, az.angle_deg), (None, None, None));
    assert_eq!(az.az_g, src.az_g);
    assert!(az.reference.is_empty());
    let full = recording::read(&out.join("run=full%20run/part-0.parquet"), &ChannelMap::default()).unwrap();
    let src = rec("full run", 3000, true, true);
    assert_eq!(full.t_s, src.t_s);
    assert_eq!(full.ax_g, src.ax_g);
    let slip = full.reference.slip.unwrap();
    let want_slip = src.reference.slip.unwrap();
    assert_eq!(slip.values, want_slip.values);
    for (got, t) in slip.t_s.iter().zip(&want_slip.t_s) {
        assert!((got - t).abs() <= 0.5 * DT, "{got} vs {t}");
    }
    assert!(full.reference.fx_n.is_none());
    assert!(done.runs.iter().all(|r| r.reference_dropped == 0));

    // Converting again replaces the dataset whole: a run no longer given disappears.
    std::fs::remove_file(inputs.join("az.csv")).unwrap();
    convert(std::slice::from_ref(&inputs), &out).unwrap();
    assert_eq!(entries(&out), ["run=full%20run"]);
    assert_eq!(entries(d), ["ds", "in"]);
}

#[test]
fn files_take_one_recording_and_nothing_foreign_is_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let a = d.join("a.tdms");
    recording::write(&a, &rec("a", 3000, true, true), Format::Tdms).unwrap();
    let b = d.join("b.csv");
    recording::write(&b, &rec("b", 2000, false, false), Format::Csv).unwrap();

    // One recording to one file: CSV and Parquet hold the same canonical table.
    let csv = d.join("a_out.csv");
    let run = &convert(std::slice::from_ref(&a), &csv).unwrap().runs[0];
    assert_eq!(run.channels, ["t_s", "ax_g", "ay_g", "az_g", "angle_deg", "slip", "fz_n"]);
    assert_eq!(run.rows, 3000);
    let pq = d.join("a_out.parquet");
    convert(std::slice::from_ref(&a), &pq).unwrap();
    let (x, y) =
        (recording::read(&csv, &ChannelMap::default()).unwrap(), recording::read(&pq, &ChannelMap::default()).unwrap());
    assert_eq!(x.az_g, y.az_g);
    assert_eq!(x.reference, y.reference);
    let header = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(header.lines().next(), Some("t_s,ax_g,ay_g,az_g,angle_deg,slip,fz_n"));

    // Two recordings do not go into one file.
    let e = convert(&[a.clone(), b.clone()], &d.join("both.csv")).unwrap_err();
    assert!(e.contains("2 recordings") && e.contains("DIR/"), "{e}");
    assert!(!d.join("both.csv").exists());
    // Unknown extension.
    assert!(convert(std::slice::from_ref(&a), &d.join("x.tdms")).is_err());
    // A directory with other content is never replaced.
    let other = d.join("other");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("keep.txt"), "mine").unwrap();
    let e = convert(&[a.clone(), b], &other).unwrap_err();
    assert!(e.contains("not replaced"), "{e}");
    assert_eq!(std::fs::read_to_string(other.join("keep.txt")).unwrap(), "mine");
    // A failed conversion leaves nothing: a missing input after a good one.
    let e = convert(&[a, d.join("missing.csv")], &d.join("ds")).unwrap_err();
    assert!(e.contains("missing.csv"), "{e}");
    assert!(!d.join("ds").exists());
    assert!(entries(d).iter().all(|e| !e.ends_with(".tmp")), "{:?}", entries(d));
}

#[test]
fn a_rig_sample_off_every_daq_time_is_left_out_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut r = rec("late", 2000, true, true);
    // The rig runs 10 ms past the DAQ's last sample: those samples have no DAQ row.
    let s = r.reference.slip.as_mut().unwrap();
    let last = *s.t_s.last().unwrap();
    for k in 1..=10 {
        s.t_s.push(last + k as f64 * 1e-3);
        s.values.push(0.1);
    }
    let p = d.join("late.tdms");
    recording::write(&p, &r, Format::Tdms).unwrap();
    let done = convert(&[p], &d.join("late.csv")).unwrap();
    assert_eq!(done.runs[0].reference_dropped, 10);
}
