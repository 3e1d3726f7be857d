//! The simulator's physics, measured from the paper plan's recordings through the pipeline
//! (SIMULATOR.md, "How we know it is right"; issue 2's "must show" list).
//!
//! The paper plan is simulated once per test binary (`sim::simulate_all(&Plan::paper_ideal(), seed)`)
//! and every run is pre-processed with the default settings (`revolution::preprocess`). The
//! tests read only what a real rig would record (the INTERFACES.md channels: `t_s`, `ax_g`,
//! `ay_g`, `az_g`, `angle_deg`, the rig's `slip`, `fx_n`) and what the pipeline outputs
//! (`Patch`: `centre_deg`, `b_deg`, `d_deg`, features; `Sample`s). The truth file is used only
//! where SIMULATOR.md says so: the geometric patch half-angle and the centre comparison, plus the
//! revolution count it holds. No simulator parameter is read back; the one physical constant, the
//! inner-liner radius r = 0.32 m, is the value SIMULATOR.md gives ("inner-liner radius ~0.32 m").

mod campaign_support;

use std::sync::OnceLock;

use campaign_support::median;
use rayon::prelude::*;
use slipsense::dsp;
use slipsense::recording::Series;
use slipsense::revolution::{preprocess, Extraction, PreprocessConfig};
use slipsense::sim::{self, Plan, SimRun};

/// The seed of `slipsense simulate` (its default).
const SEED: u64 = 20_221_024;
/// SIMULATOR.md, "Tire": "inner-liner radius ~0.32 m".
const R_LINER_M: f64 = 0.32;
/// Standard gravity, m/s^2 (METHOD.md §1: accelerations in g = 9.80665 m/s^2).
const G: f64 = 9.80665;

struct Run {
    sim: SimRun,
    ex: Extraction,
}

fn paper() -> &'static [Run] {
    static RUNS: OnceLock<Vec<Run>> = OnceLock::new();
    RUNS.get_or_init(|| {
        campaign_support::campaign(&Plan::paper_ideal(), SEED).into_iter().map(|(sim, ex)| Run { sim, ex }).collect()
    })
}

/// `x` wrapped into [-180, 180).
fn wrap180(x: f64) -> f64 {
    (x + 180.0).rem_euclid(360.0) - 180.0
}

/// The encoder angle unwrapped (steps outside [-180, 180] corrected by whole turns).
fn unwrap_deg(a: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(a.len());
    let mut acc = a[0];
    out.push(acc);
    for w in a.windows(2) {
        acc += wrap180(w[1] - w[0]);
        out.push(acc);
    }
    out
}

