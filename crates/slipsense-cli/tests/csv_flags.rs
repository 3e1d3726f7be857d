//! `preprocess --delimiter --decimal --skip --header-row` (issue 9): the flags reach the CSV
//! reader, win over the channel map's `[csv]` table, and a wrong one fails with what was
//! detected. The recording is the first 0.6 s of the paper plan's `ds2_60kmh_4020n`, seed
//! 20221024, written by slipsense as plain CSV and rewritten here with a two-line preamble,
//! semicolons and decimal commas (the rig's empty cells stay empty).

use std::path::Path;
use std::process::{Command, Output};

use slipsense::recording::{self, Format};
use slipsense::sim::{self, Plan};

fn preprocess(input: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slipsense"))
        .arg("preprocess")
        .arg(input)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run slipsense")
}

#[test]
fn csv_flags_read_a_european_export_like_the_plain_file() {
    let plan = Plan::paper_ideal();
    let specs = plan.runs();
    let i = specs.iter().position(|s| s.name == "ds2_60kmh_4020n").unwrap();
    let mut rec = sim::simulate_run(&plan, &specs[i], i, 20_221_024).unwrap().recording.without_samples(|t| t > 0.6);
    // The rig's channels within the DAQ span only (a one-table file has no row for the rest).
    let r = &mut rec.reference;
    for s in [&mut r.slip, &mut r.fx_n, &mut r.fz_n, &mut r.vx_kmh].into_iter().flatten() {
        let n = s.t_s.iter().take_while(|&&t| t <= 0.6).count();
        s.t_s.truncate(n);
        s.values.truncate(n);
    }
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    recording::write(&a.join("rec.csv"), &rec, Format::Csv).unwrap();
    let plain = std::fs::read_to_string(a.join("rec.csv")).unwrap();
    let euro = format!("Exported by DAQ;v1\nRate [Hz];10000\n{}", plain.replace(',', ";").replace('.', ","));
    std::fs::write(b.join("rec.csv"), euro).unwrap();

    let want = dir.path().join("want.csv");
    let o = preprocess(&a.join("rec.csv"), &want, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want = std::fs::read(&want).unwrap();
    let flags: [&[&str]; 3] =
        [&[], &["--delimiter", ";", "--decimal", ",", "--skip", "2"], &["--delimiter", "auto", "--header-row", "3"]];
    for (k, extra) in flags.iter().enumerate() {
        let out = dir.path().join(format!("got{k}.csv"));
        let o = preprocess(&b.join("rec.csv"), &out, extra);
        assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(std::fs::read(&out).unwrap(), want, "{extra:?}: samples differ from the plain file's");
    }
    // The command line wins over the map's [csv] table.
    let map = dir.path().join("map.toml");
    std::fs::write(&map, "[csv]\ndelimiter = \",\"\n").unwrap();
    let out = dir.path().join("got_map.csv");
    let m = map.to_str().unwrap();
    let o = preprocess(&b.join("rec.csv"), &out, &["--channels", m]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("line 3: read 1 column from a header with 8 semicolons: delimiter `;`?"), "{err}");
    let o = preprocess(&b.join("rec.csv"), &out, &["--channels", m, "--delimiter", "auto"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(&out).unwrap(), want);
}
