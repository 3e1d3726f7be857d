//! Road data (issue 9, "Recordings without a rig"): a recording with no reference channels goes
//! through `preprocess`, `predict` and `estimate` with a model trained on a simulated campaign,
//! and its predicted slip is checked against the simulator's truth file (`RUN.truth.csv`, which
//! the pipeline never reads). The tolerance is what the same model achieves on the labelled
//! version of the same run. A second case drops `ax_g` and `ay_g` too (a single-axis radial
//! sensor) with an `az` model. `evaluate` on such samples fails naming `slip`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slipsense"))
}

fn run(args: &[&str]) -> Output {
    let o = bin().args(args).output().expect("run slipsense");
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

fn fail(args: &[&str]) -> String {
    let o = bin().args(args).output().expect("run slipsense");
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{args:?} should fail: {err}");
    assert!(!err.contains("panicked") && !err.contains("internal error"), "{err}");
    // One line of error (`train` and `evaluate` print their seed first).
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("slipsense: error:")).collect();
    assert_eq!(errors.len(), 1, "one error line: {err}");
    errors[0].to_string()
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// A data set at one condition with a triangular slip programme: the campaign the models are
/// trained on (seed 1), and the "road" runs (seed 2: other noise, other encoder zero).
const PLAN: &str = "[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nmu = 1.0\n\
                    revolutions_per_run = 150\nprogramme = { kind = \"triangle\", amplitude = 0.04, periods = 2.0 }\n";
const RUN: &str = "ds1_60kmh_4020n";

/// A CSV table as header and rows of cells.
fn read_table(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(str::to_string).collect()).collect();
    (header, rows)
}

/// `src` without the columns `drop`, written to `dst`.
fn drop_columns(src: &Path, dst: &Path, drop: &[&str]) {
    let (header, rows) = read_table(src);
    let keep: Vec<usize> = (0..header.len()).filter(|&j| !drop.contains(&header[j].as_str())).collect();
    assert_eq!(keep.len() + drop.len(), header.len(), "{header:?}");
    let line = |cells: &[String]| keep.iter().map(|&j| cells[j].as_str()).collect::<Vec<_>>().join(",");
    let mut out = line(&header) + "\n";
    for r in &rows {
        out.push_str(&line(r));
        out.push('\n');
    }
    std::fs::write(dst, out).unwrap();
}

/// `column` of a CSV table, parsed (`None` for an empty cell).
fn column(p: &Path, name: &str) -> Vec<Option<f64>> {
    let (header, rows) = read_table(p);
    let j = header.iter().position(|h| h == name).unwrap_or_else(|| panic!("{}: no column {name}", p.display()));
    rows.iter().map(|r| r.get(j).filter(|c| !c.is_empty()).map(|c| c.parse().unwrap())).collect()
}

/// The truth file's (t_s, slip) per revolution.
fn truth(p: &Path) -> Vec<(f64, f64)> {
    let t = column(p, "t_s");
    let slip = column(p, "slip");
    t.into_iter().zip(slip).map(|(t, s)| (t.unwrap(), s.unwrap())).collect()
}

/// RMSE of `(t_s, slip_pred)` against the truth revolution nearest in time (within a quarter
/// revolution), and how many predictions were matched.
fn rmse_vs_truth(pred: &[(f64, f64)], truth: &[(f64, f64)]) -> (f64, usize) {
    let period = (truth[truth.len() - 1].0 - truth[0].0) / (truth.len() - 1) as f64;
    let mut sq = 0.0;
    let mut n = 0;
    for &(t, p) in pred {
        let (tt, slip) = *truth.iter().min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs())).unwrap();
        assert!((tt - t).abs() < 0.25 * period, "prediction at {t} s has no truth revolution");
        sq += (p - slip).powi(2);
        n += 1;
    }
    ((sq / n as f64).sqrt(), n)
}

