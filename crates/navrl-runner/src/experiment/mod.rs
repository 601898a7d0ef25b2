//! `navrl experiment mapless`: the poster's experiment end to end (de Villiers & Brink,
//! "Learning fine-grained control for mapless navigation"). `navrl experiment sapientino`
//! and `navrl experiment missions` live in [`sapientino`] and [`missions`].
//!
//! 1. **Train** one DDPG/TD3 agent per reward (DB, DB-V) and seed, for a fixed budget of
//!    environment steps (random starts and targets, the environment's time limit). By default
//!    (`configs/mapless/experiment.toml`) on generated worlds, a new one every 10 episodes
//!    with a curriculum ([`navrl_env::diffdrive::generate`]); the poster's protocol
//!    (`configs/mapless/poster.toml`) on the one training room. The shipped test maps are
//!    never trained on ([`check_not_trained_on_tests`]). Each agent folder `OUT/AGENT/seedS`
//!    is a run folder (`config.toml`, `checkpoint/`, `metrics.csv`) that `navrl eval`,
//!    `navrl render` and `navrl report` take; `experiment.toml` beside it holds the
//!    experiment settings it was trained with, so a rerun reuses it. Optional: a share of the
//!    training episodes along the planner's routes ([`routes`], `route_fraction`), and model
//!    selection on held-out generated worlds ([`validation`], `[validation]`).
//! 2. **Evaluate** every agent greedily, with laser noise off, on the stored evaluation pairs
//!    of every map in `maps` (generated worlds held out, the four test maps) and of
//!    `moving_maps` with moving obstacles ([`MovingEval`]): success, collision and timeout
//!    rates, mean path length and time of the successful episodes (`eval.json` per agent).
//! 3. **Planner + DB-V**: the same DB-V agents under the Theta* global planner
//!    ([`crate::planner`]); the agent sees the current waypoint as its target, and a robot
//!    that makes no progress backs out and re-plans ([`eval`]).
//! 4. **Report**: `results.md` and `results.csv` (mean ± standard deviation over seeds and the
//!    worst seed), a bar chart like the poster's Figure 11 (`success.png`), learning curves
//!    (`curves.png`), and trajectory pictures like Figures 12–14 (`trajectories/`), see
//!    [`report`]. Maps are named by label ([`eval::map_labels`]): nothing is written outside
//!    the output folder.
//!
//! Everything is seeded: the same config and seeds give the same numbers. Runs are
//! sequential on one thread (`--jobs` runs several trainings at once).
//!
//! Cost: training dominates, `steps` × (environment step + one DDPG update); evaluation is
//! `episodes × maps × agents × 3` greedy episodes of at most `max_steps` forward passes.

pub mod eval;
pub mod missions;
pub mod ray;
pub mod report;
pub mod routes;
pub mod sapientino;
pub mod shield;
pub mod tracker;
pub mod validation;

use crate::config::{
    AgentSection, Algorithm, Config, Environment, EvaluationSection, TrainingSection,
};
use crate::error::CliError;
use crate::sweep::Backend;
use anyhow::Context;
use navrl_agents::Agent;
use navrl_agents::ddpg::{Ddpg, DdpgConfig};
use navrl_agents::driver::run_episode;
use navrl_env::Env;
use navrl_env::diffdrive::{COLLISION, DiffDrive, DiffDriveConfig, RewardKind};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `navrl experiment`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct ExperimentArgs {
    #[cfg_attr(feature = "clap", command(subcommand))]
    pub which: Which,
}

#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Subcommand))]
pub enum Which {
    /// DB vs DB-V vs planner + DB-V on the training map and four test maps.
    Mapless(MaplessArgs),
    /// The report's five Sapientino tasks: PPO and Double DQN, network variants, CRM.
    Sapientino(sapientino::SapientinoArgs),
    /// Temporal missions over named places: TD3 + mask + CRM vs TD3 + onehot vs the
    /// automaton planner + learned control.
    Missions(missions::MissionsArgs),
}

/// The flags `navrl experiment mapless` and `navrl experiment missions` share.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct StudyArgs {
    /// The experiment config (TOML; default: the experiment's embedded
    /// `configs/EXPERIMENT/experiment.toml`).
    #[cfg_attr(feature = "clap", arg(long))]
    pub config: Option<PathBuf>,
    /// Seeds per agent (overrides the config).
    #[cfg_attr(feature = "clap", arg(long))]
    pub seeds: Option<u64>,
    /// Training steps per agent, and per controller of the missions' task planner
    /// (overrides the config).
    #[cfg_attr(feature = "clap", arg(long))]
    pub steps: Option<u64>,
    /// Evaluation episodes per map (overrides the config; at most the stored 300).
    #[cfg_attr(feature = "clap", arg(long))]
    pub episodes: Option<usize>,
    /// Trainings run at once (local: threads; ray: concurrent trials). Default 1.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 1))]
    pub jobs: usize,
    /// Output folder. Default `runs/EXPERIMENT` (`runs/mapless`, `runs/missions`).
    #[cfg_attr(feature = "clap", arg(long))]
    pub out: Option<PathBuf>,
    /// Where the trainings run: `local` (threads, `--jobs`) or `ray` (each training not yet
    /// in the output folder is a Ray Tune trial on a cluster, through the Python package, as
    /// `navrl sweep --backend ray`); the evaluation and the report are made here in both
    /// cases.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value_t = Backend::Local))]
    pub backend: Backend,
    /// The Ray cluster (`auto` or `HOST:PORT`; default a new local Ray instance). Ray backend
    /// only.
    #[cfg_attr(feature = "clap", arg(long))]
    pub address: Option<String>,
}

impl StudyArgs {
    /// `--out`, or `default` without it.
    pub fn out_or(&self, default: &str) -> PathBuf {
        self.out.clone().unwrap_or_else(|| PathBuf::from(default))
    }
}

