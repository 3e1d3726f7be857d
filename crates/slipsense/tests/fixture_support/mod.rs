//! Shared by the integration tests: the regression fixture (`tests/data/regression_train.csv`,
//! 400 rows of 20 inputs and a target) as samples of data sets 1-3.

use std::path::Path;

use slipsense::samples::{Sample, SampleSet, N_ANGLES};

/// The regression fixture as samples of data sets 1-3 (az holds the 20 inputs).
pub fn samples() -> SampleSet {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/regression_train.csv");
    let text = std::fs::read_to_string(path).unwrap();
    let rows = text
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, line)| {
            let v: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
            Sample {
                run: format!("run{}", i % 6),
                dataset: Some(1 + (i % 3) as u8),
                revolution: i,
                t_s: i as f64 * 0.1,
                omega_rad_s: 50.0,
                vx_kmh: 60.0,
                fz_n: 4020.0,
                mu: None,
                slip: Some(v[N_ANGLES]),
                fx_n: None,
                ax: [0.0; N_ANGLES],
                ay: [0.0; N_ANGLES],
                az: std::array::from_fn(|k| v[k]),
                features: None,
            }
        })
        .collect();
    SampleSet { rows, preprocess: None, plan: None }
}