/// `predict`'s (t_s, slip_pred).
fn predictions(p: &Path) -> Vec<(f64, f64)> {
    column(p, "t_s").into_iter().zip(column(p, "slip_pred")).map(|(t, s)| (t.unwrap(), s.unwrap())).collect()
}

/// `estimate`'s (t_s, slip_pred) of the revolutions it estimated.
fn estimates(o: &Output) -> Vec<(f64, f64)> {
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let mut lines = out.lines();
    assert_eq!(lines.next(), Some("run,revolution,t_s,omega_rad_s,slip_pred,spread,flag"));
    lines
        .filter_map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            Some((c.get(2)?.parse().ok()?, c.get(4)?.parse().ok()?))
        })
        .collect()
}

struct Case {
    /// The recording with its reference channels (and, for the az case, its other axes).
    labelled: PathBuf,
    /// The same recording without them.
    road: PathBuf,
    model: PathBuf,
}

/// preprocess, predict and estimate on the labelled and on the road recording; the road
/// predictions must be as close to the truth as the labelled ones.
fn check_case(dir: &Path, c: &Case, truth: &[(f64, f64)], tag: &str) {
    let d = |p: &str| dir.join(format!("{tag}_{p}"));
    run(&["preprocess", &s(&c.labelled), "--out", &s(&d("labelled.csv"))]);
    run(&["preprocess", &s(&c.road), "--out", &s(&d("road.csv"))]);
    // Road samples: the reference columns are empty cells, not NaN, not refused.
    let road_samples = d("road.csv");
    let n_rows = column(&road_samples, "t_s").len();
    assert!(n_rows >= 140, "{tag}: {n_rows} revolutions of 150");
    for name in ["vx_kmh", "fz_n", "slip", "fx_n"] {
        assert!(column(&road_samples, name).iter().all(Option::is_none), "{tag}: {name} not empty");
    }
    let text = std::fs::read_to_string(&road_samples).unwrap();
    assert!(!text.contains("NaN") && !text.contains("nan"), "{tag}: a literal NaN in the samples");

    let model = s(&c.model);
    run(&["predict", "--model", &model, "--samples", &s(&d("labelled.csv")), "--out", &s(&d("labelled_pred.csv"))]);
    run(&["predict", "--model", &model, "--samples", &s(&road_samples), "--out", &s(&d("road_pred.csv"))]);
    let (rmse_labelled, n_labelled) = rmse_vs_truth(&predictions(&d("labelled_pred.csv")), truth);
    let (rmse_road, n_road) = rmse_vs_truth(&predictions(&d("road_pred.csv")), truth);
    eprintln!(
        "{tag}: predict RMSE vs truth: labelled {rmse_labelled:.5} ({n_labelled}), road {rmse_road:.5} ({n_road})"
    );
    // The model is worth testing: its error is a small part of the +-0.04 programme.
    assert!(rmse_labelled < 0.01, "{tag}: labelled RMSE {rmse_labelled}");
    // Nothing the rig measured enters a prediction: the road run is predicted as well.
    assert_eq!(n_road, n_labelled, "{tag}");
    assert!(rmse_road <= rmse_labelled * 1.001 + 1e-12, "{tag}: road {rmse_road} vs labelled {rmse_labelled}");

    // estimate: online, from the recording file.
    let on_labelled = estimates(&run(&["estimate", "--model", &model, &s(&c.labelled)]));
    let on_road = estimates(&run(&["estimate", "--model", &model, &s(&c.road)]));
    let (e_labelled, _) = rmse_vs_truth(&on_labelled, truth);
    let (e_road, n_e) = rmse_vs_truth(&on_road, truth);
    eprintln!("{tag}: estimate RMSE vs truth: labelled {e_labelled:.5}, road {e_road:.5} ({n_e})");
    assert!(n_e + 5 >= n_road, "{tag}: {n_e} estimates for {n_road} samples");
    assert!(e_road <= e_labelled * 1.001 + 1e-12, "{tag}: road {e_road} vs labelled {e_labelled}");

    // evaluate cannot score unlabelled samples, and says which label is missing.
    let err = fail(&["evaluate", "--samples", &s(&road_samples), "--out", &s(&d("eval"))]);
    assert!(err.contains("column slip") && err.contains("row 1"), "{tag}: {err}");
    // train likewise needs the label.
    let err = fail(&["train", "--samples", &s(&road_samples), "--model", "rf", "--out", &s(&d("m.json"))]);
    assert!(err.contains("slip") && err.contains("row 1"), "{tag}: {err}");
}

