//! The proof that the core needs neither `std` nor a heap (issue 22, "Deliver 4"): no
//! embedded target can be installed here, so a `#![no_std]` static library with
//! `panic = "abort"` (`nostd-link/`, its own workspace) is built from the core's paths, and its
//! symbols are checked for any of `std`'s, the allocator's or unwinding's.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn a_no_std_static_library_of_the_core_holds_nothing_of_std() {
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/nostd-link/Cargo.toml");
    let target = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("nostd-link");
    let built = Command::new(env!("CARGO"))
        .args(["build", "--release", "--quiet", "--manifest-path", manifest, "--target-dir"])
        .arg(&target)
        .status()
        .expect("cargo runs");
    assert!(built.success(), "the no_std static library builds");
    let lib = target.join("release/libslipsense_core_link.a");
    let Ok(out) = Command::new("nm").arg("-C").arg(&lib).output() else {
        eprintln!("skipped the symbol check: no `nm` (binutils) on this machine");
        return;
    };
    let syms = String::from_utf8_lossy(&out.stdout);
    for entry in ["slipsense_filter_f32", "slipsense_filtfilt3_f64", "slipsense_ann_f32", "slipsense_trees_f32"] {
        assert!(syms.contains(&format!(" T {entry}")), "{entry} is exported");
    }
    for bad in ["std::", "alloc::", "__rust_alloc", "__rust_dealloc", "__rg_alloc", "rust_eh_personality", "_Unwind_"] {
        let hits: Vec<&str> = syms.lines().filter(|l| l.contains(bad)).take(3).collect();
        assert!(hits.is_empty(), "{bad} in the artefact: {hits:?}");
    }
}
