//! # DDPG (Lillicrap et al., ICLR 2016, arXiv:1509.02971) and TD3 (Fujimoto, van Hoof &
//! Meger, ICML 2018, arXiv:1802.09477) for box actions
//!
//! One file, top to bottom: hyperparameters, exploration noise, replay memory, acting, the
//! update, checkpoints. As in Stable-Baselines3, DDPG *is* TD3 with its three additions
//! switched off ([`DdpgConfig::ddpg`] and [`DdpgConfig::td3`] give both presets).
//!
//! **Networks.** The actor `μ(s)` is an MLP whose linear output goes through `tanh`; the
//! agent works in the normalised action box `[-1, 1]ⁿ` and scales to the environment's
//! bounds only when it hands an action out (`a = low + (u + 1)/2 · (high − low)`). The critic
//! `Q(s, a)` is an MLP with the (normalised) action joined at the input of its second layer
//! (`critic_join_layer = 1`, the default: the poster's Figure 6 and Lillicrap et al.'s
//! design), or at its input together with the observation (`critic_join_layer = 0`: SB3's
//! and Fujimoto et al.'s TD3 critic, `Q([s | a])`).
//!
//! **The target rule** (the poster's equation 5, with TD3's switches). For a minibatch
//! `(s, u, r, s', terminated)` drawn uniformly from the replay memory:
//!
//! ```text
//! u'  = tanh(μ_target(s'))                                     (target actor)
//! u'  = clip(u' + clip(ε, −c, c), −1, 1),  ε ~ N(0, σ̃²)        (TD3 smoothing; off: σ̃ = 0)
//! q'  = Q1_target(s', u')          or  min(Q1_target, Q2_target)(s', u')   (twin critics)
//! y   = r + γ · (1 − terminated) · q'
//! L_Q = mean (Q_i(s, u) − y)²   for each critic i            (equation 6, MSE)
//! ```
//!
//! `terminated` is the MDP's end only: a time-limit truncation is stored with its real final
//! observation and **bootstraps**. Every `policy_delay` critic updates (1 for DDPG, 2 for
//! TD3) the actor ascends `J = mean Q1(s, μ(s))` (equations 8–10: the chain rule through the
//! critic's joined input, then through `tanh`), and every target network moves to
//! `τ·online + (1 − τ)·target` (Polyak averaging).
//!
//! **Exploration.** `learning_starts` steps of uniformly random actions first; then
//! `μ(s) + noise`, clipped to the box. The noise is Gaussian or Ornstein–Uhlenbeck
//! (`dx = θ(−x)dt + σ√dt·N(0, 1)`, reset at each episode's end), with `σ` following a linear
//! decay schedule over steps ([`Linear`]); `σ` is in normalised units (1 = half the range).
//!
//! **Metrics** ([`TrainStats`], after each learning step, in this order): `critic_loss`,
//! `actor_loss` (the last actor update's), `q_mean`, `noise_sigma`, `updates`.
//!
//! **Cost.** With `n` parameters per network and batch `B`, each update is about
//! `2·B·n` FLOPs per forward pass: target actor and target critic(s) forward, critic(s)
//! forward and backward (≈ 3 passes each), and, on actor updates, actor forward + critic
//! forward/backward + actor backward. With the default 3×512 networks and batch 128 that is
//! about 1.6 GFLOP per DDPG update (see `bench-notes/ddpg.md` for measured times).
//!
//! **Temporal goals.** `network` chooses how actor and critic see the joint automaton state
//! `q` (the four variants of [`crate::network`]: `none`, the default, ignores it; `mask`,
//! `onehot`, `separate`; `actor_network` gives the actor a variant of its own); the critic's
//! action still joins at `critic_join_layer`. The replay memory stores `q` and `q'` beside
//! the features. With `crm = true` (counterfactual
//! experience, as in [`crate::dqn`]) each real transition is also stored once per
//! counterfactual automaton state in [`Transition::counterfactuals`] (same features and
//! action; that state, its successor, reward and termination), skipping the real state.
//! The actor update reads `∂Q/∂u` through whichever kind the critic is (for `separate`,
//! gathered back from the per-state networks into the batch's row order).
//!
//! **Checkpoints** (`ddpg.json`, `ddpg.safetensors`, `ddpg-replay.safetensors`): the
//! networks under `actor`, `actor_target`, `critic{i}`, `critic{i}_target` in PyTorch's
//! `layers.{l}.weight` naming (`separate`: one network per automaton state under
//! `critic1.{q}.…`), with Adam's moments for the online ones; the replay memory with its
//! automaton states. Loading checks the spaces, the network kind (naming both) and the
//! whole configuration; checkpoints written before automaton states existed load as
//! `network = "none"` with state 0 throughout.
//!
//! **Limits.** Bounded box actions only; no prioritised replay, no n-step returns, no
//! observation normalisation.
//!
//! ```
//! use navrl_agents::{Agent, driver::run_episode, ddpg::{Ddpg, DdpgConfig}};
//! use navrl_env::{Env, classic::Pendulum};
//! let mut env = Pendulum::v1();
//! let cfg = DdpgConfig { actor_hidden: vec![32], critic_hidden: vec![32, 32], learning_starts: 50, batch_size: 16, ..DdpgConfig::td3() };
//! let mut agent = Ddpg::new(cfg, &env.observation_space(), &env.action_space(), 1).unwrap();
//! let s = run_episode(&mut env, &mut agent, Some(1), true, 100, |_, _| {}, |_| {}).unwrap();
//! assert_eq!(s.length, 100);
//! assert!(agent.updates() > 0);
//! ```

use crate::checkpoint::{
    Identity, TensorFile, TensorWriter, check_identity, read_json, space_text, write_json,
};
pub use crate::network::MaskInit;
use crate::network::{AutoNet, AutoWorkspace, NetworkKind, joint_state};
use crate::nn::{Activation, AdamConfig, Join, Mlp};
use crate::schedule::Linear;
use crate::{Agent, AgentError, TrainStats, Transition};
use navrl_env::{Action, Obs, ObsSpace, Space};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One stored transition: `(obs, normalised action, reward, next obs, terminated)`.
pub type ReplayRow<'a> = (&'a [f32], &'a [f32], f32, &'a [f32], bool);