/// Arguments of `navrl experiment mapless`.
pub type MaplessArgs = StudyArgs;

/// The planner's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// Occupancy grid cell size, metres. Default 0.05.
    pub resolution: f64,
    /// Inflation beyond the robot's radius, metres: the berth the path keeps from obstacles
    /// where there is room. Default 0.25 (outside the default `task.d_safe` band).
    pub margin: f64,
    /// The smaller margin tried when `margin` closes every path (narrow doors), metres;
    /// `None`: no fallback. Default 0.15 (inflation 0.255 m, outside the default `d_safe`:
    /// at 0.1 the any-angle routes through 0.7 m gaps hug the corners inside the unsafe
    /// band).
    pub fallback_margin: Option<f64>,
    /// The last margin tried, when `fallback_margin` closes every path too (gaps under about
    /// 0.55 m, which generated worlds have down to 0.45 m), metres; `None`: none. Under
    /// `shield_margin` its routes pass where the shield may stop the robot (the path tracker
    /// then stalls round wall ends: the shipped mapless config uses 0.05); above it, the
    /// task planner's routes between a forbidden place's berth and a wall may close (the
    /// hazard mission on corridors). Default 0.02.
    pub last_margin: Option<f64>,
    /// Waypoint spacing along the path, metres. Default 0.75.
    pub spacing: f64,
    /// Switch to the next waypoint when nearer than this, metres. Default 0.5.
    pub reach: f64,
    /// Switch to the next waypoint when the robot has not come 2 cm nearer the current one
    /// for this many steps (0: never). Default 60 (6 s).
    pub stall_steps: usize,
    /// Recovery: when the remaining route (to the current waypoint, then along the path) has
    /// not shrunk by 5 cm for this many steps, the robot backs out for `backup_steps` steps and
    /// the path is planned again from where it stands (0: never). Default 100 (10 s).
    pub replan_steps: usize,
    /// Steps of the back-out (full reverse, or turning in place when the laser sees an
    /// obstacle within 0.25 m behind). Default 15 (1.5 s, about 0.3 m).
    pub backup_steps: usize,
    /// A collision shield on every command under the planner ([`shield::LaserGuard`]): a
    /// command whose arc over the next 3 control periods would bring the robot within
    /// `shield_margin` of a point the laser sees is replaced by a steer toward the waypoint,
    /// a turn in place, or a stop. Default true (false: the poster's planner + learned
    /// control, as `configs/mapless/poster.toml`).
    pub shield: bool,
    /// The shield's berth beyond the footprint, metres. Default 0.03.
    pub shield_margin: f64,
    /// From this recovery of an episode on, every re-planned route is driven by a
    /// pure-pursuit path tracker ([`tracker`]) over its first `tracker_distance` metres and
    /// wherever its clearance is under `tracker_clearance`; the learned controller drives the
    /// rest (0: never, the learned controller drives everything). Default 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub tracker_after: usize,
    /// How far along each re-planned route the tracker drives first, metres. Default 1.5.
    pub tracker_distance: f64,
    /// The route clearance (to the nearest obstacle, metres) under which the tracker drives.
    /// Default 0.3.
    pub tracker_clearance: f64,
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's `skip_serializing_if` passes a reference
fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            resolution: 0.05,
            margin: 0.25,
            fallback_margin: Some(0.15),
            last_margin: Some(0.02),
            spacing: 0.75,
            reach: 0.5,
            stall_steps: 60,
            replan_steps: 100,
            backup_steps: 15,
            shield: true,
            shield_margin: 0.03,
            tracker_after: 0,
            tracker_distance: 1.5,
            tracker_clearance: 0.3,
        }
    }
}

impl PlannerConfig {
    /// Checks the ranges; the message names the field (`planner.NAME`).
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("resolution", self.resolution),
            ("spacing", self.spacing),
            ("reach", self.reach),
            ("tracker_distance", self.tracker_distance),
            ("tracker_clearance", self.tracker_clearance),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("planner.{name} must be > 0, got {v}"));
            }
        }
        let margins = [
            ("margin", Some(self.margin)),
            ("fallback_margin", self.fallback_margin),
            ("last_margin", self.last_margin),
            ("shield_margin", Some(self.shield_margin)),
        ];
        for (name, v) in margins {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(format!("planner.{name} must be >= 0, got {v}"));
            }
        }
        Ok(())
    }
}

/// The whole experiment's config (`configs/mapless/experiment.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    /// Seeds per reward. Default 3.
    pub seeds: u64,
    /// First seed. Default 0.
    pub first_seed: u64,
    /// Training steps per agent. Default 100,000.
    pub steps: u64,
    /// Evaluation episodes per map (stored pairs, in order). Default 300.
    pub episodes: usize,
    /// Evaluation maps; the first is reported as the training map. Default the five built-ins.
    pub maps: Vec<String>,
    /// Step limit of an evaluation episode. Default: the training limit,
    /// `environment.max_steps`. The test maps are larger than the training room, and their
    /// longest stored routes need more time even at top speed (`results.md` gives each map's
    /// share of pairs whose planned route cannot be driven within the limit).
    pub eval_max_steps: Option<usize>,
    /// The training environment (its `reward.kind` is set per agent).
    pub environment: DiffDriveConfig,
    /// The agent.
    pub agent: DdpgConfig,
    /// The global planner.
    pub planner: PlannerConfig,
    /// Maps also evaluated with moving obstacles, each reported as `LABEL+movers` (`LABEL+movers-give-way` with `[movers] give_way`). Default
    /// none (the shipped configs list the four test maps).
    pub moving_maps: Vec<String>,
    /// The moving obstacles of those evaluations.
    pub movers: MovingEval,
    /// Model selection on held-out worlds during training ([`validation`]). Default off.
    pub validation: validation::ValidationConfig,
    /// The share of training episodes whose target follows the global planner's waypoints
    /// toward the goal, as under the planner at evaluation ([`routes`]), in `[0, 1]`.
    /// Default 0 (the poster's training: random targets only).
    pub route_fraction: f64,
}

