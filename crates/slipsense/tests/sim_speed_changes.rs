//! Belt-speed changes in the simulator (issue 7: "add a belt-speed programme to the simulator (a
//! ramp, and steps) to test speed changes"), measured from the example plan
//! `SPEED_CHANGES_PLAN_TOML` through the recording's channels and `revolution::preprocess`.
//!
//! The expected values come from the physics the plan states, written out here independently of
//! the simulator: the belt speed `Vx(t)` of each programme (from the plan's numbers),
//! `Omega = Vx (1 + kappa) / Re` with `Re = R0 - Fz / (3 kz)`, `az = Omega^2 r_l + g cos(theta)`
//! away from the patch, and the tangential term `r dOmega/dt` in `ax`. The truth file gives the
//! true slip and the patch centres.

use std::sync::OnceLock;

use slipsense::campaign::meta_for_spec;
use slipsense::recording::Recording;
use slipsense::revolution::{preprocess, Extraction, PreprocessConfig};
use slipsense::sim::{simulate_all, Plan, SimRun, SpeedProgramme, SPEED_CHANGES_PLAN_TOML};
use slipsense::G;

const SEED: u64 = 20_261_217;
/// The example plan's load, N, and the default tire: R0, kz, liner radius r_l.
const FZ_N: f64 = 4020.0;
const R0_M: f64 = 0.334;
const KZ_N_PER_M: f64 = 230_000.0;
const RL_M: f64 = 0.32;
/// The DAQ step, s.
const DT_S: f64 = 1e-4;

/// Effective rolling radius `R0 - delta / 3`, m.
fn re_m() -> f64 {
    R0_M - FZ_N / KZ_N_PER_M / 3.0
}

/// The ramp run's belt speed, km/h: 40 until 2 s, linear to 70 at 8 s, then 70.
fn ramp_kmh(t: f64) -> f64 {
    40.0 + 30.0 * ((t - 2.0) / 6.0).clamp(0.0, 1.0)
}

/// The steps run's belt speed, km/h: 40, 70, 40, 55 for 5 s each, moving between levels at 3 m/s².
fn steps_kmh(t: f64) -> f64 {
    let levels = [40.0, 70.0, 40.0, 55.0];
    let j = ((t / 5.0).floor().max(0.0) as usize).min(3);
    if j == 0 {
        return levels[0];
    }
    let (from, to) = (levels[j - 1], levels[j]);
    let moved = 3.0 * 3.6 * (t - 5.0 * j as f64); // km/h since the level began
    if moved < (to - from).abs() {
        from + moved.copysign(to - from)
    } else {
        to
    }
}

/// The plan and its two runs (ramp, steps), simulated once.
fn runs() -> &'static (Plan, Vec<SimRun>) {
    static RUNS: OnceLock<(Plan, Vec<SimRun>)> = OnceLock::new();
    RUNS.get_or_init(|| {
        eprintln!("seed {SEED}");
        let plan = Plan::from_toml(SPEED_CHANGES_PLAN_TOML).unwrap();
        let runs = simulate_all(&plan, SEED).unwrap();
        (plan, runs)
    })
}

fn ramp_run() -> &'static SimRun {
    &runs().1[0]
}

fn steps_run() -> &'static SimRun {
    &runs().1[1]
}

fn extraction(run: &SimRun) -> Extraction {
    preprocess(&run.recording, &meta_for_spec(&run.spec), &PreprocessConfig::default()).unwrap()
}

/// Linear interpolation of a series at `t`.
fn interp(ts: &[f64], vs: &[f64], t: f64) -> f64 {
    let k = ts.partition_point(|x| *x <= t).clamp(1, ts.len() - 1);
    let (t0, t1, v0, v1) = (ts[k - 1], ts[k], vs[k - 1], vs[k]);
    v0 + (v1 - v0) * (t - t0) / (t1 - t0)
}

/// Whether the DAQ clock jumps (a dropout) anywhere in `[t0, t1]`.
fn has_gap(rec: &Recording, t0: f64, t1: f64) -> bool {
    let (i0, i1) = (rec.t_s.partition_point(|x| *x < t0), rec.t_s.partition_point(|x| *x <= t1));
    rec.t_s[i0.saturating_sub(1)..(i1 + 1).min(rec.t_s.len())].windows(2).any(|w| w[1] - w[0] > 1.5 * DT_S)
}

