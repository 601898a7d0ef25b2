//! `navrl`: train and evaluate navigation agents with temporal goals.
//!
//! Run `navrl --help` for the commands. Exit codes: 0 success, 1 a run failed, 2 bad input
//! (a malformed formula, map, config, checkpoint or trace; a missing file), 130 training
//! interrupted by Ctrl-C (its checkpoint and metrics are kept).
//!
//! | module | job |
//! |---|---|
//! | [`config`] | the TOML run config and its checks |
//! | [`toml_error`] | file:line:column and field names for config errors |
//! | [`import_cfg`] | the report's INI `config.cfg` to TOML |
//! | [`setup`] | environment and agent from a config |
//! | [`runner`] | train and evaluate loops, seeds |
//! | [`metrics`] | `metrics.csv`, `evals.csv`, `eval.json` |
//! | [`checkpoint`] | the checkpoint folder |
//! | [`plots`] | return, length and success charts |
//! | [`cmd`] | one module per command |
//! | [`planner`] | Theta* on an inflated occupancy grid, waypoints |
//! | [`experiment`] | `navrl experiment mapless`: the poster's study end to end |

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod checkpoint;
mod cmd;
mod config;
mod error;
mod experiment;
mod import_cfg;
mod metrics;
mod planner;
mod plots;
mod runner;
mod setup;
mod toml_error;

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
    /// Train an agent from a TOML config (without one: the embedded three-colour task).
    Train(cmd::train::TrainArgs),
    /// Evaluate a trained run greedily, optionally on another map, formula or seed.
    Eval(cmd::eval::EvalArgs),
    /// Draw an evaluation episode of a trained run on its map (PNG or SVG).
    Render(cmd::render::RenderArgs),
    /// Write one self-contained HTML page for run folders: curves, evaluation, replays.
    Report(cmd::report::ReportArgs),
    /// Convert the report's INI config.cfg to a navrl TOML config.
    ImportCfg(cmd::import::ImportArgs),
    /// Compile an LTLf/LDLf formula to a minimal DFA and print it.
    Dfa(cmd::logic::DfaArgs),
    /// Check whether a finite trace satisfies a formula: prints `accepted` or `rejected`.
    Check(cmd::logic::CheckArgs),
    /// Reproduce a study end to end (`experiment mapless`: DB vs DB-V vs planner + DB-V).
    Experiment(experiment::ExperimentArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), CliError> = match cli.command {
        Command::Train(args) => cmd::train::run(&args),
        Command::Eval(args) => cmd::eval::run(&args),
        Command::Render(args) => cmd::render::run(&args),
        Command::Report(args) => cmd::report::run(&args),
        Command::ImportCfg(args) => cmd::import::run(&args),
        Command::Dfa(args) => cmd::logic::dfa(&args),
        Command::Check(args) => cmd::logic::check(&args),
        Command::Experiment(args) => experiment::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if !e.is_quiet() {
                eprintln!("{e}");
            }
            ExitCode::from(e.code())
        }
    }
}
