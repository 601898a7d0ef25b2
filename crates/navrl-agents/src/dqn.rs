//! # Double DQN (van Hasselt, Guez & Silver, 2016, arXiv:1509.06461) with counterfactual
//! experience for reward machines (Toro Icarte et al., JAIR 2022)
//!
//! One file, top to bottom: hyperparameters, replay memory, acting, the update.
//!
//! **The target rule.** Neither SB3 nor CleanRL implements Double DQN (both take the maximum
//! over the target network). Here, for a batch of transitions `(s, a, r, s', terminated)`:
//!
//! ```text
//! a*  = argmax_a' Q_online(s', a')                      (the online network picks)
//! y   = r + γ · (1 − terminated) · Q_target(s', a*)     (the target network scores)
//! L   = mean Huber(Q_online(s, a) − y)                  (δ = 1, PyTorch's smooth_l1_loss)
//! ```
//!
//! With `double = false` the target is `r + γ(1 − terminated)·max_a' Q_target(s', a')`, SB3's
//! DQN. `terminated` is the MDP's end only: a truncated transition is stored with its real
//! final observation and bootstraps.
//!
//! **Around it.** A replay memory of `buffer_size` transitions (a ring, uniform sampling with
//! replacement, as SB3); `learning_starts` steps of uniformly random actions first; then,
//! every `train_freq` steps, `gradient_steps` updates on minibatches of `batch_size`, each
//! with global gradient-norm clipping (`max_grad_norm`) and Adam. Every
//! `target_update_interval` updates the target network moves to
//! `τ·online + (1−τ)·target` (τ = 1: a hard copy; the report's `target_sync_frequency` and
//! `target_update_weights`); with `target_update_unit = "steps"` the interval counts
//! environment steps instead, as SB3's does. ε and the learning rate follow linear schedules
//! ([`Linear`]) counted in steps or episodes ([`DecayUnit`]), the report's Listing 3.
//!
//! **CRM.** With `crm = true`, each real transition is also stored once for every
//! counterfactual automaton state in [`Transition::counterfactuals`] (same features and
//! action; that state's successor, reward and termination), skipping the one equal to the
//! real state. This is what made reward machines learn orders of magnitude faster in Toro
//! Icarte et al.'s experiments; it multiplies the memory's fill rate by the number of
//! joint automaton states.
//!
//! **Metrics** ([`TrainStats`], after each learning step, in this order): `loss`, `q_mean`,
//! `grad_norm`, `epsilon`, `learning_rate`, `updates`.
//!
//! **Cost.** Acting: one forward pass (batch 1). Each update: three batched forward passes
//! (online on s' for Double DQN's argmax, target on s', online on s) and one backward pass.
//!
//! **Limits.** Discrete actions only (box spaces are refused); no prioritised replay, no
//! n-step returns, no dueling heads.
//!
//! ```
//! use navrl_agents::{Agent, driver::run_episode, dqn::{Dqn, DqnConfig}};
//! use navrl_env::{Env, classic::CartPole};
//! let mut env = CartPole::v1();
//! let mut agent = Dqn::new(DqnConfig::default(), &env.observation_space(), &env.action_space(), 1).unwrap();
//! let s = run_episode(&mut env, &mut agent, Some(1), true, 500, |_, _| {}, |_| {}).unwrap();
//! assert!(s.length >= 8);
//! ```

