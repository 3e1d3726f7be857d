//! Issue 10, cause 5: samples with impossible slip labels are refused before any fit, naming the
//! row, instead of training a model that cannot be loaded (`"init": null` after 1e308 on every row).
//! Issue 18: a slip above 10 (1e19) is refused too.

use std::path::Path;

use slipsense::learn::model::{Estimator, Hyperparameters, RegressorKind};
use slipsense::learn::LearnError;
use slipsense::samples::{InputSet, SampleSet};

fn samples() -> SampleSet {
    SampleSet::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hostile/samples_53.parquet")).unwrap()
}

fn fit(set: &SampleSet, kind: RegressorKind) -> Result<Estimator, LearnError> {
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    let mut hp = Hyperparameters::paper(kind);
    hp.set("trees", "3").or_else(|_| hp.set("stepmax", "20")).or_else(|_| hp.set("cost", "1")).unwrap();
    Estimator::fit(set, &rows, &hp, InputSet::Az, 1)
}

#[test]
fn plausible_labels_fit() {
    for kind in [RegressorKind::Rf, RegressorKind::Gbm] {
        assert!(fit(&samples(), kind).is_ok());
    }
}

#[test]
fn slip_1e308_on_every_row_is_refused_for_every_regressor() {
    let mut set = samples();
    for s in &mut set.rows {
        s.slip = Some(1e308);
    }
    for kind in [RegressorKind::Rf, RegressorKind::Gbm, RegressorKind::Ann, RegressorKind::Svr] {
        let e = fit(&set, kind).unwrap_err().to_string();
        assert!(e.contains("row 1: 1e308 is above 10") && e.contains("nothing was fitted"), "{kind:?}: {e}");
        assert!(e.len() < 200, "{e}");
    }
}

#[test]
fn a_slip_below_minus_one_is_refused_naming_its_row() {
    let mut set = samples();
    set.rows[17].slip = Some(-1.5);
    let e = fit(&set, RegressorKind::Rf).unwrap_err().to_string();
    // rows count from 1, as a samples file's data rows (and the missing-column error) do
    assert!(e.contains("row 18: -1.5 is below -1"), "{e}");
    // -1 itself (a locked wheel) is a slip
    set.rows[17].slip = Some(-1.0);
    assert!(fit(&set, RegressorKind::Rf).is_ok());
}

#[test]
fn a_slip_above_ten_is_refused_naming_its_row_and_ten_itself_fits() {
    let mut set = samples();
    set.rows[4].slip = Some(1e19);
    let e = fit(&set, RegressorKind::Rf).unwrap_err().to_string();
    assert!(e.contains("row 5: 1e19 is above 10") && e.contains("nothing was fitted"), "{e}");
    set.rows[4].slip = Some(10.000001);
    assert!(fit(&set, RegressorKind::Rf).unwrap_err().to_string().contains("row 5: 10.000001 is above 10"));
    set.rows[4].slip = Some(10.0);
    assert!(fit(&set, RegressorKind::Rf).is_ok());
}
