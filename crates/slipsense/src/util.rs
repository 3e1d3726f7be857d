//! Small helpers shared by every area: outputs that a failed run cannot damage (issue 10,
//! "Campaign and output safety"), TOML errors in one line, the duplicate check of names (issue
//! 10, Deliver 7: linear in the names, through a hash set), and the forms in which error messages
//! echo input (issue 10, Deliver 6: one line, control bytes escaped, huge and tiny numbers in
//! exponent form).
//!
//! - [`write_atomic`]: one file, written to a temporary sibling and renamed over its path only
//!   once complete. A symlink is resolved and its target replaced; a path that exists and is not a
//!   regular file (`/dev/stdout`, a FIFO) is written directly, since it cannot be renamed over.
//! - [`FolderOutput`]: a whole folder (`simulate`, `evaluate`, `analyze`, `reproduce`), written
//!   into a temporary sibling folder and moved into place by [`FolderOutput::commit`]. Into an
//!   existing folder, the files it replaces are set aside first and put back if the move fails; a
//!   run that fails before the commit leaves the folder as it was (and creates none).
//! - Every temporary file and folder is registered while it exists, so that a signal handler (the
//!   CLI's, on SIGINT and SIGTERM) can remove them with [`remove_temporaries`] before it exits.

use std::collections::HashSet;
use std::fmt;
use std::fs;
use std::hash::{Hash, Hasher};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// The temporary files and folders that exist right now (see [`remove_temporaries`]).
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The registry, also after a panic elsewhere poisoned it (it holds only paths).
fn registry() -> MutexGuard<'static, Vec<PathBuf>> {
    TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner())
}

fn register(path: &Path) {
    registry().push(path.to_path_buf());
}

fn unregister_in(reg: &mut Vec<PathBuf>, path: &Path) {
    if let Some(i) = reg.iter().rposition(|p| p == path) {
        reg.swap_remove(i);
    }
}

fn unregister(path: &Path) {
    unregister_in(&mut registry(), path);
}

/// What [`remove_temporaries`] did; while it lives, no write can register (and so create) a new
/// temporary, nor start or finish moving a folder into place.
pub struct TemporariesRemoved {
    /// How many temporary files and folders were removed.
    pub removed: usize,
    _held: MutexGuard<'static, Vec<PathBuf>>,
}

/// Remove every temporary file and folder that a write in progress has created, for a signal
/// handler that is about to exit: keep the result alive until the process exits. A
/// [`FolderOutput::commit`] in progress finishes first, so a folder is never left half-replaced.
pub fn remove_temporaries() -> TemporariesRemoved {
    let mut reg = registry();
    let mut removed = 0;
    for p in reg.drain(..) {
        let ok = match fs::symlink_metadata(&p) {
            Ok(m) if m.is_dir() => remove_dir_racing_a_writer(&p),
            Ok(_) => fs::remove_file(&p).is_ok(),
            Err(_) => false,
        };
        removed += usize::from(ok);
    }
    TemporariesRemoved { removed, _held: reg }
}

