//! Running trials on this machine: `--jobs` threads take trials in order, each an ordinary
//! `navrl train` into `OUT/<trial>/` (or `--resume` of it when it holds an unfinished
//! checkpoint), quiet, reporting to the sweep's progress bar.
//!
//! Trials share nothing but the progress bar, and every number a trial produces depends only
//! on its config and seed, so `--jobs N` gives the same run folders as `--jobs 1` (only the
//! wall times differ).

use super::plan::Trial;
use super::progress::{Outcome, Progress};
use super::results::Status;
use crate::error::CliError;
use crate::train::{self, TrainArgs};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The `navrl train` arguments that run (or resume) `trial` in `dir`.
pub fn train_args(sweep_file: &Path, trial: &Trial, dir: &Path, status: Status) -> TrainArgs {
    let resume = status == Status::Interrupted;
    TrainArgs {
        config: (!resume).then(|| sweep_file.to_path_buf()),
        out: (!resume).then(|| dir.to_path_buf()),
        seed: None,
        episodes: None,
        resume: resume.then(|| dir.to_path_buf()),
        stop_after: None,
        config_text: (!resume).then(|| trial.toml.clone()),
    }
}

/// Prepares a trial's folder for a fresh start: a folder without a checkpoint holds nothing
/// worth keeping (a crash before the first checkpoint), so it is cleared.
pub fn clear_unstarted(dir: &Path) -> Result<(), CliError> {
    if dir.exists() && crate::checkpoint::find(dir).is_none() {
        std::fs::remove_dir_all(dir).map_err(|e| {
            CliError::from(anyhow::anyhow!(
                "clearing the unstarted trial folder {}: {e}",
                dir.display()
            ))
        })?;
    }
    Ok(())
}

/// Runs `todo` (trials with their status on disk) with `jobs` threads; returns each one's
/// outcome, in the order of `todo`. `stop` (Ctrl-C) interrupts the running trials at the end
/// of their current episode and starts no more.
pub fn run(
    sweep_file: &Path,
    todo: &[(&Trial, Status)],
    out: &Path,
    jobs: usize,
    stop: &AtomicBool,
    stop_after: Option<u64>,
    progress: &Progress,
) -> Vec<Outcome> {
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<Outcome>>> = todo.iter().map(|_| Mutex::new(None)).collect();
    let work = || {
        loop {
            if stop.load(Ordering::SeqCst) {
                break;
            }
            let i = next.fetch_add(1, Ordering::SeqCst);
            let Some(&(trial, status)) = todo.get(i) else {
                break;
            };
            let outcome = run_one(sweep_file, trial, status, out, stop, stop_after, progress);
            *slots[i]
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(outcome);
        }
    };
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, todo.len().max(1)) {
            scope.spawn(work);
        }
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .unwrap_or(Outcome::Interrupted)
        })
        .collect()
}

fn run_one(
    sweep_file: &Path,
    trial: &Trial,
    status: Status,
    out: &Path,
    stop: &AtomicBool,
    stop_after: Option<u64>,
    progress: &Progress,
) -> Outcome {
    let dir: PathBuf = out.join(&trial.name);
    progress.started(&trial.name);
    let result = (|| {
        if status != Status::Interrupted {
            clear_unstarted(&dir)?;
        }
        let mut args = train_args(sweep_file, trial, &dir, status);
        args.stop_after = stop_after;
        let name = trial.name.clone();
        let hook: crate::runner::EvalHook<'_> = Box::new(move |row| {
            progress.evaluated(&name, row);
            true
        });
        train::run_with_output(&args, stop, Some(hook), true)
    })();
    let (outcome, value) = match result {
        Ok(summary) => (Outcome::Finished, Some(progress_metric(progress, &summary))),
        Err(e) if e.code() == 130 => (Outcome::Interrupted, None),
        Err(e) => (
            Outcome::Failed(e.to_string().trim_start_matches("error: ").to_string()),
            None,
        ),
    };
    progress.ended(&trial.name, &outcome, value);
    outcome
}

fn progress_metric(progress: &Progress, summary: &train::TrainSummary) -> f64 {
    progress.metric().of_report(&summary.eval)
}
