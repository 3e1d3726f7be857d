//! The registry of regressors (METHOD.md §5): every regressor is one entry of the
//! `regressors!` list at the end of this file, which generates everything that names them all.
//!
//! An entry gives the regressor's enum variant (its name, `--model ann` and the model file's
//! `"regressor": "ann"`, is the variant in lowercase, and must equal its [`Params::NAME`], which
//! the compiler checks), its hyperparameter and model types, a one-line summary, its aliases
//! (accepted by [`RegressorKind::parse`], never written), and whether its inputs and its target
//! are min-max scaled before the fit (METHOD.md §4). From the list come:
//!
//! - [`RegressorKind`]: the names, [`RegressorKind::ALL`] in the paper's Table II row order,
//!   parsing, and each regressor's documented hyperparameters ([`RegressorKind::params_doc`]);
//! - [`Hyperparameters`]: one regressor's settings (defaults, `--set`, validating and fitting),
//!   serialised in the model file as `"regressor": name, "hyperparameters": {...}`;
//! - [`Fitted`]: a fitted model of any kind, serialised as `{name: {...}}`.
//!
//! Adding a regressor is its module (a [`Params`] type whose [`Params::Checked`] can [`Fit`])
//! plus one entry here; the CLI takes names, aliases and keys from [`RegressorKind`].

use super::ann::{AnnModel, AnnParams};
use super::gbm::{GbmModel, GbmParams};
use super::rf::{RfModel, RfParams};
use super::svr::{SvrModel, SvrParams};
use super::{Fit, FitReport, LearnError, Matrix, ParamDoc, Params, Predict, Progress};

/// Whether `name` is `ident` in ASCII lowercase (the registry's compile-time name check).
const fn is_lowercase_of(name: &str, ident: &str) -> bool {
    let (a, b) = (name.as_bytes(), ident.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i].to_ascii_lowercase() {
            return false;
        }
        i += 1;
    }
    true
}

macro_rules! regressors {
    ($(
        $variant:ident {
            params: $params:ty,
            model: $model:ty,
            summary: $summary:literal,
            aliases: [$($alias:literal),* $(,)?],
            scales_inputs: $scales_inputs:literal,
            scales_target: $scales_target:literal $(,)?
        }
    ),+ $(,)?) => {
        $(
            const _: () = assert!(
                is_lowercase_of(<$params as Params>::NAME, stringify!($variant)),
                concat!("registry: Params::NAME of ", stringify!($variant), " must be ", stringify!($variant), " in lowercase")
            );
        )+

        /// The regressors, as listed in the registry (module docs).
        #[derive(
            Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
        )]
        #[serde(rename_all = "lowercase")]
        pub enum RegressorKind {
            $(
                #[doc = $summary]
                $variant,
            )+
        }

        impl RegressorKind {
            /// Every regressor, in the registry's order (the paper's Table II row order).
            pub const ALL: [RegressorKind; [$(stringify!($variant)),+].len()] = [$(RegressorKind::$variant),+];

            /// Its name: `--model`, the model file's `regressor`, the reports' rows.
            pub fn name(self) -> &'static str {
                match self {
                    $(RegressorKind::$variant => <$params as Params>::NAME,)+
                }
            }

            /// Other names `--model` accepts for it (never written anywhere).
            pub fn aliases(self) -> &'static [&'static str] {
                match self {
                    $(RegressorKind::$variant => &[$($alias),*],)+
                }
            }

            /// One line: what it is and which R package's semantics it follows.
            pub fn summary(self) -> &'static str {
                match self {
                    $(RegressorKind::$variant => $summary,)+
                }
            }

            /// Its hyperparameters: `--set` key, default, valid range and meaning.
            pub fn params_doc(self) -> &'static [ParamDoc] {
                match self {
                    $(RegressorKind::$variant => <$params as Params>::DOCS,)+
                }
            }

            /// Whether the inputs are min-max scaled before the fit (METHOD.md §4).
            pub fn scales_inputs(self) -> bool {
                match self {
                    $(RegressorKind::$variant => $scales_inputs,)+
                }
            }

            /// Whether the target is min-max scaled before the fit and the predictions mapped
            /// back (METHOD.md §4).
            pub fn scales_target(self) -> bool {
                match self {
                    $(RegressorKind::$variant => $scales_target,)+
                }
            }
        }

        /// One regressor's hyperparameters (defaults: the paper's settings).
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(tag = "regressor", content = "hyperparameters", rename_all = "lowercase")]
        pub enum Hyperparameters {
            $(
                #[doc = $summary]
                $variant($params),
            )+
        }

        impl Hyperparameters {
            /// The paper's settings for `kind` (each type's `Default`).
            pub fn paper(kind: RegressorKind) -> Hyperparameters {
                match kind {
                    $(RegressorKind::$variant => Hyperparameters::$variant(<$params>::default()),)+
                }
            }

            /// Which regressor these are for.
            pub fn kind(&self) -> RegressorKind {
                match self {
                    $(Hyperparameters::$variant(_) => RegressorKind::$variant,)+
                }
            }

            /// Override one hyperparameter by name (`train --set key=value`), by the one rule of
            /// [`Params::set`]: on any error the hyperparameters are unchanged.
            pub fn set(&mut self, key: &str, value: &str) -> Result<(), LearnError> {
                match self {
                    $(Hyperparameters::$variant(p) => p.set(key, value),)+
                }
            }

            /// Validate ([`Params::check`]) without fitting.
            pub fn check(&self) -> Result<(), LearnError> {
                match self {
                    $(Hyperparameters::$variant(p) => p.check().map(drop),)+
                }
            }

            /// Validate and fit on (already scaled, where the regressor scales) inputs.
            pub fn fit(&self, x: &Matrix, y: &[f64], seed: u64, progress: &dyn Progress) -> Result<Fitted, LearnError> {
                Ok(match self {
                    $(Hyperparameters::$variant(p) => Fitted::$variant(p.check()?.fit_with_progress(x, y, seed, progress)?),)+
                })
            }
        }

        /// A fitted regressor of any kind.
        #[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
        #[serde(rename_all = "lowercase")]
        pub enum Fitted {
            $(
                #[doc = $summary]
                $variant($model),
            )+
        }

        impl Fitted {
            fn inner(&self) -> &dyn Predict {
                match self {
                    $(Fitted::$variant(m) => m,)+
                }
            }
        }
    };
}

