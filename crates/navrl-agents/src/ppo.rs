//! # PPO: proximal policy optimisation (Schulman et al., 2017, arXiv:1707.06347)
//!
//! One file, top to bottom as CleanRL writes it: hyperparameters, networks, acting, the
//! rollout, GAE, then the update. Defaults are Stable-Baselines3's (`PPO("MlpPolicy")`).
//!
//! **Policy and value.** Separate actor and critic MLPs (SB3's default `net_arch`
//! `[64, 64]`, tanh), each an [`AutoNet`] of the configured [`NetworkKind`]. Discrete action
//! spaces get a categorical over the actor's logits; box spaces a diagonal Gaussian with the
//! actor's output as mean and a learned, state-independent `log σ` (initial
//! `log_std_init`). Sampled Gaussian actions are clipped to the box for the environment,
//! while the unclipped sample is what is stored and scored (as SB3 does). Orthogonal
//! initialisation with gains √2 (hidden), 0.01 (policy output), 1 (value output).
//!
//! **Rollout.** `n_steps` transitions are collected, then learned from. At a truncation the
//! reward is augmented with `γ·V(s_final)` from the real final observation, and the episode
//! boundary is then treated as terminal (SB3's timeout handling); a termination bootstraps
//! nothing. GAE(λ) (Schulman et al., 2016), the reversed loop:
//!
//! ```text
//! δ_t = r_t + γ·V(s_{t+1})·(1 − done_t) − V(s_t)
//! A_t = δ_t + γλ·(1 − done_t)·A_{t+1},     R_t = A_t + V(s_t)
//! ```
//!
//! with `V(s_n)` the value of the observation after the last collected step.
//!
//! **Update.** `n_epochs` passes over the rollout in shuffled minibatches of `batch_size`,
//! advantages normalised per minibatch (`(A − mean)/(std + 1e-8)`, unbiased std). Loss:
//!
//! ```text
//! r = exp(log π(a|s) − log π_old(a|s))
//! L = mean max(−A·r, −A·clip(r, 1−ε, 1+ε))            (or, with kl_penalty: −A·r + β·KL(π_old‖π))
//!   + vf_coef · mean (R − V)²                           (V optionally clipped around V_old)
//!   − ent_coef · mean H(π)
//! ```
//!
//! then gradients of actor, critic and `log σ` together are clipped to global norm
//! `max_grad_norm` and one Adam step (ε = 1e-5, as SB3) is taken. The learning rate is
//! constant or annealed linearly over `anneal_lr_steps` environment steps. With
//! `target_kl`, the epochs stop early once a minibatch's approximate KL exceeds
//! `1.5·target_kl` (SB3's rule). With `kl_penalty` (the paper's section 4, the report's
//! section 3.1.3) the clipped term is replaced by the KL-penalised one and after each update
//! β is halved if the mean KL fell below `target/1.5` and doubled if it rose above
//! `target·1.5`.
//!
//! **Metrics** ([`TrainStats`] after each update, in this order): `policy_loss`,
//! `value_loss`, `entropy`, `approx_kl`, `clip_fraction`, `explained_variance`,
//! `learning_rate`, `grad_norm`, `kl_beta`.
//!
//! **Cost.** Acting: one actor and one critic forward pass per step. Updating:
//! `n_epochs·n_steps` rows forward and backward through both networks; with the defaults on
//! CartPole that is about 10 ms per 2,048 steps on one core (see `bench-notes/agents.md`).
//!
//! **Limits.** One environment (no vectorised collection); no observation or reward
//! normalisation; `act` with `explore = true` must be followed by `observe` of that action
//! (a mismatched transition is re-scored under the current policy, which is correct but not
//! what SB3 would store).
//!
//! ```
//! use navrl_agents::{Agent, driver::run_episode, ppo::{Ppo, PpoConfig}};
//! use navrl_env::{Env, classic::CartPole};
//! let mut env = CartPole::v1();
//! let cfg = PpoConfig { n_steps: 64, batch_size: 32, ..PpoConfig::default() };
//! let mut agent = Ppo::new(cfg, &env.observation_space(), &env.action_space(), 7).unwrap();
//! let s = run_episode(&mut env, &mut agent, Some(1), true, 500, |_, _| {}, |_| {}).unwrap();
//! assert!(s.length >= 8);
//! ```

