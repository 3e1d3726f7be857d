//! Colours of the report's figures: a qualitative palette for named series and the viridis
//! colour map for scalar-coloured curves and points.
//!
//! The palette is matplotlib's `tab10` (Vega's category10). Viridis is sampled from matplotlib's
//! `viridis` at the 11 points `t = 0, 0.1, ..., 1` and interpolated linearly in sRGB between them:
//! for `t` in `[t_k, t_{k+1}]`, `c(t) = c_k + (t - t_k) / 0.1 · (c_{k+1} - c_k)`, rounded to the
//! nearest 8-bit value. The interpolation keeps the map's monotone lightness within about one
//! 8-bit step of matplotlib's 256-entry table.

/// An 8-bit sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// The colour as a CSS/SVG hex string, e.g. `#1f77b4`.
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }

    /// Parse `#rrggbb`; `None` for anything else.
    pub fn from_hex(s: &str) -> Option<Self> {
        let h = s.strip_prefix('#')?;
        if h.len() != 6 || !h.is_ascii() {
            return None;
        }
        let byte = |i: usize| h.get(i..i + 2).and_then(|p| u8::from_str_radix(p, 16).ok());
        Some(Rgb(byte(0)?, byte(2)?, byte(4)?))
    }

    /// Mix with white: `fraction = 0` keeps the colour, `1` gives white (clamped to `[0, 1]`).
    pub fn lighten(self, fraction: f64) -> Self {
        let f = if fraction.is_finite() {
            fraction.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let m = |c: u8| (f64::from(c) + (255.0 - f64::from(c)) * f).round() as u8;
        Rgb(m(self.0), m(self.1), m(self.2))
    }
}

/// matplotlib's `tab10` palette, in order.
pub const PALETTE: [Rgb; 10] = [
    Rgb(0x1f, 0x77, 0xb4),
    Rgb(0xff, 0x7f, 0x0e),
    Rgb(0x2c, 0xa0, 0x2c),
    Rgb(0xd6, 0x27, 0x28),
    Rgb(0x94, 0x67, 0xbd),
    Rgb(0x8c, 0x56, 0x4b),
    Rgb(0xe3, 0x77, 0xc2),
    Rgb(0x7f, 0x7f, 0x7f),
    Rgb(0xbc, 0xbd, 0x22),
    Rgb(0x17, 0xbe, 0xcf),
];

/// The `i`-th colour of [`PALETTE`], cycling.
pub fn palette(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

/// matplotlib `viridis` at `t = 0, 0.1, ..., 1`.
const VIRIDIS: [Rgb; 11] = [
    Rgb(0x44, 0x01, 0x54),
    Rgb(0x48, 0x24, 0x75),
    Rgb(0x41, 0x44, 0x87),
    Rgb(0x35, 0x5f, 0x8d),
    Rgb(0x2a, 0x78, 0x8e),
    Rgb(0x21, 0x91, 0x8c),
    Rgb(0x22, 0xa8, 0x84),
    Rgb(0x44, 0xbf, 0x70),
    Rgb(0x7a, 0xd1, 0x51),
    Rgb(0xbd, 0xdf, 0x26),
    Rgb(0xfd, 0xe7, 0x25),
];

/// A continuous colour map from `t` in `[0, 1]` to a colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Colormap {
    /// matplotlib's viridis: dark purple (low) through teal to yellow (high). Default.
    #[default]
    Viridis,
    /// Light grey (low) to black (high), for print.
    Greys,
}

impl Colormap {
    /// The colour at `t`; `t` is clamped to `[0, 1]`, and a non-finite `t` gives the middle.
    pub fn at(self, t: f64) -> Rgb {
        let t = if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.5
        };
        match self {
            Colormap::Viridis => {
                let pos = t * 10.0;
                let k = (pos.floor() as usize).min(9);
                let f = pos - k as f64;
                let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
                let lerp =
                    |x: u8, y: u8| (f64::from(x) + f * (f64::from(y) - f64::from(x))).round() as u8;
                Rgb(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
            }
            Colormap::Greys => {
                let v = (220.0 * (1.0 - t)).round() as u8;
                Rgb(v, v, v)
            }
        }
    }

    /// The colour of `value` on the scale `[lo, hi]`: `at((value - lo) / (hi - lo))`; a
    /// degenerate scale (`hi <= lo`) gives the middle colour.
    pub fn map(self, value: f64, lo: f64, hi: f64) -> Rgb {
        if hi > lo {
            self.at((value - lo) / (hi - lo))
        } else {
            self.at(0.5)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_hits_its_anchors_and_interpolates_between() {
        // Anchors: matplotlib 3.x `viridis(np.linspace(0, 1, 11))` as hex.
        assert_eq!(Colormap::Viridis.at(0.0), Rgb(0x44, 0x01, 0x54));
        assert_eq!(Colormap::Viridis.at(0.5), Rgb(0x21, 0x91, 0x8c));
        assert_eq!(Colormap::Viridis.at(1.0), Rgb(0xfd, 0xe7, 0x25));
        // Halfway between 0.9 (#bddf26) and 1.0 (#fde725): (189+253)/2 = 221, (223+231)/2 = 227,
        // (38+37)/2 = 37.5 -> 38 (round half away from zero).
        assert_eq!(Colormap::Viridis.at(0.95), Rgb(221, 227, 38));
        assert_eq!(Colormap::Viridis.at(-3.0), Colormap::Viridis.at(0.0));
        assert_eq!(Colormap::Viridis.at(7.0), Colormap::Viridis.at(1.0));
        assert_eq!(Colormap::Viridis.at(f64::NAN), Colormap::Viridis.at(0.5));
    }

    #[test]
    fn map_scales_and_survives_a_degenerate_scale() {
        assert_eq!(
            Colormap::Viridis.map(5.0, 0.0, 10.0),
            Colormap::Viridis.at(0.5)
        );
        assert_eq!(
            Colormap::Viridis.map(5.0, 3.0, 3.0),
            Colormap::Viridis.at(0.5)
        );
        assert_eq!(Colormap::Greys.map(10.0, 0.0, 10.0), Rgb(0, 0, 0));
    }

    #[test]
    fn hex_round_trips() {
        for c in PALETTE {
            assert_eq!(Rgb::from_hex(&c.hex()), Some(c));
        }
        assert_eq!(Rgb::from_hex("#12345"), None);
        assert_eq!(Rgb::from_hex("123456"), None);
        assert_eq!(Rgb(0, 128, 255).lighten(1.0), Rgb(255, 255, 255));
        assert_eq!(Rgb(0, 128, 255).lighten(0.0), Rgb(0, 128, 255));
    }
}
