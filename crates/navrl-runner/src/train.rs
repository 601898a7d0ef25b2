//! `navrl train [CONFIG.toml] [--out DIR] [--seed S] [--episodes N] [--resume RUN_DIR]`.
//!
//! A new run gets its own folder (`--out`, or `runs/<name>-s<seed>-<UTC time>`), holding the
//! resolved `config.toml`, `automata.json` (the goals' DFAs, for `navrl-report`),
//! `metrics.csv`, `evals.csv`, `checkpoint/`, and at the end
//! `eval.json`, `episodes.json` and `plots/`. `--resume` continues a run folder from its
//! checkpoint (with `--episodes` to train past the configured count). Ctrl-C stops at the
//! end of the current episode, writes the metrics and a checkpoint, and exits with code 130.

use crate::config::{Config, DEFAULT_CONFIG, DEFAULT_CONFIG_NAME};
use crate::error::CliError;
use crate::metrics::{self, EvalReport};
use crate::runner::{self, Runner, TrainOutcome, TrainSettings};
use crate::setup::{self, Purpose, Source};
use crate::{checkpoint, plots};
use anyhow::Context as _;
use navrl_env::replay::EpisodeReplay;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Arguments of `navrl train`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct TrainArgs {
    /// The run config (TOML). Without it: the embedded three-colour grid task.
    pub config: Option<PathBuf>,
    /// The run folder to create (default `runs/<name>-s<seed>-<UTC time>`).
    #[cfg_attr(feature = "clap", arg(long))]
    pub out: Option<PathBuf>,
    /// Override `training.seed` (and the default evaluation seed with it).
    #[cfg_attr(feature = "clap", arg(long))]
    pub seed: Option<u64>,
    /// Override `training.episodes` (with --resume: train up to this many in total).
    #[cfg_attr(feature = "clap", arg(long))]
    pub episodes: Option<u64>,
    /// Continue the run in this folder from its checkpoint.
    #[cfg_attr(feature = "clap", arg(long, value_name = "RUN_DIR", conflicts_with_all = ["config", "out", "seed"]))]
    pub resume: Option<PathBuf>,
    /// Stop as if interrupted after this many episodes (for tests of resuming).
    #[cfg_attr(feature = "clap", arg(long, hide = true))]
    pub stop_after: Option<u64>,
    /// The config as TOML text instead of a file (library callers; `config`, if given, names
    /// it in error messages).
    #[cfg_attr(feature = "clap", arg(skip))]
    pub config_text: Option<String>,
}

/// `YYYYMMDD-HHMMSS` of the current UTC time.
fn utc_stamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

fn new_run_dir(cfg: &Config, out: Option<&Path>) -> Result<PathBuf, CliError> {
    let dir = if let Some(d) = out {
        if checkpoint::find(d).is_some() || d.join("config.toml").exists() {
            return Err(CliError::input(anyhow::anyhow!(
                "{}: already holds a run (use --resume {0} to continue it, or another --out)",
                d.display()
            )));
        }
        d.to_path_buf()
    } else {
        {
            let base = PathBuf::from("runs").join(format!(
                "{}-s{}-{}",
                cfg.training.name,
                cfg.training.seed,
                utc_stamp()
            ));
            let mut dir = base.clone();
            let mut k = 2;
            while dir.exists() {
                dir = PathBuf::from(format!("{}-{k}", base.display()));
                k += 1;
            }
            dir
        }
    };
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("creating the run folder {}", dir.display()))?;
    Ok(dir)
}

/// The runner settings of a config.
pub fn settings(cfg: &Config, stop_after: Option<u64>) -> TrainSettings {
    let t = &cfg.training;
    TrainSettings {
        episodes: t.episodes,
        max_steps: t.max_steps,
        seed: t.seed,
        eval_every: t.eval_every,
        eval_episodes: t.eval_episodes,
        eval_seed: cfg.eval_seed(),
        checkpoint_every: t.checkpoint_every,
        progress: true,
        quiet: false,
        stop_after,
    }
}

/// What a finished training produced.
#[derive(Debug, Clone)]
pub struct TrainSummary {
    /// The run folder.
    pub dir: PathBuf,
    /// The final greedy evaluation (`eval.json`).
    pub eval: EvalReport,
    /// Episodes trained in all.
    pub episodes: u64,
    /// Environment steps trained in all.
    pub steps: u64,
}

