//! Step 3 of pre-processing: the patch passages, found alike on both sensor chains
//! (SIMULATOR.md, "Sensor chains and the rig as they are").
//!
//! A DC-coupled (MEMS) chain keeps az's level: about `Omega^2 r` away from the patch, about 0 in
//! it. An AC-coupled (IEPE) chain removes it: the level is a few g and the patch a dip to about
//! `-(1 - d) Omega^2 r` (`d` the share of a revolution spent in the patch), and after a change of
//! speed or slip the level settles with the coupling's time constant. On both, the patch dips by
//! about `Omega^2 r` below az's *local mean*, so passages are found on
//!
//! `dz = az - (the trailing moving mean of az over BASELINE_S)`,
//!
//! which is nearly the same signal on both chains: the mean follows the AC level as it settles
//! (an IEPE corner of 0.1-1 Hz has `tau` = 0.16-1.6 s) and a speed ramp, while a patch passage
//! (7-50 ms from 60 down to 10 km/h) moves it by only a few per cent of the dip.
//!
//! - **Scale** `S`: minus the 1 % quantile of `dz` over the recording (evenly strided samples),
//!   about the deepest dips' depth. It is refused (no passage) unless it exceeds
//!   [`SPREAD_RATIO`] times the median absolute deviation of `dz`: a stretch without dips has
//!   `S` about 3.5 times its noise's deviation, a stretch with them 20-100 times.
//! - **Passage**: entered below `-ENTER S`, left above `-EXIT S` (hysteresis). A dip as shallow
//!   as a third of the deepest one (Omega^2 r over a 40 -> 70 km/h programme) still enters.
//! - **Coarse centre**: the minimum of az itself (not of `dz`) in the passage, so that on a DC
//!   chain it is the same az minimum as the level rule before this one found.
//!
//! Batch and online both feed the filtered az through [`Detrend`] in sample order from each
//! segment's first sample, and scan with [`Hysteresis`], so they find the same passages.

use std::collections::VecDeque;

use super::median_of;

/// The moving mean's span, s.
pub const BASELINE_S: f64 = 0.2;
/// A passage enters below `-ENTER S` ...
pub const ENTER: f64 = 0.25;
/// ... and ends above `-EXIT S`.
pub const EXIT: f64 = 0.15;
/// The quantile of `dz` whose negative is the scale `S`.
const SCALE_QUANTILE: f64 = 0.01;
/// `S` must exceed this many median absolute deviations of `dz`.
pub const SPREAD_RATIO: f64 = 4.0;

/// The moving mean's length in samples at the sample interval `dt` (at least 1).
pub(crate) fn window_samples(dt: f64) -> usize {
    let n = (BASELINE_S / dt).round();
    if n.is_finite() && n >= 1.0 {
        n as usize
    } else {
        1
    }
}

/// The trailing moving mean over the last `n` samples of one segment, streamed:
/// [`Detrend::push`] each value in order and [`Detrend::flush`] at the segment's end; each
/// gives the `dz` values now known, in order. Trailing, not centred, so that online a passage is
/// known as soon as it ends; the segment's first `n` samples, before the window fills, take the
/// mean of those `n` (or of all there are), so that a segment that starts in a patch does not
/// measure the dip from itself. It lags a trend by `BASELINE_S / 2`: 2 g on a 3 m/s^2 speed
/// ramp at 40 km/h, about 4 g while an IEPE level settles at its fastest (30 % slip ramp, 0.1 Hz).
#[derive(Debug, Clone, Default)]
pub(crate) struct Detrend {
    n: usize,
    win: VecDeque<f64>,
    sum: f64,
    /// The first `n` values are out.
    full: bool,
}

impl Detrend {
    pub(crate) fn new(n: usize) -> Detrend {
        Detrend { n: n.max(1), win: VecDeque::with_capacity(n.max(1)), sum: 0.0, full: false }
    }

    /// Start a new segment.
    pub(crate) fn reset(&mut self) {
        self.win.clear();
        self.sum = 0.0;
        self.full = false;
    }

    /// The next value of the segment.
    pub(crate) fn push(&mut self, v: f64, mut out: impl FnMut(f64)) {
        if self.full {
            self.sum -= self.win.pop_front().unwrap_or(0.0);
        }
        self.win.push_back(v);
        self.sum += v;
        if self.full {
            out(v - self.sum / self.n as f64);
        } else if self.win.len() == self.n {
            self.full = true;
            self.head(out);
        }
    }

    /// The segment's end: the values still held, when it is shorter than the window.
    pub(crate) fn flush(&mut self, out: impl FnMut(f64)) {
        if !self.full {
            self.head(out);
        }
        self.reset();
    }

    fn head(&self, mut out: impl FnMut(f64)) {
        let mean = self.sum / self.win.len() as f64;
        for &v in &self.win {
            out(v - mean);
        }
    }
}

