//! Samples: one row per revolution (INTERFACES.md, "Samples"; METHOD.md §3.4-3.5).
//!
//! Each [`Sample`] holds the filtered accelerations at the 20 window angles around the
//! contact-patch centre, per axis (by default `-33.25, -29.75, ..., +33.25` deg; the angles are
//! those of the [`PreprocessConfig`] that made the samples, [`SampleSet::window_angles_deg`]), and
//! the labels interpolated at the patch-centre time. An [`InputSet`] picks the axes a regressor
//! sees.
//!
//! A [`SampleSet`] records the config that made it ([`SampleSet::preprocess`]): a CSV file carries
//! it in the sidecar `SAMPLES.csv.json`, a Parquet file in its key-value metadata
//! ([`crate::config`]).

use crate::config::PreprocessConfig;

/// The number of window angles per axis (METHOD.md §3.4).
pub const N_ANGLES: usize = 20;

/// The [`N_ANGLES`] window angles of a window of half-width `half_deg` (the setting
/// `window_half_deg`), deg: `-h + (i + 1/2) * 2h/20`, the centres of 20 equal intervals. They
/// name the sample columns `ax_i`, `ay_i`, `az_i`.
pub fn window_angles(half_deg: f64) -> [f64; N_ANGLES] {
    let step = 2.0 * half_deg / N_ANGLES as f64;
    std::array::from_fn(|i| -half_deg + (i as f64 + 0.5) * step)
}

/// Scalar features of a revolution's `az` window (paper section III; METHOD.md §7): the core's
/// ([`slipsense_core::window::Features`]), in `f64`.
pub type Features = slipsense_core::window::Features<f64>;

/// One revolution's sample (`Default`: an empty row, all zeros, to be filled).
#[derive(Debug, Clone, PartialEq, Default)]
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
    /// The run's nominal belt speed, km/h; NaN when unknown (road data without `--vx`).
    pub vx_kmh: f64,
    /// The run's nominal load, N; NaN when unknown.
    pub fz_n: f64,
    /// The belt's friction level as the rig reported it (manifest `mu`); `None`: not reported.
    /// A samples file has its `mu` column only when some row knows it, so that a campaign
    /// without it writes the file it always did.
    pub mu: Option<f64>,
    /// Rig slip ratio at the patch centre, if recorded.
    pub slip: Option<f64>,
    /// Rig longitudinal force at the patch centre, N, if recorded.
    pub fx_n: Option<f64>,
    /// Circumferential acceleration at the window angles, g (filtered, not normalised); NaN
    /// from a recording without `ax_g`.
    pub ax: [f64; N_ANGLES],
    /// Lateral acceleration at the window angles, g; NaN from a recording without `ay_g`.
    pub ay: [f64; N_ANGLES],
    /// Radial acceleration at the window angles, g.
    pub az: [f64; N_ANGLES],
    /// The scalar features of the window (paper section III), where known: always from
    /// pre-processing, from a samples file only when it has the `--features` columns.
    pub features: Option<Features>,
}

/// What a regressor reads: the paper's four input sets (windows of one or more axes) and the
/// input sets beyond the paper (METHOD.md §7), named on the command line by [`InputSet::name`].
///
/// The sets beyond the paper aim at speed invariance. Away from the patch `az` reads
/// `Omega^2 r_l`, and in the simulator the deformation accelerations scale with `Omega^2` too,
/// so a window divided by its away-from-patch level ([`Sample::level_g`]) keeps the patch's shape
/// and drops the speed. `omega` alone is the leak detector: at a fixed belt speed it gives the
/// slip through `Omega = Vx (1 + kappa) / Re` without reading the contact patch at all.
///
/// `az/level` needs a DC-coupled chain: an AC-coupled (IEPE) sensor removes the level it
/// divides by, and such samples are refused for it ([`Sample::level_fault`]). The `/omega2` sets
/// need no DC level on either chain: each window less its own away-from-patch level (a
/// difference, which the coupling leaves alone), divided by `Omega^2 r_n / g` with `Omega` the
/// revolution's own rate (`omega_rad_s`, from its period) and `r_n` = [`NOMINAL_LINER_RADIUS_M`]:
/// about -1 at a DC patch centre.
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
    /// **[beyond]** `omega_rad_s` alone: 1 input (the leak detector).
    #[serde(rename = "omega")]
    Omega,
    /// **[beyond]** the `az` window divided by its away-from-patch level: 20 inputs.
    #[serde(rename = "az/level")]
    AzLevel,
    /// **[beyond]** the `ax` and `az` windows, each divided by the `az` level: 40 inputs.
    #[serde(rename = "ax,az/level")]
    AxAzLevel,
    /// **[beyond]** `az/level` and `omega_rad_s` as an explicit input: 21 inputs.
    #[serde(rename = "az/level,omega")]
    AzLevelOmega,
    /// **[beyond]** the scalar features `z_diff/level`, `z_min/level`, `patch_deg` and `patch_s`:
    /// 4 inputs (needs the `--features` columns).
    #[serde(rename = "features")]
    Features,
    /// **[beyond]** `features` and `omega_rad_s`: 5 inputs.
    #[serde(rename = "features,omega")]
    FeaturesOmega,
    /// **\[beyond\]** the `az` window less its away level, over `Omega^2 r_n / g`: 20 inputs, on
    /// either sensor chain.
    #[serde(rename = "az-level/omega2")]
    AzOmega2,
    /// **\[beyond\]** the `ax` and `az` windows, each less its own away level, over
    /// `Omega^2 r_n / g`: 40 inputs, on either sensor chain.
    #[serde(rename = "ax,az-level/omega2")]
    AxAzOmega2,
    /// **\[beyond\]** `z_diff`, `z_min - level` (each over `Omega^2 r_n / g`) and `patch_deg`: 3
    /// inputs, on either chain (needs the `--features` columns). Not `patch_s`, the patch's
    /// length in time: at a given angle it is `1/Omega`, the `omega` leak.
    #[serde(rename = "features/omega2")]
    FeaturesOmega2,
}

/// One block of a regressor's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InputPart {
    /// The 20 window values of an axis, g.
    Window(Axis),
    /// The 20 window values of an axis divided by the `az` away-from-patch level.
    Leveled(Axis),
    /// `omega_rad_s`.
    Omega,
    /// `z_diff / level`, `z_min / level`, `patch_deg`, `patch_s` (the `--features` columns).
    Features,
    /// The 20 window values of an axis less the axis's own away level, over `Omega^2 r_n / g`.
    PerOmega2(Axis),
    /// `z_diff`, `z_min - level` over `Omega^2 r_n / g`, `patch_deg`.
    FeaturesOmega2,
}

