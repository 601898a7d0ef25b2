//! `--backend ray` for the experiments: their trainings become Ray Tune trials.
//!
//! `navrl experiment mapless|missions|sapientino --backend ray [--address A] [--jobs N]` does
//! what the local backend does, except that the trainings the output folder does not already
//! hold (each agent of `mapless`, each learning agent and controller of `missions`, each
//! cell of `sapientino`) run as Ray Tune trials, through
//! the same Python driver as `navrl sweep --backend ray` ([`crate::sweep::ray`]). Each trial
//! calls back into Rust through the Python package (`navrl._navrl._experiment_cell`), which
//! runs [`run_cell`]: the same training function the local backend runs, writing the same
//! folder. When Tune is done, this process goes on exactly as after a local training: it
//! finds the trained agents in their folders (as on any rerun of an experiment) and evaluates
//! and reports them here, so both backends give the same numbers. (A `missions` trial also
//! evaluates its learning agent, as the local backend does in the same function; the
//! planner's evaluations run here.)
//!
//! The trials write straight to the output folder by absolute path, so on a cluster it must
//! be on a filesystem every node mounts at the same path (as for sweeps); map and config
//! paths in the trials are made absolute for the same reason.

use super::missions::MissionsConfig;
use super::sapientino::{Cell, SapientinoArgs};
use super::{ExperimentConfig, Reward};
use crate::error::CliError;
use crate::sweep::progress::{Outcome, Progress};
use crate::sweep::{Metric, ray as sweep_ray};
use anyhow::Context as _;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One training of an experiment, as a trial of the Ray plan carries it.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum CellSpec {
    /// An agent of `experiment mapless`.
    Mapless {
        /// The experiment's settings (TOML; map paths absolute).
        experiment: String,
        /// `db` or `db_v`.
        reward: String,
        /// The training seed.
        seed: u64,
        /// The agent folder (absolute).
        dir: PathBuf,
    },
    /// A learning agent of `experiment missions` on one mission (its controllers are
    /// `Mapless` trials).
    Missions {
        /// The experiment's settings (TOML; paths absolute).
        experiment: String,
        /// The mission's index in the settings.
        mission: usize,
        /// The agent's index in the settings.
        agent: usize,
        /// The training seed.
        seed: u64,
        /// The agent folder (absolute).
        dir: PathBuf,
    },
    /// A cell of `experiment sapientino`.
    Sapientino {
        /// The experiment's arguments (paths absolute).
        args: Box<SapientinoArgs>,
        /// The cell.
        cell: Cell,
    },
}

/// A training for Ray: its trial name, folder and spec.
#[derive(Debug, Clone)]
pub struct Job {
    /// The trial's name (unique in the plan).
    pub name: String,
    /// Where it writes (absolute).
    pub dir: PathBuf,
    /// The seed (shown by Tune).
    pub seed: u64,
    /// What to run.
    pub spec: CellSpec,
}

/// `p` made absolute (relative to the current folder), for a worker that may run elsewhere.
pub fn absolute(p: &Path) -> Result<PathBuf, CliError> {
    std::path::absolute(p)
        .with_context(|| format!("making {} absolute", p.display()))
        .map_err(CliError::from)
}

/// A mapless agent's spec: the experiment settings with the training map's path absolute
/// (when it names a file or folder that exists here; generator names stay as they are).
pub fn mapless_job(
    cfg: &ExperimentConfig,
    reward: Reward,
    seed: u64,
    dir: &Path,
) -> Result<Job, CliError> {
    let cfg = super::with_absolute_map(cfg);
    let experiment = toml::to_string_pretty(&cfg).context("serialising the experiment")?;
    let dir = absolute(dir)?;
    Ok(Job {
        name: format!("{}-seed{seed}", reward.name()),
        dir: dir.clone(),
        seed,
        spec: CellSpec::Mapless {
            experiment,
            reward: reward.name().into(),
            seed,
            dir,
        },
    })
}

