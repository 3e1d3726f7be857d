//! Small helpers shared by every area: atomic file writes, the duplicate check of names
//! (issue 10, Deliver 7: linear in the names, through a hash set), and the forms in which error
//! messages echo input (issue 10, Deliver 6: one line, control bytes escaped, huge and tiny
//! numbers in exponent form).

use std::collections::HashSet;
use std::fmt;
use std::fs;
use std::hash::{Hash, Hasher};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Write a file atomically: the bytes go to a temporary file in the same directory, which is
/// renamed over `path` only once everything was written and synced. A failed run therefore never
/// leaves a half-written file, and never replaces a good one.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let file = fs::File::create(&tmp)?;
        let mut buf = io::BufWriter::with_capacity(1 << 20, file);
        write(&mut buf)?;
        let file = buf.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Write bytes atomically (see [`write_atomic`]).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// The temporary sibling of `path` used by [`write_atomic`]: `.NAME.PID.tmp`.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = format!(".{name}.{}.tmp", std::process::id());
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// Input text as an error message echoes it: every control character escaped (`\r`, `\n`, `\t`,
/// `\0`, else `\x0b` or `\u{85}`), so that a message stays one line and shows what the file
/// holds (a CR once moved the terminal's cursor back over the message).
pub fn escape_control(s: &str) -> String {
    if !s.chars().any(char::is_control) {
        return s.to_string();
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            '\r' => out.push_str("\\r"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\0' => out.push_str("\\0"),
            c if c.is_ascii_control() => out.push_str(&format!("\\x{:02x}", c as u32)),
            c if c.is_control() => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    out
}

/// A number from the input as an error message shows it: as `{}` prints it in the common range,
/// in exponent form from 1e9 up and below 1e-6 (`{}` printed 1e308 as 309 digits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a.is_finite() && a != 0.0 && !(1e-6..1e9).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// The first item equal to an earlier one, with its index: one hash-set insert per item, so the
/// cost is linear in the items (a pairwise scan made a 60 000-run manifest take 31 s).
pub fn first_duplicate<T: Hash + Eq>(items: impl IntoIterator<Item = T>) -> Option<(usize, T)> {
    let mut seen = HashSet::new();
    for (i, item) in items.into_iter().enumerate() {
        if let Some(Counted(dup)) = seen.replace(Counted(item)) {
            return Some((i, dup));
        }
    }
    None
}

/// A key of [`first_duplicate`]'s set; in the crate's own tests its equality tests are counted
/// ([`comparisons`]), so that a test can show the check is linear without timing it.
struct Counted<T>(T);

impl<T: PartialEq> PartialEq for Counted<T> {
    fn eq(&self, other: &Self) -> bool {
        #[cfg(test)]
        COMPARISONS.with(|c| c.set(c.get() + 1));
        self.0 == other.0
    }
}

impl<T: Eq> Eq for Counted<T> {}

impl<T: Hash> Hash for Counted<T> {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.0.hash(state)
    }
}

#[cfg(test)]
thread_local! {
    static COMPARISONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// The equality tests [`first_duplicate`] made on this thread since the last call (tests only).
#[cfg(test)]
pub(crate) fn comparisons() -> usize {
    COMPARISONS.with(|c| c.replace(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_bytes_are_escaped_and_numbers_short() {
        assert_eq!(escape_control("a\rb\0c\x0bd\ne\tf\u{85}g"), "a\\rb\\0c\\x0bd\\ne\\tf\\u{85}g");
        assert_eq!(escape_control("ds1_60kmh_4020n.csv"), "ds1_60kmh_4020n.csv");
        let shown: Vec<String> = [1e308, -1e308, 1e-300, 5e-324, 7760497736.0, 123456.5, 0.25, 1e-6, 0.0, f64::NAN]
            .iter()
            .map(|&v| Num(v).to_string())
            .collect();
        assert_eq!(
            shown,
            ["1e308", "-1e308", "1e-300", "5e-324", "7.760497736e9", "123456.5", "0.25", "0.000001", "0", "NaN"]
        );
    }

    #[test]
    fn first_duplicate_finds_the_second_occurrence_with_linear_comparisons() {
        let names: Vec<String> = (0..50_000).map(|i| format!("ds1_{i}kmh_4020n")).collect();
        comparisons();
        assert_eq!(first_duplicate(names.iter()), None);
        // hashbrown compares only keys whose 7-bit hash tags match: a fraction of one per name,
        // where a pairwise scan makes n (n - 1) / 2 = 1.25e9 comparisons
        let n = comparisons();
        assert!(n < names.len(), "{n} comparisons");
        let mut with_dup = names.clone();
        with_dup.insert(30_000, names[12].clone());
        assert_eq!(first_duplicate(with_dup.iter()), Some((30_000, &names[12])));
        assert_eq!(first_duplicate(["a", "b", "c", "b", "a"]), Some((3, "b")));
    }

    #[test]
    fn failed_write_leaves_the_old_file_and_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        write_bytes_atomic(&p, b"good").unwrap();
        let r = write_atomic(&p, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("boom"))
        });
        assert!(r.is_err());
        assert_eq!(fs::read(&p).unwrap(), b"good");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