/// The plan says what the tests below assume: a ramp 40 -> 70 km/h over 2-8 s in a 12 s run, and
/// steps 40, 70, 40, 55 km/h of 5 s at 3 m/s², both at 4020 N with gaps; the manifest's nominal
/// speed is the programme's time mean over the run.
#[test]
fn example_plan_is_the_documented_one() {
    let (plan, runs) = runs();
    let specs = plan.runs();
    assert_eq!(specs.len(), 2);
    assert_eq!(specs[0].name, "ds1_ramp40to70kmh_4020n");
    assert_eq!(specs[1].name, "ds2_steps40to70kmh_4020n");
    assert_eq!(
        specs[0].speed_programme,
        Some(SpeedProgramme::Ramp { from_kmh: 40.0, to_kmh: 70.0, start_s: Some(2.0), ramp_s: Some(6.0) })
    );
    assert_eq!(
        specs[1].speed_programme,
        Some(SpeedProgramme::Steps {
            levels_kmh: vec![40.0, 70.0, 40.0, 55.0],
            hold_s: Some(5.0),
            accel_mps2: Some(3.0)
        })
    );
    assert!(specs.iter().all(|s| s.fz_n == FZ_N));
    assert_eq!(plan.faults.dropouts, 2);
    // time means: (2 * 40 + 6 * 55 + 4 * 70) / 12, and the steps' levels less what each
    // transition (|dv| / a long, at the mean of its two levels) loses
    assert!((specs[0].vx_kmh - 57.5).abs() < 1e-9, "{}", specs[0].vx_kmh);
    let lost: f64 = [(40.0f64, 70.0f64), (70.0, 40.0), (40.0, 55.0)]
        .iter()
        .map(|(a, b)| {
            let t = (b - a).abs() / 3.6 / 3.0;
            (b - 0.5 * (a + b)) * t
        })
        .sum();
    let want = (5.0 * (40.0 + 70.0 + 40.0 + 55.0) - lost) / 20.0;
    assert!((specs[1].vx_kmh - want).abs() < 1e-9, "{} vs {want}", specs[1].vx_kmh);
    // each run lasts about its duration and has its gaps
    for r in runs {
        let t_end = *r.recording.t_s.last().unwrap();
        let gaps = r.recording.t_s.windows(2).filter(|w| w[1] - w[0] > 1.5 * DT_S).count();
        eprintln!(
            "{}: {} samples, {t_end:.3} s, {} truth rows, {gaps} gaps",
            r.spec.name,
            r.recording.t_s.len(),
            r.truth.len()
        );
        assert!((1..=2).contains(&gaps), "{gaps}");
    }
}

/// The rig's `vx_kmh` channel records `Vx(t)` (noise 0.05 km/h rms), and the truth rows' centre
/// times are one revolution of rolling apart: at the steps run's constant slip (1 %),
/// `integral Vx dt = 2 pi Re / (1 + kappa)` between consecutive patch centres.
#[test]
fn rig_channel_and_truth_follow_the_programme() {
    for (run, vx_of) in [(ramp_run(), ramp_kmh as fn(f64) -> f64), (steps_run(), steps_kmh)] {
        let s = run.recording.reference.vx_kmh.as_ref().unwrap();
        let res: Vec<f64> = s.t_s.iter().zip(&s.values).map(|(t, v)| v - vx_of(*t)).collect();
        let n = res.len() as f64;
        let mean = res.iter().sum::<f64>() / n;
        let rms = (res.iter().map(|r| r * r).sum::<f64>() / n).sqrt();
        eprintln!("{}: vx channel - Vx(t): mean {mean:.4}, rms {rms:.4} km/h over {n} samples", run.spec.name);
        assert!(mean.abs() < 0.01 && rms < 0.06, "{mean} {rms}");
    }
    let run = steps_run();
    let want = std::f64::consts::TAU * re_m() / 1.01;
    let mut worst = 0.0f64;
    for w in run.truth.windows(2) {
        let (t0, t1) = (w[0].t_s, w[1].t_s);
        let steps = ((t1 - t0) / 1e-5).ceil() as usize;
        let h = (t1 - t0) / steps as f64;
        let dist: f64 = (0..steps).map(|k| steps_kmh(t0 + (k as f64 + 0.5) * h) / 3.6 * h).sum();
        worst = worst.max((dist / want - 1.0).abs());
    }
    eprintln!("belt travel between truth centres vs 2 pi Re / (1 + kappa): worst {worst:.2e} (relative)");
    assert!(worst < 1e-5, "{worst:e}");
}

