//! The `kinanim` command: a thin layer over the library crates.

/// Standard output, written line by line: a closed pipe ends the program quietly (exit 0, as
/// `head` expects), any other failure (a full disk) is one error line and exit 1. Never a panic.
#[macro_use]
mod output {
    use std::io::Write;

    pub fn write(args: std::fmt::Arguments, newline: bool) {
        let mut out = std::io::stdout().lock();
        let r = out.write_fmt(args).and_then(|()| if newline { out.write_all(b"\n") } else { Ok(()) });
        if let Err(e) = r {
            failed(e);
        }
    }

    /// `value` as pretty JSON and a newline, streamed to standard output (a million frames'
    /// analysis is a quarter of a gigabyte of text: never held whole).
    pub fn json<T: serde::Serialize + ?Sized>(value: &T) {
        let mut out = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
        // serde_json hands back the writer's own error (a closed pipe stays a closed pipe).
        let r = serde_json::to_writer_pretty(&mut out, value)
            .map_err(std::io::Error::from)
            .and_then(|()| out.write_all(b"\n"))
            .and_then(|()| out.flush());
        if let Err(e) = r {
            failed(e);
        }
    }

    /// Flushes standard output at the end (a full disk may only show here).
    pub fn flush() {
        if let Err(e) = std::io::stdout().lock().flush() {
            failed(e);
        }
    }

    fn failed(e: std::io::Error) -> ! {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        let _ = writeln!(std::io::stderr(), "kinanim: error: cannot write to standard output: {e}");
        std::process::exit(1);
    }

    macro_rules! outln {
        () => { $crate::output::write(format_args!(""), true) };
        ($($arg:tt)*) => { $crate::output::write(format_args!($($arg)*), true) };
    }
    macro_rules! out {
        ($($arg:tt)*) => { $crate::output::write(format_args!($($arg)*), false) };
    }
}

pub use kinanim_pipeline::printable;

mod cli;

use std::process::ExitCode;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};

/// A progress bar on a terminal; hidden when stderr is piped.
fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{prefix:>10} [{bar:30}] {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(what.to_string());
    bar
}

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    for warning in [kinanim_core::threads::env_warning(), kinanim_core::simd::env_warning()].into_iter().flatten() {
        eprintln!("kinanim: warning: {}", printable(&warning));
    }
    // One budget of threads: rayon's pool (a batch's files at once) is as large as the budget
    // (KINANIM_THREADS, else the cores). A pool already built (never, here) is left as it is.
    let _ = rayon::ThreadPoolBuilder::new().num_threads(kinanim_core::threads::available()).build_global();
    match cli::run(args) {
        Ok(()) => {
            output::flush();
            ExitCode::SUCCESS
        }
        Err(e) => {
            let code = if cli::is_input_error(&e) { 2 } else { 1 };
            // One line: the chain of causes joined, skipping a cause the message already says.
            let mut msg = e.to_string();
            for cause in e.chain().skip(1) {
                let c = cause.to_string();
                if !msg.contains(&c) {
                    msg.push_str(": ");
                    msg.push_str(&c);
                }
            }
            output::flush();
            eprintln!("kinanim: error: {}", printable(&msg.replace('\n', " ")));
            ExitCode::from(code)
        }
    }
}
