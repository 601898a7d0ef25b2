//! `navrl eval RUN_DIR [--episodes N] [--map FILE] [--formula F] [--seed S] [--out FILE]`:
//! greedy evaluation of a run's checkpoint, on its own task or another map or goal (how
//! generalisation is measured). Prints a summary and writes `eval.json` (and `episodes.json`
//! with the recorded episodes) in the run folder, or to `--out`.
//!
//! A tabular agent can only be evaluated where its table fits: the same feature bounds
//! (map size) and the same automaton sizes; anything else is a clear error.

use crate::checkpoint;
use crate::error::CliError;
use crate::runner;
use crate::setup::{self, Purpose, Source};
use crate::train::{annotate, write_eval};
use navrl_agents::Agent;
use navrl_env::wrappers::GoalConfig;
use std::path::{Path, PathBuf};

/// Arguments of `navrl eval`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct EvalArgs {
    /// The run folder (as written by `navrl train`).
    pub run_dir: PathBuf,
    /// Episodes (default: the config's `evaluation.episodes`).
    #[cfg_attr(feature = "clap", arg(long))]
    pub episodes: Option<usize>,
    /// Evaluate on this map (a built-in name or a map file) instead of the training map.
    #[cfg_attr(feature = "clap", arg(long))]
    pub map: Option<String>,
    /// Evaluate this goal formula instead of the training goals (keeps the first goal's
    /// reward and shaping).
    #[cfg_attr(feature = "clap", arg(long))]
    pub formula: Option<String>,
    /// Seed of the evaluation episodes (default: the config's).
    #[cfg_attr(feature = "clap", arg(long))]
    pub seed: Option<u64>,
    /// Where to write the evaluation (default RUN_DIR/eval.json).
    #[cfg_attr(feature = "clap", arg(long))]
    pub out: Option<PathBuf>,
}

/// A trained run, ready to evaluate.
pub struct LoadedRun {
    /// Its config (with the overrides applied).
    pub src: Source,
    /// The evaluation environment.
    pub env: Box<dyn navrl_env::Env>,
    /// The agent, loaded from the checkpoint.
    pub agent: Box<dyn Agent>,
    /// The checkpoint's counters.
    pub state: checkpoint::RunnerState,
}

impl std::fmt::Debug for LoadedRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LoadedRun")
            .field("file", &self.src.file)
            .field("state", &self.state)
            .finish_non_exhaustive()
    }
}

/// The config of run folder `dir` with a map and formula override.
pub fn run_source(
    dir: &Path,
    map: Option<&str>,
    formula: Option<&str>,
) -> Result<Source, CliError> {
    let file = dir.join("config.toml");
    if !file.is_file() {
        return Err(CliError::input(anyhow::anyhow!(
            "{}: not a run folder (no config.toml)",
            dir.display()
        )));
    }
    let mut src = setup::read_source(&file)?;
    apply_overrides(&mut src, map, formula);
    Ok(src)
}

/// Replaces a config's map (`--map`) and goals (`--formula`, keeping the first goal's reward
/// and shaping), so that errors point at the command line.
pub fn apply_overrides(src: &mut Source, map: Option<&str>, formula: Option<&str>) {
    if let Some(m) = map {
        src.config.environment.set_map(m.to_string());
        src.map_origin = Some("--map".into());
    }
    if let Some(f) = formula {
        // A navigation run may have no goal to take the reward from.
        let first = src.config.goals.first().cloned();
        src.config.goals = vec![GoalConfig {
            formula: f.to_string(),
            ..first.unwrap_or_else(|| GoalConfig::new(f))
        }];
        src.text = String::new();
        src.file = PathBuf::from("--formula");
    }
}

/// The config of run folder `dir` with a map and formula override, its agent loaded from
/// the checkpoint.
pub fn load_run(
    dir: &Path,
    map: Option<&str>,
    formula: Option<&str>,
) -> Result<LoadedRun, CliError> {
    let src = run_source(dir, map, formula)?;
    let env = setup::build_env(&src, Purpose::Eval)?;
    let mut agent = setup::build_agent(&src, &env.observation_space(), &env.action_space())?;
    let state = checkpoint::load(dir, agent.as_mut()).map_err(CliError::input)?;
    Ok(LoadedRun {
        src,
        env,
        agent,
        state,
    })
}

/// Fails when `episodes` asks for more evaluation episodes than the environment stores
/// (a navigation map's start/target pairs): they would not be the stored ones.
pub fn check_stored(env: &dyn navrl_env::Env, episodes: usize, what: &str) -> Result<(), CliError> {
    let stored = env.stored_episodes();
    if stored > 0 && episodes > stored {
        return Err(CliError::input(anyhow::anyhow!(
            "{what} = {episodes}, but the map stores {stored} evaluation episodes (start/target pairs)"
        )));
    }
    Ok(())
}

/// Runs `navrl eval`: writes `eval.json` (and `episodes.json`) and returns the report.
pub fn run(args: &EvalArgs) -> Result<crate::metrics::EvalReport, CliError> {
    let LoadedRun {
        src,
        mut env,
        mut agent,
        state,
    } = load_run(&args.run_dir, args.map.as_deref(), args.formula.as_deref())?;
    let cfg = &src.config;
    let episodes = args.episodes.unwrap_or(cfg.evaluation.episodes);
    if episodes == 0 {
        return Err(CliError::input(anyhow::anyhow!(
            "--episodes must be at least 1"
        )));
    }
    check_stored(env.as_ref(), episodes, "--episodes")?;
    let seed = args.seed.unwrap_or(cfg.eval_seed());
    let (report, replays) = runner::evaluate(
        env.as_mut(),
        agent.as_mut(),
        episodes,
        seed,
        cfg.training.max_steps,
        cfg.evaluation.record,
    )?;
    let report = annotate(report, &src, state.episodes_done, state.global_step);
    write_eval(&args.run_dir, args.out.as_deref(), &report, &replays)?;
    // A navigation run has no formula to name.
    let goals = if report.formulas.is_empty() {
        String::new()
    } else {
        format!(" with {}", report.formulas.join(" & "))
    };
    println!(
        "{} after {} training episodes, on {}{goals}",
        agent.name(),
        state.episodes_done,
        report.map,
    );
    println!("{}", report.summary());
    Ok(report)
}
