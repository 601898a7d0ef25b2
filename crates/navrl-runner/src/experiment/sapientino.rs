//! `navrl experiment sapientino`: the report's five Sapientino tasks on the continuous
//! unicycle, learnt by PPO and Double DQN, end to end.
//!
//! Three studies, each a grid of runs of the shipped configs
//! (`configs/sapientino/<task>-<agent>.toml`, embedded in the binary):
//!
//! 1. **main**: every task × agent with the report's `mask` network, `--seeds` seeds each;
//! 2. **variants**: the three-colour tasks × agent × network kind (`mask`, `onehot`,
//!    `separate`, `none`);
//! 3. **crm**: the three-colour tasks × Double DQN with and without counterfactual
//!    experience.
//!
//! Every run is an ordinary run folder (`navrl report`, `navrl eval` and `navrl render` read
//! it) made with the same code as `navrl train`: [`crate::setup`] builds the environment and
//! the agent from the config, [`Runner`] trains with periodic greedy evaluations
//! (`evals.csv`), and a final greedy evaluation of `[evaluation] episodes` episodes is written
//! to `eval.json`. A run whose folder already holds a `result.json` made from the same
//! config is not trained again, so an interrupted grid continues where it stopped and the
//! studies share their common runs (the `mask` runs of `main` are the `mask` cells of
//! `variants`).
//!
//! **Early stop.** With `--patience N` (default 5) a run stops once its last `N` periodic
//! evaluations all reached ≥ 90 % (100 training episodes of stable success at the shipped
//! `eval_every` 20), and is then evaluated; `--patience 0` trains every run's full budget.
//!
//! **What is measured.** *Episodes to 90 %*: the first periodic evaluation (every
//! `eval_every` training episodes, `eval_episodes` greedy episodes) with success ≥ 90 %; a run
//! that never gets there counts as not reached and is left out of the mean (the table says
//! how many seeds reached it). *Final success*: the success rate of the final evaluation.
//! The report's start is fixed and the unicycle is deterministic, so every greedy episode of
//! one evaluation is the same episode: an evaluation's success is 0 % or 100 %, and the
//! measurement is exact at the resolution of `eval_every`.
//!
//! **Outputs** (in `--out`, rewritten after every run; `--report-only` writes them from the
//! finished runs without training): `results.csv` (one row per run), `results.md` (mean ±
//! standard deviation over seeds, beside the report's figures), `curves.png` (mean periodic
//! evaluation success against training episodes, one panel per task), and for the
//! `variants`/`crm` studies `variants.png`.
//!
//! **Cost.** Sequential, one thread: the sum of the runs' training and evaluation time
//! (a few seconds to a few minutes per run; see `bench-notes/agents.md`).

use super::report::mean_std;
use crate::config::Algorithm;
use crate::error::CliError;
use crate::metrics::{self, EvalRow};
use crate::plots::moving_average;
use crate::runner::{Runner, TrainOutcome};
use crate::setup;
use crate::sweep::Backend;
use anyhow::Context as _;
use navrl_agents::network::NetworkKind;
use navrl_env::render::{FONT_FAMILY, register_fonts, write_atomically};
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// One of the report's five tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Task {
    /// Config and folder name.
    pub name: &'static str,
    /// Table caption.
    pub title: &'static str,
}

/// The report's five tasks, in its order.
pub const TASKS: [Task; 5] = [
    Task {
        name: "one-colour",
        title: "one colour (map1)",
    },
    Task {
        name: "two-colours",
        title: "two colours (map1)",
    },
    Task {
        name: "two-colours-wall",
        title: "two colours, wall (map2)",
    },
    Task {
        name: "three-colours",
        title: "three colours (map3)",
    },
    Task {
        name: "three-colours-obstacles",
        title: "three colours, obstacles (map4)",
    },
];

/// The tasks of the variant and CRM comparisons.
const THREE_COLOUR_TASKS: [&str; 2] = ["three-colours", "three-colours-obstacles"];

/// The agents.
pub const AGENTS: [&str; 2] = ["ppo", "dqn"];

/// The shipped config of a task and agent: `(file name, text)`.
pub fn shipped_config(task: &str, agent: &str) -> Option<(&'static str, &'static str)> {
    macro_rules! cfgs {
        ($($t:literal),*) => {
            match (task, agent) {
                $(
                    ($t, "ppo") => Some((
                        concat!("configs/sapientino/", $t, "-ppo.toml"),
                        include_str!(concat!("../../../../configs/sapientino/", $t, "-ppo.toml")),
                    )),
                    ($t, "dqn") => Some((
                        concat!("configs/sapientino/", $t, "-dqn.toml"),
                        include_str!(concat!("../../../../configs/sapientino/", $t, "-dqn.toml")),
                    )),
                )*
                _ => None,
            }
        };
    }
    cfgs!(
        "one-colour",
        "two-colours",
        "two-colours-wall",
        "three-colours",
        "three-colours-obstacles"
    )
}

