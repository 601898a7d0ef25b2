//! `navrl report RUN_DIR [RUN_DIR ...]`: one self-contained, offline `report.html` with the
//! learning curves (mean ± spread over several runs), the evaluation table, and episode
//! replays with the automaton highlighted; see the `navrl-report` crate for what it reads.

use crate::error::CliError;
use navrl_report::{ReportError, ReportOptions};
use std::path::{Path, PathBuf};

/// Arguments of `navrl report`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct ReportArgs {
    /// One or more run folders (several seeds of one config are drawn as mean ± spread).
    #[cfg_attr(feature = "clap", arg(required = true))]
    pub runs: Vec<PathBuf>,
    /// Where to write the page (default: `report.html` inside the run folder when one is
    /// given, `report.html` in the current folder when several are).
    #[cfg_attr(feature = "clap", arg(short, long))]
    pub out: Option<PathBuf>,
    /// The page title (default: derived from the run names).
    #[cfg_attr(feature = "clap", arg(long))]
    pub title: Option<String>,
    /// Episodes replayed per run.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = ReportOptions::default().max_episodes))]
    pub max_episodes: usize,
}

fn to_cli(e: ReportError) -> CliError {
    if e.is_bad_input() {
        CliError::input(e)
    } else {
        CliError::from(e)
    }
}

/// Writes the report of the single run folder `dir` to `dir/report.html` and returns its
/// path (what `navrl train` calls at the end of a run).
pub fn write_run_report(dir: &Path) -> Result<PathBuf, CliError> {
    let out = dir.join("report.html");
    navrl_report::write_report(&[dir], &out).map_err(to_cli)?;
    Ok(out)
}

/// Runs `navrl report`.
pub fn run(args: &ReportArgs) -> Result<(), CliError> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| match args.runs.as_slice() {
            [one] => one.join("report.html"),
            _ => PathBuf::from("report.html"),
        });
    let options = ReportOptions {
        title: args.title.clone(),
        max_episodes: args.max_episodes,
        ..ReportOptions::default()
    };
    let summary = navrl_report::write_report_with(&args.runs, &out, &options).map_err(to_cli)?;
    for note in &summary.notes {
        eprintln!("note: {note}");
    }
    println!(
        "report: {} ({:.1} kB)",
        summary.path.display(),
        summary.bytes as f64 / 1000.0
    );
    Ok(())
}