/// A missions agent's spec (`cfg` with its paths absolute, as
/// [`super::missions::with_absolute_paths`] makes them).
pub fn mission_job(
    cfg: &MissionsConfig,
    mission: usize,
    agent: usize,
    seed: u64,
    dir: &Path,
) -> Result<Job, CliError> {
    let experiment = toml::to_string_pretty(cfg).context("serialising the experiment")?;
    let dir = absolute(dir)?;
    Ok(Job {
        name: format!(
            "{}-{}-seed{seed}",
            cfg.mission_name(mission),
            cfg.agents[agent].name
        ),
        dir: dir.clone(),
        seed,
        spec: CellSpec::Missions {
            experiment,
            mission,
            agent,
            seed,
            dir,
        },
    })
}

/// Runs one training of a plan (what a Ray trial calls through the Python package; `spec`
/// is a [`CellSpec`] as JSON). Returns the value reported to Tune: the success rate of the
/// last 50 training episodes (mapless), of the evaluation on the training map (missions) or
/// of the final evaluation (sapientino).
pub fn run_cell(spec: &str) -> Result<f64, CliError> {
    let spec: CellSpec = serde_json::from_str(spec)
        .map_err(|e| CliError::input(anyhow::anyhow!("not an experiment trial spec: {e}")))?;
    match spec {
        CellSpec::Mapless {
            experiment,
            reward,
            seed,
            dir,
        } => {
            let cfg: ExperimentConfig = toml::from_str(&experiment).map_err(|e| {
                CliError::input(anyhow::anyhow!("the trial's experiment settings: {e}"))
            })?;
            let reward = match reward.as_str() {
                "db" => Reward::Db,
                "db_v" => Reward::DbV,
                other => {
                    return Err(CliError::input(anyhow::anyhow!(
                        "unknown reward {other:?} in the trial (expected db or db_v)"
                    )));
                }
            };
            let t = super::train(&cfg, reward, seed, &dir)?;
            let recent = &t.curve[t.curve.len().saturating_sub(50)..];
            let wins = recent.iter().filter(|r| r.success).count();
            Ok(wins as f64 / recent.len().max(1) as f64)
        }
        CellSpec::Missions {
            experiment,
            mission,
            agent,
            seed,
            dir,
        } => {
            let cfg = super::missions::parse_config(&experiment, "the trial's experiment")?;
            super::missions::run_trial(&cfg, mission, agent, seed, &dir)
        }
        CellSpec::Sapientino { args, cell } => {
            let r = super::sapientino::run_cell(&cell, &args)?.ok_or_else(|| {
                CliError::from(anyhow::anyhow!("the cell did not train (report-only)"))
            })?;
            Ok(r.final_success)
        }
    }
}

