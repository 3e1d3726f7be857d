//! Physics of the built-in simulator, measured from its output channels (SIMULATOR.md, "How we
//! know it is right"). Each test names the sentence of SIMULATOR.md it checks. The measurements
//! use only the recording's channels (accelerations, encoder, rig series); the truth rows are used
//! to locate the patch where the spec says so, and as the quantity under test where it says so.

use slipsense::recording::{Recording, TruthRow};
use slipsense::sim::{simulate_all, simulate_run, Plan, Programme, RunLength, RunSpec, SimRun};
use slipsense::G;

/// scipy.signal 1.17 `butter(4, 400, fs=10000, output='sos')` (the fixture
/// `butter_sos_order4_400hz_fs10k.csv`): rows b0 b1 b2 a0 a1 a2.
const SOS: [[f64; 6]; 2] = [
    [
        0.0001832160233696094,
        0.000_366_432_046_739_218_8,
        0.0001832160233696094,
        1.0,
        -1.5752399777881516,
        0.626_334_259_159_141_4,
    ],
    [1.0, 2.0, 1.0, 1.0, -1.7688278599237215, 0.826_201_332_947_615_9],
];

fn sosfilt(x: &mut [f64]) {
    for s in SOS {
        let (mut z1, mut z2) = (0.0, 0.0);
        // start from the steady state of the first sample (like scipy's sosfilt_zi)
        let x0 = x.first().copied().unwrap_or(0.0);
        let gain = (s[0] + s[1] + s[2]) / (1.0 + s[4] + s[5]);
        let y0 = gain * x0;
        z1 = z1 + y0 - s[0] * x0;
        z2 = z2 + s[2] * x0 - s[5] * y0;
        for v in x.iter_mut() {
            let xi = *v;
            let y = s[0] * xi + z1;
            z1 = s[1] * xi - s[4] * y + z2;
            z2 = s[2] * xi - s[5] * y;
            *v = y;
        }
    }
}

/// The paper's 400 Hz Butterworth, zero phase: forward and backward with a 2000-sample odd
/// extension at each end (scipy `sosfiltfilt` semantics up to the padding length).
fn lowpass(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let pad = 2000.min(n - 1);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    for i in (1..=pad).rev() {
        ext.push(2.0 * x[0] - x[i]);
    }
    ext.extend_from_slice(x);
    for i in 1..=pad {
        ext.push(2.0 * x[n - 1] - x[n - 1 - i]);
    }
    sosfilt(&mut ext);
    ext.reverse();
    sosfilt(&mut ext);
    ext.reverse();
    ext[pad..pad + n].to_vec()
}

fn plan_with(speeds: &[f64], loads: &[f64], programme: Programme, revolutions_per_run: usize) -> Plan {
    let mut p = Plan::paper_ideal();
    p.dataset.truncate(1);
    let d = &mut p.dataset[0];
    d.speeds_kmh = speeds.to_vec();
    d.loads_n = loads.to_vec();
    d.programme = programme;
    d.revolutions = None;
    d.revolutions_per_run = Some(revolutions_per_run);
    p.validate().unwrap();
    p
}

fn constant(slip: f64) -> Programme {
    Programme::Constant { slip }
}

fn run_one(plan: &Plan, vx: f64, fz: f64, seed: u64) -> SimRun {
    let runs = plan.runs();
    let (i, spec) = runs.iter().enumerate().find(|(_, r)| r.vx_kmh == vx && r.fz_n == fz).unwrap();
    simulate_run(plan, spec, i, seed).unwrap()
}

/// Signed angle difference a - b wrapped to (-180, 180].
fn wrap180(d: f64) -> f64 {
    let mut x = d.rem_euclid(360.0);
    if x > 180.0 {
        x -= 360.0;
    }
    x
}