/// The report's figure for a task and agent: `(episodes, what it measured)`.
fn report_figure(task: &str, agent: &str) -> Option<(u64, &'static str)> {
    match (task, agent) {
        ("one-colour", "ppo") => Some((500, "~500 episodes to ~80 % success")),
        ("three-colours", "ppo") => Some((1400, "~1,400 episodes")),
        ("one-colour", "dqn") => Some((300, "~300 episodes")),
        _ => None,
    }
}

/// Arguments of `navrl experiment sapientino`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct SapientinoArgs {
    /// Seeds per cell (seeds `--first-seed` ..).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 3))]
    pub seeds: u64,
    /// First seed.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 1))]
    pub first_seed: u64,
    /// Tasks, comma-separated (default all five): one-colour, two-colours, two-colours-wall,
    /// three-colours, three-colours-obstacles.
    #[cfg_attr(feature = "clap", arg(long, value_delimiter = ','))]
    pub tasks: Vec<String>,
    /// Agents, comma-separated (default both): ppo, dqn.
    #[cfg_attr(feature = "clap", arg(long, value_delimiter = ','))]
    pub agents: Vec<String>,
    /// Studies, comma-separated (default all): main, variants, crm.
    #[cfg_attr(feature = "clap", arg(long, value_delimiter = ','))]
    pub studies: Vec<String>,
    /// Training episodes per run (overrides the configs).
    #[cfg_attr(feature = "clap", arg(long))]
    pub episodes: Option<u64>,
    /// Episodes of the final evaluation (overrides the configs' `[evaluation] episodes`).
    #[cfg_attr(feature = "clap", arg(long))]
    pub eval_episodes: Option<usize>,
    /// Stop a run early once its last this many periodic evaluations all reached ≥ 90 %
    /// success (0: always train the full budget).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 5))]
    pub patience: usize,
    /// Train nothing: write the results of the grid's finished runs (those with a
    /// `result.json` made from the same config) and list the missing ones.
    #[cfg_attr(feature = "clap", arg(long))]
    pub report_only: bool,
    /// Read `<task>-<agent>.toml` from this folder instead of the embedded
    /// `configs/sapientino/` (to try other hyperparameters without rebuilding).
    #[cfg_attr(feature = "clap", arg(long))]
    pub configs: Option<PathBuf>,
    /// Output folder.
    #[cfg_attr(feature = "clap", arg(long, default_value = "runs/sapientino"))]
    pub out: PathBuf,
    /// Where the trainings run: `local` (one after another here) or `ray` (the cells not
    /// yet finished run as Ray Tune trials first, through the Python package; then the
    /// tables are made here as usual).
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value_t = Backend::Local))]
    #[serde(skip)]
    pub backend: Backend,
    /// The Ray cluster (`auto` or `HOST:PORT`; default a new local Ray instance). Ray backend
    /// only.
    #[cfg_attr(feature = "clap", arg(long))]
    #[serde(skip)]
    pub address: Option<String>,
    /// Ray backend: trials at once (default as many as the cluster's CPUs allow).
    #[cfg_attr(feature = "clap", arg(long))]
    #[serde(skip)]
    pub jobs: Option<usize>,
}

/// One run of the grid.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Cell {
    /// Task name.
    pub task: String,
    /// `ppo` or `dqn`.
    pub agent: String,
    /// Network kind.
    pub network: NetworkKind,
    /// Counterfactual experience (DQN only).
    pub crm: bool,
    /// Seed.
    pub seed: u64,
}

fn network_name(k: NetworkKind) -> &'static str {
    match k {
        NetworkKind::Mask => "mask",
        NetworkKind::Onehot => "onehot",
        NetworkKind::Separate => "separate",
        NetworkKind::None => "none",
    }
}

const NETWORKS: [NetworkKind; 4] = [
    NetworkKind::Mask,
    NetworkKind::Onehot,
    NetworkKind::Separate,
    NetworkKind::None,
];

impl Cell {
    /// The run folder under the output folder.
    pub fn dir(&self, out: &Path) -> PathBuf {
        let mut variant = format!("{}-{}", self.agent, network_name(self.network));
        if self.agent == "dqn" {
            variant.push_str(if self.crm { "-crm" } else { "-nocrm" });
        }
        out.join("runs")
            .join(&self.task)
            .join(variant)
            .join(format!("s{}", self.seed))
    }
}

/// What one finished run measured (`result.json` in its folder).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Task name.
    pub task: String,
    /// Agent.
    pub agent: String,
    /// Network kind.
    pub network: String,
    /// CRM on.
    pub crm: bool,
    /// A run of the main study (the `mask` network, CRM as the task's config says).
    pub main: bool,
    /// Seed.
    pub seed: u64,
    /// Training episodes.
    pub episodes: u64,
    /// Training steps.
    pub steps: u64,
    /// First training episode after which a periodic evaluation reached ≥ 90 % success.
    pub first_90: Option<u64>,
    /// Success of the final evaluation.
    pub final_success: f64,
    /// Episodes of the final evaluation.
    pub final_episodes: usize,
    /// Mean length of the final evaluation's episodes.
    pub final_length: f64,
    /// Training wall time, seconds.
    pub train_seconds: f64,
    /// The periodic evaluations `(episode, success)`.
    pub evals: Vec<(u64, f64)>,
    /// The resolved config the run was made from (a cached result is reused only when equal).
    pub config: String,
}

