//! NI scaling: the `NI_Scale[n]_*` properties that turn raw values into engineering units, as
//! npTDMS 1.x `scaling.py` applies them (the channel's properties, else its group's, else the
//! file's; none when `NI_Scaling_Status` is `scaled`).
//!
//! Supported: `Linear` (`x * slope + intercept`), `Polynomial` (Horner, as numpy's `polyval`),
//! `Table` (linear interpolation, as numpy's `interp`), `Add`, `Subtract`, `AdvancedAPI` (no-op),
//! and DAQmx scalers (a scale without a type takes the raw values of the scaler with its id).
//! Each scale's input is the raw data (`Input_Source` 0xFFFFFFFF or absent) or another scale.
//! `RTD`, `Strain`, `Thermistor` and `Thermocouple`, which npTDMS also applies, are refused
//! with an error naming the scale type; an unknown type leaves the data unscaled with a
//! warning, as npTDMS does. Linear and polynomial scaling give npTDMS's values bit for bit (the
//! same float operations in the same order).

use super::PropValue;

const RAW: i64 = 0xFFFF_FFFF;

/// One scale of a channel.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Scale {
    Linear {
        slope: f64,
        intercept: f64,
        input: i64,
    },
    Polynomial {
        coefficients: Vec<f64>,
        input: i64,
    },
    Table {
        x: Vec<f64>,
        y: Vec<f64>,
        input: i64,
    },
    Add {
        left: i64,
        right: i64,
    },
    Subtract {
        left: i64,
        right: i64,
    },
    NoOp {
        input: i64,
    },
    /// DAQmx scaler data with this scale id.
    Daqmx(u32),
}

/// A channel's scaling: the scales, the last one giving the values.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Scaling {
    pub scales: Vec<Scale>,
    /// The `NI_Scale[n]_Scale_Type` of each scale (`DAQmx` for scaler scales), for reports.
    pub kinds: Vec<String>,
}

/// What the scaling properties say.
pub(super) enum Found {
    None,
    Scaling(Scaling),
    /// A scale type we do not apply: (error text).
    Refused(String),
    /// An unknown scale type: npTDMS reads the data unscaled (warning text).
    Unknown(String),
}

fn get<'a>(props: &'a [(String, PropValue)], name: &str) -> Option<&'a PropValue> {
    props.iter().find(|(n, _)| n == name).map(|(_, v)| v)
}

fn num(props: &[(String, PropValue)], name: &str) -> Result<f64, String> {
    get(props, name).and_then(PropValue::as_f64).ok_or_else(|| format!("scaling property {name} is missing"))
}

fn int_or(props: &[(String, PropValue)], name: &str, default: i64) -> i64 {
    get(props, name).and_then(PropValue::as_i64).unwrap_or(default)
}

/// The scaling of a channel, looked up in the channel's, group's and file's properties in turn.
pub(super) fn find(levels: [&[(String, PropValue)]; 3]) -> Found {
    for props in levels {
        match of(props) {
            Found::None => continue,
            f => return f,
        }
    }
    Found::None
}

fn count(props: &[(String, PropValue)]) -> Option<i64> {
    if let Some(v) = get(props, "NI_Number_Of_Scales") {
        return v.as_i64();
    }
    props
        .iter()
        .filter_map(|(n, _)| n.strip_prefix("NI_Scale[")?.strip_suffix("]_Scale_Type")?.parse::<i64>().ok())
        .max()
        .map(|m| m + 1)
}