/// The patch of each truth row, matched by time (the nearest patch within a quarter revolution).
fn matched(run: &Run) -> Vec<(usize, Option<usize>)> {
    let p = &run.ex.patches;
    run.sim
        .truth
        .iter()
        .enumerate()
        .map(|(k, tr)| {
            let j = p.partition_point(|x| x.t_s < tr.t_s);
            let best = [j.checked_sub(1), Some(j)]
                .into_iter()
                .flatten()
                .filter(|&i| i < p.len())
                .min_by(|&a, &b| (p[a].t_s - tr.t_s).abs().total_cmp(&(p[b].t_s - tr.t_s).abs()));
            let period = 2.0 * std::f64::consts::PI / run.ex.samples[0].omega_rad_s;
            (k, best.filter(|&i| (p[i].t_s - tr.t_s).abs() < 0.25 * period))
        })
        .collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// SIMULATOR.md, "How we know it is right": "revolution counts per data set"; "The default
/// campaign": the counts that `preprocess` gives "(after skips, without the edge revolutions)
/// match the paper's (1082, 666, 470)". Issue 2: within 1 %, no more than 0.5 % skipped. The
/// pipeline finds every revolution the truth file lists (the simulator starts and ends each run
/// 90-270 deg from a patch centre, so no revolution is incomplete).
#[test]
fn revolution_counts_per_data_set_are_the_papers() {
    let mut counts = [0usize; 3];
    let mut skipped = [0usize; 3];
    for r in paper() {
        let ds = usize::from(r.sim.spec.dataset) - 1;
        counts[ds] += r.ex.samples.len();
        skipped[ds] += r.ex.skipped.total();
        assert_eq!(r.ex.samples.len(), r.sim.truth.len(), "{}: samples vs truth rows", r.sim.spec.name);
        assert_eq!(r.ex.edge, 0, "{}", r.sim.spec.name);
    }
    eprintln!("revolutions per data set {counts:?}, skipped {skipped:?}");
    for (ds, (&n, want)) in counts.iter().zip([1082usize, 666, 470]).enumerate() {
        let rel = (n as f64 - want as f64).abs() / want as f64;
        assert!(rel <= 0.01, "data set {}: {n} revolutions, paper {want}", ds + 1);
        assert!(skipped[ds] as f64 <= 0.005 * (n + skipped[ds]) as f64, "data set {}: {} skipped", ds + 1, skipped[ds]);
    }
    assert_eq!(counts, [1082, 666, 470]);
}

/// SIMULATOR.md, "How we know it is right": "detected patch centre within 1 deg of the truth
/// file's centre in at least 99 % of revolutions, in every run of all three data sets". A truth
/// revolution without a detected patch counts as a miss.
#[test]
fn detected_centre_within_1_deg_of_truth_in_99_percent_of_every_run() {
    let mut worst_share = 1.0f64;
    for r in paper() {
        let m = matched(r);
        let errs: Vec<f64> = m
            .iter()
            .map(|&(k, j)| match j {
                Some(j) => wrap180(r.ex.patches[j].centre_deg - r.sim.truth[k].centre_deg).abs(),
                None => f64::INFINITY,
            })
            .collect();
        let within = errs.iter().filter(|e| **e <= 1.0).count();
        let share = within as f64 / errs.len() as f64;
        let max = errs.iter().copied().fold(0.0, f64::max);
        let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
        eprintln!(
            "{}: centre within 1 deg {within}/{} ({:.2} %), max {max:.3} deg, rms {rms:.3} deg",
            r.sim.spec.name,
            errs.len(),
            100.0 * share
        );
        worst_share = worst_share.min(share);
        assert!(share >= 0.99, "{}: {:.2} % within 1 deg", r.sim.spec.name, 100.0 * share);
    }
    eprintln!("lowest share within 1 deg over the 18 runs: {:.2} %", 100.0 * worst_share);
}

/// SIMULATOR.md, "How we know it is right": "az away from the patch within 5 % of
/// `Omega^2 r + g cos(theta)` (theta from the patch centre), at 30 and 60 km/h, as the mean over
/// each 10 deg arc more than 60 deg from the patch".
///
/// Measured per revolution: theta is the encoder angle from the *detected* centre
/// (`Patch::centre_deg`), az is filtered as the pipeline filters it (Butterworth order 4, 400 Hz,
/// zero phase: METHOD.md §3.1), and `Omega(t)` is the rate of a least-squares parabola through the
/// encoder angle over the same 60..300 deg stretch (so a changing slip does not bias it); r is
/// SIMULATOR.md's 0.32 m. Each of the 24 arcs 60-70, ..., 290-300 deg of every revolution gives
/// a relative error `(mean az - mean model) / mean model`.
///
/// Asserted: (1) for every run and arc, the error averaged over the run's revolutions is within
/// 5 % (the spec) and in fact within 1 % (tight enough that dropping the gravity term, worth up
/// to 1/21 = 4.8 % at 30 km/h, fails); (2) at least 99.9 % of the single-revolution arc errors
/// are within 5 %. A single revolution's arc is not held to 5 % without exception: the
/// simulator's imperfections (SIMULATOR.md: 1-2 g white noise, about 1 % revolution-to-revolution
/// scatter) give it a spread of about 1.25 % (30 km/h) and 0.9 % (60 km/h), whose extreme over
/// 26 000 arcs is about 4.5 sigma.
#[test]
fn az_away_from_the_patch_is_omega_squared_r_plus_g_cos_theta() {
    let sos = dsp::butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    // Per run: (speed, per-arc mean signed error, single-arc errors).
    let per_run: Vec<(String, f64, [f64; 24], Vec<f64>)> = paper()
        .par_iter()
        .map(|r| {
            let rec = &r.sim.recording;
            assert!((rec.sample_rate_hz() - 10_000.0).abs() < 1e-6);
            let az = dsp::sosfiltfilt(&sos, &rec.az_g).unwrap();
            let raw_angle = rec.angle_deg.as_ref().unwrap();
            let u = unwrap_deg(raw_angle);
            let t = &rec.t_s;
            let mut single = Vec::new();
            let mut arc_sum = [0.0f64; 24];
            let mut n_revs = 0usize;
            for p in &r.ex.patches {
                let ic = t.partition_point(|&x| x < p.t_s).min(t.len() - 1);
                let uc = u[ic] + wrap180(p.centre_deg - raw_angle[ic]);
                // The samples 60..300 deg after the centre.
                let i0 = ic + u[ic..].partition_point(|&v| v - uc < 60.0);
                let i1 = ic + u[ic..].partition_point(|&v| v - uc < 300.0);
                if i1 >= t.len() {
                    continue; // the recording ends within this revolution
                }
                // LS parabola u = c0 + c1 x + c2 x^2, x = t - t_mid, over [i0, i1).
                let tm = 0.5 * (t[i0] + t[i1 - 1]);
                let mut s = [0.0f64; 5];
                let mut b = [0.0f64; 3];
                for i in i0..i1 {
                    let x = t[i] - tm;
                    let y = u[i] - uc;
                    let mut xp = 1.0;
                    for k in 0..5 {
                        s[k] += xp;
                        if k < 3 {
                            b[k] += xp * y;
                        }
                        xp *= x;
                    }
                }
                let c = solve3([[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]], b);
                let mut arcs = [(0.0f64, 0.0f64, 0usize); 24];
                for i in i0..i1 {
                    let rel = u[i] - uc;
                    let k = (((rel - 60.0) / 10.0) as usize).min(23);
                    let x = t[i] - tm;
                    let omega = (c[1] + 2.0 * c[2] * x).to_radians();
                    let want = omega * omega * R_LINER_M / G + rel.to_radians().cos();
                    arcs[k].0 += az[i];
                    arcs[k].1 += want;
                    arcs[k].2 += 1;
                }
                for (k, (got, want, n)) in arcs.into_iter().enumerate() {
                    assert!(n >= 10, "{}: an arc of {n} samples", r.sim.spec.name);
                    let e = (got - want) / want;
                    single.push(e);
                    arc_sum[k] += e;
                }
                n_revs += 1;
            }
            assert!(n_revs + 1 >= r.ex.patches.len());
            (r.sim.spec.name.clone(), r.sim.spec.vx_kmh, arc_sum.map(|x| x / n_revs as f64), single)
        })
        .collect();
    for v in [30.0, 60.0] {
        let runs: Vec<_> = per_run.iter().filter(|x| x.1 == v).collect();
        let worst_mean = runs.iter().flat_map(|x| x.2.iter().map(|e| e.abs())).fold(0.0, f64::max);
        let all: Vec<f64> = runs.iter().flat_map(|x| x.3.iter().copied()).collect();
        let worst_single = all.iter().map(|e| e.abs()).fold(0.0, f64::max);
        let within = all.iter().filter(|e| e.abs() <= 0.05).count() as f64 / all.len() as f64;
        let sd = (all.iter().map(|e| e * e).sum::<f64>() / all.len() as f64).sqrt();
        eprintln!(
            "{v} km/h: az vs Omega^2 r + g cos(theta), 10 deg arcs 60..300 deg from the centre: worst run-mean arc error \
             {:.3} %; single-revolution arcs: {} , rms {:.2} %, worst {:.2} %, within 5 %: {:.4} %",
            100.0 * worst_mean,
            all.len(),
            100.0 * sd,
            100.0 * worst_single,
            100.0 * within
        );
        for (name, _, m, _) in &runs {
            for (k, e) in m.iter().enumerate() {
                assert!(e.abs() < 0.05, "{name}: arc {}..{} deg: {:.3} %", 60 + 10 * k, 70 + 10 * k, 100.0 * e);
                assert!(e.abs() < 0.01, "{name}: arc {}..{} deg: {:.3} %", 60 + 10 * k, 70 + 10 * k, 100.0 * e);
            }
        }
        assert!(all.len() > 10_000, "{} arcs", all.len());
        assert!(within >= 0.999, "{v} km/h: {:.3} % of single-revolution arcs within 5 %", 100.0 * within);
    }
}

fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    std::array::from_fn(|j| {
        let mut m = a;
        for (row, bi) in m.iter_mut().zip(b) {
            row[j] = bi;
        }
        det(m) / d
    })
}

