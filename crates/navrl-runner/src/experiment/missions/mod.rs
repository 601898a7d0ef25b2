//! `navrl experiment missions`: temporal missions over a map's named places, learned by
//! automaton-aware agents and planned by the automaton (issue 15's study).
//!
//! For every mission of the config (`configs/missions/experiment.toml`: a sequence of three
//! places, a sequence with a forbidden zone `G !hazard`, and a choice
//! `F (kitchen | office) & F charger`), and every seed:
//!
//! 1. **Learning agents**: each `[[agents]]` entry (by default TD3 + `mask` + CRM and TD3 +
//!    `onehot` without CRM, the plain product baseline) is trained on the training map for
//!    `steps` environment steps, as `navrl train` trains a run config with that `[agent]`
//!    table and the mission as its `[[goals]]` ([`crate::setup::mission_env`]: laser, the
//!    distance and bearing to every region, the automaton state). Each folder
//!    `OUT/MISSION/AGENT/seedS` is a run folder (`navrl eval`, `navrl render` and
//!    `navrl report` take it).
//! 2. **Planner + learned control**: one point-to-point DB-V controller per seed is trained
//!    as `experiment mapless` trains its agents (`OUT/controller/seedS`), and drives each
//!    mission under the automaton's task planner ([`crate::task_planner`], [`drive`]).
//!    `task_planner = false` leaves this agent out.
//! 3. **Evaluation**: every agent greedily, laser noise off, on the first `episodes` stored
//!    starts of every map in `maps` (the training map first, then the test maps, which must
//!    carry the same region names): success, violation, collision and timeout rates.
//! 4. **Report** ([`report`]): `results.csv` (`mission,agent,metric,map,mean,std,seeds`),
//!    `results.md`, `curves.png` (training success against steps) and `trajectories/` (one
//!    episode per mission, map and agent, with the places and the path coloured by automaton
//!    state).
//!
//! A run folder whose `result.json` was made from the same run config is reused, so an
//! interrupted experiment continues where it stopped; the controller is reused as
//! `experiment mapless` reuses its agents. Everything is seeded: the same config and seeds
//! give the same numbers.
//!
//! Cost: `missions × agents × seeds` trainings of `steps` steps, `seeds` controller
//! trainings, and `missions × (agents + 1) × seeds × maps × episodes` greedy episodes.

pub mod drive;
pub mod report;
pub mod validation;

use super::{ExperimentConfig, PlannerConfig, Reward, Trained, shield};
use crate::config::{AgentSection, Config, Environment, EvaluationSection, TrainingSection};
use crate::error::CliError;
use crate::runner::{self, EVAL, Runner, episode_seed};
use crate::setup::{self, Purpose, Source};
use crate::sweep::Backend;
use crate::task_planner::TaskPlannerConfig;
use anyhow::Context as _;
use drive::{Driver, MissionOutcome};
use navrl_agents::ddpg::DdpgConfig;
use navrl_env::Env as _;
use navrl_env::diffdrive::{DiffDrive, DiffDriveConfig, Map, RewardKind};
use navrl_env::replay::EpisodeReplay;
use navrl_env::wrappers::GoalConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Arguments of `navrl experiment missions` (the flags of `experiment mapless`).
pub type MissionsArgs = super::StudyArgs;

/// A learning agent of the comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentSpec {
    /// Folder and table name (letters, digits, `-`, `_`).
    pub name: String,
    /// Display name. Default: `name`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// The run config's `[agent]` table.
    pub agent: AgentSection,
}

/// The point-to-point controller under the planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Training steps (random starts and targets on the training map, DB-V). Default:
    /// the experiment's `steps`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    /// Step limit of a training episode. Default 500.
    pub max_steps: usize,
    /// The controller's training world, as `environment.map` takes it (a map, a folder of
    /// maps, or a generator such as `"generated:mixed"`). Default: the mission's training
    /// map.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub map: Option<String>,
    /// The agent (DDPG/TD3).
    pub agent: DdpgConfig,
    /// The share of training episodes driven along the planner's waypoints, as under the
    /// task planner (see `experiment mapless`'s `route_fraction`). Default 0.
    pub route_fraction: f64,
    /// Model selection on held-out worlds during training (see `experiment mapless`'s
    /// `[validation]`). Default off.
    pub validation: super::validation::ValidationConfig,
    /// Controllers trained before: a folder with one `seedS/` per seed, as `navrl
    /// experiment mapless` writes `OUT/db_v/`. Seed S's controller is loaded from
    /// `FROM/seedS` instead of trained, and the keys above are not used; its robot, laser,
    /// frame stacking and distance scale must be the mission environment's. Default none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub from: Option<String>,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            steps: None,
            max_steps: 500,
            map: None,
            agent: DdpgConfig::default(),
            route_fraction: 0.0,
            validation: super::validation::ValidationConfig::default(),
            from: None,
        }
    }
}

/// Loads seed `seed`'s controller from `controller.from` (see [`ControllerConfig::from`]).
fn load_controller_from(cfg: &MissionsConfig, from: &str, seed: u64) -> Result<Trained, String> {
    let dir = Path::new(from).join(format!("seed{seed}"));
    let file = dir.join(super::EXPERIMENT_FILE);
    let text = std::fs::read_to_string(&file)
        .map_err(|e| format!("controller.from: reading {}: {e}", file.display()))?;
    let trained: ExperimentConfig = toml::from_str(&text)
        .map_err(|e| format!("controller.from: {}: {}", file.display(), e.message()))?;
    let (m, c) = (&cfg.environment, &trained.environment);
    let differs = [
        ("robot", m.robot != c.robot),
        ("laser", m.laser != c.laser),
        ("frame_stack", m.frame_stack != c.frame_stack),
        ("trail", m.trail != c.trail),
        (
            "task.distance_scale",
            m.task.distance_scale != c.task.distance_scale,
        ),
    ];
    if let Some((key, _)) = differs.iter().find(|(_, d)| *d) {
        return Err(format!(
            "controller.from: {} was trained with another environment.{key} than this \
             experiment's environment.{key}",
            dir.display()
        ));
    }
    super::load_trained(&trained, Reward::DbV, seed, &dir).ok_or_else(|| {
        format!(
            "controller.from: {} holds no finished DB-V agent (experiment.toml, checkpoint, \
             training.json and metrics.csv of `navrl experiment mapless`'s OUT/db_v/seed{seed})",
            dir.display()
        )
    })
}

