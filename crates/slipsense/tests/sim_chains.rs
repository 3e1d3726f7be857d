//! The simulator's two sensor chains (issue 19, "Deliver 1" and the AC half of "Deliver 4"),
//! measured from the recordings' channels (SIMULATOR.md, "Sensor chains and the rig as they
//! are"). Each test names the sentence it checks; revolutions are located by the encoder, or by
//! the truth rows' patch-centre times where the patch is the subject.

use slipsense::dsp::{butter_lowpass_sos, sosfiltfilt};
use slipsense::recording::Recording;
use slipsense::sim::{simulate_all, Coupling, Plan, SimError, SimRun};

use std::f64::consts::{PI, TAU};

/// Sensor keys that leave only the physics: no noise, ringing or scatter.
const QUIET: &str = "noise_g = 0.0\nringing_g = 0.0\nscatter = 0.0\n";

/// A one-data-set plan at 4020 N: `[sensor]` with `sensor`, the top-level and other sections in
/// `extra`, one run per speed of `revolutions` revolutions under `programme` (a TOML inline table).
fn plan(sensor: &str, extra: &str, speeds: &[f64], programme: &str, revolutions: usize) -> Plan {
    let speeds: Vec<String> = speeds.iter().map(|v| format!("{v:?}")).collect();
    let text = format!(
        "{extra}\n[sensor]\n{sensor}\n[[dataset]]\nid = 1\nspeeds_kmh = [{}]\nloads_n = [4020.0]\n\
         revolutions_per_run = {revolutions}\nprogramme = {programme}\n",
        speeds.join(", ")
    );
    Plan::from_toml(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn constant(slip: f64) -> String {
    format!("{{ kind = \"constant\", slip = {slip:?} }}")
}

fn sim(plan: &Plan, seed: u64) -> Vec<SimRun> {
    simulate_all(plan, seed).unwrap()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The encoder angle unwrapped, deg.
fn unwrapped(rec: &Recording) -> Vec<f64> {
    let ang = rec.angle_deg.as_ref().unwrap();
    let mut out = Vec::with_capacity(ang.len());
    let mut acc = ang[0];
    out.push(acc);
    for w in ang.windows(2) {
        acc += (w[1] - w[0] + 180.0).rem_euclid(360.0) - 180.0;
        out.push(acc);
    }
    out
}

/// Revolutions by the encoder: sample ranges over which the wheel turns 360 deg from the
/// first sample's angle (so the first revolution starts at the first sample).
fn encoder_revolutions(rec: &Recording) -> Vec<std::ops::Range<usize>> {
    let u = unwrapped(rec);
    let mut bounds = vec![0];
    let mut next = u[0] + 360.0;
    for (i, a) in u.iter().enumerate() {
        if *a >= next {
            bounds.push(i);
            next += 360.0;
        }
    }
    bounds.windows(2).map(|w| w[0]..w[1]).collect()
}

/// The sample nearest to time `t`.
fn at(rec: &Recording, t: f64) -> usize {
    rec.t_s.partition_point(|x| *x < t).min(rec.t_s.len() - 1)
}

/// The samples more than 60 deg from every patch centre, between the first and last truth rows.
fn away_from_patch(run: &SimRun) -> Vec<usize> {
    let rec = &run.recording;
    let u = unwrapped(rec);
    let mut out = Vec::new();
    for w in run.truth.windows(2) {
        let (i0, i1) = (at(rec, w[0].t_s), at(rec, w[1].t_s));
        let span = u[i1] - u[i0];
        out.extend((i0..i1).filter(|&i| {
            let phi = u[i] - u[i0];
            phi > 60.0 && phi < span - 60.0
        }));
    }
    out
}

/// The paper's 400 Hz low-pass, zero phase, as the pipeline applies it.
fn lowpass(x: &[f64]) -> Vec<f64> {
    let sos = butter_lowpass_sos(4, 400.0, 10_000.0).unwrap();
    sosfiltfilt(&sos, x).unwrap()
}

// SIMULATOR.md, "Coupling": "started settled (the sensor was powered before the run). With AC
// the mean per revolution is about 0". At constant slip, from the first revolution (by the
// encoder, from the first sample) on, for corners 0.1, 0.5 and 1 Hz at 30 and 60 km/h; the DC
// twin's means are the centripetal level, so the filter removed something.
#[test]
fn ac_mean_per_revolution_is_zero_from_the_first_revolution() {
    let dc = sim(&plan(QUIET, "", &[30.0, 60.0], &constant(0.02), 12), 3);
    for fc in [0.1, 0.5, 1.0] {
        let sensor = format!("{QUIET}coupling = \"ac\"\nhighpass_hz = {fc:?}\n");
        let ac = sim(&plan(&sensor, "", &[30.0, 60.0], &constant(0.02), 12), 3);
        for (a, d) in ac.iter().zip(&dc) {
            let revs = encoder_revolutions(&a.recording);
            assert!(revs.len() >= 11, "{}", revs.len());
            let rec = &a.recording;
            let mut worst: f64 = 0.0;
            for (k, r) in revs.iter().enumerate() {
                for (axis, v) in
                    [("ax", rec.ax_g.as_ref().unwrap()), ("ay", rec.ay_g.as_ref().unwrap()), ("az", &rec.az_g)]
                {
                    let m = mean(&v[r.clone()]);
                    worst = worst.max(m.abs());
                    assert!(m.abs() < 0.05, "{} {fc} Hz revolution {k} {axis}: mean {m} g", a.spec.name);
                }
            }
            let dc_mean = mean(&d.recording.az_g[revs[0].clone()]);
            eprintln!("{} {fc} Hz: |mean| per revolution at most {worst:.4} g (DC {dc_mean:.1} g)", a.spec.name);
            assert!(dc_mean > 15.0, "{dc_mean}");
        }
    }
}

/// Least-squares slope and intercept of `y` on `x`.
fn line_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let (mx, my) = (mean(x), mean(y));
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let slope = sxy / sxx;
    (slope, my - slope * mx)
}

// SIMULATOR.md, "Coupling": `tau = 1 / (2 pi f_c)`; "at a slip ramp the level lags". After a
// fast slip step 0 -> 10 % (controller 5 ms), the AC recording's mean per revolution jumps by
// the DC level's change and decays as exp(-t / tau): the time constant fitted to log(mean)
// over the revolutions after the step is within 5 % of 1 / (2 pi highpass_hz).
#[test]
fn ac_level_after_a_slip_step_decays_with_tau() {
    for (vx, fc) in [(60.0, 0.5), (30.0, 0.25), (60.0, 1.0)] {
        let tau = 1.0 / (TAU * fc);
        let hold = (6.0 * tau).max(1.0);
        let steps = format!("{{ kind = \"steps\", levels = [0.0, 0.1], hold_s = {hold:?} }}");
        let rev_s = TAU * 0.328 / (vx / 3.6); // Re at 4020 N, free rolling
        let n = (2.0 * hold / rev_s) as usize;
        let rig = "[rig]\ncontroller_tau_s = 0.005\n";
        let ac = sim(&plan(&format!("{QUIET}coupling = \"ac\"\nhighpass_hz = {fc:?}\n"), rig, &[vx], &steps, n), 5);
        let dc = sim(&plan(QUIET, rig, &[vx], &steps, n), 5);
        let (ra, rd) = (&ac[0].recording, &dc[0].recording);
        let revs = encoder_revolutions(ra);
        // revolutions wholly after the step, once the controller has settled (10 tau_c)
        let t_step = hold + 0.05;
        let (mut t, mut m, mut first) = (Vec::new(), Vec::new(), None);
        for r in &revs {
            let t0 = ra.t_s[r.start];
            if t0 < t_step {
                continue;
            }
            let level = mean(&ra.az_g[r.clone()]);
            let a0 = *first.get_or_insert(level);
            if level <= 0.0 || level < 0.03 * a0 || t0 > hold + 4.0 * tau {
                break;
            }
            t.push(mean(&ra.t_s[r.clone()]));
            m.push(level.ln());
        }
        assert!(t.len() >= 3, "{} revolutions to fit", t.len());
        let (slope, intercept) = line_fit(&t, &m);
        let fitted = -1.0 / slope;
        // the DC level's jump: the revolutions before and long after the step
        let before = revs.iter().rev().find(|r| ra.t_s[r.end] < hold).unwrap();
        let after = revs.last().unwrap();
        let jump = mean(&rd.az_g[after.clone()]) - mean(&rd.az_g[before.clone()]);
        let at_step = (intercept + slope * hold).exp();
        eprintln!(
            "{vx} km/h, {fc} Hz: tau fitted {fitted:.4} s over {} revolutions, expected {tau:.4} s ({:+.2} %); \
             level at the step {at_step:.2} g, DC jump {jump:.2} g",
            t.len(),
            100.0 * (fitted / tau - 1.0)
        );
        assert!((fitted / tau - 1.0).abs() < 0.05, "{fitted} vs {tau}");
        assert!((at_step / jump - 1.0).abs() < 0.1, "{at_step} vs {jump}");
    }
}

// SIMULATOR.md, "Coupling": "With AC the mean per revolution is about 0 ... and the patch a dip
// ...: |z_min| then grows with speed and shrinks when braking, as the paper finds". The AC and
// DC twins (same seed, every imperfection on) differ by a level that varies slowly (little
// within a revolution) and equals the DC revolution's mean. That mean is the centripetal
// `Omega^2 r_l` (r_l = 0.32 m, Omega from the encoder), not `(1 - d) Omega^2 r`: over a
// revolution the liner's `r''` averages to 0, so the entry and exit peaks give back what the
// patch takes. The AC patch centre is therefore the DC one less `Omega^2 r_l`: about -22.5 g at
// 30 km/h and -91 g at 60 (SIMULATOR.md's -19 and -75 g assume the mean `(1 - d) Omega^2 r`),
// and it scales with `Omega^2`: 4 times from 30 to 60 km/h, and from braking at -4 % to driving
// at +4 % it grows by at least `(1.04 / 0.96)^2` (more: the centre's buckle grows with Fx).
#[test]
fn ac_twin_is_dc_minus_a_slow_level_and_the_patch_dips_by_the_centripetal_level() {
    let r_l = 0.32;
    let centre = |run: &SimRun| {
        let azf = lowpass(&run.recording.az_g);
        mean(&run.truth.iter().map(|tr| azf[at(&run.recording, tr.t_s)]).collect::<Vec<_>>())
    };
    let mut dips = Vec::new();
    for vx in [30.0, 60.0] {
        let dc = sim(&plan("", "", &[vx], &constant(0.0), 40), 11).remove(0);
        let ac = sim(&plan("coupling = \"ac\"\nhighpass_hz = 0.5\n", "", &[vx], &constant(0.0), 40), 11).remove(0);
        let (rd, ra) = (&dc.recording, &ac.recording);
        let level: Vec<f64> = rd.az_g.iter().zip(&ra.az_g).map(|(d, a)| d - a).collect();
        let revs = encoder_revolutions(rd);
        let (mut ripple, mut off): (f64, f64) = (0.0, 0.0);
        let mut dc_means = Vec::new();
        for r in &revs {
            let l = &level[r.clone()];
            let (lo, hi) = l.iter().fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
            ripple = ripple.max((hi - lo) / mean(l));
            // to the scatter: each revolution's 1 % gain moves its mean, which the level follows
            // with the lag tau
            let m = mean(&rd.az_g[r.clone()]);
            off = off.max((mean(l) / m - 1.0).abs());
            dc_means.push(m);
        }
        let spr = mean(&revs.iter().map(|r| r.len() as f64).collect::<Vec<_>>());
        let omega = TAU * 10_000.0 / spr;
        let centripetal = omega * omega * r_l / slipsense::G;
        let dc_mean = mean(&dc_means);
        let (dc_centre, ac_centre) = (centre(&dc), centre(&ac));
        let want = dc_centre - centripetal;
        eprintln!(
            "{vx} km/h: level ripple within a revolution at most {:.2} % of it, its mean within {:.2} % of the \
             DC revolution's; DC mean {dc_mean:.2} g vs Omega^2 r_l {centripetal:.2} g; patch centre DC \
             {dc_centre:.2} g, AC {ac_centre:.2} g vs {want:.2} g",
            100.0 * ripple,
            100.0 * off
        );
        assert!(ripple < 0.05, "{ripple}");
        assert!(off < 0.03, "{off}");
        assert!((dc_mean / centripetal - 1.0).abs() < 0.01, "{dc_mean} vs {centripetal}");
        assert!((ac_centre / want - 1.0).abs() < 0.02, "{ac_centre} vs {want}");
        dips.push(ac_centre);
    }
    // Omega^2 doubles twice from 30 to 60 km/h
    assert!((dips[1] / dips[0] / 4.0 - 1.0).abs() < 0.05, "{dips:?}");
    // braking at -4 % against driving at +4 %, at 60 km/h: (0.96 / 1.04)^2
    let at_slip = |s: f64| centre(&sim(&plan("coupling = \"ac\"\n", "", &[60.0], &constant(s), 20), 12)[0]);
    let (brake, drive) = (at_slip(-0.04), at_slip(0.04));
    let want = (0.96f64 / 1.04).powi(2);
    eprintln!("60 km/h: AC patch centre {brake:.2} g braking at -4 %, {drive:.2} g driving at +4 %: ratio {:.4}, (0.96/1.04)^2 = {want:.4}", brake / drive);
    assert!(brake / drive < want * 1.05 && brake / drive > 0.7, "{brake} / {drive}");
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Every DAQ channel, as bits.
fn channels(run: &SimRun) -> Vec<Vec<u64>> {
    let r = &run.recording;
    vec![
        bits(&r.t_s),
        bits(r.ax_g.as_ref().unwrap()),
        bits(r.ay_g.as_ref().unwrap()),
        bits(&r.az_g),
        bits(r.angle_deg.as_ref().unwrap()),
    ]
}

// Issue 19: with `coupling = "dc"` and the new keys off, a plan gives the bits it gave before the
// keys existed. A plan with the keys written at their defaults (and a highpass_hz, unused with
// "dc") gives the same bits as one without them; "ac" changes them.
#[test]
fn dc_written_explicitly_gives_the_same_bits_as_no_key() {
    let programme = "{ kind = \"steps\", levels = [0.02, -0.03] }";
    let none = sim(&plan("", "", &[60.0], programme, 8), 21);
    let explicit =
        sim(&plan("coupling = \"dc\"\ncross_axis = 0.0\nhighpass_hz = 3.0\n", "", &[60.0], programme, 8), 21);
    assert_eq!(channels(&none[0]), channels(&explicit[0]));
    assert_eq!(none[0].recording, explicit[0].recording);
    assert_eq!(none[0].truth, explicit[0].truth);
    let ac = sim(&plan("coupling = \"ac\"\n", "", &[60.0], programme, 8), 21);
    assert_ne!(bits(&none[0].recording.az_g), bits(&ac[0].recording.az_g));
    // the rig, the encoder and the truth do not depend on the coupling
    assert_eq!(none[0].recording.reference, ac[0].recording.reference);
    assert_eq!(none[0].recording.angle_deg, ac[0].recording.angle_deg);
    assert_eq!(none[0].truth, ac[0].truth);
}

// SIMULATOR.md, "Cross-axis sensitivity 1-3 %". With no misalignment and no noise, ay away from
// the patch is 0 on its own; with cross_axis = c it carries +-c az (and ax +-c az), the signs
// drawn per run from the seed: both occur over seeds.
#[test]
fn cross_axis_mixes_a_fraction_of_the_other_axes() {
    let c = 0.02;
    let quiet = format!("{QUIET}misalignment_deg = [0.0, 0.0, 0.0]\n");
    let straight = sim(&plan(&quiet, "", &[60.0], &constant(0.0), 10), 1);
    let away = away_from_patch(&straight[0]);
    let ay0 = straight[0].recording.ay_g.as_ref().unwrap();
    let ay_rms = (away.iter().map(|&i| ay0[i] * ay0[i]).sum::<f64>() / away.len() as f64).sqrt();
    assert!(ay_rms < 1e-3, "{ay_rms}");
    let mut signs = Vec::new();
    for seed in 1..=8 {
        let run = &sim(&plan(&format!("{quiet}cross_axis = {c:?}\n"), "", &[60.0], &constant(0.0), 10), seed)[0];
        let rec = &run.recording;
        let away = away_from_patch(run);
        let pick = |v: &[f64]| mean(&away.iter().map(|&i| v[i]).collect::<Vec<_>>());
        let az = pick(&rec.az_g);
        let (ry, rx) = (pick(rec.ay_g.as_ref().unwrap()) / az, pick(rec.ax_g.as_ref().unwrap()) / az);
        eprintln!("seed {seed}: ay / az = {ry:+.5}, ax / az = {rx:+.5} away from the patch (cross_axis {c})");
        assert!((ry.abs() / c - 1.0).abs() < 0.05, "{ry}");
        assert!((rx.abs() / c - 1.0).abs() < 0.05, "{rx}");
        signs.push(ry > 0.0);
    }
    assert!(signs.contains(&true) && signs.contains(&false), "{signs:?}");
}

// Issue 19: "a +-200 g MEMS clips at 100 km/h on DC, where az is about 240 g away from the
// patch". With range_g = 200 every axis stays within +-200 g, az sits at exactly 200 g over most
// of the revolution, and without the range it exceeds 230 g there.
#[test]
fn range_g_clamps_each_axis_at_full_scale() {
    let free = sim(&plan("", "", &[100.0], &constant(0.0), 10), 2);
    let clamped = sim(&plan("range_g = 200.0\n", "", &[100.0], &constant(0.0), 10), 2);
    let away = away_from_patch(&free[0]);
    let free_away = mean(&away.iter().map(|&i| free[0].recording.az_g[i]).collect::<Vec<_>>());
    let rec = &clamped[0].recording;
    let at_scale = rec.az_g.iter().filter(|v| **v == 200.0).count() as f64 / rec.az_g.len() as f64;
    eprintln!(
        "100 km/h: az away {free_away:.1} g without a range; {:.1} % of samples at 200 g with it",
        100.0 * at_scale
    );
    assert!(free_away > 225.0, "{free_away}");
    for v in [rec.ax_g.as_ref().unwrap(), rec.ay_g.as_ref().unwrap(), &rec.az_g] {
        assert!(v.iter().all(|x| x.abs() <= 200.0));
    }
    assert!(at_scale > 0.5, "{at_scale}");
    // below the range nothing changes
    let (f, c) = (&free[0].recording.az_g, &rec.az_g);
    assert!(f.iter().zip(c).all(|(a, b)| if a.abs() < 200.0 { a == b } else { *b == 200.0_f64.copysign(*a) }));
}

/// The digital 2nd-order Butterworth's gain at `f` for a corner `fc` (bilinear transform with
/// the corner prewarped, scipy `butter(2, fc, fs=fs)`): `1 / sqrt(1 + (tan(pi f/fs) / tan(pi
/// fc/fs))^4)`.
fn butter2_gain(f: f64, fc: f64, fs: f64) -> f64 {
    let w = (PI * f / fs).tan() / (PI * fc / fs).tan();
    1.0 / (1.0 + w.powi(4)).sqrt()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

// Issue 19: bandwidth_hz is the sensor's -3 dB bandwidth. A narrow-band 2 kHz tread-block
// ringing (decay 10 ms), isolated as the difference of twins with and without it, keeps
// 1 / sqrt(2) of its rms through a 2 kHz bandwidth and about 0.196 (-14 dB, second order)
// through 1 kHz; the liner's signal away from the patch passes unchanged.
#[test]
fn bandwidth_attenuates_the_ringing_at_its_order() {
    let ring = "noise_g = 0.0\nscatter = 0.0\nringing_g = 8.0\nringing_min_hz = 2000.0\nringing_max_hz = 2000.0\n\
                ringing_decay_s = 0.01\n";
    let still = "noise_g = 0.0\nscatter = 0.0\nringing_g = 0.0\n";
    let burst = |bw: &str| -> (Vec<f64>, SimRun) {
        let a = sim(&plan(&format!("{ring}{bw}"), "", &[60.0], &constant(0.0), 10), 4).remove(0);
        let b = sim(&plan(&format!("{still}{bw}"), "", &[60.0], &constant(0.0), 10), 4).remove(0);
        (a.recording.az_g.iter().zip(&b.recording.az_g).map(|(x, y)| x - y).collect(), b)
    };
    let (open, plain) = burst("");
    assert!(rms(&open) > 1.0, "{}", rms(&open));
    // the bursts' tails: the sharp onset of each (at a patch edge, from the truth angles) is
    // broadband, and the filter's own transient lasts a few tenths of a ms; 1 ms before to 3 ms
    // after each edge are left out, leaving the 2 kHz tone
    let rec = &plain.recording;
    let mut tail = vec![true; rec.t_s.len()];
    for w in plain.truth.windows(2) {
        let omega = 360.0 / (w[1].t_s - w[0].t_s); // deg/s
        let half = ((w[0].exit_deg - w[0].entry_deg).rem_euclid(360.0) / 2.0) / omega;
        for edge in [w[0].t_s - half, w[0].t_s + half] {
            tail[at(rec, edge - 0.001)..at(rec, edge + 0.003)].fill(false);
        }
    }
    let tone = |v: &[f64]| rms(&v.iter().zip(&tail).filter(|(_, k)| **k).map(|(x, _)| *x).collect::<Vec<_>>());
    let away = away_from_patch(&plain);
    let away_level = |r: &SimRun| mean(&away.iter().map(|&i| r.recording.az_g[i]).collect::<Vec<_>>());
    for bw in [2000.0, 1000.0] {
        let (filtered, smooth) = burst(&format!("bandwidth_hz = {bw:?}\n"));
        let gain = tone(&filtered) / tone(&open);
        let whole = rms(&filtered) / rms(&open);
        let want = butter2_gain(2000.0, bw, 10_000.0);
        let level = away_level(&smooth) / away_level(&plain);
        eprintln!(
            "bandwidth {bw} Hz: 2 kHz ringing rms gain {gain:.4} in the tails ({whole:.4} with the onsets), \
             expected {want:.4}; away level ratio {level:.5}"
        );
        assert!((gain / want - 1.0).abs() < 0.05, "{gain} vs {want}");
        assert!((level - 1.0).abs() < 0.002, "{level}");
    }
}

// The plan: each new key refused outside its documented range with a one-line error naming the
// key; `coupling` takes "dc" or "ac" only.
#[test]
fn new_sensor_keys_are_validated() {
    let with_top = |top: &str, sensor: &str| {
        Plan::from_toml(&format!(
            "{top}\n[sensor]\n{sensor}\n[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nrevolutions = 1\n\
             programme = {{ kind = \"constant\", slip = 0.0 }}\n"
        ))
    };
    let one = |sensor: &str| with_top("", sensor);
    for (key, inside, outside) in [
        ("cross_axis", "0.05", "0.06"),
        ("range_g", "200.0", "-1.0"),
        ("bandwidth_hz", "4500.0", "5000.0"),
        ("highpass_hz", "0.01", "20.0"),
    ] {
        one(&format!("{key} = {inside}")).unwrap_or_else(|e| panic!("{key} = {inside}: {e}"));
        let e = one(&format!("{key} = {outside}")).expect_err(key);
        let msg = e.to_string();
        assert!(matches!(e, SimError::BadValue { .. }), "{msg}");
        assert!(msg.contains(&format!("sensor.{key}")) && msg.contains(outside.trim_end_matches(".0")), "{msg}");
        assert!(!msg.contains('\n'), "{msg}");
    }
    assert_eq!(one("coupling = \"ac\"").unwrap().sensor.coupling, Coupling::Ac);
    let e = one("coupling = \"iepe\"").unwrap_err().to_string();
    assert!(e.contains("coupling") && e.contains("iepe"), "{e}");
    // the bandwidth's range follows the DAQ rate: 0.45 daq_hz
    assert!(with_top("daq_hz = 20000.0", "bandwidth_hz = 9000.0").is_ok());
    assert!(with_top("daq_hz = 20000.0", "bandwidth_hz = 9001.0").is_err());
}

// `--plan paper-iepe`: the built-in AC twin of the paper campaign, by name.
#[test]
fn paper_iepe_is_a_built_in_plan() {
    let p = slipsense::pipeline::load_plan("paper-iepe").unwrap();
    assert_eq!(p, Plan::paper_iepe());
    assert_eq!(p.sensor.coupling, Coupling::Ac);
    assert_eq!(p.runs(), Plan::paper_ideal().runs());
    assert_eq!(slipsense::pipeline::load_plan("paper").unwrap(), Plan::paper());
}
