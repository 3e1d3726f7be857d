//! Compiles libsvm 3.24's `svm.cpp` (vendored in `libsvm/`, with the kernel-row change its header
//! names) and links the C++ runtime it needs (`new`/`delete` live in libstdc++; libc++ on Apple
//! and BSD).
//!
//! `-ffp-contract=off`: no multiply-add is fused, so every kernel value is the double libsvm's
//! own build computes, on every target (an FMA would change the solver's path in the last bits).

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=libsvm/svm.cpp");
    println!("cargo:rerun-if-changed=libsvm/svm.h");
    let mut build = cc::Build::new();
    build.cpp(true).file("libsvm/svm.cpp").warnings(false);
    if build.get_compiler().is_like_msvc() {
        build.flag("/fp:precise");
    } else {
        build.flag("-std=c++11").flag("-ffp-contract=off");
    }
    // cc's cpp(true) emits the C++ runtime's link line itself, except where it cannot tell it.
    build.cpp_link_stdlib(None);
    build.compile("svm");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    let env = std::env::var("CARGO_CFG_TARGET_ENV").unwrap_or_default();
    match (os.as_str(), env.as_str()) {
        // MSVC links its C++ runtime by itself
        (_, "msvc") => {}
        ("macos" | "ios" | "freebsd" | "openbsd", _) => println!("cargo:rustc-link-lib=c++"),
        _ => println!("cargo:rustc-link-lib=stdc++"),
    }
}
