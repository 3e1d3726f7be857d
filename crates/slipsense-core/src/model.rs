//! A fitted estimator exported for a sensor (`slipsense export`): its format, and the model
//! read in place from the bytes (in flash: `include_bytes!`, or a C array), without copying
//! or allocating.
//!
//! # Format, version 1
//! All integers are `u32` and all values floats of the width in the header, little-endian, with
//! no padding (values are decoded byte by byte, so the bytes need no alignment).
//!
//! | field | size | meaning |
//! |---|---|---|
//! | magic | 8 | `SLPSENSE` |
//! | version | u32 | [`FORMAT_VERSION`] (1) |
//! | width | u32 | bytes per float: 4 (`f32`) or 8 (`f64`) |
//! | kind | u32 | 1 ANN, 2 GBM, 3 RF |
//! | input set | u32 | the inputs, in the library's order: 0 `az`, 1 `ax,az`, 2 `ay,az`, 3 `ax,ay,az`, others [`Model::input_set`] |
//! | inputs | u32 | how many (`n`) |
//! | flags | u32 | bit 0: an input scaler follows; bit 1: a target scaler follows |
//! | input scaler | `2 n` floats | each input's training minimum, then each maximum: `(x - min) / (max - min)`, 0 for a constant input |
//! | target scaler | 2 floats | the training target's min and max: `y = v (max - min) + min` |
//! | body | | by kind, below |
//!
//! ANN body: `u32` layer count `L`, `L` layer sizes (`[n, hidden.., 1]`), `u32` weight count,
//! the weights in neuralnet's layout ([`crate::infer`]).
//!
//! GBM and RF body: `u32` cut rule (0: left when `x < cut`, gbm; 1: `x <= cut`,
//! randomForest), the initial value (GBM; 0 for RF), `u32` tree count `T`, `T + 1` `u32` node
//! offsets (tree `t` is nodes `off[t]..off[t + 1]`), then the nodes, each `u32` input, float
//! cut, `u32` left child, `u32` right child, float value (a leaf has both children 0).
//!
//! Nothing may follow the body.

use crate::infer::{self, CutRule, Forest, InferError, Node, Params};
use crate::Real;

/// The format's version: a file of another is refused ([`ModelError::Version`]).
pub const FORMAT_VERSION: u32 = 1;
/// The first 8 bytes.
pub const MAGIC: [u8; 8] = *b"SLPSENSE";

/// Why the bytes are not a model this build can use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelError {
    /// The bytes do not start with [`MAGIC`].
    Magic,
    /// Another format version.
    Version {
        /// The file's.
        found: u32,
    },
    /// Floats of another width than this build's.
    Width {
        /// The file's, bytes.
        found: u32,
        /// This build's.
        expected: u32,
    },
    /// An unknown model kind.
    Kind {
        /// The file's.
        found: u32,
    },
    /// The bytes end before `what`.
    Truncated {
        /// The field.
        what: &'static str,
    },
    /// A field that cannot be right.
    Malformed {
        /// What is wrong.
        what: &'static str,
    },
}

impl core::fmt::Display for ModelError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            ModelError::Magic => f.write_str("not an exported slipsense model (no SLPSENSE magic)"),
            ModelError::Version { found } => {
                write!(f, "exported model format version {found}, this build reads {FORMAT_VERSION}")
            }
            ModelError::Width { found, expected } => {
                write!(f, "exported model has {found}-byte floats, this build uses {expected}-byte floats")
            }
            ModelError::Kind { found } => write!(f, "unknown model kind {found}"),
            ModelError::Truncated { what } => write!(f, "exported model ends before its {what}"),
            ModelError::Malformed { what } => write!(f, "exported model: {what}"),
        }
    }
}

/// The model's regressor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A neural network ([`infer::ann`]).
    Ann,
    /// Gradient boosting ([`infer::gbm`]).
    Gbm,
    /// A random forest ([`infer::rf`]).
    Rf,
}

/// `n` floats stored little-endian.
#[derive(Debug, Clone, Copy)]
pub struct Le<'a, R> {
    bytes: &'a [u8],
    _r: core::marker::PhantomData<R>,
}

impl<R: Real> Params<R> for Le<'_, R> {
    fn len(&self) -> usize {
        self.bytes.len() / R::BYTES
    }
    #[inline]
    fn at(&self, i: usize) -> R {
        self.bytes.get(i * R::BYTES..(i + 1) * R::BYTES).map_or(R::NAN, R::from_le)
    }
}

/// `n` `u32`s stored little-endian, read as `usize`.
#[derive(Debug, Clone, Copy)]
pub struct LeU32<'a> {
    bytes: &'a [u8],
}

