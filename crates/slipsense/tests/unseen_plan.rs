//! Issue 20, Deliver 3: `unseen` simulates its runs with the training campaign's chain, tire
//! and rig. `simulate` writes its plan beside the recordings, `preprocess` records it with the
//! samples (a CSV's `.plan.toml` sidecar, a Parquet key), and the unseen runs take every model
//! from it; measured on the simulated signal: an AC-coupled campaign's unseen runs are AC too.

use std::path::PathBuf;

use slipsense::eval::unseen;
use slipsense::pipeline::{self, Silent, Sources};
use slipsense::recording::Format;
use slipsense::revolution::PreprocessConfig;
use slipsense::samples::{plan_sidecar_path, SampleSet};
use slipsense::sim::{simulate_run, Coupling, Plan, PAPER_IEPE_PLAN_TOML};

/// The mean az of the first unseen run simulated on `base`, g: about 0 on an AC chain, about
/// `Omega^2 r` (above 40 g at 45 km/h) on a DC one.
fn mean_az(base: Option<&str>) -> f64 {
    let plan = unseen::plan_on(base).unwrap();
    let spec = &plan.runs()[0];
    let run = simulate_run(&plan, spec, 0, 1).unwrap();
    run.recording.az_g.iter().sum::<f64>() / run.recording.az_g.len() as f64
}

#[test]
fn unseen_runs_take_the_training_plans_models_and_keep_their_conditions() {
    let on = unseen::plan_on(Some(PAPER_IEPE_PLAN_TOML)).unwrap();
    assert_eq!(on.sensor.coupling, Coupling::Ac);
    assert_eq!(on.dataset, unseen::plan().unwrap().dataset, "the unseen conditions");
    let calibrated = unseen::plan_on(Some(slipsense::sim::PAPER_PLAN_TOML)).unwrap();
    assert_eq!((calibrated.tire.clone(), calibrated.rig.clone()), (Plan::paper().tire, Plan::paper().rig));
    let (ac, dc) = (mean_az(Some(PAPER_IEPE_PLAN_TOML)), mean_az(None));
    println!("unseen run mean az: on paper-iepe {ac:.3} g, on the defaults {dc:.2} g");
    assert!(ac.abs() < 1.0 && dc > 40.0, "{ac} {dc}");
    let bad = PAPER_IEPE_PLAN_TOML.replace("coupling = ", "noise_g = -1.0\ncoupling = ");
    let e = unseen::plan_on(Some(&bad)).unwrap_err().to_string();
    assert!(e.contains("sensor.noise_g"), "{e}");
}

#[test]
fn simulate_writes_its_plan_and_preprocess_records_it_in_csv_and_parquet() {
    let dir = tempfile::tempdir().unwrap();
    let plan = Plan::from_toml(
        "[sensor]\ncoupling = \"ac\"\n[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\n\
         revolutions_per_run = 12\nprogramme = { kind = \"constant\", slip = 0.02 }\n",
    )
    .unwrap();
    let camp = dir.path().join("camp");
    pipeline::simulate(&plan, 3, Format::Csv, &camp, &Silent).unwrap();
    let written = std::fs::read_to_string(camp.join("plan.toml")).unwrap();
    assert_eq!(Plan::from_toml(&written).unwrap(), plan, "the plan file is the plan");
    let cfg = PreprocessConfig::default();
    for name in ["s.csv", "s.parquet"] {
        let out = dir.path().join(name);
        pipeline::preprocess(
            std::slice::from_ref(&camp),
            &Sources::load(None, None).unwrap(),
            &cfg,
            &out,
            false,
            &Silent,
        )
        .unwrap();
        let set = SampleSet::read(&out).unwrap();
        assert_eq!(set.plan.as_deref(), Some(written.as_str()), "{name}");
        assert_eq!(unseen::plan_on(set.plan.as_deref()).unwrap().sensor.coupling, Coupling::Ac);
    }
    // samples without a plan leave no stale sidecar behind
    let csv = dir.path().join("s.csv");
    let mut set = SampleSet::read(&csv).unwrap();
    set.plan = None;
    set.write_csv(&csv).unwrap();
    assert!(!plan_sidecar_path(&csv).exists());
    assert_eq!(SampleSet::read(&csv).unwrap().plan, None);
    // recordings of two campaigns record no plan
    let mut dc = plan.clone();
    dc.sensor.coupling = Coupling::Dc;
    let other = dir.path().join("other");
    pipeline::simulate(&dc, 4, Format::Csv, &other, &Silent).unwrap();
    let both = dir.path().join("both.csv");
    let inputs: Vec<PathBuf> = vec![camp, other];
    pipeline::preprocess(&inputs, &Sources::load(None, None).unwrap(), &cfg, &both, false, &Silent).unwrap();
    assert_eq!(SampleSet::read(&both).unwrap().plan, None);
}