/// The input names of [`InputPart::Features`].
pub const FEATURE_INPUTS: [&str; 4] = ["z_diff/level", "z_min/level", "patch_deg", "patch_s"];
/// The input names of [`InputPart::FeaturesOmega2`].
pub const FEATURE_OMEGA2_INPUTS: [&str; 3] = ["z_diff/omega2", "z_min-level/omega2", "patch_deg"];

/// The liner radius, m, that the `/omega2` input sets and the `az/level` check take: the
/// paper's 215/55R17 (SIMULATOR.md). The check's band of 0.5-1.5 times `Omega^2 r_n` accepts
/// liners of 0.16-0.48 m; a constant factor does not change what a regressor learns.
pub const NOMINAL_LINER_RADIUS_M: f64 = 0.32;

/// The band of `level / (Omega^2 r_n / g)` that `az/level` accepts ([`Sample::level_fault`]).
pub const LEVEL_BAND: (f64, f64) = (0.5, 1.5);

impl InputSet {
    /// The paper's four, in its Table II column order (what `table2` and `cv10` run by default).
    pub const ALL: [InputSet; 4] = [InputSet::AxAyAz, InputSet::AxAz, InputSet::AyAz, InputSet::Az];

    /// The input sets beyond the paper, `omega` first.
    pub const BEYOND: [InputSet; 9] = [
        InputSet::Omega,
        InputSet::AzLevel,
        InputSet::AxAzLevel,
        InputSet::AzLevelOmega,
        InputSet::Features,
        InputSet::FeaturesOmega,
        InputSet::AzOmega2,
        InputSet::AxAzOmega2,
        InputSet::FeaturesOmega2,
    ];

    /// Every input set: the paper's four, then those beyond it.
    pub const EVERY: [InputSet; 13] = [
        InputSet::AxAyAz,
        InputSet::AxAz,
        InputSet::AyAz,
        InputSet::Az,
        InputSet::Omega,
        InputSet::AzLevel,
        InputSet::AxAzLevel,
        InputSet::AzLevelOmega,
        InputSet::Features,
        InputSet::FeaturesOmega,
        InputSet::AzOmega2,
        InputSet::AxAzOmega2,
        InputSet::FeaturesOmega2,
    ];