fn of(props: &[(String, PropValue)]) -> Found {
    let n = match count(props) {
        Some(n) if n > 0 => n,
        _ => return Found::None,
    };
    if matches!(get(props, "NI_Scaling_Status"), Some(PropValue::String(s)) if s == "scaled") {
        return Found::None;
    }
    if n > 1024 {
        return Found::Refused(format!("NI_Number_Of_Scales {n} is not a plausible number of scales"));
    }
    let mut scales = Vec::new();
    let mut kinds = Vec::new();
    for i in 0..n {
        let kind = match get(props, &format!("NI_Scale[{i}]_Scale_Type")) {
            None => {
                scales.push(Scale::Daqmx(i as u32));
                kinds.push("DAQmx".to_string());
                continue;
            }
            Some(PropValue::String(s)) => s.clone(),
            Some(v) => format!("{v:?}"),
        };
        match kind.as_str() {
            "RTD" | "Strain" | "Thermistor" | "Thermocouple" => {
                return Found::Refused(format!("NI scale type {kind} (scale {i}) is not supported"));
            }
            "Linear" | "Polynomial" | "Table" | "Add" | "Subtract" | "AdvancedAPI" => {}
            _ => return Found::Unknown(format!("unsupported NI scale type {kind:?}: data left unscaled")),
        }
        let built = build(props, i, &kind);
        match built {
            Ok(s) => scales.push(s),
            Err(e) => return Found::Refused(format!("NI scale {i} ({kind}): {e}")),
        }
        kinds.push(kind);
    }
    Found::Scaling(Scaling { scales, kinds })
}

/// Build scale `i` of type `kind` (one of the supported types) from its properties.
fn build(props: &[(String, PropValue)], i: i64, kind: &str) -> Result<Scale, String> {
    let p = |s: &str| format!("NI_Scale[{i}]_{s}");
    Ok(match kind {
        "Linear" => Scale::Linear {
            slope: num(props, &p("Linear_Slope"))?,
            intercept: num(props, &p("Linear_Y_Intercept"))?,
            input: int_or(props, &p("Linear_Input_Source"), RAW),
        },
        "Polynomial" => {
            let m = int_or(props, &p("Polynomial_Coefficients_Size"), 4);
            if !(0..=1024).contains(&m) {
                return Err(format!("{m} polynomial coefficients"));
            }
            let coefficients = (0..m)
                .map(|j| num(props, &p(&format!("Polynomial_Coefficients[{j}]"))))
                .collect::<Result<Vec<_>, _>>()?;
            Scale::Polynomial { coefficients, input: int_or(props, &p("Polynomial_Input_Source"), RAW) }
        }
        "Table" => {
            let nx = int_or(props, &p("Table_Pre_Scaled_Values_Size"), -1);
            let ny = int_or(props, &p("Table_Scaled_Values_Size"), -1);
            if nx != ny || !(0..=65536).contains(&nx) {
                return Err("table scale: pre-scaled and scaled value counts differ".to_string());
            }
            let mut x: Vec<f64> =
                (0..nx).map(|j| num(props, &p(&format!("Table_Pre_Scaled_Values[{j}]")))).collect::<Result<_, _>>()?;
            let mut y: Vec<f64> =
                (0..ny).map(|j| num(props, &p(&format!("Table_Scaled_Values[{j}]")))).collect::<Result<_, _>>()?;
            let increasing = |v: &[f64]| v.windows(2).all(|w| w[1] - w[0] > 0.0);
            if !increasing(&x) {
                x.reverse();
                y.reverse();
            }
            if !increasing(&x) {
                return Err("table scale: pre-scaled values are not monotonic".to_string());
            }
            Scale::Table { x, y, input: int_or(props, &p("Table_Input_Source"), RAW) }
        }
        "Add" | "Subtract" => {
            let l = get(props, &p(&format!("{kind}_Left_Operand_Input_Source"))).and_then(PropValue::as_i64);
            let r = get(props, &p(&format!("{kind}_Right_Operand_Input_Source"))).and_then(PropValue::as_i64);
            match (l, r) {
                (Some(left), Some(right)) if kind == "Add" => Scale::Add { left, right },
                (Some(left), Some(right)) => Scale::Subtract { left, right },
                _ => return Err(format!("{kind} scale without its operands")),
            }
        }
        _ => Scale::NoOp { input: int_or(props, &p("AdvancedAPI_Input_Source"), RAW) },
    })
}

