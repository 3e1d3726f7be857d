//! `revolution::preprocess` on synthetic recordings with a known patch centre (METHOD.md §3).
//!
//! The generator below is deliberately simple and independent of the simulator: the wheel turns
//! at `Omega(t) = Omega0 (1 + m sin(2 pi f t))`; the sensor's angle from the patch centre is
//! `theta = psi(t) mod 360` (centred), and
//! `az = A s(theta) + peaks + cos(theta) + noise`, with `A = Omega^2 r / g` the away-from-patch
//! level, `s` = 0 over the flat patch `|theta| < alpha - tau/2`, 1 beyond `alpha + tau/2`, and a
//! raised-cosine transition in between; leading/trailing Gaussian peaks at `-(alpha + tau)` and
//! `+(alpha + tau)`; gravity `+1 g` at the patch. The true centres are the times where
//! `psi(t) = 360 k`. The encoder (optional) reads `floor((zero + psi)/step)*step`, wrapped or not,
//! with an arbitrary zero.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use slipsense::config::ConfigError;
use slipsense::recording::{Recording, Reference, Series};
use slipsense::revolution::{preprocess, PreprocessConfig, PreprocessError, RunMeta};
use slipsense::samples::window_angles;

const R_LINER: f64 = 0.32;
const R_ROLL: f64 = 0.31;

#[derive(Clone, Debug)]
struct Synth {
    fs: f64,
    v_kmh: f64,
    duration_s: f64,
    /// Patch half-angle alpha, deg.
    half_deg: f64,
    /// Transition width tau, deg.
    trans_deg: f64,
    /// Leading / trailing peak heights as fractions of A.
    peak_l: f64,
    peak_t: f64,
    peak_width_deg: f64,
    noise_g: f64,
    seed: u64,
    /// Encoder: (counts per revolution, zero deg, wrapped, decreasing).
    encoder: Option<(u32, f64, bool, bool)>,
    /// Wheel angle from a patch centre at t = 0, deg.
    phase0_deg: f64,
    speed_mod: f64,
    speed_mod_hz: f64,
    /// Replace the raised-cosine patch by the smooth `s = 1 - exp(-(theta/alpha)^2)`.
    smooth: bool,
}

impl Synth {
    fn new(fs: f64, v_kmh: f64) -> Synth {
        Synth {
            fs,
            v_kmh,
            duration_s: 2.0,
            half_deg: 10.0,
            trans_deg: 6.0,
            peak_l: 0.12,
            peak_t: 0.12,
            peak_width_deg: 4.0,
            noise_g: 1.5,
            seed: 7,
            encoder: Some((3600, 123.4, true, false)),
            phase0_deg: 37.0,
            speed_mod: 0.02,
            speed_mod_hz: 0.7,
            smooth: false,
        }
    }
    /// Omega0, deg/s.
    fn omega0_deg(&self) -> f64 {
        self.v_kmh / 3.6 / R_ROLL * 180.0 / std::f64::consts::PI
    }
    /// Wheel angle, deg, at time t.
    fn psi(&self, t: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * self.speed_mod_hz;
        self.phase0_deg + self.omega0_deg() * (t - self.speed_mod / w * ((w * t).cos() - 1.0))
    }
    fn omega_deg(&self, t: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * self.speed_mod_hz;
        self.omega0_deg() * (1.0 + self.speed_mod * (w * t).sin())
    }
    /// Away-from-patch level, g, at time t.
    fn level(&self, t: f64) -> f64 {
        let om = self.omega_deg(t).to_radians();
        om * om * R_LINER / slipsense::G
    }
    /// Noise-free az at angle theta (deg from the centre) and level A.
    fn az_clean(&self, theta: f64, a: f64) -> f64 {
        let th = (theta + 180.0).rem_euclid(360.0) - 180.0;
        let (al, tau) = (self.half_deg, self.trans_deg);
        let x = th.abs();
        let s = if self.smooth {
            1.0 - (-(x / al).powi(2)).exp()
        } else if x <= al - tau / 2.0 {
            0.0
        } else if x >= al + tau / 2.0 {
            1.0
        } else {
            0.5 * (1.0 - (std::f64::consts::PI * (x - (al - tau / 2.0)) / tau).cos())
        };
        let pk = |c: f64, h: f64| h * a * (-((th - c) / self.peak_width_deg).powi(2)).exp();
        a * s + pk(-(al + tau), self.peak_l) + pk(al + tau, self.peak_t) + th.to_radians().cos()
    }
    /// True centre times: psi(t) = 360 k, for the k inside the recording.
    fn centres(&self) -> Vec<(i64, f64)> {
        let k0 = (self.psi(0.0) / 360.0).ceil() as i64;
        let k1 = (self.psi(self.duration_s) / 360.0).floor() as i64;
        (k0..=k1)
            .map(|k| {
                let target = 360.0 * k as f64;
                let mut t = (target - self.phase0_deg) / self.omega0_deg();
                for _ in 0..50 {
                    t -= (self.psi(t) - target) / self.omega_deg(t);
                }
                (k, t)
            })
            .collect()
    }
    fn recording(&self) -> Recording {
        let n = (self.duration_s * self.fs).round() as usize;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
        let noise = Normal::new(0.0, self.noise_g.max(1e-300)).unwrap();
        let mut nz = |sd: f64| {
            if sd > 0.0 {
                noise.sample(&mut rng)
            } else {
                0.0
            }
        };
        let mut rec =
            Recording { name: "synth".into(), ax_g: Some(Vec::new()), ay_g: Some(Vec::new()), ..Default::default() };
        let mut angle = Vec::with_capacity(n);
        for i in 0..n {
            let t = i as f64 / self.fs;
            let psi = self.psi(t);
            let a = self.level(t);
            rec.t_s.push(t);
            rec.az_g.push(self.az_clean(psi, a) + nz(self.noise_g));
            // ax: antisymmetric pair of peaks; ay: small noise only.
            let th = (psi + 180.0).rem_euclid(360.0) - 180.0;
            rec.ax_g.get_or_insert_default().push(0.2 * a * (-(th / 8.0).powi(2)).exp() * th / 8.0 + nz(self.noise_g));
            rec.ay_g.get_or_insert_default().push(nz(self.noise_g));
            if let Some((counts, zero, wrapped, decreasing)) = self.encoder {
                let step = 360.0 / counts as f64;
                let raw = if decreasing { zero - psi } else { zero + psi };
                let q = (raw / step).floor() * step;
                angle.push(if wrapped { q.rem_euclid(360.0) } else { q });
            }
        }
        if self.encoder.is_some() {
            rec.angle_deg = Some(angle);
        }
        // Rig channels at 1 kHz: slip = 0.01 * t, vx = v_kmh.
        let m = (self.duration_s * 1000.0) as usize + 1;
        let ts: Vec<f64> = (0..m).map(|i| i as f64 / 1000.0).collect();
        rec.reference = Reference {
            slip: Some(Series { t_s: ts.clone(), values: ts.iter().map(|t| 0.01 * t).collect() }),
            fx_n: None,
            fz_n: Some(Series { t_s: ts.clone(), values: vec![4020.0; m] }),
            vx_kmh: Some(Series { t_s: ts, values: vec![self.v_kmh; m] }),
        };
        rec
    }
}

