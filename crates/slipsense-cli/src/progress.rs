//! Progress bars on stderr (hidden when stderr is not a terminal): the library's
//! [`Reporter`](slipsense::pipeline::Reporter) drawn with indicatif, one overall bar per stage and
//! one bar per running fit below it.

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use slipsense::learn::Progress;
use slipsense::pipeline::{Reporter, Stage};

/// A bar of `n` steps labelled `what`.
pub fn bar(n: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(n);
    pb.set_style(
        ProgressStyle::with_template("{prefix:>12} [{bar:40}] {pos}/{len} {msg} ({elapsed}, eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_prefix(what.to_string());
    pb
}

/// The bar of one running fit: its steps (trees, Rprop steps) as the fit reports them.
pub fn fit_bar(label: &str) -> ProgressBar {
    let pb = ProgressBar::new(1);
    pb.set_style(
        ProgressStyle::with_template("  {msg:<28} [{bar:30}] {pos}/{len} steps ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(label.to_string());
    pb
}

/// The bars of one command.
#[derive(Default)]
pub struct Bars {
    multi: MultiProgress,
}

impl Bars {
    /// No bar yet.
    pub fn new() -> Bars {
        Bars::default()
    }
}

impl Reporter for Bars {
    fn stage(&self, name: &str, total: u64) -> Box<dyn Stage + '_> {
        Box::new(Line { multi: &self.multi, pb: self.multi.add(bar(total, name)) })
    }
}

/// A bar of a [`MultiProgress`], cleared and removed when dropped.
struct Line<'a> {
    multi: &'a MultiProgress,
    pb: ProgressBar,
}

impl Drop for Line<'_> {
    fn drop(&mut self) {
        self.pb.finish_and_clear();
        self.multi.remove(&self.pb);
    }
}

impl Stage for Line<'_> {
    fn inc(&self) {
        self.pb.inc(1);
    }

    fn fit(&self, label: &str) -> Box<dyn Progress + '_> {
        Box::new(Line { multi: self.multi, pb: self.multi.add(fit_bar(label)) })
    }
}

impl Progress for Line<'_> {
    fn update(&self, done: u64, total: u64) {
        self.pb.set_length(total);
        self.pb.set_position(done);
    }
}
