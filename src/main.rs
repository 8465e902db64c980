//! The `kinanim` command: a thin layer over the library crates.

mod analysis;
mod cli;
mod coord;
mod pictures;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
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
            eprintln!("kinanim: error: {}", msg.replace('\n', " "));
            ExitCode::from(code)
        }
    }
}