use crate::checkpoint::{
    Identity, TensorFile, TensorWriter, check_identity, read_json, space_text, write_json,
};
use crate::dist::argmax;
use crate::network::{AutoNet, AutoWorkspace, MaskInit, NetworkKind, joint_state};
use crate::nn::{Activation, AdamConfig};
use crate::qlearning::DecayUnit;
use crate::schedule::Linear;
use crate::{Agent, AgentError, TrainStats, Transition};
use navrl_env::{Action, Obs, ObsSpace, Space};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Double DQN's hyperparameters. Defaults follow SB3 2.x's `DQN` where it has the
/// parameter, except three: Double DQN's target (`double`), ε annealed over a fixed 100,000
/// steps (SB3: `exploration_fraction` 0.1 of the run's `total_timesteps`) and the target
/// moved every 2,500 updates (SB3: every 10,000 environment steps). [`DqnConfig::sb3`] is
/// SB3's `DQN("MlpPolicy")` exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DqnConfig {
    /// Learning rate schedule, counted in `decay_unit`. Default constant 1e-4 (SB3).
    pub learning_rate: Linear,
    /// Exploration rate ε, counted in `decay_unit`. Default 1.0 → 0.05 over 100,000 steps
    /// (SB3's `exploration_fraction` 0.1 of a million steps).
    pub epsilon: Linear,
    /// What the schedules count. Default steps.
    pub decay_unit: DecayUnit,
    /// Replay memory capacity, in transitions. Default 1,000,000.
    pub buffer_size: usize,
    /// Steps of uniformly random actions before learning starts. Default 100.
    pub learning_starts: u64,
    /// Minibatch size. Default 32.
    pub batch_size: usize,
    /// Discount γ. Default 0.99.
    pub gamma: f64,
    /// Learn every this many environment steps. Default 4.
    pub train_freq: u64,
    /// Updates per learning step. Default 1.
    pub gradient_steps: usize,
    /// Move the target network every this many updates (or environment steps, see
    /// `target_update_unit`). Default 2,500 updates (about SB3's 10,000 environment steps at
    /// `train_freq` 4).
    pub target_update_interval: u64,
    /// What `target_update_interval` counts: learning `updates` (the default) or environment
    /// `steps`, as SB3 does (it moves the target after every `target_update_interval`-th
    /// step, before that step's learning, from the first step on).
    pub target_update_unit: TargetUpdateUnit,
    /// Target averaging weight τ; 1 copies. Default 1.0.
    pub tau: f64,
    /// Global gradient-norm bound. Default 10 (SB3).
    pub max_grad_norm: f64,
    /// Double DQN's target (else the max over the target network). Default true.
    pub double: bool,
    /// Counterfactual experience for reward machines. Default false.
    pub crm: bool,
    /// Hidden widths (per automaton state for `mask`). Default `[64, 64]`.
    pub hidden: Vec<usize>,
    /// Hidden nonlinearity. Default ReLU (SB3's DQN).
    pub activation: Activation,
    /// How the network sees the automaton state. Default `mask`.
    pub network: NetworkKind,
    /// With `network = "mask"`: `"dense"` initialises the wide layers as PyTorch's
    /// `nn.Linear` of their full width (the report's design); `"block"` initialises each
    /// automaton state's block as a network of the block's width
    /// ([`AutoNet::init_block_fan_in`]). Default `"dense"`.
    #[serde(skip_serializing_if = "MaskInit::is_dense")]
    pub mask_init: MaskInit,
    /// Adam's ε. Default 1e-8 (PyTorch's).
    pub adam_eps: f64,
    /// Write the replay memory into checkpoints. Default true.
    pub save_replay: bool,
    /// Every reward (real and counterfactual) is multiplied by this before it is stored,
    /// e.g. 0.002 for the report's `tg_reward` 500, so that the Huber loss works on
    /// targets near 1. The greedy policy is unchanged by a positive scale. Default 1.
    pub reward_scale: f64,
}

impl Default for DqnConfig {
    fn default() -> Self {
        Self {
            learning_rate: Linear::constant(1e-4),
            epsilon: Linear {
                initial: 1.0,
                final_value: 0.05,
                duration: 100_000,
            },
            decay_unit: DecayUnit::Steps,
            buffer_size: 1_000_000,
            learning_starts: 100,
            batch_size: 32,
            gamma: 0.99,
            train_freq: 4,
            gradient_steps: 1,
            target_update_interval: 2_500,
            target_update_unit: TargetUpdateUnit::Updates,
            tau: 1.0,
            max_grad_norm: 10.0,
            double: true,
            crm: false,
            hidden: vec![64, 64],
            activation: Activation::Relu,
            network: NetworkKind::Mask,
            mask_init: MaskInit::Dense,
            adam_eps: 1e-8,
            save_replay: true,
            reward_scale: 1.0,
        }
    }
}

/// What [`DqnConfig::target_update_interval`] counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetUpdateUnit {
    /// Gradient updates (navrl's default).
    #[default]
    Updates,
    /// Environment steps (SB3's `target_update_interval`).
    Steps,
}