/// The first periodic evaluation with success ≥ `level`.
pub fn first_reaching(evals: &[EvalRow], level: f64) -> Option<u64> {
    evals
        .iter()
        .find(|e| e.success_rate >= level - 1e-12)
        .map(|e| e.episode)
}

/// Whether the last `patience` periodic evaluations all reached ≥ 90 % (never for 0).
pub fn stably_solved(evals: &[EvalRow], patience: usize) -> bool {
    patience > 0
        && evals.len() >= patience
        && evals[evals.len() - patience..]
            .iter()
            .all(|e| e.success_rate >= 0.9 - 1e-12)
}

/// The grid of the chosen studies, without duplicates, in run order.
pub fn grid(args: &SapientinoArgs) -> Result<Vec<Cell>, CliError> {
    let names: Vec<&str> = TASKS.iter().map(|t| t.name).collect();
    let tasks: Vec<String> = if args.tasks.is_empty() {
        names.iter().map(|s| (*s).to_string()).collect()
    } else {
        args.tasks.clone()
    };
    for t in &tasks {
        if !names.contains(&t.as_str()) {
            return Err(CliError::input(anyhow::anyhow!(
                "--tasks: unknown task {t:?} (expected one of {})",
                names.join(", ")
            )));
        }
    }
    let agents: Vec<String> = if args.agents.is_empty() {
        AGENTS.iter().map(|s| (*s).to_string()).collect()
    } else {
        args.agents.clone()
    };
    for a in &agents {
        if !AGENTS.contains(&a.as_str()) {
            return Err(CliError::input(anyhow::anyhow!(
                "--agents: unknown agent {a:?} (expected ppo or dqn)"
            )));
        }
    }
    let studies: Vec<String> = if args.studies.is_empty() {
        vec!["main".into(), "variants".into(), "crm".into()]
    } else {
        args.studies.clone()
    };
    for s in &studies {
        if !["main", "variants", "crm"].contains(&s.as_str()) {
            return Err(CliError::input(anyhow::anyhow!(
                "--studies: unknown study {s:?} (expected main, variants or crm)"
            )));
        }
    }
    if args.seeds == 0 {
        return Err(CliError::input(anyhow::anyhow!(
            "--seeds must be at least 1"
        )));
    }
    let seeds = args.first_seed..args.first_seed + args.seeds;
    let mut cells = Vec::new();
    let mut add = |c: Cell| {
        if !cells.contains(&c) {
            cells.push(c);
        }
    };
    for study in &studies {
        for task in &tasks {
            let three = THREE_COLOUR_TASKS.contains(&task.as_str());
            for agent in &agents {
                let base_crm = base_crm(args.configs.as_deref(), task, agent)?;
                let variants: Vec<(NetworkKind, bool)> = match study.as_str() {
                    "main" => vec![(NetworkKind::Mask, base_crm)],
                    "variants" if three => NETWORKS.iter().map(|k| (*k, base_crm)).collect(),
                    "crm" if three && agent == "dqn" => {
                        vec![(NetworkKind::Mask, true), (NetworkKind::Mask, false)]
                    }
                    _ => Vec::new(),
                };
                for (network, crm) in variants {
                    for seed in seeds.clone() {
                        add(Cell {
                            task: task.clone(),
                            agent: agent.clone(),
                            network,
                            crm,
                            seed,
                        });
                    }
                }
            }
        }
    }
    Ok(cells)
}

/// Whether the config of `task` × `agent` turns CRM on.
fn base_crm(configs: Option<&Path>, task: &str, agent: &str) -> Result<bool, CliError> {
    Ok(agent == "dqn"
        && source_of(configs, task, agent, |_| {})?
            .config
            .agent
            .dqn
            .crm)
}

/// The config of `task` × `agent`: from `configs` when given, else the embedded one.
fn source_of(
    configs: Option<&Path>,
    task: &str,
    agent: &str,
    overrides: impl FnOnce(&mut crate::config::Config),
) -> Result<setup::Source, CliError> {
    let (file, text) = if let Some(dir) = configs {
        let file = dir.join(format!("{task}-{agent}.toml"));
        let text = std::fs::read_to_string(&file).map_err(|e| {
            CliError::input(anyhow::anyhow!(
                "{}: cannot read the config: {e}",
                file.display()
            ))
        })?;
        (file, text)
    } else {
        let (file, text) = shipped_config(task, agent)
            .ok_or_else(|| CliError::input(anyhow::anyhow!("no config for {task} × {agent}")))?;
        (PathBuf::from(file), text.to_string())
    };
    setup::parse_source(text, file, overrides)
}