    /// The name used on the command line and in files: `az`, `ax,az`, `ay,az`, `ax,ay,az`,
    /// `omega`, `az/level`, `ax,az/level`, `az/level,omega`, `features`, `features,omega`,
    /// `az-level/omega2`, `ax,az-level/omega2`, `features/omega2`.
    pub fn name(self) -> &'static str {
        match self {
            InputSet::Az => "az",
            InputSet::AxAz => "ax,az",
            InputSet::AyAz => "ay,az",
            InputSet::AxAyAz => "ax,ay,az",
            InputSet::Omega => "omega",
            InputSet::AzLevel => "az/level",
            InputSet::AxAzLevel => "ax,az/level",
            InputSet::AzLevelOmega => "az/level,omega",
            InputSet::Features => "features",
            InputSet::FeaturesOmega => "features,omega",
            InputSet::AzOmega2 => "az-level/omega2",
            InputSet::AxAzOmega2 => "ax,az-level/omega2",
            InputSet::FeaturesOmega2 => "features/omega2",
        }
    }

    /// Parse a name as printed by [`InputSet::name`].
    pub fn parse(s: &str) -> Option<InputSet> {
        InputSet::EVERY.into_iter().find(|i| i.name() == s.trim())
    }

    /// Whether this is one of the paper's four.
    pub fn is_paper(self) -> bool {
        InputSet::ALL.contains(&self)
    }

    /// The blocks of inputs, in column order.
    pub fn parts(self) -> &'static [InputPart] {
        use InputPart::{Features, FeaturesOmega2, Leveled, Omega, PerOmega2, Window};
        match self {
            InputSet::Az => &[Window(Axis::Z)],
            InputSet::AxAz => &[Window(Axis::X), Window(Axis::Z)],
            InputSet::AyAz => &[Window(Axis::Y), Window(Axis::Z)],
            InputSet::AxAyAz => &[Window(Axis::X), Window(Axis::Y), Window(Axis::Z)],
            InputSet::Omega => &[Omega],
            InputSet::AzLevel => &[Leveled(Axis::Z)],
            InputSet::AxAzLevel => &[Leveled(Axis::X), Leveled(Axis::Z)],
            InputSet::AzLevelOmega => &[Leveled(Axis::Z), Omega],
            InputSet::Features => &[Features],
            InputSet::FeaturesOmega => &[Features, Omega],
            InputSet::AzOmega2 => &[PerOmega2(Axis::Z)],
            InputSet::AxAzOmega2 => &[PerOmega2(Axis::X), PerOmega2(Axis::Z)],
            InputSet::FeaturesOmega2 => &[FeaturesOmega2],
        }
    }

    /// The window axes read raw (the paper's input sets; empty for the others).
    pub fn axes(self) -> Vec<Axis> {
        self.parts()
            .iter()
            .filter_map(|p| match p {
                InputPart::Window(a) => Some(*a),
                _ => None,
            })
            .collect()
    }

    /// Whether the inputs read the window of `axis`, raw or levelled (a recording without that
    /// channel cannot feed them).
    pub fn reads_axis(self, axis: Axis) -> bool {
        self.parts()
            .iter()
            .any(|p| matches!(p, InputPart::Window(a) | InputPart::Leveled(a) | InputPart::PerOmega2(a) if *a == axis))
    }

    /// Whether the inputs divide by the `az` window's away level (`az/level` and the sets
    /// built on it), which only a DC-coupled chain keeps.
    pub fn reads_level(self) -> bool {
        self.parts().iter().any(|p| matches!(p, InputPart::Leveled(_) | InputPart::Features))
    }

    /// The number of inputs.
    pub fn n_inputs(self) -> usize {
        self.parts()
            .iter()
            .map(|p| match p {
                InputPart::Window(_) | InputPart::Leveled(_) | InputPart::PerOmega2(_) => N_ANGLES,
                InputPart::Omega => 1,
                InputPart::Features => FEATURE_INPUTS.len(),
                InputPart::FeaturesOmega2 => FEATURE_OMEGA2_INPUTS.len(),
            })
            .sum()
    }

    /// The input column names, e.g. `ax_00 .. ax_19, az_00 .. az_19`; `az_00/level ..` for a
    /// levelled window, `omega_rad_s`, and [`FEATURE_INPUTS`].
    pub fn columns(self) -> Vec<String> {
        let mut out = Vec::with_capacity(self.n_inputs());
        for p in self.parts() {
            match p {
                InputPart::Window(a) => out.extend((0..N_ANGLES).map(|i| format!("{}_{i:02}", a.name()))),
                InputPart::Leveled(a) => out.extend((0..N_ANGLES).map(|i| format!("{}_{i:02}/level", a.name()))),
                InputPart::Omega => out.push("omega_rad_s".to_string()),
                InputPart::Features => out.extend(FEATURE_INPUTS.iter().map(|s| s.to_string())),
                InputPart::PerOmega2(a) => {
                    out.extend((0..N_ANGLES).map(|i| format!("{}_{i:02}-level/omega2", a.name())))
                }
                InputPart::FeaturesOmega2 => out.extend(FEATURE_OMEGA2_INPUTS.iter().map(|s| s.to_string())),
            }
        }
        out
    }

    /// The samples-file columns this input set reads beyond the 60 window values, which a samples
    /// file may lack: the `--features` columns it needs.
    pub fn needs_features(self) -> &'static [&'static str] {
        if self.parts().contains(&InputPart::Features) {
            &["z_min", "z_diff", "patch_deg", "patch_s"]
        } else if self.parts().contains(&InputPart::FeaturesOmega2) {
            &["z_min", "z_diff", "patch_deg"]
        } else {
            &[]
        }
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

    /// The away-from-patch level of the `az` window, g: the mean of its two outermost values on
    /// each side (±33.25° and ±29.75°, beyond the patch and most of its bending zone), which
    /// reads about `Omega^2 r_l / g` (SIMULATOR.md, "Accelerations").
    pub fn level_g(&self) -> f64 {
        self.away_g(Axis::Z)
    }

    /// The away-from-patch level of one axis's window, g, as [`Sample::level_g`] for `az`.
    pub fn away_g(&self, axis: Axis) -> f64 {
        let (w, n) = (self.window(axis), N_ANGLES);
        0.25 * (w[0] + w[1] + w[n - 2] + w[n - 1])
    }

    /// `Omega^2 r_n / g`, g: the centripetal level a DC-coupled `az` reads away from the patch
    /// at this revolution's rate, for a liner of [`NOMINAL_LINER_RADIUS_M`].
    pub fn centripetal_g(&self) -> f64 {
        self.omega_rad_s * self.omega_rad_s * NOMINAL_LINER_RADIUS_M / crate::G
    }

    /// `Some((level, Omega^2 r_n / g))` when the `az` window's away level is not the physical
    /// one: outside [`LEVEL_BAND`] times the centripetal level at the revolution's rate (an
    /// AC-coupled chain reads a few g there; a DC one about the centripetal level).
    pub fn level_fault(&self) -> Option<(f64, f64)> {
        let (level, want) = (self.level_g(), self.centripetal_g());
        let ratio = level / want;
        (!(ratio >= LEVEL_BAND.0 && ratio <= LEVEL_BAND.1)).then_some((level, want))
    }

    /// Append this sample's inputs for `inputs` to `out` (row-major feature vector). A feature
    /// the sample lacks is appended as NaN (the caller names the missing column).
    pub fn push_inputs(&self, inputs: InputSet, out: &mut Vec<f64>) {
        for p in inputs.parts() {
            match *p {
                InputPart::Window(a) => out.extend_from_slice(self.window(a)),
                InputPart::Leveled(a) => {
                    let level = self.level_g();
                    out.extend(self.window(a).iter().map(|v| v / level));
                }
                InputPart::Omega => out.push(self.omega_rad_s),
                InputPart::Features => {
                    let level = self.level_g();
                    match &self.features {
                        Some(f) => out.extend([f.z_diff / level, f.z_min / level, f.patch_deg, f.patch_s]),
                        None => out.extend([f64::NAN; FEATURE_INPUTS.len()]),
                    }
                }
                InputPart::PerOmega2(a) => {
                    let (away, c) = (self.away_g(a), self.centripetal_g());
                    out.extend(self.window(a).iter().map(|v| (v - away) / c));
                }
                InputPart::FeaturesOmega2 => {
                    let (level, c) = (self.level_g(), self.centripetal_g());
                    match &self.features {
                        Some(f) => out.extend([f.z_diff / c, (f.z_min - level) / c, f.patch_deg]),
                        None => out.extend([f64::NAN; FEATURE_OMEGA2_INPUTS.len()]),
                    }
                }
            }
        }
    }

    /// The first samples-file column that `inputs` needs and this sample lacks (NaN or absent).
    pub fn missing_column(&self, inputs: InputSet) -> Option<&'static str> {
        let f = self.features.as_ref();
        inputs.needs_features().iter().copied().find(|&c| {
            let v = match c {
                "z_min" => f.map(|f| f.z_min),
                "z_diff" => f.map(|f| f.z_diff),
                "patch_deg" => f.map(|f| f.patch_deg),
                _ => f.map(|f| f.patch_s),
            };
            !v.is_some_and(f64::is_finite)
        })
    }
}

/// A set of samples, e.g. one campaign's.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SampleSet {
    /// The rows, in run then revolution order.
    pub rows: Vec<Sample>,
    /// The pre-processing config that made the rows. `None` for a samples file written before
    /// samples recorded it (a CSV without a sidecar, a Parquet file without the metadata key),
    /// which means the defaults ([`SampleSet::preprocess_config`]).
    pub preprocess: Option<PreprocessConfig>,
    /// The simulation plan (TOML) whose campaign the rows came from, when `simulate` made it:
    /// the `unseen` protocol simulates its runs on this plan's chain, tire and rig. Beside a CSV
    /// in `SAMPLES.csv.plan.toml` ([`plan_sidecar_path`]), in Parquet under [`PARQUET_PLAN_KEY`].
    pub plan: Option<String>,
}

/// The Parquet key-value metadata key of the simulation plan ([`SampleSet::plan`]).
pub const PARQUET_PLAN_KEY: &str = "slipsense.plan";

/// The plan sidecar of a samples CSV: `SAMPLES.csv` -> `SAMPLES.csv.plan.toml`.
pub fn plan_sidecar_path(samples_csv: &Path) -> std::path::PathBuf {
    let mut s = samples_csv.as_os_str().to_os_string();
    s.push(".plan.toml");
    s.into()
}

