//! Micro-benchmarks of the hand-written networks, the cases issue 4 measured for PyTorch,
//! candle, burn and tch on this machine:
//!
//! - a batch-64 update (forward, backward, clipping, Adam) of an 8-64-64-5 tanh MLP;
//! - batch-1 inference of the same network;
//! - a DDPG-sized update: two ReLU nets with three hidden layers of 512 (actor 24→2, critic 24+2→1 with the
//!   action joined at the second layer), batch 128, forward and backward through both.
//!
//! ```text
//! cargo run --release -p navrl-agents --example nn_bench
//! ```
//!
//! Each case runs for about a second after a warm-up; the best of five such rounds is
//! reported (the machine is shared).

use navrl_agents::nn::{
    Activation, Adam, AdamConfig, Join, Mlp, MlpSpec, Workspace, clip_grad_norm,
};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
#[path = "support/timing.rs"]
mod timing;

fn time_per_iter(f: impl FnMut()) -> f64 {
    timing::time_per_iter(50, f)
}

fn main() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let spec = MlpSpec::new(8, &[64, 64], 5, Activation::Tanh);
    let mut net = Mlp::new(&spec, &mut rng);
    let mut adam = Adam::new(AdamConfig::default(), net.params().len());
    let x = Array2::from_shape_fn((64, 8), |_| rng.random_range(-1.0f32..1.0));
    let dy = Array2::from_shape_fn((64, 5), |_| rng.random_range(-1.0f32..1.0));
    let mut ws = Workspace::default();
    let update = time_per_iter(|| {
        net.forward(&mut ws, x.view(), None, None);
        net.zero_grad();
        net.backward(&mut ws, dy.view());
        clip_grad_norm(&mut [net.grads_mut()], 0.5);
        let (p, g) = net.params_and_grads();
        adam.step(p, g, 1e-4);
    });
    let x1 = Array2::from_shape_fn((1, 8), |_| rng.random_range(-1.0f32..1.0));
    let mut ws1 = Workspace::default();
    let infer = time_per_iter(|| {
        black_box(net.forward(&mut ws1, x1.view(), None, None));
    });

    let actor_spec = MlpSpec::new(24, &[512, 512, 512], 2, Activation::Relu);
    let mut critic_spec = MlpSpec::new(24, &[512, 512, 512], 1, Activation::Relu);
    critic_spec.join = Some(Join { layer: 1, dim: 2 });
    let mut actor = Mlp::new(&actor_spec, &mut rng);
    let mut critic = Mlp::new(&critic_spec, &mut rng);
    let mut a_adam = Adam::new(AdamConfig::default(), actor.params().len());
    let mut c_adam = Adam::new(AdamConfig::default(), critic.params().len());
    let s = Array2::from_shape_fn((128, 24), |_| rng.random_range(-1.0f32..1.0));
    let a = Array2::from_shape_fn((128, 2), |_| rng.random_range(-1.0f32..1.0));
    let dq = Array2::from_elem((128, 1), 1.0 / 128.0);
    let (mut wa, mut wc) = (Workspace::default(), Workspace::default());
    let ddpg = time_per_iter(|| {
        // Critic step on (s, a).
        critic.forward(&mut wc, s.view(), Some(a.view()), None);
        critic.zero_grad();
        critic.backward(&mut wc, dq.view());
        let (p, g) = critic.params_and_grads();
        c_adam.step(p, g, 1e-3);
        // Actor step through the critic: dQ/da back into the actor.
        let pi = actor.forward(&mut wa, s.view(), None, None).to_owned();
        critic.forward(&mut wc, s.view(), Some(pi.view()), None);
        critic.backward(&mut wc, dq.view());
        let da = wc.extra_grad(Join { layer: 1, dim: 2 }).mapv(|v| -v);
        actor.zero_grad();
        actor.backward(&mut wa, da.view());
        let (p, g) = actor.params_and_grads();
        a_adam.step(p, g, 1e-4);
    });
    println!("| case | navrl (hand-written) |");
    println!("|---|---|");
    println!(
        "| 8-64-64-5 tanh, batch-64 update | {:.1} µs |",
        update * 1e6
    );
    println!(
        "| 8-64-64-5 tanh, batch-1 inference | {:.2} µs |",
        infer * 1e6
    );
    println!(
        "| DDPG update, 512×3 actor and critic, batch 128 | {:.2} ms |",
        ddpg * 1e3
    );
}
