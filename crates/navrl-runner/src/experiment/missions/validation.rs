//! Model selection for the missions' learning agents (the top-level `[validation]` of a
//! missions config), as Stable-Baselines3's `EvalCallback` keeps `best_model`.
//!
//! Every `every` training steps the agent drives `episodes` greedy episodes of the mission on
//! the training map, laser noise off, at the evaluation step limit, from random starts drawn
//! with the held-out seed stream [`runner::VALIDATE`] (never the stored starts the
//! experiment evaluates on, so selection does not peek at the evaluation). After training
//! the agent with the highest validation success rate is the one evaluated and left in the
//! run folder's checkpoint (the later one on a tie; the final agent is validated too).
//!
//! Why: in the five-place study (docs/missions, session 18) two of five seeds of each agent
//! ended with a greedy policy far below their training curve (one at 0 % after 78 %
//! training successes over its last 50 episodes): the last network is a poor pick.
//!
//! Files in the run folder: `validation.csv` (`steps,success,violation,collision,timeout`),
//! `validation.json` (the settings and rows, read back when an interrupted run resumes),
//! `best/` (the best scheduled validation's networks, [`Agent::save_policy`]) and `last/`
//! (the final networks, when the best replaced them in the checkpoint). Validation is greedy
//! and learns nothing, so it is a function of the checkpoint it follows: a resumed run
//! selects exactly what the uninterrupted run selects, and a finished run given more steps
//! continues from its final networks, not the selected ones, as one longer run would.

use crate::error::CliError;
use crate::runner;
use anyhow::Context as _;
use navrl_agents::Agent;
use navrl_env::Env;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `[validation]` section of a missions config (the learning agents' model selection;
/// the controller's is `[controller.validation]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionValidation {
    /// Validate every this many training steps (0: never; keep the last agent). Default 0.
    pub every: u64,
    /// Greedy episodes per validation. Default 20.
    pub episodes: usize,
}

impl Default for MissionValidation {
    fn default() -> Self {
        Self {
            every: 0,
            episodes: 20,
        }
    }
}

impl MissionValidation {
    /// Checks the ranges; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.every > 0 && self.episodes == 0 {
            return Err("validation.episodes must be at least 1 when validation.every > 0".into());
        }
        Ok(())
    }

    /// What a cached result must also have been made from (empty when off, so results made
    /// before validation existed stay valid).
    pub fn key(&self, max_steps: usize) -> String {
        if self.every == 0 {
            return String::new();
        }
        format!(
            "# selected every {} steps on {} held-out episodes of at most {max_steps} steps\n",
            self.every, self.episodes
        )
    }
}

/// One validation (a row of `validation.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Training steps at the validation.
    pub steps: u64,
    /// Success rate.
    pub success: f64,
    /// Violation rate.
    pub violation: f64,
    /// Collision rate.
    pub collision: f64,
    /// Timeout rate.
    pub timeout: f64,
}

/// `validation.json`: the settings and every validation so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct State {
    settings: MissionValidation,
    max_steps: usize,
    /// The scheduled validations (every `every` steps).
    rows: Vec<Row>,
    /// The row whose networks are in `best/`.
    best: Option<usize>,
    /// The validation of the final agent when no scheduled one fell on it (kept apart:
    /// training on, it would not have been validated).
    last: Option<Row>,
    /// Whether the agent's networks were replaced by `best/` after training (the final
    /// networks are in `last/`, put back if training continues).
    restored: bool,
}
/// The validation of one learning agent's training, in its run folder.
pub struct Selector {
    env: Box<dyn Env + Send>,
    seed: u64,
    dir: PathBuf,
    state: State,
}

impl std::fmt::Debug for Selector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Selector")
            .field("dir", &self.dir)
            .field("rows", &self.state.rows.len())
            .finish_non_exhaustive()
    }
}

const STATE_FILE: &str = "validation.json";
const BEST_DIR: &str = "best";
const LAST_DIR: &str = "last";

/// Whether the run folder `dir`, holding a checkpoint of the same run config, can be resumed
/// under these validation settings: with validation off it must hold no validation, with it
/// on the validation of the same settings.
pub fn resumable(dir: &Path, settings: &MissionValidation, max_steps: usize) -> bool {
    match read_state(dir) {
        None => settings.every == 0,
        Some(st) => settings.every > 0 && st.settings == *settings && st.max_steps == max_steps,
    }
}

fn read_state(dir: &Path) -> Option<State> {
    let text = std::fs::read_to_string(dir.join(STATE_FILE)).ok()?;
    serde_json::from_str(&text).ok()
}

impl State {
    /// Every validation in step order: the scheduled ones, then the final agent's.
    fn all(&self) -> Vec<Row> {
        self.rows.iter().chain(&self.last).copied().collect()
    }
}

/// The validations recorded in the run folder `dir` (`validation.json`), in step order;
/// empty when it holds none.
pub fn recorded(dir: &Path) -> Vec<Row> {
    read_state(dir).map(|st| st.all()).unwrap_or_default()
}