/// Which exploration noise process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum NoiseKind {
    /// Independent `N(0, σ²)` per step and dimension (TD3's choice).
    #[default]
    Gaussian,
    /// Ornstein–Uhlenbeck, temporally correlated (Lillicrap et al.'s choice).
    OrnsteinUhlenbeck,
    /// No noise after the warm-up.
    None,
}

/// Exploration noise, in normalised action units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// The process. Default Gaussian.
    pub kind: NoiseKind,
    /// Its scale σ over environment steps. Default 0.3 → 0.05 over 200,000 steps.
    pub sigma: Linear,
    /// OU mean-reversion rate θ. Default 0.15 (Lillicrap et al.).
    pub theta: f64,
    /// OU time step. Default 0.01 (as SB3's `OrnsteinUhlenbeckActionNoise`).
    pub dt: f64,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            kind: NoiseKind::Gaussian,
            sigma: Linear {
                initial: 0.3,
                final_value: 0.05,
                duration: 200_000,
            },
            theta: 0.15,
            dt: 0.01,
        }
    }
}

/// DDPG/TD3 hyperparameters. Defaults are DDPG as the mapless-navigation literature
/// configures it (Tai, Paolo & Liu 2017; de Villiers & Brink): three layers of 512 ReLU units,
/// learning rates 1e-4 / 1e-3, γ 0.99, τ 0.001, batch 128, a memory of a million steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DdpgConfig {
    /// Actor hidden widths. Default `[512, 512, 512]`.
    pub actor_hidden: Vec<usize>,
    /// Critic hidden widths. Default `[512, 512, 512]`.
    pub critic_hidden: Vec<usize>,
    /// The critic layer whose input gains the action: 0 = the first layer, next to the
    /// observation (SB3's critics), 1 = the second layer (Lillicrap et al.), up to the
    /// number of hidden layers. Default 1.
    pub critic_join_layer: usize,
    /// Hidden nonlinearity of both networks. Default ReLU.
    pub activation: Activation,
    /// Actor learning rate. Default 1e-4.
    pub actor_lr: f64,
    /// Critic learning rate. Default 1e-3.
    pub critic_lr: f64,
    /// Adam's ε. Default 1e-8 (PyTorch's).
    pub adam_eps: f64,
    /// Discount γ. Default 0.99.
    pub gamma: f64,
    /// Polyak weight τ of the target networks. Default 0.001.
    pub tau: f64,
    /// Minibatch size. Default 128.
    pub batch_size: usize,
    /// Replay memory capacity, transitions. Default 1,000,000.
    pub buffer_size: usize,
    /// Steps of uniformly random actions before learning. Default 1,000.
    pub learning_starts: u64,
    /// Learn every this many environment steps. Default 1.
    pub train_freq: u64,
    /// Critic updates per learning step. Default 1.
    pub gradient_steps: usize,
    /// Global gradient-norm bound per network, or none. Default none.
    pub max_grad_norm: Option<f64>,
    /// Exploration noise.
    pub noise: NoiseConfig,
    /// TD3: two critics and the minimum in the target. Default false.
    pub twin_critics: bool,
    /// TD3: update the actor and the targets every this many critic updates. Default 1.
    pub policy_delay: u64,
    /// TD3: σ̃ of the target policy smoothing noise (normalised units; 0 = off). Default 0.
    pub target_noise: f64,
    /// TD3: clip `c` of the smoothing noise. Default 0.5.
    pub target_noise_clip: f64,
    /// Write the replay memory into checkpoints. Default true.
    pub save_replay: bool,
    /// How actor and critic use the automaton state: `"none"` (features only), `"mask"`,
    /// `"onehot"` or `"separate"` (see [`crate::network`]). Default `"none"`.
    pub network: NetworkKind,
    /// The actor's variant when it should differ from the critics' (`network`), for
    /// example `"onehot"` over `"mask"` critics: one driving skill shared by every
    /// automaton state in the actor, a value function per state in the critics. Unset (the
    /// default): the actor is `network` too.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actor_network: Option<NetworkKind>,
    /// With `network = "mask"`: how many leading hidden layers of actor and critic every
    /// automaton state shares (a trunk as wide as the layer's width, not masked; the layers
    /// above it are masked as usual). Fewer than each network's hidden layers. Default 0:
    /// every hidden layer masked, the report's design.
    #[serde(skip_serializing_if = "is_zero")]
    pub shared_layers: usize,
    /// With `network = "mask"`: `"dense"` initialises the wide layers as PyTorch's
    /// `nn.Linear` of their full width (the report's design); `"block"` initialises each
    /// automaton state's block as a network of the block's width ([`Mlp::init_block_fan_in`]:
    /// the layers after a masked layer `√S` times wider). Default `"dense"`.
    #[serde(skip_serializing_if = "MaskInit::is_dense")]
    pub mask_init: MaskInit,
    /// Counterfactual experience (CRM): also store each transition for every other
    /// automaton state the temporal-goal wrapper reports. Default false.
    pub crm: bool,
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's `skip_serializing_if` passes a reference
fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl Default for DdpgConfig {
    fn default() -> Self {
        Self {
            actor_hidden: vec![512, 512, 512],
            critic_hidden: vec![512, 512, 512],
            critic_join_layer: 1,
            activation: Activation::Relu,
            actor_lr: 1e-4,
            critic_lr: 1e-3,
            adam_eps: 1e-8,
            gamma: 0.99,
            tau: 0.001,
            batch_size: 128,
            buffer_size: 1_000_000,
            learning_starts: 1_000,
            train_freq: 1,
            gradient_steps: 1,
            max_grad_norm: None,
            noise: NoiseConfig::default(),
            twin_critics: false,
            policy_delay: 1,
            target_noise: 0.0,
            target_noise_clip: 0.5,
            save_replay: true,
            network: NetworkKind::None,
            actor_network: None,
            shared_layers: 0,
            mask_init: MaskInit::Dense,
            crm: false,
        }
    }
}

fn invalid(field: &str, message: impl Into<String>) -> AgentError {
    AgentError::InvalidConfig {
        field: field.into(),
        message: message.into(),
    }
}

impl DdpgConfig {
    /// The actor's network variant: [`DdpgConfig::actor_network`], else `network`.
    pub fn actor_kind(&self) -> NetworkKind {
        self.actor_network.unwrap_or(self.network)
    }