#[test]
fn road_recordings_without_reference_channels_are_predicted_as_well_as_labelled_ones() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    std::fs::write(p.join("plan.toml"), PLAN).unwrap();
    let plan = s(&p.join("plan.toml"));
    run(&["simulate", "--plan", &plan, "--seed", "1", "--out", &s(&p.join("camp"))]);
    run(&["simulate", "--plan", &plan, "--seed", "2", "--out", &s(&p.join("road"))]);
    run(&["preprocess", &s(&p.join("camp")), "--out", &s(&p.join("train.csv"))]);
    let train = |inputs: &str, out: &str| {
        let args = ["train", "--samples", &s(&p.join("train.csv")), "--model", "rf", "--set", "trees=60"];
        run(&[&args[..], &["--inputs", inputs, "--out", &s(&p.join(out))]].concat());
    };
    train("ax,ay,az", "m3.json");
    train("az", "maz.json");

    // The road run alone, without its manifest: no data set, no nominal condition.
    let src = p.join("road").join(format!("{RUN}.csv"));
    let truth = truth(&p.join("road").join(format!("{RUN}.truth.csv")));
    let solo = p.join("solo");
    std::fs::create_dir(&solo).unwrap();
    let labelled = solo.join("labelled.csv");
    std::fs::copy(&src, &labelled).unwrap();
    let road = solo.join("road.csv");
    drop_columns(&src, &road, &["slip", "fx_n", "fz_n", "vx_kmh"]);
    check_case(p, &Case { labelled: labelled.clone(), road: road.clone(), model: p.join("m3.json") }, &truth, "xyz");

    // A single-axis radial sensor: az only (and the encoder), with an az model.
    let az_labelled = solo.join("az_labelled.csv");
    drop_columns(&src, &az_labelled, &["ax_g", "ay_g"]);
    let az_road = solo.join("az_road.csv");
    drop_columns(&src, &az_road, &["ax_g", "ay_g", "slip", "fx_n", "fz_n", "vx_kmh"]);
    check_case(p, &Case { labelled: az_labelled, road: az_road.clone(), model: p.join("maz.json") }, &truth, "az");
    // Its samples leave the ax and ay windows empty.
    let az_samples = p.join("az_road.csv");
    for name in ["ax_00", "ay_19"] {
        assert!(column(&az_samples, name).iter().all(Option::is_none), "{name} not empty");
    }
    assert!(column(&az_samples, "az_00").iter().all(Option::is_some));

    // A model that reads ax and ay refuses them, naming the column and the first row...
    let err = fail(&[
        "predict",
        "--model",
        &s(&p.join("m3.json")),
        "--samples",
        &s(&az_samples),
        "--out",
        &s(&p.join("x.csv")),
    ]);
    assert!(err.contains("ax_00") && err.contains("row 1"), "{err}");
    // ...and estimate refuses the recording, naming the channel, before any estimate.
    let err = fail(&["estimate", "--model", &s(&p.join("m3.json")), &s(&az_road)]);
    assert!(err.contains("ax_g"), "{err}");

    // The nominal condition from the command line.
    let with_vx = p.join("vx.csv");
    run(&["preprocess", &s(&road), "--vx", "60", "--fz", "4020", "--out", &s(&with_vx)]);
    assert!(column(&with_vx, "vx_kmh").iter().all(|v| *v == Some(60.0)));
    assert!(column(&with_vx, "fz_n").iter().all(|v| *v == Some(4020.0)));
    let err = fail(&["preprocess", &s(&road), "--vx=-3", "--out", &s(&with_vx)]);
    assert!(err.contains("--vx -3"), "{err}");
    // ... or from a manifest that gives only what is known (no data set, no load).
    std::fs::write(solo.join("manifest.toml"), "[[run]]\nfile = \"road.csv\"\nvx_kmh = 61.5\n").unwrap();
    let from_manifest = p.join("manifest_vx.csv");
    run(&["preprocess", &s(&road), "--out", &s(&from_manifest)]);
    assert!(column(&from_manifest, "vx_kmh").iter().all(|v| *v == Some(61.5)));
    assert!(column(&from_manifest, "fz_n").iter().all(Option::is_none));
    assert!(column(&from_manifest, "dataset").iter().all(Option::is_none));
}