/// Remove a temporary folder that another thread may still be writing into: a file it creates
/// after `remove_dir_all` has listed the folder makes the last `rmdir` fail (not empty), so try
/// again until the folder is gone. Each attempt removes what was created since, and the writer
/// creates a file at a time, so the folder is gone after a few (CI once saw it left behind).
fn remove_dir_racing_a_writer(p: &Path) -> bool {
    for _ in 0..200 {
        if fs::remove_dir_all(p).is_ok() || fs::symlink_metadata(p).is_err() {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    false
}

/// Where a write to `path` goes: `path` itself, or the end of its chain of symlinks (at most 40
/// links, as Linux's own limit), so that the link stays a link.
fn resolve_links(path: &Path) -> io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = fs::read_link(&p)?;
                p = match p.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(io::Error::other(format!("{}: too many levels of symbolic links", path.display())))
}

/// Whether a write to `path` goes to a stream rather than a file: an existing device, FIFO or
/// socket, or any path under `/dev` or `/proc`. `/dev/stdout` and its kind (`/proc/self/fd/1`)
/// name an open stream whatever it points to (a pipe, a terminal, or a file the shell opened), so
/// they are written directly, never renamed over.
pub fn is_stream(path: &Path) -> bool {
    path.starts_with("/dev")
        || path.starts_with("/proc")
        || fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

/// Write a file atomically: the bytes go to a temporary file in the same directory, which is
/// renamed over `path` only once everything was written and synced. A failed run therefore never
/// leaves a half-written file, and never replaces a good one. A symlink's target is replaced (the
/// link stays); an existing path that is not a regular file (a device, a FIFO), and any path under
/// `/dev` or `/proc` (`/dev/stdout`), is opened and written directly.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    if is_stream(path) {
        let file = fs::OpenOptions::new().write(true).open(path)?;
        let mut buf = io::BufWriter::with_capacity(1 << 20, file);
        write(&mut buf)?;
        return buf.flush();
    }
    let path = resolve_links(path)?;
    let tmp = temp_path(&path);
    register(&tmp);
    let result = (|| {
        let file = fs::File::create(&tmp)?;
        let mut buf = io::BufWriter::with_capacity(1 << 20, file);
        write(&mut buf)?;
        let file = buf.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        fs::rename(&tmp, &path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    unregister(&tmp);
    result
}

/// Write bytes atomically (see [`write_atomic`]).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// The temporary sibling of `path` used by [`write_atomic`]: `.NAME.PID.tmp`.
pub fn temp_path(path: &Path) -> PathBuf {
    sibling(path, "tmp")
}

/// `.NAME.PID.TAG` beside `path`.
fn sibling(path: &Path, tag: &str) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = format!(".{name}.{}.{tag}", std::process::id());
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// A folder output being written (see the module docs): write into [`FolderOutput::dir`], then
/// [`FolderOutput::commit`]. Dropped without a commit (an error, a panic), it removes what it
/// wrote and leaves the target as it was.
#[derive(Debug)]
pub struct FolderOutput {
    target: PathBuf,
    work: PathBuf,
}

impl FolderOutput {
    /// Start writing the folder `target` (created on commit if it does not exist). Fails if
    /// `target` exists and is not a folder, or the temporary sibling cannot be created.
    pub fn begin(target: &Path) -> io::Result<FolderOutput> {
        let target = resolve_links(target)?;
        if let Ok(m) = fs::metadata(&target) {
            if !m.is_dir() {
                return Err(io::Error::other(format!("{} exists and is not a folder", target.display())));
            }
        }
        if let Some(parent) = target.parent().filter(|p| !p.as_os_str().is_empty()) {
            fs::create_dir_all(parent)?;
        }
        let work = sibling(&target, "tmp.d");
        if fs::symlink_metadata(&work).is_ok() {
            fs::remove_dir_all(&work)?;
        }
        fs::create_dir(&work)?;
        register(&work);
        Ok(FolderOutput { target, work })
    }

    /// The folder to write into (a temporary sibling of the target until [`FolderOutput::commit`]).
    pub fn dir(&self) -> &Path {
        &self.work
    }

    /// Move what was written into the target. A new target is one rename. Into an existing
    /// folder, each file is moved in after the file it replaces has been set aside; if a move
    /// fails, every file moved so far is taken out again and every replaced file is put back, so
    /// the folder is as it was. Files of the target that the output does not contain are kept.
    pub fn commit(self) -> io::Result<()> {
        // Signals wait for the registry, so a signal's clean-up never interrupts the moves.
        let mut reg = registry();
        if fs::symlink_metadata(&self.target).is_err() {
            fs::rename(&self.work, &self.target)?;
            unregister_in(&mut reg, &self.work);
            return Ok(());
        }
        let backup = sibling(&self.target, "old.d");
        if fs::symlink_metadata(&backup).is_ok() {
            fs::remove_dir_all(&backup)?;
        }
        fs::create_dir(&backup)?;
        let mut log = Vec::new();
        let moved = merge_into(&self.work, &self.target, &backup, &mut log);
        if moved.is_err() {
            roll_back(&log);
        }
        let _ = fs::remove_dir_all(&backup);
        moved
    }
}

impl Drop for FolderOutput {
    fn drop(&mut self) {
        // After a commit the work folder is gone or holds only emptied sub-folders.
        let _ = fs::remove_dir_all(&self.work);
        unregister(&self.work);
    }
}

/// One step of a commit into an existing folder, undone in reverse order by [`roll_back`].
enum Step {
    /// A new folder was created in the target.
    Created(PathBuf),
    /// A file was moved into the target at `.0`, after the file there went to `.1` (if any).
    Moved(PathBuf, Option<PathBuf>),
}

/// Move the contents of `src` into `dst`, recursing into folders present in both; replaced
/// files go to the same relative place under `backup`.
fn merge_into(src: &Path, dst: &Path, backup: &Path, log: &mut Vec<Step>) -> io::Result<()> {
    let mut entries: Vec<_> = fs::read_dir(src)?.collect::<Result<_, _>>()?;
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let (from, to, aside) = (e.path(), dst.join(e.file_name()), backup.join(e.file_name()));
        let is_dir = e.file_type()?.is_dir();
        match fs::symlink_metadata(&to) {
            Ok(m) if is_dir && m.is_dir() => {
                fs::create_dir(&aside)?;
                merge_into(&from, &to, &aside, log)?;
            }
            Ok(_) => {
                fs::rename(&to, &aside)?;
                log.push(Step::Moved(to.clone(), Some(aside)));
                fs::rename(&from, &to)?;
            }
            Err(_) => {
                fs::rename(&from, &to)?;
                log.push(if is_dir { Step::Created(to) } else { Step::Moved(to, None) });
            }
        }
    }
    Ok(())
}

/// Undo a partial commit: remove what was moved in and put back what it replaced.
fn roll_back(log: &[Step]) {
    for step in log.iter().rev() {
        match step {
            Step::Created(dir) => {
                let _ = fs::remove_dir_all(dir);
            }
            Step::Moved(to, aside) => {
                // `to` may still be the old file if the move in failed after setting it aside.
                if let Some(aside) = aside {
                    if fs::symlink_metadata(aside).is_ok() {
                        let _ = fs::remove_file(to);
                        let _ = fs::rename(aside, to);
                    }
                } else {
                    let _ = fs::remove_file(to);
                }
            }
        }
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

/// The TOML reader's error in one line: its line number, its message and the line it points
/// at (at most 80 characters, control characters escaped), where its own rendering spans
/// several lines.
pub(crate) fn toml_message(text: &str, e: &toml::de::Error) -> String {
    let message = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
    let Some(before) = e.span().and_then(|span| text.get(..span.start)) else { return message };
    let line_no = before.matches('\n').count() + 1;
    let line = text.lines().nth(line_no - 1).unwrap_or_default().trim();
    let shown = escape_control(&line.chars().take(80).collect::<String>());
    format!("line {line_no}: {message}: `{shown}`")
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
    use std::os::unix::fs::FileTypeExt;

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

    #[test]
    fn a_symlink_stays_a_link_and_its_target_is_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("real.csv");
        fs::write(&target, b"old").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink("real.csv", &link).unwrap();
        write_bytes_atomic(&link, b"new").unwrap();
        assert!(fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(fs::read(&target).unwrap(), b"new");
    }

    #[test]
    fn a_fifo_is_written_directly() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let status = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(status.success());
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || fs::read(fifo).unwrap())
        };
        write_bytes_atomic(&fifo, b"through the pipe").unwrap();
        assert_eq!(reader.join().unwrap(), b"through the pipe");
        assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    }

    fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
        let mut out = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    out.push((p.strip_prefix(dir).unwrap().display().to_string(), fs::read(&p).unwrap()));
                }
            }
        }
        out.sort();
        out
    }

    #[test]
    fn folder_output_into_a_new_folder_and_a_failed_one_creates_nothing() {
        let root = tempfile::tempdir().unwrap();
        let target = root.path().join("out");
        let f = FolderOutput::begin(&target).unwrap();
        fs::write(f.dir().join("a.csv"), b"1").unwrap();
        drop(f); // failed before the commit
        assert!(!target.exists());
        assert_eq!(fs::read_dir(root.path()).unwrap().count(), 0);
        let f = FolderOutput::begin(&target).unwrap();
        fs::create_dir(f.dir().join("figures")).unwrap();
        fs::write(f.dir().join("figures/x.svg"), b"svg").unwrap();
        fs::write(f.dir().join("a.csv"), b"1").unwrap();
        f.commit().unwrap();
        assert_eq!(tree(&target), vec![("a.csv".into(), b"1".to_vec()), ("figures/x.svg".into(), b"svg".to_vec())]);
        assert_eq!(fs::read_dir(root.path()).unwrap().count(), 1);
    }

    #[test]
    fn folder_output_into_an_existing_folder_replaces_merges_and_rolls_back() {
        let root = tempfile::tempdir().unwrap();
        let target = root.path().join("camp");
        fs::create_dir_all(target.join("figures")).unwrap();
        fs::write(target.join("a.csv"), b"old a").unwrap();
        fs::write(target.join("keep.txt"), b"mine").unwrap();
        fs::write(target.join("figures/x.svg"), b"old x").unwrap();
        let before = tree(&target);

        let mut log = Vec::new();
        let work = root.path().join("work");
        let backup = root.path().join("backup");
        fs::create_dir_all(work.join("figures")).unwrap();
        fs::create_dir(&backup).unwrap();
        fs::write(work.join("a.csv"), b"new a").unwrap();
        fs::write(work.join("figures/y.svg"), b"new y").unwrap();
        fs::write(work.join("new.csv"), b"n").unwrap();
        merge_into(&work, &target, &backup, &mut log).unwrap();
        assert_ne!(tree(&target), before);
        roll_back(&log);
        assert_eq!(tree(&target), before);

        let f = FolderOutput::begin(&target).unwrap();
        fs::write(f.dir().join("a.csv"), b"new a").unwrap();
        fs::create_dir(f.dir().join("figures")).unwrap();
        fs::write(f.dir().join("figures/y.svg"), b"new y").unwrap();
        f.commit().unwrap();
        assert_eq!(
            tree(&target),
            vec![
                ("a.csv".into(), b"new a".to_vec()),
                ("figures/x.svg".into(), b"old x".to_vec()),
                ("figures/y.svg".into(), b"new y".to_vec()),
                ("keep.txt".into(), b"mine".to_vec()),
            ]
        );
        let names: Vec<_> = fs::read_dir(root.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 3, "{names:?}"); // camp, work, backup: no temporaries left
    }
}
