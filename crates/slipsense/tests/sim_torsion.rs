//! Issue 20, Deliver 1: the belt-rim torsional mode (sim::torsion), measured from the outputs:
//! the steady twist from where the encoder sees the sensor cross the patch, and the mode's
//! ringing in the rig's Fx channel.

use slipsense::sim::{simulate_run, Plan, SimRun};

const TIRE: &str = "unloaded_radius_m = 0.334\nvertical_stiffness_n_per_m = 230000.0\nbelt_inertia_kgm2 = 0.3";

fn plan(tire: &str, slip: f64, kmh: f64, loads: &str, seconds: f64) -> Plan {
    let toml = format!(
        "[tire]\n{TIRE}\n{tire}\n[rig]\nfx_noise_n = 0.0\n[[dataset]]\nid = 1\nspeeds_kmh = [{kmh:.1}]\nloads_n = [{loads}]\nduration_s = {seconds:.1}\nprogramme = {{ kind = \"constant\", slip = {slip} }}\n"
    );
    Plan::from_toml(&toml).unwrap()
}

fn runs(plan: &Plan, seed: u64) -> Vec<SimRun> {
    plan.runs().iter().enumerate().map(|(i, s)| simulate_run(plan, s, i, seed).unwrap()).collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The steady twist `psi = -R Fx / k` (R = R0 - Fz/kz, k = I (2 pi f)^2): driving, the belt lags
/// the rim, so the encoder (on the rim) reads the sensor's patch crossing later by `R Fx / k`.
#[test]
fn the_steady_twist_is_minus_r_fx_over_k() {
    let f_hz = 70.0;
    let k = 0.3 * (std::f64::consts::TAU * f_hz).powi(2);
    for slip in [-0.08, -0.02, 0.03, 0.1] {
        let rigid = runs(&plan("", slip, 60.0, "2680.0, 5360.0", 3.0), 5);
        let twisted = runs(&plan("torsion_hz = 70.0\ntorsion_damping = 0.05", slip, 60.0, "2680.0, 5360.0", 3.0), 5);
        for (r, t) in rigid.iter().zip(&twisted) {
            let fx = mean(&t.recording.reference.fx_n.as_ref().unwrap().values);
            let arm = 0.334 - t.spec.fz_n / 230_000.0;
            let want_deg = (arm * fx / k).to_degrees();
            let d: Vec<f64> = r
                .truth
                .iter()
                .zip(&t.truth)
                .map(|(a, b)| (b.centre_deg - a.centre_deg + 540.0).rem_euclid(360.0) - 180.0)
                .collect();
            let got = mean(&d);
            println!(
                "{} slip {slip}: Fx {fx:.0} N, encoder shift {got:.4} deg, R Fx / k {want_deg:.4} deg",
                t.spec.name
            );
            assert!((got - want_deg).abs() < 0.01 * want_deg.abs() + 1e-4, "{got} vs {want_deg}");
        }
    }
}

/// The 70 Hz part of the rig's Fx: Fx less its centred 15-sample (15 ms) moving mean, rms over
/// the rig samples whose label is in `band`.
fn ring_rms(run: &SimRun, band: (f64, f64)) -> f64 {
    let fx = &run.recording.reference.fx_n.as_ref().unwrap().values;
    let slip = &run.recording.reference.slip.as_ref().unwrap().values;
    let (mut s2, mut n) = (0.0, 0usize);
    for i in 7..fx.len().saturating_sub(7) {
        if (band.0..band.1).contains(&slip[i].abs()) {
            let m = mean(&fx[i - 7..=i + 7]);
            s2 += (fx[i] - m).powi(2);
            n += 1;
        }
    }
    (s2 / n as f64).sqrt()
}

/// Beyond the force peak `dFx/dkappa < 0` feeds the mode through the belt's slip (a negative
/// damping `R (Re / V) dFx/dkappa`, larger at low speed): with little damping and no relaxation
/// length, the mode rings there and nowhere else; more damping holds it at 60 km/h, and a
/// relaxation length (0.2 m) holds it at both speeds. A DS3-like triangle to +-30 %.
#[test]
fn the_mode_rings_beyond_the_force_peak_unless_damped() {
    let ring = |tire: &str, kmh: f64| {
        let mut p = plan(tire, 0.0, kmh, "4020.0", 20.0);
        p.dataset[0].programme =
            slipsense::sim::Programme::Triangle { amplitude: 0.3, periods: Some(1.0), period_s: None };
        let run = &runs(&p, 5)[0];
        let (below, beyond) = (ring_rms(run, (0.0, 0.08)), ring_rms(run, (0.2, 0.31)));
        println!("{kmh} km/h, {tire:?}: 70 Hz Fx rms below the peak {below:.2} N, beyond {beyond:.2} N");
        (below, beyond)
    };
    let light = "torsion_hz = 70.0\ntorsion_damping = 0.02";
    for kmh in [30.0, 60.0] {
        let (below, beyond) = ring(light, kmh);
        assert!(below < 1.0 && beyond > 100.0, "{kmh} km/h: {below} {beyond}");
        let (below, beyond) = ring(&format!("{light}\nrelaxation_length_m = 0.2"), kmh);
        assert!(below < 1.0 && beyond < 1.0, "{kmh} km/h relaxed: {below} {beyond}");
        let (_, rigid) = ring("", kmh);
        assert!(rigid < 1.0, "a rigid wheel rings: {rigid}");
    }
    let heavy = "torsion_hz = 70.0\ntorsion_damping = 0.1";
    assert!(ring(heavy, 30.0).1 > 100.0, "damping 0.1 at 30 km/h");
    assert!(ring(heavy, 60.0).1 < 1.0, "damping 0.1 at 60 km/h");
}

#[test]
fn torsion_keys_out_of_range_are_refused_by_name() {
    for (key, v) in [
        ("torsion_hz", "5.0"),
        ("torsion_damping", "0.0"),
        ("belt_inertia_kgm2", "-1.0"),
        ("relaxation_length_m", "3.0"),
    ] {
        let e = Plan::from_toml(&format!("[tire]\n{key} = {v}\n[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nduration_s = 1.0\nprogramme = {{ kind = \"constant\", slip = 0.0 }}\n")).unwrap_err().to_string();
        assert!(e.contains(&format!("tire.{key}")), "{e}");
    }
}
