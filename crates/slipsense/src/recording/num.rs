//! Exact decimal <-> `f64` conversion for the text formats.
//!
//! Writing uses `ryu` (the shortest decimal that reads back to the same `f64`). Reading takes a
//! fast path for plain decimals `[-+]digits[.digits][e[-+]digits]` whose significand `m` has at
//! most 19 digits, `m <= 2^53` and decimal exponent `|e| <= 22`: then `m` and `10^|e|` are both
//! exact doubles and one IEEE multiplication or division rounds correctly (Clinger 1990, the fast
//! path of every correct strtod), so the result is the correctly rounded value. Everything else
//! goes to `str::parse::<f64>`, which is correctly rounded too (Eisel-Lemire with a big-number
//! fallback). Either way the value read is the nearest double to the text.
//!
//! The CSV recording reader parses fields in place with `fast_float2::parse_partial` (the same
//! Eisel-Lemire algorithm with a big-number fallback, correctly rounded, and it reports where the
//! number ends, so splitting and parsing are one pass); the tests below check it against std.

/// Exact powers of ten, `10^0 .. 10^22` (all exactly representable).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parse a decimal number exactly (correctly rounded). `None` if the text is not a number.
/// Non-finite spellings (`NaN`, `inf`) parse to non-finite values; the caller rejects them.
#[inline]
pub(crate) fn parse_f64(s: &[u8]) -> Option<f64> {
    if let Some(v) = fast_path(s) {
        return Some(v);
    }
    std::str::from_utf8(s).ok()?.parse::<f64>().ok()
}

#[inline]
fn fast_path(s: &[u8]) -> Option<f64> {
    let mut i = 0;
    let neg = match s.first() {
        Some(b'-') => {
            i = 1;
            true
        }
        Some(b'+') => {
            i = 1;
            false
        }
        _ => false,
    };
    let mut m: u64 = 0;
    let mut digits = 0u32;
    let mut any = false;
    let mut exp: i32 = 0;
    while let Some(&c) = s.get(i) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        any = true;
        if m != 0 || d != 0 {
            digits += 1;
        }
        m = m.wrapping_mul(10).wrapping_add(d as u64);
        i += 1;
    }
    if s.get(i) == Some(&b'.') {
        i += 1;
        while let Some(&c) = s.get(i) {
            let d = c.wrapping_sub(b'0');
            if d > 9 {
                break;
            }
            any = true;
            if m != 0 || d != 0 {
                digits += 1;
            }
            m = m.wrapping_mul(10).wrapping_add(d as u64);
            exp -= 1;
            i += 1;
        }
    }
    if !any || digits > 19 {
        return None;
    }
    if let Some(&c) = s.get(i) {
        if c != b'e' && c != b'E' {
            return None;
        }
        i += 1;
        let eneg = match s.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        let mut e: i32 = 0;
        let start = i;
        while let Some(&c) = s.get(i) {
            let d = c.wrapping_sub(b'0');
            if d > 9 || e > 10_000 {
                return None;
            }
            e = e * 10 + d as i32;
            i += 1;
        }
        if i == start {
            return None;
        }
        exp += if eneg { -e } else { e };
    }
    if m > (1u64 << 53) {
        return None;
    }
    let v = m as f64;
    let v = if exp >= 0 {
        *POW10.get(exp as usize)? * v
    } else {
        v / *POW10.get((-exp) as usize)?
    };
    Some(if neg { -v } else { v })
}

/// Append the shortest round-trip decimal of `v` to `out` (`ryu`; `NaN`/`inf` spelled out).
#[inline]
pub(crate) fn push_f64(out: &mut Vec<u8>, buf: &mut ryu::Buffer, v: f64) {
    out.extend_from_slice(buf.format(v).as_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_path_agrees_with_std_bit_for_bit() {
        // Reference: core::str::parse::<f64> (correctly rounded).
        let cases = [
            "0",
            "-0",
            "0.0",
            "-0.0",
            "1",
            "1.5",
            "123456789012345",
            "0.1",
            "0.3",
            "84.91234567890123",
            "9007199254740993",
            "1e22",
            "1e23",
            "1.7976931348623157e308",
            "5e-324",
            "2.2250738585072014e-308",
            "-4.0e-2",
            "3.5E+2",
            "12345678901234567890",
            ".5",
            "5.",
            "1e-22",
            "123.456e-5",
        ];
        for c in cases {
            let want: f64 = c.parse().unwrap();
            let got = parse_f64(c.as_bytes()).unwrap();
            assert_eq!(got.to_bits(), want.to_bits(), "{c}");
        }
        for bad in ["", "-", ".", "e5", "1e", "1x", "1.2.3", "--1"] {
            assert!(parse_f64(bad.as_bytes()).is_none(), "{bad}");
        }
        assert!(parse_f64(b"NaN").unwrap().is_nan());
    }

    #[test]
    fn round_trip_of_pseudo_random_doubles() {
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut buf = ryu::Buffer::new();
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if !v.is_finite() {
                continue;
            }
            for v in [
                v,
                (x % 100_000) as f64 / 1000.0,
                v.rem_euclid(200.0) - 100.0,
            ] {
                let mut out = Vec::new();
                push_f64(&mut out, &mut buf, v);
                assert_eq!(parse_f64(&out).unwrap().to_bits(), v.to_bits());
                out.push(b',');
                let (w, used) = fast_float2::parse_partial::<f64, _>(&out).unwrap();
                assert_eq!((w.to_bits(), used), (v.to_bits(), out.len() - 1));
                // 17 significant digits that are not the shortest form: compare with std.
                let long = format!("{v:.16e}");
                let want: f64 = long.parse().unwrap();
                assert_eq!(
                    fast_float2::parse::<f64, _>(&long).unwrap().to_bits(),
                    want.to_bits(),
                    "{long}"
                );
            }
        }
    }
}