/// The whole experiment's config (`configs/missions/experiment.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionsConfig {
    /// Seeds per agent. Default 3.
    pub seeds: u64,
    /// First seed. Default 0.
    pub first_seed: u64,
    /// Training steps per learning agent. Default 300,000.
    pub steps: u64,
    /// Evaluation episodes per map (stored starts, in order). Default 300.
    pub episodes: usize,
    /// Evaluation maps; the first is the training map's row. Default `train`, `corridors`,
    /// `utraps`.
    pub maps: Vec<String>,
    /// Step limit of an evaluation episode. Default `environment.max_steps`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eval_max_steps: Option<usize>,
    /// The mission environment (training map, laser, reward, step limit).
    pub environment: DiffDriveConfig,
    /// The missions: goal tables with a `name` each.
    pub missions: Vec<GoalConfig>,
    /// The learning agents.
    pub agents: Vec<AgentSpec>,
    /// The planner's point-to-point controller.
    pub controller: ControllerConfig,
    /// The global planner (waypoints, recovery) as in `experiment mapless`.
    pub planner: PlannerConfig,
    /// The berth the task planner keeps around cells that would violate a mission, metres.
    /// Default 0.3.
    pub forbidden_margin: f64,
    /// The safety shield on the controller's commands under the task planner (on by
    /// default; see [`shield`]).
    pub shield: shield::ShieldConfig,
    /// Model selection of the learning agents on held-out starts (see [`validation`]).
    /// Default off: the last agent is evaluated.
    pub validation: validation::MissionValidation,
    /// Whether the automaton planner + learned control is one of the study's agents. With
    /// `false` no controller is trained or loaded and the report holds the learning agents
    /// only (a study of them alone). Default true.
    pub task_planner: bool,
}

impl Default for MissionsConfig {
    fn default() -> Self {
        Self {
            seeds: 3,
            first_seed: 0,
            steps: 300_000,
            episodes: 300,
            maps: ["train", "corridors", "utraps"].map(String::from).to_vec(),
            eval_max_steps: None,
            environment: DiffDriveConfig::default(),
            missions: Vec::new(),
            agents: Vec::new(),
            controller: ControllerConfig::default(),
            planner: PlannerConfig::default(),
            forbidden_margin: 0.3,
            shield: shield::ShieldConfig::default(),
            task_planner: true,
            validation: validation::MissionValidation::default(),
        }
    }
}

impl MissionsConfig {
    /// The step limit of evaluation episodes.
    pub fn eval_steps(&self) -> usize {
        self.eval_max_steps.unwrap_or(self.environment.max_steps)
    }

    /// The name of mission `k`.
    pub fn mission_name(&self, k: usize) -> &str {
        self.missions[k].name.as_deref().unwrap_or("mission")
    }

    /// The `experiment mapless` config the controller is trained with: the mission
    /// environment's robot and laser, DB-V, random starts and targets on the training map.
    pub fn controller_experiment(&self) -> ExperimentConfig {
        let mut env = self.environment.clone();
        env.reward.kind = RewardKind::DbV;
        env.max_steps = self.controller.max_steps;
        if let Some(m) = &self.controller.map {
            env.map.clone_from(m);
        }
        ExperimentConfig {
            seeds: self.seeds,
            first_seed: self.first_seed,
            steps: self.controller.steps.unwrap_or(self.steps),
            episodes: self.episodes,
            maps: self.maps.clone(),
            eval_max_steps: Some(self.eval_steps()),
            environment: env,
            agent: self.controller.agent.clone(),
            planner: self.planner.clone(),
            moving_maps: Vec::new(),
            movers: super::MovingEval::default(),
            validation: self.controller.validation.clone(),
            route_fraction: self.controller.route_fraction,
        }
    }

    /// Checks names and ranges; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.seeds == 0 || self.episodes == 0 || self.steps == 0 {
            return Err("seeds, steps and episodes must be at least 1".into());
        }
        if self.maps.is_empty() {
            return Err("maps: name at least the training map".into());
        }
        if self.eval_max_steps == Some(0) {
            return Err("eval_max_steps must be at least 1".into());
        }
        if self.missions.is_empty() {
            return Err("missions: at least one [[missions]] table is needed".into());
        }
        if !self.task_planner && self.agents.is_empty() {
            return Err(
                "task_planner = false and no [[agents]]: the experiment has nothing to run".into(),
            );
        }
        self.planner.validate()?;
        self.validation.validate()?;
        if self.task_planner {
            let controller = self.controller_experiment();
            super::check_routes(&controller).map_err(|e| format!("controller.{e}"))?;
            super::validation::check_validation_maps(&controller)
                .map_err(|e| format!("controller.{e}"))?;
        }
        let ok = |n: &str| {
            !n.is_empty()
                && n.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_".contains(c))
        };
        for (i, m) in self.missions.iter().enumerate() {
            match &m.name {
                Some(n) if ok(n) => {}
                Some(n) => {
                    return Err(format!(
                        "missions[{i}].name: {n:?}: use letters, digits, '-' or '_'"
                    ));
                }
                None => return Err(format!("missions[{i}].name is missing")),
            }
            if self.missions[..i].iter().any(|o| o.name == m.name) {
                return Err(format!("missions[{i}].name: declared twice"));
            }
            // A malformed formula is named here, by its mission; later it would be an error
            // in the generated run config, whose line numbers are not this file's.
            let (logic, name) = match m.logic {
                navrl_env::wrappers::temporal_goal::GoalLogic::Ldlf => {
                    (navrl_logic::Logic::Ldlf, "ldlf")
                }
                navrl_env::wrappers::temporal_goal::GoalLogic::Ltlf => {
                    (navrl_logic::Logic::Ltlf, "ltlf")
                }
            };
            if let Err(e) = navrl_logic::Config::new(logic).parse(&m.formula) {
                return Err(format!("missions[{i}].formula (logic = {name:?}): {e}"));
            }
        }
        for (i, a) in self.agents.iter().enumerate() {
            if !ok(&a.name) || a.name == PLANNER || a.name == CONTROLLER {
                return Err(format!(
                    "agents[{i}].name: {:?}: use letters, digits, '-' or '_' (not {PLANNER:?} \
                     or {CONTROLLER:?})",
                    a.name
                ));
            }
            if self.agents[..i].iter().any(|o| o.name == a.name) {
                return Err(format!("agents[{i}].name: declared twice"));
            }
        }
        if !(self.forbidden_margin.is_finite() && self.forbidden_margin >= 0.0) {
            return Err("forbidden_margin must be zero or positive".into());
        }
        self.shield.validate()?;
        self.environment
            .validate()
            .map_err(|e| format!("environment.{e}"))?;
        self.controller
            .agent
            .validate()
            .map_err(|e| format!("controller.agent: {e}"))?;
        super::check_not_trained_on_tests(&self.controller_experiment())
    }
}