/// Encoder angle of samples `lo..hi` relative to a truth centre (deg), unwrapped so that sample
/// `c` (the centre's sample) is within 180 deg of 0.
fn rel_angles(rec: &Recording, centre_deg: f64, lo: usize, hi: usize, c: usize) -> Vec<f64> {
    let ang = rec.angle_deg.as_ref().unwrap();
    let mut out = Vec::with_capacity(hi - lo);
    let mut prev = wrap180(ang[lo] - centre_deg);
    let mut acc = prev;
    out.push(acc);
    for a in &ang[lo + 1..hi] {
        let r = wrap180(a - centre_deg);
        acc += wrap180(r - prev);
        prev = r;
        out.push(acc);
    }
    let off = 360.0 * (out[c - lo] / 360.0).round();
    for v in out.iter_mut() {
        *v -= off;
    }
    out
}

/// The sample index nearest to time `t`.
fn idx(rec: &Recording, t: f64) -> usize {
    rec.t_s.partition_point(|x| *x < t).min(rec.t_s.len() - 1)
}

/// Revolution period from the encoder: mean samples between successive wraps (wrapping back by
/// more than 180 deg), over the whole recording.
fn samples_per_rev(rec: &Recording) -> f64 {
    let ang = rec.angle_deg.as_ref().unwrap();
    let wraps: Vec<usize> = (1..ang.len()).filter(|&i| ang[i] < ang[i - 1] - 180.0).collect();
    (wraps[wraps.len() - 1] - wraps[0]) as f64 / (wraps.len() - 1) as f64
}

/// One revolution's window, from the truth centre: (angles rel. to the centre, filtered az,
/// filtered ax), over centre +-180 deg.
struct Rev {
    ang: Vec<f64>,
    az: Vec<f64>,
    ax: Vec<f64>,
}

fn revolutions(run: &SimRun) -> (Vec<Rev>, f64) {
    let rec = &run.recording;
    let azf = lowpass(&rec.az_g);
    let axf = lowpass(rec.ax_g.as_ref().unwrap());
    let spr = samples_per_rev(rec);
    let half = (spr / 2.0) as usize;
    let mut out = Vec::new();
    for tr in &run.truth {
        let c = idx(rec, tr.t_s);
        if c < half + 1 || c + half + 1 >= rec.t_s.len() {
            continue;
        }
        let (lo, hi) = (c - half, c + half);
        out.push(Rev {
            ang: rel_angles(rec, tr.centre_deg, lo, hi, c),
            az: azf[lo..hi].to_vec(),
            ax: axf[lo..hi].to_vec(),
        });
    }
    (out, spr)
}

/// Points B and D: the extremes of v_z (the integral of the de-meaned filtered az over the
/// revolution) before and after the centre, refined by a parabola; returns (B, D) in deg.
fn b_and_d(r: &Rev) -> (f64, f64) {
    let mean = r.az.iter().sum::<f64>() / r.az.len() as f64;
    let mut vz = Vec::with_capacity(r.az.len());
    let mut acc = 0.0;
    for a in &r.az {
        acc += a - mean;
        vz.push(acc);
    }
    let pick = |lo: f64, hi: f64, sign: f64| -> f64 {
        let mut best = usize::MAX;
        for i in 1..vz.len() - 1 {
            if r.ang[i] >= lo && r.ang[i] <= hi && (best == usize::MAX || sign * vz[i] > sign * vz[best]) {
                best = i;
            }
        }
        let (y0, y1, y2) = (vz[best - 1], vz[best], vz[best + 1]);
        let den = y0 - 2.0 * y1 + y2;
        let off = if den != 0.0 { 0.5 * (y0 - y2) / den } else { 0.0 };
        let step = 0.5 * (r.ang[best + 1] - r.ang[best - 1]);
        r.ang[best] + off * step
    };
    (pick(-40.0, 0.0, 1.0), pick(0.0, 40.0, -1.0))
}

