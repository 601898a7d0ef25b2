//! `navrl`: train and evaluate navigation agents with temporal goals.
//!
//! Run `navrl --help` for the commands. Exit codes: 0 success, 1 a run failed, 2 bad input
//! (a malformed formula, map, config, checkpoint or trace; a missing file).

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cmd;
mod error;

use error::CliError;

/// Train and evaluate navigation agents with temporal goals (LTLf/LDLf) and mapless robots.
#[derive(Debug, Parser)]
#[command(name = "navrl", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Compile an LTLf/LDLf formula to a minimal DFA and print it.
    Dfa(cmd::logic::DfaArgs),
    /// Check whether a finite trace satisfies a formula: prints `accepted` or `rejected`.
    Check(cmd::logic::CheckArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), CliError> = match cli.command {
        Command::Dfa(args) => cmd::logic::dfa(&args),
        Command::Check(args) => cmd::logic::check(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(e.code())
        }
    }
}
