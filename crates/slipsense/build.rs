//! Links the C++ runtime for libsvm's `svm.cpp`: the `libsvm-sys` build script compiles it with
//! `cc` but emits no C++ link line (its `new`/`delete` live in libstdc++; libc++ on Apple and BSD).

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    let env = std::env::var("CARGO_CFG_TARGET_ENV").unwrap_or_default();
    match (os.as_str(), env.as_str()) {
        // MSVC links its C++ runtime by itself
        (_, "msvc") => {}
        ("macos" | "ios" | "freebsd" | "openbsd", _) => println!("cargo:rustc-link-lib=c++"),
        _ => println!("cargo:rustc-link-lib=stdc++"),
    }
}
