//! Update time of the three-colour Sapientino `mask` networks (10 features, 5 automaton
//! states × 64 units per hidden layer, 6 actions), batch 64, with the block path that
//! computes only each row's block, beside the dense products of the same widths (what
//! `Mlp` computed for a masked network before the block path: the mask only zeroed the
//! result):
//!
//! - a PPO minibatch update: tanh actor 10-320-320-6 and critic 10-320-320-1, forward,
//!   backward, global-norm clipping and Adam for both;
//! - a Double DQN update: ReLU Q-net 10-320-320-6, online and target forward passes on the
//!   next observations, online forward and backward on the observations, clipping, Adam;
//! - a batch-1 forward pass of the PPO actor (acting).
//!
//! ```text
//! cargo run --release -p navrl-agents --example mask_bench
//! ```
//!
//! Each case runs in rounds of 0.2 s after a warm-up; the best of five rounds is reported
//! (the machine is shared). Rows are spread over the 5 blocks uniformly at random.

use navrl_agents::nn::{Activation, Adam, AdamConfig, Mlp, MlpSpec, Workspace, clip_grad_norm};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
#[path = "support/timing.rs"]
mod timing;

fn time_per_iter(f: impl FnMut()) -> f64 {
    timing::time_per_iter(20, f)
}

const STATES: usize = 5;
const FEATURES: usize = 10;
const ACTIONS: usize = 6;
const BATCH: usize = 64;

fn spec(output: usize, act: Activation, blocks: usize) -> MlpSpec {
    let mut s = MlpSpec::new(FEATURES, &[64 * STATES, 64 * STATES], output, act);
    s.mask_blocks = blocks;
    s
}

/// One net with its optimiser and workspaces.
struct Net {
    mlp: Mlp,
    adam: Adam,
    ws: Workspace,
}

impl Net {
    fn new(spec: &MlpSpec, rng: &mut ChaCha8Rng) -> Self {
        let mlp = Mlp::new(spec, rng);
        let adam = Adam::new(AdamConfig::default(), mlp.params().len());
        Self {
            mlp,
            adam,
            ws: Workspace::default(),
        }
    }

    fn step(&mut self) {
        clip_grad_norm(&mut [self.mlp.grads_mut()], 0.5);
        let (p, g) = self.mlp.params_and_grads();
        self.adam.step(p, g, 1e-4);
    }
}

/// Seconds per PPO update, DQN update and batch-1 actor pass with `blocks` mask blocks
/// (1: the dense products of the same widths).
fn measure(blocks: usize) -> (f64, f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let x = Array2::from_shape_fn((BATCH, FEATURES), |_| rng.random_range(-1.0f32..1.0));
    let x_next = Array2::from_shape_fn((BATCH, FEATURES), |_| rng.random_range(-1.0f32..1.0));
    let states: Vec<usize> = (0..BATCH).map(|_| rng.random_range(0..STATES)).collect();
    let next_states: Vec<usize> = (0..BATCH).map(|_| rng.random_range(0..STATES)).collect();
    let bl = |s: &[usize]| -> Option<Vec<usize>> { (blocks > 1).then(|| s.to_vec()) };
    let (b, b_next) = (bl(&states), bl(&next_states));
    let d_pi = Array2::from_shape_fn((BATCH, ACTIONS), |_| rng.random_range(-1.0f32..1.0));
    let d_v = Array2::from_shape_fn((BATCH, 1), |_| rng.random_range(-1.0f32..1.0));

    let mut actor = Net::new(&spec(ACTIONS, Activation::Tanh, blocks), &mut rng);
    let mut critic = Net::new(&spec(1, Activation::Tanh, blocks), &mut rng);
    let ppo = time_per_iter(|| {
        for (net, d) in [(&mut actor, &d_pi), (&mut critic, &d_v)] {
            net.mlp.forward(&mut net.ws, x.view(), None, b.as_deref());
            net.mlp.zero_grad();
            net.mlp.backward(&mut net.ws, d.view());
            net.step();
        }
    });

    let mut online = Net::new(&spec(ACTIONS, Activation::Relu, blocks), &mut rng);
    let target = Mlp::new(&spec(ACTIONS, Activation::Relu, blocks), &mut rng);
    let (mut ws_next, mut ws_target) = (Workspace::default(), Workspace::default());
    let d_q = Array2::from_shape_fn((BATCH, ACTIONS), |_| rng.random_range(-1.0f32..1.0));
    let dqn = time_per_iter(|| {
        black_box(
            online
                .mlp
                .forward(&mut ws_next, x_next.view(), None, b_next.as_deref()),
        );
        black_box(target.forward(&mut ws_target, x_next.view(), None, b_next.as_deref()));
        online
            .mlp
            .forward(&mut online.ws, x.view(), None, b.as_deref());
        online.mlp.zero_grad();
        online.mlp.backward(&mut online.ws, d_q.view());
        online.step();
    });

    let x1 = x.slice(ndarray::s![..1, ..]);
    let b1 = (blocks > 1).then_some(&states[..1]);
    let mut ws1 = Workspace::default();
    let act = time_per_iter(|| {
        black_box(actor.mlp.forward(&mut ws1, x1, None, b1));
    });
    (ppo, dqn, act)
}

fn main() {
    let (ppo_b, dqn_b, act_b) = measure(STATES);
    let (ppo_d, dqn_d, act_d) = measure(1);
    println!("| case (5 states × 64 units, batch 64) | block path | dense products | speed-up |");
    println!("|---|---|---|---|");
    for (name, b, d) in [
        ("PPO update (actor + critic)", ppo_b, ppo_d),
        ("DQN update (3 forward, 1 backward)", dqn_b, dqn_d),
        ("PPO actor, batch-1 forward", act_b, act_d),
    ] {
        println!(
            "| {name} | {:.1} µs | {:.1} µs | {:.1}× |",
            b * 1e6,
            d * 1e6,
            d / b
        );
    }
}