#[test]
fn a_recording_without_time_takes_the_rate() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    std::fs::write(p.join("plan.toml"), PLAN.replace("150", "30")).unwrap();
    run(&["simulate", "--plan", &s(&p.join("plan.toml")), "--out", &s(&p.join("camp"))]);
    let src = p.join("camp").join(format!("{RUN}.csv"));
    let untimed = p.join("untimed.csv");
    drop_columns(&src, &untimed, &["t_s", "slip", "fx_n", "fz_n", "vx_kmh"]);
    let err = fail(&["preprocess", &s(&untimed), "--out", &s(&p.join("u.csv"))]);
    assert!(err.contains("t_s") && err.contains("--rate"), "{err}");
    // The simulator's DAQ runs at 10 kHz: the same samples as with its time channel.
    run(&["preprocess", &s(&untimed), "--rate", "10000", "--out", &s(&p.join("u.csv"))]);
    let timed = p.join("timed.csv");
    drop_columns(&src, &timed, &["slip", "fx_n", "fz_n", "vx_kmh"]);
    run(&["preprocess", &s(&timed), "--out", &s(&p.join("t.csv"))]);
    let (a, b) = (column(&p.join("u.csv"), "t_s"), column(&p.join("t.csv"), "t_s"));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!((x.unwrap() - y.unwrap()).abs() < 1e-9, "{x:?} vs {y:?}");
    }
    // A map's rate works the same, and the command line's wins over it.
    std::fs::write(p.join("map.toml"), "[time]\nrate_hz = 5000\n").unwrap();
    run(&[
        "preprocess",
        &s(&untimed),
        "--channels",
        &s(&p.join("map.toml")),
        "--rate",
        "10000",
        "--out",
        &s(&p.join("m.csv")),
    ]);
    assert_eq!(column(&p.join("m.csv"), "t_s"), a);

    // estimate: the rate stands for the time channel, from a file and from stdin alike.
    run(&["preprocess", &s(&p.join("camp")), "--out", &s(&p.join("train.csv"))]);
    let model = s(&p.join("m.json"));
    run(&["train", "--samples", &s(&p.join("train.csv")), "--model", "rf", "--set", "trees=10", "--out", &model]);
    let timed_est = estimates(&run(&["estimate", "--model", &model, &s(&timed)]));
    assert!(timed_est.len() >= 25, "{} estimates", timed_est.len());
    let file_est = estimates(&run(&["estimate", "--model", &model, "--rate", "10000", &s(&untimed)]));
    let o = bin()
        .args(["estimate", "--model", &model, "--rate", "10000", "-"])
        .stdin(std::fs::File::open(&untimed).unwrap())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdin_est = estimates(&o);
    assert_eq!(file_est.len(), timed_est.len());
    assert_eq!(stdin_est, file_est);
    for (x, y) in file_est.iter().zip(&timed_est) {
        assert!((x.0 - y.0).abs() < 1e-9 && (x.1 - y.1).abs() < 1e-9, "{x:?} vs {y:?}");
    }
}
