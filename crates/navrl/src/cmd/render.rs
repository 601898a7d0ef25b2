//! `navrl render RUN_DIR [--out FILE.png|svg] [--episode K] [--map FILE] [--formula F]
//! [--seed S]`: replays evaluation episode `K` of a run greedily (the same episode `navrl
//! eval` runs as its `K`-th) and draws its trajectory on the map: walls, colours, the path,
//! and the beeps numbered in order (with `navrl_env::sapientino::render_trajectory`).

use crate::cmd::eval::{LoadedRun, load_run};
use crate::error::CliError;
use crate::runner;
use crate::setup;
use clap::Args;
use navrl_env::sapientino::render_trajectory;
use std::path::PathBuf;

/// Sapientino's beep action (the same index in every command set).
const BEEP: usize = 4;

/// Arguments of `navrl render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The run folder.
    pub run_dir: PathBuf,
    /// The picture to write, `.png` or `.svg` (default RUN_DIR/trajectory.png).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Which evaluation episode to draw, from 0.
    #[arg(long, default_value_t = 0)]
    pub episode: usize,
    /// Draw on this map instead of the training map.
    #[arg(long)]
    pub map: Option<String>,
    /// Use this goal formula instead of the training goals.
    #[arg(long)]
    pub formula: Option<String>,
    /// Evaluation seed (default: the config's).
    #[arg(long)]
    pub seed: Option<u64>,
}

/// Runs `navrl render`.
pub fn run(args: &RenderArgs) -> Result<(), CliError> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run_dir.join("trajectory.png"));
    navrl_env::render::ImageFormat::from_path(&out).map_err(CliError::input)?;
    let LoadedRun {
        src,
        mut env,
        mut agent,
        ..
    } = load_run(&args.run_dir, args.map.as_deref(), args.formula.as_deref())?;
    let cfg = &src.config;
    let seed = args.seed.unwrap_or(cfg.eval_seed());
    // Episode K of an evaluation is reset with the K-th seed of the evaluation stream, so
    // running K + 1 episodes reproduces it exactly (episodes are cheap; K is small).
    let (_, replays) = runner::evaluate(
        env.as_mut(),
        agent.as_mut(),
        args.episode + 1,
        seed,
        cfg.training.max_steps,
        args.episode + 1,
    )?;
    let replay = replays
        .last()
        .ok_or_else(|| anyhow::anyhow!("no episode was recorded"))?;
    let poses: Vec<_> = replay.steps.iter().map(|s| s.pose).collect();
    let beeps: Vec<usize> = replay
        .steps
        .iter()
        .enumerate()
        .filter(|(_, s)| s.action.as_ref().and_then(navrl_env::Action::as_discrete) == Some(BEEP))
        .map(|(i, _)| i)
        .collect();
    let map = setup::load_map(&src)?;
    let verdict = match replay.success {
        Some(true) => "success",
        Some(false) => "failure",
        None => "ended",
    };
    let title = format!(
        "{verdict}: {} steps, {} beeps, return {:.3}",
        replay.steps.len() - 1,
        beeps.len(),
        replay.ret
    );
    render_trajectory(&map, &poses, &beeps, Some(&title), &out)
        .map_err(|e| anyhow::anyhow!("drawing {}: {e}", out.display()))?;
    println!(
        "episode {} ({verdict}, {} steps, {} beeps) drawn to {}",
        args.episode,
        replay.steps.len() - 1,
        beeps.len(),
        out.display()
    );
    Ok(())
}