/// `omega_rad_s` from `preprocess` (the encoder's angle model at the patch centre) is
/// `Vx(t_c) (1 + kappa) / Re`, with `kappa` the truth row's slip, over the ramp and through the
/// steps' transitions: within 1e-4 where the slip and the belt's acceleration are steady over the
/// revolution, 3e-3 next to a slip step (the ramp run's, at 3, 6 and 9 s) or a kink of the belt
/// speed (where a ramp or transition starts or ends), where the angle model, one parabola over a
/// revolution, cannot follow the controller's exponential (4 % in 0.15 s) or a jump of `dOmega/dt`.
#[test]
fn preprocess_omega_follows_the_belt_speed() {
    let t_move = 30.0 / 3.6 / 3.0;
    for (run, vx_of) in [(ramp_run(), ramp_kmh as fn(f64) -> f64), (steps_run(), steps_kmh)] {
        let ramp = run.spec.name.contains("ramp");
        let slip_steps: &[f64] = if ramp { &[3.0, 6.0, 9.0] } else { &[] };
        let kinks: &[f64] =
            if ramp { &[2.0, 8.0] } else { &[5.0, 5.0 + t_move, 10.0, 10.0 + t_move, 15.0, 15.0 + t_move / 2.0] };
        let ex = extraction(run);
        let (mut worst_steady, mut worst_event, mut lo, mut hi, mut n_steady) = (0.0f64, 0.0f64, f64::MAX, 0.0f64, 0);
        for s in &ex.samples {
            let tr = run.truth.iter().min_by(|a, b| (a.t_s - s.t_s).abs().total_cmp(&(b.t_s - s.t_s).abs())).unwrap();
            let want = vx_of(tr.t_s) / 3.6 * (1.0 + tr.slip) / re_m();
            let e = (s.omega_rad_s / want - 1.0).abs();
            let near = slip_steps.iter().any(|t| (s.t_s - 0.45..=s.t_s + 0.2).contains(t))
                || kinks.iter().any(|t| (s.t_s - t).abs() < 0.25);
            if near {
                worst_event = worst_event.max(e);
            } else {
                worst_steady = worst_steady.max(e);
                n_steady += 1;
            }
            (lo, hi) = (lo.min(want), hi.max(want));
        }
        eprintln!(
            "{}: {} revolutions, Omega {lo:.2}..{hi:.2} rad/s, worst relative error {worst_steady:.2e} where steady \
             ({n_steady}), {worst_event:.2e} next to a slip step or speed kink",
            run.spec.name,
            ex.samples.len()
        );
        assert!(hi / lo > 1.7, "the speed changes by 70/40");
        assert!(n_steady > ex.samples.len() / 2);
        assert!(worst_steady < 1e-4, "{worst_steady:e}");
        assert!(worst_event < 3e-3, "{worst_event:e}");
    }
}

/// Away from the patch `az = Omega(t)^2 r_l + g cos(theta)` (SIMULATOR.md: "az away from the
/// patch within 5 % of Omega^2 r + g cos(theta)... as the mean over each 10 deg arc more than 60
/// deg from the patch"), with `Omega(t) = Vx(t) (1 + kappa(t)) / Re` at each sample, `kappa(t)`
/// the rig's slip channel, `theta` the encoder angle from the truth centre.
#[test]
fn az_away_from_patch_follows_omega_squared() {
    for run in [ramp_run(), steps_run()] {
        let vx_of: fn(f64) -> f64 = if run.spec.name.contains("ramp") { ramp_kmh } else { steps_kmh };
        let rec = &run.recording;
        let ang = rec.angle_deg.as_ref().unwrap();
        let slip = rec.reference.slip.as_ref().unwrap();
        let (mut worst, mut sum, mut n_arcs) = (0.0f64, 0.0, 0usize);
        let (mut az_lo, mut az_hi) = (f64::MAX, 0.0f64);
        for w in run.truth.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            if has_gap(rec, a.t_s, b.t_s) {
                continue;
            }
            // 10 deg arcs from 60 to 300 deg after centre a (more than 60 deg from both patches)
            let mut arcs = [(0.0f64, 0.0f64, 0usize); 24];
            let i0 = rec.t_s.partition_point(|t| *t < a.t_s);
            let i1 = rec.t_s.partition_point(|t| *t < b.t_s);
            for (i, a_deg) in ang.iter().enumerate().take(i1).skip(i0) {
                let theta = (a_deg - a.centre_deg).rem_euclid(360.0);
                if !(60.0..300.0).contains(&theta) {
                    continue;
                }
                let t = rec.t_s[i];
                let omega = vx_of(t) / 3.6 * (1.0 + interp(&slip.t_s, &slip.values, t)) / re_m();
                let want = (omega * omega * RL_M + G * theta.to_radians().cos()) / G;
                let k = ((theta - 60.0) / 10.0) as usize;
                if let Some(arc) = arcs.get_mut(k) {
                    *arc = (arc.0 + rec.az_g[i], arc.1 + want, arc.2 + 1);
                }
            }
            for (got, want, n) in arcs {
                if n > 0 {
                    let e = got / want - 1.0;
                    worst = worst.max(e.abs());
                    sum += e;
                    n_arcs += 1;
                    az_lo = az_lo.min(got / n as f64);
                    az_hi = az_hi.max(got / n as f64);
                }
            }
        }
        let mean = sum / n_arcs as f64;
        eprintln!(
            "{}: {n_arcs} arcs, az {az_lo:.1}..{az_hi:.1} g, arc mean vs Omega^2 r + g cos: worst {worst:.4}, mean {mean:.5}",
            run.spec.name
        );
        assert!(az_hi / az_lo > 2.5, "the away level grows with (70/40)^2");
        assert!(worst < 0.05, "{worst}");
        assert!(mean.abs() < 0.005, "{mean}");
    }
}