/// Whether a cached run's config is the one about to run: equal as text, or equal once
/// read by the current parser (which fills in keys added since, such as
/// `environment.kind` or the `[agent.ddpg]` table, with their defaults), so that a new
/// config key does not throw away every finished run.
fn same_config(cached: &str, current: &str) -> bool {
    cached == current
        || crate::config::Config::parse(cached, Path::new("result.json"))
            .is_ok_and(|c| c.to_toml() == current)
}

/// Trains and evaluates one cell into its folder (or reads its cached result); with
/// `--report-only`, `None` for a cell that has no finished run.
pub fn run_cell(cell: &Cell, args: &SapientinoArgs) -> Result<Option<RunResult>, CliError> {
    let src = source_of(args.configs.as_deref(), &cell.task, &cell.agent, |c| {
        c.training.seed = cell.seed;
        c.training.name = format!("{}-{}", cell.task, cell.agent);
        c.training.checkpoint_every = 0;
        c.training.plot_formats.clear();
        if let Some(n) = args.episodes {
            c.training.episodes = n;
        }
        if let Some(n) = args.eval_episodes {
            c.evaluation.episodes = n;
        }
        match c.agent.algorithm {
            Algorithm::Ppo => c.agent.ppo.network = cell.network,
            Algorithm::Dqn => {
                c.agent.dqn.network = cell.network;
                c.agent.dqn.crm = cell.crm;
                c.agent.dqn.save_replay = false;
            }
            Algorithm::QLearning | Algorithm::Sarsa | Algorithm::Ddpg => {}
        }
    })?;
    let cfg = src.config.clone();
    let config_text = cfg.to_toml();
    let dir = cell.dir(&args.out);
    let result_path = dir.join("result.json");
    if let Ok(text) = std::fs::read_to_string(&result_path)
        && let Ok(r) = serde_json::from_str::<RunResult>(&text)
        && same_config(&r.config, &config_text)
    {
        return Ok(Some(r));
    }
    if args.report_only {
        return Ok(None);
    }
    if dir.exists() {
        std::fs::remove_dir_all(&dir).with_context(|| format!("clearing {}", dir.display()))?;
    }
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let env = setup::build_env(&src, setup::Purpose::Train)?;
    let eval_env = setup::build_env(&src, setup::Purpose::Eval)?;
    let agent = setup::build_agent(&src, &env.observation_space(), &env.action_space())?;
    let write = |name: &str, bytes: &[u8]| -> Result<(), CliError> {
        let p = dir.join(name);
        metrics::write_atomic(&p, bytes).with_context(|| format!("writing {}", p.display()))?;
        Ok(())
    };
    write("config.toml", config_text.as_bytes())?;
    write(
        "automata.json",
        setup::automata_json(&src, env.as_ref())?.as_bytes(),
    )?;
    let mut settings = crate::train::settings(&cfg, None);
    settings.progress = false;
    let mut r = Runner::new(env, eval_env, agent, dir.clone(), settings);
    let never = AtomicBool::new(false);
    // Train in chunks of one evaluation period, so that a run can stop once it is stably
    // solved; chunks continue the same in-memory run, so the numbers are those of one call.
    let chunk =
        (args.patience > 0 && cfg.training.eval_every > 0).then_some(cfg.training.eval_every);
    loop {
        r.settings.stop_after = chunk;
        if r.train(&never)? == TrainOutcome::Finished || stably_solved(&r.evals, args.patience) {
            break;
        }
    }
    let report = crate::train::final_evaluation(&mut r, &src)?;
    let result = RunResult {
        task: cell.task.clone(),
        agent: cell.agent.clone(),
        network: network_name(cell.network).into(),
        crm: cell.crm,
        main: cell.network == NetworkKind::Mask
            && cell.crm == base_crm(args.configs.as_deref(), &cell.task, &cell.agent)?,
        seed: cell.seed,
        episodes: r.state.episodes_done,
        steps: r.state.global_step,
        first_90: first_reaching(&r.evals, 0.9),
        final_success: report.success_rate,
        final_episodes: report.episodes,
        final_length: report.mean_length,
        train_seconds: r.state.wall_time_s,
        evals: r
            .evals
            .iter()
            .map(|e| (e.episode, e.success_rate))
            .collect(),
        config: config_text,
    };
    write(
        "result.json",
        serde_json::to_string_pretty(&result)
            .map_err(anyhow::Error::from)?
            .as_bytes(),
    )?;
    Ok(Some(result))
}