/// The moving obstacles of the evaluations on `moving_maps`: `count` discs placed at random
/// in free space at each episode (at least 1 m from the start), each at a speed drawn
/// uniformly from `[speed_min, speed_max]` in a uniform direction, bouncing off the walls
/// ([`navrl_env::diffdrive::movers`]). Placement is seeded, so every agent meets the same
/// movers on the same pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MovingEval {
    /// Discs per episode. Default 4.
    pub count: usize,
    /// Their radius, metres. Default 0.2.
    pub radius: f64,
    /// Slowest speed, m/s. Default 0.3.
    pub speed_min: f64,
    /// Fastest speed, m/s. Default 1.0 (pedestrians).
    pub speed_max: f64,
    /// The movers give way to the robot (bounce off it as off a wall), so that only the
    /// robot's own drive into a mover is a collision. Default false: they do not see it, and
    /// at up to five times the Burger's top speed they hit a robot that stands still in a
    /// third of the episodes within 30 s (`python/examples/movers_exposure.py`).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub give_way: bool,
}

impl Default for MovingEval {
    fn default() -> Self {
        Self {
            count: 4,
            radius: 0.2,
            speed_min: 0.3,
            speed_max: 1.0,
            give_way: false,
        }
    }
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self {
            seeds: 3,
            first_seed: 0,
            steps: 100_000,
            episodes: 300,
            maps: ["train", "corridors", "clutter", "utraps", "rooms"]
                .map(String::from)
                .to_vec(),
            eval_max_steps: None,
            environment: DiffDriveConfig::default(),
            agent: DdpgConfig::default(),
            planner: PlannerConfig::default(),
            moving_maps: Vec::new(),
            movers: MovingEval::default(),
            validation: validation::ValidationConfig::default(),
            route_fraction: 0.0,
        }
    }
}

impl ExperimentConfig {
    /// The step limit of evaluation episodes: `eval_max_steps`, else `environment.max_steps`.
    pub fn eval_steps(&self) -> usize {
        self.eval_max_steps.unwrap_or(self.environment.max_steps)
    }
}

/// Stored pairs per map recorded into each agent's `episodes.json` (the first ones).
pub const RECORDED_PAIRS: usize = 2;

/// The embedded default config: training on generated worlds.
pub const DEFAULT_CONFIG: &str = include_str!("../../../../configs/mapless/experiment.toml");

/// The poster's single-room protocol (`configs/mapless/poster.toml`).
pub const POSTER_CONFIG: &str = include_str!("../../../../configs/mapless/poster.toml");

/// Parses an experiment config, naming the file, line and column on error.
pub fn parse_config(text: &str, file: &str) -> Result<ExperimentConfig, CliError> {
    toml::from_str(text).map_err(|e| {
        let at = e
            .span()
            .map(|s| {
                let before = &text[..s.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let col = before.rsplit('\n').next().map_or(0, str::len) + 1;
                format!(":{line}:{col}")
            })
            .unwrap_or_default();
        CliError::input(anyhow::anyhow!("{file}{at}: {}", e.message()))
    })
}

/// The two agents of the experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reward {
    /// Distance-based.
    Db,
    /// Distance-based with velocity term.
    DbV,
}

impl Reward {
    /// Folder and table name.
    pub fn name(self) -> &'static str {
        match self {
            Reward::Db => "db",
            Reward::DbV => "db_v",
        }
    }

    fn kind(self) -> RewardKind {
        match self {
            Reward::Db => RewardKind::Db,
            Reward::DbV => RewardKind::DbV,
        }
    }
}

/// One training episode of a learning curve.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CurveRow {
    /// Episode index.
    pub episode: u64,
    /// Environment steps at the episode's end.
    pub steps: u64,
    /// Return.
    pub ret: f64,
    /// Length in steps.
    pub length: usize,
    /// Reached the target.
    pub success: bool,
    /// Ended in a collision.
    pub collision: bool,
    /// The critic's mean `Q(s, a)` on the episode's last minibatch (0 before learning).
    pub q_mean: f64,
}

/// A trained agent with its curve.
pub struct Trained {
    /// Which reward.
    pub reward: Reward,
    /// Its seed.
    pub seed: u64,
    /// The agent.
    pub agent: Ddpg,
    /// Its learning curve.
    pub curve: Vec<CurveRow>,
    /// Training wall time, seconds.
    pub seconds: f64,
}

impl std::fmt::Debug for Trained {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trained")
            .field("reward", &self.reward)
            .field("seed", &self.seed)
            .finish_non_exhaustive()
    }
}