use crate::checkpoint::{
    Identity, TensorFile, TensorWriter, check_identity, read_json, space_text, write_json,
};
use crate::dist;
use crate::network::{AutoNet, AutoWorkspace, MaskInit, NetworkKind, joint_state};
use crate::nn::{Activation, Adam, AdamConfig};
use crate::schedule::Linear;
use crate::{Agent, AgentError, TrainStats, Transition};
use navrl_env::{Action, Obs, ObsSpace, Space};
use ndarray::{Array2, s};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The adaptive KL penalty (PPO paper, section 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KlPenalty {
    /// Target KL divergence per update `d_targ`. Default 0.01.
    pub target: f64,
    /// Initial penalty coefficient β. Default 1.0.
    pub beta_init: f64,
}

impl Default for KlPenalty {
    fn default() -> Self {
        Self {
            target: 0.01,
            beta_init: 1.0,
        }
    }
}

/// PPO's hyperparameters. Defaults are SB3 2.x's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Adam learning rate. Default 3e-4.
    pub learning_rate: f64,
    /// Anneal the learning rate linearly to `final_learning_rate` over this many environment
    /// steps (CleanRL's `anneal_lr`); 0 keeps it constant. Default 0.
    pub anneal_lr_steps: u64,
    /// Learning rate at the end of the annealing. Default 0.
    pub final_learning_rate: f64,
    /// Steps collected per update. Default 2048.
    pub n_steps: usize,
    /// Minibatch size. Default 64.
    pub batch_size: usize,
    /// Passes over each rollout. Default 10.
    pub n_epochs: usize,
    /// Discount γ. Default 0.99.
    pub gamma: f64,
    /// GAE's λ. Default 0.95.
    pub gae_lambda: f64,
    /// Clipping ε of the probability ratio. Default 0.2.
    pub clip_range: f64,
    /// Clip the value prediction to within this distance of the old one; none by default.
    pub clip_range_vf: Option<f64>,
    /// Normalise advantages per minibatch. Default true.
    pub normalize_advantage: bool,
    /// Entropy bonus coefficient. Default 0.
    pub ent_coef: f64,
    /// Value loss coefficient. Default 0.5.
    pub vf_coef: f64,
    /// Global gradient-norm bound. Default 0.5.
    pub max_grad_norm: f64,
    /// Stop the epochs early when the approximate KL exceeds 1.5× this; none by default.
    pub target_kl: Option<f64>,
    /// Use the adaptive KL penalty instead of clipping; none (clipping) by default.
    pub kl_penalty: Option<KlPenalty>,
    /// Hidden layer widths (per automaton state for `mask`). Default `[64, 64]`.
    pub hidden: Vec<usize>,
    /// Hidden nonlinearity. Default tanh.
    pub activation: Activation,
    /// How the networks see the automaton state. Default `mask`.
    pub network: NetworkKind,
    /// Orthogonal initialisation (else PyTorch's default). Default true.
    pub ortho_init: bool,
    /// With `network = "mask"`: `"dense"` initialises the wide layers over their full width
    /// (the report's design); `"block"` rescales the layers after a masked one so that each
    /// automaton state's block starts as a network of the block's width would
    /// ([`AutoNet::init_block_fan_in`]; a full-width init, PyTorch's or orthogonal, leaves
    /// each block's rows `√S` times too small). Default `"dense"`.
    #[serde(skip_serializing_if = "MaskInit::is_dense")]
    pub mask_init: MaskInit,
    /// Initial `log σ` of Gaussian policies. Default 0.
    pub log_std_init: f64,
    /// Adam's ε. Default 1e-5 (SB3's PPO).
    pub adam_eps: f64,
    /// Every reward is multiplied by this before learning (SB3 users reach for
    /// `VecNormalize`; a constant scale keeps the policy unchanged and the value targets near
    /// 1, e.g. 0.002 for the report's `tg_reward` 500). Default 1.
    pub reward_scale: f64,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            learning_rate: 3e-4,
            anneal_lr_steps: 0,
            final_learning_rate: 0.0,
            n_steps: 2048,
            batch_size: 64,
            n_epochs: 10,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_range: 0.2,
            clip_range_vf: None,
            normalize_advantage: true,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            target_kl: None,
            kl_penalty: None,
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            network: NetworkKind::Mask,
            ortho_init: true,
            mask_init: MaskInit::Dense,
            log_std_init: 0.0,
            adam_eps: 1e-5,
            reward_scale: 1.0,
        }
    }
}

fn invalid(field: &str, message: impl Into<String>) -> AgentError {
    AgentError::InvalidConfig {
        field: field.into(),
        message: message.into(),
    }
}

impl PpoConfig {
    /// Checks every range; the error names the field.
    pub fn validate(&self) -> Result<(), AgentError> {
        let pos = |f: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(f, format!("must be positive and finite, got {v}")))
            }
        };
        let unit = |f: &str, v: f64| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(invalid(f, format!("must be in [0, 1], got {v}")))
            }
        };
        let nonneg = |f: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(invalid(f, format!("must be ≥ 0 and finite, got {v}")))
            }
        };
        pos("learning_rate", self.learning_rate)?;
        nonneg("final_learning_rate", self.final_learning_rate)?;
        for (f, v) in [
            ("n_steps", self.n_steps),
            ("batch_size", self.batch_size),
            ("n_epochs", self.n_epochs),
        ] {
            if v == 0 {
                return Err(invalid(f, "must be at least 1"));
            }
        }
        unit("gamma", self.gamma)?;
        unit("gae_lambda", self.gae_lambda)?;
        pos("clip_range", self.clip_range)?;
        if let Some(c) = self.clip_range_vf {
            pos("clip_range_vf", c)?;
        }
        nonneg("ent_coef", self.ent_coef)?;
        nonneg("vf_coef", self.vf_coef)?;
        pos("max_grad_norm", self.max_grad_norm)?;
        if let Some(t) = self.target_kl {
            pos("target_kl", t)?;
        }
        if let Some(k) = self.kl_penalty {
            pos("kl_penalty.target", k.target)?;
            pos("kl_penalty.beta_init", k.beta_init)?;
        }
        if self.hidden.contains(&0) {
            return Err(invalid("hidden", "widths must be at least 1"));
        }
        if !self.log_std_init.is_finite() {
            return Err(invalid("log_std_init", "must be finite"));
        }
        pos("reward_scale", self.reward_scale)?;
        pos("adam_eps", self.adam_eps)?;
        self.mask_init
            .check(self.network)
            .map_err(|m| invalid("mask_init", m))
    }
}

