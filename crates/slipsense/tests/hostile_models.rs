//! Issue 10, causes 3 and 4: hand-edited or corrupt model files are refused when loaded, with an
//! error naming the place, instead of crashing `predict` or predicting NaN/inf with exit 0. Each
//! case edits one value of a real model file that `slipsense train` wrote (tests/data/hostile,
//! trained on `samples_53.parquet`, a samples file written with parquet 53.4).

use std::path::{Path, PathBuf};

use serde_json::{json, Value};
use slipsense::learn::model::Estimator;
use slipsense::learn::LearnError;
use slipsense::samples::SampleSet;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hostile").join(name)
}

fn model(kind: &str) -> Value {
    serde_json::from_slice(&std::fs::read(data(&format!("model_{kind}.json"))).unwrap()).unwrap()
}

fn load(v: &Value) -> Result<Estimator, LearnError> {
    Estimator::from_json(&serde_json::to_vec(v).unwrap(), Path::new("model.json"))
}

/// The first leaf of a tree (`[feature, cut, left, right, value]` with left == right == 0).
fn first_leaf(tree: &Value) -> usize {
    tree["nodes"].as_array().unwrap().iter().position(|n| n[2] == 0 && n[3] == 0).unwrap()
}

#[test]
fn unedited_models_load_and_predict_finite_values_on_samples_written_by_parquet_53() {
    let set = SampleSet::read(&data("samples_53.parquet")).unwrap();
    assert_eq!(set.rows.len(), 30);
    assert!(set.preprocess.is_some(), "slipsense.preprocess metadata read back");
    for kind in ["rf", "gbm", "ann", "svr"] {
        let est = load(&model(kind)).unwrap_or_else(|e| panic!("{kind}: {e}"));
        let pred = est.predict(&set).unwrap();
        assert!(pred.iter().all(|p| p.is_finite() && p.abs() < 1.0), "{kind}: {pred:?}");
    }
}

#[test]
fn edited_models_are_refused_naming_the_place() {
    type Edit = fn(&mut Value);
    let cases: Vec<(&str, Edit, &str)> = vec![
        ("rf", |m| m["fitted"]["rf"]["trees"] = json!([]), "rf: no trees"),
        (
            "rf",
            |m| m["fitted"]["rf"]["trees"][1]["nodes"][0][2] = json!(999),
            "rf tree 1 node 0: left child 999 out of range",
        ),
        (
            "rf",
            |m| {
                let k = first_leaf(&m["fitted"]["rf"]["trees"][0]);
                m["fitted"]["rf"]["trees"][0]["nodes"][k][4] = json!(1e308);
            },
            "value 1e308 beyond the bound +-1e6",
        ),
        (
            "gbm",
            |m| m["fitted"]["gbm"]["trees"][2]["nodes"][0][3] = json!(0),
            "gbm tree 2 node 0: right child 0 not after its parent (a cycle)",
        ),
        ("gbm", |m| m["fitted"]["gbm"]["init"] = json!(1e308), "gbm: init 1e308 beyond the bound"),
        ("gbm", |m| m["fitted"]["gbm"]["n_features"] = json!(21), "gbm: 21 inputs, the model file's input set has 20"),
        ("gbm", |m| m["spread"]["forest"]["trees"] = json!([]), "spread forest: no trees"),
        (
            "gbm",
            |m| m["scaler"]["min"][3] = json!(m["scaler"]["max"][3].as_f64().unwrap() + 1.0),
            "scaler column 3: min",
        ),
        ("ann", |m| m["fitted"]["ann"]["layers"] = json!([20, 0, 1]), "ann: layer 1 has 0 neurons"),
        ("ann", |m| m["fitted"]["ann"]["layers"] = json!([20, 1u64 << 62, 4, 1]), "the weight count overflows"),
        ("ann", |m| m["fitted"]["ann"]["layers"] = json!([20, 10, 1]), "need 221 weights, the file has 271"),
        ("ann", |m| m["fitted"]["ann"]["weights"][5] = json!(1e308), "ann: weight 5 1e308 beyond the bound"),
        ("ann", |m| m["target_scaler"]["max"] = json!(1e308), "target scaler: max 1e308 beyond the bound"),
        ("svr", |m| m["fitted"]["svr"]["params"]["gamma"] = json!(-1000.0), "svr: gamma -1000 must be finite and > 0"),
        ("svr", |m| m["fitted"]["svr"]["coef"][0] = json!(1e308), "svr: coefficient 0 1e308 beyond the bound"),
        ("svr", |m| m["fitted"]["svr"]["y_scale"] = json!(1e308), "svr: y_scale 1e308 beyond the bound"),
        ("svr", |m| m["fitted"]["svr"]["x_scale"][2] = json!(0.0), "svr: input scale 2 must be finite and > 0"),
        ("svr", |m| m["training"]["slip_min"] = json!(1.0), "training: slip range"),
    ];
    for (kind, edit, want) in cases {
        let mut m = model(kind);
        edit(&mut m);
        let text = match load(&m) {
            Err(e @ LearnError::InvalidModel { .. }) => e.to_string(),
            other => panic!("{kind} {want}: {other:?}"),
        };
        assert!(text.starts_with("model.json: ") && text.contains(want), "{kind}: {text}");
        assert!(!text.contains('\n') && text.len() < 200, "{text}");
    }
}

/// A constant training column has `min == max`, which `scale.rs` documents as valid.
#[test]
fn a_constant_scaler_column_is_valid() {
    let mut m = model("gbm");
    m["scaler"]["min"][3] = m["scaler"]["max"][3].clone();
    let est = load(&m).unwrap();
    let set = SampleSet::read(&data("samples_53.parquet")).unwrap();
    assert!(est.predict(&set).unwrap().iter().all(|p| p.is_finite()));
}
