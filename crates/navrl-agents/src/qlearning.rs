//! Tabular Q-learning and SARSA over discretised features × joint automaton state.
//!
//! # Algorithm
//! Watkins' Q-learning (Watkins & Dayan, *Q-learning*, Machine Learning 8, 1992; Sutton &
//! Barto, *Reinforcement Learning*, 2nd ed., §6.5) with an ε-greedy behaviour policy:
//!
//! ```text
//! Q(s, a) ← Q(s, a) + α [ r + γ · max_a' Q(s', a') − Q(s, a) ]     (Q-learning, off-policy)
//! Q(s, a) ← Q(s, a) + α [ r + γ · Q(s', a')        − Q(s, a) ]     (SARSA, on-policy, §6.4)
//! ```
//!
//! The bootstrap term is dropped when the transition *terminated* and kept when it was only
//! *truncated* by a time limit (the MDP did not end there). For SARSA, `a'` is the action
//! the behaviour policy really takes next: it is drawn in [`Agent::observe`] and handed back
//! by the next exploring [`Agent::act`] on the same state.
//!
//! # The table
//! A state is the tuple (feature bins, joint automaton state). Each feature dimension `i` is
//! cut into `bins[i]` equal intervals of its box bounds `[low, high]`:
//! `bin = floor((x − low) / (high − low) · bins)`, clamped to `0..bins`. With
//! [`Bins::Auto`] a dimension whose bounds are integers at most 256 apart gets one bin per
//! integer (`high − low + 1`: exactly one per grid cell), any other dimension 10 bins. The joint
//! automaton state is [`ObsSpace::joint_automaton_index`]. The table is dense:
//! `Π bins · Π automaton states · actions` `f64` values.
//!
//! # Cost and limits
//! `act` and `observe` are O(dim + actions). Memory grows with the product of the bin counts,
//! so the table is capped at [`MAX_TABLE_ENTRIES`] entries: fine for grid Sapientino (an 8×4
//! map with a 4-state automaton has 768 entries), hopeless for the continuous command set
//! with fine bins (use PPO or DQN there). Feature bounds must be finite; actions discrete.
//!
//! # Exploration
//! ε follows a [`Linear`] schedule counted in episodes or in steps ([`DecayUnit`]). Greedy
//! choices break ties by the lowest action index, so greedy evaluation is deterministic.
//!
//! # Checkpoints
//! [`Agent::save`] writes `qlearning.json` (configuration, spaces, counters, the table and the
//! random generator's state) atomically; [`Agent::load`] checks that the spaces and the table
//! shape match before replacing anything.
//!
//! ```
//! use navrl_agents::{Agent, driver::run_episode, qlearning::{QLearning, QLearningConfig}};
//! use navrl_env::{Env, testing::Corridor, wrappers::TimeLimit};
//! let mut env = TimeLimit::new(Corridor::new(6), 50);
//! let cfg = QLearningConfig::default();
//! let mut agent = QLearning::new(cfg, &env.observation_space(), &env.action_space(), 1).unwrap();
//! for _ in 0..200 {
//!     run_episode(&mut env, &mut agent, None, true, 50, |_, _| {}, |_| {}).unwrap();
//! }
//! let greedy = run_episode(&mut env, &mut agent, None, false, 50, |_, _| {}, |_| {}).unwrap();
//! assert_eq!(greedy.length, 5);
//! ```

use crate::schedule::Linear;
use crate::{Agent, AgentError, TrainStats, Transition};
use navrl_env::{Action, Obs, ObsSpace, Space};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The largest table [`QLearning::new`] accepts, in `f64` entries (64 million: 512 MiB).
pub const MAX_TABLE_ENTRIES: usize = 1 << 26;

/// The name of the file [`Agent::save`] writes in the checkpoint folder.
pub const CHECKPOINT_FILE: &str = "qlearning.json";

const FORMAT_VERSION: u32 = 1;

/// Which temporal-difference target to learn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Off-policy Q-learning: bootstrap from `max_a' Q(s', a')`.
    #[default]
    QLearning,
    /// On-policy SARSA: bootstrap from `Q(s', a')` for the action really taken next.
    Sarsa,
}

/// What the exploration schedule counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DecayUnit {
    /// Training episodes finished.
    #[default]
    Episodes,
    /// Training steps taken.
    Steps,
}

/// How to cut feature dimensions into bins.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Bins {
    /// One bin per integer for integer bounds at most 256 apart, else 10 bins.
    #[default]
    Auto,
    /// The same number of bins in every dimension.
    Uniform(usize),
    /// One count per feature dimension.
    PerDimension(Vec<usize>),
}