impl SampleSet {
    /// Samples made with `cfg`.
    pub fn new(rows: Vec<Sample>, cfg: PreprocessConfig) -> SampleSet {
        SampleSet { rows, preprocess: Some(cfg), plan: None }
    }

    /// The config that made the rows: the recorded one, else the defaults.
    pub fn preprocess_config(&self) -> PreprocessConfig {
        self.preprocess.clone().unwrap_or_default()
    }

    /// The 20 window angles of the rows, deg, from the config that made them.
    pub fn window_angles_deg(&self) -> [f64; N_ANGLES] {
        let h = self.preprocess.as_ref().map_or(PreprocessConfig::default().window_half_deg, |c| c.window_half_deg);
        window_angles(h)
    }

    /// The feature matrix for `inputs`, row-major, `rows.len() x inputs.n_inputs()`.
    pub fn matrix(&self, inputs: InputSet) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.rows.len() * inputs.n_inputs());
        for s in &self.rows {
            s.push_inputs(inputs, &mut out);
        }
        out
    }

    /// Check the slip labels of samples read from `path` before they are fitted or scored
    /// (`train`, `evaluate`): a label outside [`SLIP_MIN`] to [`SLIP_MAX`] is an error naming
    /// `path`, the row (1-based, as the file's data rows) and the value ([`slip_fault`]). Returns
    /// the warning for labels above the recordings' default `slip_warn` (1: a spinning wheel?),
    /// naming the first such row; none when every label is at most 1. Rows without a label are
    /// left to the caller.
    pub fn check_slip(&self, path: &Path) -> Result<Vec<String>, SampleError> {
        let labels = || self.rows.iter().enumerate().filter_map(|(i, s)| s.slip.map(|v| (i + 1, v)));
        if let Some((row, fault)) = labels().find_map(|(row, v)| slip_fault(v).map(|f| (row, f))) {
            return Err(bad(path, row, "slip", fault));
        }
        let warn = crate::recording::Limits::default().slip_warn;
        let Some((row, v)) = labels().find(|(_, v)| *v > warn) else { return Ok(Vec::new()) };
        let over = labels().filter(|(_, v)| *v > warn).count();
        Ok(vec![format!(
            "{}: slip reaches {} at row {row} ({over} of {} rows above {}; a spinning wheel?)",
            path.display(),
            Num(v),
            self.rows.len(),
            Num(warn)
        )])
    }
}

/// The smallest slip label a fit or a score accepts: -1 is a locked wheel; below it the wheel
/// would turn backwards while the belt runs forward.
pub const SLIP_MIN: f64 = -1.0;

/// The largest slip label a fit or a score accepts: 10, a driven wheel turning 11 times as fast
/// as the ground. Slip is a ratio, so a larger label is a unit error (a percentage) or a
/// sentinel (1e19), which would swamp every fit and the range that NRMS divides by.
pub const SLIP_MAX: f64 = 10.0;

/// What is wrong with the slip label `v`, led by the value (`1e19 is above 10 (...)`): not
/// finite, below [`SLIP_MIN`] or above [`SLIP_MAX`]; `None` for a label within them (the bounds
/// included).
pub fn slip_fault(v: f64) -> Option<String> {
    if !v.is_finite() {
        Some(format!("{v} is not finite"))
    } else if v < SLIP_MIN {
        Some(format!("{} is below {SLIP_MIN} (-1 is a locked wheel)", Num(v)))
    } else if v > SLIP_MAX {
        Some(format!("{} is above {SLIP_MAX} (slip is a ratio, not a percentage; 10 is a wheel turning 11 times as fast as the ground)", Num(v)))
    } else {
        None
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

// ---------------------------------------------------------------------------------------------
// Samples files (INTERFACES.md, "Samples"): CSV and Parquet.
//
// Columns: `run, dataset, revolution, t_s, omega_rad_s, vx_kmh, fz_n, slip, fx_n`, then
// `ax_00 .. ax_19, ay_00 .. ay_19, az_00 .. az_19`, then any extra named f64 columns. An empty
// cell (CSV) or null (Parquet) is `None` for `dataset`, `slip`, `fx_n`, and NaN for `vx_kmh`,
// `fz_n`, `ax_*`, `ay_*` (road data, a single-axis sensor) and an extra column; in `run`,
// `revolution`, `t_s`, `omega_rad_s` and `az_*` it is an error. NaN is written as an empty cell
// (null), never as a literal `NaN`; an infinite value is an error. Parquet declares every
// column but `run`, `revolution`, `t_s`, `omega_rad_s` and `az_*` OPTIONAL, whatever the rows
// hold, so that the files of a dataset share one schema. Floats are written in shortest round-trip form, so
// a value read back is bit-equal to the value written. Readers find columns by name and ignore
// unknown ones (the `_with` readers return them).

use std::path::Path;

use crate::recording::num::{parse_f64, push_f64};
use crate::recording::parquet_file::{self, PqColumn, PqError, PqOut};
use crate::util::Num;

/// Extra named f64 columns read beside the samples (NaN for an empty cell), in file order.
pub type ExtraColumns = Vec<(String, Vec<f64>)>;

/// The optional scalar-feature columns (`preprocess --features`), in file order; a reader fills
/// [`Sample::features`] from them when the file has any (NaN for those it lacks).
pub const FEATURE_COLUMNS: [&str; 6] = ["z_min", "z_lp", "z_tp", "z_diff", "patch_deg", "patch_s"];

/// The optional column of the belt's friction level ([`Sample::mu`]), after the window columns:
/// written only when some row knows it.
pub const MU_COLUMN: &str = "mu";

/// The key and label columns, in file order, before the window columns.
pub const KEY_COLUMNS: [&str; 9] =
    ["run", "dataset", "revolution", "t_s", "omega_rad_s", "vx_kmh", "fz_n", "slip", "fx_n"];

/// Every standard column name of a samples file, in order (the 9 key columns, then 60 window
/// columns).
pub fn sample_columns() -> Vec<String> {
    let mut c: Vec<String> = KEY_COLUMNS.iter().map(|s| s.to_string()).collect();
    c.extend(InputSet::AxAyAz.columns());
    c
}

/// The samples file formats, by extension; a device or FIFO (`--out -`) is CSV.
fn samples_format(path: &Path) -> Result<bool, SampleError> {
    if crate::util::is_stream(path) {
        return Ok(false);
    }
    match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("csv") => Ok(false),
        Some("parquet") | Some("pq") => Ok(true),
        _ => Err(SampleError::Malformed {
            path: path.to_path_buf(),
            what: "unknown samples format (expected .csv or .parquet)".into(),
        }),
    }
}

fn bad(path: &Path, row: usize, column: &str, what: impl Into<String>) -> SampleError {
    SampleError::BadValue { path: path.to_path_buf(), row, column: column.to_string(), what: what.into() }
}

/// One row's f64 cells in the standard order after `revolution`: t_s, omega, vx, fz, then the
/// 60 window values (slip and fx_n are handled apart). Which may be NaN: [`may_be_empty`].
fn required_values(s: &Sample) -> impl Iterator<Item = f64> + '_ {
    [s.t_s, s.omega_rad_s, s.vx_kmh, s.fz_n].into_iter().chain(s.ax).chain(s.ay).chain(s.az)
}