    /// Plain DDPG (the default).
    pub fn ddpg() -> Self {
        Self::default()
    }

    /// TD3: the default networks and rates with twin critics, actor delay 2, and target
    /// smoothing σ̃ = 0.2 clipped at 0.5 (Fujimoto et al.'s values).
    pub fn td3() -> Self {
        Self {
            twin_critics: true,
            policy_delay: 2,
            target_noise: 0.2,
            target_noise_clip: 0.5,
            ..Self::default()
        }
    }

    /// Checks every range; the error names the field.
    pub fn validate(&self) -> Result<(), AgentError> {
        let pos = |f: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(f, format!("must be positive and finite, got {v}")))
            }
        };
        pos("actor_lr", self.actor_lr)?;
        pos("critic_lr", self.critic_lr)?;
        pos("adam_eps", self.adam_eps)?;
        pos("noise.dt", self.noise.dt)?;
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
        for (f, v) in [
            ("batch_size", self.batch_size),
            ("buffer_size", self.buffer_size),
            ("gradient_steps", self.gradient_steps),
        ] {
            if v == 0 {
                return Err(invalid(f, "must be at least 1"));
            }
        }
        for (f, v) in [
            ("train_freq", self.train_freq),
            ("policy_delay", self.policy_delay),
        ] {
            if v == 0 {
                return Err(invalid(f, "must be at least 1"));
            }
        }
        if self.actor_hidden.contains(&0) {
            return Err(invalid("actor_hidden", "widths must be at least 1"));
        }
        if self.critic_hidden.is_empty() || self.critic_hidden.contains(&0) {
            return Err(invalid(
                "critic_hidden",
                "needs at least one layer, widths at least 1",
            ));
        }
        if self.critic_join_layer > self.critic_hidden.len() {
            return Err(invalid(
                "critic_join_layer",
                format!(
                    "must be between 0 and {} (the critic's hidden layer count)",
                    self.critic_hidden.len()
                ),
            ));
        }
        // `mask_init` and `shared_layers` act on whichever networks are `mask`.
        let masked = if self.actor_kind() == NetworkKind::Mask {
            NetworkKind::Mask
        } else {
            self.network
        };
        self.mask_init
            .check(masked)
            .map_err(|m| invalid("mask_init", m))?;
        if self.shared_layers > 0 {
            if masked != NetworkKind::Mask {
                return Err(invalid(
                    "shared_layers",
                    format!(
                        "shares layers between the blocks of network = \"mask\"; this \
                         agent has network = \"{}\"",
                        self.network.name()
                    ),
                ));
            }
            let fewest = [
                (self.actor_kind(), self.actor_hidden.len()),
                (self.network, self.critic_hidden.len()),
            ]
            .iter()
            .filter(|(k, _)| *k == NetworkKind::Mask)
            .map(|(_, n)| *n)
            .min()
            .unwrap_or(0);
            if self.shared_layers >= fewest {
                return Err(invalid(
                    "shared_layers",
                    format!(
                        "must be fewer than the hidden layers of actor and critic ({fewest}), \
                         got {}: at least one layer is masked per automaton state",
                        self.shared_layers
                    ),
                ));
            }
        }
        if let Some(g) = self.max_grad_norm {
            pos("max_grad_norm", g)?;
        }
        for (f, v) in [
            ("noise.sigma.initial", self.noise.sigma.initial),
            ("noise.sigma.final_value", self.noise.sigma.final_value),
            ("noise.theta", self.noise.theta),
            ("target_noise", self.target_noise),
            ("target_noise_clip", self.target_noise_clip),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(f, format!("must be zero or positive, got {v}")));
            }
        }
        Ok(())
    }
}

/// The replay memory: a ring of transitions stored flat, actions normalised to `[-1, 1]`.
#[derive(Debug, Clone)]
struct Replay {
    cap: usize,
    obs_dim: usize,
    act_dim: usize,
    next: usize,
    obs: Vec<f32>,
    act: Vec<f32>,
    reward: Vec<f32>,
    next_obs: Vec<f32>,
    terminal: Vec<bool>,
    /// Joint automaton states before and after (0 without goals).
    state: Vec<u32>,
    next_state: Vec<u32>,
}

impl Replay {
    fn new(cap: usize, obs_dim: usize, act_dim: usize) -> Self {
        Self {
            cap,
            obs_dim,
            act_dim,
            next: 0,
            obs: Vec::new(),
            act: Vec::new(),
            reward: Vec::new(),
            next_obs: Vec::new(),
            terminal: Vec::new(),
            state: Vec::new(),
            next_state: Vec::new(),
        }
    }

    fn len(&self) -> usize {
        self.reward.len()
    }

    fn push(
        &mut self,
        obs: &[f32],
        q: u32,
        u: &[f32],
        r: f32,
        next: &[f32],
        nq: u32,
        terminal: bool,
    ) {
        let (d, k) = (self.obs_dim, self.act_dim);
        if self.len() < self.cap {
            self.obs.extend_from_slice(obs);
            self.act.extend_from_slice(u);
            self.reward.push(r);
            self.next_obs.extend_from_slice(next);
            self.terminal.push(terminal);
            self.state.push(q);
            self.next_state.push(nq);
        } else {
            let i = self.next;
            self.obs[i * d..(i + 1) * d].copy_from_slice(obs);
            self.act[i * k..(i + 1) * k].copy_from_slice(u);
            self.reward[i] = r;
            self.next_obs[i * d..(i + 1) * d].copy_from_slice(next);
            self.terminal[i] = terminal;
            self.state[i] = q;
            self.next_state[i] = nq;
        }
        self.next = (self.next + 1) % self.cap;
    }
}

/// Minibatch buffers, reused across updates (no allocation per update).
#[derive(Debug, Clone)]
struct Batch {
    obs: Array2<f32>,
    act: Array2<f32>,
    next_obs: Array2<f32>,
    /// The online actor's action at `s` (actor update).
    pi_act: Array2<f32>,
    reward: Vec<f32>,
    not_done: Vec<f32>,
    /// `y`, the critics' regression target.
    target: Vec<f32>,
    /// `dL/dQ`, `[B, 1]`.
    d_q: Array2<f32>,
    /// `dL/dz` of the actor's pre-tanh output.
    d_actor: Array2<f32>,
    /// Joint automaton states of `obs` and `next_obs`.
    states: Vec<usize>,
    next_states: Vec<usize>,
}

