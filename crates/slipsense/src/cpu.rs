//! Which instruction-set path the numeric kernels take, decided once per process.
//!
//! Four kernels have an x86-64 version beside the portable Rust they must equal bit for bit:
//! the tree core's split-proxy pass and its partition ([`crate::learn::tree`]), the ANN's
//! batched gradient ([`crate::learn::ann`]), and the three-axis zero-phase filter of the
//! pre-processing ([`crate::dsp::sosfiltfilt_into3`]). Each is chosen at run time from what the CPU
//! reports (`is_x86_feature_detected!`), never from the build machine, so one binary is right on
//! every x86-64. Setting the environment variable [`PORTABLE_ENV`] (`SLIPSENSE_PORTABLE=1`)
//! before the process starts forces the portable paths everywhere: the code an AArch64 build
//! (Apple silicon, Graviton) runs, which no AArch64 target here can build, so that its speed
//! can be measured on x86-64. Results are the same bits either way (tested per kernel).
//!
//! A kernel's doc says which instructions it relies on and what they cost on the CPUs it was
//! measured or checked on (`bench/kernels.sh` prints the table for the machine it runs on).

use std::sync::OnceLock;

/// The environment variable that forces the portable paths: any value but empty or `0`.
pub const PORTABLE_ENV: &str = "SLIPSENSE_PORTABLE";

/// The paths the kernels take in this process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dispatch {
    /// [`PORTABLE_ENV`] was set: every kernel runs its portable version.
    pub forced_portable: bool,
    /// The x86-64 baseline kernels (SSE2, which every x86-64 CPU has) run.
    pub sse2: bool,
    /// The AVX2 kernels run (the CPU has AVX2 and POPCNT).
    pub avx2: bool,
    /// The AVX kernels run (the CPU has AVX: the filter's three lanes in one register).
    pub avx: bool,
}

impl Dispatch {
    /// What the CPU offers, unless `forced_portable`.
    fn detect(forced_portable: bool) -> Dispatch {
        #[cfg(target_arch = "x86_64")]
        {
            let avx2 = std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("popcnt");
            let avx = std::is_x86_feature_detected!("avx");
            Dispatch {
                forced_portable,
                sse2: !forced_portable,
                avx2: avx2 && !forced_portable,
                avx: avx && !forced_portable,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Dispatch { forced_portable, sse2: false, avx2: false, avx: false }
    }

    /// The features dispatched on, for a benchmark's header: `avx2 sse2`, `sse2`, or `portable`.
    pub fn describe(&self) -> String {
        let mut on = Vec::new();
        if self.avx2 {
            on.push("avx2+popcnt");
        }
        if self.avx {
            on.push("avx");
        }
        if self.sse2 {
            on.push("sse2");
        }
        if on.is_empty() {
            on.push(if self.forced_portable { "portable (forced by SLIPSENSE_PORTABLE)" } else { "portable" });
        }
        on.join(", ")
    }
}

/// The process's dispatch: read on first use, then fixed.
pub fn dispatch() -> Dispatch {
    static D: OnceLock<Dispatch> = OnceLock::new();
    *D.get_or_init(|| {
        let forced = std::env::var_os(PORTABLE_ENV).is_some_and(|v| !v.is_empty() && v != "0");
        Dispatch::detect(forced)
    })
}

/// The CPU as it names itself, for a benchmark's header (x86-64: vendor, family, model,
/// stepping and brand string from `cpuid`; elsewhere the architecture).
pub fn cpu_name() -> String {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::__cpuid;
        // (`cpuid` exists on every x86-64 CPU, so `__cpuid` is safe; extended leaves above the
        // reported maximum are not read.)
        {
            let l0 = __cpuid(0);
            let vendor: Vec<u8> = [l0.ebx, l0.edx, l0.ecx].iter().flat_map(|r| r.to_le_bytes()).collect();
            let l1 = __cpuid(1);
            let base_family = (l1.eax >> 8) & 0xf;
            let family = if base_family == 0xf { base_family + ((l1.eax >> 20) & 0xff) } else { base_family };
            let model = ((l1.eax >> 4) & 0xf) | if base_family >= 6 { ((l1.eax >> 16) & 0xf) << 4 } else { 0 };
            let stepping = l1.eax & 0xf;
            let mut brand = Vec::new();
            if __cpuid(0x8000_0000).eax >= 0x8000_0004 {
                for leaf in 0x8000_0002u32..=0x8000_0004 {
                    let r = __cpuid(leaf);
                    brand.extend([r.eax, r.ebx, r.ecx, r.edx].iter().flat_map(|x| x.to_le_bytes()));
                }
            }
            let brand = String::from_utf8_lossy(&brand).trim_matches(char::from(0)).trim().to_string();
            format!("{} family {family} model {model} stepping {stepping}: {brand}", String::from_utf8_lossy(&vendor))
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    std::env::consts::ARCH.to_string()
}

/// One kernel's time on this CPU, for `bench/kernels.sh` ([`bench_kernels`]).
#[doc(hidden)]
#[derive(Debug, Clone)]
pub struct KernelTiming {
    /// The kernel (`tree proxy pass, unit weights`, ...).
    pub kernel: &'static str,
    /// Its version: `portable`, `sse2`, `avx2`, ...
    pub path: &'static str,
    /// What one entry is (an input's row in a node, a training row).
    pub per: &'static str,
    /// Nanoseconds per entry, the least over several rounds.
    pub ns: f64,
}

/// The least time per call of `f` (seconds) over 7 rounds of at least `min_s / 7` each.
#[doc(hidden)]
pub fn time_call(min_s: f64, mut f: impl FnMut()) -> f64 {
    f();
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let start = std::time::Instant::now();
        let mut calls = 0u32;
        while start.elapsed().as_secs_f64() < min_s / 7.0 || calls == 0 {
            f();
            calls += 1;
        }
        best = best.min(start.elapsed().as_secs_f64() / f64::from(calls));
    }
    best
}

/// Every kernel with an x86-64 version, each version this CPU can run beside the portable one,
/// on synthetic inputs of `rows` rows, each timed for about `min_s` seconds: the table
/// `bench/kernels.sh` prints. Every version runs whatever [`dispatch`] chose.
#[doc(hidden)]
pub fn bench_kernels(rows: usize, min_s: f64) -> Vec<KernelTiming> {
    let mut out = crate::learn::tree::bench_kernels(rows, min_s);
    out.extend(crate::learn::ann::bench_kernels(rows, min_s));
    out.extend(crate::dsp::bench_filter_kernels(min_s));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forcing_portable_turns_every_kernel_off() {
        let d = Dispatch::detect(true);
        assert!(d.forced_portable && !d.sse2 && !d.avx2 && !d.avx);
        assert!(d.describe().contains("SLIPSENSE_PORTABLE"));
        let d = Dispatch::detect(false);
        assert!(!d.forced_portable);
        #[cfg(target_arch = "x86_64")]
        assert!(d.sse2);
    }

    #[test]
    fn the_cpu_names_itself() {
        let name = cpu_name();
        assert!(!name.is_empty());
        #[cfg(target_arch = "x86_64")]
        assert!(name.contains("family"), "{name}");
    }
}