/// Hyperparameters of [`QLearning`]. The defaults learn the grid Sapientino tasks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QLearningConfig {
    /// Q-learning or SARSA. Default Q-learning.
    pub method: Method,
    /// Step size α in (0, 1]. Default 0.1.
    pub learning_rate: f64,
    /// Discount γ in [0, 1]. Default 0.99.
    pub discount: f64,
    /// The exploration rate ε. Default 1.0 → 0.05 over 500 units.
    pub epsilon: Linear,
    /// What the ε schedule counts. Default episodes.
    pub decay_unit: DecayUnit,
    /// Feature discretisation. Default [`Bins::Auto`].
    pub bins: Bins,
    /// Initial value of every table entry. Default 0.
    pub initial_value: f64,
}

impl Default for QLearningConfig {
    fn default() -> Self {
        Self {
            method: Method::QLearning,
            learning_rate: 0.1,
            discount: 0.99,
            epsilon: Linear {
                initial: 1.0,
                final_value: 0.05,
                duration: 500,
            },
            decay_unit: DecayUnit::Episodes,
            bins: Bins::Auto,
            initial_value: 0.0,
        }
    }
}

/// A tabular Q-learning (or SARSA) agent; see the [module docs](self).
#[derive(Debug, Clone)]
pub struct QLearning {
    cfg: QLearningConfig,
    obs_space: ObsSpace,
    n_actions: usize,
    /// Bins per feature dimension, resolved from [`Bins`].
    bins: Vec<usize>,
    /// Feature states (product of `bins`); the automaton state is the slower index.
    n_feature_states: usize,
    /// `Q[(automaton · n_feature_states + feature_state) · n_actions + action]`.
    table: Vec<f64>,
    rng: ChaCha8Rng,
    steps: u64,
    episodes: u64,
    /// SARSA only: the next action already drawn for state `.0`, to be returned by `act`.
    pending: Option<(usize, usize)>,
}

/// What [`Agent::save`] writes (and `load` reads).
#[derive(Serialize, Deserialize)]
struct Saved {
    format: u32,
    config: QLearningConfig,
    obs_space: ObsSpace,
    n_actions: usize,
    bins: Vec<usize>,
    steps: u64,
    episodes: u64,
    pending: Option<(usize, usize)>,
    rng: ChaCha8Rng,
    table: Vec<f64>,
}

fn resolve_bins(bins: &Bins, obs: &ObsSpace) -> Result<Vec<usize>, AgentError> {
    let dim = obs.features.dim();
    let auto = |low: f32, high: f32| {
        let range = f64::from(high) - f64::from(low);
        if low.fract() == 0.0 && high.fract() == 0.0 && range <= 256.0 {
            range as usize + 1
        } else {
            10
        }
    };
    let out: Vec<usize> = match bins {
        Bins::Auto => obs
            .features
            .low
            .iter()
            .zip(&obs.features.high)
            .map(|(l, h)| auto(*l, *h))
            .collect(),
        Bins::Uniform(n) => vec![*n; dim],
        Bins::PerDimension(v) => {
            if v.len() != dim {
                return Err(AgentError::UnsupportedSpace(format!(
                    "bins lists {} counts but the features have {dim} dimensions",
                    v.len()
                )));
            }
            v.clone()
        }
    };
    if out.contains(&0) {
        return Err(AgentError::UnsupportedSpace(
            "a bin count of 0 (every dimension needs at least one bin)".into(),
        ));
    }
    Ok(out)
}

