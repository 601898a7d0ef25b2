//! Checkpoints: the folder `checkpoint/` of a run, holding the agent's own files (written by
//! [`Agent::save`]) and `runner.json` (the runner's counters).
//!
//! A checkpoint is replaced as a whole: the new one is written to a temporary folder beside
//! it, the old one is renamed to `checkpoint.old`, the new one renamed into place, and the old
//! one removed. A crash at any moment leaves either `checkpoint/` or `checkpoint.old/`
//! complete, and [`find`] takes whichever exists. The random generators need no file of
//! their own: the agent saves its generator, and every episode's reset seed is derived from
//! the config seed and the episode index (see [`crate::runner::episode_seed`]).

use navrl_agents::Agent;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The checkpoint folder's name in a run folder.
pub const DIR: &str = "checkpoint";
const OLD: &str = "checkpoint.old";
const RUNNER_FILE: &str = "runner.json";
const FORMAT: u32 = 1;

/// The runner's counters, saved beside the agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunnerState {
    /// Checkpoint format version.
    pub format: u32,
    /// The agent's name (as [`Agent::name`]).
    pub algorithm: String,
    /// Training episodes done.
    pub episodes_done: u64,
    /// Training steps done.
    pub global_step: u64,
    /// Seconds spent training so far, across resumes.
    pub wall_time_s: f64,
    /// Periodic evaluations done.
    pub evals_done: u64,
    /// Whether training reached its episode count (false for an interrupted run).
    pub finished: bool,
}

impl RunnerState {
    /// The state of a run that has not started.
    pub fn new(algorithm: &str) -> Self {
        Self {
            format: FORMAT,
            algorithm: algorithm.to_string(),
            episodes_done: 0,
            global_step: 0,
            wall_time_s: 0.0,
            evals_done: 0,
            finished: false,
        }
    }
}

/// Why a checkpoint could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// No checkpoint in the run folder (bad input).
    #[error("{0}: no checkpoint (expected a `checkpoint/` folder with runner.json)")]
    Missing(PathBuf),
    /// The checkpoint exists but cannot be read (bad input).
    #[error("{path}: corrupt checkpoint: {message}")]
    Corrupt {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Writing failed.
    #[error("writing checkpoint {path}: {message}")]
    Write {
        /// The folder concerned.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// The complete checkpoint folder of run folder `run`, if there is one.
pub fn find(run: &Path) -> Option<PathBuf> {
    [DIR, OLD]
        .iter()
        .map(|d| run.join(d))
        .find(|p| p.join(RUNNER_FILE).is_file())
}

/// Writes a checkpoint of `agent` and `state` into run folder `run`, replacing the old one.
pub fn save(run: &Path, agent: &dyn Agent, state: &RunnerState) -> Result<(), CheckpointError> {
    let tmp = run.join(format!(".checkpoint.tmp-{}", std::process::id()));
    let werr = |path: &Path, e: &dyn std::fmt::Display| CheckpointError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| werr(&tmp, &e))?;
    }
    std::fs::create_dir_all(&tmp).map_err(|e| werr(&tmp, &e))?;
    agent.save(&tmp).map_err(|e| werr(&tmp, &e))?;
    let json = serde_json::to_string_pretty(state).map_err(|e| werr(&tmp, &e))?;
    std::fs::write(tmp.join(RUNNER_FILE), json).map_err(|e| werr(&tmp, &e))?;
    let (cur, old) = (run.join(DIR), run.join(OLD));
    if old.exists() {
        std::fs::remove_dir_all(&old).map_err(|e| werr(&old, &e))?;
    }
    if cur.exists() {
        std::fs::rename(&cur, &old).map_err(|e| werr(&cur, &e))?;
    }
    std::fs::rename(&tmp, &cur).map_err(|e| werr(&cur, &e))?;
    if old.exists() {
        std::fs::remove_dir_all(&old).map_err(|e| werr(&old, &e))?;
    }
    Ok(())
}

/// Reads the runner state of run folder `run` and loads the agent from the same checkpoint.
pub fn load(run: &Path, agent: &mut dyn Agent) -> Result<RunnerState, CheckpointError> {
    let dir = find(run).ok_or_else(|| CheckpointError::Missing(run.to_path_buf()))?;
    let path = dir.join(RUNNER_FILE);
    let corrupt = |path: &Path, message: String| CheckpointError::Corrupt {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(&path).map_err(|e| corrupt(&path, e.to_string()))?;
    let state: RunnerState =
        serde_json::from_str(&text).map_err(|e| corrupt(&path, e.to_string()))?;
    if state.format != FORMAT {
        return Err(corrupt(
            &path,
            format!("format {} (this navrl reads {FORMAT})", state.format),
        ));
    }
    if state.algorithm != agent.name() {
        return Err(corrupt(
            &path,
            format!(
                "saved by agent {:?} but the config builds {:?}",
                state.algorithm,
                agent.name()
            ),
        ));
    }
    agent.load(&dir).map_err(|e| corrupt(&dir, e.to_string()))?;
    Ok(state)
}
