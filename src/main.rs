//! The `kinanim` command: a thin layer over the library crates.

mod analysis;
mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = if cli::is_input_error(&e) { 2 } else { 1 };
            // One line: the chain of causes joined.
            let mut msg = e.to_string();
            for cause in e.chain().skip(1) {
                msg.push_str(": ");
                msg.push_str(&cause.to_string());
            }
            eprintln!("kinanim: error: {}", msg.replace('\n', " "));
            ExitCode::from(code)
        }
    }
}