/// Column names of [`required_values`].
fn required_names() -> Vec<String> {
    let mut v: Vec<String> = ["t_s", "omega_rad_s", "vx_kmh", "fz_n"].iter().map(|s| s.to_string()).collect();
    v.extend(InputSet::AxAyAz.columns());
    v
}

/// Whether the [`required_names`] column `name` may be empty (NaN in a [`Sample`]): the nominal
/// condition and the `ax`, `ay` windows.
fn may_be_empty(name: &str) -> bool {
    matches!(name, "vx_kmh" | "fz_n") || name.starts_with("ax_") || name.starts_with("ay_")
}

/// Why `v` cannot be a sample's reported friction level ([`Sample::mu`]): it must be finite and
/// > 0; `None` when it can.
pub fn friction_fault(v: f64) -> Option<String> {
    (!(v.is_finite() && v > 0.0)).then(|| format!("{} is not a friction level (> 0)", Num(v)))
}

impl SampleSet {
    /// The [`MU_COLUMN`] values (NaN where not reported), when some row knows its friction.
    fn mu_column(&self) -> Option<Vec<f64>> {
        let value = |s: &Sample| s.mu.unwrap_or(f64::NAN);
        self.rows.iter().any(|s| s.mu.is_some()).then(|| self.rows.iter().map(value).collect())
    }

    /// Check the rows and the extra columns before a write.
    fn check_for_write(&self, path: &Path, extra: &[(&str, Vec<f64>)]) -> Result<(), SampleError> {
        let names = required_names();
        for (r, s) in self.rows.iter().enumerate() {
            for (v, name) in required_values(s).zip(&names) {
                let empty = v.is_nan() && may_be_empty(name);
                if !(v.is_finite() || empty) {
                    return Err(bad(path, r + 1, name, format!("{v} is not finite")));
                }
            }
            for (v, name) in [(s.slip, "slip"), (s.fx_n, "fx_n")] {
                if let Some(v) = v.filter(|v| !v.is_finite()) {
                    return Err(bad(path, r + 1, name, format!("{v} is not finite")));
                }
            }
            if let Some(what) = s.mu.and_then(friction_fault) {
                return Err(bad(path, r + 1, MU_COLUMN, what));
            }
        }
        let mut standard = sample_columns();
        standard.push(MU_COLUMN.to_string());
        for (k, (name, col)) in extra.iter().enumerate() {
            let what = if name.trim().is_empty() || name.contains([',', '"', '\n', '\r']) {
                Some(format!("extra column {name:?}: not a plain column name"))
            } else if standard.iter().any(|c| c == name) || extra.iter().take(k).any(|(n, _)| n == name) {
                Some(format!("extra column {name} is already a column"))
            } else if col.len() != self.rows.len() {
                Some(format!("extra column {name} has {} values for {} rows", col.len(), self.rows.len()))
            } else {
                None
            };
            if let Some(what) = what {
                return Err(SampleError::Malformed { path: path.to_path_buf(), what });
            }
        }
        Ok(())
    }

    /// Write the samples as CSV (atomically), and the config that made them as the sidecar
    /// `SAMPLES.csv.json` beside it.
    pub fn write_csv(&self, path: &Path) -> Result<(), SampleError> {
        self.write_csv_with(path, &[])
    }

    /// Write the samples as CSV with extra named f64 columns after the standard ones (one value
    /// per row; NaN is written as an empty cell).
    pub fn write_csv_with(&self, path: &Path, extra: &[(&str, Vec<f64>)]) -> Result<(), SampleError> {
        self.check_for_write(path, extra)?;
        let io = |e: std::io::Error| SampleError::Io { path: path.to_path_buf(), source: e };
        let mut w = csv::WriterBuilder::new().from_writer(Vec::with_capacity(self.rows.len() * 1400 + 4096));
        let mut header = sample_columns();
        let mu = self.mu_column();
        if mu.is_some() {
            header.push(MU_COLUMN.to_string());
        }
        header.extend(extra.iter().map(|(n, _)| n.to_string()));
        w.write_record(&header).map_err(|e| io(e.into()))?;
        let mut buf = ryu::Buffer::new();
        let mut cells: Vec<Vec<u8>> = Vec::with_capacity(header.len());
        for (r, s) in self.rows.iter().enumerate() {
            cells.clear();
            cells.push(s.run.as_bytes().to_vec());
            cells.push(s.dataset.map(|d| d.to_string().into_bytes()).unwrap_or_default());
            cells.push(s.revolution.to_string().into_bytes());
            let num = |v: f64, buf: &mut ryu::Buffer| {
                let mut out = Vec::new();
                if !v.is_nan() {
                    push_f64(&mut out, buf, v);
                }
                out
            };
            for v in [s.t_s, s.omega_rad_s, s.vx_kmh, s.fz_n] {
                cells.push(num(v, &mut buf));
            }
            for v in [s.slip, s.fx_n] {
                cells.push(v.map(|v| num(v, &mut buf)).unwrap_or_default());
            }
            for v in s.ax.iter().chain(&s.ay).chain(&s.az) {
                cells.push(num(*v, &mut buf));
            }
            if mu.is_some() {
                cells.push(s.mu.map(|v| num(v, &mut buf)).unwrap_or_default());
            }
            for (_, col) in extra {
                cells.push(col.get(r).map(|&v| num(v, &mut buf)).unwrap_or_default());
            }
            w.write_record(&cells).map_err(|e| io(e.into()))?;
        }
        let bytes = w.into_inner().map_err(|e| io(e.into_error()))?;
        crate::util::write_bytes_atomic(path, &bytes).map_err(io)?;
        self.write_sidecar(path)
    }