/// The planner's row name.
pub const PLANNER: &str = "planner";
/// The controllers' folder.
pub const CONTROLLER: &str = "controller";

/// The embedded default config.
pub const DEFAULT_CONFIG: &str = include_str!("../../../../../configs/missions/experiment.toml");

/// Parses an experiment config, naming the file, line and column on error.
pub fn parse_config(text: &str, file: &str) -> Result<MissionsConfig, CliError> {
    toml::from_str(text).map_err(|e| {
        let at = e
            .span()
            .map(|s| {
                let (l, c) = crate::toml_error::line_col(text, s.start);
                format!(":{l}:{c}")
            })
            .unwrap_or_default();
        CliError::input(anyhow::anyhow!("{file}{at}: {}", e.message()))
    })
}

/// One agent's rates on one map.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MapRates {
    /// The map's label.
    pub map: String,
    /// Episodes run.
    pub episodes: usize,
    /// Fraction accepted.
    pub success: f64,
    /// Fraction ended by a violated mission.
    pub violation: f64,
    /// Fraction ended by a collision.
    pub collision: f64,
    /// Fraction cut by the step limit (or, for the planner, left without a plan).
    pub timeout: f64,
    /// Mean steps of the successful episodes (0 without any).
    pub success_steps: f64,
    /// Planner only: episodes where the task planner found no plan.
    pub plan_failures: usize,
    /// Planner only: DFA moves the plan did not foresee (each re-planned).
    pub unexpected: usize,
    /// Planner only: steps whose command the shield replaced, and steps driven.
    #[serde(default)]
    pub shielded: (usize, usize),
    /// Planner only: steps the path tracker drove (`planner.tracker_after`).
    #[serde(default)]
    pub tracked: usize,
    /// Planner only: the first plans' route lengths, metres (one per episode with a plan).
    #[serde(default)]
    pub routes: Vec<f64>,
}

impl MapRates {
    /// The rate of `metric` (`success`, `violation`, `collision`, `timeout`).
    pub fn rate(&self, metric: &str) -> f64 {
        match metric {
            "success" => self.success,
            "violation" => self.violation,
            "collision" => self.collision,
            "timeout" => self.timeout,
            "success_steps" => self.success_steps,
            _ => f64::NAN,
        }
    }
}

/// What one (mission, agent, seed) measured (`result.json` in its folder).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Mission name.
    pub mission: String,
    /// Agent name (`planner` for planner + learned control).
    pub agent: String,
    /// Seed.
    pub seed: u64,
    /// Training steps (the controller's for the planner).
    pub steps: u64,
    /// Training wall time, seconds.
    pub train_seconds: f64,
    /// The training curve: `(steps at the episode's end, success)` per episode (empty for
    /// the planner).
    pub curve: Vec<(u64, bool)>,
    /// Per evaluation map, in `maps` order.
    pub maps: Vec<MapRates>,
    /// The run config (or, for the planner, the experiment settings) it was made from.
    pub config: String,
    /// With `[validation]`: the validation the evaluated agent was selected on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selected: Option<validation::Row>,
    /// With `[validation]`: every validation of the training, in step order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub validations: Vec<validation::Row>,
}

impl RunResult {
    /// The first training episode (1-based) at which the success rate over the last 50
    /// training episodes reached `level`, and the steps trained by then.
    pub fn first_reaching(&self, level: f64) -> Option<(usize, u64)> {
        let w = 50;
        let mut hits = 0usize;
        for (i, (steps, s)) in self.curve.iter().enumerate() {
            hits += usize::from(*s);
            if i >= w {
                hits -= usize::from(self.curve[i - w].1);
            }
            if i + 1 >= w && hits as f64 >= level * w as f64 {
                return Some((i + 1, *steps));
            }
        }
        None
    }

    /// The first validation whose greedy success reached `level`: the training episodes
    /// finished by then, and its training steps.
    pub fn first_validation_reaching(&self, level: f64) -> Option<(usize, u64)> {
        let row = self.validations.iter().find(|v| v.success >= level)?;
        let episodes = self.curve.iter().take_while(|c| c.0 <= row.steps).count();
        Some((episodes, row.steps))
    }
}

/// An evaluation map: its label, its entry in `maps`, and the map.
struct EvalMap {
    label: String,
    entry: String,
    map: Arc<Map>,
}

fn load_maps(cfg: &MissionsConfig) -> Result<Vec<EvalMap>, CliError> {
    let labels = super::eval::map_labels(&cfg.maps);
    let train = Map::resolve(&cfg.environment.map)
        .map_err(|e| CliError::input(anyhow::anyhow!("environment.map: {e}")))?;
    let names: Vec<&str> = train.regions.iter().map(|r| r.name.as_str()).collect();
    let mut out = Vec::new();
    for (entry, label) in cfg.maps.iter().zip(labels) {
        let map = Map::resolve(entry).map_err(|e| CliError::input(anyhow::anyhow!("maps: {e}")))?;
        let here: Vec<&str> = map.regions.iter().map(|r| r.name.as_str()).collect();
        if here != names {
            return Err(CliError::input(anyhow::anyhow!(
                "maps: `{entry}` has the regions [{}], the training map `{}` [{}]: an agent \
                 observes the regions in map order, so every map needs the same names in the \
                 same order",
                here.join(", "),
                cfg.environment.map,
                names.join(", ")
            )));
        }
        out.push(EvalMap {
            label,
            entry: entry.clone(),
            map: Arc::new(map),
        });
    }
    Ok(out)
}

/// The run config of a learning agent on a mission.
pub fn run_config(cfg: &MissionsConfig, mission: usize, agent: &AgentSpec, seed: u64) -> Config {
    let env = cfg.environment.clone();
    let max_steps = env.max_steps;
    Config {
        environment: Environment::Diffdrive(env),
        goals: vec![cfg.missions[mission].clone()],
        agent: agent.agent.clone(),
        training: TrainingSection {
            name: format!("{}-{}", cfg.mission_name(mission), agent.name),
            seed,
            // Training runs by steps: the episode budget is only a bound.
            episodes: 10_000_000,
            max_steps,
            eval_every: 0,
            checkpoint_every: 0,
            plot_formats: Vec::new(),
            ..TrainingSection::default()
        },
        // What `navrl eval RUN` runs: every stored start (the experiment's own evaluation
        // takes its `episodes`; this leaves the run config, hence the training, unchanged
        // when only the evaluation changes).
        evaluation: EvaluationSection {
            episodes: navrl_env::diffdrive::task::EVAL_PAIRS,
            seed: Some(seed),
            record: 1,
            noise: false,
        },
    }
}