impl Selector {
    /// The selector of a run in `dir` (`None` when validation is off). `env` is the mission on
    /// the training map as evaluated (noise off, evaluation step limit `max_steps`). With
    /// `resume`, the validations already in `dir` are read back; otherwise the folder starts a
    /// new `validation.json`.
    pub fn new(
        settings: &MissionValidation,
        env: Box<dyn Env + Send>,
        max_steps: usize,
        seed: u64,
        dir: &Path,
        resume: bool,
    ) -> Result<Option<Self>, CliError> {
        if settings.every == 0 {
            return Ok(None);
        }
        let fresh = State {
            settings: settings.clone(),
            max_steps,
            rows: Vec::new(),
            best: None,
            last: None,
            restored: false,
        };
        let state = if resume {
            read_state(dir).unwrap_or(fresh)
        } else {
            fresh
        };
        let s = Self {
            env,
            seed,
            dir: dir.to_path_buf(),
            state,
        };
        s.write()?;
        Ok(Some(s))
    }

    /// The training step at which the next validation is due, after `steps`.
    pub fn next_at(&self) -> u64 {
        let every = self.state.settings.every;
        let last = self.state.rows.last().map_or(0, |r| r.steps);
        (last / every + 1) * every
    }

    /// Validates `agent` (trained `steps` steps) if a validation is due, keeping its networks
    /// in `best/` when it is the best so far. Returns the row when it validated.
    pub fn maybe_validate(
        &mut self,
        agent: &mut dyn Agent,
        steps: u64,
    ) -> Result<Option<Row>, CliError> {
        if steps < self.next_at() {
            return Ok(None);
        }
        self.validate(agent, steps).map(Some)
    }

    fn run(&mut self, agent: &mut dyn Agent, steps: u64) -> Result<Row, CliError> {
        let st = &self.state;
        let report = runner::evaluate_fresh(
            self.env.as_mut(),
            agent,
            st.settings.episodes,
            self.seed,
            st.max_steps,
        )
        .map_err(CliError::from)?;
        Ok(Row {
            steps,
            success: report.success_rate,
            violation: report.violation_rate.unwrap_or(0.0),
            collision: report.collision_rate.unwrap_or(0.0),
            timeout: report.timeout_rate,
        })
    }

    /// Whether `row` beats the best scheduled validation (the later one on a tie).
    fn beats_best(&self, row: &Row) -> bool {
        self.state
            .best
            .is_none_or(|b| row.success >= self.state.rows[b].success)
    }

