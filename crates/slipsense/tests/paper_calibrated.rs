//! Issue 20, Deliver 2: the paper's qualitative findings on the calibrated paper plan
//! (`Plan::paper`: IEPE chain, the rig as a Flat-Trac reports it, MF-Tyre's radius, the scatter on
//! the patch, the belt-rim torsional mode), and on its MEMS twin (`Plan::paper_mems`), measured
//! through the pipeline from the recordings:
//! - the revolution counts (1082, 666, 470);
//! - `|z_min|` larger at 60 than at 30 km/h, and smaller when braking than when driving;
//! - `z_diff` about linear on -4..8 %, then saturating (Data Sets 2 and 3);
//! - B and D near +-10 deg.

mod campaign_support;

use std::sync::OnceLock;

use campaign_support::median;
use slipsense::revolution::Extraction;
use slipsense::sim::{Plan, SimRun};

const SEED: u64 = 20_221_024;

struct Run {
    sim: SimRun,
    ex: Extraction,
}

fn simulate(plan: &Plan) -> Vec<Run> {
    campaign_support::campaign(plan, SEED).into_iter().map(|(sim, ex)| Run { sim, ex }).collect()
}

fn iepe() -> &'static [Run] {
    static RUNS: OnceLock<Vec<Run>> = OnceLock::new();
    RUNS.get_or_init(|| simulate(&Plan::paper()))
}

fn mems() -> &'static [Run] {
    static RUNS: OnceLock<Vec<Run>> = OnceLock::new();
    RUNS.get_or_init(|| simulate(&Plan::paper_mems()))
}

fn both() -> [(&'static str, &'static [Run]); 2] {
    [("IEPE", iepe()), ("MEMS", mems())]
}

/// (slip label, feature) of every revolution of the runs at `kmh` and `fz` in `datasets`.
fn points(
    runs: &[Run],
    datasets: &[u8],
    kmh: f64,
    fz: f64,
    f: impl Fn(&slipsense::revolution::Features) -> f64,
) -> Vec<(f64, f64)> {
    runs.iter()
        .filter(|r| datasets.contains(&r.sim.spec.dataset) && r.sim.spec.vx_kmh == kmh && r.sim.spec.fz_n == fz)
        .flat_map(|r| r.ex.samples.iter().zip(&r.ex.patches).map(|(s, p)| (s.slip.unwrap_or(f64::NAN), f(&p.features))))
        .collect()
}

/// The paper's counts per data set (on the MEMS twin, Data Set 3 within 2 of 470), and every run
/// within 2 revolutions of its truth file, Data Sets 1-2 exactly: beyond
/// the force peak at 60 km/h the torsional mode's limit cycle rings hard enough (tens of g at
/// 70 Hz) that the patch detection misses a revolution or finds one twice (issue 20's note).
#[test]
fn revolution_counts_are_the_papers_on_both_chains() {
    for (chain, runs) in both() {
        let mut counts = [0usize; 3];
        for r in runs {
            counts[usize::from(r.sim.spec.dataset) - 1] += r.ex.samples.len();
            let (n, t) = (r.ex.samples.len(), r.sim.truth.len());
            if n != t {
                println!("{chain} {}: {n} revolutions, {t} in the truth file", r.sim.spec.name);
            }
            assert!(
                n.abs_diff(t) <= 2 && (r.sim.spec.dataset == 3 || n == t),
                "{chain} {}: {n} vs {t}",
                r.sim.spec.name
            );
        }
        println!("{chain}: revolutions per data set {counts:?}");
        if chain == "IEPE" {
            // `--plan paper` itself: the paper's counts exactly
            assert_eq!(counts, [1082, 666, 470], "{chain}");
        } else {
            assert_eq!(counts[..2], [1082, 666], "{chain}");
            assert!(counts[2].abs_diff(470) <= 2, "{chain}: {counts:?}");
        }
    }
}