regressors! {
    Ann {
        params: AnnParams,
        model: AnnModel,
        summary: "Feed-forward network inputs-10-5-1 trained by Rprop+, R neuralnet semantics.",
        aliases: ["neuralnet"],
        // R neuralnet's workflow scales the whole data frame; its absolute stopping rule
        // depends on the target's scale.
        scales_inputs: true,
        scales_target: true,
    },
    Gbm {
        params: GbmParams,
        model: GbmModel,
        summary: "Gradient boosting of 4295 trees of 3 splits, R gbm semantics.",
        aliases: [],
        scales_inputs: true,
        scales_target: false,
    },
    Rf {
        params: RfParams,
        model: RfModel,
        summary: "Random forest of 50 trees, R randomForest semantics.",
        aliases: ["randomforest"],
        // The paper's RF reads raw values; trees do not care about scale.
        scales_inputs: false,
        scales_target: false,
    },
    Svr {
        params: SvrParams,
        model: SvrModel,
        summary: "eps-SVR with an RBF kernel, R e1071 (libsvm) semantics.",
        aliases: ["svm"],
        scales_inputs: true,
        scales_target: false,
    },
}

impl RegressorKind {
    /// Parse a name or alias, case and surrounding blanks ignored.
    pub fn parse(s: &str) -> Option<RegressorKind> {
        let s = s.trim().to_ascii_lowercase();
        RegressorKind::ALL.into_iter().find(|k| k.name() == s || k.aliases().contains(&s.as_str()))
    }

    /// [`RegressorKind::parse`], or an [`LearnError::UnknownRegressor`] listing the valid names.
    pub fn from_name(s: &str) -> Result<RegressorKind, LearnError> {
        RegressorKind::parse(s)
            .ok_or_else(|| LearnError::UnknownRegressor { name: s.to_string(), valid: RegressorKind::names() })
    }

    /// Every name, comma-separated, in the registry's order.
    pub fn names() -> String {
        RegressorKind::ALL.map(RegressorKind::name).join(", ")
    }
}

impl Predict for Fitted {
    fn predict(&self, x: &Matrix) -> Result<Vec<f64>, LearnError> {
        self.inner().predict(x)
    }
    fn report(&self) -> &FitReport {
        self.inner().report()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_aliases_parse_and_are_distinct() {
        let mut seen = std::collections::HashSet::new();
        for k in RegressorKind::ALL {
            assert_eq!(RegressorKind::parse(k.name()), Some(k));
            assert_eq!(RegressorKind::parse(&format!(" {} ", k.name().to_uppercase())), Some(k));
            assert!(seen.insert(k.name()), "{} twice", k.name());
            for a in k.aliases() {
                assert_eq!(RegressorKind::parse(a), Some(k), "{a}");
                assert!(seen.insert(a), "{a} twice");
            }
        }
        assert_eq!(RegressorKind::names(), "ann, gbm, rf, svr");
        match RegressorKind::from_name("xgboost") {
            Err(e @ LearnError::UnknownRegressor { .. }) => {
                assert_eq!(e.to_string(), "unknown regressor xgboost; valid: ann, gbm, rf, svr")
            }
            other => panic!("{other:?}"),
        }
    }

    /// The model file's `regressor` tag and `fitted` key are the registry's names (the format
    /// written today, version 2).
    #[test]
    fn serialised_names_are_the_registry_names() {
        for k in RegressorKind::ALL {
            let h = serde_json::to_value(Hyperparameters::paper(k)).unwrap();
            assert_eq!(h["regressor"], k.name());
            assert!(h["hyperparameters"].is_object());
            assert_eq!(serde_json::to_value(k).unwrap(), k.name());
            let back: Hyperparameters = serde_json::from_value(h).unwrap();
            assert_eq!(back, Hyperparameters::paper(k));
        }
    }

    #[test]
    fn every_entry_defaults_pass_check() {
        for k in RegressorKind::ALL {
            let h = Hyperparameters::paper(k);
            assert_eq!(h.kind(), k);
            h.check().unwrap_or_else(|e| panic!("{}: {e}", k.name()));
        }
    }

    /// Each documented default, set on the defaults, changes nothing: the table and `Default`
    /// agree key by key, and every documented key is one `set` knows.
    #[test]
    fn documented_defaults_round_trip_against_default() {
        for k in RegressorKind::ALL {
            assert!(!k.params_doc().is_empty());
            for d in k.params_doc() {
                let mut h = Hyperparameters::paper(k);
                h.set(d.key, d.default).unwrap_or_else(|e| panic!("{} {}: {e}", k.name(), d.key));
                assert_eq!(h, Hyperparameters::paper(k), "{} {}={}", k.name(), d.key, d.default);
                assert!(!d.valid.is_empty() && !d.doc.is_empty(), "{} {}", k.name(), d.key);
            }
        }
    }
}
