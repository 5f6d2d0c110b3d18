//! The fallgen command line: one module a command group (`motion`, `data`, `model`,
//! `evaluate`), the arguments they share in `args`. The work is done by the library; this
//! parses, calls, and prints.

mod args;
mod data;
mod evaluate;
mod model;
mod motion;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Prints a line; a closed pipe (`fallgen ... | head`) just ends the output.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}
pub(crate) use say;

#[derive(Parser)]
#[command(name = "fallgen", about = "Design falls for performance", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    #[command(flatten)]
    Motion(motion::Command),
    #[command(flatten)]
    Data(data::Command),
    #[command(flatten)]
    Model(model::Command),
    #[command(flatten)]
    Evaluate(evaluate::Command),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Motion(c) => motion::run(c),
        Command::Data(c) => data::run(c),
        Command::Model(c) => model::run(c),
        Command::Evaluate(c) => evaluate::run(c),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The whole chain of causes on one line: "context: error: cause".
            eprintln!("fallgen: {e:#}");
            ExitCode::FAILURE
        }
    }
}