    /// Write the sidecar `SAMPLES.csv.json` of the CSV `path` (atomically), or remove a stale
    /// one when the set records no config (so that it is read back as the defaults).
    fn write_sidecar(&self, path: &Path) -> Result<(), SampleError> {
        if crate::util::is_stream(path) {
            // a device or FIFO has no "beside": the CSV goes alone
            return Ok(());
        }
        let config = self.preprocess.as_ref().map(PreprocessConfig::to_document);
        write_or_remove(&crate::config::sidecar_path(path), config.as_deref())?;
        write_or_remove(&plan_sidecar_path(path), self.plan.as_deref())
    }

    /// Read a samples CSV (unknown columns ignored), and its sidecar if there is one.
    pub fn read_csv(path: &Path) -> Result<SampleSet, SampleError> {
        Ok(read_csv_impl(path, false)?.0)
    }

    /// Read a samples CSV and its extra (non-standard) columns, which must hold numbers or be
    /// empty (NaN).
    pub fn read_csv_with(path: &Path) -> Result<(SampleSet, ExtraColumns), SampleError> {
        read_csv_impl(path, true)
    }

    /// Write the samples as Parquet (atomically), with the config that made them as key-value
    /// metadata ([`crate::config::PARQUET_KEY`]).
    pub fn write_parquet(&self, path: &Path) -> Result<(), SampleError> {
        self.write_parquet_with(path, &[])
    }

    /// Write the samples as Parquet with extra named f64 columns (`OPTIONAL DOUBLE`, NaN as null).
    /// Schema: `run` UTF-8, `dataset` and `revolution` INT64 (`dataset` optional), the floats
    /// DOUBLE (`vx_kmh`, `fz_n`, `slip`, `fx_n`, `ax_*`, `ay_*` optional, NaN as null).
    pub fn write_parquet_with(&self, path: &Path, extra: &[(&str, Vec<f64>)]) -> Result<(), SampleError> {
        self.check_for_write(path, extra)?;
        let names = required_names();
        let n = self.rows.len();
        let req: Vec<Vec<f64>> = (0..names.len())
            .map(|k| self.rows.iter().map(|s| required_values(s).nth(k).unwrap_or(f64::NAN)).collect())
            .collect();
        let opt = |f: fn(&Sample) -> Option<f64>| -> Vec<f64> {
            self.rows.iter().map(|s| f(s).unwrap_or(f64::NAN)).collect()
        };
        let slip = opt(|s| s.slip);
        let fx = opt(|s| s.fx_n);
        let mut cols = vec![
            PqOut::Text { name: "run", values: self.rows.iter().map(|s| s.run.as_str()).collect() },
            PqOut::Int { name: "dataset", values: self.rows.iter().map(|s| s.dataset.map(i64::from)).collect() },
            PqOut::Int { name: "revolution", values: self.rows.iter().map(|s| Some(s.revolution as i64)).collect() },
        ];
        for (k, name) in names.iter().enumerate().take(4) {
            cols.push(PqOut::Num { name, values: &req[k], nullable: may_be_empty(name) });
        }
        cols.push(PqOut::Num { name: "slip", values: &slip, nullable: true });
        cols.push(PqOut::Num { name: "fx_n", values: &fx, nullable: true });
        for (k, name) in names.iter().enumerate().skip(4) {
            cols.push(PqOut::Num { name, values: &req[k], nullable: may_be_empty(name) });
        }
        let mu = self.mu_column();
        if let Some(values) = &mu {
            cols.push(PqOut::Num { name: MU_COLUMN, values, nullable: true });
        }
        for (name, col) in extra {
            cols.push(PqOut::Num { name, values: col, nullable: true });
        }
        let mut meta: Vec<(&str, String)> =
            self.preprocess.iter().map(|c| (crate::config::PARQUET_KEY, c.to_document())).collect();
        meta.extend(self.plan.iter().map(|p| (PARQUET_PLAN_KEY, p.clone())));
        parquet_file::write_columns(path, n, &cols, &meta).map_err(|e| pq_err(path, e))
    }

    /// Read a samples Parquet file (unknown columns ignored).
    pub fn read_parquet(path: &Path) -> Result<SampleSet, SampleError> {
        Ok(read_parquet_impl(path, false)?.0)
    }

    /// Read a samples Parquet file and its extra numeric columns.
    pub fn read_parquet_with(path: &Path) -> Result<(SampleSet, ExtraColumns), SampleError> {
        read_parquet_impl(path, true)
    }

    /// Read samples, CSV or Parquet by extension.
    pub fn read(path: &Path) -> Result<SampleSet, SampleError> {
        Ok(Self::read_with(path)?.0)
    }

    /// Read samples and their extra columns, CSV or Parquet by extension.
    pub fn read_with(path: &Path) -> Result<(SampleSet, ExtraColumns), SampleError> {
        if samples_format(path)? {
            read_parquet_impl(path, true)
        } else {
            read_csv_impl(path, true)
        }
    }

    /// Write samples, CSV or Parquet by extension.
    pub fn write(&self, path: &Path) -> Result<(), SampleError> {
        self.write_with(path, &[])
    }

    /// Write samples with extra columns, CSV or Parquet by extension.
    pub fn write_with(&self, path: &Path, extra: &[(&str, Vec<f64>)]) -> Result<(), SampleError> {
        if samples_format(path)? {
            self.write_parquet_with(path, extra)
        } else {
            self.write_csv_with(path, extra)
        }
    }
}

fn pq_err(path: &Path, e: PqError) -> SampleError {
    match e {
        PqError::Io(source) => SampleError::Io { path: path.to_path_buf(), source },
        PqError::Malformed(what) => SampleError::Malformed { path: path.to_path_buf(), what },
        PqError::NonFinite { column, row } => bad(path, row + 1, &column, "not finite"),
    }
}

/// Columns read from either format, before they become rows: numbers with `None` for empty.
struct RawColumns {
    n: usize,
    run: Vec<String>,
    num: std::collections::HashMap<String, Vec<Option<f64>>>,
    extra_order: Vec<String>,
}