/// Trains one agent on the training environment for `cfg.steps` steps.
pub fn train(
    cfg: &ExperimentConfig,
    reward: Reward,
    seed: u64,
    dir: &Path,
) -> anyhow::Result<Trained> {
    let mut env_cfg = cfg.environment.clone();
    env_cfg.reward.kind = reward.kind();
    let max_steps = env_cfg.max_steps;
    let inner = DiffDrive::new(env_cfg).map_err(|e| anyhow::anyhow!("environment: {e}"))?;
    let mut env = navrl_env::wrappers::TimeLimit::new(
        routes::Routed::new(inner, cfg.planner.clone(), cfg.route_fraction),
        max_steps,
    );
    let mut agent = Ddpg::new(
        cfg.agent.clone(),
        &env.observation_space(),
        &env.action_space(),
        seed,
    )?;
    let mut validator = validation::Validator::new(cfg)?;
    let start = Instant::now();
    let mut curve = Vec::new();
    let mut episode = 0u64;
    let mut last_report = Instant::now();
    while agent.steps() < cfg.steps {
        let mut collided = false;
        let s = run_episode(
            &mut env,
            &mut agent,
            (episode == 0).then_some(seed),
            true,
            usize::MAX,
            |_, _| {},
            |v| collided = v.step.info.labels.contains(COLLISION),
        )?;
        curve.push(CurveRow {
            episode,
            steps: agent.steps(),
            ret: s.ret,
            length: s.length,
            success: s.success == Some(true),
            collision: collided,
            q_mean: s
                .last_stats
                .as_ref()
                .and_then(|st| st.values.iter().find(|(n, _)| *n == "q_mean"))
                .map_or(0.0, |(_, v)| *v),
        });
        episode += 1;
        if let Some(v) = &mut validator
            && let Some(r) = v.maybe_validate(&mut agent, false)
        {
            eprintln!(
                "  {} seed {seed}: validation at {} steps: success {:.1}%, collision {:.1}%",
                reward.name(),
                r.steps,
                100.0 * r.success,
                100.0 * r.collision
            );
        }
        if last_report.elapsed().as_secs() >= 60 {
            last_report = Instant::now();
            let recent = &curve[curve.len().saturating_sub(50)..];
            let n = recent.len() as f64;
            let frac = |f: fn(&CurveRow) -> bool| {
                100.0 * recent.iter().filter(|r| f(r)).count() as f64 / n
            };
            let mean = |f: fn(&CurveRow) -> f64| recent.iter().map(f).sum::<f64>() / n;
            eprintln!(
                "  {} seed {seed}: {} steps, {episode} episodes; last 50: success {:.0}%, collision {:.0}%, return {:.1}, length {:.0}, Q {:.1}; {:.0} steps/s",
                reward.name(),
                agent.steps(),
                frac(|r| r.success),
                frac(|r| r.collision),
                mean(|r| r.ret),
                mean(|r| r.length as f64),
                mean(|r| r.q_mean),
                agent.steps() as f64 / start.elapsed().as_secs_f64()
            );
        }
    }
    let selected = validator.as_mut().and_then(|v| v.select_best(&mut agent));
    let seconds = start.elapsed().as_secs_f64();
    std::fs::create_dir_all(dir)?;
    if let Some(v) = &validator {
        validation::write_csv(&dir.join("validation.csv"), &v.rows)?;
    }
    // The experiment's settings this agent was trained with (its reward kind set), read back
    // by `load_trained`; and a run config, so that `navrl eval`, `navrl render` and `navrl
    // report` take the agent folder like any run folder.
    let mut own = cfg.clone();
    own.environment.reward.kind = reward.kind();
    let text = toml::to_string_pretty(&own).context("serialising the config")?;
    crate::metrics::write_atomic(&dir.join(EXPERIMENT_FILE), text.as_bytes())?;
    let run = run_config(&own, reward, seed, curve.len() as u64);
    crate::metrics::write_atomic(&dir.join("config.toml"), run.to_toml().as_bytes())?;
    let state = crate::checkpoint::RunnerState {
        episodes_done: curve.len() as u64,
        global_step: agent.steps(),
        wall_time_s: seconds,
        finished: true,
        ..crate::checkpoint::RunnerState::new(agent.name())
    };
    crate::checkpoint::save(dir, &agent, &state)?;
    report::write_curve_csv(&dir.join("metrics.csv"), &curve)?;
    let meta = serde_json::json!({
        "training_seconds": seconds,
        "steps": agent.steps(),
        "selected_at_step": selected.map(|r| r.steps),
        "selected_validation_success": selected.map(|r| r.success),
    });
    navrl_agents::checkpoint::write_atomic(
        &dir.join("training.json"),
        serde_json::to_string_pretty(&meta)?.as_bytes(),
    )?;
    Ok(Trained {
        reward,
        seed,
        agent,
        curve,
        seconds,
    })
}

/// The experiment settings an agent folder was trained with (its `config.toml` is a run
/// config).
pub const EXPERIMENT_FILE: &str = "experiment.toml";

/// The run config of an experiment agent (`OUT/AGENT/seedS/config.toml`): the training
/// environment with the agent's reward, DDPG with the experiment's settings, the training
/// seed and step limit, and an evaluation like the experiment's (stored pairs, noise off).
/// A map file is named by its absolute path, since a run config's relative paths are read
/// from the run folder. `navrl eval` on the folder runs the training step limit
/// (`environment.max_steps`), not `eval_max_steps`.
pub fn run_config(cfg: &ExperimentConfig, reward: Reward, seed: u64, episodes: u64) -> Config {
    let mut env = cfg.environment.clone();
    env.reward.kind = reward.kind();
    if let Ok(abs) = std::fs::canonicalize(&env.map) {
        env.map = abs.to_string_lossy().into_owned();
    }
    let max_steps = env.max_steps;
    Config {
        environment: Environment::Diffdrive(env),
        goals: Vec::new(),
        agent: AgentSection {
            algorithm: Algorithm::Ddpg,
            ddpg: cfg.agent.clone(),
            ..AgentSection::default()
        },
        training: TrainingSection {
            name: reward.name().to_string(),
            seed,
            episodes: episodes.max(1),
            max_steps,
            eval_every: 0,
            ..TrainingSection::default()
        },
        evaluation: EvaluationSection {
            episodes: cfg
                .episodes
                .clamp(1, navrl_env::diffdrive::task::EVAL_PAIRS),
            seed: Some(seed),
            record: 1,
            noise: false,
        },
    }
}

/// Runs `navrl experiment ...`.
pub fn run(args: &ExperimentArgs) -> Result<(), CliError> {
    match &args.which {
        Which::Mapless(a) => mapless(a),
        Which::Sapientino(a) => sapientino::run(a),
        Which::Missions(a) => missions::run(a),
    }
}