fn meta() -> RunMeta {
    RunMeta { run: "synth".into(), dataset: Some(1), vx_kmh: None, fz_n: None, mu: None }
}

/// For each detected patch: the nearest true centre's index and the angular error, deg
/// (time error times the true rate).
fn centre_errors(s: &Synth, patch_t: &[f64]) -> Vec<(i64, f64)> {
    let truth = s.centres();
    patch_t
        .iter()
        .map(|&tc| {
            let (k, tk) = truth.iter().copied().min_by(|a, b| (a.1 - tc).abs().total_cmp(&(b.1 - tc).abs())).unwrap();
            (k, (tc - tk) * s.omega_deg(tk))
        })
        .collect()
}

fn stats(e: &[f64]) -> (f64, f64) {
    let max = e.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let rms = (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
    (max, rms)
}

#[test]
fn centre_within_0_2_deg_with_and_without_encoder_at_two_rates_and_speeds() {
    let cfg = PreprocessConfig::default();
    let mut all = Vec::new();
    for fs in [10_000.0, 25_000.0] {
        for v in [30.0, 60.0] {
            for with_encoder in [true, false] {
                let mut s = Synth::new(fs, v);
                s.duration_s = if v < 45.0 { 4.0 } else { 2.0 };
                s.seed = (fs as u64) ^ (v as u64) ^ with_encoder as u64;
                if !with_encoder {
                    s.encoder = None;
                }
                let rec = s.recording();
                let ex = preprocess(&rec, &meta(), &cfg).unwrap();
                let truth = s.centres();
                // METHOD.md §3.6: a revolution is `edge` only when its ±35 deg window (or its v_z
                // extremes, inside the window) leaves the recording. Every revolution whose window
                // lies inside with 5 deg to spare is a sample; none whose window leaves is.
                let inside = |margin_deg: f64| {
                    truth
                        .iter()
                        .filter(|(_, t)| {
                            let half = (cfg.window_half_deg + margin_deg) / s.omega_deg(*t);
                            *t - half > 0.0 && *t + half < s.duration_s - 1.0 / fs
                        })
                        .count()
                };
                let (must, may) = (inside(5.0), inside(0.0));
                assert_eq!(ex.skipped.total(), 0, "{fs} Hz {v} km/h enc {with_encoder}: skipped {}", ex.skipped);
                assert!(
                    ex.samples.len() >= must && ex.samples.len() <= may,
                    "{fs} Hz {v} km/h enc {with_encoder}: {} samples, {must}..={may} windows inside",
                    ex.samples.len()
                );
                assert_eq!(ex.samples.len() + ex.edge, truth.len(), "every passage is a sample or an edge");
                let ts: Vec<f64> = ex.patches.iter().map(|p| p.t_s).collect();
                let errs = centre_errors(&s, &ts);
                let e: Vec<f64> = errs.iter().map(|x| x.1).collect();
                let (max, rms) = stats(&e);
                eprintln!(
                    "centre error fs {fs} Hz, {v} km/h, encoder {with_encoder}: n {} max {max:.4} deg rms {rms:.4} deg",
                    e.len()
                );
                assert!(max < 0.2, "max centre error {max} deg");
                // Revolution indices step by one per true revolution.
                for (w, p) in errs.windows(2).zip(ex.samples.windows(2)) {
                    assert_eq!((w[1].0 - w[0].0) as usize, p[1].revolution - p[0].revolution);
                }
                // The encoder-frame centre is the encoder reading of the true centre (its zero),
                // within the error above plus one encoder count of quantisation.
                if with_encoder {
                    for p in &ex.patches {
                        let d = (p.centre_deg - 123.4 + 180.0).rem_euclid(360.0) - 180.0;
                        assert!(d.abs() < 0.2 + 0.1, "encoder-frame centre {} vs 123.4", p.centre_deg);
                        assert!((0.0..360.0).contains(&p.centre_deg), "wrapped input, wrapped output");
                    }
                }
                // omega vs the true rate at the centre. With an encoder it is the parabola's slope at
                // the centre; without one the mean rate over the two neighbouring revolutions,
                // which differs from the instantaneous rate of the 2 %, 0.7 Hz modulation by up to
                // m (w T)^2 / 6 = 0.35 % at 30 km/h (T = 0.23 s per revolution).
                for smp in &ex.samples {
                    let true_w = s.omega_deg(smp.t_s).to_radians();
                    if with_encoder {
                        assert!(
                            (smp.omega_rad_s - true_w).abs() / true_w < 1e-3,
                            "omega {} vs {true_w}",
                            smp.omega_rad_s
                        );
                    } else {
                        // A mean over at most one revolution either side: inside the range of the
                        // true rate over that time.
                        let rev = 360.0 / s.omega_deg(smp.t_s);
                        let (lo, hi) = (0..=100)
                            .map(|i| smp.t_s - rev + 2.0 * rev * i as f64 / 100.0)
                            .fold((f64::MAX, f64::MIN), |(l, h), t| {
                                (l.min(s.omega_deg(t).to_radians()), h.max(s.omega_deg(t).to_radians()))
                            });
                        assert!(smp.omega_rad_s > lo * (1.0 - 1e-4) && smp.omega_rad_s < hi * (1.0 + 1e-4));
                    }
                }
                all.extend(e);
            }
        }
    }
    let (max, rms) = stats(&all);
    eprintln!("centre error over all runs: n {} max {max:.4} deg rms {rms:.4} deg", all.len());
}

#[test]
fn window_values_equal_the_analytic_signal_noise_free() {
    // A smooth pulse: s = 1 - exp(-(theta/9 deg)^2), Gaussian peaks 10 deg wide, gravity, no noise,
    // constant speed. Its spectrum lies mostly below 400 Hz at 60 km/h: the zero-phase filter
    // changes it by at most 0.0175 g (scipy 1.17 sosfiltfilt on the same samples, both rates).
    // Linear interpolation between samples adds at most h^2/8 * max|f''| (h = 0.31 deg per sample
    // at 10 kHz, 0.12 at 25 kHz; max|f''| = 2A/alpha^2 = 2.3 g/deg^2 for A = 94 g), i.e. 0.028 g
    // and 0.0045 g, and the centre error (< 0.001 deg, printed) times the steepest slope
    // (~6 g/deg) < 0.006 g. Budgets: 0.05 g and 0.025 g.
    // A one-sample shift of the window would cost about 2 g.
    for (fs, tol) in [(10_000.0, 0.05), (25_000.0, 0.025)] {
        for with_encoder in [true, false] {
            let mut s = Synth::new(fs, 60.0);
            s.smooth = true;
            s.half_deg = 9.0;
            s.peak_width_deg = 10.0;
            s.noise_g = 0.0;
            s.speed_mod = 0.0;
            s.duration_s = 3.0;
            if !with_encoder {
                s.encoder = None;
            }
            let rec = s.recording();
            let ex = preprocess(&rec, &meta(), &PreprocessConfig::default()).unwrap();
            assert!(ex.samples.len() >= 20, "{} samples, skipped {}", ex.samples.len(), ex.skipped);
            let a = s.level(0.0);
            let mut worst: f64 = 0.0;
            for smp in &ex.samples {
                for (j, phi) in window_angles(PreprocessConfig::default().window_half_deg).iter().enumerate() {
                    let want = s.az_clean(*phi, a);
                    worst = worst.max((smp.az[j] - want).abs());
                }
            }
            let ts: Vec<f64> = ex.patches.iter().map(|p| p.t_s).collect();
            let e: Vec<f64> = centre_errors(&s, &ts).iter().map(|x| x.1).collect();
            let (cmax, _) = stats(&e);
            eprintln!(
                "window vs analytic, {fs} Hz, encoder {with_encoder}: max |diff| {worst:.4} g (A = {a:.1} g), \
                 noise-free centre error max {cmax:.5} deg"
            );
            assert!(worst < tol, "max |diff| {worst} g");
        }
    }
}

#[test]
fn labels_meta_and_features() {
    let mut s = Synth::new(10_000.0, 60.0);
    s.peak_l = 0.15;
    s.peak_t = 0.05;
    let rec = s.recording();
    let ex = preprocess(&rec, &meta(), &PreprocessConfig::default()).unwrap();
    assert!(!ex.samples.is_empty());
    for (smp, p) in ex.samples.iter().zip(&ex.patches) {
        // slip = 0.01 t on the rig's 1 kHz clock (linear, so interpolation is exact).
        assert!((smp.slip.unwrap() - 0.01 * smp.t_s).abs() < 1e-12);
        assert_eq!(smp.fx_n, None);
        assert_eq!(smp.vx_kmh, 60.0, "median of the rig channel");
        assert_eq!(smp.fz_n, 4020.0);
        assert_eq!(smp.dataset, Some(1));
        assert_eq!(smp.run, "synth");
        assert_eq!(smp.revolution, p.revolution);
        assert_eq!(smp.t_s, p.t_s);
        let f = p.features;
        // The leading peak is three times the trailing one.
        assert!(f.z_diff > 0.05 * s.level(smp.t_s), "z_diff {}", f.z_diff);
        assert_eq!(f.z_diff, f.z_lp - f.z_tp);
        // z_min: the flat patch at 0 g plus gravity (+1 g), with the filter's undershoot after the
        // sharp (6 deg) entry and noise: a few g around 0, far below the 86 g level.
        assert!(f.z_min.abs() < 0.06 * s.level(smp.t_s), "z_min {}", f.z_min);
        // B and D sit where az crosses its mean, inside the transitions alpha -+ tau/2.
        assert!(
            f.patch_deg > 2.0 * (s.half_deg - s.trans_deg / 2.0)
                && f.patch_deg < 2.0 * (s.half_deg + s.trans_deg / 2.0)
        );
        assert!((p.d_deg - p.b_deg - f.patch_deg).abs() < 1e-9);
        assert!(p.b_deg < p.centre_deg && p.centre_deg < p.d_deg);
    }
    // Nominal values from the manifest win over the rig's channels.
    let m = RunMeta { vx_kmh: Some(59.0), fz_n: Some(4000.0), ..meta() };
    let ex = preprocess(&rec, &m, &PreprocessConfig::default()).unwrap();
    assert!(ex.samples.iter().all(|s| s.vx_kmh == 59.0 && s.fz_n == 4000.0));
}

#[test]
fn a_decreasing_unwrapped_encoder_gives_the_same_windows() {
    let s = Synth::new(10_000.0, 60.0);
    let base = preprocess(&s.recording(), &meta(), &PreprocessConfig::default()).unwrap();
    let mut r = s.clone();
    r.encoder = Some((3600, 500.0, false, true));
    let other = preprocess(&r.recording(), &meta(), &PreprocessConfig::default()).unwrap();
    assert_eq!(base.samples.len(), other.samples.len());
    for (a, b) in base.samples.iter().zip(&other.samples) {
        // The span (+-180 deg of encoder angle) may differ by a sample with the quantisation
        // phase, which moves the de-meaning mean by ~0.005 g and t_c by ~1e-7 s.
        assert!((a.t_s - b.t_s).abs() < 1e-6, "{} vs {}", a.t_s, b.t_s);
        for j in 0..20 {
            // Same signal, different quantisation phase of the encoder: the LS angle lines differ
            // by far less than a count, so the window values agree to well under 0.05 g.
            assert!((a.az[j] - b.az[j]).abs() < 0.05, "{} vs {}", a.az[j], b.az[j]);
        }
    }
    // Unwrapped, decreasing input: the centre is reported unwrapped in the encoder's frame.
    let ts: Vec<f64> = other.patches.iter().map(|p| p.t_s).collect();
    let truth = s.centres();
    for (p, (k, _)) in other.patches.iter().zip(centre_errors(&s, &ts)) {
        let tk = truth.iter().find(|c| c.0 == k).unwrap().1;
        let want = 500.0 - s.psi(tk);
        assert!((p.centre_deg - want).abs() < 0.3, "{} vs {want}", p.centre_deg);
        assert!(p.b_deg > p.centre_deg && p.d_deg < p.centre_deg, "decreasing encoder");
    }
}

/// Each true revolution's span (centre +- 180 deg), as times.
fn spans(s: &Synth) -> Vec<(i64, f64, f64, f64)> {
    s.centres()
        .into_iter()
        .map(|(k, t)| {
            let half = 180.0 / s.omega_deg(t);
            (k, t, t - half, t + half)
        })
        .collect()
}

#[test]
fn a_gap_loses_only_the_revolutions_that_touch_it() {
    let mut s = Synth::new(10_000.0, 60.0);
    s.duration_s = 3.0;
    for with_encoder in [true, false] {
        if !with_encoder {
            s.encoder = None;
        }
        let mut rec = s.recording();
        let (g0, g1) = (1.23, 1.61); // a 0.38 s dropout (about 3 revolutions)
        let keep: Vec<bool> = rec.t_s.iter().map(|&t| !(t > g0 && t < g1)).collect();
        let filt = |v: &Vec<f64>| v.iter().zip(&keep).filter(|(_, k)| **k).map(|(x, _)| *x).collect::<Vec<f64>>();
        rec.t_s = filt(&rec.t_s);
        rec.ax_g = rec.ax_g.as_ref().map(filt);
        rec.ay_g = rec.ay_g.as_ref().map(filt);
        rec.az_g = filt(&rec.az_g);
        rec.angle_deg = rec.angle_deg.as_ref().map(filt);
        let ex = preprocess(&rec, &meta(), &PreprocessConfig::default()).unwrap();
        let full = preprocess(&s.recording(), &meta(), &PreprocessConfig::default()).unwrap();
        let tend = rec.t_s.last().copied().unwrap();
        let sp = spans(&s);
        let touching: Vec<i64> = sp.iter().filter(|r| r.2 < g1 && r.3 > g0).map(|r| r.0).collect();
        // Revolutions wholly inside the gap were never recorded: the gap's count and length
        // report them (issue 10: a gap may last any time), not the skip count.
        let cut: Vec<i64> = sp.iter().filter(|r| r.2 < g1 && r.3 > g0 && (r.2 < g0 || r.3 > g1)).map(|r| r.0).collect();
        let inside: Vec<i64> =
            sp.iter().filter(|r| r.2 > 0.0 && r.3 < tend && !(r.2 < g1 && r.3 > g0)).map(|r| r.0).collect();
        assert!(touching.len() > cut.len(), "the 3-revolution gap holds a whole revolution");
        assert_eq!(ex.skipped.gap, cut.len(), "encoder {with_encoder}: skipped {}", ex.skipped);
        assert_eq!(ex.skipped.total(), ex.skipped.gap);
        assert_eq!(ex.gaps.count, 1);
        let (before, after) = (rec.t_s.iter().rfind(|&&t| t <= g0), rec.t_s.iter().find(|&&t| t >= g1));
        let step = after.unwrap() - before.unwrap();
        assert_eq!(ex.gaps.seconds, step, "the gap's length is its time step");
        assert_eq!(ex.samples.len(), inside.len(), "encoder {with_encoder}");
        // The surviving revolutions are the same as without the gap, with the same indices.
        let ts: Vec<f64> = ex.patches.iter().map(|p| p.t_s).collect();
        let errs = centre_errors(&s, &ts);
        let ks: Vec<i64> = errs.iter().map(|e| e.0).collect();
        assert_eq!(ks, inside);
        // Far from the gap the windows are those of the gap-free recording: the filter's start-up
        // transient at the segment boundary has decayed below 1e-12 g by the window (>= 490
        // samples away). Without an encoder, the revolution next to the gap takes its period and
        // angle rate from one side only (its other neighbour is lost), which with the 2 % speed
        // modulation moves its window by a fraction of a degree, and the next one uses that
        // neighbour's centre for its own rate: revolutions within two of the gap are only
        // compared loosely there.
        let mut worst: f64 = 0.0;
        let revs: Vec<usize> = ex.samples.iter().map(|s| s.revolution).collect();
        for smp in &ex.samples {
            let twin = full.samples.iter().find(|f| (f.t_s - smp.t_s).abs() < 1e-4).unwrap();
            assert_eq!(twin.revolution, smp.revolution, "revolution index continues across the gap");
            let r = smp.revolution;
            let near_gap = [r + 1, r + 2, r.wrapping_sub(1), r.wrapping_sub(2)].iter().any(|x| !revs.contains(x));
            let tol = if with_encoder || !near_gap { 1e-9 } else { 1.0 };
            for j in 0..20 {
                let d = (twin.az[j] - smp.az[j]).abs();
                assert!(d < tol, "revolution {}: window moved by {d} g", smp.revolution);
                if tol < 1.0 {
                    worst = worst.max(d);
                }
            }
        }
        eprintln!("gap, encoder {with_encoder}: max window change vs the gap-free recording {worst:e} g");
    }
}

#[test]
fn nan_samples_skip_the_revolutions_that_touch_them() {
    let s = Synth::new(10_000.0, 60.0);
    let mut rec = s.recording();
    let i = (0.9 * s.fs) as usize;
    rec.ay_g.as_mut().unwrap()[i] = f64::NAN;
    let ex = preprocess(&rec, &meta(), &PreprocessConfig::default()).unwrap();
    let t = rec.t_s[i];
    let touching = spans(&s).iter().filter(|r| r.2 < t && r.3 > t).count();
    assert_eq!(ex.skipped.nan, touching);
    assert_eq!(ex.skipped.total(), ex.skipped.nan, "{}", ex.skipped);
}

#[test]
fn edge_revolutions_are_counted_apart() {
    // METHOD.md §3.6: edge = "whose ±35 deg window or v_z extremes fall outside the recording".
    // Start 30 deg before a centre and end 30 deg after one: both windows leave the recording, so
    // one edge revolution at each end. (This test used to start 60 deg before and end 40 deg
    // after a centre and expect 2 edges: it asserted the old rule "a full ±180 deg span must lie
    // inside", which counted revolutions with a complete window as edge.)
    for with_encoder in [true, false] {
        let mut s = Synth::new(10_000.0, 60.0);
        s.phase0_deg = -30.0;
        s.speed_mod = 0.0;
        let rev_s = 360.0 / s.omega0_deg();
        s.duration_s = 10.0 * rev_s + (30.0 + 30.0) / s.omega0_deg();
        if !with_encoder {
            s.encoder = None;
        }
        let ex = preprocess(&s.recording(), &meta(), &PreprocessConfig::default()).unwrap();
        assert_eq!(s.centres().len(), 11);
        assert_eq!(ex.edge, 2, "encoder {with_encoder}");
        assert_eq!(ex.samples.len(), 9);
        assert_eq!(ex.skipped.total(), 0);
        assert_eq!(ex.samples.first().unwrap().revolution, 1, "the edge revolution keeps index 0");
    }
}

#[test]
fn end_revolutions_with_their_window_inside_are_samples() {
    // Start 60 deg before a centre (its ±180 deg span starts 120 deg before the recording) and
    // end 40 deg after one: both windows (±35 deg) and both patches lie inside, so all 11
    // revolutions are samples, found as well as the middle ones (the one-revolution span for
    // de-meaning az and the angle fit is shifted to lie inside the recording).
    for with_encoder in [true, false] {
        let mut s = Synth::new(10_000.0, 60.0);
        s.phase0_deg = -60.0;
        s.speed_mod = 0.0;
        let rev_s = 360.0 / s.omega0_deg();
        s.duration_s = 10.0 * rev_s + (60.0 + 40.0) / s.omega0_deg();
        if !with_encoder {
            s.encoder = None;
        }
        let ex = preprocess(&s.recording(), &meta(), &PreprocessConfig::default()).unwrap();
        assert_eq!(s.centres().len(), 11);
        assert_eq!(ex.edge, 0, "encoder {with_encoder}");
        assert_eq!(ex.skipped.total(), 0);
        assert_eq!(ex.samples.len(), 11);
        assert_eq!(ex.samples.first().unwrap().revolution, 0);
        let ts: Vec<f64> = ex.patches.iter().map(|p| p.t_s).collect();
        let errs: Vec<f64> = centre_errors(&s, &ts).iter().map(|e| e.1).collect();
        let (max_mid, _) = stats(&errs[1..10]);
        let (first, last) = (errs[0].abs(), errs[10].abs());
        eprintln!("encoder {with_encoder}: centre error first {first:.4} last {last:.4} middle max {max_mid:.4} deg");
        // The same bound as the middle revolutions' (centre test above: 0.2 deg).
        assert!(first < 0.2 && last < 0.2, "first {first} last {last} deg");
    }
}

#[test]
fn a_saturated_stretch_is_skipped_as_saturation() {
    let s = Synth::new(10_000.0, 60.0);
    let mut rec = s.recording();
    // The sensor sticks at its full scale (above every other sample) for 5 ms.
    let full = rec.az_g.iter().fold(f64::MIN, |m, v| m.max(*v)) + 50.0;
    let (i0, i1) = ((1.0 * s.fs) as usize, (1.005 * s.fs) as usize);
    for v in &mut rec.az_g[i0..i1] {
        *v = full;
    }
    let ex = preprocess(&rec, &meta(), &PreprocessConfig::default()).unwrap();
    let (t0, t1) = (rec.t_s[i0], rec.t_s[i1 - 1]);
    let touching = spans(&s).iter().filter(|r| r.2 <= t1 && r.3 >= t0).count();
    assert!(touching >= 1);
    assert_eq!(ex.skipped.saturation, touching, "{}", ex.skipped);
    assert_eq!(ex.skipped.total(), touching);

    // A level: every sample above 60 g at 30 km/h (A = 21 g) means none; at 60 km/h (A = 86 g)
    // every revolution is saturated.
    let cfg = PreprocessConfig { saturation_g: Some(60.0), ..Default::default() };
    let ex = preprocess(&s.recording(), &meta(), &cfg).unwrap();
    assert!(ex.samples.is_empty());
    assert!(ex.skipped.saturation > 10);
    let mut slow = Synth::new(10_000.0, 30.0);
    slow.duration_s = 3.0;
    let ex = preprocess(&slow.recording(), &meta(), &cfg).unwrap();
    assert_eq!(ex.skipped.saturation, 0);
    assert!(!ex.samples.is_empty());
}

#[test]
fn a_missing_patch_is_counted_as_no_patch() {
    // One revolution's patch passage is flattened away (az held at the away level).
    for with_encoder in [true, false] {
        let mut s = Synth::new(10_000.0, 60.0);
        if !with_encoder {
            s.encoder = None;
        }
        let mut rec = s.recording();
        let (_, tk) = s.centres()[8];
        let half = 40.0 / s.omega_deg(tk);
        for (t, v) in rec.t_s.iter().zip(rec.az_g.iter_mut()) {
            if (t - tk).abs() < half {
                *v = s.level(*t);
            }
        }
        let ex = preprocess(&rec, &meta(), &PreprocessConfig::default()).unwrap();
        assert_eq!(ex.skipped.no_patch, 1, "encoder {with_encoder}: {}", ex.skipped);
        // Its neighbours each lose a span that holds no patch... but both still see their own.
        let revs: Vec<usize> = ex.samples.iter().map(|s| s.revolution).collect();
        assert!(revs.windows(2).any(|w| w[1] - w[0] == 2), "{revs:?}");
    }
}

#[test]
fn a_patch_width_outside_the_range_is_skipped_as_width() {
    let s = Synth::new(10_000.0, 60.0);
    // B-D is about 2 * (alpha + 0.37 tau) = 24 deg here.
    let ok = preprocess(&s.recording(), &meta(), &PreprocessConfig::default()).unwrap();
    let w = ok.patches[0].features.patch_deg;
    assert!(w > 20.0 && w < 28.0, "{w}");
    let cfg = PreprocessConfig { patch_max_deg: 15.0, ..Default::default() };
    let ex = preprocess(&s.recording(), &meta(), &cfg).unwrap();
    assert!(ex.samples.is_empty());
    assert_eq!(ex.skipped.width, ok.samples.len());
}

#[test]
fn shorter_than_one_revolution_is_an_error_naming_the_run() {
    let mut s = Synth::new(10_000.0, 60.0);
    s.duration_s = 0.5 * 360.0 / s.omega0_deg();
    // Half a revolution around a centre: a passage but no complete span.
    s.phase0_deg = -90.0;
    let e = preprocess(&s.recording(), &meta(), &PreprocessConfig::default()).unwrap_err();
    assert!(matches!(e, PreprocessError::TooShort { n_edge: 1, .. }), "{e}");
    assert!(e.to_string().starts_with("synth:"), "{e}");
    // Half a revolution away from the patch: no passage at all.
    s.phase0_deg = 100.0;
    let e = preprocess(&s.recording(), &meta(), &PreprocessConfig::default()).unwrap_err();
    assert!(matches!(e, PreprocessError::NoPassage { .. }), "{e}");
    assert!(e.to_string().contains("synth"), "{e}");
}

#[test]
fn bad_recordings_are_errors() {
    let s = Synth::new(10_000.0, 60.0);
    let cfg = PreprocessConfig::default();
    let empty = Recording { name: "e".into(), ..Default::default() };
    assert!(matches!(preprocess(&empty, &RunMeta::default(), &cfg), Err(PreprocessError::Empty { run }) if run == "e"));
    let mut r = s.recording();
    r.t_s[100] = f64::NAN;
    assert!(matches!(preprocess(&r, &meta(), &cfg), Err(PreprocessError::NonFiniteTime { index: 100, .. })));
    let mut r = s.recording();
    r.t_s[100] = r.t_s[99];
    assert!(matches!(preprocess(&r, &meta(), &cfg), Err(PreprocessError::TimeNotIncreasing { index: 100, .. })));
    let mut r = s.recording();
    r.ay_g.as_mut().unwrap().pop();
    assert!(matches!(preprocess(&r, &meta(), &cfg), Err(PreprocessError::LengthMismatch { channel: "ay_g", .. })));
    let mut r = s.recording();
    r.angle_deg = Some(vec![10.0; r.t_s.len()]);
    assert!(matches!(preprocess(&r, &meta(), &cfg), Err(PreprocessError::EncoderStill { .. })));
    // A 1 kHz recording cannot take a 400 Hz... it can (400 < 500); a 700 Hz one cannot.
    let mut slow = Synth::new(700.0, 30.0);
    slow.duration_s = 3.0;
    let e = preprocess(&slow.recording(), &meta(), &cfg).unwrap_err();
    assert!(matches!(e, PreprocessError::Filter { .. }), "{e}");
    assert!(e.to_string().contains("synth") && e.to_string().contains("350"), "{e}");
}

#[test]
fn config_ranges_just_inside_and_outside() {
    let d = PreprocessConfig::default;
    let ok = |c: PreprocessConfig| c.validate().is_ok();
    assert!(ok(d()));
    assert!(ok(PreprocessConfig { filter_order: 1, ..d() }) && ok(PreprocessConfig { filter_order: 12, ..d() }));
    assert!(!ok(PreprocessConfig { filter_order: 0, ..d() }) && !ok(PreprocessConfig { filter_order: 13, ..d() }));
    assert!(ok(PreprocessConfig { cutoff_hz: 1e-6, ..d() }));
    assert!(!ok(PreprocessConfig { cutoff_hz: 0.0, ..d() }) && !ok(PreprocessConfig { cutoff_hz: f64::NAN, ..d() }));
    assert!(
        ok(PreprocessConfig { window_half_deg: 5.0, ..d() }) && ok(PreprocessConfig { window_half_deg: 90.0, ..d() })
    );
    assert!(
        !ok(PreprocessConfig { window_half_deg: 4.99, ..d() })
            && !ok(PreprocessConfig { window_half_deg: 90.01, ..d() })
    );
    assert!(
        ok(PreprocessConfig { patch_min_deg: 1e-9, ..d() }) && ok(PreprocessConfig { patch_min_deg: 39.99, ..d() })
    );
    assert!(
        !ok(PreprocessConfig { patch_min_deg: 0.0, ..d() }) && !ok(PreprocessConfig { patch_min_deg: 40.0, ..d() })
    );
    assert!(
        ok(PreprocessConfig { patch_max_deg: 180.0, ..d() }) && !ok(PreprocessConfig { patch_max_deg: 180.01, ..d() })
    );
    assert!(ok(PreprocessConfig { gap_factor: 1.0001, ..d() }) && ok(PreprocessConfig { gap_factor: 1000.0, ..d() }));
    assert!(!ok(PreprocessConfig { gap_factor: 1.0, ..d() }) && !ok(PreprocessConfig { gap_factor: 1000.1, ..d() }));
    assert!(ok(PreprocessConfig { saturation_g: Some(1e-9), ..d() }));
    assert!(
        !ok(PreprocessConfig { saturation_g: Some(0.0), ..d() })
            && !ok(PreprocessConfig { saturation_g: Some(f64::INFINITY), ..d() })
    );
    assert!(ok(PreprocessConfig { clip_run: 2, ..d() }) && ok(PreprocessConfig { clip_run: 100_000, ..d() }));
    assert!(!ok(PreprocessConfig { clip_run: 1, ..d() }) && !ok(PreprocessConfig { clip_run: 100_001, ..d() }));
    let e = PreprocessConfig { gap_factor: 0.5, ..d() }.validate().unwrap_err().to_string();
    assert!(e.contains("gap_factor") && e.contains("0.5"), "{e}");
    // preprocess refuses an invalid config before looking at the data.
    let bad = PreprocessConfig { filter_order: 0, ..d() };
    assert!(matches!(
        preprocess(&Recording::default(), &meta(), &bad),
        Err(PreprocessError::Config(ConfigError::OutOfRange { name: "filter_order", .. }))
    ));
}

#[test]
#[ignore]
fn centre_error_distribution_report() {
    // Statistics for the report (run with --ignored --nocapture): 30 s per case.

    for noise in [1.0, 1.5, 2.0] {
        for fs in [10_000.0, 25_000.0] {
            for v in [30.0, 60.0] {
                let mut s = Synth::new(fs, v);
                s.duration_s = 30.0;
                s.noise_g = noise;
                let ex = preprocess(&s.recording(), &meta(), &PreprocessConfig::default()).unwrap();
                let ts: Vec<f64> = ex.patches.iter().map(|p| p.t_s).collect();
                let e: Vec<f64> = centre_errors(&s, &ts).iter().map(|x| x.1).collect();
                let (max, rms) = stats(&e);
                let over = e.iter().filter(|x| x.abs() > 0.2).count();
                eprintln!(
                    "noise {noise} fs {fs} v {v}: n {} max {max:.3} rms {rms:.3} >0.2: {over} skipped {}",
                    e.len(),
                    ex.skipped
                );
            }
        }
    }
}

#[test]
fn a_patch_at_the_encoder_wrap_is_found_whole() {
    // The encoder's zero sits at the patch centre: every patch straddles the 360 -> 0 wrap.
    for zero in [359.97, 0.02] {
        let mut s = Synth::new(10_000.0, 60.0);
        s.encoder = Some((3600, zero, true, false));
        let ex = preprocess(&s.recording(), &meta(), &PreprocessConfig::default()).unwrap();
        assert_eq!(ex.skipped.total(), 0, "{}", ex.skipped);
        assert!(ex.samples.len() >= 13);
        for p in &ex.patches {
            assert!((0.0..360.0).contains(&p.centre_deg));
            let d = (p.centre_deg - zero + 180.0).rem_euclid(360.0) - 180.0;
            assert!(d.abs() < 0.3, "centre {} vs zero {zero}", p.centre_deg);
            assert!(p.b_deg < p.centre_deg && p.d_deg > p.centre_deg, "B and D stay on either side, unwrapped");
            assert!((p.d_deg - p.b_deg - p.features.patch_deg).abs() < 1e-9);
        }
    }
}
