//! `navrl render [RUN_DIR] [--out FILE.png|svg] [--episode K] [--map M] [--formula F]
//! [--seed S] [--random] [--config FILE]`: draws evaluation episode `K` on its map.
//!
//! With a run folder, the run's agent drives greedily (the same episode `navrl eval` runs as
//! its `K`-th); with `--random`, uniformly random actions drive instead, and no run folder is
//! needed: `navrl render --random --map clutter` draws a navigation map with a random
//! trajectory (the world is the one of `--config`, or the defaults of the map's kind).
//!
//! Sapientino pictures show walls, colours, the path and the beeps numbered in order
//! (`navrl_env::sapientino::render_trajectory`); navigation pictures show the map, the path,
//! the target, and the robot with its last laser scan (`navrl_env::diffdrive::render`); a
//! mission's pictures add the map's named places and colour the path by automaton state.

use crate::config::{DEFAULT_CONFIG, Environment};
use crate::error::CliError;
use crate::evaluate::{LoadedRun, apply_overrides, load_run, run_source};
use crate::runner;
use crate::setup::{self, Purpose, Source};
use navrl_env::diffdrive::{BUILTIN_MAPS, Map};
use navrl_env::replay::EpisodeReplay;
use navrl_env::sapientino::render_trajectory;
use std::path::{Path, PathBuf};

/// Sapientino's beep action (the same index in every command set).
const BEEP: usize = 4;

/// Arguments of `navrl render`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct RenderArgs {
    /// The run folder (optional with --random).
    pub run_dir: Option<PathBuf>,
    /// The picture to write, `.png` or `.svg` (default RUN_DIR/trajectory.png, or
    /// `<map>-random.png` without a run folder).
    #[cfg_attr(feature = "clap", arg(long))]
    pub out: Option<PathBuf>,
    /// Which evaluation episode to draw, from 0 (on a navigation map: its stored
    /// start/target pair K).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0))]
    pub episode: usize,
    /// Draw on this map instead of the run's (a built-in name or a map file).
    #[cfg_attr(feature = "clap", arg(long))]
    pub map: Option<String>,
    /// Use this goal formula instead of the training goals.
    #[cfg_attr(feature = "clap", arg(long))]
    pub formula: Option<String>,
    /// Evaluation seed (default: the config's).
    #[cfg_attr(feature = "clap", arg(long))]
    pub seed: Option<u64>,
    /// Drive with uniformly random actions instead of the trained agent.
    #[cfg_attr(feature = "clap", arg(long))]
    pub random: bool,
    /// Without RUN_DIR: the run config whose world to draw (default: the embedded defaults
    /// of the map's kind).
    #[cfg_attr(feature = "clap", arg(long, conflicts_with = "run_dir"))]
    pub config: Option<PathBuf>,
}

/// Whether a map name or file is a navigation map (else a Sapientino one).
fn is_navigation_map(map: &str) -> bool {
    BUILTIN_MAPS.contains(&map)
        || Path::new(map)
            .extension()
            .is_some_and(|e| ["yaml", "yml", "toml"].contains(&e.to_string_lossy().as_ref()))
}

/// The config of a render without a run folder.
fn standalone_source(args: &RenderArgs) -> Result<Source, CliError> {
    let mut src = if let Some(file) = &args.config {
        setup::read_source(file)?
    } else {
        let Some(map) = &args.map else {
            return Err(CliError::input(anyhow::anyhow!(
                "give a run folder, or --random with --map or --config"
            )));
        };
        let (text, name) = if is_navigation_map(map) {
            (
                "[environment]\nkind = \"diffdrive\"\n".to_string(),
                "<navigation defaults>",
            )
        } else {
            (
                DEFAULT_CONFIG.to_string(),
                crate::config::DEFAULT_CONFIG_NAME,
            )
        };
        setup::parse_source(text, PathBuf::from(name), |_| {})?
    };
    apply_overrides(&mut src, args.map.as_deref(), args.formula.as_deref());
    Ok(src)
}