fn mapless(args: &MaplessArgs) -> Result<(), CliError> {
    let (text, file) = match &args.config {
        Some(p) => (
            std::fs::read_to_string(p)
                .with_context(|| format!("reading {}", p.display()))
                .map_err(CliError::input)?,
            p.display().to_string(),
        ),
        None => (
            DEFAULT_CONFIG.to_string(),
            "configs/mapless/experiment.toml".into(),
        ),
    };
    let mut cfg = parse_config(&text, &file)?;
    if let Some(s) = args.seeds {
        cfg.seeds = s;
    }
    if let Some(s) = args.steps {
        cfg.steps = s;
    }
    if let Some(e) = args.episodes {
        cfg.episodes = e;
    }
    if cfg.seeds == 0 || cfg.maps.is_empty() || cfg.episodes == 0 {
        return Err(CliError::input(anyhow::anyhow!(
            "{file}: seeds, episodes and maps must not be empty"
        )));
    }
    if cfg.eval_max_steps == Some(0) {
        return Err(CliError::input(anyhow::anyhow!(
            "{file}: eval_max_steps must be at least 1"
        )));
    }
    cfg.agent
        .validate()
        .map_err(|e| CliError::input(anyhow::anyhow!("{file}: agent: {e}")))?;
    cfg.environment
        .validate()
        .map_err(|e| CliError::input(anyhow::anyhow!("{file}: environment: {e}")))?;
    check_not_trained_on_tests(&cfg)
        .map_err(|e| CliError::input(anyhow::anyhow!("{file}: {e}")))?;
    validation::check_validation_maps(&cfg)
        .map_err(|e| CliError::input(anyhow::anyhow!("{file}: {e}")))?;
    check_routes(&cfg).map_err(|e| CliError::input(anyhow::anyhow!("{file}: {e}")))?;
    cfg.planner
        .validate()
        .map_err(|e| CliError::input(anyhow::anyhow!("{file}: {e}")))?;
    let out = &args.out_or("runs/mapless");
    std::fs::create_dir_all(out)?;
    let resolved = toml::to_string_pretty(&cfg).context("serialising the config")?;
    navrl_agents::checkpoint::write_atomic(&out.join("config.toml"), resolved.as_bytes())?;
    // Load every evaluation map once (fails early on a bad map name).
    let mut maps = eval::EvalMaps::load(&cfg)?;
    eprintln!(
        "mapless experiment: {} seeds x 2 rewards x {} steps on {}; {} episodes on each of {} maps ({} with moving obstacles) -> {}",
        cfg.seeds,
        cfg.steps,
        cfg.environment.map,
        cfg.episodes,
        maps.maps.len(),
        cfg.moving_maps.len(),
        out.display()
    );
    let jobs: Vec<(Reward, u64)> = [Reward::Db, Reward::DbV]
        .into_iter()
        .flat_map(|r| (0..cfg.seeds).map(move |s| (r, cfg.first_seed + s)))
        .collect();
    if args.backend == Backend::Local && args.address.is_some() {
        return Err(CliError::input(anyhow::anyhow!(
            "--address needs --backend ray"
        )));
    }
    let trained = train_all(&cfg, &jobs, args, out)?;
    // Every agent alone, and every DB-V agent again under the planner, on the job threads
    // (each with its own copy of the evaluation worlds).
    let passes: Vec<(&Trained, bool)> = trained
        .iter()
        .flat_map(|t| {
            let planner = (t.reward == Reward::DbV).then_some((t, true));
            std::iter::once((t, false)).chain(planner)
        })
        .collect();
    let name_of = |t: &Trained, planner: bool| {
        if planner {
            "planner_db_v"
        } else {
            t.reward.name()
        }
    };
    let evaluated = crate::parallel::map(&passes, args.jobs.max(1), |&(t, planner)| {
        let name = name_of(t, planner);
        eprintln!(
            "evaluating {name} seed {} ({:.0} s of training, {:.0} steps/s)",
            t.seed,
            t.seconds,
            t.agent.steps() as f64 / t.seconds
        );
        let mut worlds = eval::EvalMaps::load(&cfg)?;
        let mut agent = t.agent.clone();
        Ok::<_, anyhow::Error>(worlds.evaluate(&mut agent, &cfg, planner, RECORDED_PAIRS))
    });
    let mut results = Vec::new();
    for (&(t, planner), e) in passes.iter().zip(evaluated) {
        let (r, replays) = e?;
        let name = name_of(t, planner);
        let dir = agent_dir(out, name, t.seed);
        std::fs::create_dir_all(&dir)?;
        eval::write_eval_json(&dir.join("eval.json"), name, t, &r)?;
        eval::write_episodes_json(&dir.join("episodes.json"), &replays)?;
        results.push((name.to_string(), t.seed, r));
    }
    report::write_all(out, &cfg, &mut maps, &trained, &results)?;
    eprintln!("wrote {}", out.join("results.md").display());
    Ok(())
}

/// The shipped test maps: never trained on.
pub const TEST_MAPS: [&str; 4] = ["corridors", "clutter", "utraps", "rooms"];

/// Fails when the training maps (`environment.map` and `environment.maps`) include a shipped
/// test map or an evaluation map other than the first (the training row): those are the
/// unseen benchmark. Generated worlds are raster maps named `gen-KIND-SEED`, so they never
/// equal a shipped map (`navrl_env::diffdrive::generate`'s tests check it); the evaluation's
/// generated worlds use fixed seeds, while training draws 64-bit seeds from its generator.
pub fn check_not_trained_on_tests(cfg: &ExperimentConfig) -> Result<(), String> {
    let env = &cfg.environment;
    let same = |a: &str, b: &str| {
        a == b
            || matches!(
                (std::fs::canonicalize(a), std::fs::canonicalize(b)),
                (Ok(x), Ok(y)) if x == y
            )
    };
    for (field, m) in std::iter::once(("environment.map", &env.map))
        .chain(env.maps.iter().map(|m| ("environment.maps", m)))
    {
        if TEST_MAPS.contains(&m.as_str()) {
            return Err(format!(
                "{field}: `{m}` is a shipped test map, never trained on (train on `train`, `generated:KIND` or your own maps)"
            ));
        }
        let evaluated = cfg.maps.iter().skip(1).chain(&cfg.moving_maps);
        if let Some(e) = evaluated.into_iter().find(|e| same(e, m)) {
            return Err(format!(
                "{field}: `{m}` is also an evaluation map (`{e}`): a test map must be unseen"
            ));
        }
    }
    Ok(())
}