fn invalid(field: &str, message: impl Into<String>) -> AgentError {
    AgentError::InvalidConfig {
        field: field.into(),
        message: message.into(),
    }
}

impl DqnConfig {
    /// SB3 2.x's `DQN("MlpPolicy", env)` defaults for a run of `total_timesteps` steps:
    /// plain DQN (`double = false`), ε 1 → 0.05 over `exploration_fraction` 0.1 of the run
    /// (rounded to a whole step), the target copied every 10,000 environment steps, and
    /// the rest as [`DqnConfig::default`] (lr 1e-4, buffer 1,000,000, 100 warm-up steps,
    /// batch 32, γ 0.99, an update every 4 steps, τ 1, gradient norm 10, 64-64 ReLU, Adam
    /// ε 1e-8).
    ///
    /// ```
    /// let c = navrl_agents::dqn::DqnConfig::sb3(20_480);
    /// assert_eq!((c.epsilon.duration, c.target_update_interval, c.double), (2_048, 10_000, false));
    /// ```
    pub fn sb3(total_timesteps: u64) -> Self {
        let d = Self::default();
        Self {
            epsilon: Linear {
                duration: (total_timesteps as f64 * 0.1).round() as u64,
                ..d.epsilon
            },
            target_update_interval: 10_000,
            target_update_unit: TargetUpdateUnit::Steps,
            double: false,
            ..d
        }
    }

    /// Checks every range; the error names the field.
    pub fn validate(&self) -> Result<(), AgentError> {
        let sched = |f: &str, l: &Linear, lo: f64, hi: f64| {
            for (part, v) in [("initial", l.initial), ("final_value", l.final_value)] {
                if !(v.is_finite() && v >= lo && v <= hi) {
                    return Err(invalid(
                        &format!("{f}.{part}"),
                        format!("must be in [{lo}, {hi}], got {v}"),
                    ));
                }
            }
            Ok(())
        };
        sched("learning_rate", &self.learning_rate, 0.0, 1.0)?;
        if self.learning_rate.initial <= 0.0 && self.learning_rate.final_value <= 0.0 {
            return Err(invalid("learning_rate", "must be positive somewhere"));
        }
        sched("epsilon", &self.epsilon, 0.0, 1.0)?;
        for (f, v) in [
            ("buffer_size", self.buffer_size),
            ("batch_size", self.batch_size),
            ("gradient_steps", self.gradient_steps),
        ] {
            if v == 0 {
                return Err(invalid(f, "must be at least 1"));
            }
        }
        for (f, v) in [
            ("train_freq", self.train_freq),
            ("target_update_interval", self.target_update_interval),
        ] {
            if v == 0 {
                return Err(invalid(f, "must be at least 1"));
            }
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(invalid(
                "gamma",
                format!("must be in [0, 1], got {}", self.gamma),
            ));
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return Err(invalid(
                "tau",
                format!("must be in (0, 1], got {}", self.tau),
            ));
        }
        if !(self.max_grad_norm.is_finite() && self.max_grad_norm > 0.0) {
            return Err(invalid("max_grad_norm", "must be positive and finite"));
        }
        if self.hidden.contains(&0) {
            return Err(invalid("hidden", "widths must be at least 1"));
        }
        if !(self.reward_scale.is_finite() && self.reward_scale > 0.0) {
            return Err(invalid("reward_scale", "must be positive and finite"));
        }
        if !(self.adam_eps.is_finite() && self.adam_eps > 0.0) {
            return Err(invalid("adam_eps", "must be positive and finite"));
        }
        self.mask_init
            .check(self.network)
            .map_err(|m| invalid("mask_init", m))?;
        Ok(())
    }
}

/// The replay memory: a ring of transitions, features stored flat.
#[derive(Debug, Clone)]
struct Replay {
    cap: usize,
    dim: usize,
    next: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    state: Vec<u32>,
    next_state: Vec<u32>,
    action: Vec<u32>,
    reward: Vec<f32>,
    terminal: Vec<bool>,
}

impl Replay {
    fn new(cap: usize, dim: usize) -> Self {
        Self {
            cap,
            dim,
            next: 0,
            obs: Vec::new(),
            next_obs: Vec::new(),
            state: Vec::new(),
            next_state: Vec::new(),
            action: Vec::new(),
            reward: Vec::new(),
            terminal: Vec::new(),
        }
    }