/// `preprocess` finds every revolution of the truth file except those whose one-revolution span
/// (±180 deg around the centre) touches a gap, which it counts as `gap`; each sample's centre
/// time is the truth row's within 1 deg of rotation.
#[test]
fn preprocess_finds_the_truth_revolutions() {
    for run in [ramp_run(), steps_run()] {
        let rec = &run.recording;
        let ex = extraction(run);
        let lost: Vec<usize> = run
            .truth
            .iter()
            .filter(|tr| {
                let half = 0.5 * std::f64::consts::TAU / (ramp_or_steps(run, tr.t_s) / 3.6 * (1.0 + tr.slip) / re_m());
                has_gap(rec, tr.t_s - half, tr.t_s + half)
            })
            .map(|tr| tr.revolution)
            .collect();
        let mut matched = vec![false; run.truth.len()];
        let mut ks = Vec::new();
        let mut worst_deg = 0.0f64;
        for s in &ex.samples {
            let (k, tr) = run
                .truth
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1.t_s - s.t_s).abs().total_cmp(&(b.1.t_s - s.t_s).abs()))
                .unwrap();
            let deg = ((s.t_s - tr.t_s) * s.omega_rad_s).to_degrees().abs();
            worst_deg = worst_deg.max(deg);
            assert!(!matched[k], "two samples for truth revolution {k}");
            matched[k] = true;
            ks.push(k);
        }
        let missed: Vec<usize> =
            run.truth.iter().zip(&matched).filter(|(_, m)| !**m).map(|(t, _)| t.revolution).collect();
        eprintln!(
            "{}: truth {} revolutions, preprocess {} samples, skipped {}, edge {}; lost to gaps {:?}; centre time within {worst_deg:.3} deg",
            run.spec.name,
            run.truth.len(),
            ex.samples.len(),
            ex.skipped,
            ex.edge,
            lost
        );
        assert!(!lost.is_empty(), "the plan's gaps fall on revolutions");
        assert_eq!(missed, lost);
        assert_eq!(ex.skipped.gap, lost.len());
        assert_eq!(ex.skipped.total(), lost.len());
        assert_eq!(ex.samples.len() + lost.len(), run.truth.len());
        assert!(worst_deg < 1.0, "{worst_deg}");
        // the revolution index follows the wheel's turns across the gaps
        for (s, k) in ex.samples.iter().zip(&ks) {
            let want = run.truth[*k].revolution - run.truth[ks[0]].revolution;
            assert_eq!(s.revolution - ex.samples[0].revolution, want);
        }
    }
}

fn ramp_or_steps(run: &SimRun, t: f64) -> f64 {
    if run.spec.name.contains("ramp") {
        ramp_kmh(t)
    } else {
        steps_kmh(t)
    }
}