impl Params<usize> for LeU32<'_> {
    fn len(&self) -> usize {
        self.bytes.len() / 4
    }
    #[inline]
    fn at(&self, i: usize) -> usize {
        self.bytes
            .get(i * 4..i * 4 + 4)
            .and_then(|b| b.try_into().ok())
            .map_or(usize::MAX, |b| u32::from_le_bytes(b) as usize)
    }
}

#[derive(Debug, Clone, Copy)]
enum Body<'a, R> {
    Ann { layers: LeU32<'a>, weights: Le<'a, R> },
    Trees { rule: CutRule, init: R, offsets: LeU32<'a>, nodes: &'a [u8] },
}

/// An exported model, read in place.
#[derive(Debug, Clone, Copy)]
pub struct Model<'a, R> {
    kind: Kind,
    input_set: u32,
    n_inputs: usize,
    scaler: Option<(Le<'a, R>, Le<'a, R>)>,
    target: Option<(R, R)>,
    body: Body<'a, R>,
}

/// Reads fields in order, each length checked.
struct Cursor<'a> {
    b: &'a [u8],
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], ModelError> {
        if n > self.b.len() {
            return Err(ModelError::Truncated { what });
        }
        let (h, t) = self.b.split_at(n);
        self.b = t;
        Ok(h)
    }
    fn u32(&mut self, what: &'static str) -> Result<u32, ModelError> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn count(&mut self, what: &'static str) -> Result<usize, ModelError> {
        Ok(self.u32(what)? as usize)
    }
    fn floats<R: Real>(&mut self, n: usize, what: &'static str) -> Result<Le<'a, R>, ModelError> {
        let len = n.checked_mul(R::BYTES).ok_or(ModelError::Truncated { what })?;
        Ok(Le { bytes: self.take(len, what)?, _r: core::marker::PhantomData })
    }
    fn float<R: Real>(&mut self, what: &'static str) -> Result<R, ModelError> {
        Ok(R::from_le(self.take(R::BYTES, what)?))
    }
    fn u32s(&mut self, n: usize, what: &'static str) -> Result<LeU32<'a>, ModelError> {
        let len = n.checked_mul(4).ok_or(ModelError::Truncated { what })?;
        Ok(LeU32 { bytes: self.take(len, what)? })
    }
}

/// Bytes of one tree node of `R`.
const fn node_bytes<R: Real>() -> usize {
    12 + 2 * R::BYTES
}

impl<'a, R: Real> Model<'a, R> {
    /// Read a model from its bytes: every length and link is checked here, so that
    /// [`Model::predict`] only fails on its inputs.
    pub fn parse(bytes: &'a [u8]) -> Result<Model<'a, R>, ModelError> {
        let mut c = Cursor { b: bytes };
        if c.take(8, "magic").map_err(|_| ModelError::Magic)? != MAGIC {
            return Err(ModelError::Magic);
        }
        let version = c.u32("version")?;
        if version != FORMAT_VERSION {
            return Err(ModelError::Version { found: version });
        }
        let width = c.u32("width")?;
        if width as usize != R::BYTES {
            return Err(ModelError::Width { found: width, expected: R::BYTES as u32 });
        }
        let kind = match c.u32("kind")? {
            1 => Kind::Ann,
            2 => Kind::Gbm,
            3 => Kind::Rf,
            found => return Err(ModelError::Kind { found }),
        };
        let input_set = c.u32("input set")?;
        let n_inputs = c.count("input count")?;
        let flags = c.u32("flags")?;
        if flags & !3 != 0 {
            return Err(ModelError::Malformed { what: "unknown flags" });
        }
        let scaler = if flags & 1 != 0 {
            Some((c.floats(n_inputs, "input scaler")?, c.floats(n_inputs, "input scaler")?))
        } else {
            None
        };
        let target = if flags & 2 != 0 { Some((c.float("target scaler")?, c.float("target scaler")?)) } else { None };
        let body = match kind {
            Kind::Ann => {
                let n_layers = c.count("layer count")?;
                let layers = c.u32s(n_layers, "layer sizes")?;
                let n_w = c.count("weight count")?;
                let weights = c.floats(n_w, "weights")?;
                if n_layers < 2 || layers.at(0) != n_inputs || layers.at(n_layers - 1) != 1 {
                    return Err(ModelError::Malformed { what: "ANN layers are not [inputs, hidden.., 1]" });
                }
                if (0..n_layers).any(|l| layers.at(l) == 0) || infer::ann_weights(&layers) != Some(n_w) {
                    return Err(ModelError::Malformed { what: "ANN weight count does not match its layers" });
                }
                Body::Ann { layers, weights }
            }
            Kind::Gbm | Kind::Rf => {
                let rule = match c.u32("cut rule")? {
                    0 => CutRule::Less,
                    1 => CutRule::LessOrEqual,
                    _ => return Err(ModelError::Malformed { what: "unknown cut rule" }),
                };
                let init = c.float("initial value")?;
                let n_trees = c.count("tree count")?;
                let offsets = c.u32s(
                    n_trees.checked_add(1).ok_or(ModelError::Malformed { what: "tree count" })?,
                    "node offsets",
                )?;
                let n_nodes = offsets.at(n_trees);
                let len = n_nodes.checked_mul(node_bytes::<R>()).ok_or(ModelError::Truncated { what: "nodes" })?;
                let nodes = c.take(len, "nodes")?;
                let model = Body::Trees { rule, init, offsets, nodes };
                if n_trees == 0 || offsets.at(0) != 0 || (0..n_trees).any(|t| offsets.at(t + 1) <= offsets.at(t)) {
                    return Err(ModelError::Malformed { what: "node offsets" });
                }
                model
            }
        };
        if !c.b.is_empty() {
            return Err(ModelError::Malformed { what: "bytes after the body" });
        }
        let model = Model { kind, input_set, n_inputs, scaler, target, body };
        if let Body::Trees { .. } = body {
            // Every node's links and inputs are checked now, so that a walk cannot fail later.
            for t in 0..model.n_trees() {
                for i in 0.. {
                    let Some(n) = model.node(t, i) else { break };
                    let leaf = n.left == 0 && n.right == 0;
                    let size = model.tree_size(t);
                    let bad_link = |c: u32| c as usize <= i || c as usize >= size;
                    if !leaf && (bad_link(n.left) || bad_link(n.right) || n.feature as usize >= n_inputs) {
                        return Err(ModelError::Malformed { what: "tree node links" });
                    }
                }
            }
        }
        Ok(model)
    }

    /// The regressor.
    pub fn kind(&self) -> Kind {
        self.kind
    }

    /// The input set's number in the library's order (module doc).
    pub fn input_set(&self) -> u32 {
        self.input_set
    }

    /// How many inputs a revolution gives the model.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// The scratch [`Model::predict`] needs, values.
    pub fn scratch_len(&self) -> usize {
        self.n_inputs
            + match self.body {
                Body::Ann { layers, .. } => infer::ann_scratch(&layers),
                Body::Trees { .. } => 0,
            }
    }

    fn tree_size(&self, t: usize) -> usize {
        match self.body {
            Body::Trees { offsets, .. } => offsets.at(t + 1).saturating_sub(offsets.at(t)),
            Body::Ann { .. } => 0,
        }
    }

    /// The slip estimate of one revolution's raw inputs `x` (before scaling): scaled as the
    /// training rows were, the regressor, the target mapped back. `scratch` holds
    /// [`Model::scratch_len`] values.
    pub fn predict(&self, x: &[R], scratch: &mut [R]) -> Result<R, InferError> {
        let needed = self.scratch_len();
        if scratch.len() < needed {
            return Err(InferError::Scratch { needed, got: scratch.len() });
        }
        if x.len() != self.n_inputs {
            return Err(InferError::Inputs { expected: self.n_inputs, got: x.len() });
        }
        let (inputs, rest) = scratch.split_at_mut(self.n_inputs);
        match &self.scaler {
            Some((lo, hi)) => infer::min_max(lo, hi, x, inputs)?,
            None => inputs.copy_from_slice(x),
        }
        let v = match self.body {
            Body::Ann { layers, weights } => infer::ann(&layers, &weights, inputs, rest)?,
            Body::Trees { init, .. } => match self.kind {
                Kind::Gbm => infer::gbm(self, init, self.n_inputs, inputs)?,
                _ => infer::rf(self, self.n_inputs, inputs)?,
            },
        };
        Ok(match self.target {
            Some((lo, hi)) => v * (hi - lo) + lo,
            None => v,
        })
    }
}

impl<R: Real> Forest<R> for Model<'_, R> {
    fn n_trees(&self) -> usize {
        match self.body {
            Body::Trees { offsets, .. } => offsets.len().saturating_sub(1),
            Body::Ann { .. } => 0,
        }
    }

    fn rule(&self, _: usize) -> CutRule {
        match self.body {
            Body::Trees { rule, .. } => rule,
            Body::Ann { .. } => CutRule::Less,
        }
    }

    #[inline]
    fn node(&self, t: usize, i: usize) -> Option<Node<R>> {
        let Body::Trees { offsets, nodes, .. } = self.body else { return None };
        if t + 1 >= offsets.len() || i >= self.tree_size(t) {
            return None;
        }
        let w = node_bytes::<R>();
        let at = (offsets.at(t) + i).checked_mul(w)?;
        let b = nodes.get(at..at + w)?;
        let u = |k: usize| u32::from_le_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]);
        let f = R::BYTES;
        Some(Node {
            feature: u(0),
            threshold: R::from_le(&b[4..4 + f]),
            left: u(4 + f),
            right: u(8 + f),
            value: R::from_le(&b[12 + f..12 + 2 * f]),
        })
    }
}
