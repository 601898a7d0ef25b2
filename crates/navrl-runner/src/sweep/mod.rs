//! `navrl sweep SWEEP.toml`: one base config, seeds and a grid of config values; every trial
//! an ordinary run folder; one table, one summary and one report over them all.
//!
//! | module | job |
//! |---|---|
//! | [`plan`] | the sweep file and its expansion into checked trials |
//! | [`local`] | running trials on this machine, `--jobs` at a time |
//! | [`ray`] | running them as Ray Tune trials on a cluster (`--backend ray`) |
//! | [`results`] | `sweep.csv`, `summary.md` and `report.html` from the run folders |
//! | [`progress`] | the sweep-level progress bar |
//!
//! The output folder (`--out`, default `runs/sweeps/<sweep file stem>`) holds one run folder
//! per trial, `OUT/<trial-name>/`, each loadable by `navrl eval`, `render` and `report`, and
//! beside them `sweep.csv` (one row per trial: grid values, seed, status, the final
//! evaluation's fields, last periodic evaluation, training wall time), `summary.md` (mean ±
//! sd over seeds per grid point, best first by `--metric`) and `report.html` (every finished
//! trial).
//!
//! Rerunning the same command skips finished (and early-stopped) trials and resumes
//! interrupted ones from their checkpoints; a trial folder holding another config (the sweep
//! file changed) is an error before anything runs. Every trial's config is checked before
//! the first trial starts. Ctrl-C stops the running trials after their current episode with
//! checkpoints (exit code 130); a failed trial does not stop the others (exit code 1 at the
//! end, the error in the log and `failed` in `sweep.csv`).

pub mod local;
pub mod plan;
pub mod progress;
pub mod ray;
pub mod results;

use crate::config::Config;
use crate::error::CliError;
use plan::{SweepFile, Trial};
use progress::{Outcome, Progress};
pub use results::Metric;
use results::Status;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Where the trials run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Backend {
    /// Threads on this machine (`--jobs`).
    #[default]
    Local,
    /// Ray Tune trials on a Ray cluster (`--address`), through the Python package.
    Ray,
}

/// How trials are scheduled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Scheduler {
    /// Every trial runs to the end.
    Fifo,
    /// Ray Tune's ASHA (asynchronous successive halving): weak trials stop at rungs of
    /// periodic evaluations (`--backend ray` only).
    Asha,
}

impl Scheduler {
    /// The name in the Ray plan.
    pub fn name(self) -> &'static str {
        match self {
            Scheduler::Fifo => "fifo",
            Scheduler::Asha => "asha",
        }
    }
}

/// Arguments of `navrl sweep`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct SweepArgs {
    /// The sweep file (TOML: `config = "..."`, `seeds = [...]`, `[grid]`, `[set]`, `[labels]`).
    pub sweep: PathBuf,
    /// The output folder (default `runs/sweeps/<sweep file stem>`).
    #[cfg_attr(feature = "clap", arg(long))]
    pub out: Option<PathBuf>,
    /// Trials run at once (local: threads, default 1; ray: concurrent trials, default as many
    /// as the cluster's CPUs allow).
    #[cfg_attr(feature = "clap", arg(long))]
    pub jobs: Option<usize>,
    /// Where the trials run.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value_t = Backend::Local))]
    pub backend: Backend,
    /// The Ray cluster (`auto`: the one started on this machine by `ray start`; `HOST:PORT`:
    /// its head node). Without it: a new local Ray instance. Ray backend only.
    #[cfg_attr(feature = "clap", arg(long))]
    pub address: Option<String>,
    /// `asha` stops weak trials early (Ray backend only).
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value_t = Scheduler::Fifo))]
    pub scheduler: Scheduler,
    /// The metric trials are ranked (and stopped) by: success_rate and mean_return higher is
    /// better, mean_length lower.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value_t = Metric::SuccessRate))]
    pub metric: Metric,
    /// ASHA: training episodes before a trial can first be stopped (default a quarter of the
    /// trials' episodes).
    #[cfg_attr(feature = "clap", arg(long))]
    pub grace_period: Option<u64>,
    /// CPUs Ray reserves per trial (a trial trains on one thread). Default 1.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 1.0))]
    pub cpus_per_trial: f64,
    /// Print the trials and exit without running anything.
    #[cfg_attr(feature = "clap", arg(long))]
    pub dry_run: bool,
    /// Stop every trial as if interrupted after this many episodes (tests of resuming).
    #[cfg_attr(feature = "clap", arg(long, hide = true))]
    pub stop_after: Option<u64>,
}

impl SweepArgs {
    /// Default arguments for a sweep file (local backend, one job).
    pub fn new(sweep: impl Into<PathBuf>) -> Self {
        Self {
            sweep: sweep.into(),
            out: None,
            jobs: None,
            backend: Backend::Local,
            address: None,
            scheduler: Scheduler::Fifo,
            metric: Metric::SuccessRate,
            grace_period: None,
            cpus_per_trial: 1.0,
            dry_run: false,
            stop_after: None,
        }
    }
}

/// What a sweep produced.
#[derive(Debug, Clone)]
pub struct SweepSummary {
    /// The output folder.
    pub out: PathBuf,
    /// Each trial's name and status, in trial order.
    pub trials: Vec<(String, Status)>,
}

