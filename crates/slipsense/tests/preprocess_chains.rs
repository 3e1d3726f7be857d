//! Issue 19, "Deliver 2": the paper campaign simulated on both sensor chains with the same seed
//! (SIMULATOR.md, "Sensor chains and the rig as they are"): DC-coupled (`--plan paper`) and
//! AC-coupled (`[sensor] coupling = "ac"`) at corners of 0.1, 0.5 and 1 Hz. The AC runs have
//! no DC level (az's median is near 0), yet every run gives the DC twin's revolutions (count
//! within 0.5 %; asserted equal here, which holds), and in every run at least 99 % of the
//! detected patch centres lie within 1 deg of the truth file's. The truth file is read only for
//! the centres, as in pipeline_paper.rs.

mod campaign_support;

use slipsense::revolution::Extraction;
use slipsense::sim::{Coupling, Plan, SimRun};

const SEED: u64 = 20_221_024;

fn campaign(plan: &Plan) -> Vec<(SimRun, Extraction)> {
    campaign_support::campaign(plan, SEED)
}

fn wrap180(x: f64) -> f64 {
    (x + 180.0).rem_euclid(360.0) - 180.0
}

/// The share of truth rows whose nearest detected patch (within a quarter revolution) has its
/// centre within 1 deg of the truth's.
fn share_within_1_deg(run: &SimRun, ex: &Extraction) -> f64 {
    let p = &ex.patches;
    let period = std::f64::consts::TAU / ex.samples[0].omega_rad_s;
    let within = run
        .truth
        .iter()
        .filter(|tr| {
            let j = p.partition_point(|x| x.t_s < tr.t_s);
            [j.checked_sub(1), Some(j)].into_iter().flatten().filter(|&i| i < p.len()).any(|i| {
                (p[i].t_s - tr.t_s).abs() < 0.25 * period && wrap180(p[i].centre_deg - tr.centre_deg).abs() <= 1.0
            })
        })
        .count();
    within as f64 / run.truth.len() as f64
}

#[test]
fn ac_and_dc_twins_give_the_same_revolutions_at_every_corner() {
    let dc = campaign(&Plan::paper_ideal());
    for hz in [0.1, 0.5, 1.0] {
        let mut plan = Plan::paper_ideal();
        plan.sensor.coupling = Coupling::Ac;
        plan.sensor.highpass_hz = hz;
        let ac = campaign(&plan);
        assert_eq!(ac.len(), 18);
        let mut worst = 1.0f64;
        for ((d_run, d), (a_run, a)) in dc.iter().zip(&ac) {
            let name = &a_run.spec.name;
            assert_eq!(name, &d_run.spec.name);
            let mut az = a_run.recording.az_g.clone();
            az.sort_by(f64::total_cmp);
            let median = az[az.len() / 2];
            assert!(median.abs() < 3.0, "{name} AC {hz} Hz: az median {median} g, no DC level");
            let (n_a, n_d) = (a.samples.len(), d.samples.len());
            assert!((n_a as f64 - n_d as f64).abs() <= 0.005 * n_d as f64, "{name} {hz} Hz: {n_a} vs DC {n_d}");
            let revs = |e: &Extraction| e.samples.iter().map(|s| s.revolution).collect::<Vec<_>>();
            assert_eq!(revs(a), revs(d), "{name} {hz} Hz: the DC twin's revolutions");
            assert_eq!((a.skipped.total(), a.edge), (0, 0), "{name} {hz} Hz");
            let share = share_within_1_deg(a_run, a);
            worst = worst.min(share);
            assert!(share >= 0.99, "{name} AC {hz} Hz: {:.2} % of centres within 1 deg of truth", 100.0 * share);
        }
        println!("AC {hz} Hz: every run the DC twin's revolutions; lowest share within 1 deg {:.2} %", 100.0 * worst);
        if hz == 0.5 {
            features_on_both_chains(&dc, &ac);
        }
    }
}

/// The paper's features are defined on both chains. z_diff = z_lp - z_tp is a difference of
/// two window values 20-70 ms apart. The coupling's level moves between them by about the dip's
/// area over `tau` (a few tenths of a g to 2 g), so an AC z_diff is its DC twin's less an
/// offset that follows the speed and load: within each run (slip changing) the two move
/// together, correlation above 0.99. z_min on AC is the dip below the level, negative and deeper
/// at 60 than at 30 km/h (SIMULATOR.md: about -(1 - d) Omega^2 r).
fn features_on_both_chains(dc: &[(SimRun, Extraction)], ac: &[(SimRun, Extraction)]) {
    let mut z_min = [Vec::new(), Vec::new()];
    let mut worst = 1.0f64;
    for ((_, d), (a_run, a)) in dc.iter().zip(ac) {
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for (sd, sa) in d.samples.iter().zip(&a.samples) {
            let (fd, fa) = (sd.features.unwrap(), sa.features.unwrap());
            assert!([fa.z_min, fa.z_lp, fa.z_tp, fa.z_diff].iter().all(|v| v.is_finite()));
            x.push(fd.z_diff);
            y.push(fa.z_diff);
            z_min[usize::from(a_run.spec.vx_kmh > 45.0)].push(fa.z_min);
        }
        let n = x.len() as f64;
        let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
        let cov: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let vx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
        let vy: f64 = y.iter().map(|b| (b - my) * (b - my)).sum();
        let r = cov / (vx * vy).sqrt();
        worst = worst.min(r);
        assert!(r > 0.99, "{}: z_diff AC vs DC correlation {r}", a_run.spec.name);
    }
    println!("z_diff AC vs DC: lowest correlation within a run {worst:.4}");
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (slow, fast) = (med(&mut z_min[0]), med(&mut z_min[1]));
    println!("AC z_min median: {slow:.1} g at 30 km/h, {fast:.1} g at 60 km/h");
    assert!(slow < -10.0 && fast < 3.0 * slow, "AC z_min {slow} g (30 km/h), {fast} g (60 km/h)");
}