/// The kind of action distribution.
#[derive(Debug, Clone)]
enum Policy {
    Categorical {
        n: usize,
    },
    Gaussian {
        dim: usize,
        low: Vec<f32>,
        high: Vec<f32>,
    },
}

impl Policy {
    /// Width of the actor's output.
    fn out_dim(&self) -> usize {
        match self {
            Policy::Categorical { n } => *n,
            Policy::Gaussian { dim, .. } => *dim,
        }
    }

    /// Floats stored per action.
    fn act_dim(&self) -> usize {
        match self {
            Policy::Categorical { .. } => 1,
            Policy::Gaussian { dim, .. } => *dim,
        }
    }
}

/// The rollout buffer: `n_steps` rows of what the update needs.
#[derive(Debug, Clone)]
struct Rollout {
    pos: usize,
    features: Array2<f32>,
    states: Vec<usize>,
    actions: Array2<f32>,
    logp: Vec<f32>,
    values: Vec<f32>,
    rewards: Vec<f32>,
    /// The episode ended (terminated or truncated) after this step.
    dones: Vec<bool>,
    /// The old distribution (log-probabilities or means), for the KL penalty.
    dist: Array2<f32>,
    adv: Vec<f32>,
    ret: Vec<f32>,
}

impl Rollout {
    fn new(n: usize, f: usize, a: usize, d: usize) -> Self {
        Self {
            pos: 0,
            features: Array2::zeros((n, f)),
            states: vec![0; n],
            actions: Array2::zeros((n, a)),
            logp: vec![0.0; n],
            values: vec![0.0; n],
            rewards: vec![0.0; n],
            dones: vec![false; n],
            dist: Array2::zeros((n, d)),
            adv: vec![0.0; n],
            ret: vec![0.0; n],
        }
    }
}

/// Minibatch gathers and output gradients, sized `batch_size`, reused.
#[derive(Debug, Clone)]
struct Minibatch {
    features: Array2<f32>,
    states: Vec<usize>,
    d_actor: Array2<f32>,
    d_critic: Array2<f32>,
    logp: Vec<f32>,
}

/// What the last exploring `act` computed, to be stored by `observe`.
#[derive(Debug, Clone, Default)]
struct Pending {
    valid: bool,
    features: Vec<f32>,
    state: usize,
    raw: Vec<f32>,
    env_action: Option<Action>,
    logp: f32,
    value: f32,
    dist: Vec<f32>,
}

/// Counters and generator state written to `ppo.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct PpoState {
    format: u32,
    agent: String,
    config: PpoConfig,
    /// `Debug` renderings: JSON cannot hold the infinite bounds many boxes have.
    obs_space: String,
    action_space: String,
    steps: u64,
    updates: u64,
    episodes: u64,
    kl_beta: f64,
    rollout_pos: usize,
    rng: ChaCha8Rng,
}

const FORMAT: u32 = 1;

/// A PPO agent (see the module doc).
#[derive(Debug, Clone)]
pub struct Ppo {
    cfg: PpoConfig,
    obs_space: ObsSpace,
    act_space: Space,
    policy: Policy,
    actor: AutoNet,
    critic: AutoNet,
    log_std: Vec<f32>,
    log_std_grad: Vec<f32>,
    log_std_adam: Adam,
    rng: ChaCha8Rng,
    steps: u64,
    updates: u64,
    episodes: u64,
    kl_beta: f64,
    buf: Rollout,
    mb: Minibatch,
    order: Vec<usize>,
    pending: Pending,
    ws_act: AutoWorkspace,
    ws_val: AutoWorkspace,
    ws_actor: AutoWorkspace,
    ws_critic: AutoWorkspace,
    scratch: Vec<f32>,
}

