//! What an agent's greedy (deterministic) `act` computes, as data: the network and the head
//! applied to its output. Front ends read it to take a policy out of navrl (navrl-runner's
//! `export` writes it as an ONNX graph) and to report the agent's raw outputs beside its
//! actions.
//!
//! [`Agent::greedy_policy`](crate::Agent::greedy_policy) returns it for PPO, Double DQN and
//! DDPG/TD3; tabular agents have no network and return `None`. The weights are read through
//! [`AutoNet::nets`] and [`crate::nn::Mlp::params`] / [`crate::nn::Mlp::tensor_layout`] (PyTorch's `[out, in]`
//! layout), the layout through [`AutoNet::kind`] and [`crate::nn::Mlp::spec`].

use crate::network::AutoNet;
use navrl_env::ObsSpace;

/// An agent's deterministic policy: `head(net(features, automaton state))`.
#[derive(Debug, Clone, Copy)]
pub struct GreedyPolicy<'a> {
    /// The observation space the network was built for (feature width, automaton sizes).
    pub obs_space: &'a ObsSpace,
    /// The network and what greedy acting does with its output.
    pub head: GreedyHead<'a>,
}

/// The network and the map from its output to the greedy action.
#[derive(Debug, Clone, Copy)]
pub enum GreedyHead<'a> {
    /// Double DQN: the output is Q-values; the action is their argmax (the first on ties).
    QValues(&'a AutoNet),
    /// PPO with a discrete action space: the output is the categorical's logits; the action
    /// is their argmax (the first on ties).
    Logits(&'a AutoNet),
    /// PPO with a box action space: the output is the Gaussian's mean; the action is the
    /// mean clamped to `[low, high]` per dimension.
    GaussianMean {
        /// The actor.
        net: &'a AutoNet,
        /// The action box's lower bounds.
        low: &'a [f32],
        /// The action box's upper bounds.
        high: &'a [f32],
    },
    /// DDPG/TD3: `u = tanh(μ(features, q))`, and the action is
    /// `low + (clamp(u, −1, 1) + 1)·0.5·(high − low)`, in that order of operations.
    TanhScaled {
        /// The actor `μ` (linear output, before `tanh`).
        net: &'a AutoNet,
        /// The action box's lower bounds.
        low: &'a [f32],
        /// The action box's upper bounds.
        high: &'a [f32],
    },
}