/// Runs `jobs` as Ray Tune trials (FIFO, `jobs_at_once` concurrent, or as many as the
/// cluster's CPUs allow) on the cluster at `address` (or a new local Ray instance). The plan
/// and the driver's log go to `out`. Returns each job's outcome, in order.
pub fn run(
    jobs: &[Job],
    address: Option<&str>,
    jobs_at_once: Option<usize>,
    source: &Path,
    out: &Path,
) -> Result<Vec<Outcome>, CliError> {
    let out = absolute(out)?;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    for j in jobs {
        // The workers check that the trial folder's parent is visible on their node.
        if let Some(parent) = j.dir.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("creating {}", parent.display()))?;
        }
    }
    let trials: Vec<serde_json::Value> = jobs
        .iter()
        .map(|j| {
            Ok(serde_json::json!({
                "name": j.name,
                "dir": j.dir,
                "seed": j.seed,
                "cell": serde_json::to_string(&j.spec).map_err(anyhow::Error::from)?,
            }))
        })
        .collect::<Result<_, CliError>>()?;
    let plan = serde_json::json!({
        "format": 1,
        "sweep": source,
        "out": out,
        "storage_path": out.join("ray"),
        "address": address,
        "metric": "success_rate",
        "mode": "max",
        "scheduler": "fifo",
        "max_concurrent": jobs_at_once.unwrap_or(0),
        "cpus_per_trial": 1.0,
        "trials": trials,
    });
    let names: Vec<&str> = jobs.iter().map(|j| j.name.as_str()).collect();
    let progress = Progress::new(jobs.len(), 0, Metric::SuccessRate);
    let outcomes = sweep_ray::run_driver(&plan, &names, address, &out, &progress, |_, error| {
        Ok(match error {
            Some(e) => (Outcome::Failed(e), None),
            None => (Outcome::Finished, None),
        })
    })?;
    progress.finish();
    let failed: Vec<String> = jobs
        .iter()
        .zip(&outcomes)
        .filter_map(|(j, o)| match o {
            Outcome::Finished => None,
            Outcome::Failed(e) => Some(format!("{}: {e}", j.name)),
            other => Some(format!("{}: {other:?}", j.name)),
        })
        .collect();
    if !failed.is_empty() {
        return Err(CliError::from(anyhow::anyhow!(
            "{} of {} Ray trials did not finish (log: {}):\n  {}",
            failed.len(),
            jobs.len(),
            out.join("ray-driver.log").display(),
            failed.join("\n  ")
        )));
    }
    Ok(outcomes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_spec_is_an_input_error() {
        let e = run_cell("{\"kind\": \"nope\"}").unwrap_err();
        assert!(
            e.to_string().contains("not an experiment trial spec"),
            "{e}"
        );
        let e = run_cell(
            "{\"kind\": \"mapless\", \"experiment\": \"\", \"reward\": \"x\", \"seed\": 1, \"dir\": \"/nonexistent\"}",
        )
        .unwrap_err();
        assert!(e.to_string().contains("unknown reward \"x\""), "{e}");
    }

    #[test]
    fn mapless_specs_round_trip_with_absolute_paths() {
        let cfg = super::super::parse_config(super::super::DEFAULT_CONFIG, "experiment.toml")
            .expect("the shipped config parses");
        let job = mapless_job(&cfg, Reward::DbV, 3, Path::new("out/db_v/seed3")).unwrap();
        assert!(job.dir.is_absolute());
        assert_eq!(job.name, "db_v-seed3");
        let text = serde_json::to_string(&job.spec).unwrap();
        let back: CellSpec = serde_json::from_str(&text).unwrap();
        let CellSpec::Mapless { experiment, .. } = back else {
            panic!("a mapless spec")
        };
        let cfg2: ExperimentConfig = toml::from_str(&experiment).unwrap();
        assert_eq!(cfg2, super::super::with_absolute_map(&cfg));
    }

    #[test]
    fn missions_specs_round_trip_and_name_their_mission_and_agent() {
        let cfg = super::super::missions::parse_config(
            super::super::missions::DEFAULT_CONFIG,
            "experiment.toml",
        )
        .expect("the shipped config parses");
        let job = mission_job(&cfg, 1, 0, 2, Path::new("out/hazard/a/seed2")).unwrap();
        assert!(job.dir.is_absolute());
        assert_eq!(job.name, format!("hazard-{}-seed2", cfg.agents[0].name));
        let text = serde_json::to_string(&job.spec).unwrap();
        let CellSpec::Missions {
            experiment,
            mission,
            agent,
            seed,
            ..
        } = serde_json::from_str(&text).unwrap()
        else {
            panic!("a missions spec")
        };
        assert_eq!((mission, agent, seed), (1, 0, 2));
        let back = super::super::missions::parse_config(&experiment, "x").unwrap();
        assert_eq!(back, cfg);
        // A trial naming a mission the settings do not have is refused before training.
        let bad = serde_json::json!({
            "kind": "missions", "experiment": experiment, "mission": 7, "agent": 0,
            "seed": 0, "dir": "/nonexistent/x",
        });
        let e = run_cell(&bad.to_string()).unwrap_err();
        assert!(e.to_string().contains("mission 7"), "{e}");
    }
}
