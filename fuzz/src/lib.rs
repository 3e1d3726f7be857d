//! The fuzzing harness of issue 10, Deliver 8: one libFuzzer target per input kind
//! (`fuzz_targets/`), each made by [`target!`] from the shared [`harness`], which the library's
//! replay test (`crates/slipsense/tests/fuzz_corpus.rs`) includes too, so that the fuzzer and
//! `cargo test` check exactly the same things.

pub mod harness;

pub use harness::{check, Counting, Kind};
pub use libfuzzer_sys;

/// A fuzz target for one [`Kind`]: the counting allocator as the global allocator, and a
/// libFuzzer entry point that panics (libFuzzer's hook turns every panic, even a caught one, into
/// an abort and a saved crash) when [`check`] fails.
#[macro_export]
macro_rules! target {
    ($kind:ident) => {
        #[global_allocator]
        static ALLOC: $crate::Counting = $crate::Counting;

        $crate::libfuzzer_sys::fuzz_target!(|data: &[u8]| {
            if let Err(e) = $crate::check($crate::Kind::$kind, data) {
                panic!("{e}");
            }
        });
    };
}
