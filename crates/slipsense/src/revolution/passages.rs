//! Steps 3 and 4 of pre-processing: the patch passages and the revolutions they mark, found alike on both sensor chains
//! (SIMULATOR.md, "Sensor chains and the rig as they are"). The steps are the core's
//! ([`slipsense_core::passages`]), in `f64`; this is how they work.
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
//!
//! The revolutions: passages closer than half a revolution to a deeper one are spurious; the
//! rest count revolutions (`lost_steps`), with the revolutions lost between them inside a
//! segment, across non-finite samples and across a time gap (`gap_skips`).

use slipsense_core::passages as core_passages;

pub(crate) use core_passages::{
    encoder_quarter, find_passages, local_period, local_period_encoder, median_of, window_samples, Found,
};
pub use core_passages::{BASELINE_S, SPREAD_RATIO};

/// The passage scale of a set of `dz` values (the core's, in `f64`).
pub type Scale = core_passages::Scale<f64>;
/// The moving mean of `dz`, its window on the heap.
pub(crate) type Detrend = core_passages::Detrend<f64, Vec<f64>>;
pub(crate) type Hysteresis = core_passages::Hysteresis<f64>;
pub(crate) type Candidate = core_passages::Candidate<f64>;
pub(crate) type Spurious = core_passages::Spurious<f64>;
pub(crate) type RevolutionCounter = core_passages::RevolutionCounter<f64>;
pub(crate) type Refined = core_passages::Refined<f64>;

/// A moving mean over `n` samples.
pub(crate) fn detrend(n: usize) -> Detrend {
    Detrend::new(n, vec![0.0; n.max(1)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use slipsense_core::SkipReason;

    #[test]
    fn trailing_mean_after_the_first_window() {
        let run = |x: &[f64]| {
            let mut d = detrend(3);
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

    /// A candidate of segment `seg` at sample `c`, time `t` and angle `theta`, of depth `depth`.
    fn cand(seg: usize, c: usize, t: f64, theta: f64, depth: f64) -> Candidate {
        Candidate::new(seg, c, t, theta, depth)
    }

    #[test]
    fn spurious_keeps_the_deeper_within_half_a_revolution_and_settles_on_the_next() {
        let revs = |a: &Candidate, b: &Candidate| a.revs_to(b, true, f64::NAN);
        let mut s = Spurious::default();
        assert!(s.push(cand(0, 100, 0.0, 0.0, -5.0), revs).is_none());
        // 0.3 revolutions on and deeper: replaces the tentative one, settles nothing.
        assert!(s.push(cand(0, 130, 0.03, 108.0, -8.0), revs).is_none());
        // 0.4 on and shallower: dropped.
        assert!(s.push(cand(0, 140, 0.04, 144.0, -1.0), revs).is_none());
        assert_eq!(s.tentative.map(|c| c.c), Some(130));
        // A full revolution on settles the deeper one.
        assert_eq!(s.push(cand(0, 230, 0.13, 468.0, -7.0), revs).map(|c| c.c), Some(130));
        // Another segment settles whatever the angle.
        assert_eq!(s.push(cand(1, 240, 0.14, 470.0, -7.0), revs).map(|c| c.c), Some(230));
        // Early settling only half a revolution or more after it.
        assert!(s.settle(0.49).is_none());
        assert_eq!(s.settle(0.5).map(|c| c.c), Some(240));
    }

    #[test]
    fn counter_steps_follow_the_local_period_through_a_speed_change() {
        // Without an encoder: passages 0.1 s apart, then 0.05 s apart (twice the speed), one lost.
        let mut k = RevolutionCounter::new(false, 0.1);
        let times = [0.0, 0.1, 0.2, 0.25, 0.3, 0.4];
        let mut cands: Vec<Candidate> =
            times.iter().enumerate().map(|(i, &t)| cand(0, 1000 * i, t, 0.0, -1.0)).collect();
        for c in cands.iter_mut().take(5) {
            k.accept(c);
        }
        // 0.25 after 0.2 is half the local 0.1 s: one step (rounding), and the local period
        // becomes 0.05 s.
        assert!((k.local - 0.05).abs() < 1e-12, "{}", k.local);
        // The spurious test after a passage one local period on (0.35 s): its period is that
        // spacing, so a dip at 0.38 s lies 0.6 revolutions on and is a passage (batch's median
        // spacing, 0.1 s, would have made it 0.3 and dropped it).
        let (a, b) = (cand(0, 7000, 0.35, 0.0, -1.0), cand(0, 7600, 0.38, 0.0, -1.0));
        let p = k.spurious_period(&a);
        assert!((p - 0.05).abs() < 1e-12, "{p}");
        assert!((a.revs_to(&b, false, p) - 0.6).abs() < 1e-9);
        // 0.4 after 0.3 is two steps (one revolution lost) at the local period.
        k.accept(&mut cands[5]);
        let steps: Vec<usize> = cands.iter().map(|c| c.step).collect();
        assert_eq!(steps, vec![0, 1, 1, 1, 1, 2]);
        assert_eq!(cands[5].back, None);
        // The period of a revolution: the mean of its single-revolution spacings.
        assert_eq!(local_period(Some(0.1), Some(0.05), 9.0), (0.1 + 0.05) / 2.0);
        assert_eq!(local_period(None, Some(0.05), 9.0), 0.05);
        assert_eq!(local_period(None, None, 9.0), 9.0);
    }

    #[test]
    fn index_counts_the_revolutions_lost_inside_a_segment_and_across_breaks() {
        let mut k = RevolutionCounter::new(true, 0.1);
        let mut lost = Vec::new();
        let mut at = |c: Candidate| {
            let mut c = Candidate { period_s: 0.1, ..c };
            k.accept(&mut c);
            // Segment 0 then 1 across non-finite samples, then 2 across a gap of 1 s.
            let between = |from: usize, to: usize| (to == 2 && from < 2, (0.95, 1.9));
            k.index(&c, between, |r, why| lost.push((r, why)))
        };
        assert_eq!(at(cand(0, 0, 0.0, 0.0, -1.0)), 0);
        assert_eq!(at(cand(0, 1000, 0.1, 360.0, -1.0)), 1);
        // Three revolutions on by angle: two lost without a passage.
        assert_eq!(at(cand(0, 4000, 0.4, 1440.0, -1.0)), 4);
        // The next segment, 0.3 s on: two lost to the non-finite samples.
        assert_eq!(at(cand(1, 7000, 0.7, 0.0, -1.0)), 7);
        // Across the gap (0.95 .. 1.9 s), 1.3 s on: only the revolutions whose spans hold an edge
        // count as gap skips (the first after the passage before, the last before the one after).
        assert_eq!(at(cand(2, 8000, 2.0, 0.0, -1.0)), 20);
        use SkipReason::{Gap, Nan, NoPatch};
        assert_eq!(lost, vec![(2, NoPatch), (3, NoPatch), (5, Nan), (6, Nan), (8, Gap), (19, Gap)]);
    }
}