/// SIMULATOR.md, "How we know it is right": "patch half-angle: half the truth file's
/// entry-to-exit angle in 8-16 deg; the measured one (half the B-D distance, which lies inside
/// the geometric patch because v_z peaks where az crosses its mean) in 5-14 deg, about 10 deg at
/// 4020 N (the paper's "approximately +-10 deg"), both growing with load". Issue 2: the measured
/// one 7-12 deg at 4020 N. Checked for every revolution, and the per-run means grow with load at
/// each data set and speed.
#[test]
fn patch_half_angles_geometric_and_measured_grow_with_load() {
    let loads = [2680.0, 4020.0, 5360.0];
    let mut geo_by_load: [Vec<f64>; 3] = Default::default();
    let mut meas_by_load: [Vec<f64>; 3] = Default::default();
    let mut run_means: Vec<(u8, f64, f64, f64, f64)> = Vec::new(); // (ds, v, fz, geo, meas)
    for r in paper() {
        let li = loads.iter().position(|&l| l == r.sim.spec.fz_n).unwrap();
        let geo: Vec<f64> = r.sim.truth.iter().map(|t| 0.5 * (t.exit_deg - t.entry_deg).rem_euclid(360.0)).collect();
        let meas: Vec<f64> = r.ex.patches.iter().map(|p| 0.5 * (p.d_deg - p.b_deg)).collect();
        for p in &r.ex.patches {
            // The feature is the same width.
            assert!((p.features.patch_deg - (p.d_deg - p.b_deg)).abs() < 1e-9);
        }
        for &g in &geo {
            assert!((8.0..=16.0).contains(&g), "{}: geometric half-angle {g}", r.sim.spec.name);
        }
        for &m in &meas {
            assert!((5.0..=14.0).contains(&m), "{}: measured half-angle {m}", r.sim.spec.name);
            if li == 1 {
                assert!((7.0..=12.0).contains(&m), "{}: measured half-angle {m} at 4020 N", r.sim.spec.name);
            }
        }
        run_means.push((r.sim.spec.dataset, r.sim.spec.vx_kmh, r.sim.spec.fz_n, mean(&geo), mean(&meas)));
        geo_by_load[li].extend(geo);
        meas_by_load[li].extend(meas);
    }
    for (li, l) in loads.iter().enumerate() {
        let range =
            |v: &[f64]| (v.iter().copied().fold(f64::MAX, f64::min), v.iter().copied().fold(f64::MIN, f64::max));
        let (g0, g1) = range(&geo_by_load[li]);
        let (m0, m1) = range(&meas_by_load[li]);
        eprintln!(
            "{l} N: geometric half-angle mean {:.2} deg ({g0:.2}..{g1:.2}), measured (B-D)/2 mean {:.2} deg ({m0:.2}..{m1:.2})",
            mean(&geo_by_load[li]),
            mean(&meas_by_load[li])
        );
    }
    for ds in [1u8, 2, 3] {
        for v in [30.0, 60.0] {
            let m: Vec<&(u8, f64, f64, f64, f64)> = run_means.iter().filter(|x| x.0 == ds && x.1 == v).collect();
            assert_eq!(m.len(), 3);
            for w in m.windows(2) {
                assert!(w[0].2 < w[1].2);
                assert!(w[1].3 > w[0].3, "data set {ds} {v} km/h: geometric {} then {}", w[0].3, w[1].3);
                assert!(w[1].4 > w[0].4, "data set {ds} {v} km/h: measured {} then {}", w[0].4, w[1].4);
            }
        }
    }
    // The measured patch lies inside the geometric one.
    for li in 0..3 {
        assert!(mean(&meas_by_load[li]) < mean(&geo_by_load[li]));
    }
}