/// Checks `route_fraction` and that route training cannot end an episode at a waypoint
/// (half of `planner.reach` must exceed `task.target_radius`: within half the reach the next
/// waypoint becomes the target, before the robot can reach the current one).
pub fn check_routes(cfg: &ExperimentConfig) -> Result<(), String> {
    let f = cfg.route_fraction;
    if !(0.0..=1.0).contains(&f) {
        return Err(format!("route_fraction: must be in [0, 1], got {f}"));
    }
    let (reach, radius) = (cfg.planner.reach, cfg.environment.task.target_radius);
    if f > 0.0 && 0.5 * reach <= radius {
        return Err(format!(
            "planner.reach ({reach}) must exceed twice environment.task.target_radius ({radius}) when route_fraction > 0: \
             a waypoint within the target radius would end the episode as a success"
        ));
    }
    Ok(())
}

/// `map` as an absolute path when it names a file or folder that exists (generator names
/// such as `generated:mixed` and built-in map names stay as they are).
fn absolute_map(map: &str) -> String {
    match std::fs::canonicalize(map) {
        Ok(p) => p.to_string_lossy().into_owned(),
        Err(_) => map.to_string(),
    }
}

/// `cfg` with its training map's path absolute (see [`absolute_map`]).
pub fn with_absolute_map(cfg: &ExperimentConfig) -> ExperimentConfig {
    let mut c = cfg.clone();
    c.environment.map = absolute_map(&c.environment.map);
    for m in &mut c.validation.maps {
        *m = absolute_map(m);
    }
    c
}

/// An agent's folder in the experiment's output: `OUT/AGENT/seedS`.
fn agent_dir(out: &Path, agent: &str, seed: u64) -> PathBuf {
    out.join(agent).join(format!("seed{seed}"))
}

/// The agent trained earlier in `dir` by the same training settings (environment with this
/// reward, agent, steps), if there is one: its checkpoint, curve and training time. The
/// planner, the evaluation maps and their step limit may differ, so a changed evaluation
/// reuses the trained agents. `None` when anything is missing or differs.
pub fn load_trained(
    cfg: &ExperimentConfig,
    reward: Reward,
    seed: u64,
    dir: &Path,
) -> Option<Trained> {
    let text = std::fs::read_to_string(dir.join(EXPERIMENT_FILE)).ok()?;
    let old: ExperimentConfig = toml::from_str(&text).ok()?;
    let mut env = cfg.environment.clone();
    env.reward.kind = reward.kind();
    // A map named by a relative path here may be absolute there (a Ray trial's settings).
    let same_env = |a: &DiffDriveConfig, b: &DiffDriveConfig| {
        let (mut a, mut b) = (a.clone(), b.clone());
        a.map = absolute_map(&a.map);
        b.map = absolute_map(&b.map);
        a == b
    };
    if !same_env(&old.environment, &env) || old.agent != cfg.agent || old.steps != cfg.steps {
        return None;
    }
    let seconds = ["training.json", "eval.json"].iter().find_map(|f| {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(f)).ok()?).ok()?;
        v.get("training_seconds")?.as_f64()
    })?;
    let curve = report::read_curve_csv(&dir.join("metrics.csv")).ok()?;
    let probe = DiffDrive::new(env).ok()?;
    let mut agent = Ddpg::new(
        cfg.agent.clone(),
        &probe.observation_space(),
        &probe.action_space(),
        seed,
    )
    .ok()?;
    agent.load(&dir.join("checkpoint")).ok()?;
    (agent.steps() >= cfg.steps).then_some(Trained {
        reward,
        seed,
        agent,
        curve,
        seconds,
    })
}

fn train_all(
    cfg: &ExperimentConfig,
    jobs: &[(Reward, u64)],
    args: &MaplessArgs,
    out: &Path,
) -> Result<Vec<Trained>, CliError> {
    let dir_of = |r: Reward, s: u64| agent_dir(out, r.name(), s);
    let mut reused: Vec<Option<Trained>> = jobs
        .iter()
        .map(|&(r, s)| load_trained(cfg, r, s, &dir_of(r, s)))
        .collect();
    for (&(r, s), t) in jobs.iter().zip(&reused) {
        if t.is_some() {
            eprintln!(
                "reusing {} seed {s}: trained with the same settings in {}",
                r.name(),
                dir_of(r, s).display()
            );
        }
    }
    let todo: Vec<(Reward, u64)> = jobs
        .iter()
        .zip(&reused)
        .filter(|(_, t)| t.is_none())
        .map(|(j, _)| *j)
        .collect();
    let mut fresh = if args.backend == Backend::Ray && !todo.is_empty() {
        let ray_jobs = todo
            .iter()
            .map(|&(r, s)| ray::mapless_job(cfg, r, s, &dir_of(r, s)))
            .collect::<Result<Vec<_>, _>>()?;
        eprintln!("training {} agents as Ray Tune trials", ray_jobs.len());
        let source = args
            .config
            .clone()
            .unwrap_or_else(|| PathBuf::from("configs/mapless/experiment.toml"));
        ray::run(
            &ray_jobs,
            args.address.as_deref(),
            Some(args.jobs.max(1)),
            &source,
            out,
        )?;
        // The trials wrote the agent folders; read them back as on a rerun.
        todo.iter()
            .map(|&(r, s)| {
                load_trained(cfg, r, s, &dir_of(r, s)).ok_or_else(|| {
                    CliError::from(anyhow::anyhow!(
                        "the Ray trial of {} seed {s} finished without a trained agent in {}",
                        r.name(),
                        dir_of(r, s).display()
                    ))
                })
            })
            .collect::<Result<Vec<_>, _>>()?
    } else {
        train_fresh(cfg, &todo, args.jobs.max(1), out)?
    }
    .into_iter();
    Ok(reused
        .iter_mut()
        .map(|t| {
            t.take()
                .unwrap_or_else(|| fresh.next().expect("one fresh agent per job not reused"))
        })
        .collect())
}