/// Counters, noise and generator state written to `ddpg.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct DdpgState {
    format: u32,
    agent: String,
    config: DdpgConfig,
    /// `Debug` renderings: JSON cannot hold the infinite bounds many boxes have.
    obs_space: String,
    action_space: String,
    steps: u64,
    episodes: u64,
    updates: u64,
    actor_updates: u64,
    last_actor_loss: f64,
    ou_state: Vec<f64>,
    replay_next: usize,
    replay_saved: bool,
    rng: ChaCha8Rng,
}

const FORMAT: u32 = 1;

/// The file of [`Agent::save_policy`] in its folder.
const POLICY_FILE: &str = "ddpg-policy.safetensors";

/// Every network of a [`Ddpg`] agent ([`Ddpg::networks`]).
#[derive(Debug, Clone)]
pub struct DdpgNetworks {
    actor: AutoNet,
    actor_target: AutoNet,
    critics: Vec<AutoNet>,
    critic_targets: Vec<AutoNet>,
}

/// A DDPG or TD3 agent (see the module doc).
#[derive(Debug, Clone)]
pub struct Ddpg {
    cfg: DdpgConfig,
    obs_space: ObsSpace,
    act_space: Space,
    low: Vec<f32>,
    high: Vec<f32>,
    actor: AutoNet,
    actor_target: AutoNet,
    critics: Vec<AutoNet>,
    critic_targets: Vec<AutoNet>,
    replay: Replay,
    batch: Batch,
    rng: ChaCha8Rng,
    ou_state: Vec<f64>,
    steps: u64,
    episodes: u64,
    updates: u64,
    actor_updates: u64,
    last_actor_loss: f64,
    /// The normalised action of the last exploring `act` (to store exactly what was sampled).
    last_u: Vec<f32>,
    ws_act: AutoWorkspace,
    ws_actor: AutoWorkspace,
    ws_actor_target: AutoWorkspace,
    ws_critic: AutoWorkspace,
    ws_critic_target: AutoWorkspace,
}