/// A config as a [`Source`] read from `file` (for errors that point into it).
fn source(config: &Config, file: &Path) -> Result<Source, CliError> {
    setup::parse_source(config.to_toml(), file.to_path_buf(), |_| {})
}

/// The same source on an evaluation map, with the evaluation step limit (for the wrapper's
/// time limit as for the planner's loop).
fn on_map(src: &Source, entry: &str, max_steps: usize) -> Source {
    let mut s = src.clone();
    crate::evaluate::apply_overrides(&mut s, Some(entry), None);
    s.config.training.max_steps = max_steps;
    if let Environment::Diffdrive(d) = &mut s.config.environment {
        d.max_steps = max_steps;
    }
    s
}

fn rates_of(label: &str, r: &crate::metrics::EvalReport) -> MapRates {
    MapRates {
        map: label.to_string(),
        episodes: r.episodes,
        success: r.success_rate,
        violation: r.violation_rate.unwrap_or(0.0),
        collision: r.collision_rate.unwrap_or(0.0),
        timeout: r.timeout_rate,
        success_steps: r.mean_success_length.unwrap_or(0.0),
        plan_failures: 0,
        unexpected: 0,
        shielded: (0, 0),
        tracked: 0,
        routes: Vec::new(),
    }
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), CliError> {
    let p = dir.join(name);
    crate::metrics::write_atomic(&p, bytes).with_context(|| format!("writing {}", p.display()))?;
    Ok(())
}