fn train_fresh(
    cfg: &ExperimentConfig,
    jobs: &[(Reward, u64)],
    threads: usize,
    out: &Path,
) -> anyhow::Result<Vec<Trained>> {
    let dir_of = |r: Reward, s: u64| agent_dir(out, r.name(), s);
    let results = crate::parallel::map(jobs, threads, |&(r, s)| {
        eprintln!("training {} seed {s}", r.name());
        train(cfg, r, s, &dir_of(r, s))
    });
    results.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_configs_parse_validate_and_never_train_on_a_test_map() {
        let cfg = parse_config(DEFAULT_CONFIG, "experiment.toml").unwrap();
        cfg.agent.validate().unwrap();
        cfg.environment.validate().unwrap();
        assert!(cfg.environment.map.starts_with("generated:"));
        assert_eq!(cfg.seeds, 5);
        assert_eq!(cfg.moving_maps, TEST_MAPS.map(String::from).to_vec());
        for m in TEST_MAPS {
            assert!(cfg.maps.iter().any(|x| x == m), "{m}");
        }
        check_not_trained_on_tests(&cfg).unwrap();
        let poster = parse_config(POSTER_CONFIG, "poster.toml").unwrap();
        assert_eq!(poster.environment.map, "train");
        assert_eq!(poster.maps.len(), 5);
        check_not_trained_on_tests(&poster).unwrap();
        // Training on a test map, or on a map also evaluated, is refused.
        let mut bad = poster.clone();
        bad.environment.map = "utraps".into();
        assert!(
            check_not_trained_on_tests(&bad)
                .unwrap_err()
                .contains("utraps")
        );
        let mut bad = poster;
        bad.environment.maps = vec!["my.yaml".into()];
        bad.maps.push("my.yaml".into());
        assert!(
            check_not_trained_on_tests(&bad)
                .unwrap_err()
                .contains("my.yaml")
        );
    }

    #[test]
    fn bad_tracker_settings_are_refused_and_the_tracker_is_off_by_default() {
        let cfg = parse_config(DEFAULT_CONFIG, "experiment.toml").unwrap();
        assert_eq!(cfg.planner.tracker_after, 1);
        cfg.planner.validate().unwrap();
        let mut p = cfg.planner.clone();
        p.tracker_clearance = f64::NAN;
        assert!(
            p.validate()
                .unwrap_err()
                .contains("planner.tracker_clearance")
        );
        let mut p = cfg.planner;
        p.tracker_distance = 0.0;
        assert!(
            p.validate()
                .unwrap_err()
                .contains("planner.tracker_distance")
        );
        // Off (0) is the default, and is not written out.
        let off = PlannerConfig::default();
        assert_eq!(off.tracker_after, 0);
        assert!(!toml::to_string(&off).unwrap().contains("tracker_after"));
    }

    #[test]
    fn unknown_field_names_file_line_and_column() {
        let err = parse_config("seeds = 2\n[agent]\nbatch = 3\n", "x.toml").unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("x.toml:3:1"), "{msg}");
        assert!(msg.contains("batch"), "{msg}");
    }

    /// Every file below `dir`, relative to it.
    fn files_under(dir: &Path) -> Vec<PathBuf> {
        let mut out = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    out.push(p.strip_prefix(dir).unwrap().to_path_buf());
                }
            }
        }
        out.sort();
        out
    }

    #[test]
    fn a_map_file_by_absolute_path_stays_untouched_and_agent_folders_are_run_folders() {
        let root = std::env::temp_dir().join(format!("navrl-exp-abs-{}", std::process::id()));
        let (maps_dir, out) = (root.join("maps"), root.join("out"));
        std::fs::create_dir_all(&maps_dir).unwrap();
        // A map without stored pairs: the experiment draws reachable ones.
        let map = maps_dir.join("box.toml");
        std::fs::write(
            &map,
            "bounds = [[0.0, 0.0], [4.0, 4.0]]\n[[rect]]\nmin = [1.8, 0.0]\nmax = [2.2, 2.8]\n",
        )
        .unwrap();
        let config = root.join("exp.toml");
        std::fs::write(
            &config,
            format!(
                "seeds = 1\nsteps = 200\nepisodes = 2\neval_max_steps = 30\n\
                 maps = [\"train\", \"{}\"]\n[environment]\nmax_steps = 40\n\
                 [agent]\nactor_hidden = [8]\ncritic_hidden = [8]\nlearning_starts = 50\n\
                 batch_size = 8\n",
                map.display()
            ),
        )
        .unwrap();
        let args = MaplessArgs {
            config: Some(config),
            seeds: None,
            steps: None,
            episodes: None,
            jobs: 1,
            out: Some(out.clone()),
            backend: Backend::Local,
            address: None,
        };
        mapless(&args).unwrap();
        assert_eq!(files_under(&maps_dir), vec![PathBuf::from("box.toml")]);
        let md = std::fs::read_to_string(out.join("results.md")).unwrap();
        assert!(md.contains("| box |") || md.contains(" box |"), "{md}");
        assert!(!md.contains(&maps_dir.display().to_string()), "{md}");
        // Success by the route's retreat from the target: a row per static map, every agent
        // in results.csv.
        let section = md
            .split("## DB-V's success by what the route asks")
            .nth(1)
            .expect("the detour section");
        assert!(section.contains("| target in sight |"), "{md}");
        assert!(section.contains("hidden, retreat ≥ 4 m |"), "{md}");
        assert!(section.lines().any(|l| l.starts_with("| box | ")), "{md}");
        let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
        for agent in ["db", "db_v", "planner_db_v"] {
            let has = |metric: &str| {
                csv.lines()
                    .any(|l| l.starts_with(&format!("{agent},{metric}")))
            };
            assert!(has("near_miss,box,"), "{csv}");
            assert!(has("success_in_sight,") || has("success_retreat_"), "{csv}");
        }
        // Every timeout is counted, near the target or not.
        let near = md
            .split("## timeouts near the target")
            .nth(1)
            .expect("near misses");
        let row = near
            .lines()
            .find(|l| l.starts_with("| DB-V |"))
            .expect("{md}");
        assert_eq!(row.matches(" of ").count(), 2, "{row}");
        assert!(
            files_under(&out.join("trajectories"))
                .iter()
                .any(|f| f.to_string_lossy().starts_with("box_pair")),
        );
        // 30 steps (0.6 m at most) reach no target: DB-V's failures are drawn, by kind.
        assert!(files_under(&out.join("trajectories")).iter().any(|f| {
            let f = f.to_string_lossy();
            f.ends_with("_db_v_timeout.png") || f.ends_with("_db_v_collision.png")
        }),);
        // The agent folder works with `navrl eval` and `navrl render`, here on the map file.
        let agent = out.join("db_v").join("seed0");
        let report = crate::evaluate::run(&crate::evaluate::EvalArgs {
            run_dir: agent.clone(),
            episodes: Some(2),
            map: Some(map.display().to_string()),
            formula: None,
            seed: None,
            out: Some(out.join("eval-box.json")),
        })
        .unwrap();
        assert_eq!(report.episodes, 2);
        crate::render::run(&crate::render::RenderArgs {
            run_dir: Some(agent),
            out: Some(out.join("box.png")),
            episode: 1,
            map: Some(map.display().to_string()),
            formula: None,
            seed: None,
            random: false,
            config: None,
        })
        .unwrap();
        assert_eq!(files_under(&maps_dir), vec![PathBuf::from("box.toml")]);
        std::fs::remove_dir_all(&root).ok();
    }

    #[test]
    fn tiny_experiment_trains_and_evaluates_consistently() {
        let mut cfg = ExperimentConfig {
            steps: 300,
            episodes: 4,
            maps: vec!["train".into(), "utraps".into()],
            ..ExperimentConfig::default()
        };
        cfg.agent.actor_hidden = vec![16];
        cfg.agent.critic_hidden = vec![16];
        cfg.agent.learning_starts = 100;
        cfg.agent.batch_size = 8;
        cfg.environment.max_steps = 60;
        let dir = std::env::temp_dir().join(format!("navrl-exp-{}", std::process::id()));
        let t = train(&cfg, Reward::DbV, 0, &dir).unwrap();
        assert!(t.agent.steps() >= 300 && t.agent.updates() > 0);
        assert!(dir.join("checkpoint/ddpg.json").exists() && dir.join("metrics.csv").exists());
        // The same training settings reuse the agent; other steps or another reward do not.
        let again = load_trained(&cfg, Reward::DbV, 0, &dir).expect("reused");
        assert_eq!(again.agent.steps(), t.agent.steps());
        assert_eq!(again.curve.len(), t.curve.len());
        assert_eq!(again.curve[0].ret.to_bits(), {
            let r: f64 = format!("{:.4}", t.curve[0].ret).parse().unwrap();
            r.to_bits()
        });
        let mut probe = t.agent.clone();
        let mut reloaded = again.agent.clone();
        let obs = navrl_env::Obs::features(vec![0.5; 29]);
        assert_eq!(probe.act(&obs, false), reloaded.act(&obs, false));
        let mut other = cfg.clone();
        other.eval_max_steps = Some(90);
        other.planner.margin = 0.3;
        assert!(load_trained(&other, Reward::DbV, 0, &dir).is_some());
        other.steps = 400;
        assert!(load_trained(&other, Reward::DbV, 0, &dir).is_none());
        assert!(load_trained(&cfg, Reward::Db, 0, &dir).is_none());
        let mut maps = eval::EvalMaps::load(&cfg).unwrap();
        let mut agent = t.agent.clone();
        for planner in [false, true] {
            let (r, replays) = maps.evaluate(&mut agent, &cfg, planner, 1);
            // One recorded pair per map, starting at the reset, with the scene.
            assert_eq!(replays.len(), 2);
            for (ep, m) in replays.iter().zip(&r) {
                assert_eq!(ep.scene.env, "diffdrive");
                assert!(ep.steps.len() >= 2 && ep.steps[0].action.is_none());
                assert_eq!(ep.success, Some(m.outcomes[0] == eval::Outcome::Success));
            }
            assert_eq!(r.len(), 2);
            for m in &r {
                assert_eq!(m.episodes, 4);
                let total = m.success_rate + m.collision_rate + m.timeout_rate;
                assert!((total - 1.0).abs() < 1e-12, "{m:?}");
                let timeouts = m.outcomes.iter().filter(|o| **o == eval::Outcome::Timeout);
                assert!(m.near_misses <= timeouts.count(), "{m:?}");
            }
            // Greedy evaluation is deterministic.
            let (again, _) = maps.evaluate(&mut agent, &cfg, planner, 0);
            assert_eq!(again[1].outcomes, r[1].outcomes);
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
