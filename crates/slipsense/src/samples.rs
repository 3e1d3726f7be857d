//! Samples: one row per revolution (INTERFACES.md, "Samples"; METHOD.md §3.4-3.5).
//!
//! Each [`Sample`] holds the filtered accelerations at the 20 window angles
//! `-33.25, -29.75, ..., +33.25` deg around the contact-patch centre, per axis, and the labels
//! interpolated at the patch-centre time. An [`InputSet`] picks the axes a regressor sees.

/// The number of window angles per axis (METHOD.md §3.4).
pub const N_ANGLES: usize = 20;

/// The 20 centred window angles, deg: `-33.25 + 3.5 i`.
pub fn window_angles_deg() -> [f64; N_ANGLES] {
    std::array::from_fn(|i| -33.25 + 3.5 * i as f64)
}

/// One revolution's sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The run (recording) name.
    pub run: String,
    /// The paper's data set (1, 2, 3) from the manifest, if known.
    pub dataset: Option<u8>,
    /// The revolution's index within its run.
    pub revolution: usize,
    /// Time of the contact-patch centre, s.
    pub t_s: f64,
    /// Wheel angular speed over the revolution, rad/s.
    pub omega_rad_s: f64,
    /// The run's nominal belt speed, km/h.
    pub vx_kmh: f64,
    /// The run's nominal load, N.
    pub fz_n: f64,
    /// Rig slip ratio at the patch centre, if recorded.
    pub slip: Option<f64>,
    /// Rig longitudinal force at the patch centre, N, if recorded.
    pub fx_n: Option<f64>,
    /// Circumferential acceleration at the window angles, g (filtered, not normalised).
    pub ax: [f64; N_ANGLES],
    /// Lateral acceleration at the window angles, g.
    pub ay: [f64; N_ANGLES],
    /// Radial acceleration at the window angles, g.
    pub az: [f64; N_ANGLES],
}

/// Which axes a regressor reads (the paper's four input sets).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub enum InputSet {
    /// `az` only: 20 inputs.
    #[serde(rename = "az")]
    Az,
    /// `ax, az`: 40 inputs.
    #[serde(rename = "ax,az")]
    AxAz,
    /// `ay, az`: 40 inputs.
    #[serde(rename = "ay,az")]
    AyAz,
    /// `ax, ay, az`: 60 inputs.
    #[serde(rename = "ax,ay,az")]
    AxAyAz,
}

impl InputSet {
    /// All four, in the paper's Table II column order.
    pub const ALL: [InputSet; 4] = [InputSet::AxAyAz, InputSet::AxAz, InputSet::AyAz, InputSet::Az];

    /// The name used on the command line and in files: `az`, `ax,az`, `ay,az`, `ax,ay,az`.
    pub fn name(self) -> &'static str {
        match self {
            InputSet::Az => "az",
            InputSet::AxAz => "ax,az",
            InputSet::AyAz => "ay,az",
            InputSet::AxAyAz => "ax,ay,az",
        }
    }

    /// Parse a name as printed by [`InputSet::name`].
    pub fn parse(s: &str) -> Option<InputSet> {
        InputSet::ALL.into_iter().find(|i| i.name() == s.trim())
    }

    /// The axes, in column order.
    pub fn axes(self) -> &'static [Axis] {
        match self {
            InputSet::Az => &[Axis::Z],
            InputSet::AxAz => &[Axis::X, Axis::Z],
            InputSet::AyAz => &[Axis::Y, Axis::Z],
            InputSet::AxAyAz => &[Axis::X, Axis::Y, Axis::Z],
        }
    }

    /// The number of inputs: 20 per axis.
    pub fn n_inputs(self) -> usize {
        self.axes().len() * N_ANGLES
    }

    /// The input column names, e.g. `ax_00 .. ax_19, az_00 .. az_19`.
    pub fn columns(self) -> Vec<String> {
        self.axes()
            .iter()
            .flat_map(|a| (0..N_ANGLES).map(move |i| format!("{}_{i:02}", a.name())))
            .collect()
    }
}

/// One accelerometer axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// Circumferential.
    X,
    /// Lateral.
    Y,
    /// Radial.
    Z,
}

impl Axis {
    /// `ax`, `ay` or `az`.
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "ax",
            Axis::Y => "ay",
            Axis::Z => "az",
        }
    }
}

impl Sample {
    /// The window of one axis.
    pub fn window(&self, axis: Axis) -> &[f64; N_ANGLES] {
        match axis {
            Axis::X => &self.ax,
            Axis::Y => &self.ay,
            Axis::Z => &self.az,
        }
    }

    /// Append this sample's inputs for `inputs` to `out` (row-major feature vector).
    pub fn push_inputs(&self, inputs: InputSet, out: &mut Vec<f64>) {
        for &a in inputs.axes() {
            out.extend_from_slice(self.window(a));
        }
    }
}

/// A set of samples, e.g. one campaign's.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SampleSet {
    /// The rows, in run then revolution order.
    pub rows: Vec<Sample>,
}

impl SampleSet {
    /// The feature matrix for `inputs`, row-major, `rows.len() x inputs.n_inputs()`.
    pub fn matrix(&self, inputs: InputSet) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.rows.len() * inputs.n_inputs());
        for s in &self.rows {
            s.push_inputs(inputs, &mut out);
        }
        out
    }
}

/// Errors reading or writing samples.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A column the reader needs is absent.
    #[error("{path}: missing column {column}")]
    MissingColumn {
        /// The file.
        path: std::path::PathBuf,
        /// The column.
        column: String,
    },
    /// A cell does not parse.
    #[error("{path}: row {row}, column {column}: {what}")]
    BadValue {
        /// The file.
        path: std::path::PathBuf,
        /// The data row (1-based, after the header).
        row: usize,
        /// The column.
        column: String,
        /// What is wrong.
        what: String,
    },
    /// The file holds no rows.
    #[error("{path}: no samples")]
    Empty {
        /// The file.
        path: std::path::PathBuf,
    },
    /// Anything else wrong with the file's structure.
    #[error("{path}: {what}")]
    Malformed {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        what: String,
    },
}