fn build(path: &Path, mut raw: RawColumns, with_extra: bool) -> Result<(SampleSet, ExtraColumns), SampleError> {
    let missing = |c: &str| SampleError::MissingColumn { path: path.to_path_buf(), column: c.to_string() };
    let names = required_names();
    let mut req = Vec::with_capacity(names.len());
    for name in &names {
        req.push(raw.num.remove(name.as_str()).ok_or_else(|| missing(name))?);
    }
    let revolution = raw.num.remove("revolution").ok_or_else(|| missing("revolution"))?;
    let dataset = raw.num.remove("dataset");
    let slip = raw.num.remove("slip");
    let fx = raw.num.remove("fx_n");
    let mu = raw.num.remove(MU_COLUMN);
    let mut rows = Vec::with_capacity(raw.n);
    for r in 0..raw.n {
        let get = |col: &[Option<f64>], name: &str| -> Result<f64, SampleError> {
            match col.get(r).copied().flatten() {
                Some(v) if v.is_finite() => Ok(v),
                Some(v) => Err(bad(path, r + 1, name, format!("{v} is not finite"))),
                None if may_be_empty(name) => Ok(f64::NAN),
                None => Err(bad(path, r + 1, name, "empty")),
            }
        };
        let mut vals = [0f64; 64];
        for (k, (col, name)) in req.iter().zip(&names).enumerate() {
            vals[k] = get(col, name)?;
        }
        let rev = get(&revolution, "revolution")?;
        if rev < 0.0 || rev.fract() != 0.0 || rev > 9.007_199_254_740_992e15 {
            return Err(bad(path, r + 1, "revolution", format!("{rev} is not a revolution index")));
        }
        let ds = match dataset.as_ref().and_then(|c| c.get(r).copied().flatten()) {
            None => None,
            Some(d) if d.fract() == 0.0 && (0.0..=255.0).contains(&d) => Some(d as u8),
            Some(d) => return Err(bad(path, r + 1, "dataset", format!("{d} is not a data set number"))),
        };
        let opt = |col: &Option<Vec<Option<f64>>>, name: &str| -> Result<Option<f64>, SampleError> {
            match col.as_ref().and_then(|c| c.get(r).copied().flatten()) {
                Some(v) if !v.is_finite() => Err(bad(path, r + 1, name, format!("{v} is not finite"))),
                v => Ok(v),
            }
        };
        let win = |a: usize| -> [f64; N_ANGLES] { std::array::from_fn(|i| vals[4 + a * N_ANGLES + i]) };
        let mu = opt(&mu, MU_COLUMN)?;
        if let Some(what) = mu.and_then(friction_fault) {
            return Err(bad(path, r + 1, MU_COLUMN, what));
        }
        rows.push(Sample {
            run: raw.run.get(r).cloned().unwrap_or_default(),
            dataset: ds,
            revolution: rev as usize,
            t_s: vals[0],
            omega_rad_s: vals[1],
            vx_kmh: vals[2],
            fz_n: vals[3],
            mu,
            slip: opt(&slip, "slip")?,
            fx_n: opt(&fx, "fx_n")?,
            ax: win(0),
            ay: win(1),
            az: win(2),
            features: features_of(&raw, r),
        });
    }
    let mut extra = Vec::new();
    if with_extra {
        for name in raw.extra_order {
            if let Some(col) = raw.num.remove(&name) {
                extra.push((name, col.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect()));
            }
        }
    }
    Ok((SampleSet { rows, preprocess: None, plan: None }, extra))
}

/// Row `r`'s features from the `--features` columns, if the file has any of them.
fn features_of(raw: &RawColumns, r: usize) -> Option<Features> {
    let cols: Vec<Option<&Vec<Option<f64>>>> = FEATURE_COLUMNS.iter().map(|c| raw.num.get(*c)).collect();
    if cols.iter().all(Option::is_none) {
        return None;
    }
    let v = |k: usize| cols.get(k).copied().flatten().and_then(|c| c.get(r).copied().flatten()).unwrap_or(f64::NAN);
    Some(Features { z_min: v(0), z_lp: v(1), z_tp: v(2), z_diff: v(3), patch_deg: v(4), patch_s: v(5) })
}

fn read_csv_impl(path: &Path, with_extra: bool) -> Result<(SampleSet, ExtraColumns), SampleError> {
    let bytes = std::fs::read(path).map_err(|source| SampleError::Io { path: path.to_path_buf(), source })?;
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(SampleError::Empty { path: path.to_path_buf() });
    }
    let malformed = |what: String| SampleError::Malformed { path: path.to_path_buf(), what };
    let mut rdr = csv::ReaderBuilder::new().has_headers(true).from_reader(bytes.as_slice());
    let header: Vec<String> =
        rdr.headers().map_err(|e| malformed(format!("line 1: {e}")))?.iter().map(|h| h.trim().to_string()).collect();
    let standard = sample_columns();
    let run_col = header
        .iter()
        .position(|h| h == "run")
        .ok_or_else(|| SampleError::MissingColumn { path: path.to_path_buf(), column: "run".into() })?;
    // (file column, name, is extra)
    let mut cols: Vec<(usize, String, bool)> = Vec::new();
    for (j, h) in header.iter().enumerate() {
        if h == "run" {
            if j != run_col {
                return Err(malformed("line 1: column run appears twice".into()));
            }
            continue;
        }
        let known = standard.iter().any(|c| c == h);
        if known || with_extra || FEATURE_COLUMNS.contains(&h.as_str()) || h == MU_COLUMN {
            if cols.iter().any(|(_, n, _)| n == h) {
                return Err(malformed(format!("line 1: column {h} appears twice")));
            }
            cols.push((j, h.clone(), !known));
        }
    }
    let mut raw = RawColumns {
        n: 0,
        run: Vec::new(),
        num: cols.iter().map(|(_, n, _)| (n.clone(), Vec::new())).collect(),
        extra_order: cols.iter().filter(|c| c.2).map(|c| c.1.clone()).collect(),
    };
    let mut rec = csv::ByteRecord::new();
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(malformed(e.to_string())),
        }
        let row = raw.n + 1;
        raw.run.push(String::from_utf8_lossy(rec.get(run_col).unwrap_or_default()).into_owned());
        for (j, name, _) in &cols {
            let cell = rec.get(*j).unwrap_or_default();
            let cell = std::str::from_utf8(cell).unwrap_or("\u{fffd}").trim();
            let v = if cell.is_empty() {
                None
            } else {
                Some(parse_f64(cell.as_bytes()).ok_or_else(|| {
                    bad(path, row, name, format!("\"{}\" is not a number", crate::util::escape_control(cell)))
                })?)
            };
            if let Some(c) = raw.num.get_mut(name) {
                c.push(v);
            }
        }
        raw.n += 1;
    }
    if raw.n == 0 {
        return Err(SampleError::Empty { path: path.to_path_buf() });
    }
    let (mut set, extra) = build(path, raw, with_extra)?;
    set.preprocess = read_sidecar(path)?;
    set.plan = read_plan_sidecar(path)?;
    Ok((set, extra))
}