/// SIMULATOR.md, "Slip and force": "`z_diff = z_lp - z_tp` is positive when driving, negative
/// when braking, about linear from -4 % to 8 %"; "How we know it is right": "z_diff from the
/// window: sign and monotonicity on -4..8 %". Measured from the pipeline's window features
/// (`Features::z_diff`) against the rig's slip label, at each speed and load.
///
/// On a dedicated plan: slip held at -4, -3, ..., 8 % (10 revolutions each), with the random
/// imperfections switched off (sensor noise, ringing, scatter, rig noise; the misalignment and
/// the encoder quantisation stay), so that the median z_diff per level measures the model, not
/// the noise (with the default 1.5 g noise a single revolution's z_diff scatters by about
/// 0.5 g, more than the 0.15 g step from 7 to 8 % at 30 km/h): negative below 0, positive above,
/// strictly increasing level to level.
#[test]
fn z_diff_sign_and_monotonicity_on_minus_4_to_8_percent() {
    let plan = Plan::from_toml(
        "[sensor]\nnoise_g = 0.0\nringing_g = 0.0\nscatter = 0.0\n[rig]\nslip_noise = 0.0\n\
         [[dataset]]\nid = 9\nspeeds_kmh = [30.0, 60.0]\nloads_n = [2680.0, 4020.0, 5360.0]\n\
         revolutions_per_run = 130\nprogramme = { kind = \"steps\", levels = [-0.04, -0.03, -0.02, -0.01, 0.0, \
         0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08] }\n",
    )
    .unwrap();
    let levels: Vec<i32> = (-4..=8).collect();
    let runs: Vec<(String, Vec<f64>)> = sim::simulate_all(&plan, SEED)
        .unwrap()
        .into_par_iter()
        .map(|s| {
            let meta = slipsense::campaign::meta_for_spec(&s.spec);
            let ex = preprocess(&s.recording, &meta, &PreprocessConfig::default()).unwrap();
            let med = levels
                .iter()
                .map(|&l| {
                    // Revolutions settled at the level (the controller's transient excluded).
                    let z: Vec<f64> = ex
                        .samples
                        .iter()
                        .zip(&ex.patches)
                        .filter(|(a, _)| (100.0 * a.slip.unwrap() - l as f64).abs() < 0.1)
                        .map(|(_, p)| p.features.z_diff)
                        .collect();
                    assert!(z.len() >= 4, "{}: {} settled revolutions at {l} %", s.spec.name, z.len());
                    median(&z)
                })
                .collect();
            (s.spec.name, med)
        })
        .collect();
    for (name, med) in &runs {
        let line: Vec<String> = levels.iter().zip(med).map(|(l, m)| format!("{l}%:{m:+.3}")).collect();
        eprintln!("{name}: median z_diff (g) per slip level: {}", line.join(" "));
        for (&l, &m) in levels.iter().zip(med) {
            if l < 0 {
                assert!(m < 0.0, "{name}: z_diff {m} at {l} %");
            } else if l > 0 {
                assert!(m > 0.0, "{name}: z_diff {m} at {l} %");
            }
        }
        for (w, l) in med.windows(2).zip(&levels) {
            assert!(w[1] > w[0], "{name}: z_diff {} at {l} % then {} at {} %", w[0], w[1], l + 1);
        }
    }
}

