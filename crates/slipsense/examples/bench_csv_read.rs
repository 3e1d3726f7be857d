//! CSV reading alone (issue 9, "no slowdown"): every recording of a campaign directory read with
//! `recording::read`, in turn, best of N of the wall clock.
//!
//! ```text
//! RAYON_NUM_THREADS=1 cargo run -p slipsense --example bench_csv_read -- DIR [--repeat N]
//! ```
//!
//! Prints one JSON line: `raw_samples`, `files` and `wall_s` (best of N). The machine may be
//! shared: compare builds by the process's CPU time, user + sys from `/usr/bin/time`, with
//! `RAYON_NUM_THREADS=1`.

use std::path::PathBuf;
use std::time::Instant;

use slipsense::campaign::resolve_inputs;
use slipsense::recording::{self, ChannelMap};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = args.first().ok_or("usage: bench_csv_read DIR [--repeat N]")?;
    let repeat: usize = match args.iter().position(|a| a == "--repeat") {
        Some(i) => args.get(i + 1).ok_or("--repeat needs a number")?.parse()?,
        None => 5,
    };
    let inputs = resolve_inputs(&[PathBuf::from(dir)])?;
    let map = ChannelMap::default();
    let mut best = f64::INFINITY;
    let mut n = 0;
    for _ in 0..repeat {
        let t0 = Instant::now();
        n = 0;
        for i in &inputs {
            n += recording::read(&i.path, &map)?.t_s.len();
        }
        best = best.min(t0.elapsed().as_secs_f64());
    }
    println!("{{\"raw_samples\": {n}, \"files\": {}, \"wall_s\": {best}}}", inputs.len());
    Ok(())
}
