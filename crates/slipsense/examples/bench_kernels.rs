//! Every numeric kernel with an x86-64 version, timed against its portable version on this CPU
//! (issue 18): `bench/kernels.sh` runs it. Prints the CPU as `cpuid` names it, what the process
//! dispatched on, and per kernel and version the ns per entry and the ratio to the portable
//! version (above 1: slower than portable, which would be a bug on this CPU).
//!
//! ```text
//! cargo run --release -p slipsense --example bench_kernels -- [--rows 2218] [--seconds 0.5]
//! ```

use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    let (mut rows, mut seconds) = (2218usize, 0.5f64);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--rows" => rows = value()?.parse()?,
            "--seconds" => seconds = value()?.parse()?,
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    println!("cpu: {}", slipsense::cpu::cpu_name());
    println!("dispatched on: {}", slipsense::cpu::dispatch().describe());
    println!("rows: {rows}");
    println!();
    println!("| kernel | version | ns per entry | / portable |");
    println!("|---|---|---|---|");
    let timings = slipsense::cpu::bench_kernels(rows, seconds);
    for t in &timings {
        let portable = timings.iter().find(|p| p.kernel == t.kernel && p.path.starts_with("portable"));
        let ratio = portable.map_or(f64::NAN, |p| t.ns / p.ns);
        println!("| {} | {} | {:.3} ({}) | {ratio:.2} |", t.kernel, t.path, t.ns, t.per);
    }
    Ok(())
}