/// The same property on the paper plan's noisy recordings, where the data allow it: in 1 % slip
/// bins (+-0.5 %) the median z_diff is negative at -4..-1 %, positive at 1..8 %, and increases
/// bin to bin on -4..4 % (Data Sets 1 and 2 hold or sweep these slips: 20-45 revolutions per bin
/// and run condition). Above 4 % only Data Set 3's sweep passes (0-3 revolutions per bin at
/// 30 km/h, so a bin may be empty), too few to order bins 1 % apart; the noise-free plan above
/// checks the order there.
#[test]
fn z_diff_on_the_paper_plan_sign_on_minus_4_to_8_and_monotonic_on_minus_4_to_4_percent() {
    let centres: Vec<i32> = (-4..=8).collect();
    for v in [30.0, 60.0] {
        for fz in [2680.0, 4020.0, 5360.0] {
            let mut bins: Vec<Vec<f64>> = vec![Vec::new(); centres.len()];
            for r in paper().iter().filter(|r| r.sim.spec.vx_kmh == v && r.sim.spec.fz_n == fz) {
                for (s, p) in r.ex.samples.iter().zip(&r.ex.patches) {
                    let pct = 100.0 * s.slip.unwrap();
                    let k = (pct + 4.5).floor();
                    if (0.0..centres.len() as f64).contains(&k) {
                        bins[k as usize].push(p.features.z_diff);
                    }
                }
            }
            let med: Vec<f64> = bins.iter().map(|b| median(b)).collect();
            let line: Vec<String> =
                centres.iter().zip(&med).zip(&bins).map(|((c, m), b)| format!("{c}%:{m:+.2}({})", b.len())).collect();
            eprintln!("{v} km/h {fz} N: median z_diff (g) per slip bin (revolutions): {}", line.join(" "));
            for ((&c, &m), b) in centres.iter().zip(&med).zip(&bins) {
                if c <= 4 {
                    assert!(b.len() >= 15, "{v} km/h {fz} N: {} revolutions at {c} %", b.len());
                } else if b.is_empty() {
                    continue;
                }
                if c < 0 {
                    assert!(m < 0.0, "{v} km/h {fz} N: z_diff {m} at {c} %");
                } else if c > 0 {
                    assert!(m > 0.0, "{v} km/h {fz} N: z_diff {m} at {c} %");
                }
            }
            for (w, c) in med[..9].windows(2).zip(&centres) {
                assert!(w[1] > w[0], "{v} km/h {fz} N: z_diff {} at {c} % then {} at {} %", w[0], w[1], c + 1);
            }
        }
    }
}

