//! `slipsense simulate` is deterministic on disk. SIMULATOR.md, "Determinism": "one seed gives the
//! same recording bit for bit on the same platform"; "How we know it is right": "same seed ->
//! same bytes". Each test runs the real binary twice into temp dirs and compares every file.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// A small plan: one data set, two runs (so the per-run seeds differ), 25 revolutions each.
const PLAN: &str = "[[dataset]]\nid = 1\nspeeds_kmh = [30.0, 60.0]\nloads_n = [4020.0]\nrevolutions_per_run = 25\n\
                    programme = { kind = \"steps\", levels = [-0.02, 0.03] }\n";

fn simulate(plan: &Path, seed: u64, format: &str, out: &Path) -> BTreeMap<String, Vec<u8>> {
    let o = Command::new(env!("CARGO_BIN_EXE_slipsense"))
        .args(["simulate", "--plan", plan.to_str().unwrap(), "--seed", &seed.to_string(), "--format", format, "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_dir(out)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap())
        })
        .collect()
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let d = tempfile::tempdir().unwrap();
    let plan = d.path().join("plan.toml");
    std::fs::write(&plan, PLAN).unwrap();
    for format in ["csv", "tdms", "parquet"] {
        let a = simulate(&plan, 7, format, &d.path().join(format!("{format}_a")));
        let b = simulate(&plan, 7, format, &d.path().join(format!("{format}_b")));
        let c = simulate(&plan, 8, format, &d.path().join(format!("{format}_c")));
        // Two recordings, two truth files, the manifest and the plan.
        assert_eq!(a.len(), 6, "{format}: {:?}", a.keys().collect::<Vec<_>>());
        assert!(a.contains_key("plan.toml"), "{format}: {:?}", a.keys().collect::<Vec<_>>());
        assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
        for (name, bytes) in &a {
            assert!(!bytes.is_empty(), "{format}: {name} is empty");
            assert!(bytes == &b[name], "{format}: {name} differs between two runs with seed 7");
        }
        let recordings: Vec<&String> =
            a.keys().filter(|n| n.ends_with(&format!(".{format}")) && !n.ends_with(".truth.csv")).collect();
        assert_eq!(recordings.len(), 2);
        for name in recordings {
            assert!(a[name] != c[name], "{format}: {name} is the same with seed 7 and seed 8");
        }
        assert_eq!(a["manifest.toml"], c["manifest.toml"], "the manifest does not depend on the seed");
    }
}
