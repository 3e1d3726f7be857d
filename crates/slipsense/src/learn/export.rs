//! An estimator exported for a sensor: the ANN, GBM or RF with its scalers, in the core's
//! format ([`slipsense_core::model`], where the format is written out), as `f32` or `f64`, for
//! an MCU build to link (`include_bytes!`, or a C array) and read in place.
//!
//! What a sensor does not need stays in the model file: the training summary, the fit's
//! report, the spread model and the training domain. SVR is not exported (its prediction is
//! libsvm's C code, whose `exp` is the C library's).

use slipsense_core::model::{FORMAT_VERSION, MAGIC};

use super::model::Estimator;
use super::registry::Fitted;
use super::tree::{CutRule, Tree};
use super::LearnError;

/// The float width of an export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Float {
    /// 4-byte floats, for an MCU without a double-precision FPU.
    F32,
    /// 8-byte floats: the library's values exactly.
    F64,
}

struct Writer {
    out: Vec<u8>,
    float: Float,
}

impl Writer {
    fn u32(&mut self, v: usize) -> Result<(), LearnError> {
        let v = u32::try_from(v).map_err(|_| LearnError::Shape {
            what: "exported count (beyond u32)",
            expected: u32::MAX as usize,
            got: v,
        })?;
        self.out.extend_from_slice(&v.to_le_bytes());
        Ok(())
    }
    fn f(&mut self, v: f64) {
        match self.float {
            Float::F32 => self.out.extend_from_slice(&(v as f32).to_le_bytes()),
            Float::F64 => self.out.extend_from_slice(&v.to_le_bytes()),
        }
    }
}

/// The export of `est` with floats of width `float`. Errors: an SVR (not exported), or a model
/// too large for the format's `u32` counts.
pub fn export(est: &Estimator, float: Float) -> Result<Vec<u8>, LearnError> {
    let kind = match &est.fitted {
        Fitted::Ann(_) => 1,
        Fitted::Gbm(_) => 2,
        Fitted::Rf(_) => 3,
        _ => {
            return Err(LearnError::InvalidParameter {
                name: "regressor",
                value: est.hyperparameters.kind().name().to_string(),
                valid: "ann, gbm or rf (an SVR is not exported)",
            })
        }
    };
    let mut w = Writer { out: Vec::new(), float };
    w.out.extend_from_slice(&MAGIC);
    w.u32(FORMAT_VERSION as usize)?;
    w.u32(match float {
        Float::F32 => 4,
        Float::F64 => 8,
    })?;
    w.u32(kind)?;
    w.u32(est.inputs as usize)?;
    w.u32(est.inputs.n_inputs())?;
    w.u32(usize::from(est.scaler.is_some()) | (usize::from(est.target_scaler.is_some()) << 1))?;
    if let Some(s) = &est.scaler {
        s.min().iter().chain(s.max()).for_each(|&v| w.f(v));
    }
    if let Some(t) = &est.target_scaler {
        w.f(t.min());
        w.f(t.max());
    }
    match &est.fitted {
        Fitted::Ann(m) => {
            w.u32(m.layers().len())?;
            for &l in m.layers() {
                w.u32(l)?;
            }
            w.u32(m.weights().len())?;
            m.weights().iter().for_each(|&v| w.f(v));
        }
        Fitted::Gbm(m) => trees(&mut w, m.init(), m.trees())?,
        Fitted::Rf(m) => trees(&mut w, 0.0, m.trees())?,
        _ => {}
    }
    Ok(w.out)
}

fn trees(w: &mut Writer, init: f64, trees: &[Tree]) -> Result<(), LearnError> {
    let rule = trees.first().map_or(CutRule::Less, |t| t.rule);
    w.u32(match rule {
        CutRule::Less => 0,
        CutRule::LessOrEqual => 1,
    })?;
    w.f(init);
    w.u32(trees.len())?;
    let mut off = 0usize;
    w.u32(off)?;
    for t in trees {
        off += t.nodes.len();
        w.u32(off)?;
    }
    for n in trees.iter().flat_map(|t| &t.nodes) {
        w.u32(n.feature as usize)?;
        w.f(n.threshold);
        w.u32(n.left as usize)?;
        w.u32(n.right as usize)?;
        w.f(n.value);
    }
    Ok(())
}