/// SIMULATOR.md, "Slip and force": "a passenger-tire set: ... force peak at kappa ~0.12-0.13";
/// "How we know it is right": "Fx(kappa) peak location from the rig's channels". From Data Set 3
/// (triangle to +-30 %), the rig's `fx_n` averaged in 0.5 % bins of the rig's `slip`; the peak is
/// the vertex of the parabola through the largest (driving) or smallest (braking) bin mean and its
/// neighbours. Asserted within 0.11..0.14 (driving) and -0.14..-0.11 (braking) at every speed and
/// load.
#[test]
fn fx_peak_slip_from_the_rig_channels() {
    for r in paper().iter().filter(|r| r.sim.spec.dataset == 3) {
        let rf = &r.sim.recording.reference;
        let (slip, fx): (&Series, &Series) = (rf.slip.as_ref().unwrap(), rf.fx_n.as_ref().unwrap());
        assert_eq!(slip.t_s, fx.t_s, "one rig clock");
        let w = 0.005;
        let nb = (0.6 / w) as usize; // -0.30..0.30
        let mut sum = vec![0.0f64; nb];
        let mut cnt = vec![0usize; nb];
        for (&s, &f) in slip.values.iter().zip(&fx.values) {
            let k = ((s + 0.3) / w).floor();
            if (0.0..nb as f64).contains(&k) {
                sum[k as usize] += f;
                cnt[k as usize] += 1;
            }
        }
        let centre = |k: usize| -0.3 + (k as f64 + 0.5) * w;
        let means: Vec<Option<f64>> = sum.iter().zip(&cnt).map(|(s, &c)| (c >= 20).then(|| s / c as f64)).collect();
        let peak = |sign: f64| -> f64 {
            let (k, _) = means
                .iter()
                .enumerate()
                .filter_map(|(k, m)| m.map(|m| (k, sign * m)))
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            let (a, b, c) = (means[k - 1].unwrap(), means[k].unwrap(), means[k + 1].unwrap());
            let (x, _) = dsp::parabola_vertex((-w, a), (0.0, b), (w, c)).unwrap();
            centre(k) + x
        };
        let (drive, brake) = (peak(1.0), peak(-1.0));
        eprintln!("{}: Fx peak at slip {drive:.4} (driving), {brake:.4} (braking)", r.sim.spec.name);
        assert!((0.11..=0.14).contains(&drive), "{}: driving peak at {drive}", r.sim.spec.name);
        assert!((-0.14..=-0.11).contains(&brake), "{}: braking peak at {brake}", r.sim.spec.name);
    }
}
