//! The `slipsense` command: argument parsing, progress bars, summaries and exit codes over the
//! `slipsense` library (which never prints or exits). Every command prints a one-line summary on
//! stdout; errors are one line on stderr and exit status 1.

mod analyze;
mod commands;
mod convert;
mod estimate;
mod inspect;
mod out;
mod progress;
mod read_args;

use std::process::ExitCode;
use std::sync::Mutex;

use out::eline;
use slipsense::util::escape_control;

/// The last panic's message, kept by the hook and printed only if the panic reaches `main`: a
/// panic that the library catches itself (the Parquet decoder's guard) becomes its own one-line
/// error, not an internal error.
static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);

use clap::{Parser, Subcommand};

/// Slip ratio from an in-tire accelerometer (Xu et al.), from raw recordings to estimators.
#[derive(Parser)]
#[command(name = "slipsense", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a flat-belt test campaign: recordings, truth files and manifest.toml.
    Simulate(commands::SimulateArgs),
    /// Pre-process recordings into one sample row per revolution.
    Preprocess(commands::PreprocessArgs),
    /// Train one regressor on samples and write a model file.
    Train(commands::TrainArgs),
    /// Apply a model file to samples.
    Predict(commands::PredictArgs),
    /// Export a model for a sensor's MCU (slipsense-core reads it in place).
    Export(commands::ExportArgs),
    #[command(about = commands::evaluate_about())]
    Evaluate(commands::EvaluateArgs),
    /// The paper end to end on the built-in simulated campaign.
    Reproduce(commands::ReproduceArgs),
    /// The data-analysis figures of the paper's section III (Figs. 6-13, 15, 17).
    Analyze(analyze::AnalyzeArgs),
    /// Estimate slip online, one CSV row per revolution, from a recording or from stdin (`-`).
    Estimate(estimate::EstimateArgs),
    /// Show what a recording file holds: TDMS groups, channels, types, rates, units, scaling.
    Inspect(inspect::InspectArgs),
    /// Write recordings back as the canonical channels read from them: CSV, Parquet, or a
    /// Parquet dataset by run (DIR/).
    Convert(convert::ConvertArgs),
}

/// glibc's allocator: channel-sized blocks (up to 32 MB) from the heap, and freed memory kept for
/// the next recording. Why: by default glibc maps every block above a threshold afresh and
/// unmaps it when freed, and raises that threshold only to the largest block freed so far, so a
/// campaign whose recordings grow (the 20 kHz plan of bench/plans/daq20k.toml: 0.2, 0.3 then
/// 0.4 M samples) maps, faults in page by page and unmaps every channel of every recording:
/// 27 k page faults for its 1.8 M samples against 37 k for the paper plan's 4.1 M, and half of
/// `preprocess`'s CPU time in the kernel. Other allocators and C libraries are left as they are.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; it runs first in `main`, before any other
    // thread exists. A refused setting (return value 0) leaves glibc's default, which is correct too.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
    }
}

fn main() -> ExitCode {
    keep_freed_memory();
    // A panic is a bug, but the user still gets one line and status 1, not a trace. The hook
    // only keeps the message (it may be caught below `main`); writing there could fail too.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".to_string());
        let at = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        if let Ok(mut last) = LAST_PANIC.lock() {
            *last = Some(format!("{msg}{at}"));
        }
    }));
    remove_temporaries_on_signals();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(&e),
    };
    let result = std::panic::catch_unwind(|| match cli.command {
        Command::Simulate(a) => commands::simulate(a),
        Command::Preprocess(a) => commands::preprocess(a),
        Command::Train(a) => commands::train(a),
        Command::Predict(a) => commands::predict(a),
        Command::Export(a) => commands::export(a),
        Command::Evaluate(a) => commands::evaluate(a),
        Command::Reproduce(a) => commands::reproduce(a),
        Command::Analyze(a) => analyze::analyze(a),
        Command::Estimate(a) => estimate::estimate(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Convert(a) => convert::convert(a),
    });
    match result {
        Ok(Ok(summary)) => {
            // `estimate` writes CSV on stdout and its summary on stderr, as does a command whose
            // output went to stdout (`--out -`).
            if !summary.is_empty() && out::stdout_taken() {
                eline!("{summary}");
            } else if !summary.is_empty() {
                if let Err(e) = out::out_line(&summary) {
                    if e.kind() != std::io::ErrorKind::BrokenPipe {
                        eline!("slipsense: error: writing to stdout: {e}");
                    }
                    return ExitCode::FAILURE;
                }
            }
            if out::stderr_failed() {
                ExitCode::FAILURE
            } else {
                ExitCode::SUCCESS
            }
        }
        Ok(Err(e)) => {
            if !out::is_broken_pipe(&e) {
                let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
                eline!("slipsense: error: {}", one_line(&chain));
            }
            ExitCode::FAILURE
        }
        Err(_) => {
            let msg = LAST_PANIC.lock().ok().and_then(|mut m| m.take()).unwrap_or_else(|| "unknown".into());
            eline!("slipsense: internal error (a bug, please report it): {}", escape_control(&msg));
            ExitCode::FAILURE
        }
    }
}

/// `--help` and `--version` print clap's text on stdout and exit 0. Any other argument error is a
/// usage error (README, "Exit status"): one line on stderr, clap's first line and where to look,
/// exit 1 (clap's own form is several lines and exit 2).
fn usage_error(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            let text = e.render().to_string();
            match out::out_line(text.trim_end()) {
                Ok(()) => ExitCode::SUCCESS,
                Err(_) => ExitCode::FAILURE,
            }
        }
        kind => {
            // clap's first paragraph: the error, and the arguments it lists on the next lines
            let text = e.render().to_string();
            let first: Vec<&str> =
                text.lines().map(str::trim).skip_while(|l| l.is_empty()).take_while(|l| !l.is_empty()).collect();
            let first = match kind {
                ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => "error: no command given".to_string(),
                _ if first.is_empty() => "error: bad arguments".to_string(),
                _ => first.join(" "),
            };
            eline!("slipsense: {} (see slipsense --help)", escape_control(&first));
            ExitCode::FAILURE
        }
    }
}

/// On SIGINT, SIGTERM or SIGHUP: remove the temporary files and folders of the writes in
/// progress (a folder being moved into place finishes first), say so in one line, and exit with
/// 128 + the signal's number, as a shell reports a killed command. The outputs are untouched:
/// each is either the old one or the complete new one.
fn remove_temporaries_on_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let removed = slipsense::util::remove_temporaries();
            eline!("slipsense: interrupted by signal {sig}; {} temporary file(s) removed", removed.removed);
            // `removed` is still held: no write can start a new temporary before the exit.
            std::process::exit(128 + sig);
        }
    });
}

/// Join an error chain into one line, dropping causes already quoted by their parent.
fn one_line(chain: &[String]) -> String {
    let mut out = String::new();
    for c in chain {
        if out.contains(c.as_str()) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(c);
    }
    // every message is one line: a newline of a cause becomes a space, and any other control
    // character (echoed from an input by a reader) is escaped
    escape_control(&out.replace('\n', " "))
}