    fn len(&self) -> usize {
        self.reward.len()
    }

    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        obs: &[f32],
        q: usize,
        a: usize,
        r: f64,
        next: &[f32],
        nq: usize,
        terminal: bool,
    ) {
        let d = self.dim;
        if self.len() < self.cap {
            self.obs.extend_from_slice(obs);
            self.next_obs.extend_from_slice(next);
            self.state.push(q as u32);
            self.next_state.push(nq as u32);
            self.action.push(a as u32);
            self.reward.push(r as f32);
            self.terminal.push(terminal);
        } else {
            let i = self.next;
            self.obs[i * d..(i + 1) * d].copy_from_slice(obs);
            self.next_obs[i * d..(i + 1) * d].copy_from_slice(next);
            self.state[i] = q as u32;
            self.next_state[i] = nq as u32;
            self.action[i] = a as u32;
            self.reward[i] = r as f32;
            self.terminal[i] = terminal;
        }
        self.next = (self.next + 1) % self.cap;
    }
}

/// Minibatch buffers, reused.
#[derive(Debug, Clone)]
struct Batch {
    idx: Vec<usize>,
    obs: Array2<f32>,
    next_obs: Array2<f32>,
    state: Vec<usize>,
    next_state: Vec<usize>,
    best: Vec<usize>,
    target: Vec<f32>,
    d_out: Array2<f32>,
}

/// Counters and generator state written to `dqn.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct DqnState {
    format: u32,
    agent: String,
    config: DqnConfig,
    /// `Debug` renderings: JSON cannot hold the infinite bounds many boxes have.
    obs_space: String,
    action_space: String,
    steps: u64,
    episodes: u64,
    updates: u64,
    replay_next: usize,
    replay_saved: bool,
    rng: ChaCha8Rng,
}

const FORMAT: u32 = 1;

/// A Double DQN agent (see the module doc).
#[derive(Debug, Clone)]
pub struct Dqn {
    cfg: DqnConfig,
    obs_space: ObsSpace,
    act_space: Space,
    n_actions: usize,
    online: AutoNet,
    target: AutoNet,
    replay: Replay,
    batch: Batch,
    rng: ChaCha8Rng,
    steps: u64,
    episodes: u64,
    updates: u64,
    ws_act: AutoWorkspace,
    ws_next: AutoWorkspace,
    ws_target: AutoWorkspace,
    ws_train: AutoWorkspace,
}

