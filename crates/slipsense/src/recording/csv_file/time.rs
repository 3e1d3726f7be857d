//! ISO-8601 timestamps in a time column (issue 9: "ISO-8601 timestamps as time"): the column is
//! read as seconds from the first row's timestamp, `t_s = (ns - ns_0) / 1e9` with both times in
//! integer nanoseconds, so the difference is exact and only the final division rounds.
//!
//! Accepted: `YYYY-MM-DD` then `T` or one space, `hh:mm[:ss[.fraction]]` (fraction up to 9 digits;
//! `,` as in ISO 8601 too), then optionally `Z` or `+hh[:mm]`/`-hh[:mm]`. A time without a zone is
//! taken as UTC (every row of a file is in the same zone, so differences are right unless the
//! logger's clock crossed a daylight-saving change). `/` is accepted in the date too (Excel).

/// Nanoseconds since 1970-01-01T00:00:00Z of an ISO-8601 timestamp, `None` if it is not one.
pub(in crate::recording) fn parse_iso_ns(s: &[u8]) -> Option<i64> {
    if s.len() < 16 || s.len() > 40 {
        return None;
    }
    let num = |r: std::ops::Range<usize>| -> Option<i64> {
        let mut v = 0i64;
        for &c in s.get(r)? {
            if !c.is_ascii_digit() {
                return None;
            }
            v = v * 10 + i64::from(c - b'0');
        }
        Some(v)
    };
    let sep = |i: usize, ok: &[u8]| s.get(i).is_some_and(|c| ok.contains(c));
    if !(sep(4, b"-/") && sep(7, b"-/") && sep(10, b"T ") && sep(13, b":")) {
        return None;
    }
    let (y, mo, d, h, mi) = (num(0..4)?, num(5..7)?, num(8..10)?, num(11..13)?, num(14..16)?);
    let mut i = 16;
    let mut sec = 0;
    let mut frac_ns = 0i64;
    if sep(16, b":") {
        sec = num(17..19)?;
        i = 19;
        if sep(19, b".,") {
            i = 20;
            let mut scale = 100_000_000i64;
            let mut digits = 0;
            while let Some(&c) = s.get(i).filter(|c| c.is_ascii_digit()) {
                if digits < 9 {
                    frac_ns += i64::from(c - b'0') * scale;
                    scale /= 10;
                }
                digits += 1;
                i += 1;
            }
            if digits == 0 {
                return None;
            }
        }
    }
    let offset_s = match s.get(i..)? {
        [] | [b'Z' | b'z'] => 0,
        [sign @ (b'+' | b'-'), rest @ ..] => {
            let (oh, om) = match rest {
                [a, b] => (two(*a, *b)?, 0),
                [a, b, b':', c, d] | [a, b, c, d] => (two(*a, *b)?, two(*c, *d)?),
                _ => return None,
            };
            if oh > 23 || om > 59 {
                return None;
            }
            let o = oh * 3600 + om * 60;
            if *sign == b'+' {
                o
            } else {
                -o
            }
        }
        _ => return None,
    };
    if !(1..=12).contains(&mo) || d < 1 || d > days_in_month(y, mo) || h > 23 || mi > 59 || sec > 60 {
        return None;
    }
    let days = days_from_civil(y, mo, d);
    let secs = days * 86_400 + h * 3600 + mi * 60 + sec - offset_s;
    secs.checked_mul(1_000_000_000)?.checked_add(frac_ns)
}

fn two(a: u8, b: u8) -> Option<i64> {
    (a.is_ascii_digit() && b.is_ascii_digit()).then(|| i64::from(a - b'0') * 10 + i64::from(b - b'0'))
}

fn leap(y: i64) -> bool {
    (y % 4 == 0 && y % 100 != 0) || y % 400 == 0
}

fn days_in_month(y: i64, m: i64) -> i64 {
    match m {
        2 if leap(y) => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

/// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's `days_from_civil`).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Seconds from `ns0` to `ns`.
pub(super) fn seconds_since(ns: i64, ns0: i64) -> f64 {
    (ns.saturating_sub(ns0)) as f64 / 1e9
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_instants() {
        // Unix times from `date -u -d ... +%s`.
        assert_eq!(parse_iso_ns(b"1970-01-01T00:00:00Z"), Some(0));
        assert_eq!(parse_iso_ns(b"2023-05-01T12:00:00"), Some(1_682_942_400_000_000_000));
        assert_eq!(parse_iso_ns(b"2023-05-01 14:00:00.000250+02:00"), Some(1_682_942_400_000_250_000));
        assert_eq!(parse_iso_ns(b"2024-02-29T00:00:00,5-0100"), Some(1_709_168_400_500_000_000));
        assert_eq!(parse_iso_ns(b"2023/05/01 12:00"), Some(1_682_942_400_000_000_000));
        for bad in [
            &b"2023-02-29T00:00:00"[..],
            b"2023-13-01T00:00:00",
            b"2023-05-01T24:00:00",
            b"2023-05-01T12:00:00.",
            b"2023-05-01T12:00:00+25",
            b"2023-05-01",
            b"0.0001",
            b"2023-05-01T12:00:00 junk",
        ] {
            assert_eq!(parse_iso_ns(bad), None, "{}", String::from_utf8_lossy(bad));
        }
        assert_eq!(seconds_since(1_500_000, 1_000_000), 0.0005);
    }
}
