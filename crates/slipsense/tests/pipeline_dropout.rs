//! A dropout (a gap in time) in a simulated recording. Issue 2: "a recording with a dropout (a gap
//! in time) loses only the revolutions that touch the gap"; METHOD.md §3.6: a revolution with "a
//! gap" is skipped and counted; SIMULATOR.md, "Imperfections": "optionally dropouts ... for fault
//! tests".
//!
//! The paper plan's `ds1_60kmh_4020n` is pre-processed as simulated, then again with DAQ samples
//! removed (the time channel jumps, as the simulator's `faults.dropouts` does) over three
//! stretches placed from the first pass's patches: one inside a revolution's span away from its
//! patch, one over a patch, one across the border of two spans. A revolution's span is the one
//! revolution centred on its patch (±180 deg), the stretch its v_z is de-meaned over.

use slipsense::campaign::meta_for_spec;
use slipsense::recording::Recording;
use slipsense::revolution::{preprocess, Extraction, PreprocessConfig};
use slipsense::sim::{self, Plan};

const SEED: u64 = 20_221_024;

/// The recording without the DAQ samples whose time lies in any of `gaps`.
fn with_gaps(rec: &Recording, gaps: &[(f64, f64)]) -> Recording {
    rec.without_samples(|t| gaps.iter().any(|g| t >= g.0 && t < g.1))
}

/// Time at `deg` degrees of wheel angle after patch `k`'s centre, from its rate.
fn at(ex: &Extraction, k: usize, deg: f64) -> f64 {
    let s = &ex.samples[k];
    s.t_s + deg.to_radians() / s.omega_rad_s
}

#[test]
fn a_dropout_loses_only_the_revolutions_whose_span_touches_it() {
    let plan = Plan::paper_ideal();
    let specs = plan.runs();
    let i = specs.iter().position(|s| s.name == "ds1_60kmh_4020n").unwrap();
    let run = sim::simulate_run(&plan, &specs[i], i, SEED).unwrap();
    let meta = meta_for_spec(&run.spec);
    let cfg = PreprocessConfig::default();
    let base = preprocess(&run.recording, &meta, &cfg).unwrap();
    assert_eq!(base.samples.len(), 180);
    assert_eq!(base.skipped.total(), 0);
    let (k1, k2, k3) = (40usize, 90usize, 140usize);
    // Each stretch at least 20 deg from any span border (±180 deg from a centre).
    let gaps = [
        (at(&base, k1, 100.0), at(&base, k1, 150.0)), // in k1's span only, away from its patch
        (at(&base, k2, -25.0), at(&base, k2, 25.0)),  // over k2's patch
        (at(&base, k3, 160.0), at(&base, k3, 200.0)), // across the border of k3's and k3+1's spans
    ];
    let lost = [k1, k2, k3, k3 + 1];
    let rec = with_gaps(&run.recording, &gaps);
    let removed = run.recording.t_s.len() - rec.t_s.len();
    assert!(removed > 3 * 100, "{removed} samples removed");
    let ex = preprocess(&rec, &meta, &cfg).unwrap();
    eprintln!("dropouts: {removed} samples removed; {} samples, skipped {}", ex.samples.len(), ex.skipped);
    assert_eq!(ex.skipped.gap, lost.len(), "{}", ex.skipped);
    assert_eq!(ex.skipped.total(), lost.len(), "{}", ex.skipped);
    assert_eq!(ex.edge, 0);
    let kept: Vec<usize> = ex.samples.iter().map(|s| s.revolution).collect();
    let want: Vec<usize> = base
        .samples
        .iter()
        .map(|s| s.revolution)
        .filter(|r| !lost.iter().any(|l| base.samples[*l].revolution == *r))
        .collect();
    assert_eq!(kept, want, "the revolution index counts the lost revolutions");

    // The others are the no-gap run's samples. Far from a gap (span more than 360 deg from
    // every gap) the window values, Omega, slip and the centre time (as an angle) agree to 1e-12,
    // and the encoder-frame centre to 1e-11 deg: after a gap the encoder is unwrapped from the
    // new segment's first sample, so the unwrapped angle (up to 6e4 deg here, where doubles are
    // 7.3e-12 deg apart) is rounded differently. Next to a gap the segment's own filter start-up
    // (zero-phase IIR: odd extension and steady-state initial conditions at the segment's ends,
    // decaying with the filter's slowest pole, about 10 samples) reaches the span: held to 1e-6.
    let mut worst_far = (0.0f64, 0.0f64);
    let mut worst_near = 0.0f64;
    let mut n_far = 0;
    for (s, p) in ex.samples.iter().zip(&ex.patches) {
        let j = base.samples.iter().position(|b| b.revolution == s.revolution).unwrap();
        let (b, bp) = (&base.samples[j], &base.patches[j]);
        let mut d = (s.t_s - b.t_s).abs() * b.omega_rad_s.to_degrees(); // as an angle, deg
        d = d.max((s.omega_rad_s - b.omega_rad_s).abs());
        d = d.max((s.slip.unwrap() - b.slip.unwrap()).abs());
        for k in 0..20 {
            d = d.max((s.ax[k] - b.ax[k]).abs()).max((s.ay[k] - b.ay[k]).abs()).max((s.az[k] - b.az[k]).abs());
        }
        let dc = (p.centre_deg - bp.centre_deg).abs().max((p.b_deg - bp.b_deg).abs()).max((p.d_deg - bp.d_deg).abs());
        let far = gaps.iter().all(|g| at(&base, j, 540.0) < g.0 || at(&base, j, -540.0) > g.1);
        if far {
            worst_far = (worst_far.0.max(d), worst_far.1.max(dc));
            n_far += 1;
        } else {
            worst_near = worst_near.max(d).max(dc);
        }
    }
    eprintln!(
        "kept revolutions vs the no-gap run: {n_far} far from a gap: values {:e}, centre {:e} deg; next to one: {worst_near:e}",
        worst_far.0, worst_far.1
    );
    assert!(n_far > 150);
    assert!(worst_far.0 <= 1e-12, "{:e}", worst_far.0);
    assert!(worst_far.1 <= 1e-11, "{:e}", worst_far.1);
    assert!(worst_near <= 1e-6, "{worst_near:e}");
}