fn cached(dir: &Path, config: &str) -> Option<(RunResult, Vec<EpisodeReplay>)> {
    let text = std::fs::read_to_string(dir.join("result.json")).ok()?;
    let mut r: RunResult = serde_json::from_str(&text).ok()?;
    if r.config != config {
        return None;
    }
    // Results written before `validations` was part of them: the run folder has the rows.
    if r.selected.is_some() && r.validations.is_empty() {
        r.validations = validation::recorded(dir);
    }
    let replays = std::fs::read_to_string(dir.join("episodes.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    Some((r, replays))
}

/// `cfg` with every map, map folder and controller folder it names by a path that exists
/// here made absolute (built-in names and generators stay as they are), so that a Ray
/// trial on another node, or in another working folder, reads the same files, and both
/// backends key their cached results alike.
pub fn with_absolute_paths(cfg: &MissionsConfig) -> MissionsConfig {
    let abs = |p: &str| super::absolute_map(p);
    let mut c = cfg.clone();
    c.environment.map = abs(&c.environment.map);
    for m in c.maps.iter_mut().chain(&mut c.controller.validation.maps) {
        *m = abs(m);
    }
    for p in [&mut c.controller.map, &mut c.controller.from]
        .into_iter()
        .flatten()
    {
        *p = abs(p);
    }
    c
}

/// A learning agent's folder: `OUT/MISSION/AGENT/seedS`.
fn agent_dir(cfg: &MissionsConfig, out: &Path, mission: usize, agent: usize, seed: u64) -> PathBuf {
    out.join(cfg.mission_name(mission))
        .join(&cfg.agents[agent].name)
        .join(format!("seed{seed}"))
}

/// Whether the learning agent's folder already holds its result for these settings.
fn agent_done(cfg: &MissionsConfig, mission: usize, agent: usize, seed: u64, dir: &Path) -> bool {
    let text = run_config(cfg, mission, &cfg.agents[agent], seed).to_toml();
    cached(dir, &evaluation_key(cfg, &text)).is_some()
}

/// Trains and evaluates learning agent `agent` on mission `mission` (a Ray trial of
/// `--backend ray`; `cfg` as [`with_absolute_paths`] left it). Returns its success rate on
/// the first map.
pub fn run_trial(
    cfg: &MissionsConfig,
    mission: usize,
    agent: usize,
    seed: u64,
    dir: &Path,
) -> Result<f64, CliError> {
    cfg.validate()
        .map_err(|e| CliError::input(anyhow::anyhow!("the trial's experiment settings: {e}")))?;
    if mission >= cfg.missions.len() || agent >= cfg.agents.len() {
        return Err(CliError::input(anyhow::anyhow!(
            "the trial names mission {mission} and agent {agent}; the settings have {} and {}",
            cfg.missions.len(),
            cfg.agents.len()
        )));
    }
    let maps = load_maps(cfg)?;
    let (r, _) = run_agent(cfg, &maps, mission, &cfg.agents[agent], seed, dir)?;
    Ok(r.maps.first().map_or(0.0, |m| m.success))
}

/// `--backend ray`: the jobs whose folders do not hold their result yet run as Ray Tune
/// trials; the local pass that follows finds them as on any rerun.
fn train_on_ray(
    cfg: &MissionsConfig,
    jobs: &[Job],
    args: &MissionsArgs,
    out: &Path,
) -> Result<(), CliError> {
    let mut todo = Vec::new();
    for job in jobs {
        match *job {
            Job::Agent(m, a, seed) => {
                let dir = agent_dir(cfg, out, m, a, seed);
                if !agent_done(cfg, m, a, seed, &dir) {
                    todo.push(super::ray::mission_job(cfg, m, a, seed, &dir)?);
                }
            }
            Job::Controller(seed) => {
                let ecfg = cfg.controller_experiment();
                let dir = out.join(CONTROLLER).join(format!("seed{seed}"));
                if super::load_trained(&ecfg, Reward::DbV, seed, &dir).is_none() {
                    let mut job = super::ray::mapless_job(&ecfg, Reward::DbV, seed, &dir)?;
                    job.name = format!("{CONTROLLER}-seed{seed}");
                    todo.push(job);
                }
            }
        }
    }
    if todo.is_empty() {
        return Ok(());
    }
    eprintln!("training {} agents as Ray Tune trials", todo.len());
    let source = args
        .config
        .clone()
        .unwrap_or_else(|| PathBuf::from("configs/missions/experiment.toml"));
    super::ray::run(
        &todo,
        args.address.as_deref(),
        Some(args.jobs.max(1)),
        &source,
        out,
    )?;
    Ok(())
}

/// Trains a learning agent on a mission and evaluates it on every map; its folder is a run
/// folder. Returns the result and one recorded episode per map.
fn run_agent(
    cfg: &MissionsConfig,
    maps: &[EvalMap],
    mission: usize,
    agent: &AgentSpec,
    seed: u64,
    dir: &Path,
) -> Result<(RunResult, Vec<EpisodeReplay>), CliError> {
    let config = run_config(cfg, mission, agent, seed);
    let text = config.to_toml();
    let key = evaluation_key(cfg, &text);
    if let Some(hit) = cached(dir, &key) {
        eprintln!("reusing {}", dir.display());
        return Ok(hit);
    }
    // The same training, checkpointed (finished, or interrupted): continue it, and evaluate.
    let resume = std::fs::read_to_string(dir.join("config.toml")).is_ok_and(|t| t == text)
        && crate::checkpoint::find(dir).is_some()
        && validation::resumable(dir, &cfg.validation, cfg.eval_steps());
    if !resume && dir.exists() {
        std::fs::remove_dir_all(dir).with_context(|| format!("clearing {}", dir.display()))?;
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let src = source(&config, &dir.join("config.toml"))?;
    let env = setup::build_env(&src, Purpose::Train)?;
    let eval_env = setup::build_env(&src, Purpose::Eval)?;
    let learner = setup::build_agent(&src, &env.observation_space(), &env.action_space())?;
    write(dir, "config.toml", text.as_bytes())?;
    write(
        dir,
        "automata.json",
        setup::automata_json(&src, env.as_ref())?.as_bytes(),
    )?;
    let mut settings = crate::train::settings(&src.config, None);
    settings.progress = false;
    let mut r = Runner::new(env, eval_env, learner, dir.to_path_buf(), settings);
    if resume {
        r.resume().map_err(CliError::input)?;
        eprintln!(
            "continuing {} from its checkpoint at {} steps",
            dir.display(),
            r.state.global_step
        );
    } else {
        eprintln!(
            "training {} on {} seed {seed}",
            agent.name,
            cfg.mission_name(mission)
        );
    }
    let train_map = &cfg.environment.map;
    let mut selector = validation::Selector::new(
        &cfg.validation,
        setup::build_env(&on_map(&src, train_map, cfg.eval_steps()), Purpose::Eval)?,
        cfg.eval_steps(),
        seed,
        dir,
        resume,
    )?;
    if resume && let Some(v) = &mut selector {
        v.unselect(r.agent.as_mut())?;
    }
    let never = AtomicBool::new(false);
    // Train by steps: chunks of episodes continue the same in-memory run, shrinking toward
    // the budget (or the next validation) so that it is overshot by at most one episode.
    // Each chunk ends with a checkpoint, and a validation follows the checkpoint it is due
    // at, so a resumed run validates exactly as the uninterrupted one.
    let limit = src.config.training.max_steps.max(1) as u64;
    while r.state.global_step < cfg.steps {
        if let Some(v) = &mut selector
            && let Some(row) = v.maybe_validate(r.agent.as_mut(), r.state.global_step)?
        {
            eprintln!(
                "  {} on {} seed {seed}: validation at {} steps: success {:.0}%, violation \
                 {:.0}%, collision {:.0}%",
                agent.name,
                cfg.mission_name(mission),
                row.steps,
                100.0 * row.success,
                100.0 * row.violation,
                100.0 * row.collision
            );
        }
        let goal = selector
            .as_ref()
            .map_or(cfg.steps, |v| v.next_at().min(cfg.steps));
        let left = goal.saturating_sub(r.state.global_step).div_ceil(limit);
        r.settings.stop_after = Some(left.clamp(1, 25));
        if r.train(&never).map_err(CliError::from)? == runner::TrainOutcome::Finished {
            break;
        }
    }
    let (selected, validations) = match &mut selector {
        Some(v) => {
            let row = v.select(r.agent.as_mut(), r.state.global_step)?;
            // The run folder's checkpoint holds the selected networks (with the whole
            // replay memory), so `navrl eval` and `navrl export` take the evaluated agent.
            r.save(true).map_err(CliError::from)?;
            eprintln!(
                "  {} on {} seed {seed}: selected the agent of {} steps (validation success \
                 {:.0}%)",
                agent.name,
                cfg.mission_name(mission),
                row.steps,
                100.0 * row.success
            );
            (Some(row), v.rows())
        }
        None => (None, Vec::new()),
    };
    let mut out = Vec::new();
    let mut replays = Vec::new();
    for m in maps {
        let s = on_map(&src, &m.entry, cfg.eval_steps());
        let mut env = setup::build_env(&s, Purpose::Eval)?;
        let n = cfg.episodes.min(env.stored_episodes().max(1));
        let (report, reps) =
            runner::evaluate(env.as_mut(), r.agent.as_mut(), n, seed, cfg.eval_steps(), 1)
                .map_err(CliError::from)?;
        out.push(rates_of(&m.label, &report));
        replays.extend(reps);
    }
    let result = RunResult {
        mission: cfg.mission_name(mission).to_string(),
        agent: agent.name.clone(),
        seed,
        steps: r.state.global_step,
        train_seconds: r.state.wall_time_s,
        curve: r
            .rows
            .iter()
            .map(|row| (row.global_step, row.success == Some(true)))
            .collect(),
        maps: out,
        config: key,
        selected,
        validations,
    };
    finish(dir, &result, &replays)?;
    Ok((result, replays))
}

/// What a cached result must have been made from: the run config, the training budget (not
/// in the run config, which trains by episodes) and the evaluation settings (maps, episodes,
/// step limit, model selection).
fn evaluation_key(cfg: &MissionsConfig, run_config: &str) -> String {
    format!(
        "{run_config}\n# trained {} steps\n# evaluated on {:?}, {} episodes of at most {} \
         steps\n{}",
        cfg.steps,
        cfg.maps,
        cfg.episodes,
        cfg.eval_steps(),
        cfg.validation.key(cfg.eval_steps())
    )
}

fn finish(dir: &Path, result: &RunResult, replays: &[EpisodeReplay]) -> Result<(), CliError> {
    write(
        dir,
        "episodes.json",
        serde_json::to_string(replays)
            .map_err(anyhow::Error::from)?
            .as_bytes(),
    )?;
    write(
        dir,
        "result.json",
        serde_json::to_string_pretty(result)
            .map_err(anyhow::Error::from)?
            .as_bytes(),
    )
}

/// Evaluates planner + learned control (controller `t`) on a mission on every map.
fn run_planner(
    cfg: &MissionsConfig,
    maps: &[EvalMap],
    mission: usize,
    t: &Trained,
    dir: &Path,
) -> Result<(RunResult, Vec<EpisodeReplay>), CliError> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    // The mission environment as the learning agents see it (the agent section only sets
    // the discount of the progress shaping, which the planner ignores).
    let spec = AgentSpec {
        name: PLANNER.into(),
        label: None,
        agent: AgentSection::default(),
    };
    let config = run_config(cfg, mission, &spec, t.seed);
    let src = source(&config, &dir.join("config.toml"))?;
    let mut out = Vec::new();
    let mut replays = Vec::new();
    let task = TaskPlannerConfig {
        forbidden_margin: cfg.forbidden_margin,
    };
    for m in maps {
        let s = on_map(&src, &m.entry, cfg.eval_steps());
        let Environment::Diffdrive(dc) = &s.config.environment else {
            unreachable!("missions run on diffdrive");
        };
        let mut dd = DiffDrive::from_map(m.map.clone(), dc.clone())
            .map_err(|e| CliError::input(anyhow::anyhow!("map {}: {e}", m.entry)))?;
        dd.set_noise(false);
        let planner = super::eval::world_planner(&dd, dc, &cfg.planner);
        let mut env = setup::mission_env(&s, dd, Some(false))?;
        if out.is_empty() {
            // The DFA drawn beside the replays (`navrl report DIR`).
            write(
                dir,
                "automata.json",
                setup::automata_json(&s, &env)?.as_bytes(),
            )?;
        }
        let automaton = env.inner().goals()[0].automaton.clone();
        let driver = Driver {
            regions: &m.map.regions,
            planner: &planner,
            automaton: &automaton,
            config: &cfg.planner,
            task,
            shield: cfg.shield.shield(),
        };
        let n = cfg.episodes.min(env.stored_episodes().max(1));
        let mut agent = t.agent.clone();
        let mut outcomes = Vec::with_capacity(n);
        let (mut plan_failures, mut unexpected, mut steps) = (0, 0, 0usize);
        let (mut shielded, mut tracked) = ((0, 0), 0);
        let mut routes = Vec::with_capacity(n);
        for i in 0..n {
            let seed = episode_seed(t.seed, EVAL, i as u64);
            let trace = driver.run(&mut env, &mut agent, i, seed, cfg.eval_steps(), i == 0);
            plan_failures += usize::from(trace.plan_failed);
            unexpected += trace.unexpected;
            shielded.0 += trace.shielded;
            shielded.1 += trace.steps;
            tracked += trace.tracked;
            if trace.plans > 0 {
                routes.push(trace.first_length);
            }
            if trace.outcome == MissionOutcome::Success {
                steps += trace.steps;
            }
            outcomes.push(trace.outcome);
            replays.extend(trace.replay);
        }
        let frac = |o: MissionOutcome| {
            outcomes.iter().filter(|x| **x == o).count() as f64 / n.max(1) as f64
        };
        let successes = outcomes
            .iter()
            .filter(|x| **x == MissionOutcome::Success)
            .count();
        out.push(MapRates {
            map: m.label.clone(),
            episodes: n,
            success: frac(MissionOutcome::Success),
            violation: frac(MissionOutcome::Violation),
            collision: frac(MissionOutcome::Collision),
            timeout: frac(MissionOutcome::Timeout),
            success_steps: if successes > 0 {
                steps as f64 / successes as f64
            } else {
                0.0
            },
            plan_failures,
            unexpected,
            shielded,
            tracked,
            routes,
        });
    }
    write(dir, "config.toml", config.to_toml().as_bytes())?;
    let result = RunResult {
        mission: cfg.mission_name(mission).to_string(),
        agent: PLANNER.into(),
        seed: t.seed,
        steps: t.agent.steps(),
        train_seconds: t.seconds,
        curve: Vec::new(),
        maps: out,
        config: config.to_toml(),
        selected: None,
        validations: Vec::new(),
    };
    finish(dir, &result, &replays)?;
    Ok((result, replays))
}

/// One job of the experiment.
#[derive(Debug, Clone)]
enum Job {
    /// Train and evaluate a learning agent: (mission, agent, seed).
    Agent(usize, usize, u64),
    /// Train (or reuse) the controller of a seed.
    Controller(u64),
}

/// A finished job's product.
enum Done {
    Run(Box<RunResult>, Vec<EpisodeReplay>),
    Controller(Box<Trained>),
}

fn run_job(
    cfg: &MissionsConfig,
    maps: &[EvalMap],
    job: &Job,
    out: &Path,
) -> Result<Done, CliError> {
    match *job {
        Job::Agent(m, a, seed) => {
            let dir = agent_dir(cfg, out, m, a, seed);
            let (r, reps) = run_agent(cfg, maps, m, &cfg.agents[a], seed, &dir)?;
            Ok(Done::Run(Box::new(r), reps))
        }
        Job::Controller(seed) => {
            let ecfg = cfg.controller_experiment();
            let dir = out.join(CONTROLLER).join(format!("seed{seed}"));
            if let Some(t) = super::load_trained(&ecfg, Reward::DbV, seed, &dir) {
                eprintln!("reusing the controller of seed {seed} in {}", dir.display());
                return Ok(Done::Controller(Box::new(t)));
            }
            eprintln!("training the controller (DB-V) seed {seed}");
            let t = super::train(&ecfg, Reward::DbV, seed, &dir).map_err(CliError::from)?;
            Ok(Done::Controller(Box::new(t)))
        }
    }
}

fn run_jobs(
    cfg: &MissionsConfig,
    maps: &[EvalMap],
    jobs: &[Job],
    threads: usize,
    out: &Path,
) -> Result<Vec<Done>, CliError> {
    crate::parallel::map(jobs, threads, |j| run_job(cfg, maps, j, out))
        .into_iter()
        .collect()
}

/// Runs `navrl experiment missions`.
pub fn run(args: &MissionsArgs) -> Result<(), CliError> {
    let (text, file) = match &args.config {
        Some(p) => (
            std::fs::read_to_string(p)
                .with_context(|| format!("reading {}", p.display()))
                .map_err(CliError::input)?,
            p.display().to_string(),
        ),
        None => (
            DEFAULT_CONFIG.to_string(),
            "configs/missions/experiment.toml".into(),
        ),
    };
    let mut cfg = parse_config(&text, &file)?;
    if let Some(s) = args.seeds {
        cfg.seeds = s;
    }
    if let Some(s) = args.steps {
        cfg.steps = s;
        cfg.controller.steps = Some(s);
    }
    if let Some(e) = args.episodes {
        cfg.episodes = e;
    }
    cfg.validate()
        .map_err(|e| CliError::input(anyhow::anyhow!("{file}: {e}")))?;
    if args.backend == Backend::Local && args.address.is_some() {
        return Err(CliError::input(anyhow::anyhow!(
            "--address needs --backend ray (the Ray cluster the trainings run on)"
        )));
    }
    let cfg = with_absolute_paths(&cfg);
    let maps = load_maps(&cfg)?;
    let out = &args.out_or("runs/missions");
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let resolved = toml::to_string_pretty(&cfg).map_err(anyhow::Error::from)?;
    write(out, "config.toml", resolved.as_bytes())?;
    // Every mission's config must build before hours of training start.
    for (m, _) in cfg.missions.iter().enumerate() {
        for a in &cfg.agents {
            let c = run_config(&cfg, m, a, cfg.first_seed);
            let src = setup::parse_source(c.to_toml(), PathBuf::from(&file), |_| {})?;
            let env = setup::build_env(&src, Purpose::Train)?;
            setup::build_agent(&src, &env.observation_space(), &env.action_space())?;
        }
    }
    let seeds: Vec<u64> = (0..cfg.seeds).map(|s| cfg.first_seed + s).collect();
    // Controllers trained elsewhere are loaded (once) before any training starts.
    let mut controllers = Vec::new();
    let from = cfg.controller.from.as_ref().filter(|_| cfg.task_planner);
    if let Some(from) = from {
        for &s in &seeds {
            let t = load_controller_from(&cfg, from, s)
                .map_err(|e| CliError::input(anyhow::anyhow!("{file}: {e}")))?;
            eprintln!(
                "the controller of seed {s}: {from}/seed{s} ({} steps)",
                t.agent.steps()
            );
            controllers.push(t);
        }
    }
    eprintln!(
        "missions experiment: {} missions x ({} agents{}) x {} seeds, {}; {} episodes on each of {} maps -> {}",
        cfg.missions.len(),
        cfg.agents.len(),
        if cfg.task_planner { " + planner" } else { "" },
        cfg.seeds,
        match from {
            Some(from) => format!("{} steps per agent, the controllers from {from}", cfg.steps),
            None => format!("{} steps each", cfg.steps),
        },
        cfg.episodes,
        maps.len(),
        out.display()
    );
    let mut jobs: Vec<Job> = if !cfg.task_planner || from.is_some() {
        Vec::new()
    } else {
        seeds.iter().map(|&s| Job::Controller(s)).collect()
    };
    for m in 0..cfg.missions.len() {
        for a in 0..cfg.agents.len() {
            jobs.extend(seeds.iter().map(|&s| Job::Agent(m, a, s)));
        }
    }
    if args.backend == Backend::Ray {
        train_on_ray(&cfg, &jobs, args, out)?;
    }
    let done = run_jobs(&cfg, &maps, &jobs, args.jobs.max(1), out)?;
    let mut results = Vec::new();
    let mut replays: Vec<(String, String, Vec<EpisodeReplay>)> = Vec::new();
    for d in done {
        match d {
            Done::Run(r, reps) => {
                if r.seed == cfg.first_seed {
                    replays.push((r.mission.clone(), r.agent.clone(), reps));
                }
                results.push(*r);
            }
            Done::Controller(t) => controllers.push(*t),
        }
    }
    // Planner + learned control: every (mission, controller) pair on the job threads.
    let pairs: Vec<(usize, &Trained)> = (0..cfg.missions.len())
        .flat_map(|m| controllers.iter().map(move |t| (m, t)))
        .collect();
    let runs = crate::parallel::map(&pairs, args.jobs.max(1), |&(m, t)| {
        eprintln!(
            "planner + learned control on {} seed {}",
            cfg.mission_name(m),
            t.seed
        );
        let dir = out
            .join(cfg.mission_name(m))
            .join(PLANNER)
            .join(format!("seed{}", t.seed));
        run_planner(&cfg, &maps, m, t, &dir)
    });
    for run in runs {
        let (r, reps) = run?;
        if r.seed == cfg.first_seed {
            replays.push((r.mission.clone(), r.agent.clone(), reps));
        }
        results.push(r);
    }
    let worlds: Vec<(String, Arc<Map>)> = maps
        .iter()
        .map(|m| (m.label.clone(), m.map.clone()))
        .collect();
    report::write_all(out, &cfg, &worlds, &results, &replays)?;
    eprintln!("wrote {}", out.join("results.md").display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_config_parses_and_validates() {
        let cfg = parse_config(DEFAULT_CONFIG, "experiment.toml").unwrap();
        cfg.validate().unwrap();
        assert_eq!(cfg.missions.len(), 3);
        assert_eq!(cfg.maps.len(), 3);
        assert!(cfg.agents.len() >= 2);
        let maps = load_maps(&cfg).unwrap();
        assert_eq!(maps[0].label, "train");
    }

    #[test]
    fn a_malformed_mission_formula_is_named_by_its_mission_and_column() {
        let text = DEFAULT_CONFIG.replacen(
            "formula = \"F (kitchen & F charger) & G !hazard\"",
            "formula = \"F (kitchen & F charger)) & G !hazard\"",
            1,
        );
        assert_ne!(text, DEFAULT_CONFIG);
        let e = parse_config(&text, "x.toml")
            .unwrap()
            .validate()
            .unwrap_err();
        assert!(
            e.starts_with("missions[1].formula (logic = \"ltlf\"): malformed formula at column 24"),
            "{e}"
        );
    }

    #[test]
    fn the_planner_config_parses_and_a_missing_controller_folder_is_named() {
        let text = include_str!("../../../../../configs/missions/planner.toml");
        let cfg = parse_config(text, "planner.toml").unwrap();
        cfg.validate().unwrap();
        assert!(cfg.agents.is_empty());
        assert_eq!(cfg.controller.from.as_deref(), Some("runs/mapless/db_v"));
        let dir = std::env::temp_dir().join(format!("navrl-no-controller-{}", std::process::id()));
        let e = load_controller_from(&cfg, &dir.to_string_lossy(), 1)
            .err()
            .unwrap();
        assert!(
            e.starts_with("controller.from: reading") && e.contains("seed1"),
            "{e}"
        );
        // A folder whose experiment.toml trained another laser is refused by name.
        let seed = dir.join("seed0");
        std::fs::create_dir_all(&seed).unwrap();
        let mut other = cfg.controller_experiment();
        other.environment.laser.beams = 48;
        std::fs::write(
            seed.join(crate::experiment::EXPERIMENT_FILE),
            toml::to_string(&other).unwrap(),
        )
        .unwrap();
        let e = load_controller_from(&cfg, &dir.to_string_lossy(), 0)
            .err()
            .unwrap();
        assert!(e.contains("environment.laser"), "{e}");
        // The same environment without a checkpoint: no finished agent.
        std::fs::write(
            seed.join(crate::experiment::EXPERIMENT_FILE),
            toml::to_string(&cfg.controller_experiment()).unwrap(),
        )
        .unwrap();
        let e = load_controller_from(&cfg, &dir.to_string_lossy(), 0)
            .err()
            .unwrap();
        assert!(e.contains("no finished DB-V agent"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_five_places_config_and_its_map_load() {
        let text = include_str!("../../../../../configs/missions/five-places.toml");
        let mut cfg = parse_config(text, "five-places.toml").unwrap();
        cfg.validate().unwrap();
        assert!(!cfg.task_planner);
        assert_eq!(cfg.agents.len(), 2);
        assert_eq!(cfg.validation.every, 20_000);
        // The paths are the repository root's; tests run in the crate's folder.
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let at_root = |p: &str| root.join(p).to_string_lossy().into_owned();
        cfg.environment.map = at_root(&cfg.environment.map);
        cfg.maps = cfg.maps.iter().map(|m| at_root(m)).collect();
        let maps = load_maps(&cfg).unwrap();
        let names: Vec<&str> = maps[0]
            .map
            .regions
            .iter()
            .map(|r| r.name.as_str())
            .collect();
        assert_eq!(
            names,
            ["kitchen", "office", "charger", "hazard", "store", "desk"]
        );
        assert_eq!(maps[0].label, "train-five");
        // Walls and obstacles are the built-in training room's.
        let train = Map::resolve("train").unwrap();
        assert_eq!(
            maps[0].map.world.occupancy_grid(0.05, 0.0),
            train.world.occupancy_grid(0.05, 0.0)
        );
        let goal = &cfg.missions[0];
        let dfa = navrl_logic::compile(&goal.formula, navrl_logic::Logic::Ltlf).unwrap();
        assert_eq!(dfa.num_states(), 6);
    }

    /// A small mission study: one agent with small networks, short episodes, validation on.
    fn small_selected(steps: u64) -> MissionsConfig {
        let mut cfg = parse_config(DEFAULT_CONFIG, "experiment.toml").unwrap();
        cfg.missions.truncate(1);
        cfg.agents.truncate(1);
        cfg.maps.truncate(1);
        cfg.task_planner = false;
        cfg.steps = steps;
        cfg.episodes = 2;
        cfg.eval_max_steps = Some(60);
        cfg.environment.max_steps = 60;
        cfg.validation = validation::MissionValidation {
            every: 150,
            episodes: 2,
        };
        let d = &mut cfg.agents[0].agent.ddpg;
        d.actor_hidden = vec![16];
        d.critic_hidden = vec![16];
        d.learning_starts = 50;
        d.batch_size = 8;
        cfg.validate().unwrap();
        cfg
    }

    #[test]
    fn a_selected_run_given_more_steps_continues_as_one_longer_run() {
        let tmp = std::env::temp_dir().join(format!("navrl-msel-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        let (whole, parts) = (tmp.join("whole"), tmp.join("parts"));
        let long = small_selected(700);
        let maps = load_maps(&long).unwrap();
        let (a, _) = run_agent(&long, &maps, 0, &long.agents[0], 3, &whole).unwrap();
        let short = small_selected(400);
        let (first, _) = run_agent(&short, &maps, 0, &short.agents[0], 3, &parts).unwrap();
        let (b, _) = run_agent(&long, &maps, 0, &long.agents[0], 3, &parts).unwrap();
        // The shorter run was selected (and its checkpoint holds the selected networks) ...
        let sel = first.selected.unwrap();
        assert!(sel.steps <= first.steps, "{sel:?}");
        // ... and given more steps it trained on from its final networks, validated at the
        // same steps and selected the same agent as the uninterrupted run.
        assert_eq!(a.curve, b.curve);
        assert_eq!(a.selected, b.selected);
        assert_eq!(a.maps, b.maps);
        let csv = |d: &Path| std::fs::read_to_string(d.join("validation.csv")).unwrap();
        assert_eq!(csv(&whole), csv(&parts));
        // Validation every 150 steps, after the first episode end at or past each multiple.
        let rows: Vec<u64> = csv(&whole)
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        assert!(rows.len() >= 4, "{rows:?}");
        for (k, s) in rows.iter().take(4).enumerate() {
            let due = 150 * (k as u64 + 1);
            assert!((due..due + 60).contains(s), "{rows:?}");
        }
        // The kept agent is the best of the validations (the later one on a tie).
        let best = a.selected.unwrap();
        assert!(
            rows.contains(&best.steps) || best.steps == a.steps,
            "{best:?}"
        );
        // The result carries the validations of validation.csv, and so does a result
        // reused from a folder whose result.json was written before it carried them.
        assert_eq!(a.validations, b.validations);
        let steps: Vec<u64> = a.validations.iter().map(|v| v.steps).collect();
        assert_eq!(steps, rows);
        let mut old: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(whole.join("result.json")).unwrap())
                .unwrap();
        old.as_object_mut().unwrap().remove("validations");
        std::fs::write(whole.join("result.json"), old.to_string()).unwrap();
        let (again, _) = run_agent(&long, &maps, 0, &long.agents[0], 3, &whole).unwrap();
        assert_eq!(again, a);
        std::fs::remove_dir_all(&tmp).ok();
    }

    #[test]
    fn the_first_validation_at_a_level_counts_the_episodes_finished_by_then() {
        let row = |steps, success| validation::Row {
            steps,
            success,
            violation: 0.0,
            collision: 0.0,
            timeout: 1.0 - success,
        };
        let r = RunResult {
            mission: "m".into(),
            agent: "a".into(),
            seed: 0,
            steps: 400,
            train_seconds: 1.0,
            curve: vec![(90, false), (200, true), (310, true), (400, true)],
            maps: Vec::new(),
            config: String::new(),
            selected: Some(row(300, 0.95)),
            validations: vec![row(100, 0.5), row(200, 0.9), row(300, 0.95)],
        };
        assert_eq!(r.first_validation_reaching(0.9), Some((2, 200)));
        assert_eq!(r.first_validation_reaching(0.95), Some((2, 300)));
        assert_eq!(r.first_validation_reaching(0.99), None);
    }

    #[test]
    fn bad_configs_name_the_field() {
        let base = "[[missions]]\nname = \"m\"\nformula = \"F kitchen\"\nlogic = \"ltlf\"\n";
        let cfg = parse_config(base, "x.toml").unwrap();
        cfg.validate().unwrap();
        let e = parse_config(&format!("{base}bogus = 1\n"), "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml:5") && e.contains("bogus"), "{e}");
        let mut c = cfg.clone();
        c.missions[0].name = None;
        assert!(c.validate().unwrap_err().contains("missions[0].name"));
        let mut c = cfg.clone();
        c.missions.push(c.missions[0].clone());
        assert!(c.validate().unwrap_err().contains("twice"));
        let mut c = cfg.clone();
        c.task_planner = false;
        assert!(c.validate().unwrap_err().contains("task_planner = false"));
        let mut c = cfg.clone();
        c.environment.map = "utraps".into();
        assert!(c.validate().unwrap_err().contains("utraps"));
        let mut c = cfg;
        c.maps = vec!["train".into(), "no-such-map".into()];
        let e = load_maps(&c).err().unwrap().to_string();
        assert!(e.contains("no-such-map"), "{e}");
    }
}