impl Ddpg {
    /// Builds an agent for the given spaces; only bounded box action spaces are accepted
    /// ([`AgentError::UnsupportedSpace`] otherwise).
    pub fn new(
        cfg: DdpgConfig,
        obs_space: &ObsSpace,
        act_space: &Space,
        seed: u64,
    ) -> Result<Self, AgentError> {
        cfg.validate()?;
        let (low, high) = match act_space {
            Space::Box(b) if b.dim() >= 1 && b.is_bounded() => (b.low.clone(), b.high.clone()),
            other => {
                return Err(AgentError::UnsupportedSpace(format!(
                    "DDPG needs a bounded box action space, got {}",
                    other.describe()
                )));
            }
        };
        if low.iter().zip(&high).any(|(l, h)| l >= h) {
            return Err(AgentError::UnsupportedSpace(
                "DDPG needs low < high in every action dimension".into(),
            ));
        }
        let obs_dim = obs_space.features.dim();
        let act_dim = low.len();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let adam = AdamConfig {
            eps: cfg.adam_eps,
            ..AdamConfig::default()
        };
        let mut actor = AutoNet::with_join(
            cfg.actor_kind(),
            obs_space,
            &cfg.actor_hidden,
            act_dim,
            cfg.activation,
            adam,
            None,
            cfg.shared_layers,
            &mut rng,
        );
        let join = Join {
            layer: cfg.critic_join_layer,
            dim: act_dim,
        };
        let n_critics = if cfg.twin_critics { 2 } else { 1 };
        let mut critics: Vec<AutoNet> = (0..n_critics)
            .map(|_| {
                AutoNet::with_join(
                    cfg.network,
                    obs_space,
                    &cfg.critic_hidden,
                    1,
                    cfg.activation,
                    adam,
                    Some(join),
                    cfg.shared_layers,
                    &mut rng,
                )
            })
            .collect();
        if cfg.mask_init == MaskInit::Block {
            for n in std::iter::once(&mut actor).chain(&mut critics) {
                n.init_block_fan_in();
            }
        }
        let b = cfg.batch_size;
        Ok(Self {
            actor_target: actor.clone(),
            actor,
            critic_targets: critics.clone(),
            critics,
            replay: Replay::new(cfg.buffer_size, obs_dim, act_dim),
            batch: Batch {
                obs: Array2::zeros((b, obs_dim)),
                act: Array2::zeros((b, act_dim)),
                next_obs: Array2::zeros((b, obs_dim)),
                pi_act: Array2::zeros((b, act_dim)),
                reward: vec![0.0; b],
                not_done: vec![0.0; b],
                target: vec![0.0; b],
                d_q: Array2::zeros((b, 1)),
                d_actor: Array2::zeros((b, act_dim)),
                states: vec![0; b],
                next_states: vec![0; b],
            },
            rng,
            ou_state: vec![0.0; act_dim],
            steps: 0,
            episodes: 0,
            updates: 0,
            actor_updates: 0,
            last_actor_loss: 0.0,
            last_u: vec![0.0; act_dim],
            ws_act: AutoWorkspace::default(),
            ws_actor: AutoWorkspace::default(),
            ws_actor_target: AutoWorkspace::default(),
            ws_critic: AutoWorkspace::default(),
            ws_critic_target: AutoWorkspace::default(),
            obs_space: obs_space.clone(),
            act_space: act_space.clone(),
            low,
            high,
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DdpgConfig {
        &self.cfg
    }

    /// Environment steps observed so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Critic updates so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Actor (and target) updates so far.
    pub fn actor_updates(&self) -> u64 {
        self.actor_updates
    }

    /// Transitions in the replay memory.
    pub fn replay_len(&self) -> usize {
        self.replay.len()
    }

    /// Transition `i` of the replay memory: `(obs, normalised action, reward, next obs,
    /// terminated)` (for tests and probes).
    pub fn replay_get(&self, i: usize) -> Option<ReplayRow<'_>> {
        let r = &self.replay;
        (i < r.len()).then(|| {
            let (d, k) = (r.obs_dim, r.act_dim);
            (
                &r.obs[i * d..(i + 1) * d],
                &r.act[i * k..(i + 1) * k],
                r.reward[i],
                &r.next_obs[i * d..(i + 1) * d],
                r.terminal[i],
            )
        })
    }

    /// The joint automaton states `(q, q')` of transition `i` of the replay memory (0
    /// without goals; for tests and probes).
    pub fn replay_states(&self, i: usize) -> Option<(u32, u32)> {
        let r = &self.replay;
        (i < r.len()).then(|| (r.state[i], r.next_state[i]))
    }

    /// The exploration noise scale σ now.
    pub fn noise_sigma(&self) -> f64 {
        self.cfg.noise.sigma.value(self.steps)
    }

    /// The online actor (its first network: the only one except with `network =
    /// "separate"`, where it is automaton state 0's).
    pub fn actor(&self) -> &Mlp {
        &self.actor.nets()[0]
    }

    /// The online actor with every network and how it reads the automaton state.
    pub fn actor_net(&self) -> &AutoNet {
        &self.actor
    }

    /// The online critics (one, or two with `twin_critics`; first networks as in
    /// [`Ddpg::actor`]).
    pub fn critics(&self) -> Vec<&Mlp> {
        self.critics.iter().map(|c| &c.nets()[0]).collect()
    }

    /// The target actor's first network, mutably (tests set its weights by hand).
    pub fn actor_target_mut(&mut self) -> &mut Mlp {
        &mut self.actor_target.nets_mut()[0]
    }

    /// The target critics' first networks, mutably (tests set their weights by hand).
    pub fn critic_targets_mut(&mut self) -> Vec<&mut Mlp> {
        self.critic_targets
            .iter_mut()
            .map(|c| &mut c.nets_mut()[0])
            .collect()
    }

    /// A copy of every network (actor, critics and their targets, with their optimiser
    /// state) without the replay memory, for model selection: keep the best one seen during
    /// training and put it back with [`Ddpg::restore_networks`].
    pub fn networks(&self) -> DdpgNetworks {
        DdpgNetworks {
            actor: self.actor.clone(),
            actor_target: self.actor_target.clone(),
            critics: self.critics.clone(),
            critic_targets: self.critic_targets.clone(),
        }
    }

    /// Puts back networks taken with [`Ddpg::networks`] from this agent; the replay memory,
    /// step counters and noise state stay as they are.
    pub fn restore_networks(&mut self, n: DdpgNetworks) {
        self.actor = n.actor;
        self.actor_target = n.actor_target;
        self.critics = n.critics;
        self.critic_targets = n.critic_targets;
    }

    /// Every network's parameters concatenated (actor, actor target, critics, critic
    /// targets), for determinism checks.
    pub fn all_params(&self) -> Vec<f32> {
        let mut v = Vec::new();
        for n in std::iter::once(&self.actor)
            .chain(std::iter::once(&self.actor_target))
            .chain(&self.critics)
            .chain(&self.critic_targets)
        {
            for m in n.nets() {
                v.extend_from_slice(m.params());
            }
        }
        v
    }

    fn to_env(&self, u: &[f32]) -> Vec<f32> {
        u.iter()
            .zip(self.low.iter().zip(&self.high))
            .map(|(u, (l, h))| l + (u.clamp(-1.0, 1.0) + 1.0) * 0.5 * (h - l))
            .collect()
    }

    fn to_unit(&self, a: &[f32]) -> Vec<f32> {
        a.iter()
            .zip(self.low.iter().zip(&self.high))
            .map(|(a, (l, h))| (2.0 * (a - l) / (h - l) - 1.0).clamp(-1.0, 1.0))
            .collect()
    }

    /// The greedy normalised action `tanh(μ(s, q))`.
    fn policy_unit(&mut self, obs: &Obs) -> Vec<f32> {
        let q = joint_state(&self.obs_space, obs);
        let z = self.actor.forward_one(&mut self.ws_act, &obs.features, q);
        z.iter().map(|z| z.tanh()).collect()
    }

    /// `Q1(s, a)` for an action in environment units (for probes and tests).
    pub fn q_value(&mut self, obs: &Obs, action: &[f32]) -> f32 {
        let u = self.to_unit(action);
        let q = joint_state(&self.obs_space, obs);
        let mut ws = AutoWorkspace::default();
        critic_forward(
            &self.critics[0],
            &mut ws,
            &Array2::from_shape_vec((1, obs.features.len()), obs.features.clone()).expect("1 row"),
            &ndarray::Array2::from_shape_vec((1, u.len()), u).expect("1 row"),
            &[q],
        )[0]
    }

    /// The critics' regression targets `y` (module doc) for the given next observations,
    /// rewards and termination flags, drawing TD3's smoothing noise from the agent's
    /// generator. Used by every update; public so tests can check the rule by hand.
    pub fn td_targets(
        &mut self,
        next_obs: &[Vec<f32>],
        reward: &[f32],
        terminated: &[bool],
    ) -> Vec<f32> {
        let n = next_obs.len();
        assert!(
            reward.len() == n && terminated.len() == n,
            "one reward and flag per row"
        );
        let d = self.replay.obs_dim;
        let mut x = Array2::zeros((n, d));
        for (j, o) in next_obs.iter().enumerate() {
            x.row_mut(j).assign(&ndarray::aview1(o));
        }
        let not_done: Vec<f32> = terminated
            .iter()
            .map(|t| if *t { 0.0 } else { 1.0 })
            .collect();
        self.targets_for(&x, &vec![0; n], reward, &not_done)
    }

    /// The target rule over explicit arrays (see [`Ddpg::td_targets`]).
    fn targets_for(
        &mut self,
        next_obs: &Array2<f32>,
        next_states: &[usize],
        reward: &[f32],
        not_done: &[f32],
    ) -> Vec<f32> {
        let n = next_obs.nrows();
        let k = self.replay.act_dim;
        // u' = tanh(μ_target(s', q')), optionally smoothed (TD3).
        let z = self
            .actor_target
            .forward(&mut self.ws_actor_target, next_obs.view(), next_states);
        let mut next_act = Array2::zeros((n, k));
        ndarray::Zip::from(&mut next_act)
            .and(z)
            .for_each(|u, z| *u = z.tanh());
        if self.cfg.target_noise > 0.0 {
            let (s, c) = (
                self.cfg.target_noise as f32,
                self.cfg.target_noise_clip as f32,
            );
            for u in &mut next_act {
                let e: f32 = StandardNormal.sample(&mut self.rng);
                *u = (*u + (s * e).clamp(-c, c)).clamp(-1.0, 1.0);
            }
        }
        // q' = Q1_target or min over the twin target critics.
        let mut q_next = vec![f32::INFINITY; n];
        for c in &self.critic_targets {
            let q = critic_forward(
                c,
                &mut self.ws_critic_target,
                next_obs,
                &next_act,
                next_states,
            );
            for (m, q) in q_next.iter_mut().zip(q) {
                *m = m.min(q);
            }
        }
        let gamma = self.cfg.gamma as f32;
        (0..n)
            .map(|j| reward[j] + gamma * not_done[j] * q_next[j])
            .collect()
    }

    /// One critic update (and, every `policy_delay`, one actor and target update) on a
    /// sampled minibatch; returns `(critic loss, mean Q)`.
    fn update(&mut self) -> Result<(f64, f64), AgentError> {
        let b = self.cfg.batch_size;
        {
            let m = &mut self.batch;
            let r = &self.replay;
            let (d, k, n) = (r.obs_dim, r.act_dim, r.len());
            for j in 0..b {
                let i = self.rng.random_range(0..n);
                m.obs
                    .row_mut(j)
                    .assign(&ndarray::aview1(&r.obs[i * d..(i + 1) * d]));
                m.act
                    .row_mut(j)
                    .assign(&ndarray::aview1(&r.act[i * k..(i + 1) * k]));
                m.next_obs
                    .row_mut(j)
                    .assign(&ndarray::aview1(&r.next_obs[i * d..(i + 1) * d]));
                m.reward[j] = r.reward[i];
                m.not_done[j] = if r.terminal[i] { 0.0 } else { 1.0 };
                m.states[j] = r.state[i] as usize;
                m.next_states[j] = r.next_state[i] as usize;
            }
        }
        let next_obs = std::mem::take(&mut self.batch.next_obs);
        let next_states = std::mem::take(&mut self.batch.next_states);
        let target = self.targets_for(
            &next_obs,
            &next_states,
            &self.batch.reward.clone(),
            &self.batch.not_done.clone(),
        );
        self.batch.next_states = next_states;
        self.batch.next_obs = next_obs;
        self.batch.target = target;
        // Critic regression: L = mean (Q_i(s, u) − y)², dL/dQ = 2(Q − y)/B, per critic.
        let (mut loss, mut q_sum) = (0.0f64, 0.0f64);
        let bf = b as f32;
        for i in 0..self.critics.len() {
            let m = &mut self.batch;
            let q = self.critics[i].forward_joined(
                &mut self.ws_critic,
                m.obs.view(),
                Some(m.act.view()),
                &m.states,
            );
            for j in 0..b {
                let e = q[[j, 0]] - m.target[j];
                if i == 0 {
                    q_sum += f64::from(q[[j, 0]]);
                }
                loss += f64::from(e * e) / b as f64;
                m.d_q[[j, 0]] = 2.0 * e / bf;
            }
            if !loss.is_finite() {
                return Err(AgentError::NonFinite {
                    what: "critic loss".into(),
                    step: self.steps,
                });
            }
            let c = &mut self.critics[i];
            c.zero_grad();
            c.backward(&mut self.ws_critic, m.d_q.view());
            self.clip(i + 1)?;
            self.critics[i].adam_step(self.cfg.critic_lr);
        }
        self.updates += 1;
        // Delayed actor update: ascend Q1(s, tanh(μ(s))).
        if self.updates % self.cfg.policy_delay == 0 {
            self.actor_step()?;
            let tau = self.cfg.tau as f32;
            self.actor_target.polyak_from(&self.actor, tau);
            for (t, c) in self.critic_targets.iter_mut().zip(&self.critics) {
                t.polyak_from(c, tau);
            }
            self.actor_updates += 1;
        }
        Ok((loss, q_sum / b as f64))
    }

    fn actor_step(&mut self) -> Result<(), AgentError> {
        let b = self.cfg.batch_size;
        let bf = b as f32;
        let m = &mut self.batch;
        let z = self
            .actor
            .forward(&mut self.ws_actor, m.obs.view(), &m.states);
        ndarray::Zip::from(&mut m.pi_act)
            .and(z)
            .for_each(|u, z| *u = z.tanh());
        let critic = &mut self.critics[0];
        let q = critic.forward_joined(
            &mut self.ws_critic,
            m.obs.view(),
            Some(m.pi_act.view()),
            &m.states,
        );
        let loss = -f64::from(q.sum()) / b as f64;
        if !loss.is_finite() {
            return Err(AgentError::NonFinite {
                what: "actor loss".into(),
                step: self.steps,
            });
        }
        self.last_actor_loss = loss;
        // dJ/du through the critic's joined input, then through tanh.
        m.d_q.fill(-1.0 / bf);
        critic.zero_grad();
        critic.backward(&mut self.ws_critic, m.d_q.view());
        let du = critic.extra_grad(&mut self.ws_critic).to_owned();
        ndarray::Zip::from(&mut m.d_actor)
            .and(&du)
            .and(&m.pi_act)
            .for_each(|d, g, u| *d = g * (1.0 - u * u));
        critic.zero_grad();
        self.actor.zero_grad();
        self.actor.backward(&mut self.ws_actor, m.d_actor.view());
        self.clip(0)?;
        self.actor.adam_step(self.cfg.actor_lr);
        Ok(())
    }

    /// Gradient check and optional clipping of network `which` (0 = actor, i+1 = critic i).
    fn clip(&mut self, which: usize) -> Result<(), AgentError> {
        let net = if which == 0 {
            &mut self.actor
        } else {
            &mut self.critics[which - 1]
        };
        let bound = self.cfg.max_grad_norm.unwrap_or(f64::INFINITY);
        let norm = net.grad_sq_norm().sqrt();
        // As `clip_grad_norm_`: scale by max_norm / (norm + 1e-6) when that is below 1.
        let coef = bound / (norm + 1e-6);
        if norm.is_finite() && coef < 1.0 {
            net.scale_grads(coef as f32);
        }
        if norm.is_finite() {
            Ok(())
        } else {
            Err(AgentError::NonFinite {
                what: if which == 0 {
                    "actor gradient".into()
                } else {
                    "critic gradient".into()
                },
                step: self.steps,
            })
        }
    }

    /// Writes every network (actor, critics, their targets; optimiser state of the trained
    /// ones) as one tensor file.
    fn write_weights(&self, path: &Path) -> Result<(), AgentError> {
        let mut w = TensorWriter::new();
        self.actor.save_flat(&mut w, "actor", true);
        self.actor_target.save_flat(&mut w, "actor_target", false);
        for (i, (c, t)) in self.critics.iter().zip(&self.critic_targets).enumerate() {
            c.save_flat(&mut w, &format!("critic{}", i + 1), true);
            t.save_flat(&mut w, &format!("critic{}_target", i + 1), false);
        }
        w.meta("format", FORMAT.to_string());
        w.write(path)
    }

    /// Reads the networks written by [`Ddpg::write_weights`] into `nets` (taken from this
    /// agent, so their shapes are checked against it).
    fn read_weights(nets: &mut DdpgNetworks, path: &Path) -> Result<(), AgentError> {
        let f = TensorFile::read(path)?;
        nets.actor.load_flat(&f, "actor", true)?;
        nets.actor_target.load_flat(&f, "actor_target", false)?;
        for (i, (c, t)) in nets
            .critics
            .iter_mut()
            .zip(&mut nets.critic_targets)
            .enumerate()
        {
            let name = format!("critic{}", i + 1);
            c.load_flat(&f, &name, true)?;
            t.load_flat(&f, &format!("{name}_target"), false)?;
        }
        Ok(())
    }

    fn paths(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
        (
            dir.join("ddpg.json"),
            dir.join("ddpg.safetensors"),
            dir.join("ddpg-replay.safetensors"),
        )
    }
}

/// `Q(s, u)` for a batch with automaton states `states`, as a vector.
fn critic_forward(
    net: &AutoNet,
    ws: &mut AutoWorkspace,
    obs: &Array2<f32>,
    act: &Array2<f32>,
    states: &[usize],
) -> Vec<f32> {
    net.forward_joined(ws, obs.view(), Some(act.view()), states)
        .iter()
        .copied()
        .collect()
}

impl Agent for Ddpg {
    fn name(&self) -> &'static str {
        if self.cfg.twin_critics || self.cfg.policy_delay > 1 || self.cfg.target_noise > 0.0 {
            "td3"
        } else {
            "ddpg"
        }
    }

    fn act(&mut self, obs: &Obs, explore: bool) -> Action {
        if !explore {
            let u = self.policy_unit(obs);
            return Action::Continuous(self.to_env(&u));
        }
        let k = self.low.len();
        let u: Vec<f32> = if self.steps < self.cfg.learning_starts {
            (0..k)
                .map(|_| self.rng.random_range(-1.0f32..=1.0))
                .collect()
        } else {
            let mut u = self.policy_unit(obs);
            let sigma = self.noise_sigma();
            match self.cfg.noise.kind {
                NoiseKind::Gaussian => {
                    for x in &mut u {
                        let e: f64 = StandardNormal.sample(&mut self.rng);
                        *x += (sigma * e) as f32;
                    }
                }
                NoiseKind::OrnsteinUhlenbeck => {
                    let (theta, dt) = (self.cfg.noise.theta, self.cfg.noise.dt);
                    for (x, s) in u.iter_mut().zip(&mut self.ou_state) {
                        let e: f64 = StandardNormal.sample(&mut self.rng);
                        *s += -theta * *s * dt + sigma * dt.sqrt() * e;
                        *x += *s as f32;
                    }
                }
                NoiseKind::None => {}
            }
            u.iter().map(|x| x.clamp(-1.0, 1.0)).collect()
        };
        self.last_u.clone_from(&u);
        Action::Continuous(self.to_env(&u))
    }

    fn observe(&mut self, t: &Transition<'_>) -> Result<Option<TrainStats>, AgentError> {
        if !t.reward.is_finite() {
            return Err(AgentError::NonFinite {
                what: "reward".into(),
                step: self.steps,
            });
        }
        let d = self.replay.obs_dim;
        if t.obs.features.len() != d || t.next_obs.features.len() != d {
            return Err(AgentError::UnsupportedSpace(format!(
                "observation of {} features, expected {d}",
                t.obs.features.len()
            )));
        }
        if t.next_obs.features.iter().any(|x| !x.is_finite()) {
            return Err(AgentError::NonFinite {
                what: "observation".into(),
                step: self.steps,
            });
        }
        let u = match t.action {
            Action::Continuous(a) if a.len() == self.low.len() => {
                // The action as sampled, unless the caller handed a different one.
                let env_last = self.to_env(&self.last_u);
                if env_last == *a {
                    self.last_u.clone()
                } else {
                    self.to_unit(a)
                }
            }
            other => {
                return Err(AgentError::UnsupportedSpace(format!(
                    "action {other:?} outside {}",
                    self.act_space.describe()
                )));
            }
        };
        let q = joint_state(&self.obs_space, t.obs) as u32;
        let nq = joint_state(&self.obs_space, t.next_obs) as u32;
        self.replay.push(
            &t.obs.features,
            q,
            &u,
            t.reward as f32,
            &t.next_obs.features,
            nq,
            t.terminated,
        );
        if self.cfg.crm {
            // Counterfactual experience: the same move, seen from every other automaton state.
            let n = self.obs_space.joint_automaton_states();
            for c in t.counterfactuals {
                if c.automata == t.obs.automata {
                    continue;
                }
                let cq = self.obs_space.joint_index(&c.automata);
                let cnq = self.obs_space.joint_index(&c.next_automata);
                if cq >= n || cnq >= n || !c.reward.is_finite() {
                    continue;
                }
                self.replay.push(
                    &t.obs.features,
                    cq as u32,
                    &u,
                    c.reward as f32,
                    &t.next_obs.features,
                    cnq as u32,
                    c.terminated,
                );
            }
        }
        self.steps += 1;
        if self.steps <= self.cfg.learning_starts || self.steps % self.cfg.train_freq != 0 {
            return Ok(None);
        }
        let mut last = (0.0, 0.0);
        for _ in 0..self.cfg.gradient_steps {
            last = self.update()?;
        }
        Ok(Some(TrainStats {
            values: vec![
                ("critic_loss", last.0),
                ("actor_loss", self.last_actor_loss),
                ("q_mean", last.1),
                ("noise_sigma", self.noise_sigma()),
                ("updates", self.updates as f64),
            ],
        }))
    }

    fn end_episode(&mut self) {
        self.episodes += 1;
        self.ou_state.fill(0.0);
    }

    fn schedules(&self) -> Vec<(&'static str, f64)> {
        vec![("noise_sigma", self.noise_sigma())]
    }

    fn save(&self, dir: &Path) -> Result<(), AgentError> {
        let (json, weights, replay) = Self::paths(dir);
        self.write_weights(&weights)?;
        if self.cfg.save_replay {
            let r = &self.replay;
            let n = r.len();
            let mut w = TensorWriter::new();
            w.add("obs", &[n, r.obs_dim], &r.obs);
            w.add("action", &[n, r.act_dim], &r.act);
            w.add("reward", &[n], &r.reward);
            w.add("next_obs", &[n, r.obs_dim], &r.next_obs);
            let t: Vec<f32> = r.terminal.iter().map(|b| f32::from(u8::from(*b))).collect();
            w.add("terminated", &[n], &t);
            let q: Vec<f32> = r.state.iter().map(|q| *q as f32).collect();
            w.add("state", &[n], &q);
            let q: Vec<f32> = r.next_state.iter().map(|q| *q as f32).collect();
            w.add("next_state", &[n], &q);
            w.write(&replay)?;
        }
        write_json(
            &json,
            &DdpgState {
                format: FORMAT,
                agent: self.name().into(),
                config: self.cfg.clone(),
                obs_space: space_text(&self.obs_space),
                action_space: space_text(&self.act_space),
                steps: self.steps,
                episodes: self.episodes,
                updates: self.updates,
                actor_updates: self.actor_updates,
                last_actor_loss: self.last_actor_loss,
                ou_state: self.ou_state.clone(),
                replay_next: self.replay.next,
                replay_saved: self.cfg.save_replay,
                rng: self.rng.clone(),
            },
        )
    }

    fn save_policy(&self, dir: &Path) -> Result<bool, AgentError> {
        self.write_weights(&dir.join(POLICY_FILE))?;
        Ok(true)
    }

    fn load_policy(&mut self, dir: &Path) -> Result<(), AgentError> {
        let mut nets = self.networks();
        Self::read_weights(&mut nets, &dir.join(POLICY_FILE))?;
        self.restore_networks(nets);
        Ok(())
    }

    fn greedy_policy(&self) -> Option<crate::greedy::GreedyPolicy<'_>> {
        Some(crate::greedy::GreedyPolicy {
            obs_space: &self.obs_space,
            head: crate::greedy::GreedyHead::TanhScaled {
                net: &self.actor,
                low: &self.low,
                high: &self.high,
            },
        })
    }