impl QLearning {
    /// Builds an agent for these spaces. Fails when the action space is not discrete, a
    /// feature bound is infinite, the hyperparameters are out of range, or the table would
    /// exceed [`MAX_TABLE_ENTRIES`].
    pub fn new(
        cfg: QLearningConfig,
        obs_space: &ObsSpace,
        action_space: &Space,
        seed: u64,
    ) -> Result<Self, AgentError> {
        let Space::Discrete { n: n_actions } = *action_space else {
            return Err(AgentError::UnsupportedSpace(format!(
                "tabular Q-learning needs discrete actions, got {}",
                action_space.describe()
            )));
        };
        if n_actions == 0 {
            return Err(AgentError::UnsupportedSpace("no actions".into()));
        }
        if !obs_space.features.is_bounded() {
            return Err(AgentError::UnsupportedSpace(
                "tabular Q-learning needs finite feature bounds to cut them into bins".into(),
            ));
        }
        if !(cfg.learning_rate > 0.0 && cfg.learning_rate <= 1.0) {
            return Err(AgentError::UnsupportedSpace(format!(
                "learning_rate must be in (0, 1], got {}",
                cfg.learning_rate
            )));
        }
        if !(0.0..=1.0).contains(&cfg.discount) {
            return Err(AgentError::UnsupportedSpace(format!(
                "discount must be in [0, 1], got {}",
                cfg.discount
            )));
        }
        let eps_ok = |e: f64| (0.0..=1.0).contains(&e);
        if !eps_ok(cfg.epsilon.initial) || !eps_ok(cfg.epsilon.final_value) {
            return Err(AgentError::UnsupportedSpace(
                "epsilon values must lie in [0, 1]".into(),
            ));
        }
        let bins = resolve_bins(&cfg.bins, obs_space)?;
        let too_big = || {
            AgentError::UnsupportedSpace(format!(
                "the Q-table would exceed {MAX_TABLE_ENTRIES} entries (bins {bins:?}, automata \
                 {:?}, {n_actions} actions): use fewer bins or a deep agent",
                obs_space.automata
            ))
        };
        let n_feature_states = bins
            .iter()
            .try_fold(1usize, |acc, b| acc.checked_mul(*b))
            .ok_or_else(too_big)?;
        let entries = n_feature_states
            .checked_mul(obs_space.joint_automaton_states().max(1))
            .and_then(|v| v.checked_mul(n_actions))
            .filter(|v| *v <= MAX_TABLE_ENTRIES)
            .ok_or_else(too_big)?;
        Ok(Self {
            table: vec![cfg.initial_value; entries],
            cfg,
            obs_space: obs_space.clone(),
            n_actions,
            bins,
            n_feature_states,
            rng: ChaCha8Rng::seed_from_u64(seed),
            steps: 0,
            episodes: 0,
            pending: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &QLearningConfig {
        &self.cfg
    }

    /// The resolved bin count of each feature dimension.
    pub fn bins(&self) -> &[usize] {
        &self.bins
    }

    /// The number of table rows (discretised states × joint automaton states).
    pub fn n_states(&self) -> usize {
        self.table.len() / self.n_actions
    }

    /// Training steps observed so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Training episodes finished so far.
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// The current exploration rate.
    pub fn epsilon(&self) -> f64 {
        let t = match self.cfg.decay_unit {
            DecayUnit::Episodes => self.episodes,
            DecayUnit::Steps => self.steps,
        };
        self.cfg.epsilon.value(t)
    }

    /// The table row of `obs`: its feature bins and joint automaton state.
    pub fn state_index(&self, obs: &Obs) -> usize {
        let f = &self.obs_space.features;
        let mut idx = 0usize;
        for (i, &b) in self.bins.iter().enumerate() {
            let x = obs.features.get(i).copied().unwrap_or(f.low[i]);
            let (low, high) = (f64::from(f.low[i]), f64::from(f.high[i]));
            let bin = if high > low {
                let u = (f64::from(x) - low) / (high - low);
                ((u * b as f64).floor().max(0.0) as usize).min(b - 1)
            } else {
                0
            };
            idx = idx * b + bin;
        }
        let q = if self.obs_space.automata.is_empty() {
            0
        } else {
            self.obs_space.joint_automaton_index(obs)
        };
        q * self.n_feature_states + idx
    }

    /// The action values of table row `state`.
    pub fn values(&self, state: usize) -> &[f64] {
        &self.table[state * self.n_actions..(state + 1) * self.n_actions]
    }

    fn greedy(&self, state: usize) -> usize {
        let row = self.values(state);
        let mut best = 0;
        for (a, v) in row.iter().enumerate().skip(1) {
            if *v > row[best] {
                best = a;
            }
        }
        best
    }

    fn explore(&mut self, state: usize) -> usize {
        if self.rng.random::<f64>() < self.epsilon() {
            self.rng.random_range(0..self.n_actions)
        } else {
            self.greedy(state)
        }
    }
}

impl Agent for QLearning {
    fn name(&self) -> &'static str {
        match self.cfg.method {
            Method::QLearning => "qlearning",
            Method::Sarsa => "sarsa",
        }
    }

    fn act(&mut self, obs: &Obs, explore: bool) -> Action {
        let s = self.state_index(obs);
        if !explore {
            return Action::Discrete(self.greedy(s));
        }
        match self.pending.take() {
            Some((ps, pa)) if ps == s => Action::Discrete(pa),
            _ => Action::Discrete(self.explore(s)),
        }
    }

    fn observe(&mut self, t: &Transition<'_>) -> Result<Option<TrainStats>, AgentError> {
        let Some(a) = t.action.as_discrete().filter(|a| *a < self.n_actions) else {
            return Err(AgentError::UnsupportedSpace(format!(
                "action {:?} is not one of {} discrete actions",
                t.action, self.n_actions
            )));
        };
        if !t.reward.is_finite() {
            return Err(AgentError::NonFinite {
                what: "reward".into(),
                step: self.steps,
            });
        }
        let s = self.state_index(t.obs);
        let s2 = self.state_index(t.next_obs);
        let done = t.terminated || t.truncated;
        let bootstrap = if t.terminated {
            0.0
        } else {
            match self.cfg.method {
                Method::QLearning => self.values(s2)[self.greedy(s2)],
                Method::Sarsa => {
                    // A truncated episode has no next action: bootstrap from the greedy value.
                    let a2 = if done {
                        self.greedy(s2)
                    } else {
                        let a2 = self.explore(s2);
                        self.pending = Some((s2, a2));
                        a2
                    };
                    self.values(s2)[a2]
                }
            }
        };
        let target = t.reward + self.cfg.discount * bootstrap;
        let q = &mut self.table[s * self.n_actions + a];
        let td = target - *q;
        *q += self.cfg.learning_rate * td;
        self.steps += 1;
        if done {
            self.pending = None;
        }
        Ok(Some(TrainStats {
            values: vec![("td_error", td)],
        }))
    }

    fn end_episode(&mut self) {
        self.episodes += 1;
        self.pending = None;
    }

    fn schedules(&self) -> Vec<(&'static str, f64)> {
        vec![("epsilon", self.epsilon())]
    }

    fn save(&self, dir: &Path) -> Result<(), AgentError> {
        let saved = Saved {
            format: FORMAT_VERSION,
            config: self.cfg.clone(),
            obs_space: self.obs_space.clone(),
            n_actions: self.n_actions,
            bins: self.bins.clone(),
            steps: self.steps,
            episodes: self.episodes,
            pending: self.pending,
            rng: self.rng.clone(),
            table: self.table.clone(),
        };
        let path = dir.join(CHECKPOINT_FILE);
        let text = serde_json::to_string(&saved).map_err(|e| AgentError::Checkpoint {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        let tmp = dir.join(format!(".{CHECKPOINT_FILE}.tmp-{}", std::process::id()));
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, &path)?;
        Ok(())
    }

    fn load(&mut self, dir: &Path) -> Result<(), AgentError> {
        let path = dir.join(CHECKPOINT_FILE);
        let err = |message: String| AgentError::Checkpoint {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(&path).map_err(|e| err(e.to_string()))?;
        let saved: Saved = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
        if saved.format != FORMAT_VERSION {
            return Err(err(format!(
                "format {} (this navrl reads {FORMAT_VERSION})",
                saved.format
            )));
        }
        if saved.obs_space != self.obs_space {
            return Err(err(format!(
                "saved for observation space {:?} but the environment has {:?}",
                saved.obs_space, self.obs_space
            )));
        }
        if saved.n_actions != self.n_actions || saved.bins != self.bins {
            return Err(err(format!(
                "saved for {} actions and bins {:?}, this agent has {} actions and bins {:?}",
                saved.n_actions, saved.bins, self.n_actions, self.bins
            )));
        }
        if saved.table.len() != self.table.len() || saved.table.iter().any(|v| !v.is_finite()) {
            return Err(err(
                "the table has the wrong size or non-finite values".into()
            ));
        }
        if saved
            .pending
            .is_some_and(|(s, a)| s >= self.n_states() || a >= self.n_actions)
        {
            return Err(err("pending action out of range".into()));
        }
        self.cfg = saved.config;
        self.steps = saved.steps;
        self.episodes = saved.episodes;
        self.pending = saved.pending;
        self.rng = saved.rng;
        self.table = saved.table;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::run_episode;
    use navrl_env::testing::Corridor;
    use navrl_env::wrappers::TimeLimit;
    use navrl_env::{BoxSpace, Env};

    fn train(method: Method, seed: u64, episodes: usize) -> (QLearning, TimeLimit<Corridor>) {
        let mut env = TimeLimit::new(Corridor::new(8), 60);
        let cfg = QLearningConfig {
            method,
            epsilon: Linear {
                initial: 1.0,
                final_value: 0.05,
                duration: 150,
            },
            ..QLearningConfig::default()
        };
        let mut agent =
            QLearning::new(cfg, &env.observation_space(), &env.action_space(), seed).unwrap();
        for _ in 0..episodes {
            run_episode(&mut env, &mut agent, None, true, 60, |_, _| {}, |_| {}).unwrap();
        }
        (agent, env)
    }

    #[test]
    fn qlearning_and_sarsa_learn_the_corridor() {
        for method in [Method::QLearning, Method::Sarsa] {
            let (mut agent, mut env) = train(method, 3, 300);
            let s = run_episode(&mut env, &mut agent, None, false, 60, |_, _| {}, |_| {}).unwrap();
            assert_eq!(s.length, 7, "{method:?} did not learn the shortest path");
            assert_eq!(s.success, Some(true));
        }
    }

    #[test]
    fn truncation_bootstraps_and_termination_does_not() {
        let space = ObsSpace::features(BoxSpace::uniform(1, 0.0, 1.0));
        let cfg = QLearningConfig {
            learning_rate: 1.0,
            discount: 0.5,
            initial_value: 2.0,
            ..QLearningConfig::default()
        };
        let mut agent = QLearning::new(cfg, &space, &Space::Discrete { n: 1 }, 0).unwrap();
        let (o0, o1) = (Obs::features(vec![0.0]), Obs::features(vec![1.0]));
        let mk = |terminated, truncated| Transition {
            obs: &o0,
            action: &Action::Discrete(0),
            reward: 1.0,
            next_obs: &o1,
            terminated,
            truncated,
            counterfactuals: &[],
        };
        agent.observe(&mk(false, true)).unwrap();
        assert_eq!(agent.values(agent.state_index(&o0))[0], 1.0 + 0.5 * 2.0);
        agent.observe(&mk(true, false)).unwrap();
        assert_eq!(agent.values(agent.state_index(&o0))[0], 1.0);
    }

    #[test]
    fn auto_bins_give_one_bin_per_grid_cell() {
        let space = ObsSpace {
            features: BoxSpace::new(vec![0.0, 0.0, -1.0], vec![7.0, 3.0, 1.0]),
            automata: vec![4],
        };
        let agent = QLearning::new(
            QLearningConfig::default(),
            &space,
            &Space::Discrete { n: 6 },
            0,
        )
        .unwrap();
        assert_eq!(agent.bins(), &[8, 4, 3]);
        assert_eq!(agent.n_states(), 8 * 4 * 3 * 4);
        let mut seen = std::collections::BTreeSet::new();
        for x in 0..8 {
            for y in 0..4 {
                seen.insert(agent.state_index(&Obs {
                    features: vec![x as f32, y as f32, 0.0],
                    automata: vec![2],
                }));
            }
        }
        assert_eq!(seen.len(), 32);
    }

    #[test]
    fn rejects_continuous_actions_unbounded_features_and_huge_tables() {
        let bounded = ObsSpace::features(BoxSpace::uniform(2, 0.0, 1.0));
        let cont = Space::Box(BoxSpace::uniform(1, -1.0, 1.0));
        let d = Space::Discrete { n: 2 };
        assert!(QLearning::new(QLearningConfig::default(), &bounded, &cont, 0).is_err());
        let unbounded = ObsSpace::features(BoxSpace::uniform(1, 0.0, f32::INFINITY));
        assert!(QLearning::new(QLearningConfig::default(), &unbounded, &d, 0).is_err());
        let cfg = QLearningConfig {
            bins: Bins::Uniform(100_000),
            ..QLearningConfig::default()
        };
        assert!(QLearning::new(cfg, &bounded, &d, 0).is_err());
    }

    #[test]
    fn save_load_round_trip_continues_identically() {
        let dir = std::env::temp_dir().join(format!("navrl-ql-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (mut a, mut env) = train(Method::Sarsa, 9, 40);
        a.save(&dir).unwrap();
        let mut b = QLearning::new(
            a.config().clone(),
            &env.observation_space(),
            &env.action_space(),
            0,
        )
        .unwrap();
        b.load(&dir).unwrap();
        let mut env2 = env.clone();
        for _ in 0..20 {
            let ra = run_episode(&mut env, &mut a, None, true, 60, |_, _| {}, |_| {}).unwrap();
            let rb = run_episode(&mut env2, &mut b, None, true, 60, |_, _| {}, |_| {}).unwrap();
            assert_eq!(ra, rb);
        }
        assert_eq!(a.table, b.table);
        std::fs::write(dir.join(CHECKPOINT_FILE), "{not json").unwrap();
        assert!(matches!(b.load(&dir), Err(AgentError::Checkpoint { .. })));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