/// The default output folder of a sweep file.
pub fn default_out(sweep: &Path) -> PathBuf {
    let stem = sweep
        .file_stem()
        .map_or_else(|| "sweep".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("runs").join("sweeps").join(stem)
}

/// Checks that a trial folder left by an earlier run holds this trial's config.
fn check_existing(dir: &Path, trial: &Trial) -> Result<(), CliError> {
    let file = dir.join("config.toml");
    if crate::checkpoint::find(dir).is_none() || !file.is_file() {
        return Ok(());
    }
    let text = std::fs::read_to_string(&file)
        .map_err(|e| CliError::input(anyhow::anyhow!("{}: cannot read: {e}", file.display())))?;
    let same = Config::parse(&text, &file).is_ok_and(|c| c == trial.config);
    if same {
        Ok(())
    } else {
        Err(CliError::input(anyhow::anyhow!(
            "{}: holds a run of another config than trial {:?} of this sweep (did the sweep \
             or its base config change?): use another --out, or remove the folder",
            dir.display(),
            trial.name
        )))
    }
}

/// Runs `navrl sweep`. `stop` (Ctrl-C) interrupts the running trials with checkpoints.
pub fn run(args: &SweepArgs, stop: &AtomicBool) -> Result<SweepSummary, CliError> {
    if args.backend == Backend::Local {
        if args.scheduler != Scheduler::Fifo {
            return Err(CliError::input(anyhow::anyhow!(
                "--scheduler {} needs --backend ray (the local backend runs every trial to the end)",
                args.scheduler.name()
            )));
        }
        if args.address.is_some() {
            return Err(CliError::input(anyhow::anyhow!(
                "--address needs --backend ray"
            )));
        }
    }
    if args.jobs == Some(0) {
        return Err(CliError::input(anyhow::anyhow!(
            "--jobs must be at least 1"
        )));
    }
    if !(args.cpus_per_trial > 0.0 && args.cpus_per_trial.is_finite()) {
        return Err(CliError::input(anyhow::anyhow!(
            "--cpus-per-trial must be a positive number"
        )));
    }
    let sweep = SweepFile::read(&args.sweep)?;
    let trials = plan::expand(&sweep)?;
    let out = args.out.clone().unwrap_or_else(|| default_out(&args.sweep));
    if args.dry_run {
        for t in &trials {
            println!("{}", out.join(&t.name).display());
        }
        println!(
            "{} trials ({} grid points x {} seeds)",
            trials.len(),
            sweep.points(),
            trials.len() / sweep.points().max(1)
        );
        return Ok(SweepSummary {
            out,
            trials: trials
                .iter()
                .map(|t| (t.name.clone(), Status::Pending))
                .collect(),
        });
    }
    let statuses: Vec<Status> = trials
        .iter()
        .map(|t| {
            let dir = out.join(&t.name);
            check_existing(&dir, t)?;
            Ok(results::status_on_disk(&dir))
        })
        .collect::<Result<_, CliError>>()?;
    if args.backend == Backend::Ray {
        // A missing Python side fails before anything is written.
        ray::check_python(&ray::python())?;
    }
    std::fs::create_dir_all(&out)
        .map_err(|e| CliError::from(anyhow::anyhow!("creating {}: {e}", out.display())))?;
    let todo: Vec<(&Trial, Status)> = trials
        .iter()
        .zip(&statuses)
        .filter(|(_, s)| !s.is_done())
        .map(|(t, s)| (t, *s))
        .collect();
    let skipped = trials.len() - todo.len();
    eprintln!(
        "sweep {}: {} trials ({} grid points x {} seeds), {} to run{} -> {}",
        args.sweep.display(),
        trials.len(),
        sweep.points(),
        trials.len() / sweep.points().max(1),
        todo.len(),
        if skipped > 0 {
            format!(" ({skipped} already done)")
        } else {
            String::new()
        },
        out.display()
    );
    let progress = Progress::new(trials.len(), skipped, args.metric);
    let outcomes: Vec<Outcome> = if todo.is_empty() {
        Vec::new()
    } else {
        match args.backend {
            Backend::Local => local::run(
                &args.sweep,
                &todo,
                &out,
                args.jobs.unwrap_or(1),
                stop,
                args.stop_after,
                &progress,
            ),
            Backend::Ray => {
                let r = ray::run(args, &sweep, &todo, &out, &progress);
                match r {
                    Ok(o) => o,
                    Err(e) => {
                        progress.finish();
                        return Err(e);
                    }
                }
            }
        }
    };
    progress.finish();
    let failed: Vec<String> = todo
        .iter()
        .zip(&outcomes)
        .filter(|(_, o)| matches!(o, Outcome::Failed(_)))
        .map(|((t, _), _)| t.name.clone())
        .collect();
    let res = results::collect(&sweep, &trials, &out, &failed, args.metric)?;
    println!("sweep table: {}", out.join("sweep.csv").display());
    println!("summary: {}", out.join("summary.md").display());
    if out.join("report.html").is_file() {
        println!("report: {}", out.join("report.html").display());
    }
    let summary = SweepSummary {
        out: out.clone(),
        trials: res.iter().map(|r| (r.name.clone(), r.status)).collect(),
    };
    let interrupted = outcomes.contains(&Outcome::Interrupted);
    if !failed.is_empty() {
        return Err(CliError::from(anyhow::anyhow!(
            "{} of {} trials failed: {}",
            failed.len(),
            trials.len(),
            failed.join(", ")
        )));
    }
    if interrupted {
        println!(
            "interrupted: rerun the same command to resume the unfinished trials from their checkpoints"
        );
        return Err(CliError::interrupted());
    }
    Ok(summary)
}
