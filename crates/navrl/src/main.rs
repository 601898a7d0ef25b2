//! `navrl`: train and evaluate navigation agents with temporal goals.
//!
//! Run `navrl --help` for the commands. Exit codes: 0 success, 1 a run failed, 2 bad input
//! (a malformed formula, map, config, checkpoint or trace; a missing file), 130 training
//! interrupted by Ctrl-C (its checkpoint and metrics are kept).
//!
//! The CLI is argument parsing and printing over the [`navrl_runner`] library (the option
//! structs there derive the parsers); `dfa`, `check` and `import-cfg` live in [`cmd`].

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cmd;

use navrl_runner::{CliError, evaluate, experiment, export, maps, render, report, sweep, train};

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
    Train(train::TrainArgs),
    /// Evaluate a trained run greedily, optionally on another map, formula or seed.
    Eval(evaluate::EvalArgs),
    /// Draw an evaluation episode of a trained run on its map (PNG or SVG).
    Render(render::RenderArgs),
    /// Write a trained run's actor as an ONNX model (and, with --samples, parity data).
    Export(export::ExportArgs),
    /// Write one self-contained HTML page for run folders: curves, evaluation, replays.
    Report(report::ReportArgs),
    /// Convert the report's INI config.cfg to a navrl TOML config.
    ImportCfg(cmd::import::ImportArgs),
    /// Compile an LTLf/LDLf formula to a minimal DFA and print it.
    Dfa(cmd::logic::DfaArgs),
    /// Check whether a finite trace satisfies a formula: prints `accepted` or `rejected`.
    Check(cmd::logic::CheckArgs),
    /// Reproduce a study end to end (`experiment mapless`: DB vs DB-V vs planner + DB-V).
    Experiment(experiment::ExperimentArgs),
    /// Generated worlds: `maps generate --kind mixed --seed 0 --count 50 --out DIR`.
    Maps(maps::MapsArgs),
    /// Run a sweep (seeds x a grid of config values), locally or on a Ray cluster.
    Sweep(sweep::SweepArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), CliError> = match cli.command {
        Command::Train(args) => train::run(&args, cmd::ctrlc_flag()).map(|_| ()),
        Command::Eval(args) => evaluate::run(&args).map(|_| ()),
        Command::Render(args) => render::run(&args),
        Command::Export(args) => export::run(&args).map(|_| ()),
        Command::Report(args) => report::run(&args),
        Command::ImportCfg(args) => cmd::import::run(&args),
        Command::Dfa(args) => cmd::logic::dfa(&args),
        Command::Check(args) => cmd::logic::check(&args),
        Command::Experiment(args) => experiment::run(&args),
        Command::Maps(args) => maps::run(&args),
        Command::Sweep(args) => sweep::run(&args, cmd::ctrlc_flag()).map(|_| ()),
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