/// Write `text` to `side` (atomically), or remove a stale `side` when there is none.
fn write_or_remove(side: &Path, text: Option<&str>) -> Result<(), SampleError> {
    let io = |source| SampleError::Io { path: side.to_path_buf(), source };
    match text {
        Some(t) => crate::util::write_bytes_atomic(side, t.as_bytes()).map_err(io),
        None => match std::fs::remove_file(side) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io(e)),
            _ => Ok(()),
        },
    }
}

/// The plan beside the CSV `path` ([`plan_sidecar_path`]); `None` when there is none.
fn read_plan_sidecar(path: &Path) -> Result<Option<String>, SampleError> {
    let side = plan_sidecar_path(path);
    match std::fs::read_to_string(&side) {
        Ok(t) => Ok(Some(t)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(SampleError::Io { path: side, source }),
    }
}

/// The config in the sidecar of the CSV `path`; `None` when there is no sidecar.
fn read_sidecar(path: &Path) -> Result<Option<PreprocessConfig>, SampleError> {
    let side = crate::config::sidecar_path(path);
    let text = match std::fs::read_to_string(&side) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(SampleError::Io { path: side, source }),
    };
    PreprocessConfig::from_document(&text)
        .map(Some)
        .map_err(|e| SampleError::Malformed { path: side, what: e.to_string() })
}

fn read_parquet_impl(path: &Path, with_extra: bool) -> Result<(SampleSet, ExtraColumns), SampleError> {
    let standard = sample_columns();
    let want = |name: &str| {
        with_extra || FEATURE_COLUMNS.contains(&name) || name == MU_COLUMN || standard.iter().any(|c| c == name)
    };
    let (n, cols, meta) = parquet_file::read_columns_with_metadata(path, &want).map_err(|e| pq_err(path, e))?;
    let preprocess = match meta.iter().find(|(k, _)| k == crate::config::PARQUET_KEY) {
        None => None,
        Some((k, v)) => Some(
            PreprocessConfig::from_document(v)
                .map_err(|e| SampleError::Malformed { path: path.to_path_buf(), what: format!("metadata {k}: {e}") })?,
        ),
    };
    if n == 0 {
        return Err(SampleError::Empty { path: path.to_path_buf() });
    }
    let mut raw = RawColumns { n, run: Vec::new(), num: Default::default(), extra_order: Vec::new() };
    let mut have_run = false;
    for (name, col) in cols {
        match (name.as_str(), col) {
            ("run", PqColumn::Text(v)) => {
                have_run = true;
                raw.run = v.into_iter().map(Option::unwrap_or_default).collect();
            }
            (_, PqColumn::Num(v)) => {
                if !standard.contains(&name) {
                    raw.extra_order.push(name.clone());
                }
                raw.num.insert(name, v.into_iter().map(|x| (!x.is_nan()).then_some(x)).collect());
            }
            (_, PqColumn::Text(_)) => {
                if standard.contains(&name) {
                    return Err(SampleError::Malformed {
                        path: path.to_path_buf(),
                        what: format!("column {name} is text, expected numbers"),
                    });
                }
            }
        }
    }
    if !have_run {
        return Err(SampleError::MissingColumn { path: path.to_path_buf(), column: "run".into() });
    }
    let (mut set, extra) = build(path, raw, with_extra)?;
    set.preprocess = preprocess;
    set.plan = meta.into_iter().find(|(k, _)| k == PARQUET_PLAN_KEY).map(|(_, v)| v);
    Ok((set, extra))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labelled(slips: &[Option<f64>]) -> SampleSet {
        let rows = slips
            .iter()
            .enumerate()
            .map(|(i, &slip)| Sample {
                run: "r".into(),
                dataset: Some(1),
                revolution: i,
                t_s: i as f64,
                omega_rad_s: 50.0,
                vx_kmh: 60.0,
                fz_n: 4020.0,
                mu: None,
                slip,
                fx_n: None,
                ax: [0.0; N_ANGLES],
                ay: [0.0; N_ANGLES],
                az: [1.0; N_ANGLES],
                features: None,
            })
            .collect();
        SampleSet::new(rows, PreprocessConfig::default())
    }

    #[test]
    fn slip_labels_from_minus_one_to_ten_are_accepted_and_beyond_them_refused() {
        for ok in [SLIP_MIN, -0.5, 0.0, 1.0, 9.999_999, SLIP_MAX] {
            assert_eq!(slip_fault(ok), None, "{ok}");
        }
        assert_eq!(slip_fault(-1.000_001).as_deref(), Some("-1.000001 is below -1 (-1 is a locked wheel)"));
        let above = slip_fault(10.000_001).unwrap_or_default();
        assert!(above.starts_with("10.000001 is above 10 (slip is a ratio"), "{above}");
        assert!(slip_fault(1e19).unwrap_or_default().starts_with("1e19 is above 10"));
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(slip_fault(v).unwrap_or_default().ends_with("is not finite"), "{v}");
        }
    }

    #[test]
    fn check_slip_names_the_file_the_row_from_one_and_the_value() {
        let set = labelled(&[Some(0.01), None, Some(1e19), Some(-3.0)]);
        let e = set.check_slip(Path::new("data/s.csv")).unwrap_err().to_string();
        assert!(e.starts_with("data/s.csv: row 3, column slip: 1e19 is above 10"), "{e}");
        let e = labelled(&[Some(-3.0)]).check_slip(Path::new("s.csv")).unwrap_err().to_string();
        assert!(e.starts_with("s.csv: row 1, column slip: -3 is below -1"), "{e}");
    }

    #[test]
    fn check_slip_warns_above_one_naming_the_first_row_and_is_quiet_up_to_one() {
        let quiet = labelled(&[Some(-1.0), Some(1.0), None, Some(0.5)]);
        assert_eq!(quiet.check_slip(Path::new("s.csv")).unwrap(), Vec::<String>::new());
        let spin = labelled(&[Some(0.1), Some(2.0), Some(10.0), None]);
        let w = spin.check_slip(Path::new("s.csv")).unwrap();
        assert_eq!(w, ["s.csv: slip reaches 2 at row 2 (2 of 4 rows above 1; a spinning wheel?)"]);
    }
}
