//! Butterworth low-pass design in second-order sections, as scipy 1.17
//! `signal.butter(N, Wn, btype='low', output='sos', fs=fs)` computes it (METHOD.md §3.1).
//!
//! The steps are scipy's, in scipy's floating-point order:
//!
//! 1. analog prototype (`buttap`): no zeros, poles `p_m = -exp(i*pi*m/(2N))` for
//!    `m = -N+1, -N+3, ..., N-1`, gain 1;
//! 2. pre-warping with `fs = 2` (normalised frequency `Wn = fc / (fs_hz/2)`):
//!    `wo = 2*fs*tan(pi*Wn/fs) = 4*tan(pi*Wn/2)`, then `lp2lp_zpk`: `p <- wo*p`, `k <- wo^N`;
//! 3. bilinear transform (`bilinear_zpk`, `fs2 = 2*fs = 4`): `p_z = (fs2 + p)/(fs2 - p)`,
//!    `N` zeros at `z = -1`, `k_z = k * Re(1 / prod(fs2 - p))`;
//! 4. `zpk2sos(pairing='nearest')`: for odd `N` a pole and a zero at the origin are added; the
//!    sections are built from the last one backwards, each time taking the remaining pole
//!    closest to the unit circle (`argmin |1 - |p||`), its conjugate (or, for a real pole, the
//!    next real pole closest to the circle), and the zeros nearest to it; the gain goes into the
//!    first section's numerator.
//!
//! Complex arithmetic follows numpy's scalar kernels: products `(ar*br - ai*bi, ar*bi + ai*br)`
//! without fused multiply-add, Smith's division (so `1j*pi*m/(2N)` is `pi*m * (1/(2N))`), and
//! `|z|` by `hypot`. Only the last bit of a coefficient depends on these choices; with them the
//! fixtures match bit for bit.

use super::DspError;

/// The largest filter order accepted by [`butter_lowpass_sos`].
pub const MAX_ORDER: usize = 40;

/// A complex number with numpy's operation order (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
struct C {
    re: f64,
    im: f64,
}

impl C {
    const fn new(re: f64, im: f64) -> C {
        C { re, im }
    }
    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
    fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }
    fn mul(self, o: C) -> C {
        C::new(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)
    }
    fn scale(self, s: f64) -> C {
        C::new(s * self.re, s * self.im)
    }
    /// Smith's algorithm, as numpy's complex divide.
    fn div(self, o: C) -> C {
        let (ar, ai, br, bi) = (self.re, self.im, o.re, o.im);
        if br.abs() >= bi.abs() {
            let rat = bi / br;
            let scl = 1.0 / (br + bi * rat);
            C::new((ar + ai * rat) * scl, (ai - ar * rat) * scl)
        } else {
            let rat = br / bi;
            let scl = 1.0 / (bi + br * rat);
            C::new((ar * rat + ai) * scl, (ai * rat - ar) * scl)
        }
    }
    fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
    fn is_real(self) -> bool {
        self.im == 0.0
    }
}

/// Design a digital Butterworth low-pass filter as second-order sections `[b0, b1, b2, 1, a1, a2]`,
/// matching scipy's `butter(order, cutoff_hz, output='sos', fs=fs_hz)`.
///
/// `order`: 1..=[`MAX_ORDER`]; `cutoff_hz`: the -3 dB frequency, `0 < cutoff_hz < fs_hz/2`;
/// `fs_hz`: the sample rate, finite and > 0. Returns `ceil(order/2)` sections.
pub fn butter_lowpass_sos(order: usize, cutoff_hz: f64, fs_hz: f64) -> Result<Vec<[f64; 6]>, DspError> {
    if order == 0 || order > MAX_ORDER {
        return Err(DspError::InvalidOrder { order, max: MAX_ORDER });
    }
    if !fs_hz.is_finite() || fs_hz <= 0.0 {
        return Err(DspError::InvalidSampleRate { fs_hz });
    }
    if !cutoff_hz.is_finite() || cutoff_hz <= 0.0 || cutoff_hz >= fs_hz / 2.0 {
        return Err(DspError::InvalidCutoff { cutoff_hz, fs_hz });
    }
    let n = order;
    // scipy: Wn = Wn / (fs/2), then fs = 2, warped = 2*fs*tan(pi*Wn/fs).
    let wn = cutoff_hz / (fs_hz / 2.0);
    let fs = 2.0;
    let warped = 2.0 * fs * (std::f64::consts::PI * wn / fs).tan();

    // buttap + lp2lp_zpk: p = wo * (-exp(i*pi*m/(2N))), k = wo^N.
    let mut poles: Vec<C> = (0..n)
        .map(|j| {
            let m = -(n as f64) + 1.0 + 2.0 * j as f64;
            // numpy divides the complex `1j*pi*m` by the real `2N` with Smith's algorithm,
            // i.e. multiplies by the reciprocal.
            let theta = (std::f64::consts::PI * m) * (1.0 / (2.0 * n as f64));
            C::new(-theta.cos(), -theta.sin()).scale(warped)
        })
        .collect();
    let k_analog = warped.powf(n as f64);

    // bilinear_zpk with fs2 = 4.
    let fs2 = C::new(2.0 * fs, 0.0);
    let mut prod = C::new(1.0, 0.0);
    for (i, p) in poles.iter_mut().enumerate() {
        let d = fs2.sub(*p);
        prod = if i == 0 { d } else { prod.mul(d) };
        *p = fs2.add(*p).div(d);
    }
    let k = k_analog * C::new(1.0, 0.0).div(prod).re;
    let mut zeros: Vec<C> = vec![C::new(-1.0, 0.0); n];

    // zpk2sos, pairing 'nearest'.
    let n_sections = n.div_ceil(2);
    if n % 2 == 1 {
        poles.push(C::new(0.0, 0.0));
        zeros.push(C::new(0.0, 0.0));
    }
    let mut p = cplxreal(&poles);
    let mut z = cplxreal(&zeros);
    let mut sos = vec![[0.0; 6]; n_sections];
    for si in (0..n_sections).rev() {
        let i1 = idx_worst(&p, |_| true).ok_or(DspError::Design { what: "ran out of poles" })?;
        let p1 = p.remove(i1);
        let n_real_left = p.iter().filter(|q| q.is_real()).count();
        let section = if p1.is_real() && n_real_left == 0 {
            // Special case (1): the last real pole, with the nearest real zero, as [z1, 0], [p1, 0].
            let iz = nearest(&z, p1, Which::Real).ok_or(DspError::Design { what: "no real zero left" })?;
            let z1 = z.remove(iz);
            single_section(&[z1, C::new(0.0, 0.0)], &[p1, C::new(0.0, 0.0)])
        } else {
            // Special case (2) needs complex zeros, which a Butterworth low-pass never has.
            let p2 = if p1.is_real() {
                let i2 = idx_worst(&p, |q| q.is_real()).ok_or(DspError::Design { what: "no second real pole" })?;
                p.remove(i2)
            } else {
                C::new(p1.re, -p1.im)
            };
            match nearest(&z, p1, Which::Any) {
                Some(iz) => {
                    let z1 = z.remove(iz);
                    if !z1.is_real() {
                        single_section(&[z1, C::new(z1.re, -z1.im)], &[p1, p2])
                    } else if let Some(iz2) = nearest(&z, p1, Which::Real) {
                        let z2 = z.remove(iz2);
                        single_section(&[z1, z2], &[p1, p2])
                    } else {
                        single_section(&[z1], &[p1, p2])
                    }
                }
                None => single_section(&[], &[p1, p2]),
            }
        };
        if let Some(s) = sos.get_mut(si) {
            *s = section;
        }
    }
    if let Some(first) = sos.first_mut() {
        for c in first.iter_mut().take(3) {
            *c *= k;
        }
    }
    Ok(sos)
}