/// Runs `navrl train`: trains into a new run folder (or resumes one), evaluates, writes the
/// report. Setting `stop` (Ctrl-C in the CLI) ends training after the current episode with a
/// loadable checkpoint and [`CliError::interrupted`].
pub fn run(args: &TrainArgs, stop: &AtomicBool) -> Result<TrainSummary, CliError> {
    run_with(args, stop, None)
}

/// [`run`] with a callback after each periodic evaluation ([`crate::runner::EvalHook`]):
/// a sweep reports to its scheduler there, and stops the trial by returning `false`.
pub fn run_with(
    args: &TrainArgs,
    stop: &AtomicBool,
    on_eval: Option<crate::runner::EvalHook<'_>>,
) -> Result<TrainSummary, CliError> {
    run_with_output(args, stop, on_eval, false)
}

/// [`run_with`] that prints nothing when `quiet` (no progress bar, no evaluation lines, no
/// summary): sweeps run many trials at once and draw one progress bar for all.
pub fn run_with_output(
    args: &TrainArgs,
    stop: &AtomicBool,
    on_eval: Option<crate::runner::EvalHook<'_>>,
    quiet: bool,
) -> Result<TrainSummary, CliError> {
    let say = |line: String| {
        if !quiet {
            println!("{line}");
        }
    };
    let note = |line: String| {
        if !quiet {
            eprintln!("{line}");
        }
    };
    let (src, dir, resuming) = if let Some(dir) = &args.resume {
        let file = dir.join("config.toml");
        if !file.is_file() {
            return Err(CliError::input(anyhow::anyhow!(
                "{}: not a run folder (no config.toml)",
                dir.display()
            )));
        }
        let mut src = setup::read_source(&file)?;
        if let Some(n) = args.episodes {
            src.config.training.episodes = n;
        }
        (src, dir.clone(), true)
    } else {
        let (text, file) = match (&args.config_text, &args.config) {
            (Some(text), name) => (
                text.clone(),
                name.clone().unwrap_or_else(|| PathBuf::from("<config>")),
            ),
            (None, Some(f)) => (
                std::fs::read_to_string(f).map_err(|e| {
                    CliError::input(anyhow::anyhow!(
                        "{}: cannot read the config: {e}",
                        f.display()
                    ))
                })?,
                f.clone(),
            ),
            (None, None) => (
                DEFAULT_CONFIG.to_string(),
                PathBuf::from(DEFAULT_CONFIG_NAME),
            ),
        };
        let src = setup::parse_source(text, file, |c| {
            if let Some(s) = args.seed {
                c.training.seed = s;
            }
            if let Some(n) = args.episodes {
                c.training.episodes = n;
            }
        })?;
        if src.config.training.episodes == 0 {
            return Err(CliError::input(anyhow::anyhow!(
                "--episodes must be at least 1"
            )));
        }
        (src, PathBuf::new(), false)
    };
    let cfg = src.config.clone();
    // Everything that can fail on bad input comes before the run folder is created.
    let env = setup::build_env(&src, Purpose::Train)?;
    let eval_env = setup::build_env(&src, Purpose::Eval)?;
    let agent = setup::build_agent(&src, &env.observation_space(), &env.action_space())?;
    let automata_text = setup::automata_json(&src, env.as_ref())?;
    crate::evaluate::check_stored(
        eval_env.as_ref(),
        cfg.evaluation.episodes,
        "evaluation.episodes",
    )?;
    let dir = if resuming {
        dir
    } else {
        new_run_dir(&cfg, args.out.as_deref())?
    };
    let mut train_settings = settings(&cfg, args.stop_after);
    train_settings.quiet = quiet;
    let mut runner = Runner::new(env, eval_env, agent, dir.clone(), train_settings);
    if resuming {
        runner.resume().map_err(|e| match e {
            runner::RunError::Checkpoint(_) | runner::RunError::Inconsistent(_) => {
                CliError::input(e)
            }
            other => CliError::from(other),
        })?;
        note(format!(
            "resuming {} at episode {} (step {}) of {}",
            dir.display(),
            runner.state.episodes_done,
            runner.state.global_step,
            cfg.training.episodes
        ));
    } else {
        note(format!(
            "training {} ({} on {}, {} episodes) into {}",
            cfg.training.name,
            cfg.agent.algorithm.name(),
            cfg.environment.map(),
            cfg.training.episodes,
            dir.display()
        ));
    }
    // The resolved config, written before training so an interrupted run can be resumed.
    metrics::write_atomic(&dir.join("config.toml"), config_text(&src).as_bytes())
        .with_context(|| format!("writing {}", dir.join("config.toml").display()))?;
    let automata = dir.join("automata.json");
    metrics::write_atomic(&automata, automata_text.as_bytes())
        .with_context(|| format!("writing {}", automata.display()))?;
    if let Some(hook) = on_eval {
        runner.set_on_eval(hook);
    }
    let outcome = runner.train(stop)?;
    plots::write_training_plots(
        &dir.join("plots"),
        &runner.rows,
        &runner.evals,
        cfg.training.plot_window,
        &cfg.training.plot_formats,
    )
    .map_err(|e| anyhow::anyhow!("drawing plots: {e}"))?;
    if outcome == TrainOutcome::Interrupted {
        print_report(&dir, quiet);
        say(format!(
            "interrupted after episode {} (step {}); metrics and checkpoint saved in {}\n\
             continue with: navrl train --resume {}",
            runner.state.episodes_done,
            runner.state.global_step,
            dir.display(),
            dir.display()
        ));
        return Err(CliError::interrupted_in(dir));
    }
    let report = final_evaluation(&mut runner, &src)?;
    say(format!(
        "trained {} episodes ({} steps, {:.1} s)",
        runner.state.episodes_done, runner.state.global_step, runner.state.wall_time_s
    ));
    say(format!("evaluation: {}", report.summary()));
    print_report(&dir, quiet);
    say(format!("run folder: {}", dir.display()));
    Ok(TrainSummary {
        dir,
        eval: report,
        episodes: runner.state.episodes_done,
        steps: runner.state.global_step,
    })
}