/// Runs `navrl experiment sapientino`.
pub fn run(args: &SapientinoArgs) -> Result<(), CliError> {
    let cells = grid(args)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    eprintln!(
        "sapientino experiment: {} runs into {}",
        cells.len(),
        args.out.display()
    );
    if args.backend == Backend::Ray {
        train_on_ray(&cells, args)?;
    } else if args.address.is_some() || args.jobs.is_some() {
        return Err(CliError::input(anyhow::anyhow!(
            "--address and --jobs need --backend ray (the local backend runs one cell at a time)"
        )));
    }
    let mut results = Vec::with_capacity(cells.len());
    for (i, cell) in cells.iter().enumerate() {
        let Some(r) = run_cell(cell, args)? else {
            eprintln!(
                "[{}/{}] {} {} {} crm={} seed {}: no finished run",
                i + 1,
                cells.len(),
                cell.task,
                cell.agent,
                network_name(cell.network),
                cell.crm,
                cell.seed
            );
            continue;
        };
        eprintln!(
            "[{}/{}] {} {} {}{} seed {}: 90 % at {}, final success {:.0} % ({} episodes, {:.1} s)",
            i + 1,
            cells.len(),
            r.task,
            r.agent,
            r.network,
            if r.agent == "dqn" {
                if r.crm { " crm" } else { " no-crm" }
            } else {
                ""
            },
            r.seed,
            r.first_90
                .map_or("never".into(), |e| format!("episode {e}")),
            100.0 * r.final_success,
            r.episodes,
            r.train_seconds
        );
        results.push(r);
        // Kept up to date after every run, so a stopped grid still has its table.
        write_outputs(&args.out, &results)?;
    }
    write_outputs(&args.out, &results)?;
    println!("results: {}", args.out.join("results.md").display());
    Ok(())
}

/// `--backend ray`: trains the cells without a finished run as Ray Tune trials (each one
/// [`run_cell`] in a Ray worker, writing its folder); the caller then reads them back.
fn train_on_ray(cells: &[Cell], args: &SapientinoArgs) -> Result<(), CliError> {
    let cached = SapientinoArgs {
        report_only: true,
        ..args.clone()
    };
    let mut todo = Vec::new();
    for cell in cells {
        if run_cell(cell, &cached)?.is_none() {
            todo.push(cell.clone());
        }
    }
    if todo.is_empty() {
        return Ok(());
    }
    let worker_args = SapientinoArgs {
        out: super::ray::absolute(&args.out)?,
        configs: args
            .configs
            .as_deref()
            .map(super::ray::absolute)
            .transpose()?,
        ..args.clone()
    };
    let jobs: Vec<super::ray::Job> = todo
        .into_iter()
        .map(|cell| super::ray::Job {
            name: cell
                .dir(Path::new(""))
                .iter()
                .skip(1)
                .map(|c| c.to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("-"),
            dir: cell.dir(&worker_args.out),
            seed: cell.seed,
            spec: super::ray::CellSpec::Sapientino {
                args: Box::new(worker_args.clone()),
                cell,
            },
        })
        .collect();
    eprintln!("training {} cells as Ray Tune trials", jobs.len());
    super::ray::run(
        &jobs,
        args.address.as_deref(),
        args.jobs,
        Path::new("navrl experiment sapientino"),
        &args.out,
    )?;
    Ok(())
}

/// Writes `results.csv`, `results.md` and the pictures.
pub fn write_outputs(out: &Path, results: &[RunResult]) -> Result<(), CliError> {
    let mut csv = String::from(
        "task,agent,network,crm,seed,episodes,steps,first_90,final_success,final_episodes,final_length,train_seconds\n",
    );
    for r in results {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{:.2}",
            r.task,
            r.agent,
            r.network,
            r.crm,
            r.seed,
            r.episodes,
            r.steps,
            r.first_90.map_or(String::new(), |e| e.to_string()),
            r.final_success,
            r.final_episodes,
            r.final_length,
            r.train_seconds
        );
    }
    let p = out.join("results.csv");
    metrics::write_atomic(&p, csv.as_bytes())
        .with_context(|| format!("writing {}", p.display()))?;
    let md = results_md(results);
    let p = out.join("results.md");
    metrics::write_atomic(&p, md.as_bytes()).with_context(|| format!("writing {}", p.display()))?;
    let main: Vec<Group> = groups(results, |r| r.main);
    if !main.is_empty() {
        draw_curves(
            &out.join("curves.png"),
            &main,
            "mean greedy success, mask network",
            false,
        )
        .map_err(|e| anyhow::anyhow!("drawing curves.png: {e}"))?;
    }
    // One panel per task × agent, so that each holds at most five lines.
    let three: Vec<Group> = groups(results, |r| THREE_COLOUR_TASKS.contains(&r.task.as_str()))
        .into_iter()
        .map(|mut g| {
            g.task = format!("{}, {}", g.task, g.runs[0].agent);
            g
        })
        .collect();
    if results
        .iter()
        .any(|r| !r.main && THREE_COLOUR_TASKS.contains(&r.task.as_str()))
    {
        draw_curves(
            &out.join("variants.png"),
            &three,
            "mean greedy success by network variant (dashed: DQN without CRM)",
            true,
        )
        .map_err(|e| anyhow::anyhow!("drawing variants.png: {e}"))?;
    }
    Ok(())
}

/// The runs of one task × agent × variant.
struct Group<'a> {
    task: String,
    label: String,
    runs: Vec<&'a RunResult>,
}