/// Data Set 1's steps: the median `|z_min|` per run and sign of slip. The dip deepens with
/// `Omega^2`, so with speed, and braking (`Omega` below the free-rolling speed) makes it shallower.
#[test]
fn z_min_grows_with_speed_and_shrinks_when_braking() {
    for (chain, runs) in both() {
        for fz in [2680.0, 4020.0, 5360.0] {
            let med = |kmh: f64, braking: bool| {
                let z: Vec<f64> = points(runs, &[1], kmh, fz, |f| f.z_min.abs())
                    .into_iter()
                    .filter(|(s, _)| (*s < -0.005) == braking && s.abs() > 0.005)
                    .map(|(_, z)| z)
                    .collect();
                median(&z)
            };
            let (s30d, s30b, s60d, s60b) = (med(30.0, false), med(30.0, true), med(60.0, false), med(60.0, true));
            println!(
                "{chain} {fz} N: |z_min| 30 km/h driving {s30d:.2} braking {s30b:.2}; 60 km/h {s60d:.2} / {s60b:.2} g"
            );
            assert!(s60d > s30d && s60b > s30b, "{chain} {fz} N: not larger at 60 km/h");
            assert!(s30b < s30d && s60b < s60d, "{chain} {fz} N: not smaller when braking");
        }
    }
}

/// Median of `z_diff` in slip bins `width` wide centred on `centres` (%).
fn binned(p: &[(f64, f64)], centres: &[f64], width: f64) -> Vec<f64> {
    centres
        .iter()
        .map(|c| {
            let z: Vec<f64> = p.iter().filter(|(s, _)| (100.0 * s - c).abs() <= 0.5 * width).map(|(_, z)| *z).collect();
            median(&z)
        })
        .collect()
}

/// Least-squares slope and the share of variance explained.
fn fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    (sxy / sxx, sxy * sxy / (sxx * syy))
}

/// `z_diff` against slip over Data Sets 2 and 3 (the sweeps): about linear on -4..8 % (2 % bins,
/// R² above 0.9), then saturating: beyond the force peak (12-28 %, one median over every
/// revolution there) it stays below half of the line's value at 20 %.
#[test]
fn z_diff_is_linear_on_minus_4_to_8_percent_then_saturates() {
    let lin: Vec<f64> = (-2..=4).map(|k| 2.0 * k as f64).collect();
    for (chain, runs) in both() {
        for kmh in [30.0, 60.0] {
            for fz in [2680.0, 4020.0, 5360.0] {
                let p = points(runs, &[2, 3], kmh, fz, |f| f.z_diff);
                let zl = binned(&p, &lin, 2.0);
                let (slope, r2) = fit(&lin, &zl);
                let intercept =
                    zl.iter().sum::<f64>() / zl.len() as f64 - slope * lin.iter().sum::<f64>() / lin.len() as f64;
                let beyond: Vec<f64> = p.iter().filter(|(s, _)| (0.12..=0.28).contains(s)).map(|(_, z)| *z).collect();
                let (z_sat, line_20) = (median(&beyond), intercept + 20.0 * slope);
                println!(
                    "{chain} {kmh} km/h {fz} N: z_diff slope {slope:.3} g/% (R² {r2:.3}) on -4..8 %; \
                     median over 12-28 % {z_sat:.2} g ({} revolutions), the line at 20 % {line_20:.2} g",
                    beyond.len()
                );
                assert!(slope > 0.0 && r2 > 0.9, "{chain} {kmh} {fz}: slope {slope}, R² {r2}");
                assert!(beyond.len() >= 10 && z_sat < 0.5 * line_20, "{chain} {kmh} {fz}: {z_sat} beyond the peak");
            }
        }
    }
}

/// The paper: B and D "approximately +-10 deg" from the centre: the mean measured half-width
/// `(D - B) / 2` at 4020 N within 7-12 deg, and B before, D after the centre in every revolution.
#[test]
fn b_and_d_are_near_plus_minus_10_deg() {
    for (chain, runs) in both() {
        let mut half = Vec::new();
        for r in runs.iter().filter(|r| r.sim.spec.fz_n == 4020.0) {
            for p in &r.ex.patches {
                assert!(p.b_deg < p.centre_deg && p.d_deg > p.centre_deg, "{chain} {}", r.sim.spec.name);
                half.push(0.5 * (p.d_deg - p.b_deg));
            }
        }
        let m = half.iter().sum::<f64>() / half.len() as f64;
        println!("{chain}: mean (D - B) / 2 at 4020 N {m:.2} deg");
        assert!((7.0..=12.0).contains(&m), "{chain}: {m}");
    }
}