impl Dqn {
    /// Builds an agent for the given spaces; box action spaces are refused with
    /// [`AgentError::UnsupportedSpace`].
    pub fn new(
        cfg: DqnConfig,
        obs_space: &ObsSpace,
        act_space: &Space,
        seed: u64,
    ) -> Result<Self, AgentError> {
        cfg.validate()?;
        let n_actions = match act_space {
            Space::Discrete { n } if *n >= 1 => *n,
            other => {
                return Err(AgentError::UnsupportedSpace(format!(
                    "DQN needs a non-empty discrete action space, got {}",
                    other.describe()
                )));
            }
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let adam = AdamConfig {
            eps: cfg.adam_eps,
            ..AdamConfig::default()
        };
        let mut online = AutoNet::new(
            cfg.network,
            obs_space,
            &cfg.hidden,
            n_actions,
            cfg.activation,
            adam,
            &mut rng,
        );
        if cfg.mask_init == MaskInit::Block {
            online.init_block_fan_in();
        }
        let target = online.clone();
        let dim = obs_space.features.dim();
        let b = cfg.batch_size;
        Ok(Self {
            replay: Replay::new(cfg.buffer_size, dim),
            batch: Batch {
                idx: vec![0; b],
                obs: Array2::zeros((b, dim)),
                next_obs: Array2::zeros((b, dim)),
                state: vec![0; b],
                next_state: vec![0; b],
                best: vec![0; b],
                target: vec![0.0; b],
                d_out: Array2::zeros((b, n_actions)),
            },
            obs_space: obs_space.clone(),
            act_space: act_space.clone(),
            n_actions,
            online,
            target,
            rng,
            steps: 0,
            episodes: 0,
            updates: 0,
            ws_act: AutoWorkspace::default(),
            ws_next: AutoWorkspace::default(),
            ws_target: AutoWorkspace::default(),
            ws_train: AutoWorkspace::default(),
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DqnConfig {
        &self.cfg
    }

    /// Environment steps observed so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Transitions in the replay memory.
    pub fn replay_len(&self) -> usize {
        self.replay.len()
    }

    fn schedule_time(&self) -> u64 {
        match self.cfg.decay_unit {
            DecayUnit::Steps => self.steps,
            DecayUnit::Episodes => self.episodes,
        }
    }

    /// The exploration rate now.
    pub fn epsilon(&self) -> f64 {
        self.cfg.epsilon.value(self.schedule_time())
    }

    /// The learning rate now.
    pub fn learning_rate(&self) -> f64 {
        self.cfg.learning_rate.value(self.schedule_time())
    }

    /// `Q_online(s, ·)`.
    pub fn q_values(&mut self, obs: &Obs) -> Vec<f32> {
        let q = joint_state(&self.obs_space, obs);
        self.online
            .forward_one(&mut self.ws_act, &obs.features, q)
            .to_vec()
    }

    /// One gradient update on a sampled minibatch; returns `(loss, mean Q, grad norm)`.
    fn update(&mut self, lr: f64) -> Result<(f64, f64, f64), AgentError> {
        let b = self.cfg.batch_size;
        let gamma = self.cfg.gamma as f32;
        let m = &mut self.batch;
        let r = &self.replay;
        let d = r.dim;
        let n = r.len();
        for j in 0..b {
            let i = self.rng.random_range(0..n);
            m.idx[j] = i;
            m.obs
                .row_mut(j)
                .assign(&ndarray::aview1(&r.obs[i * d..(i + 1) * d]));
            m.next_obs
                .row_mut(j)
                .assign(&ndarray::aview1(&r.next_obs[i * d..(i + 1) * d]));
            m.state[j] = r.state[i] as usize;
            m.next_state[j] = r.next_state[i] as usize;
        }
        // Double DQN: the online network picks a*, the target network scores it.
        if self.cfg.double {
            let qn = self
                .online
                .forward(&mut self.ws_next, m.next_obs.view(), &m.next_state);
            for (j, best) in m.best.iter_mut().enumerate() {
                *best = argmax(qn.row(j).as_slice().expect("contiguous"));
            }
        }
        let qt = self
            .target
            .forward(&mut self.ws_target, m.next_obs.view(), &m.next_state);
        for j in 0..b {
            let i = m.idx[j];
            let row = qt.row(j);
            let row = row.as_slice().expect("contiguous");
            let next = if self.cfg.double {
                row[m.best[j]]
            } else {
                row.iter().copied().fold(f32::NEG_INFINITY, f32::max)
            };
            let not_done = if r.terminal[i] { 0.0 } else { 1.0 };
            m.target[j] = r.reward[i] + gamma * not_done * next;
        }
        // Huber loss on Q(s, a) and its gradient, only at the taken action.
        let q = self
            .online
            .forward(&mut self.ws_train, m.obs.view(), &m.state);
        m.d_out.fill(0.0);
        let (mut loss, mut q_sum) = (0.0f64, 0.0f64);
        let bf = b as f32;
        for j in 0..b {
            let a = r.action[m.idx[j]] as usize;
            let x = q[[j, a]] - m.target[j];
            q_sum += f64::from(q[[j, a]]);
            loss += f64::from(if x.abs() < 1.0 {
                0.5 * x * x
            } else {
                x.abs() - 0.5
            });
            m.d_out[[j, a]] = x.clamp(-1.0, 1.0) / bf;
        }
        loss /= b as f64;
        if !loss.is_finite() {
            return Err(AgentError::NonFinite {
                what: "DQN loss".into(),
                step: self.steps,
            });
        }
        self.online.zero_grad();
        self.online.backward(&mut self.ws_train, m.d_out.view());
        let norm = self.online.grad_sq_norm().sqrt();
        if !norm.is_finite() {
            return Err(AgentError::NonFinite {
                what: "DQN gradient norm".into(),
                step: self.steps,
            });
        }
        let coef = self.cfg.max_grad_norm / (norm + 1e-6);
        if coef < 1.0 {
            self.online.scale_grads(coef as f32);
        }
        self.online.adam_step(lr);
        self.updates += 1;
        if self.cfg.target_update_unit == TargetUpdateUnit::Updates
            && self.updates % self.cfg.target_update_interval == 0
        {
            self.move_target();
        }
        Ok((loss, q_sum / b as f64, norm))
    }

    /// `target ← τ·online + (1 − τ)·target` (a copy when τ = 1).
    fn move_target(&mut self) {
        if self.cfg.tau >= 1.0 {
            self.target.copy_from(&self.online);
        } else {
            self.target.polyak_from(&self.online, self.cfg.tau as f32);
        }
    }

    fn paths(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf, std::path::PathBuf) {
        (
            dir.join("dqn.json"),
            dir.join("dqn.safetensors"),
            dir.join("dqn-replay.safetensors"),
        )
    }
}

impl Agent for Dqn {
    fn name(&self) -> &'static str {
        "dqn"
    }

    fn act(&mut self, obs: &Obs, explore: bool) -> Action {
        if explore {
            let random =
                self.steps < self.cfg.learning_starts || self.rng.random::<f64>() < self.epsilon();
            if random {
                return Action::Discrete(self.rng.random_range(0..self.n_actions));
            }
        }
        let q = joint_state(&self.obs_space, obs);
        Action::Discrete(argmax(self.online.forward_one(
            &mut self.ws_act,
            &obs.features,
            q,
        )))
    }

    fn observe(&mut self, t: &Transition<'_>) -> Result<Option<TrainStats>, AgentError> {
        if !t.reward.is_finite() {
            return Err(AgentError::NonFinite {
                what: "reward".into(),
                step: self.steps,
            });
        }
        let a = match t.action {
            Action::Discrete(a) if *a < self.n_actions => *a,
            other => {
                return Err(AgentError::UnsupportedSpace(format!(
                    "action {other:?} outside {}",
                    self.act_space.describe()
                )));
            }
        };
        let q = joint_state(&self.obs_space, t.obs);
        let nq = joint_state(&self.obs_space, t.next_obs);
        self.replay.push(
            &t.obs.features,
            q,
            a,
            t.reward * self.cfg.reward_scale,
            &t.next_obs.features,
            nq,
            t.terminated,
        );
        if self.cfg.crm {
            // Counterfactual experience: the same move, seen from every other automaton state.
            for c in t.counterfactuals {
                if c.automata == t.obs.automata {
                    continue;
                }
                let cq = self.obs_space.joint_index(&c.automata);
                let cnq = self.obs_space.joint_index(&c.next_automata);
                let n = self.obs_space.joint_automaton_states();
                if cq >= n || cnq >= n || !c.reward.is_finite() {
                    continue;
                }
                self.replay.push(
                    &t.obs.features,
                    cq,
                    a,
                    c.reward * self.cfg.reward_scale,
                    &t.next_obs.features,
                    cnq,
                    c.terminated,
                );
            }
        }
        self.steps += 1;
        if self.cfg.target_update_unit == TargetUpdateUnit::Steps
            && self.steps % self.cfg.target_update_interval == 0
        {
            self.move_target();
        }
        if self.steps <= self.cfg.learning_starts || self.steps % self.cfg.train_freq != 0 {
            return Ok(None);
        }
        let lr = self.learning_rate();
        let mut last = (0.0, 0.0, 0.0);
        for _ in 0..self.cfg.gradient_steps {
            last = self.update(lr)?;
        }
        Ok(Some(TrainStats {
            values: vec![
                ("loss", last.0),
                ("q_mean", last.1),
                ("grad_norm", last.2),
                ("epsilon", self.epsilon()),
                ("learning_rate", lr),
                ("updates", self.updates as f64),
            ],
        }))
    }

    fn end_episode(&mut self) {
        self.episodes += 1;
    }

    fn schedules(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("epsilon", self.epsilon()),
            ("learning_rate", self.learning_rate()),
        ]
    }

    fn save(&self, dir: &Path) -> Result<(), AgentError> {
        let (json, weights, replay) = Self::paths(dir);
        let mut w = TensorWriter::new();
        self.online.save(&mut w, "online", true);
        self.target.save(&mut w, "target", false);
        w.meta("format", FORMAT.to_string());
        w.write(&weights)?;
        if self.cfg.save_replay {
            let r = &self.replay;
            let (n, d) = (r.len(), r.dim);
            let mut w = TensorWriter::new();
            w.add("obs", &[n, d], &r.obs);
            w.add("next_obs", &[n, d], &r.next_obs);
            let f = |v: &[u32]| v.iter().map(|x| *x as f32).collect::<Vec<f32>>();
            w.add("state", &[n], &f(&r.state));
            w.add("next_state", &[n], &f(&r.next_state));
            w.add("action", &[n], &f(&r.action));
            w.add("reward", &[n], &r.reward);
            let t: Vec<f32> = r.terminal.iter().map(|b| f32::from(u8::from(*b))).collect();
            w.add("terminal", &[n], &t);
            w.write(&replay)?;
        }
        write_json(
            &json,
            &DqnState {
                format: FORMAT,
                agent: "dqn".into(),
                config: self.cfg.clone(),
                obs_space: space_text(&self.obs_space),
                action_space: space_text(&self.act_space),
                steps: self.steps,
                episodes: self.episodes,
                updates: self.updates,
                replay_next: self.replay.next,
                replay_saved: self.cfg.save_replay,
                rng: self.rng.clone(),
            },
        )
    }

    fn greedy_policy(&self) -> Option<crate::greedy::GreedyPolicy<'_>> {
        Some(crate::greedy::GreedyPolicy {
            obs_space: &self.obs_space,
            head: crate::greedy::GreedyHead::QValues(&self.online),
        })
    }

    fn load(&mut self, dir: &Path) -> Result<(), AgentError> {
        let (json, weights, replay) = Self::paths(dir);
        let st: DqnState = read_json(&json)?;
        let bad = |m: String| AgentError::Checkpoint {
            path: json.display().to_string(),
            message: m,
        };
        check_identity(
            &json,
            Identity {
                format: st.format,
                agent: &st.agent,
                obs_space: &st.obs_space,
                action_space: &st.action_space,
            },
            FORMAT,
            "dqn",
            &self.obs_space,
            &self.act_space,
        )?;
        let mut next = self.clone();
        let f = TensorFile::read(&weights)?;
        next.online.load(&f, "online", true)?;
        next.target.load(&f, "target", false)?;
        next.replay = Replay::new(self.cfg.buffer_size, self.replay.dim);
        if st.replay_saved {
            let f = TensorFile::read(&replay)?;
            let n = f
                .shape("reward")
                .and_then(|s| s.first().copied())
                .unwrap_or(0);
            if n > self.cfg.buffer_size || st.replay_next >= self.cfg.buffer_size.max(1) {
                return Err(bad(format!(
                    "replay memory of {n} transitions does not fit buffer_size {}",
                    self.cfg.buffer_size
                )));
            }
            let d = self.replay.dim;
            let r = &mut next.replay;
            r.obs = f.get("obs", &[n, d])?;
            r.next_obs = f.get("next_obs", &[n, d])?;
            let u = |v: Vec<f32>| v.into_iter().map(|x| x as u32).collect::<Vec<u32>>();
            r.state = u(f.get("state", &[n])?);
            r.next_state = u(f.get("next_state", &[n])?);
            r.action = u(f.get("action", &[n])?);
            r.reward = f.get("reward", &[n])?;
            r.terminal = f
                .get("terminal", &[n])?
                .into_iter()
                .map(|x| x != 0.0)
                .collect();
            let states = self.obs_space.joint_automaton_states() as u32;
            if r.action.iter().any(|a| *a as usize >= self.n_actions)
                || r.state.iter().chain(&r.next_state).any(|q| *q >= states)
            {
                return Err(bad(
                    "replay memory holds actions or automaton states out of range".into(),
                ));
            }
            r.next = st.replay_next;
        }
        next.steps = st.steps;
        next.episodes = st.episodes;
        next.updates = st.updates;
        next.rng = st.rng;
        *self = next;
        Ok(())
    }
}

#[cfg(test)]
mod tests;
