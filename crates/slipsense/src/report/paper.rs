//! The paper's published numbers, carried as constants so that our results can be shown beside
//! them. They are never used as our output.
//!
//! Source: Xu, Tang, Askari, Zhou, Khajepour, *A Direct Slip Ratio Estimation Method based on an
//! Intelligent Tire and Machine Learning*, Table II ("Summary of test results based on different
//! ML algorithms", testing data sets NRMS errors, %, 70/30 split), transcribed in
//! `shared/reference/paper_table2.csv`; and section V.B (10-fold CV: the best mean, ANN with the
//! `az` input, 4.88 %).

use crate::learn::model::RegressorKind;
use crate::samples::InputSet;

/// The paper's Table II: (data set, regressor, [ax,ay,az; ax,az; ay,az; az]) test NRMS, %.
pub const TABLE2: [(u8, RegressorKind, [f64; 4]); 16] = [
    (1, RegressorKind::Ann, [2.62, 3.13, 2.77, 2.17]),
    (1, RegressorKind::Gbm, [4.60, 3.31, 3.98, 3.02]),
    (1, RegressorKind::Rf, [3.47, 2.60, 3.22, 2.27]),
    (1, RegressorKind::Svr, [4.83, 3.73, 3.87, 3.04]),
    (2, RegressorKind::Ann, [3.56, 2.78, 3.56, 3.87]),
    (2, RegressorKind::Gbm, [6.86, 5.62, 6.63, 5.42]),
    (2, RegressorKind::Rf, [6.75, 6.17, 7.58, 5.41]),
    (2, RegressorKind::Svr, [5.46, 4.50, 4.48, 3.18]),
    (3, RegressorKind::Ann, [11.08, 10.16, 9.59, 9.27]),
    (3, RegressorKind::Gbm, [14.06, 12.58, 15.21, 12.76]),
    (3, RegressorKind::Rf, [15.37, 14.25, 16.64, 13.41]),
    (3, RegressorKind::Svr, [19.61, 17.02, 16.27, 12.95]),
    (4, RegressorKind::Ann, [10.21, 5.61, 7.64, 6.01]),
    (4, RegressorKind::Gbm, [6.30, 5.36, 6.39, 5.58]),
    (4, RegressorKind::Rf, [7.81, 7.19, 7.45, 6.89]),
    (4, RegressorKind::Svr, [12.36, 10.76, 9.32, 7.30]),
];

/// The paper's best 10-fold CV mean NRMS, % (section V.B): ANN with the `az` input.
pub const CV10_BEST_MEAN: (RegressorKind, InputSet, f64) = (RegressorKind::Ann, InputSet::Az, 4.88);

/// The paper's Table II value for one cell.
pub fn table2(dataset: u8, regressor: RegressorKind, inputs: InputSet) -> Option<f64> {
    let col = InputSet::ALL.iter().position(|&i| i == inputs)?;
    TABLE2.iter().find(|(d, r, _)| *d == dataset && *r == regressor).map(|(_, _, v)| v[col])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The constants equal the transcription checked against the LaTeX source.
    #[test]
    fn constants_match_the_transcribed_table() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/reference/paper_table2.csv");
        let Ok(text) = std::fs::read_to_string(path) else {
            return; // ../shared is absent outside the workplace; the constants stand alone.
        };
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let mut n = 0;
        for line in lines.filter(|l| !l.trim().is_empty()) {
            let f: Vec<&str> = line.split(',').collect();
            let d: u8 = f[0].parse().unwrap();
            let r = RegressorKind::parse(f[1]).unwrap();
            for (j, name) in header.iter().enumerate().skip(2) {
                let inputs = InputSet::parse(&name.replace('_', ",")).unwrap();
                let v: f64 = f[j].parse().unwrap();
                assert_eq!(table2(d, r, inputs), Some(v), "{line}");
                n += 1;
            }
        }
        assert_eq!(n, 64);
    }
}