/// z_lp, z_tp, z_min of one revolution, from the filtered az around the detected centre.
fn z_features(r: &Rev) -> (f64, f64, f64) {
    let (b, d) = b_and_d(r);
    let c = 0.5 * (b + d);
    let mut lp = f64::MIN;
    let mut tp = f64::MIN;
    let mut zmin = f64::MAX;
    for (a, z) in r.ang.iter().zip(&r.az) {
        let x = a - c;
        if (-35.0..0.0).contains(&x) {
            lp = lp.max(*z);
        }
        if x > 0.0 && x <= 35.0 {
            tp = tp.max(*z);
        }
        if x.abs() <= 10.0 {
            zmin = zmin.min(*z);
        }
    }
    (lp, tp, zmin)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

// SIMULATOR.md, "Wheel kinematics": "the number of samples per revolution follows speed and slip
// (about 1233 at 60 km/h, 2467 at 30 km/h)". Measured from the encoder's wraps.
#[test]
fn samples_per_revolution_follow_speed_and_slip() {
    let plan = plan_with(&[30.0, 60.0], &[4020.0], constant(0.0), 30);
    let s60 = samples_per_rev(&run_one(&plan, 60.0, 4020.0, 1).recording);
    let s30 = samples_per_rev(&run_one(&plan, 30.0, 4020.0, 1).recording);
    eprintln!("samples per revolution: 60 km/h {s60:.1}, 30 km/h {s30:.1}");
    assert!((s60 / 1233.0 - 1.0).abs() < 0.01, "{s60}");
    assert!((s30 / 2467.0 - 1.0).abs() < 0.01, "{s30}");
    assert!((s30 / s60 - 2.0).abs() < 0.002, "{}", s30 / s60);
    // Omega = Vx (1 + kappa) / Re: 4 % slip shortens the revolution by 1/1.04
    let p4 = plan_with(&[60.0], &[4020.0], constant(0.04), 30);
    let s4 = samples_per_rev(&run_one(&p4, 60.0, 4020.0, 1).recording);
    assert!((s60 / s4 - 1.04).abs() < 0.001, "{}", s60 / s4);
}

// SIMULATOR.md, "How we know": "az away from the patch within 5 % of Omega^2 r + g cos(theta)
// (theta from the patch centre), at 30 and 60 km/h, as the mean over each 10 deg arc more than
// 60 deg from the patch". Omega from the encoder; r the liner radius 0.32 m; theta from the
// truth centre.
#[test]
fn az_away_from_patch_is_centripetal_plus_gravity() {
    for vx in [30.0, 60.0] {
        let plan = plan_with(&[vx], &[2680.0, 5360.0], constant(0.0), 20);
        for fz in [2680.0, 5360.0] {
            let run = run_one(&plan, vx, fz, 7);
            let spr = samples_per_rev(&run.recording);
            let omega = std::f64::consts::TAU * plan.daq_hz / spr;
            let rec = &run.recording;
            // per arc: (sum, count) over all revolutions; and per revolution and arc
            let mut arcs = vec![(0.0, 0usize); 36];
            let mut per_rev = Vec::new();
            for tr in &run.truth[1..run.truth.len() - 1] {
                let c = idx(rec, tr.t_s);
                let half = (spr / 2.0) as usize;
                let ang = rel_angles(rec, tr.centre_deg, c - half, c + half, c);
                let mut this = vec![(0.0, 0usize); 36];
                for (a, z) in ang.iter().zip(&rec.az_g[c - half..c + half]) {
                    let k = ((a + 180.0) / 10.0).floor();
                    if (0.0..36.0).contains(&k) {
                        this[k as usize].0 += z;
                        this[k as usize].1 += 1;
                    }
                }
                for (k, (s, n)) in this.iter().enumerate() {
                    // only full arcs (the revolution's ends may cut the arcs at +-180 deg)
                    if *n as f64 >= 0.9 * spr / 36.0 {
                        arcs[k].0 += s;
                        arcs[k].1 += n;
                        per_rev.push((k, s / *n as f64));
                    }
                }
            }
            let want = |k: usize| {
                let mid = -175.0 + 10.0 * k as f64;
                omega * omega * 0.32 / G + f64::to_radians(mid).cos()
            };
            let far = |k: usize| {
                let lo = -180.0 + 10.0 * k as f64;
                lo.abs().min((lo + 10.0).abs()) > 60.0
            };
            let worst = (0..36)
                .filter(|k| far(*k))
                .fold(0.0f64, |m, k| m.max((arcs[k].0 / arcs[k].1 as f64 / want(k) - 1.0).abs()));
            let rev_errs: Vec<f64> =
                per_rev.iter().filter(|(k, _)| far(*k)).map(|(k, v)| (v / want(*k) - 1.0).abs()).collect();
            let rev_ok = rev_errs.iter().filter(|e| **e < 0.05).count() as f64 / rev_errs.len() as f64;
            let rev_worst = rev_errs.iter().fold(0.0f64, |m, e| m.max(*e));
            eprintln!(
                "az away: {vx} km/h {fz} N: Omega^2 r = {:.2} g, worst arc error {:.2} % (mean over revolutions), \
                 per revolution worst {:.2} %, {:.1} % of arcs within 5 %",
                omega * omega * 0.32 / G,
                100.0 * worst,
                100.0 * rev_worst,
                100.0 * rev_ok
            );
            assert!(worst < 0.05, "{vx} km/h {fz} N: {worst}");
            assert!(rev_ok >= 0.99, "{vx} km/h {fz} N: {rev_ok}");
        }
    }
}

// SIMULATOR.md, "How we know": "patch half-angle: half the truth file's entry-to-exit angle in
// 8-16 deg; the measured one (half the B-D distance ...) in 5-14 deg, about 10 deg at 4020 N
// (the paper's +-10 deg), both growing with load"; "detected patch centre within 1 deg of the
// truth file's centre in at least 99 % of revolutions".
#[test]
fn patch_half_angles_truth_and_measured() {
    for vx in [30.0, 60.0] {
        let loads = [2680.0, 4020.0, 5360.0];
        let plan = plan_with(&[vx], &loads, constant(0.02), 25);
        let mut prev = (0.0, 0.0);
        for fz in loads {
            let run = run_one(&plan, vx, fz, 11);
            let geo = mean(&run.truth.iter().map(|t| 0.5 * wrap180(t.exit_deg - t.entry_deg)).collect::<Vec<_>>());
            let (revs, _) = revolutions(&run);
            let mut halves = Vec::new();
            let mut off = Vec::new();
            for r in &revs {
                let (b, d) = b_and_d(r);
                halves.push(0.5 * (d - b));
                off.push(0.5 * (b + d));
            }
            let meas = mean(&halves);
            let within = off.iter().filter(|o| o.abs() <= 1.0).count() as f64 / off.len() as f64;
            let worst = off.iter().fold(0.0f64, |m, o| m.max(o.abs()));
            eprintln!("{vx} km/h {fz} N: truth half-angle {geo:.2} deg, measured (B-D)/2 {meas:.2} deg, centre offset worst {worst:.2} deg");
            assert!((8.0..=16.0).contains(&geo), "{geo}");
            assert!((5.0..=14.0).contains(&meas), "{meas}");
            assert!(meas < geo, "B-D lies inside the geometric patch: {meas} vs {geo}");
            if fz == 4020.0 {
                assert!((7.0..=12.0).contains(&meas), "{meas}");
            }
            assert!(geo > prev.0 && meas > prev.1, "growing with load");
            assert!(within >= 0.99, "{within}");
            prev = (geo, meas);
        }
    }
}

fn level_means(run: &SimRun, levels: &[f64]) -> Vec<(f64, f64, f64)> {
    // per commanded level: mean (slip, z_diff, z_min) over revolutions within 0.2 % of the level
    let (revs, _) = revolutions(run);
    let rows: Vec<(f64, f64, f64)> = revs
        .iter()
        .zip(run.truth.iter().filter(|t| {
            let c = idx(&run.recording, t.t_s);
            let half = (samples_per_rev(&run.recording) / 2.0) as usize;
            c > half && c + half + 1 < run.recording.t_s.len()
        }))
        .map(|(r, t)| {
            let (lp, tp, zmin) = z_features(r);
            (t.slip, lp - tp, zmin)
        })
        .collect();
    levels
        .iter()
        .map(|l| {
            let sel: Vec<&(f64, f64, f64)> = rows.iter().filter(|r| (r.0 - l).abs() < 0.002).collect();
            assert!(sel.len() >= 5, "level {l}: {} revolutions", sel.len());
            let m = |f: fn(&(f64, f64, f64)) -> f64| sel.iter().map(|r| f(r)).sum::<f64>() / sel.len() as f64;
            (m(|r| r.0), m(|r| r.1), m(|r| r.2))
        })
        .collect()
}

// SIMULATOR.md, "Slip and force": "z_diff = z_lp - z_tp is positive when driving, negative when
// braking, about linear from -4 % to 8 % ..., larger for driving than braking at equal |kappa|";
// paper section III: "the absolute value of z_min at 30 km/h is less than that at 60 km/h",
// "z_min is linear with the slip ratio", smaller when braking.
#[test]
fn z_diff_and_z_min_follow_slip() {
    let levels = [-0.04, -0.02, 0.0, 0.02, 0.04, 0.06, 0.08];
    let prog = Programme::Steps { levels: levels.to_vec(), hold_s: None };
    let plan = plan_with(&[30.0, 60.0], &[2680.0, 4020.0, 5360.0], prog, 160);
    let runs = simulate_all(&plan, 5).unwrap();
    for run in &runs {
        let m = level_means(run, &levels);
        eprintln!(
            "{}: z_diff {:?}\n    z_min {:?}",
            run.spec.name,
            m.iter().map(|r| (r.1 * 100.0).round() / 100.0).collect::<Vec<_>>(),
            m.iter().map(|r| (r.2 * 100.0).round() / 100.0).collect::<Vec<_>>()
        );
        for w in m.windows(2) {
            assert!(w[1].1 > w[0].1, "{}: z_diff not increasing: {:?}", run.spec.name, m);
            assert!(w[1].2 < w[0].2, "{}: |z_min| not increasing: {:?}", run.spec.name, m);
        }
        assert!(m[0].1 < 0.0 && m[1].1 < 0.0 && m[3].1 > 0.0, "{}: sign {:?}", run.spec.name, m);
        assert!(m[2].1.abs() < 0.25 * m[4].1, "{}: z_diff at 0 {:?}", run.spec.name, m);
        assert!(m[4].1 > -m[0].1, "{}: driving > braking {:?}", run.spec.name, m);
        // about linear on -4..8 %: a straight line explains > 95 % of the variance
        let xs: Vec<f64> = m.iter().map(|r| r.0).collect();
        let ys: Vec<f64> = m.iter().map(|r| r.1).collect();
        let (mx, my) = (mean(&xs), mean(&ys));
        let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
        let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
        let syy: f64 = ys.iter().map(|y| (y - my).powi(2)).sum();
        let r2 = sxy * sxy / (sxx * syy);
        assert!(r2 > 0.95, "{}: R^2 {r2}", run.spec.name);
    }
    for fz in ["2680n", "4020n", "5360n"] {
        let r30 = runs.iter().find(|r| r.spec.name.ends_with(fz) && r.spec.vx_kmh == 30.0).unwrap();
        let r60 = runs.iter().find(|r| r.spec.name.ends_with(fz) && r.spec.vx_kmh == 60.0).unwrap();
        let (m30, m60) = (level_means(r30, &levels), level_means(r60, &levels));
        for (a, b) in m30.iter().zip(&m60) {
            assert!(b.2.abs() > a.2.abs(), "|z_min| 60 > 30 km/h: {a:?} {b:?}");
        }
    }
}

// SIMULATOR.md, "How we know": "Fx(kappa) peak location from the rig's channels"; "force peak
// at kappa ~0.12-0.13". Rig slip binned at 0.5 %, mean rig Fx per bin, parabola through the
// extreme bin and its neighbours.
#[test]
fn fx_peak_location_from_rig_channels() {
    let prog = Programme::Triangle { amplitude: 0.3, periods: Some(2.0), period_s: None };
    let plan = plan_with(&[60.0], &[2680.0, 4020.0, 5360.0], prog, 200);
    for run in simulate_all(&plan, 3).unwrap() {
        let s = run.recording.reference.slip.as_ref().unwrap();
        let f = run.recording.reference.fx_n.as_ref().unwrap();
        assert_eq!(s.t_s, f.t_s);
        let w = 0.005;
        let nb = 121; // bins centred at -0.30 .. 0.30
        let mut sum = vec![0.0; nb];
        let mut cnt = vec![0usize; nb];
        for (k, fx) in s.values.iter().zip(&f.values) {
            let b = ((k + 0.3) / w).round();
            if (0.0..nb as f64).contains(&b) {
                sum[b as usize] += fx;
                cnt[b as usize] += 1;
            }
        }
        let mean_at = |b: usize| sum[b] / cnt[b].max(1) as f64;
        let peak = |sign: f64| -> f64 {
            let range: Vec<usize> =
                (1..nb - 1).filter(|&b| cnt[b] > 20 && sign * (b as f64 * w - 0.3) > 0.02).collect();
            let b = *range.iter().max_by(|a, b| (sign * mean_at(**a)).total_cmp(&(sign * mean_at(**b)))).unwrap();
            let (y0, y1, y2) = (mean_at(b - 1), mean_at(b), mean_at(b + 1));
            let off = 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2);
            (b as f64 + off) * w - 0.3
        };
        let (kd, kb) = (peak(1.0), peak(-1.0));
        eprintln!("{}: Fx peak at slip {kd:.4} (driving), {kb:.4} (braking)", run.spec.name);
        assert!((0.115..=0.135).contains(&kd), "{kd}");
        assert!((-0.14..=-0.12).contains(&kb), "{kb}");
    }
}

