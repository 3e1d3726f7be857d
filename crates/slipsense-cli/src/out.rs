//! Checked writes to stdout and stderr (INTERFACES.md, exit codes; issue 10): a failed write
//! never panics or aborts (`println!` and `eprintln!` do). A failed stderr line is remembered and
//! makes the command exit 1 at the end; a failed stdout write is an error, quiet when the reader
//! has gone (EPIPE, `| head -0`), as ripgrep does.

use std::io::Write;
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