/// The least-squares solution of the normal equations `A x = b` (3 x 3, Gaussian elimination).
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> [f64; 3] {
    for c in 0..3 {
        let p = (c..3).max_by(|i, j| a[*i][c].abs().total_cmp(&a[*j][c].abs())).unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..3 {
            let f = a[r][c] / a[c][c];
            let pivot = a[c];
            for (x, p) in a[r].iter_mut().zip(pivot).skip(c) {
                *x -= f * p;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 3];
    for c in (0..3).rev() {
        let s: f64 = (c + 1..3).map(|k| a[c][k] * x[k]).sum();
        x[c] = (b[c] - s) / a[c][c];
    }
    x
}

/// `ax` carries the tangential term `r dOmega/dt` on the belt's ramps (the steps run's
/// transitions at 3 m/s², constant slip 1 %). The mean tangential acceleration over a window is
/// the change of the point's speed along the liner, `n Omega`, over it; so over a revolution taken
/// between the tops of the wheel (midway between patch centres, where the liner is round, `n = r_l`)
/// the kinematic `ax` averages to `r_l dOmega/dt` whatever the patch's shape (from centre to
/// centre it would be `h dOmega/dt`, `h` the liner's depth at the patch centre, 3 % less).
/// Per revolution, the mean of `ax` less gravity's `g sin(theta)` (which does not average out when
/// the wheel accelerates) is fitted as `c + k mean(az) + b r_l dOmega/dt / g`, with
/// `dOmega/dt = Vx'(t) (1 + kappa) / Re` from the programme, and `k` the sensor misalignment's
/// leak of `az` (set by the holds at 40, 70 and 55 km/h). `b` is 1 within 3 %.
#[test]
fn ax_mean_over_a_revolution_shows_r_domega_dt() {
    let run = steps_run();
    let rec = &run.recording;
    let ang = rec.angle_deg.as_ref().unwrap();
    let accel = |t: f64| -> f64 {
        let h = 1e-6;
        (steps_kmh(t + h) - steps_kmh(t - h)) / 3.6 / (2.0 * h)
    };
    let (mut ata, mut atb) = ([[0.0; 3]; 3], [0.0; 3]);
    let (mut n_moving, mut n) = (0, 0);
    let mut tangential_max = 0.0f64;
    for w in run.truth.windows(3) {
        let (a, b, c) = (&w[0], &w[1], &w[2]);
        let (t0, t1) = (0.5 * (a.t_s + b.t_s), 0.5 * (b.t_s + c.t_s));
        if has_gap(rec, t0, t1) {
            continue;
        }
        let i0 = rec.t_s.partition_point(|t| *t < t0);
        let i1 = rec.t_s.partition_point(|t| *t < t1);
        let m = (i1 - i0) as f64;
        let mut sums = [0.0; 3]; // ax - g sin(theta) in g, az in g, r_l dOmega/dt in g
        for (i, a_deg) in ang.iter().enumerate().take(i1).skip(i0) {
            let theta = (a_deg - b.centre_deg).to_radians();
            sums[0] += rec.ax_g.as_ref().unwrap()[i] - theta.sin();
            sums[1] += rec.az_g[i];
            sums[2] += RL_M * accel(rec.t_s[i]) * (1.0 + b.slip) / re_m() / G;
        }
        let [y, az, tang] = sums.map(|v| v / m);
        let x = [1.0, az, tang];
        for r in 0..3 {
            for c in 0..3 {
                ata[r][c] += x[r] * x[c];
            }
            atb[r] += x[r] * y;
        }
        n += 1;
        if tang.abs() > 0.2 {
            n_moving += 1;
        }
        tangential_max = tangential_max.max(tang.abs());
    }
    let [c, k, b] = solve3(ata, atb);
    eprintln!(
        "ax revolution means over {n} revolutions ({n_moving} on a ramp, r dOmega/dt up to {tangential_max:.3} g): \
         offset {c:.4} g, az leak {k:.5}, tangential gain {b:.4}"
    );
    assert!(n_moving >= 30, "{n_moving}");
    assert!((b - 1.0).abs() < 0.03, "{b}");
    // the leak is the misalignment's: about sin(1.2 deg) of az
    assert!((0.01..0.03).contains(&k), "{k}");
}

/// A run spec built by hand is checked too: a transition that cannot fit its hold is a one-line
/// error naming the run and the key, not a recording.
#[test]
fn hand_made_spec_with_an_impossible_transition_is_an_error() {
    let (plan, _) = runs();
    let mut spec = plan.runs().remove(1);
    spec.speed_programme =
        Some(SpeedProgramme::Steps { levels_kmh: vec![40.0, 70.0], hold_s: Some(1.0), accel_mps2: Some(3.0) });
    let e = slipsense::sim::simulate_run(plan, &spec, 1, SEED).unwrap_err().to_string();
    assert!(e.contains("ds2_steps40to70kmh_4020n") && e.contains("speed_programme.accel_mps2"), "{e}");
    assert!(!e.contains('\n'), "{e}");
}
