//! Where `slipsense preprocess` spends its time, stage by stage, per raw sample (issue 18, item
//! 5: the TDMS ratio of a 20 kHz campaign against the paper plan's). One thread, the recordings
//! in turn, best of N for each stage:
//!
//! ```text
//! cargo run --release -p slipsense --example bench_stages -- DIR [--repeat N]
//! ```
//!
//! Stages: `read` (the reader, its checks included, as `preprocess` reads), `validate` (those
//! checks alone), `filter` (the three axes through `sosfiltfilt_into3` on whole channels, as
//! `revolution::preprocess` filters a recording without gaps, into fresh outputs),
//! `filter_warm` (the same into outputs already written once: the filter without the page
//! faults of new memory), `preprocess` (all of `revolution::preprocess`: scan, filter, encoder,
//! passages, revolutions), `rest` (preprocess less filter), `drop` (freeing a recording) and
//! `write` (the samples file). Prints one JSON line: raw samples, revolutions, and each stage's
//! seconds and ns per raw sample. The allocator is the default one (the `slipsense` binary
//! tunes glibc's; `GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432` comes close).

use std::path::PathBuf;
use std::time::Instant;

use slipsense::campaign::{self, resolve_inputs};
use slipsense::dsp;
use slipsense::recording::{self, ChannelMap};
use slipsense::revolution::PreprocessConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = args.first().ok_or("usage: bench_stages DIR [--repeat N]")?;
    let repeat: usize = match args.iter().position(|a| a == "--repeat") {
        Some(i) => args.get(i + 1).ok_or("--repeat needs a number")?.parse()?,
        None => 5,
    };
    let inputs = resolve_inputs(&[PathBuf::from(dir)])?;
    let map = ChannelMap::default();
    let cfg = PreprocessConfig::default();
    let out = std::env::temp_dir().join(format!("bench_stages_{}.csv", std::process::id()));
    let stages = ["read", "validate", "filter", "preprocess", "drop", "write", "filter_warm"];
    let mut best = [f64::INFINITY; 7];
    let (mut raw, mut revolutions) = (0usize, 0usize);
    for _ in 0..repeat {
        let mut sum = [0.0f64; 7];
        let mut processed = Vec::new();
        raw = 0;
        for input in &inputs {
            let t0 = Instant::now();
            let rec = recording::read(&input.path, &map)?;
            sum[0] += t0.elapsed().as_secs_f64();
            raw += rec.t_s.len();
            let t0 = Instant::now();
            rec.validate()?;
            sum[1] += t0.elapsed().as_secs_f64();
            let sos = dsp::butter_lowpass_sos(cfg.filter_order, cfg.cutoff_hz, rec.sample_rate_hz())?;
            let n = rec.t_s.len();
            let t0 = Instant::now();
            if let (Some(ax), Some(ay)) = (&rec.ax_g, &rec.ay_g) {
                let (mut fx, mut fy, mut fz) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                dsp::sosfiltfilt_into3(&sos, [ax, ay, &rec.az_g], [&mut fx, &mut fy, &mut fz])?;
                std::hint::black_box((&fx, &fy, &fz));
            }
            sum[2] += t0.elapsed().as_secs_f64();
            if let (Some(ax), Some(ay)) = (&rec.ax_g, &rec.ay_g) {
                let (mut fx, mut fy, mut fz) = (vec![1.0; n], vec![1.0; n], vec![1.0; n]);
                let t0 = Instant::now();
                dsp::sosfiltfilt_into3(&sos, [ax, ay, &rec.az_g], [&mut fx, &mut fy, &mut fz])?;
                sum[6] += t0.elapsed().as_secs_f64();
                std::hint::black_box((&fx, &fy, &fz));
            }
            let t0 = Instant::now();
            let p = campaign::process(&rec, &input.meta, &cfg)?;
            sum[3] += t0.elapsed().as_secs_f64();
            processed.push(p);
            let t0 = Instant::now();
            drop(rec);
            sum[4] += t0.elapsed().as_secs_f64();
        }
        let t0 = Instant::now();
        let (set, _, summary) = campaign::combine(processed, &cfg);
        campaign::write_samples(&out, &set, None)?;
        sum[5] += t0.elapsed().as_secs_f64();
        revolutions = summary.revolutions;
        for (b, s) in best.iter_mut().zip(sum) {
            *b = b.min(s);
        }
    }
    std::fs::remove_file(&out).ok();
    let mut fields = vec![format!("\"raw_samples\": {raw}"), format!("\"revolutions\": {revolutions}")];
    for (name, s) in stages.iter().zip(best) {
        fields.push(format!("\"{name}_s\": {s:.5}, \"{name}_ns_per_sample\": {:.2}", s / raw as f64 * 1e9));
    }
    let rest = best[3] - best[2];
    fields.push(format!("\"rest_s\": {rest:.5}, \"rest_ns_per_sample\": {:.2}", rest / raw as f64 * 1e9));
    println!("{{{}}}", fields.join(", "));
    Ok(())
}
