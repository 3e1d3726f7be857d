//! Steps 6-9: the angle model of a refined revolution, the width check, the window of 20 angles,
//! the labels and the features. Steps 6-8 are the core's ([`slipsense_core::window`]), in `f64`;
//! step 9 (the labelled row) is the library's.

use super::*;
use crate::dsp;
use crate::recording::Series;
use crate::samples::{Sample, N_ANGLES};

pub(crate) use core_window::neighbour_rate;
use slipsense_core::window::{self as core_window, AngleModel};

impl Preprocessor {
    /// Step 6: the angle model of a refined revolution ([`core_window::angle_model`]).
    pub(crate) fn angle_model(&self, ch: &Channels, r: &Refined, rv: &RevolutionAt) -> AngleModel<f64> {
        core_window::angle_model(ch, r, rv)
    }

    /// The width check ([`core_window::width`]) against `patch_min_deg..=patch_max_deg`.
    pub(crate) fn width(&self, model: &AngleModel<f64>, r: &Refined) -> Result<(f64, f64, f64), SkipReason> {
        core_window::width(model, r, (self.cfg.patch_min_deg, self.cfg.patch_max_deg))
    }

    /// Step 7: the window of each axis at the 20 angles ([`core_window::window`]).
    pub(crate) fn window(
        &self,
        ch: &Channels,
        model: &AngleModel<f64>,
        r: &Refined,
        rv: &RevolutionAt,
    ) -> Result<[[f64; N_ANGLES]; 3], Outcome> {
        core_window::window(ch, model, r, rv, &self.angles, self.cfg.window_half_deg)
    }

    /// Steps 8-9: the labelled [`Sample`] and its [`Patch`] (with the window's [`Features`]).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn label(
        &self,
        ch: &Channels,
        model: &AngleModel<f64>,
        r: &Refined,
        rv: &RevolutionAt,
        (b_rel, d_rel, width): (f64, f64, f64),
        [ax, ay, az]: [[f64; N_ANGLES]; 3],
        labels: &Labels,
        frame: Option<EncoderFrame>,
        out: &mut Sample,
    ) -> Patch {
        let features = core_window::features(ch, model, r, self.cfg.window_half_deg, width);
        let omega_rad_s = model.omega_rad_s();
        let (centre_deg, b_deg, d_deg) = match frame {
            Some(e) => {
                let c_enc = e.dir * model.theta_c;
                let c_out = if e.wrapped { c_enc.rem_euclid(360.0) } else { c_enc };
                (c_out, c_out + e.dir * b_rel, c_out + e.dir * d_rel)
            }
            None => (0.0, b_rel, d_rel),
        };
        let label = |sr: Option<&Series>| {
            sr.and_then(|s| dsp::interp_linear(&s.t_s, &s.values, r.t_c)).filter(|v| v.is_finite())
        };
        // The run's name into the row's own string: a row reused online keeps its capacity.
        let mut run = std::mem::take(&mut out.run);
        run.clear();
        run.push_str(labels.run);
        *out = Sample {
            run,
            dataset: labels.dataset,
            revolution: rv.rev,
            t_s: r.t_c,
            omega_rad_s,
            vx_kmh: labels.vx_kmh,
            fz_n: labels.fz_n,
            mu: labels.mu,
            slip: label(labels.slip),
            fx_n: label(labels.fx_n),
            ax,
            ay,
            az,
            features: Some(features),
        };
        Patch { revolution: rv.rev, t_s: r.t_c, centre_deg, b_deg, d_deg, features }
    }

    /// Steps 6-9 of one refined revolution: angle model, width, window, label, written into
    /// `out` (whose string keeps its capacity). `Err`: the outcome (a skip reason, or edge).
    pub(crate) fn revolution(
        &self,
        ch: &Channels,
        r: &Refined,
        rv: &RevolutionAt,
        labels: &Labels,
        frame: Option<EncoderFrame>,
        out: &mut Sample,
    ) -> Result<Patch, Outcome> {
        let model = self.angle_model(ch, r, rv);
        let width = self.width(&model, r).map_err(Outcome::Skip)?;
        let windows = self.window(ch, &model, r, rv)?;
        Ok(self.label(ch, &model, r, rv, width, windows, labels, frame, out))
    }
}