impl Ppo {
    /// Builds an agent for the given spaces. Discrete and box action spaces are supported;
    /// a zero-sized one is refused with [`AgentError::UnsupportedSpace`].
    pub fn new(
        cfg: PpoConfig,
        obs_space: &ObsSpace,
        act_space: &Space,
        seed: u64,
    ) -> Result<Self, AgentError> {
        cfg.validate()?;
        let policy = match act_space {
            Space::Discrete { n } if *n >= 1 => Policy::Categorical { n: *n },
            Space::Box(b) if b.dim() >= 1 => Policy::Gaussian {
                dim: b.dim(),
                low: b.low.clone(),
                high: b.high.clone(),
            },
            other => {
                return Err(AgentError::UnsupportedSpace(format!(
                    "PPO needs a non-empty discrete or box action space, got {}",
                    other.describe()
                )));
            }
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let adam = AdamConfig {
            eps: cfg.adam_eps,
            ..AdamConfig::default()
        };
        let out = policy.out_dim();
        let mut actor = AutoNet::new(
            cfg.network,
            obs_space,
            &cfg.hidden,
            out,
            cfg.activation,
            adam,
            &mut rng,
        );
        let mut critic = AutoNet::new(
            cfg.network,
            obs_space,
            &cfg.hidden,
            1,
            cfg.activation,
            adam,
            &mut rng,
        );
        if cfg.ortho_init {
            let g = 2f64.sqrt();
            actor.init_orthogonal(g, 0.01, &mut rng);
            critic.init_orthogonal(g, 1.0, &mut rng);
        }
        if cfg.mask_init == MaskInit::Block {
            actor.init_block_fan_in();
            critic.init_block_fan_in();
        }
        let a_dim = policy.act_dim();
        let n_log_std = if matches!(policy, Policy::Gaussian { .. }) {
            out
        } else {
            0
        };
        let f = obs_space.features.dim();
        Ok(Self {
            buf: Rollout::new(cfg.n_steps, f, a_dim, out),
            mb: Minibatch {
                features: Array2::zeros((cfg.batch_size, f)),
                states: vec![0; cfg.batch_size],
                d_actor: Array2::zeros((cfg.batch_size, out)),
                d_critic: Array2::zeros((cfg.batch_size, 1)),
                logp: vec![0.0; out],
            },
            order: (0..cfg.n_steps).collect(),
            log_std: vec![cfg.log_std_init as f32; n_log_std],
            log_std_grad: vec![0.0; n_log_std],
            log_std_adam: Adam::new(adam, n_log_std),
            kl_beta: cfg.kl_penalty.map_or(0.0, |k| k.beta_init),
            obs_space: obs_space.clone(),
            act_space: act_space.clone(),
            policy,
            actor,
            critic,
            rng,
            steps: 0,
            updates: 0,
            episodes: 0,
            pending: Pending::default(),
            ws_act: AutoWorkspace::default(),
            ws_val: AutoWorkspace::default(),
            ws_actor: AutoWorkspace::default(),
            ws_critic: AutoWorkspace::default(),
            scratch: vec![0.0; out],
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PpoConfig {
        &self.cfg
    }

    /// Environment steps observed so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The learning rate at the current step.
    pub fn learning_rate(&self) -> f64 {
        if self.cfg.anneal_lr_steps == 0 {
            return self.cfg.learning_rate;
        }
        Linear {
            initial: self.cfg.learning_rate,
            final_value: self.cfg.final_learning_rate,
            duration: self.cfg.anneal_lr_steps,
        }
        .value(self.steps)
    }

    /// `V(s)` under the current critic.
    pub fn value(&mut self, obs: &Obs) -> f64 {
        let q = joint_state(&self.obs_space, obs);
        f64::from(self.critic.forward_one(&mut self.ws_val, &obs.features, q)[0])
    }

    /// Scores `raw` (an action in the policy's stored form) at `obs` into `pending`.
    fn score(&mut self, obs: &Obs, raw: &[f32]) {
        let q = joint_state(&self.obs_space, obs);
        let out = self.actor.forward_one(&mut self.ws_act, &obs.features, q);
        let p = &mut self.pending;
        p.dist.clear();
        match &self.policy {
            Policy::Categorical { .. } => {
                dist::log_softmax(out, &mut self.scratch);
                p.logp = self.scratch[raw[0] as usize];
                p.dist.extend_from_slice(&self.scratch);
            }
            Policy::Gaussian { .. } => {
                p.logp = dist::gaussian_log_prob(raw, out, &self.log_std) as f32;
                p.dist.extend_from_slice(out);
            }
        }
        p.features.clear();
        p.features.extend_from_slice(&obs.features);
        p.raw.clear();
        p.raw.extend_from_slice(raw);
        p.state = q;
        p.value = self.critic.forward_one(&mut self.ws_val, &obs.features, q)[0];
        p.valid = true;
    }

    /// Clips a raw Gaussian sample to the action box.
    fn to_env_action(&self, raw: &[f32]) -> Action {
        match &self.policy {
            Policy::Categorical { .. } => Action::Discrete(raw[0] as usize),
            Policy::Gaussian { low, high, .. } => Action::Continuous(
                raw.iter()
                    .zip(low.iter().zip(high))
                    .map(|(a, (l, h))| a.clamp(*l, *h))
                    .collect(),
            ),
        }
    }

    /// GAE(λ) over the full buffer, bootstrapping the last step from `last_value`.
    fn compute_gae(&mut self, last_value: f32) {
        let (gamma, lambda) = (self.cfg.gamma as f32, self.cfg.gae_lambda as f32);
        let b = &mut self.buf;
        let n = b.rewards.len();
        let mut last_gae = 0.0f32;
        // The reversed loop: A_t = δ_t + γλ(1 − done_t) A_{t+1}.
        for t in (0..n).rev() {
            let next_value = if t + 1 == n {
                last_value
            } else {
                b.values[t + 1]
            };
            let not_done = if b.dones[t] { 0.0 } else { 1.0 };
            let delta = b.rewards[t] + gamma * next_value * not_done - b.values[t];
            last_gae = delta + gamma * lambda * not_done * last_gae;
            b.adv[t] = last_gae;
            b.ret[t] = last_gae + b.values[t];
        }
    }

    /// The update: epochs over shuffled minibatches.
    fn train(&mut self) -> Result<TrainStats, AgentError> {
        let lr = self.learning_rate();
        let cfg = self.cfg.clone();
        let n = cfg.n_steps;
        let old_log_std = self.log_std.clone();
        let (mut pg_sum, mut v_sum, mut ent_sum, mut kl_sum, mut clip_sum) =
            (0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut batches, mut norm_last) = (0usize, 0.0f64);
        let mut epoch_kl = (0.0, 0usize);
        'epochs: for _epoch in 0..cfg.n_epochs {
            epoch_kl = (0.0, 0);
            // Fisher-Yates shuffle of the row order (from the identity, so that the order
            // depends only on the generator's state).
            for (i, o) in self.order.iter_mut().enumerate() {
                *o = i;
            }
            for i in (1..n).rev() {
                let j = self.rng.random_range(0..=i);
                self.order.swap(i, j);
            }
            for start in (0..n).step_by(cfg.batch_size) {
                let k = cfg.batch_size.min(n - start);
                let st = self.minibatch_step(start, k, lr, &old_log_std)?;
                if let Some(t) = cfg.target_kl
                    && st.approx_kl > 1.5 * t
                {
                    // SB3: stop before applying this minibatch's step.
                    break 'epochs;
                }
                self.apply_step(lr, st.grad_norm)?;
                pg_sum += st.pg;
                v_sum += st.v;
                ent_sum += st.entropy;
                kl_sum += st.approx_kl;
                clip_sum += st.clip_frac;
                epoch_kl.0 += st.kl;
                epoch_kl.1 += 1;
                batches += 1;
                norm_last = st.grad_norm;
            }
        }
        if let Some(k) = cfg.kl_penalty
            && epoch_kl.1 > 0
        {
            let d = epoch_kl.0 / epoch_kl.1 as f64;
            if d < k.target / 1.5 {
                self.kl_beta /= 2.0;
            } else if d > k.target * 1.5 {
                self.kl_beta *= 2.0;
            }
        }
        self.updates += 1;
        let b = &self.buf;
        let mean_r = b.ret.iter().map(|v| f64::from(*v)).sum::<f64>() / n as f64;
        let var_r = b
            .ret
            .iter()
            .map(|v| (f64::from(*v) - mean_r).powi(2))
            .sum::<f64>()
            / n as f64;
        let diffs: Vec<f64> = b
            .ret
            .iter()
            .zip(&b.values)
            .map(|(r, v)| f64::from(r - v))
            .collect();
        let mean_d = diffs.iter().sum::<f64>() / n as f64;
        let var_d = diffs.iter().map(|d| (d - mean_d).powi(2)).sum::<f64>() / n as f64;
        let ev = if var_r == 0.0 {
            f64::NAN
        } else {
            1.0 - var_d / var_r
        };
        let m = batches.max(1) as f64;
        Ok(TrainStats {
            values: vec![
                ("policy_loss", pg_sum / m),
                ("value_loss", v_sum / m),
                ("entropy", ent_sum / m),
                ("approx_kl", kl_sum / m),
                ("clip_fraction", clip_sum / m),
                ("explained_variance", ev),
                ("learning_rate", lr),
                ("grad_norm", norm_last),
                ("kl_beta", self.kl_beta),
            ],
        })
    }

    /// Forward, loss and backward for rows `order[start..start+k]`; gradients are left in
    /// the networks (not yet applied).
    fn minibatch_step(
        &mut self,
        start: usize,
        k: usize,
        _lr: f64,
        old_log_std: &[f32],
    ) -> Result<StepStats, AgentError> {
        let cfg = &self.cfg;
        let idx = &self.order[start..start + k];
        let b = &self.buf;
        let mb = &mut self.mb;
        for (j, &i) in idx.iter().enumerate() {
            mb.features.row_mut(j).assign(&b.features.row(i));
            mb.states[j] = b.states[i];
        }
        // Per-minibatch advantage normalisation (unbiased std, as torch's .std()).
        let (mut mean, mut std) = (0.0f64, 1.0f64);
        if cfg.normalize_advantage && k > 1 {
            mean = idx.iter().map(|&i| f64::from(b.adv[i])).sum::<f64>() / k as f64;
            let var = idx
                .iter()
                .map(|&i| (f64::from(b.adv[i]) - mean).powi(2))
                .sum::<f64>()
                / (k - 1) as f64;
            std = var.sqrt() + 1e-8;
        } else if !cfg.normalize_advantage {
            std = 1.0;
        }
        let feats = mb.features.slice(s![..k, ..]);
        let out = self
            .actor
            .forward(&mut self.ws_actor, feats, &mb.states[..k]);
        let kf = k as f64;
        let (clip, beta) = (cfg.clip_range, self.kl_beta);
        let use_kl = cfg.kl_penalty.is_some();
        let (mut pg, mut ent, mut akl, mut kl, mut clipped) = (0.0, 0.0, 0.0, 0.0, 0.0);
        self.log_std_grad.fill(0.0);
        for (j, &i) in idx.iter().enumerate() {
            let a_hat = (f64::from(b.adv[i]) - mean) / std;
            let row = out.row(j);
            let row = row.as_slice().expect("contiguous");
            let mut drow = mb.d_actor.row_mut(j);
            let drow = drow.as_slice_mut().expect("contiguous");
            // log π_new(a|s), entropy, KL(old‖new) and their gradients w.r.t. the outputs.
            let (logp, h, kl_i) = match &self.policy {
                Policy::Categorical { .. } => {
                    dist::log_softmax(row, &mut mb.logp);
                    let a = b.actions[[i, 0]] as usize;
                    let old = b.dist.row(i);
                    let old = old.as_slice().expect("contiguous");
                    (
                        f64::from(mb.logp[a]),
                        dist::categorical_entropy(&mb.logp),
                        dist::categorical_kl(old, &mb.logp),
                    )
                }
                Policy::Gaussian { .. } => {
                    let a = b.actions.row(i);
                    let a = a.as_slice().expect("contiguous");
                    let old = b.dist.row(i);
                    let old = old.as_slice().expect("contiguous");
                    (
                        dist::gaussian_log_prob(a, row, &self.log_std),
                        dist::gaussian_entropy(&self.log_std),
                        dist::gaussian_kl(old, old_log_std, row, &self.log_std),
                    )
                }
            };
            let log_ratio = logp - f64::from(b.logp[i]);
            let ratio = log_ratio.exp();
            // Clipped surrogate: max(−A·r, −A·clip(r)); its gradient flows only through the
            // unclipped branch, and vanishes when the clipped branch is larger and r is
            // outside [1−ε, 1+ε].
            let (loss_i, g_logp) = if use_kl {
                (-a_hat * ratio + beta * kl_i, -a_hat * ratio / kf)
            } else {
                let l1 = -a_hat * ratio;
                let l2 = -a_hat * ratio.clamp(1.0 - clip, 1.0 + clip);
                let outside = !(1.0 - clip..=1.0 + clip).contains(&ratio);
                let g = if l2 > l1 && outside {
                    0.0
                } else {
                    -a_hat * ratio / kf
                };
                (l1.max(l2), g)
            };
            pg += loss_i;
            ent += h;
            kl += kl_i;
            akl += (ratio - 1.0) - log_ratio;
            if (ratio - 1.0).abs() > clip {
                clipped += 1.0;
            }
            let g_ent = -cfg.ent_coef / kf; // d(−ent_coef·mean H)/dH_i
            let g_kl = if use_kl { beta / kf } else { 0.0 };
            match &self.policy {
                Policy::Categorical { .. } => {
                    let a = b.actions[[i, 0]] as usize;
                    let old = b.dist.row(i);
                    for (c, d) in drow.iter_mut().enumerate() {
                        let lp = f64::from(mb.logp[c]);
                        let p = lp.exp();
                        let onehot = if c == a { 1.0 } else { 0.0 };
                        let dlogp = onehot - p;
                        let dh = -p * (lp + h);
                        let dkl = p - f64::from(old[c]).exp();
                        *d = (g_logp * dlogp + g_ent * dh + g_kl * dkl) as f32;
                    }
                }
                Policy::Gaussian { .. } => {
                    let old = b.dist.row(i);
                    for (c, d) in drow.iter_mut().enumerate() {
                        let (a, mu) = (f64::from(b.actions[[i, c]]), f64::from(row[c]));
                        let ls = f64::from(self.log_std[c]);
                        let var = (2.0 * ls).exp();
                        let mu_old = f64::from(old[c]);
                        let var_old = (2.0 * f64::from(old_log_std[c])).exp();
                        *d = (g_logp * (a - mu) / var + g_kl * (mu - mu_old) / var) as f32;
                        let dls = g_logp * ((a - mu).powi(2) / var - 1.0)
                            + g_ent
                            + g_kl * (1.0 - (var_old + (mu_old - mu).powi(2)) / var);
                        self.log_std_grad[c] += dls as f32;
                    }
                }
            }
        }
        // Value loss, optionally clipped around the old value (SB3's form).
        let v = self
            .critic
            .forward(&mut self.ws_critic, feats, &mb.states[..k]);
        let mut vl = 0.0;
        for (j, &i) in idx.iter().enumerate() {
            let (vn, vo, r) = (
                f64::from(v[[j, 0]]),
                f64::from(b.values[i]),
                f64::from(b.ret[i]),
            );
            let (pred, pass) = match cfg.clip_range_vf {
                Some(c) => {
                    let d = vn - vo;
                    (vo + d.clamp(-c, c), d.abs() <= c)
                }
                None => (vn, true),
            };
            vl += (r - pred).powi(2);
            mb.d_critic[[j, 0]] = if pass {
                (cfg.vf_coef * 2.0 * (pred - r) / kf) as f32
            } else {
                0.0
            };
        }
        let (pg, vl, ent) = (pg / kf, vl / kf, ent / kf);
        let loss = pg + cfg.vf_coef * vl - cfg.ent_coef * ent;
        if !loss.is_finite() {
            return Err(AgentError::NonFinite {
                what: format!("PPO loss (policy {pg}, value {vl}, entropy {ent})"),
                step: self.steps,
            });
        }
        self.actor.zero_grad();
        self.critic.zero_grad();
        self.actor
            .backward(&mut self.ws_actor, mb.d_actor.slice(s![..k, ..]));
        self.critic
            .backward(&mut self.ws_critic, mb.d_critic.slice(s![..k, ..]));
        let sq = self.actor.grad_sq_norm()
            + self.critic.grad_sq_norm()
            + self
                .log_std_grad
                .iter()
                .map(|g| f64::from(*g).powi(2))
                .sum::<f64>();
        Ok(StepStats {
            pg,
            v: vl,
            entropy: ent,
            approx_kl: akl / kf,
            kl: kl / kf,
            clip_frac: clipped / kf,
            grad_norm: sq.sqrt(),
        })
    }

    /// Clips the gradients to the global norm and takes one Adam step.
    fn apply_step(&mut self, lr: f64, norm: f64) -> Result<(), AgentError> {
        if !norm.is_finite() {
            return Err(AgentError::NonFinite {
                what: "PPO gradient norm".into(),
                step: self.steps,
            });
        }
        let coef = self.cfg.max_grad_norm / (norm + 1e-6);
        if coef < 1.0 {
            let c = coef as f32;
            self.actor.scale_grads(c);
            self.critic.scale_grads(c);
            for g in &mut self.log_std_grad {
                *g *= c;
            }
        }
        self.actor.adam_step(lr);
        self.critic.adam_step(lr);
        if !self.log_std.is_empty() {
            self.log_std_adam
                .step(&mut self.log_std, &self.log_std_grad, lr);
        }
        Ok(())
    }

    fn weights_path(dir: &Path) -> std::path::PathBuf {
        dir.join("ppo.safetensors")
    }
}

/// Scalars of one minibatch.
#[derive(Debug, Clone, Copy)]
struct StepStats {
    pg: f64,
    v: f64,
    entropy: f64,
    approx_kl: f64,
    kl: f64,
    clip_frac: f64,
    grad_norm: f64,
}

impl Agent for Ppo {
    fn name(&self) -> &'static str {
        "ppo"
    }

    fn act(&mut self, obs: &Obs, explore: bool) -> Action {
        let q = joint_state(&self.obs_space, obs);
        let out = self.actor.forward_one(&mut self.ws_act, &obs.features, q);
        if !explore {
            return match &self.policy {
                Policy::Categorical { .. } => Action::Discrete(dist::argmax(out)),
                Policy::Gaussian { .. } => {
                    let mean = out.to_vec();
                    self.to_env_action(&mean)
                }
            };
        }
        let mut raw = std::mem::take(&mut self.pending.raw);
        raw.clear();
        match &self.policy {
            Policy::Categorical { .. } => {
                dist::log_softmax(out, &mut self.scratch);
                raw.push(dist::sample_categorical(&self.scratch, &mut self.rng) as f32);
            }
            Policy::Gaussian { dim, .. } => {
                raw.resize(*dim, 0.0);
                dist::sample_gaussian(out, &self.log_std, &mut self.rng, &mut raw);
            }
        }
        self.score(obs, &raw);
        let action = self.to_env_action(&raw);
        self.pending.raw = raw;
        self.pending.env_action = Some(action.clone());
        action
    }

    fn observe(&mut self, t: &Transition<'_>) -> Result<Option<TrainStats>, AgentError> {
        if !t.reward.is_finite() {
            return Err(AgentError::NonFinite {
                what: "reward".into(),
                step: self.steps,
            });
        }
        let matches = self.pending.valid
            && self.pending.features == t.obs.features
            && self.pending.env_action.as_ref() == Some(t.action);
        if !matches {
            let raw: Vec<f32> = match t.action {
                Action::Discrete(a) => vec![*a as f32],
                Action::Continuous(v) => v.clone(),
            };
            if raw.len() != self.policy.act_dim() || !self.act_space.contains(t.action) {
                return Err(AgentError::UnsupportedSpace(format!(
                    "action {:?} outside {}",
                    t.action,
                    self.act_space.describe()
                )));
            }
            self.score(t.obs, &raw);
        }
        let mut reward = t.reward * self.cfg.reward_scale;
        if t.truncated && !t.terminated {
            // Timeout: bootstrap from the real final observation (SB3's handling).
            reward += self.cfg.gamma * self.value(t.next_obs);
        }
        let done = t.terminated || t.truncated;
        let p = &self.pending;
        let b = &mut self.buf;
        let i = b.pos;
        b.features.row_mut(i).assign(&ndarray::aview1(&p.features));
        b.states[i] = p.state;
        b.actions.row_mut(i).assign(&ndarray::aview1(&p.raw));
        b.logp[i] = p.logp;
        b.values[i] = p.value;
        b.dist.row_mut(i).assign(&ndarray::aview1(&p.dist));
        b.rewards[i] = reward as f32;
        b.dones[i] = done;
        b.pos += 1;
        self.pending.valid = false;
        self.steps += 1;
        if self.buf.pos < self.cfg.n_steps {
            return Ok(None);
        }
        let last_value = if done {
            0.0
        } else {
            self.value(t.next_obs) as f32
        };
        self.compute_gae(last_value);
        let stats = self.train()?;
        self.buf.pos = 0;
        if !(self.actor.params_finite() && self.critic.params_finite()) {
            return Err(AgentError::NonFinite {
                what: "PPO parameters".into(),
                step: self.steps,
            });
        }
        Ok(Some(stats))
    }

    fn end_episode(&mut self) {
        self.episodes += 1;
    }

    fn schedules(&self) -> Vec<(&'static str, f64)> {
        let mut v = vec![("learning_rate", self.learning_rate())];
        if self.cfg.kl_penalty.is_some() {
            v.push(("kl_beta", self.kl_beta));
        }
        v
    }

    fn save(&self, dir: &Path) -> Result<(), AgentError> {
        let mut w = TensorWriter::new();
        self.actor.save(&mut w, "actor", true);
        self.critic.save(&mut w, "critic", true);
        if !self.log_std.is_empty() {
            let n = self.log_std.len();
            w.add("log_std", &[n], &self.log_std);
            let (m, v) = self.log_std_adam.moments();
            w.add("log_std.adam.m", &[n], m);
            w.add("log_std.adam.v", &[n], v);
            w.meta("log_std.adam.t", self.log_std_adam.steps().to_string());
        }
        // The partial rollout, so that training continues exactly.
        let b = &self.buf;
        let k = b.pos;
        let f = b.features.ncols();
        w.add(
            "rollout.features",
            &[k, f],
            &b.features.as_slice().expect("contiguous")[..k * f],
        );
        let st: Vec<f32> = b.states[..k].iter().map(|q| *q as f32).collect();
        w.add("rollout.states", &[k], &st);
        let a = b.actions.ncols();
        w.add(
            "rollout.actions",
            &[k, a],
            &b.actions.as_slice().expect("contiguous")[..k * a],
        );
        w.add("rollout.logp", &[k], &b.logp[..k]);
        w.add("rollout.values", &[k], &b.values[..k]);
        w.add("rollout.rewards", &[k], &b.rewards[..k]);
        let dn: Vec<f32> = b.dones[..k]
            .iter()
            .map(|d| f32::from(u8::from(*d)))
            .collect();
        w.add("rollout.dones", &[k], &dn);
        let d = b.dist.ncols();
        w.add(
            "rollout.dist",
            &[k, d],
            &b.dist.as_slice().expect("contiguous")[..k * d],
        );
        w.meta("format", FORMAT.to_string());
        w.write(&Self::weights_path(dir))?;
        write_json(
            &dir.join("ppo.json"),
            &PpoState {
                format: FORMAT,
                agent: "ppo".into(),
                config: self.cfg.clone(),
                obs_space: space_text(&self.obs_space),
                action_space: space_text(&self.act_space),
                steps: self.steps,
                updates: self.updates,
                episodes: self.episodes,
                kl_beta: self.kl_beta,
                rollout_pos: self.buf.pos,
                rng: self.rng.clone(),
            },
        )
    }

    fn greedy_policy(&self) -> Option<crate::greedy::GreedyPolicy<'_>> {
        use crate::greedy::{GreedyHead, GreedyPolicy};
        let head = match &self.policy {
            Policy::Categorical { .. } => GreedyHead::Logits(&self.actor),
            Policy::Gaussian { low, high, .. } => GreedyHead::GaussianMean {
                net: &self.actor,
                low,
                high,
            },
        };
        Some(GreedyPolicy {
            obs_space: &self.obs_space,
            head,
        })
    }

    fn load(&mut self, dir: &Path) -> Result<(), AgentError> {
        let json = dir.join("ppo.json");
        let st: PpoState = read_json(&json)?;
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
            "ppo",
            &self.obs_space,
            &self.act_space,
        )?;
        if st.rollout_pos > self.cfg.n_steps {
            return Err(bad(format!(
                "rollout of {} rows, n_steps is {}",
                st.rollout_pos, self.cfg.n_steps
            )));
        }
        // Read everything into a copy first, so a failed load leaves `self` untouched.
        let mut next = self.clone();
        let f = TensorFile::read(&Self::weights_path(dir))?;
        next.actor.load(&f, "actor", true)?;
        next.critic.load(&f, "critic", true)?;
        if !next.log_std.is_empty() {
            let n = next.log_std.len();
            f.read_into("log_std", &[n], &mut next.log_std)?;
            let m = f.get("log_std.adam.m", &[n])?;
            let v = f.get("log_std.adam.v", &[n])?;
            let t = f
                .metadata()
                .get("log_std.adam.t")
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| bad("log_std.adam.t missing".into()))?;
            next.log_std_adam.restore(&m, &v, t);
        }
        let k = st.rollout_pos;
        let b = &mut next.buf;
        let (fd, ad, dd) = (b.features.ncols(), b.actions.ncols(), b.dist.ncols());
        f.read_into(
            "rollout.features",
            &[k, fd],
            &mut b.features.as_slice_mut().expect("contiguous")[..k * fd],
        )?;
        f.read_into(
            "rollout.actions",
            &[k, ad],
            &mut b.actions.as_slice_mut().expect("contiguous")[..k * ad],
        )?;
        f.read_into(
            "rollout.dist",
            &[k, dd],
            &mut b.dist.as_slice_mut().expect("contiguous")[..k * dd],
        )?;
        f.read_into("rollout.logp", &[k], &mut b.logp[..k])?;
        f.read_into("rollout.values", &[k], &mut b.values[..k])?;
        f.read_into("rollout.rewards", &[k], &mut b.rewards[..k])?;
        for (dst, v) in b.states.iter_mut().zip(f.get("rollout.states", &[k])?) {
            *dst = v as usize;
        }
        for (dst, v) in b.dones.iter_mut().zip(f.get("rollout.dones", &[k])?) {
            *dst = v != 0.0;
        }
        b.pos = k;
        next.steps = st.steps;
        next.updates = st.updates;
        next.episodes = st.episodes;
        next.kl_beta = st.kl_beta;
        next.rng = st.rng;
        next.pending = Pending::default();
        *self = next;
        Ok(())
    }
}

/// A read-only view of the rollout's advantages and returns (for tests).
#[cfg(test)]
impl Ppo {
    fn gae_view(&self) -> (ndarray::ArrayView2<'_, f32>, &[f32], &[f32]) {
        (self.buf.features.view(), &self.buf.adv, &self.buf.ret)
    }
}

#[cfg(test)]
mod tests;