/// The passage scale of a set of `dz` values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    /// `S`, g: minus the 1 % quantile of `dz`.
    pub dip_g: f64,
    /// The median absolute deviation of `dz`, g.
    pub spread_g: f64,
}

impl Scale {
    /// The scale of `v` (reordered in place).
    pub(crate) fn of(v: &mut [f64]) -> Scale {
        if v.is_empty() {
            return Scale { dip_g: f64::NAN, spread_g: f64::NAN };
        }
        let k = ((v.len() - 1) as f64 * SCALE_QUANTILE) as usize;
        let (_, &mut q, _) = v.select_nth_unstable_by(k, f64::total_cmp);
        let med = median_of(v);
        for x in v.iter_mut() {
            *x = (*x - med).abs();
        }
        Scale { dip_g: -q, spread_g: median_of(v) }
    }

    /// Whether the values hold dips: `S` finite, positive and above `SPREAD_RATIO` (4) deviations.
    pub fn has_dips(&self) -> bool {
        self.dip_g.is_finite() && self.dip_g > 0.0 && self.dip_g > SPREAD_RATIO * self.spread_g
    }
}

/// The passage hysteresis over `(az, dz)` in sample order (indices are the caller's).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Hysteresis {
    enter: f64,
    exit: f64,
    /// The open passage: its first index, its az minimum so far and where that is (the first).
    pub(crate) open: Option<(usize, f64, usize)>,
}

impl Hysteresis {
    pub(crate) fn new(scale: &Scale) -> Hysteresis {
        Hysteresis { enter: -ENTER * scale.dip_g, exit: -EXIT * scale.dip_g, open: None }
    }

    /// Sample `i`: a passage `(r0, i, depth, at)` when it ends here.
    pub(crate) fn step(&mut self, i: usize, z: f64, dz: f64) -> Option<(usize, usize, f64, usize)> {
        match self.open {
            None => {
                if dz < self.enter {
                    self.open = Some((i, z, i));
                }
                None
            }
            Some((r0, d, at)) => {
                if dz > self.exit {
                    self.open = None;
                    return Some((r0, i, d, at));
                }
                if z < d {
                    self.open = Some((r0, z, i));
                }
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trailing_mean_after_the_first_window() {
        let run = |x: &[f64]| {
            let mut d = Detrend::new(3);
            let mut got = Vec::new();
            for &v in x {
                d.push(v, |r| got.push(r));
            }
            d.flush(|r| got.push(r));
            got
        };
        let close = |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        let got = run(&[1.0, 2.0, 3.0, 4.0, 5.0, 9.0]);
        assert!(close(&got, &[-1.0, 0.0, 1.0, 1.0, 1.0, 3.0]), "{got:?}");
        let got = run(&[1.0, 3.0]);
        assert!(close(&got, &[-1.0, 1.0]), "{got:?}");
        assert!(run(&[]).is_empty());
    }

    #[test]
    fn scale_refuses_noise_and_finds_dips() {
        // Deterministic pseudo-noise of deviation ~1: no dips.
        let noise: Vec<f64> =
            (0..10_000u64).map(|i| ((i * 2_654_435_761 % 1000) as f64 / 1000.0 - 0.5) * 3.4).collect();
        let mut v = noise.clone();
        assert!(!Scale::of(&mut v).has_dips(), "{:?}", Scale::of(&mut noise.clone()));
        // The same with a dip of -50 every 100 samples, 6 samples wide.
        let mut v: Vec<f64> = noise.iter().enumerate().map(|(i, &x)| if i % 100 < 6 { x - 50.0 } else { x }).collect();
        let s = Scale::of(&mut v);
        assert!(s.has_dips() && (s.dip_g - 50.0).abs() < 2.0, "{s:?}");
    }

    #[test]
    fn passages_with_hysteresis_on_dz_centred_on_the_az_minimum() {
        // S = 10: enter below -2.5, leave above -1.5; chatter between stays inside.
        let h = |z: &[f64], dz: &[f64]| {
            let mut p = Hysteresis::new(&Scale { dip_g: 10.0, spread_g: 1.0 });
            let got: Vec<_> = z.iter().zip(dz).enumerate().filter_map(|(i, (&z, &dz))| p.step(i, z, dz)).collect();
            (got, p.open)
        };
        let dz = [0.0, -3.0, -2.0, -3.0, -1.6, 0.0, 0.0, -5.0, -4.0];
        // az's minimum decides the centre, not dz's.
        let z = [9.0, 2.0, 1.0, 2.0, 3.4, 9.0, 10.0, 1.0, 0.5];
        let (got, open) = h(&z, &dz);
        assert_eq!(got, vec![(1, 5, 1.0, 2)]);
        assert_eq!(open, Some((7, 0.5, 8)));
    }
}