/// scipy `_cplxreal`: conjugate pairs reduced to the member with positive imaginary part, sorted
/// by real part then |imag|, followed by the real values sorted; returned as one list.
fn cplxreal(v: &[C]) -> Vec<C> {
    let tol = 100.0 * f64::EPSILON;
    let mut sorted: Vec<C> = v.to_vec();
    sorted.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.abs().total_cmp(&b.im.abs())));
    let mut reals = Vec::new();
    let mut pos = Vec::new();
    let mut neg = Vec::new();
    for c in sorted {
        if c.im.abs() <= tol * c.abs() {
            reals.push(C::new(c.re, 0.0));
        } else if c.im > 0.0 {
            pos.push(c);
        } else {
            neg.push(c);
        }
    }
    // Average each pair (exact for the exactly conjugate poles of a Butterworth design).
    let mut out: Vec<C> =
        pos.iter().zip(neg.iter()).map(|(a, b)| C::new((a.re + b.re) / 2.0, (a.im - b.im) / 2.0)).collect();
    out.extend(reals);
    out
}

/// `argmin |1 - |p||` over the entries of `p` that `keep` accepts (first on ties).
fn idx_worst(p: &[C], keep: impl Fn(&C) -> bool) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, q) in p.iter().enumerate() {
        if !keep(q) {
            continue;
        }
        let d = (1.0 - q.abs()).abs();
        if best.is_none_or(|(_, b)| d < b) {
            best = Some((i, d));
        }
    }
    best.map(|(i, _)| i)
}

#[derive(Clone, Copy)]
enum Which {
    Real,
    Any,
}

/// scipy `_nearest_real_complex_idx`: the index of the entry of `fro` nearest to `to`.
fn nearest(fro: &[C], to: C, which: Which) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, q) in fro.iter().enumerate() {
        if matches!(which, Which::Real) && !q.is_real() {
            continue;
        }
        let d = q.sub(to).abs();
        if best.is_none_or(|(_, b)| d < b) {
            best = Some((i, d));
        }
    }
    best.map(|(i, _)| i)
}

/// numpy `poly`: the monic polynomial with the given roots, by repeated convolution with
/// `[1, -root]`; the real part (the roots come in conjugate pairs or are real).
fn poly(roots: &[C]) -> Vec<f64> {
    let mut a: Vec<C> = vec![C::new(1.0, 0.0)];
    for r in roots {
        let m = C::new(-r.re, -r.im);
        let mut next = vec![C::new(0.0, 0.0); a.len() + 1];
        for (i, ai) in a.iter().enumerate() {
            if let Some(slot) = next.get_mut(i) {
                *slot = slot.add(*ai);
            }
            if let Some(slot) = next.get_mut(i + 1) {
                *slot = slot.add(ai.mul(m));
            }
        }
        a = next;
    }
    a.iter().map(|c| c.re).collect()
}

/// scipy `_single_zpksos` with unit gain: `b` and `a` right-aligned in a 6-vector.
fn single_section(z: &[C], p: &[C]) -> [f64; 6] {
    let b = poly(z);
    let a = poly(p);
    let mut s = [0.0; 6];
    for (slot, v) in s[3 - b.len().min(3)..3].iter_mut().zip(b.iter()) {
        *slot = *v;
    }
    for (slot, v) in s[6 - a.len().min(3)..6].iter_mut().zip(a.iter()) {
        *slot = *v;
    }
    s
}
