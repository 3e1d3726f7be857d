//! Step 5: the contact patch. A revolution's span around its coarse centre (by encoder angle or
//! by the local period), the saturation check, and points B and D of `v_z`: the core's
//! ([`slipsense_core::patch`], where each rule is written out), in `f64`.

use super::*;
use slipsense_core::patch::{self as core_patch, Span};

pub(crate) use core_patch::{overlaps, ANGLE_EPS_DEG};

impl Preprocessor {
    /// The span of the revolution around the coarse centre `c`: by encoder angle, or by
    /// `period_s`; `Err`: what cuts it (online, [`Bound::Open`]: not all in yet).
    pub(crate) fn span(&self, ch: &Channels, c: usize, seg: Segment, period_s: f64) -> Result<Span, Bound> {
        core_patch::span(ch, c, seg, period_s, self.cal.dt)
    }

    /// Step 5 ([`core_patch::refine`]): the span, the saturation check (`clipped(lo, hi)`), and
    /// B and D of `v_z` over it. `Err`: the outcome (edge, or a skip reason). `vz` is scratch,
    /// grown to the span.
    pub(crate) fn refine(
        &self,
        ch: &Channels,
        c: usize,
        seg: Segment,
        period_s: f64,
        clipped: impl Fn(usize, usize) -> bool,
        vz: &mut Vec<f64>,
    ) -> Result<Refined, Outcome> {
        let sp = self.span(ch, c, seg, period_s).map_err(Bound::outcome)?;
        let len = sp.hi + 1 - sp.lo;
        if vz.len() < len {
            vz.resize(len, 0.0);
        }
        core_patch::refine_span(ch, c, &sp, clipped, vz)
    }
}