/// Writes the run's `report.html` and prints its path (unless `quiet`). A report that cannot
/// be written is a warning, not a failed run: the results it would show are already on disk.
fn print_report(dir: &Path, quiet: bool) {
    match crate::report::write_run_report(dir) {
        Ok(path) if !quiet => println!("report: {}", path.display()),
        Ok(_) => {}
        Err(e) => eprintln!("warning: no report.html: {e}"),
    }
}

fn config_text(src: &Source) -> String {
    format!(
        "# Resolved config of this run (from {}); `navrl train --resume` and `navrl eval` read it.\n\n{}",
        src.file.display(),
        src.config.to_toml()
    )
}

/// The greedy evaluation at the end of training: `eval.json` and `episodes.json` in the
/// runner's folder.
pub fn final_evaluation(runner: &mut Runner<'_>, src: &Source) -> Result<EvalReport, CliError> {
    let cfg = &src.config;
    let (report, replays) = runner::evaluate(
        runner.eval_env.as_mut(),
        runner.agent.as_mut(),
        cfg.evaluation.episodes,
        cfg.eval_seed(),
        cfg.training.max_steps,
        cfg.evaluation.record,
    )
    .map_err(CliError::from)?;
    let report = annotate(
        report,
        src,
        runner.state.episodes_done,
        runner.state.global_step,
    );
    write_eval(&runner.dir, None, &report, &replays)?;
    Ok(report)
}

/// Fills the run-level fields of an evaluation report.
pub fn annotate(mut report: EvalReport, src: &Source, episodes: u64, steps: u64) -> EvalReport {
    src.config.environment.map().clone_into(&mut report.map);
    report.formulas = src.config.goals.iter().map(|g| g.formula.clone()).collect();
    if let crate::config::Environment::Diffdrive(d) = &src.config.environment {
        report.mean_time_s = report
            .mean_success_length
            .map(|l| l * d.robot.control_period);
    }
    report.trained_episodes = episodes;
    report.trained_steps = steps;
    report
}

/// Writes `eval.json` (to `out`, default in the run folder) and, when there are replays,
/// `episodes.json` beside it.
pub fn write_eval(
    dir: &Path,
    out: Option<&Path>,
    report: &EvalReport,
    replays: &[EpisodeReplay],
) -> Result<(), CliError> {
    let path = out.map_or_else(|| dir.join("eval.json"), Path::to_path_buf);
    let json = serde_json::to_string_pretty(report).map_err(anyhow::Error::from)?;
    metrics::write_atomic(&path, json.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    if !replays.is_empty() {
        let rpath = path.with_file_name("episodes.json");
        let json = serde_json::to_string(replays).map_err(anyhow::Error::from)?;
        metrics::write_atomic(&rpath, json.as_bytes())
            .with_context(|| format!("writing {}", rpath.display()))?;
    }
    Ok(())
}