// SIMULATOR.md: "ax has two opposite peaks at entry and exit".
#[test]
fn ax_has_opposite_peaks_at_entry_and_exit() {
    let plan = plan_with(&[60.0], &[4020.0], constant(0.0), 12);
    let run = run_one(&plan, 60.0, 4020.0, 2);
    let (revs, _) = revolutions(&run);
    for r in &revs {
        let (mut imax, mut imin) = (0, 0);
        for i in 0..r.ax.len() {
            if r.ang[i].abs() <= 35.0 {
                if r.ax[i] > r.ax[imax] || r.ang[imax].abs() > 35.0 {
                    imax = i;
                }
                if r.ax[i] < r.ax[imin] || r.ang[imin].abs() > 35.0 {
                    imin = i;
                }
            }
        }
        assert!(r.ax[imax] > 5.0 && r.ax[imin] < -5.0, "{} {}", r.ax[imax], r.ax[imin]);
        assert!(r.ang[imax] * r.ang[imin] < 0.0, "on opposite sides: {} {}", r.ang[imax], r.ang[imin]);
    }
}

/// Patch passages counted from az alone: runs of filtered az below half its median, whose
/// +-35 deg (from the encoder's samples per revolution) lie inside the recording.
fn complete_patches_from_signal(rec: &Recording) -> usize {
    let azf = lowpass(&rec.az_g);
    let spr = samples_per_rev(rec);
    // threshold: half the local mean over one revolution (the level follows Omega^2)
    let w = spr as usize / 2;
    let mut prefix = vec![0.0; azf.len() + 1];
    for (i, v) in azf.iter().enumerate() {
        prefix[i + 1] = prefix[i] + v;
    }
    let thr = |i: usize| {
        let (lo, hi) = (i.saturating_sub(w), (i + w).min(azf.len()));
        0.5 * (prefix[hi] - prefix[lo]) / (hi - lo) as f64
    };
    let margin = (35.0 / 360.0 * spr) as usize;
    let mut count = 0;
    let mut i = 0;
    while i < azf.len() {
        if azf[i] < thr(i) {
            let start = i;
            while i < azf.len() && azf[i] < thr(i) {
                i += 1;
            }
            let mid = (start + i) / 2;
            if start > 0 && i < azf.len() && mid >= margin && mid + margin < azf.len() {
                count += 1;
            }
        }
        i += 1;
    }
    count
}