    fn save_into(agent: &dyn Agent, dir: &Path) -> Result<(), CliError> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        if agent.save_policy(dir).map_err(CliError::from)? {
            return Ok(());
        }
        Err(CliError::input(anyhow::anyhow!(
            "validation: agent {} cannot keep its networks for model selection; set \
             validation.every = 0",
            agent.name()
        )))
    }

    fn validate(&mut self, agent: &mut dyn Agent, steps: u64) -> Result<Row, CliError> {
        let row = self.run(agent, steps)?;
        if self.beats_best(&row) {
            Self::save_into(agent, &self.dir.join(BEST_DIR))?;
            self.state.best = Some(self.state.rows.len());
        }
        self.state.rows.push(row);
        self.write()?;
        Ok(row)
    }

    /// Before training continues in a resumed run: undoes [`Selector::select`] (the final
    /// networks go back into `agent`, and the final validation is forgotten), so that the
    /// continued run trains and validates as one run of the longer budget would.
    pub fn unselect(&mut self, agent: &mut dyn Agent) -> Result<(), CliError> {
        if self.state.restored {
            agent
                .load_policy(&self.dir.join(LAST_DIR))
                .map_err(CliError::from)?;
        }
        self.state.last = None;
        self.state.restored = false;
        self.write()
    }

    /// After training: validates the final agent (unless a scheduled validation just did),
    /// and puts the best networks seen back into `agent` unless the final ones score at
    /// least as well. Returns the row the evaluated agent was selected on.
    pub fn select(&mut self, agent: &mut dyn Agent, steps: u64) -> Result<Row, CliError> {
        let scheduled = self.state.rows.last().is_some_and(|r| r.steps == steps);
        if !scheduled && self.state.last.is_none_or(|r| r.steps != steps) {
            let row = self.run(agent, steps)?;
            self.state.last = Some(row);
        }
        let keep_final = match self.state.last {
            Some(last) if !scheduled => self.beats_best(&last).then_some(last),
            _ => None,
        };
        if let Some(last) = keep_final {
            self.write()?;
            return Ok(last);
        }
        let b = self
            .state
            .best
            .context("validation: no validation was kept")?;
        if !self.state.restored {
            Self::save_into(agent, &self.dir.join(LAST_DIR))?;
            self.state.restored = true;
            self.write()?;
        }
        agent
            .load_policy(&self.dir.join(BEST_DIR))
            .map_err(CliError::from)?;
        Ok(self.state.rows[b])
    }

    /// Every validation so far, in step order (the final agent's last).
    pub fn rows(&self) -> Vec<Row> {
        self.state.all()
    }

    /// `validation.json` and `validation.csv`, atomically.
    fn write(&self) -> Result<(), CliError> {
        use std::fmt::Write as _;
        let json = serde_json::to_string_pretty(&self.state).map_err(anyhow::Error::from)?;
        super::write(&self.dir, STATE_FILE, json.as_bytes())?;
        let mut csv = String::from("steps,success,violation,collision,timeout\n");
        for r in self.state.all() {
            let _ = writeln!(
                csv,
                "{},{:.4},{:.4},{:.4},{:.4}",
                r.steps, r.success, r.violation, r.collision, r.timeout
            );
        }
        super::write(&self.dir, "validation.csv", csv.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use navrl_agents::{AgentError, TrainStats, Transition};
    use navrl_env::testing::Corridor;
    use navrl_env::wrappers::TimeLimit;

    /// A policy of one switch: walk to the corridor's end, or away from it; `snapshots`
    /// false makes it an agent that keeps no policy snapshots.
    struct Dial {
        toward: bool,
        snapshots: bool,
    }

    impl Agent for Dial {
        fn name(&self) -> &'static str {
            "dial"
        }
        fn act(&mut self, _: &navrl_env::Obs, _: bool) -> navrl_env::Action {
            navrl_env::Action::Discrete(usize::from(self.toward))
        }
        fn observe(&mut self, _: &Transition<'_>) -> Result<Option<TrainStats>, AgentError> {
            Ok(None)
        }
        fn save(&self, _: &Path) -> Result<(), AgentError> {
            Ok(())
        }
        fn load(&mut self, _: &Path) -> Result<(), AgentError> {
            Ok(())
        }
        fn save_policy(&self, dir: &Path) -> Result<bool, AgentError> {
            if !self.snapshots {
                return Ok(false);
            }
            std::fs::write(dir.join("dial"), if self.toward { "1" } else { "0" })?;
            Ok(true)
        }
        fn load_policy(&mut self, dir: &Path) -> Result<(), AgentError> {
            self.toward = std::fs::read_to_string(dir.join("dial"))? == "1";
            Ok(())
        }
    }

    fn selector(dir: &Path, resume: bool) -> Selector {
        let settings = MissionValidation {
            every: 100,
            episodes: 3,
        };
        let env = Box::new(TimeLimit::new(Corridor::new(4), 10));
        Selector::new(&settings, env, 10, 1, dir, resume)
            .unwrap()
            .unwrap()
    }

    #[test]
    fn the_best_validation_is_evaluated_and_training_goes_on_from_the_last() {
        let dir = std::env::temp_dir().join(format!("navrl-msel-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut s = selector(&dir, false);
        let mut agent = Dial {
            toward: false,
            snapshots: true,
        };
        assert_eq!(s.next_at(), 100);
        assert!(s.maybe_validate(&mut agent, 99).unwrap().is_none());
        assert_eq!(
            s.maybe_validate(&mut agent, 104).unwrap().unwrap().success,
            0.0
        );
        assert_eq!(s.next_at(), 200);
        agent.toward = true;
        assert_eq!(
            s.maybe_validate(&mut agent, 230).unwrap().unwrap().success,
            1.0
        );
        assert_eq!(s.next_at(), 300);
        // Learning went wrong after the best validation: the best comes back.
        agent.toward = false;
        let row = s.select(&mut agent, 270).unwrap();
        assert_eq!((row.steps, row.success), (230, 1.0));
        assert!(agent.toward);
        let csv = std::fs::read_to_string(dir.join("validation.csv")).unwrap();
        assert_eq!(csv.lines().count(), 4, "{csv}");
        // Training goes on from the final agent (as the resumed run's checkpoint holds the
        // selected one), without the final validation, which no longer run would have made.
        let mut s = selector(&dir, true);
        s.unselect(&mut agent).unwrap();
        assert!(!agent.toward);
        assert_eq!(s.next_at(), 300);
        let csv = std::fs::read_to_string(dir.join("validation.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3, "{csv}");
        // A final agent as good as the best is kept as it is (the later one on a tie).
        agent.toward = true;
        let row = s.select(&mut agent, 290).unwrap();
        assert_eq!(row.steps, 290);
        assert!(resumable(&dir, &s.state.settings, 10));
        assert!(!resumable(&dir, &MissionValidation::default(), 10));
        assert!(!resumable(&dir, &s.state.settings, 11));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn an_agent_without_snapshots_is_a_clear_error() {
        let dir = std::env::temp_dir().join(format!("navrl-msel-plain-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let e = selector(&dir, false)
            .maybe_validate(
                &mut Dial {
                    toward: true,
                    snapshots: false,
                },
                100,
            )
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("dial") && e.contains("validation.every = 0"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