/// Runs `navrl render`.
pub fn run(args: &RenderArgs) -> Result<(), CliError> {
    // Checked before any work; the default names are `.png`.
    if let Some(out) = &args.out {
        navrl_env::render::ImageFormat::from_path(out).map_err(CliError::input)?;
    }
    if args.run_dir.is_none() && !args.random {
        return Err(CliError::input(anyhow::anyhow!(
            "give a run folder to draw its agent, or --random (with --map or --config)"
        )));
    }
    let (src, replay) = match (&args.run_dir, args.random) {
        (Some(dir), false) => {
            let LoadedRun {
                src,
                mut env,
                mut agent,
                ..
            } = load_run(dir, args.map.as_deref(), args.formula.as_deref())?;
            let seed = args.seed.unwrap_or(src.config.eval_seed());
            // Episode K of an evaluation is reset as the K-th evaluation episode, so running
            // K + 1 episodes reproduces it exactly (episodes are cheap; K is small).
            let (_, replays) = runner::evaluate(
                env.as_mut(),
                agent.as_mut(),
                args.episode + 1,
                seed,
                src.config.training.max_steps,
                args.episode + 1,
            )?;
            let replay = replays
                .into_iter()
                .last()
                .ok_or_else(|| anyhow::anyhow!("no episode was recorded"))?;
            (src, replay)
        }
        (dir, _) => {
            let src = match dir {
                Some(d) => run_source(d, args.map.as_deref(), args.formula.as_deref())?,
                None => standalone_source(args)?,
            };
            let mut env = setup::build_env(&src, Purpose::Eval)?;
            crate::evaluate::check_stored(env.as_ref(), args.episode + 1, "--episode + 1")?;
            let seed = args.seed.unwrap_or(src.config.eval_seed());
            let replay = runner::rollout_random(
                env.as_mut(),
                args.episode,
                seed,
                src.config.training.max_steps,
            );
            (src, replay)
        }
    };
    let out = args.out.clone().unwrap_or_else(|| {
        if let Some(d) = &args.run_dir {
            d.join("trajectory.png")
        } else {
            let stem = Path::new(src.config.environment.map())
                .file_stem()
                .map_or_else(|| "map".into(), |s| s.to_string_lossy().into_owned());
            PathBuf::from(format!("{stem}-random.png"))
        }
    });
    let policy = if args.random { "random" } else { "agent" };
    let verdict = match replay.success {
        Some(true) => "success",
        Some(false) => "failure",
        None => "ended",
    };
    let steps = replay.steps.len().saturating_sub(1);
    let detail = match &src.config.environment {
        Environment::Sapientino(_) => draw_sapientino(&src, &replay, policy, verdict, &out)?,
        Environment::Diffdrive(d) => draw_navigation(
            &d.map,
            src.config.training.max_steps,
            &replay,
            policy,
            verdict,
            &out,
        )?,
    };
    println!(
        "episode {} ({policy}, {verdict}, {steps} steps{detail}) drawn to {}",
        args.episode,
        out.display()
    );
    Ok(())
}

/// Draws a Sapientino episode; returns a detail for the summary line.
fn draw_sapientino(
    src: &Source,
    replay: &EpisodeReplay,
    policy: &str,
    verdict: &str,
    out: &Path,
) -> Result<String, CliError> {
    let poses: Vec<_> = replay.steps.iter().map(|s| s.pose).collect();
    let beeps: Vec<usize> = replay
        .steps
        .iter()
        .enumerate()
        .filter(|(_, s)| s.action.as_ref().and_then(navrl_env::Action::as_discrete) == Some(BEEP))
        .map(|(i, _)| i)
        .collect();
    let map = setup::load_map(src)?;
    let title = format!(
        "{policy}, {verdict}: {} steps, {} beeps, return {:.3}",
        replay.steps.len().saturating_sub(1),
        beeps.len(),
        replay.ret
    );
    render_trajectory(&map, &poses, &beeps, Some(&title), out)
        .map_err(|e| anyhow::anyhow!("drawing {}: {e}", out.display()))?;
    Ok(format!(", {} beeps", beeps.len()))
}

/// Draws a navigation episode on its map; returns a detail for the summary line.
fn draw_navigation(
    map: &str,
    max_steps: usize,
    replay: &EpisodeReplay,
    policy: &str,
    verdict: &str,
    out: &Path,
) -> Result<String, CliError> {
    let m = Map::resolve(map).map_err(CliError::input)?;
    let path: f64 = replay
        .steps
        .windows(2)
        .map(|w| (w[1].pose.x - w[0].pose.x).hypot(w[1].pose.y - w[0].pose.y))
        .sum();
    let collided = replay.ends_with("collision");
    let mission = replay.steps.iter().any(|s| !s.automata.is_empty());
    let full = replay.steps.len() > max_steps;
    // A navigation episode ends at the target, in a collision, or at the step limit; a
    // mission also ends when its automaton can no longer accept (a violation).
    let ending = match (collided, replay.success) {
        (true, _) => "collision",
        (false, Some(true)) => verdict,
        (false, _) if mission && !full => "violation",
        (false, _) => "timeout",
    };
    let title = format!("{}: {policy} policy, {ending}, {path:.2} m", m.name);
    navrl_env::diffdrive::render::draw_replay_on(&m.world, &m.regions, replay, &title, out)
        .map_err(|e| anyhow::anyhow!("drawing {}: {e}", out.display()))?;
    Ok(format!(
        ", {path:.2} m{}",
        if collided { ", collision" } else { "" }
    ))
}
