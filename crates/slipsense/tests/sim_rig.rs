//! Issue 20, Deliver 1: the rig's channels as a Flat-Trac reports them (sim::flattrac),
//! measured from the recordings: the label the rig computes from the wheel speed, its errors,
//! and the rig's clock and filter. The run's draws (`SimRun::rig`) are the simulator's known
//! truth, compared with what the channels show.

use slipsense::recording::Recording;
use slipsense::sim::{simulate_run, Plan, Programme, SimRun};

fn plan(programme: Programme, rig: &str, loads: &[f64]) -> Plan {
    let loads: Vec<String> = loads.iter().map(|l| format!("{l:.1}")).collect();
    let toml = format!(
        "[rig]\n{rig}\n[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [{}]\nduration_s = 6.0\nprogramme = {{ kind = \"constant\", slip = 0.0 }}\n",
        loads.join(", ")
    );
    let mut p = Plan::from_toml(&toml).unwrap();
    p.dataset[0].programme = programme;
    p.validate().unwrap();
    p
}

fn runs(plan: &Plan, seed: u64) -> Vec<SimRun> {
    plan.runs().iter().enumerate().map(|(i, s)| simulate_run(plan, s, i, seed).unwrap()).collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn slip(rec: &Recording) -> &[f64] {
    &rec.reference.slip.as_ref().unwrap().values
}

#[test]
fn free_rolling_gives_label_0_and_fx_0_at_every_load_without_errors_and_e_with_them() {
    let free = Programme::Constant { slip: 0.0 };
    for run in runs(&plan(free.clone(), "", &[2680.0, 4020.0, 5360.0]), 1) {
        let (s, fx) = (mean(slip(&run.recording)), mean(&run.recording.reference.fx_n.as_ref().unwrap().values));
        println!("{}: label {s:.2e}, Fx {fx:.2} N", run.spec.name);
        assert!(s.abs() < 5e-5, "{}: free-rolling label {s}", run.spec.name);
        assert!(fx.abs() < 5.0, "{}: free-rolling Fx {fx} N", run.spec.name);
        assert_eq!(run.rig, Default::default());
    }
    // With a reference-radius error and a belt-speed setpoint error the label at free rolling
    // reads (1 + e)(1 + s) - 1, different per run; the force (physics) is still 0.
    let errs = "reference_radius_error_sd = 0.01\nbelt_speed_error_sd = 0.005";
    let mut offsets = Vec::new();
    for seed in 1..=4 {
        for run in runs(&plan(free.clone(), errs, &[2680.0, 5360.0]), seed) {
            let d = run.rig;
            let want = (1.0 + d.reference_radius_error) * (1.0 + d.belt_speed_error) - 1.0;
            let (s, fx) = (mean(slip(&run.recording)), mean(&run.recording.reference.fx_n.as_ref().unwrap().values));
            assert!((s - want).abs() < 5e-5, "{} seed {seed}: label {s}, (1+e)(1+s)-1 = {want}", run.spec.name);
            assert!(fx.abs() < 5.0, "Fx {fx} N");
            assert!(run.truth.iter().all(|t| t.slip == 0.0), "the truth keeps the true slip");
            offsets.push(s);
        }
    }
    let sd = (offsets.iter().map(|o| o * o).sum::<f64>() / offsets.len() as f64).sqrt();
    println!("label offsets over 8 runs: rms {sd:.4} (draws of sd 0.01 and 0.005: 0.0112)");
    assert!(sd > 0.004 && sd < 0.025, "rms {sd}");
}

#[test]
fn belt_ripple_shows_in_the_label_only() {
    let run = &runs(
        &plan(
            Programme::Constant { slip: 0.0 },
            "slip_noise = 0.0\nbelt_ripple = 0.01\nbelt_ripple_hz = 2.0",
            &[4020.0],
        ),
        3,
    )[0];
    let s = slip(&run.recording);
    let rms = (s.iter().map(|v| v * v).sum::<f64>() / s.len() as f64).sqrt();
    // (1 + 0)/(1 + r) - 1 = -r + r^2 - ...: rms 0.01/sqrt(2), over whole ripple periods (6 s at 2 Hz)
    assert!((rms / (0.01 / 2f64.sqrt()) - 1.0).abs() < 0.02, "ripple rms {rms}");
}

/// The wheel speed from the encoder at each rig sample, rad/s: the unwrapped angle's central
/// difference over +-`half` DAQ samples.
fn encoder_omega(rec: &Recording, at: &[f64], half: usize) -> Vec<f64> {
    let a = rec.angle_deg.as_ref().unwrap();
    let mut u = Vec::with_capacity(a.len());
    let mut acc = a[0];
    u.push(acc);
    for w in a.windows(2) {
        acc += (w[1] - w[0] + 180.0).rem_euclid(360.0) - 180.0;
        u.push(acc);
    }
    at.iter()
        .map(|&t| {
            let i = rec.t_s.partition_point(|x| *x < t).clamp(half, rec.t_s.len() - 1 - half);
            (u[i + half] - u[i - half]).to_radians() / (rec.t_s[i + half] - rec.t_s[i - half])
        })
        .collect()
}

/// The lag (in rig samples, positive: `b` after `a`) that maximises the Pearson correlation of
/// `a[k]` and `b[k + lag]` over the same inner samples at every lag, within +-`max`.
fn lag_of(a: &[f64], b: &[f64], max: i64) -> i64 {
    let n = a.len().min(b.len()) as i64;
    let r = |l: i64| -> f64 {
        let ks = max..n - max;
        let m = (n - 2 * max) as f64;
        let ma = ks.clone().map(|k| a[k as usize]).sum::<f64>() / m;
        let mb = ks.clone().map(|k| b[(k + l) as usize]).sum::<f64>() / m;
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for k in ks {
            let (x, y) = (a[k as usize] - ma, b[(k + l) as usize] - mb);
            (sab, saa, sbb) = (sab + x * y, saa + x * x, sbb + y * y);
        }
        sab / (saa * sbb).sqrt()
    };
    (-max..=max).max_by(|&p, &q| r(p).total_cmp(&r(q))).unwrap_or(0)
}

#[test]
fn cross_correlation_recovers_the_clock_offset_plus_the_filter_delay() {
    let steps = Programme::Steps { levels: vec![-0.04, 0.03, -0.02, 0.04, -0.03, 0.02], hold_s: None };
    for (seed, filter) in [(5u64, None), (6, Some(10.0)), (7, Some(20.0))] {
        let rig = match filter {
            Some(f) => format!("clock_offset_sd_s = 0.1\nfilter_hz = {f}"),
            None => "clock_offset_sd_s = 0.1".to_string(),
        };
        let run = &runs(&plan(steps.clone(), &rig, &[4020.0]), seed)[0];
        let series = run.recording.reference.slip.as_ref().unwrap();
        let omega = encoder_omega(&run.recording, &series.t_s, 100);
        let dt = series.t_s[1] - series.t_s[0];
        let lag = lag_of(&omega, &series.values, 400) as f64 * dt;
        // a 2nd-order Butterworth's group delay at low frequency: sqrt(2) / (2 pi f_c)
        let delay = filter.map_or(0.0, |f| 2f64.sqrt() / (std::f64::consts::TAU * f));
        let want = run.rig.clock_offset_s + delay;
        println!(
            "seed {seed}, filter {filter:?} Hz: lag {:.1} ms = clock offset {:.1} ms + filter delay {:.1} ms ({:.1} ms)",
            1e3 * lag,
            1e3 * run.rig.clock_offset_s,
            1e3 * delay,
            1e3 * want
        );
        assert!(run.rig.clock_offset_s.abs() > 1e-3, "a drawn offset");
        assert!((lag - want).abs() <= dt * 1.0001, "lag {lag} s, offset + delay {want} s");
    }
}

#[test]
fn bad_rig_keys_are_refused_naming_the_key() {
    for (key, v) in [
        ("reference_radius_error_sd", "0.1"),
        ("clock_offset_sd_s", "-1"),
        ("filter_hz", "900.0"),
        ("belt_ripple_hz", "0.0"),
    ] {
        let toml = format!("[rig]\n{key} = {v}\n[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nduration_s = 1.0\nprogramme = {{ kind = \"constant\", slip = 0.0 }}\n");
        let err = Plan::from_toml(&toml).and_then(|p| p.validate().map(|_| p)).unwrap_err().to_string();
        assert!(err.contains(&format!("rig.{key}")), "{err}");
    }
}

/// SIMULATOR.md, "Rolling radius": TNO MF-Tyre 6.1's
/// `Re = R_Omega - (Fz0/Cz)(D atan(B rho_d) + F rho_d)`, `rho_d = delta / (Fz0/Cz)`,
/// `R_Omega = R0 (Q_RE0 + Q_V1 (V/V0)^2)`, with the
/// vertical stiffness `Cz = kz (1 + Q_V2 V/V0)`, at the spec's values (B, D, F = 8.4, 0.26,
/// 0.074; Q_V1 7e-4; Q_V2 0.047; R0 0.334 m, kz 230 kN/m, Fz0 4020 N, V0 16.7 m/s).
fn mf_tyre_re(fz: f64, v: f64) -> f64 {
    let (r0, kz, fz0, v0) = (0.334, 230_000.0, 4020.0, 16.7);
    let cz = kz * (1.0 + 0.047 * v / v0);
    let (delta, s) = (fz / cz, fz0 / cz);
    let rho = delta / s;
    r0 * (1.0 + 7e-4 * (v / v0).powi(2)) - s * (0.26 * (8.4 * rho).atan() + 0.074 * rho)
}

#[test]
fn free_rolling_wheel_speed_follows_the_mf_tyre_rolling_radius() {
    let loads = [2680.0, 4020.0, 5360.0];
    let mut p = plan(Programme::Constant { slip: 0.0 }, "", &loads);
    p.dataset[0].speeds_kmh = vec![30.0, 60.0];
    p.tire.rolling_radius = slipsense::sim::RollingRadius::MfTyre;
    p.validate().unwrap();
    let mut re = Vec::new();
    for run in runs(&p, 11) {
        let rec = &run.recording;
        // the mean wheel speed from the encoder: whole turns over the recording's time
        let a = rec.angle_deg.as_ref().unwrap();
        let turned: f64 = a.windows(2).map(|w| (w[1] - w[0] + 180.0).rem_euclid(360.0) - 180.0).sum();
        let omega = turned.to_radians() / (rec.t_s[rec.t_s.len() - 1] - rec.t_s[0]);
        let v = run.spec.vx_kmh / 3.6;
        let want = mf_tyre_re(run.spec.fz_n, v);
        let ratio = omega * want / v;
        println!("{}: Omega Re / V = {ratio:.6} (Re {:.2} mm)", run.spec.name, 1e3 * want);
        // the encoder's quantisation (0.1 deg) over ~6 s: below 1e-6
        assert!((ratio - 1.0).abs() < 1e-4, "{}: Omega Re_MF / V = {ratio}", run.spec.name);
        re.push(want);
    }
    // Over the loads, the radius moves by about 1.3 mm (R0 - delta/3: 3.9 mm), at either speed.
    for (k, speed) in ["30", "60"].iter().enumerate() {
        let span = re[3 * k] - re[3 * k + 2];
        println!("{speed} km/h: Re(2680 N) - Re(5360 N) = {:.2} mm", 1e3 * span);
        assert!(span > 1.0e-3 && span < 1.6e-3, "{span}");
    }
    assert!(re[3] > re[0], "the radius grows with speed");
}

/// SIMULATOR.md, "Scatter where it belongs": with `scatter_mode = "patch"` the revolution's
/// gain acts on the deformation only, so away from the patch (the liner a rigid circle there)
/// az is the unscattered run's, while a whole-signal gain moves the away level with it; in the
/// patch both scatter. Noise and ringing off, the same seed with and without scatter.
#[test]
fn patch_scatter_leaves_the_away_level_alone() {
    let quiet = "[sensor]\nnoise_g = 0.0\nringing_g = 0.0\n";
    let one = |extra: &str| -> SimRun {
        let toml = format!("{quiet}{extra}\n[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nrevolutions_per_run = 20\nprogramme = {{ kind = \"constant\", slip = 0.02 }}\n");
        let p = Plan::from_toml(&toml).unwrap();
        simulate_run(&p, &p.runs()[0], 0, 9).unwrap()
    };
    let base = one("scatter = 0.0");
    for (mode, away_moves) in [("patch", false), ("whole", true)] {
        let run = one(&format!("scatter = 0.05\nscatter_mode = \"{mode}\""));
        let (mut away, mut patch) = (0.0f64, 0.0f64);
        for tr in &run.truth {
            let c = run.recording.t_s.partition_point(|t| *t < tr.t_s);
            // samples per revolution, about: 60 km/h at 2 % slip on a 0.327 m radius is 52 rad/s
            let period = (std::f64::consts::TAU / 52.0 * 1e4) as usize;
            // half a revolution from the centre: the top of the wheel, where the gain is blended
            // between revolutions; a quarter: away from the patch, inside this revolution's gain
            for (k, sink) in [(period / 4, &mut away), (0, &mut patch)] {
                for i in [c.saturating_sub(k), c + k] {
                    let d = (run.recording.az_g[i] - base.recording.az_g[i]).abs();
                    *sink = sink.max(d);
                }
            }
        }
        println!("scatter 5 % {mode}: |az - unscattered az| up to {away:.3e} g a quarter turn from the patch, {patch:.3} g at its centre");
        if away_moves {
            assert!(away > 1.0, "{mode}: {away}");
        } else {
            assert!(away < 1e-9, "{mode}: {away}");
        }
        assert!(patch > 0.5, "{mode}: the patch scatters ({patch} g)");
    }
}
