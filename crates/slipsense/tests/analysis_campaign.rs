//! Section III statements tested on the simulated paper campaign, through the pipeline.

use std::sync::OnceLock;

use slipsense::analysis::{self, CurveConfig};
use slipsense::campaign;
use slipsense::revolution::{Extraction, Features, PreprocessConfig};
use slipsense::samples::SampleSet;
use slipsense::sim::{self, Plan};

const SEED: u64 = 20_221_024;

struct Campaign {
    plan: Plan,
    set: SampleSet,
    features: Vec<Features>,
}

fn campaign() -> &'static Campaign {
    static C: OnceLock<Campaign> = OnceLock::new();
    C.get_or_init(|| {
        use rayon::prelude::*;
        let plan = Plan::paper();
        let cfg = PreprocessConfig::default();
        let items: Vec<campaign::Processed> = plan
            .runs()
            .par_iter()
            .enumerate()
            .map(|(i, spec)| {
                let run = sim::simulate_run(&plan, spec, i, SEED).unwrap();
                campaign::process(&run.recording, &campaign::meta_for_spec(spec), &cfg).unwrap()
            })
            .collect();
        let (set, features, _) = campaign::combine(items);
        Campaign { plan, set, features }
    })
}

/// Re-simulate one run of the campaign and pre-process it.
fn run(name: &str) -> (slipsense::recording::Recording, Extraction) {
    let c = campaign();
    let specs = c.plan.runs();
    let (i, spec) = specs.iter().enumerate().find(|(_, s)| s.name == name).unwrap();
    let r = sim::simulate_run(&c.plan, spec, i, SEED).unwrap();
    let ex = slipsense::revolution::preprocess(&r.recording, &campaign::meta_for_spec(spec), &PreprocessConfig::default()).unwrap();
    (r.recording, ex)
}

#[test]
fn explore() {
    let c = campaign();
    let zmin: Vec<f64> = c.features.iter().map(|f| f.z_min).collect();
    let zdiff: Vec<f64> = c.features.iter().map(|f| f.z_diff).collect();
    for f in analysis::condition_fits(&c.set, &zmin, -4.0, 4.0) {
        println!("z_min {:?}", f);
    }
    println!("sign {:?}", analysis::sign_agreement(&c.set, &zdiff, 0.01, |_| true));
    for s in analysis::saturation(&c.set, &zdiff) {
        println!("sat {:?}", s);
    }
    let (r, k) = analysis::pick_free_rolling(&c.set).unwrap();
    println!("free rolling {r} {k}");
    let (rec, ex) = run(&r);
    let pre = PreprocessConfig::default();
    let cc = analysis::revolution_curve(&rec, &ex, &pre, &CurveConfig::default(), k).unwrap().unwrap();
    println!("shape {:?} marks {:?} features {:?} B {} D {} peak {}", analysis::az_shape(&cc), cc.marks, cc.features, cc.b_deg, cc.d_deg, cc.deformation_peak_deg);
    for name in ["ds1_60kmh_4020n", "ds1_30kmh_4020n", "ds1_60kmh_2680n", "ds3_60kmh_4020n"] {
        let (rec, ex) = run(name);
        let curves = analysis::revolution_curves(&rec, &ex, &pre, &CurveConfig::default(), |_| true).unwrap();
        let offs = analysis::axle_offsets(&ex.samples, &ex.patches).unwrap();
        let d = analysis::deformation_comparison(&curves, Some(&offs)).unwrap();
        println!("{name} drive n {} slip {:.3} peak {:.3} det {:.3} off {:.3} mm {:.2} | brake n {} slip {:.3} peak {:.3} det {:.3} off {:.3} mm {:.2}",
            d.driving.n, d.driving.slip, d.driving.peak_deg, d.driving.peak_from_detected_deg, d.driving.centre_offset_deg, d.driving.peak_mm,
            d.braking.n, d.braking.slip, d.braking.peak_deg, d.braking.peak_from_detected_deg, d.braking.centre_offset_deg, d.braking.peak_mm);
        // window consistency
        let mut worst: f64 = 0.0;
        for (s, cv) in ex.samples.iter().filter(|s| curves.iter().any(|c| c.revolution == s.revolution)).zip(&curves) {
            for (i, a) in slipsense::samples::window_angles_deg().iter().enumerate() {
                worst = worst.max((cv.az_at(*a) - s.az[i]).abs());
            }
        }
        let fm: f64 = curves.iter().map(|c| (c.marks.z_min.value - c.features.z_min).abs().max((c.marks.z_lp.value - c.features.z_lp).abs()).max((c.marks.z_tp.value - c.features.z_tp).abs())).fold(0.0, f64::max);
        println!("  worst window diff {worst:.4} g, features diff {fm:.4}");
    }
}