// SIMULATOR.md, "The default campaign": "sized so that the revolution counts that preprocess
// gives ... match the paper's (1082, 666, 470)". Counted both from the truth rows and from the
// signal (patches whose +-35 deg window is inside the recording).
#[test]
fn paper_plan_revolution_counts() {
    let plan = Plan::paper_ideal();
    let t0 = std::time::Instant::now();
    let runs = simulate_all(&plan, 2024).unwrap();
    let secs = t0.elapsed().as_secs_f64();
    let samples: usize = runs.iter().map(|r| r.recording.t_s.len()).sum();
    eprintln!("paper plan: {samples} DAQ samples in {secs:.2} s (all threads, test profile)");
    let mut totals = [0usize; 3];
    for r in &runs {
        let from_signal = complete_patches_from_signal(&r.recording);
        assert_eq!(from_signal, r.truth.len(), "{}", r.spec.name);
        match r.spec.length {
            RunLength::Revolutions(n) => assert_eq!(r.truth.len(), n),
            RunLength::Duration(_) => unreachable!(),
        }
        totals[usize::from(r.spec.dataset - 1)] += r.truth.len();
        // truth rows are revolutions 0..n in order, centres 1 revolution apart
        for (k, t) in r.truth.iter().enumerate() {
            assert_eq!(t.revolution, k);
        }
    }
    assert_eq!(totals, [1082, 666, 470]);
    // SIMULATOR.md: "detected patch centre within 1 deg of the truth file's centre in at least
    // 99 % of revolutions, in every run of all three data sets"; measured half-angle 5-14 deg.
    for r in &runs {
        let (revs, _) = revolutions(r);
        let bd: Vec<(f64, f64)> = revs.iter().map(b_and_d).collect();
        let within = bd.iter().filter(|(b, d)| (0.5 * (b + d)).abs() <= 1.0).count() as f64 / bd.len() as f64;
        let worst = bd.iter().fold(0.0f64, |m, (b, d)| m.max((0.5 * (b + d)).abs()));
        let (hmin, hmax) =
            bd.iter().fold((f64::MAX, f64::MIN), |(lo, hi), (b, d)| (lo.min(0.5 * (d - b)), hi.max(0.5 * (d - b))));
        eprintln!(
            "{}: centre within 1 deg {:.1} % (worst {worst:.2} deg), (B-D)/2 {hmin:.2}..{hmax:.2} deg",
            r.spec.name,
            100.0 * within
        );
        assert!(within >= 0.99, "{}: {within}", r.spec.name);
        assert!(hmin >= 5.0 && hmax <= 14.0, "{}: {hmin} {hmax}", r.spec.name);
    }
    assert!((3_500_000..5_000_000).contains(&samples), "{samples}");
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn same_bits(a: &SimRun, b: &SimRun) -> bool {
    let (ra, rb) = (&a.recording, &b.recording);
    let series = |r: &Recording| {
        let x = &r.reference;
        [&x.slip, &x.fx_n, &x.fz_n, &x.vx_kmh].map(|s| {
            let s = s.as_ref().unwrap();
            (bits(&s.t_s), bits(&s.values))
        })
    };
    bits(&ra.t_s) == bits(&rb.t_s)
        && ra.ax_g.as_deref().map(bits) == rb.ax_g.as_deref().map(bits)
        && ra.ay_g.as_deref().map(bits) == rb.ay_g.as_deref().map(bits)
        && bits(&ra.az_g) == bits(&rb.az_g)
        && bits(ra.angle_deg.as_ref().unwrap()) == bits(rb.angle_deg.as_ref().unwrap())
        && series(ra) == series(rb)
        && a.truth == b.truth
}

// SIMULATOR.md, "Determinism": "one seed gives the same recording bit for bit"; runs are
// independent of the order they are simulated in.
#[test]
fn same_seed_same_bits_other_seed_differs() {
    let plan = Plan::paper_ideal();
    let runs = plan.runs();
    let a = simulate_run(&plan, &runs[13], 13, 99).unwrap();
    let b = simulate_run(&plan, &runs[13], 13, 99).unwrap();
    assert!(same_bits(&a, &b));
    let c = simulate_run(&plan, &runs[13], 13, 100).unwrap();
    assert!(!same_bits(&a, &c));
    assert_ne!(bits(&a.recording.az_g[..1000]), bits(&c.recording.az_g[..1000]));
    // another index is another run, even with the same spec
    let d = simulate_run(&plan, &runs[13], 14, 99).unwrap();
    assert!(!same_bits(&a, &d));
}

// The recording's clocks: t_s[i] = i / daq_hz; rig times k / rig_hz, each equal to a DAQ time;
// encoder quantised to 0.1 deg and wrapped to [0, 360); truth angles in the same frame.
#[test]
fn clocks_encoder_and_truth_frame() {
    let plan = plan_with(&[60.0], &[4020.0], constant(-0.02), 10);
    let run = run_one(&plan, 60.0, 4020.0, 4);
    let rec = &run.recording;
    for (i, t) in rec.t_s.iter().enumerate() {
        assert_eq!(*t, i as f64 / 10_000.0);
    }
    let s = rec.reference.slip.as_ref().unwrap();
    for (k, t) in s.t_s.iter().enumerate() {
        assert_eq!(*t, k as f64 / 1000.0);
        assert_eq!(rec.t_s[k * 10], *t);
    }
    let ang = rec.angle_deg.as_ref().unwrap();
    for a in ang {
        assert!((0.0..360.0).contains(a));
        assert!(((a * 10.0).round() - a * 10.0).abs() < 1e-9, "quantised to 0.1 deg: {a}");
    }
    for tr in &run.truth {
        // the encoder at the centre time reads the truth centre (to quantisation + one sample)
        let i = idx(rec, tr.t_s);
        let d = wrap180(ang[i] - tr.centre_deg);
        assert!(d.abs() < 0.1 + 360.0 / 1200.0, "{d}");
        assert!((0.0..360.0).contains(&tr.entry_deg) && (0.0..360.0).contains(&tr.exit_deg));
        assert!((tr.slip + 0.02).abs() < 1e-9);
        assert!(tr.fx_n < -1000.0);
    }
}

// SIMULATOR.md, "Imperfections": "optionally dropouts and clipping for fault tests".
#[test]
fn dropouts_and_clipping() {
    let mut plan = plan_with(&[60.0], &[4020.0], constant(0.0), 20);
    plan.faults.dropouts = 3;
    plan.faults.dropout_s = 0.01;
    plan.faults.clip_g = Some(120.0);
    plan.validate().unwrap();
    let run = run_one(&plan, 60.0, 4020.0, 8);
    let rec = &run.recording;
    let gaps = rec.t_s.windows(2).filter(|w| w[1] - w[0] > 1.5e-4).count();
    assert!((1..=3).contains(&gaps), "{gaps}");
    let removed = ((rec.t_s.last().unwrap() * 1e4).round() as usize + 1) - rec.t_s.len();
    assert!((100..=300).contains(&removed), "{removed}");
    for c in [rec.ax_g.as_ref().unwrap(), rec.ay_g.as_ref().unwrap(), &rec.az_g] {
        assert!(c.iter().all(|v| v.abs() <= 120.0));
    }
    assert!(rec.az_g.contains(&120.0), "the leading/trailing peaks saturate");
    assert_eq!(run.truth.len(), 20);
}

// A duration run: cut back so that no patch centre lies within 90 deg of the end.
#[test]
fn duration_runs_end_clear_of_the_patch() {
    let mut plan = plan_with(&[60.0], &[4020.0], constant(0.0), 10);
    let d = &mut plan.dataset[0];
    d.revolutions_per_run = None;
    d.duration_s = Some(2.0);
    plan.validate().unwrap();
    let spec: RunSpec = plan.runs().remove(0);
    let run = simulate_run(&plan, &spec, 0, 1).unwrap();
    let t_end = *run.recording.t_s.last().unwrap();
    assert!(t_end <= 2.0 && t_end > 2.0 - 0.13, "{t_end}");
    assert_eq!(run.truth.len(), complete_patches_from_signal(&run.recording));
    let last: &TruthRow = run.truth.last().unwrap();
    let rev_s = 0.1237;
    assert!(t_end - last.t_s >= 0.24 * rev_s, "{} {}", t_end, last.t_s);
}

// ARCHITECTURE/brief: "the whole paper plan (~4 M DAQ samples) should simulate in well under 5 s in
// a release build on one core". Timing on a shared machine is not asserted; run with
// `cargo test -p slipsense --test sim_physics -- --ignored --nocapture` to see it.
#[test]
#[ignore]
fn paper_plan_speed_single_thread() {
    let plan = Plan::paper_ideal();
    let t0 = std::time::Instant::now();
    let mut n = 0;
    for (i, spec) in plan.runs().iter().enumerate() {
        n += simulate_run(&plan, spec, i, 1).unwrap().recording.t_s.len();
    }
    let secs = t0.elapsed().as_secs_f64();
    eprintln!("paper plan, one thread: {n} samples in {secs:.2} s ({:.0} ns/sample)", 1e9 * secs / n as f64);
}