fn label(r: &RunResult) -> String {
    if r.agent == "dqn" {
        format!(
            "dqn {}{}",
            r.network,
            if r.crm { " crm" } else { " no-crm" }
        )
    } else {
        format!("ppo {}", r.network)
    }
}

fn groups(results: &[RunResult], keep: impl Fn(&RunResult) -> bool) -> Vec<Group<'_>> {
    let mut out: Vec<Group<'_>> = Vec::new();
    for r in results.iter().filter(|r| keep(r)) {
        let l = label(r);
        if let Some(g) = out.iter_mut().find(|g| g.task == r.task && g.label == l) {
            g.runs.push(r);
        } else {
            out.push(Group {
                task: r.task.clone(),
                label: l,
                runs: vec![r],
            });
        }
    }
    out
}

/// `mean ± sd (k/n reached)` of the episodes to 90 %.
fn first_90_cell(runs: &[&RunResult]) -> String {
    let reached: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.first_90.map(|e| e as f64))
        .collect();
    if reached.is_empty() {
        return format!("not reached (0/{})", runs.len());
    }
    let (m, s) = mean_std(&reached);
    let max = reached.iter().copied().fold(0.0, f64::max);
    format!(
        "{m:.0} ± {s:.0} (max {max:.0}; {}/{})",
        reached.len(),
        runs.len()
    )
}

fn success_cell(runs: &[&RunResult]) -> String {
    let v: Vec<f64> = runs.iter().map(|r| 100.0 * r.final_success).collect();
    let (m, s) = mean_std(&v);
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    format!("{m:.0} ± {s:.0} % (min {min:.0} %)")
}

fn results_md(results: &[RunResult]) -> String {
    let mut md = String::from(
        "# Sapientino, continuous unicycle: PPO and Double DQN\n\n\
         Made by `navrl experiment sapientino`. Settings: the report's (start in cell (0, 0) \
         facing up, 400 steps per episode, `tg_reward` 500). *Episodes to 90 %*: the first \
         periodic greedy evaluation with success ≥ 90 % (mean ± standard deviation over the \
         seeds that reached it, the largest, and how many reached it); *final success*: the \
         final greedy evaluation (mean ± standard deviation over seeds, and the worst seed).\n\n",
    );
    let mut main_rows = Vec::new();
    for g in groups(results, |r| r.main) {
        main_rows.push(g);
    }
    if !main_rows.is_empty() {
        md.push_str(
            "## The five tasks, `mask` network\n\n\
             | task | agent | seeds | episodes to 90 % | final success | report | target (half) |\n\
             |---|---|---|---|---|---|---|\n",
        );
        for g in &main_rows {
            let title = TASKS
                .iter()
                .find(|t| t.name == g.task)
                .map_or(g.task.as_str(), |t| t.title);
            let agent = g.runs[0].agent.as_str();
            let (rep, target) = report_figure(&g.task, agent)
                .map_or(("no figure".to_string(), "—".to_string()), |(e, what)| {
                    (what.to_string(), format!("≤ {}", e / 2))
                });
            let _ = writeln!(
                md,
                "| {title} | {} | {} | {} | {} | {rep} | {target} |",
                g.label,
                g.runs.len(),
                first_90_cell(&g.runs),
                success_cell(&g.runs)
            );
        }
        md.push('\n');
    }
    let mut three = groups(results, |r| THREE_COLOUR_TASKS.contains(&r.task.as_str()));
    // Grouped for reading: task, agent, then mask, onehot, separate, none, and CRM before
    // no CRM (a stable sort keeps the grid's order otherwise).
    three.sort_by_key(|g| {
        let r = g.runs[0];
        (
            TASKS.iter().position(|t| t.name == r.task),
            AGENTS.iter().position(|a| *a == r.agent),
            NETWORKS.iter().position(|k| network_name(*k) == r.network),
            !r.crm,
        )
    });
    if results
        .iter()
        .any(|r| !r.main && THREE_COLOUR_TASKS.contains(&r.task.as_str()))
    {
        md.push_str(
            "## Network variants and CRM, three-colour tasks\n\n\
             | task | agent, network | seeds | episodes to 90 % | final success | mean eval success over training |\n\
             |---|---|---|---|---|---|\n",
        );
        for g in &three {
            let area: Vec<f64> = g.runs.iter().map(|r| 100.0 * mean_eval(r)).collect();
            let (am, asd) = mean_std(&area);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {am:.0} ± {asd:.0} % |",
                g.task,
                g.label,
                g.runs.len(),
                first_90_cell(&g.runs),
                success_cell(&g.runs)
            );
        }
        md.push('\n');
    }
    md
}

