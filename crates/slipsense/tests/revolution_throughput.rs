//! Throughput of `revolution::preprocess` (run with `--ignored --nocapture`): a synthetic
//! 60 km/h recording with encoder, 10 kHz, 3 axes. Prints samples per second of CPU time, mean of 20. Set
//! `SLIPSENSE_SYNTH_CSV=path` to also write the recording as CSV for the numpy/scipy comparison
//! (bench/preprocess_bench.py's `compute`).

use slipsense::recording::{Recording, Reference, Series};
use slipsense::revolution::{preprocess, PreprocessConfig, RunMeta};

fn synth(seconds: f64) -> Recording {
    let fs = 10_000.0;
    let n = (seconds * fs) as usize;
    let w = 60.0 / 3.6 / 0.31 * 180.0 / std::f64::consts::PI; // deg/s
    let a = w.to_radians().powi(2) * 0.32 / slipsense::G;
    let mut rec = Recording { name: "bench".into(), ..Default::default() };
    let mut ang = Vec::with_capacity(n);
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut noise = || {
        // xorshift, uniform in [-1.5, 1.5) g (only the cost matters here).
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 3.0 - 1.5
    };
    for i in 0..n {
        let t = i as f64 / fs;
        let psi = 37.0 + w * t * (1.0 + 0.01 * (0.5 * t).sin());
        let th = (psi + 180.0).rem_euclid(360.0) - 180.0;
        let s = 1.0 - (-(th / 10.0).powi(2)).exp();
        rec.t_s.push(t);
        rec.az_g.push(a * s + th.to_radians().cos() + noise());
        rec.ax_g.get_or_insert_default().push(0.2 * a * (-(th / 8.0).powi(2)).exp() * th / 8.0 + noise());
        rec.ay_g.get_or_insert_default().push(noise());
        ang.push(((123.4 + psi) / 0.1).floor().rem_euclid(3600.0) * 0.1);
    }
    rec.angle_deg = Some(ang);
    let m = (seconds * 1000.0) as usize;
    let ts: Vec<f64> = (0..m).map(|i| i as f64 / 1000.0).collect();
    rec.reference = Reference {
        slip: Some(Series { t_s: ts.clone(), values: ts.iter().map(|t| 0.001 * t).collect() }),
        fx_n: Some(Series { t_s: ts.clone(), values: vec![100.0; m] }),
        fz_n: Some(Series { t_s: ts.clone(), values: vec![4020.0; m] }),
        vx_kmh: Some(Series { t_s: ts, values: vec![60.0; m] }),
    };
    rec
}

/// This thread's CPU time, s (Linux `/proc/thread-self/schedstat`), so that the figure does not
/// depend on how many other jobs share the machine; wall time elsewhere.
fn cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
        .map(|ns| ns * 1e-9)
        .unwrap_or_else(|| std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64())
}

#[test]
#[ignore]
fn preprocess_throughput() {
    let rec = synth(60.0);
    let meta = RunMeta { run: "bench".into(), ..Default::default() };
    let cfg = PreprocessConfig::default();
    let mut revs = 0;
    // schedstat may tick coarsely (ms), so time all repetitions together and report the mean.
    let reps: usize = std::env::var("SLIPSENSE_REPS").ok().and_then(|v| v.parse().ok()).unwrap_or(20);
    let t0 = cpu_s();
    for _ in 0..reps {
        let ex = preprocess(&rec, &meta, &cfg).unwrap();
        revs = ex.samples.len();
        assert_eq!(ex.skipped.total(), 0);
    }
    let mean = (cpu_s() - t0) / reps as f64;
    let n = rec.t_s.len();
    eprintln!(
        "preprocess: {n} samples x 3 axes, {revs} revolutions in {:.2} ms CPU (mean of {reps}): {:.1} M samples/s",
        mean * 1e3,
        n as f64 / mean / 1e6
    );
    if let Ok(path) = std::env::var("SLIPSENSE_SYNTH_CSV") {
        let mut out = String::from("t_s,ax_g,ay_g,az_g,angle_deg,slip,fx_n,fz_n,vx_kmh\n");
        for i in 0..n {
            let r = i / 10;
            let rig = if i % 10 == 0 {
                format!("{},{},{},{}", 0.001 * r as f64 / 1000.0, 100.0, 4020.0, 60.0)
            } else {
                ",,,".into()
            };
            let a = rec.angle_deg.as_ref().unwrap()[i];
            out.push_str(&format!(
                "{},{},{},{},{},{}\n",
                rec.t_s[i],
                rec.ax_g.as_ref().unwrap()[i],
                rec.ay_g.as_ref().unwrap()[i],
                rec.az_g[i],
                a,
                rig
            ));
        }
        std::fs::write(path, out).unwrap();
    }
}
