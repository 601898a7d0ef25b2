//! # navrl-agents: learners
//!
//! Agents see environments only through `navrl-env`'s traits and spaces; no agent names an
//! environment. Every agent implements [`Agent`]: the runner calls [`Agent::act`] to choose an
//! action and [`Agent::observe`] with the resulting [`Transition`]; the agent decides when to
//! learn (every step for Q-learning and DQN, every rollout for PPO).
//!
//! | module | what it holds |
//! |---|---|
//! | [`driver`] | [`driver::run_episode`], the episode loop shared by runners, evaluations and tests |
//! | [`schedule`] | linear schedules over steps or episodes (ε, learning rate) |
//! | [`qlearning`] | tabular Q-learning and SARSA over discretised features × automaton state |
//! | [`nn`] | hand-written MLPs (linear, tanh, ReLU, automaton mask, joined input), Adam, clipping |
//! | [`dist`] | categorical and diagonal-Gaussian action distributions with their gradients |
//! | [`network`] | [`network::NetworkKind`]: the four automaton-aware network variants |
//! | [`greedy`] | [`greedy::GreedyPolicy`]: what a deterministic `act` computes, for export |
//! | [`checkpoint`] | atomic writes, `safetensors` tensor files, JSON state files |
//! | [`ppo`] | PPO (clipped or adaptive-KL), discrete and diagonal-Gaussian policies |
//! | [`ddpg`] | DDPG and TD3 (one code path with switches) for box actions, Gaussian or OU noise |
//! | [`dqn`] | Double DQN with replay, target sync or Polyak averaging, CRM |
#![deny(missing_docs)]

pub mod checkpoint;
pub mod ddpg;
pub mod dist;
pub mod dqn;
pub mod driver;
pub mod greedy;
pub mod network;
pub mod nn;
pub mod ppo;
pub mod qlearning;
pub mod schedule;

#[cfg(test)]
mod test_envs;

use navrl_env::env::Counterfactual;
use navrl_env::{Action, Obs};
use std::path::Path;

/// One step of experience, as the runner hands it to [`Agent::observe`].
#[derive(Debug, Clone, Copy)]
pub struct Transition<'a> {
    /// The observation the action was chosen from.
    pub obs: &'a Obs,
    /// The action taken (as returned by the last [`Agent::act`] with `explore = true`).
    pub action: &'a Action,
    /// The reward received.
    pub reward: f64,
    /// The observation after the step (the real final one when the episode ended).
    pub next_obs: &'a Obs,
    /// The MDP ended: no bootstrapping from `next_obs`.
    pub terminated: bool,
    /// The episode was cut by a time limit: bootstrap from `next_obs`.
    pub truncated: bool,
    /// Counterfactual automaton transitions for the same features (empty unless the
    /// temporal-goal wrapper was asked for them). Agents that do not use them ignore them.
    pub counterfactuals: &'a [Counterfactual],
}

/// Scalars an agent reports after learning (losses, KL, ...), by fixed metric names.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrainStats {
    /// `(name, value)` pairs, in a fixed order per agent.
    pub values: Vec<(&'static str, f64)>,
}

/// Why an agent failed.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// A loss, gradient or parameter became NaN or infinite.
    #[error("non-finite {what} at global step {step}")]
    NonFinite {
        /// What went non-finite (e.g. "critic loss").
        what: String,
        /// The agent's global step when it happened.
        step: u64,
    },
    /// The agent cannot work with the environment's spaces.
    #[error("unsupported space: {0}")]
    UnsupportedSpace(String),
    /// Reading or writing a checkpoint failed.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file concerned.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// An I/O error.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A configuration value is out of its range.
    #[error("invalid agent configuration: {field}: {message}")]
    InvalidConfig {
        /// The offending field, e.g. `"batch_size"`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
}

/// A learning agent.
pub trait Agent {
    /// A short name, e.g. `"qlearning"` or `"ppo"`.
    fn name(&self) -> &'static str;

    /// Chooses an action for `obs`. With `explore = false` the agent acts greedily
    /// (deterministically) and must not change its learning state.
    fn act(&mut self, obs: &Obs, explore: bool) -> Action;

    /// Receives the outcome of the last exploring action. Returns statistics when it learned.
    fn observe(&mut self, t: &Transition<'_>) -> Result<Option<TrainStats>, AgentError>;

    /// Called by the runner when a training episode ends (for per-episode schedules).
    fn end_episode(&mut self) {}

    /// Current values of schedules worth logging, e.g. `[("epsilon", 0.1), ("lr", 1e-3)]`.
    fn schedules(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }

    /// Writes everything needed to continue training into the folder `dir` (which exists).
    fn save(&self, dir: &Path) -> Result<(), AgentError>;

    /// Restores the state written by [`Agent::save`] into an agent built with the same
    /// configuration and spaces.
    fn load(&mut self, dir: &Path) -> Result<(), AgentError>;

    /// Writes only the networks (with their optimiser state) into the folder `dir`, without
    /// the replay memory, counters or generator: what model selection keeps of the best agent
    /// seen during training, as Stable-Baselines3's `EvalCallback` keeps `best_model`.
    /// Returns `false`, writing nothing, for agents that do not support it.
    fn save_policy(&self, _dir: &Path) -> Result<bool, AgentError> {
        Ok(false)
    }

    /// Puts networks written by [`Agent::save_policy`] back into this agent (built with the
    /// same configuration and spaces), leaving its replay memory, counters and generator as
    /// they are.
    fn load_policy(&mut self, dir: &Path) -> Result<(), AgentError> {
        Err(AgentError::Checkpoint {
            path: dir.display().to_string(),
            message: format!("agent {} keeps no policy snapshots", self.name()),
        })
    }

    /// The network and head behind `act(obs, false)`, for exporting the policy; `None` for
    /// agents without a network (tabular ones).
    fn greedy_policy(&self) -> Option<greedy::GreedyPolicy<'_>> {
        None
    }
}