/// The mean periodic evaluation success (the area under the success curve).
fn mean_eval(r: &RunResult) -> f64 {
    if r.evals.is_empty() {
        return r.final_success;
    }
    r.evals.iter().map(|e| e.1).sum::<f64>() / r.evals.len() as f64
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The colour of a network variant in `variants.png` (the same in every panel).
fn network_colour(r: &RunResult) -> RGBColor {
    match r.network.as_str() {
        "mask" if r.agent == "dqn" && !r.crm => PALETTE[4],
        "mask" => PALETTE[0],
        "onehot" => PALETTE[2],
        "separate" => PALETTE[3],
        _ => PALETTE[7],
    }
}

/// One panel per task: the mean (over seeds) periodic greedy success against training
/// episodes, one line per group, smoothed over 3 evaluations. `by_network`: colour lines
/// by network variant (and dash DQN without CRM) instead of by label.
fn draw_curves(path: &Path, groups: &[Group<'_>], title: &str, by_network: bool) -> DrawResult {
    register_fonts();
    let mut tasks: Vec<&str> = Vec::new();
    for g in groups {
        if !tasks.contains(&g.task.as_str()) {
            tasks.push(&g.task);
        }
    }
    let mut labels: Vec<&str> = Vec::new();
    for g in groups {
        if !labels.contains(&g.label.as_str()) {
            labels.push(&g.label);
        }
    }
    let cols = if tasks.len() == 4 {
        2
    } else {
        tasks.len().min(3)
    };
    let rows = tasks.len().div_ceil(cols);
    let (w, h) = (460 * cols as u32, 330 * rows as u32 + 40);
    write_atomically(path, |tmp| -> DrawResult {
        let root = BitMapBackend::new(tmp, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(title, (FONT_FAMILY, 22))?;
        let panels = root.split_evenly((rows, cols));
        for (panel, task) in panels.iter().zip(&tasks) {
            let mine: Vec<&Group<'_>> = groups.iter().filter(|g| g.task == *task).collect();
            let max_ep = mine
                .iter()
                .flat_map(|g| g.runs.iter().map(|r| r.episodes))
                .max()
                .unwrap_or(1)
                .max(1) as f64;
            let mut chart = ChartBuilder::on(panel)
                .caption(*task, (FONT_FAMILY, 16))
                .margin(8)
                .x_label_area_size(32)
                .y_label_area_size(44)
                .build_cartesian_2d(0.0..max_ep, 0.0..100.0)?;
            chart
                .configure_mesh()
                .x_desc("training episode")
                .y_desc("success %")
                .x_label_formatter(&|x| format!("{x:.0}"))
                .y_label_formatter(&|y| format!("{y:.0}"))
                .label_style((FONT_FAMILY, 12))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()?;
            for g in mine {
                let colour = if by_network {
                    network_colour(g.runs[0])
                } else {
                    PALETTE[labels.iter().position(|l| *l == g.label).unwrap_or(0) % 8]
                };
                let dashed = by_network && g.runs[0].agent == "dqn" && !g.runs[0].crm;
                let curve = mean_curve(&g.runs);
                let ys: Vec<f64> = curve.iter().map(|p| p.1).collect();
                let smooth = moving_average(&ys, 3);
                let points: Vec<(f64, f64)> = curve
                    .iter()
                    .zip(smooth)
                    .map(|(p, y)| (p.0, 100.0 * y))
                    .collect();
                let style = colour.stroke_width(2);
                let series = if dashed {
                    chart.draw_series(DashedLineSeries::new(points, 6, 4, style))?
                } else {
                    chart.draw_series(LineSeries::new(points, style))?
                };
                series
                    .label(format!(
                        "{} ({} seed{})",
                        g.label,
                        g.runs.len(),
                        if g.runs.len() == 1 { "" } else { "s" }
                    ))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
            }
            // Early episodes are at 0 % success: the upper left is where lines rarely are.
            chart
                .configure_series_labels()
                .label_font((FONT_FAMILY, 12))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperLeft)
                .draw()?;
        }
        root.present()?;
        Ok(())
    })
}

/// The mean over runs of the periodic evaluation success at each evaluated episode (a run
/// that ended earlier keeps its last value).
fn mean_curve(runs: &[&RunResult]) -> Vec<(f64, f64)> {
    let mut episodes: Vec<u64> = runs
        .iter()
        .flat_map(|r| r.evals.iter().map(|e| e.0))
        .collect();
    episodes.sort_unstable();
    episodes.dedup();
    episodes
        .iter()
        .map(|&ep| {
            let v: Vec<f64> = runs
                .iter()
                .map(|r| {
                    r.evals
                        .iter()
                        .take_while(|e| e.0 <= ep)
                        .last()
                        .map_or(0.0, |e| e.1)
                })
                .collect();
            (ep as f64, v.iter().sum::<f64>() / v.len() as f64)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(out: &Path) -> SapientinoArgs {
        SapientinoArgs {
            seeds: 1,
            first_seed: 1,
            tasks: vec!["one-colour".into()],
            agents: vec![],
            studies: vec!["main".into()],
            episodes: Some(20),
            eval_episodes: Some(2),
            patience: 5,
            report_only: false,
            configs: None,
            out: out.to_path_buf(),
            backend: Backend::Local,
            address: None,
            jobs: None,
        }
    }

    #[test]
    fn every_task_and_agent_has_a_config_that_builds() {
        for t in TASKS {
            for a in AGENTS {
                let src = source_of(None, t.name, a, |_| {}).unwrap();
                let c = &src.config;
                let e = c.environment.sapientino().unwrap();
                assert_eq!(e.commands, navrl_env::sapientino::CommandSet::Continuous);
                assert_eq!(c.training.max_steps, 400, "{} {a}", t.name);
                assert_eq!(e.start_x, 0);
                assert_eq!(e.start_y, 0);
                assert!(c.goals.iter().all(|g| g.reward == 500.0), "{} {a}", t.name);
                let env = setup::build_env(&src, setup::Purpose::Train).unwrap();
                setup::build_agent(&src, &env.observation_space(), &env.action_space()).unwrap();
            }
        }
    }

    #[test]
    fn grid_counts_and_bad_names() {
        let out = PathBuf::from("unused");
        let mut a = args(&out);
        a.tasks.clear();
        a.agents.clear();
        a.studies.clear();
        a.seeds = 3;
        // main 5×2×3 = 30; variants add 2 tasks × 2 agents × 3 non-mask kinds × 3 seeds = 36;
        // crm adds the DQN mask runs with the other CRM setting: 2 tasks × 3 seeds = 6.
        assert_eq!(grid(&a).unwrap().len(), 72);
        a.tasks = vec!["four-colours".into()];
        assert!(grid(&a).unwrap_err().to_string().contains("four-colours"));
    }

    #[test]
    fn cached_configs_written_before_new_keys_still_match() {
        let current = source_of(None, "one-colour", "ppo", |_| {})
            .unwrap()
            .config
            .to_toml();
        assert!(same_config(&current, &current));
        // A config written before `environment.kind` and `evaluation.noise` existed.
        let mut older = String::new();
        for l in current
            .lines()
            .filter(|l| *l != "kind = \"sapientino\"" && *l != "noise = true")
        {
            older.push_str(l);
            older.push('\n');
        }
        assert_ne!(older, current);
        assert!(same_config(&older, &current));
        // A changed value is a different run.
        let other = current.replacen("max_steps = 400", "max_steps = 300", 1);
        assert_ne!(other, current);
        assert!(!same_config(&other, &current));
        assert!(!same_config("not toml [", &current));
    }

    #[test]
    fn first_reaching_takes_the_first_evaluation_at_the_level() {
        let row = |episode, success_rate| EvalRow {
            episode,
            global_step: 0,
            success_rate,
            mean_return: 0.0,
            mean_length: 0.0,
        };
        let e = [row(20, 0.0), row(40, 0.85), row(60, 0.9), row(80, 0.0)];
        assert_eq!(first_reaching(&e, 0.9), Some(60));
        assert_eq!(first_reaching(&e[..2], 0.9), None);
        assert!(stably_solved(&e[..3], 1));
        assert!(!stably_solved(&e[..3], 2));
        assert!(!stably_solved(&e, 1));
        assert!(!stably_solved(&e[..3], 0));
    }

    /// A reduced grid end to end: one task, both agents, one seed, 20 episodes.
    #[test]
    fn reduced_grid_writes_results_and_reuses_finished_runs() {
        let out = std::env::temp_dir().join(format!("navrl-exp-sap-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let a = args(&out);
        run(&a).unwrap();
        let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3, "{csv}");
        assert!(csv.contains("one-colour,ppo,mask"), "{csv}");
        assert!(csv.contains("one-colour,dqn,mask"), "{csv}");
        let md = std::fs::read_to_string(out.join("results.md")).unwrap();
        assert!(md.contains("| one colour (map1) | ppo mask | 1 |"), "{md}");
        assert!(out.join("curves.png").is_file());
        let run_dir = out.join("runs/one-colour/ppo-mask/s1");
        for f in [
            "config.toml",
            "evals.csv",
            "metrics.csv",
            "eval.json",
            "result.json",
        ] {
            assert!(run_dir.join(f).is_file(), "{f}");
        }
        let evals = metrics::read_evals(&run_dir.join("evals.csv")).unwrap();
        assert_eq!(evals.len(), 1, "one periodic evaluation at episode 20");
        // A second call reuses the finished runs (same result files, no retraining).
        let before = std::fs::read_to_string(run_dir.join("result.json")).unwrap();
        let t0 = std::fs::metadata(run_dir.join("metrics.csv"))
            .unwrap()
            .modified()
            .unwrap();
        run(&a).unwrap();
        assert_eq!(
            std::fs::read_to_string(run_dir.join("result.json")).unwrap(),
            before
        );
        let t1 = std::fs::metadata(run_dir.join("metrics.csv"))
            .unwrap()
            .modified()
            .unwrap();
        assert_eq!(t0, t1);
        // --report-only with more seeds: the finished runs are reported, nothing is trained.
        let more = SapientinoArgs {
            seeds: 2,
            report_only: true,
            ..args(&out)
        };
        run(&more).unwrap();
        assert!(!out.join("runs/one-colour/ppo-mask/s2").exists());
        let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3, "{csv}");
        std::fs::remove_dir_all(&out).unwrap();
    }
}
