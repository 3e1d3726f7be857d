//! Checked writes to stdout and stderr (INTERFACES.md, exit codes; issue 10): a failed write
//! never panics or aborts (`println!` and `eprintln!` do). A failed stderr line is remembered and
//! makes the command exit 1 at the end; a failed stdout write is an error, quiet when the reader
//! has gone (EPIPE, `| head -0`), as ripgrep does.

use std::io::Write;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

static STDERR_FAILED: AtomicBool = AtomicBool::new(false);

/// Write one line to stderr and flush it; a failure is remembered ([`stderr_failed`]).
pub fn err_line(line: std::fmt::Arguments) {
    let mut e = std::io::stderr().lock();
    if writeln!(e, "{line}").and_then(|()| e.flush()).is_err() {
        STDERR_FAILED.store(true, Ordering::Relaxed);
    }
}

/// `eprintln!` that cannot panic: [`err_line`].
macro_rules! eline {
    ($($t:tt)*) => {
        $crate::out::err_line(format_args!($($t)*))
    };
}
pub(crate) use eline;

/// True once a line could not be written to stderr.
pub fn stderr_failed() -> bool {
    STDERR_FAILED.load(Ordering::Relaxed)
}

/// Write `line` and a newline to stdout, flushed.
pub fn out_line(line: &str) -> std::io::Result<()> {
    let mut o = std::io::stdout().lock();
    writeln!(o, "{line}")?;
    o.flush()
}

/// True when `e` or one of its causes is a closed pipe (the reader of stdout has gone).
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe))
}

/// Set once an output goes to stdout (`--out -`): the summary line then goes to stderr.
static STDOUT_TAKEN: AtomicBool = AtomicBool::new(false);

/// True when an output was sent to stdout ([`output_path`] of `-`).
pub fn stdout_taken() -> bool {
    STDOUT_TAKEN.load(Ordering::Relaxed)
}

/// The path to write an `--out` file to: `-` is stdout (written directly, not through a
/// temporary); any other path is refused when it is the same file (device and inode) as one of
/// `inputs`, or as a file directly inside an input folder, since the run would destroy what it
/// reads.
pub fn output_path(out: &Path, inputs: &[&Path]) -> anyhow::Result<PathBuf> {
    if out.as_os_str() == "-" {
        STDOUT_TAKEN.store(true, Ordering::Relaxed);
        return Ok(PathBuf::from("/dev/stdout"));
    }
    let Ok(o) = std::fs::metadata(out) else {
        return Ok(out.to_path_buf());
    };
    if !o.is_file() {
        return Ok(out.to_path_buf());
    }
    let same = |p: &Path| std::fs::metadata(p).is_ok_and(|m| m.dev() == o.dev() && m.ino() == o.ino());
    for input in inputs {
        let clash = if input.is_dir() {
            std::fs::read_dir(input).into_iter().flatten().flatten().any(|e| same(&e.path()))
        } else {
            same(input)
        };
        if clash {
            anyhow::bail!(
                "--out {} is the input {}: refusing to overwrite what is being read",
                out.display(),
                input.display()
            );
        }
    }
    Ok(out.to_path_buf())
}