/// numpy's `polyval`: Horner from the highest coefficient.
fn polyval(c: &[f64], x: f64) -> f64 {
    let Some((&last, rest)) = c.split_last() else { return 0.0 };
    let mut acc = last + x * 0.0;
    for &ci in rest.iter().rev() {
        acc = ci + acc * x;
    }
    acc
}

/// numpy's `interp` for increasing `xp`.
fn interp(x: f64, xp: &[f64], fp: &[f64]) -> f64 {
    let (Some(&x0), Some(&xl)) = (xp.first(), xp.last()) else { return f64::NAN };
    if x.is_nan() {
        return x;
    }
    if x <= x0 {
        return fp[0];
    }
    if x >= xl {
        return fp[fp.len() - 1];
    }
    let j = xp.partition_point(|&v| v <= x) - 1;
    let slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
    slope * (x - xp[j]) + fp[j]
}

impl Scaling {
    /// Apply the scaling: `raw` is the channel's data (None for DAQmx raw), `scalers` the DAQmx
    /// scaler data by scale id.
    pub fn apply(&self, raw: Option<&[f64]>, scalers: &[(u32, Vec<f64>)]) -> Result<Vec<f64>, String> {
        let last = self.scales.len() as i64 - 1;
        self.compute(last, raw, scalers, 0)
    }

    fn compute(
        &self,
        i: i64,
        raw: Option<&[f64]>,
        scalers: &[(u32, Vec<f64>)],
        depth: usize,
    ) -> Result<Vec<f64>, String> {
        if i == RAW || i == -1 {
            return raw.map(<[f64]>::to_vec).ok_or_else(|| "invalid scaling input source for DAQmx data".to_string());
        }
        if depth > self.scales.len() {
            return Err("NI scales refer to each other in a loop".to_string());
        }
        let scale = usize::try_from(i)
            .ok()
            .and_then(|k| self.scales.get(k))
            .ok_or_else(|| format!("NI scale input source {i} names no scale"))?;
        let input = |s: i64| self.compute(s, raw, scalers, depth + 1);
        Ok(match scale {
            Scale::Daqmx(id) => scalers
                .iter()
                .find(|(k, _)| k == id)
                .map(|(_, v)| v.clone())
                .ok_or_else(|| format!("no DAQmx scaler with scale id {id}"))?,
            Scale::Linear { slope, intercept, input: s } => {
                input(*s)?.into_iter().map(|x| x * slope + intercept).collect()
            }
            Scale::Polynomial { coefficients, input: s } => {
                input(*s)?.into_iter().map(|x| polyval(coefficients, x)).collect()
            }
            Scale::Table { x, y, input: s } => input(*s)?.into_iter().map(|v| interp(v, x, y)).collect(),
            Scale::NoOp { input: s } => input(*s)?,
            Scale::Add { left, right } => {
                let (l, r) = (input(*left)?, input(*right)?);
                l.iter().zip(&r).map(|(a, b)| a + b).collect()
            }
            Scale::Subtract { left, right } => {
                // npTDMS (and NI's Excel importer) compute right - left.
                let (l, r) = (input(*left)?, input(*right)?);
                l.iter().zip(&r).map(|(a, b)| b - a).collect()
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polyval_is_horner_like_numpy() {
        assert_eq!(polyval(&[1.0, 2.0, 3.0], 2.0), 1.0 + 2.0 * (2.0 + 2.0 * 3.0));
        assert_eq!(polyval(&[], 2.0), 0.0);
    }

    #[test]
    fn interp_holds_the_ends() {
        let (x, y) = ([0.0, 1.0, 3.0], [10.0, 20.0, 40.0]);
        assert_eq!(interp(-1.0, &x, &y), 10.0);
        assert_eq!(interp(2.0, &x, &y), 30.0);
        assert_eq!(interp(5.0, &x, &y), 40.0);
    }

    #[test]
    fn looping_scales_are_an_error() {
        let s = Scaling { scales: vec![Scale::NoOp { input: 0 }], kinds: vec!["AdvancedAPI".into()] };
        assert!(s.apply(Some(&[1.0]), &[]).is_err());
    }
}