    fn load(&mut self, dir: &Path) -> Result<(), AgentError> {
        let (json, weights, replay) = Self::paths(dir);
        let st: DdpgState = read_json(&json)?;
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
            self.name(),
            &self.obs_space,
            &self.act_space,
        )?;
        // The critics' variant, then the actor's: each names the one that differs.
        for (saved_as, this_has, saved, this) in [
            ("", "this agent has", st.config.network, self.cfg.network),
            (
                "an actor of ",
                "this agent's actor has",
                st.config.actor_kind(),
                self.cfg.actor_kind(),
            ),
        ] {
            if saved != this {
                return Err(bad(format!(
                    "saved with {saved_as}network = {:?}, {this_has} network = {:?}: a \
                     checkpoint loads only into the network variant it was trained with",
                    saved.name(),
                    this.name()
                )));
            }
        }
        if st.config != self.cfg {
            return Err(bad("saved with a different DDPG configuration".into()));
        }
        if st.ou_state.len() != self.low.len() {
            return Err(bad("noise state of the wrong width".into()));
        }
        let mut next = self.clone();
        let mut nets = next.networks();
        Self::read_weights(&mut nets, &weights)?;
        next.restore_networks(nets);
        let (d, k) = (self.replay.obs_dim, self.replay.act_dim);
        next.replay = Replay::new(self.cfg.buffer_size, d, k);
        if st.replay_saved {
            let f = TensorFile::read(&replay)?;
            let n = f
                .shape("reward")
                .and_then(|s| s.first().copied())
                .unwrap_or(0);
            if n > self.cfg.buffer_size || st.replay_next >= self.cfg.buffer_size {
                return Err(bad(format!(
                    "replay memory of {n} transitions does not fit buffer_size {}",
                    self.cfg.buffer_size
                )));
            }
            let r = &mut next.replay;
            r.obs = f.get("obs", &[n, d])?;
            r.act = f.get("action", &[n, k])?;
            r.reward = f.get("reward", &[n])?;
            r.next_obs = f.get("next_obs", &[n, d])?;
            r.terminal = f
                .get("terminated", &[n])?
                .into_iter()
                .map(|x| x != 0.0)
                .collect();
            // Memories written before automaton states were stored hold state 0 throughout.
            let states = |name: &str| -> Result<Vec<u32>, AgentError> {
                Ok(if f.shape(name).is_some() {
                    f.get(name, &[n])?.into_iter().map(|x| x as u32).collect()
                } else {
                    vec![0; n]
                })
            };
            r.state = states("state")?;
            r.next_state = states("next_state")?;
            let n_states = self.obs_space.joint_automaton_states() as u32;
            if r.state.iter().chain(&r.next_state).any(|q| *q >= n_states) {
                return Err(bad(
                    "replay memory holds automaton states out of range".into()
                ));
            }
            r.next = st.replay_next;
        }
        next.steps = st.steps;
        next.episodes = st.episodes;
        next.updates = st.updates;
        next.actor_updates = st.actor_updates;
        next.last_actor_loss = st.last_actor_loss;
        next.ou_state = st.ou_state;
        next.rng = st.rng;
        *self = next;
        Ok(())
    }
}

#[cfg(test)]
mod tests;
