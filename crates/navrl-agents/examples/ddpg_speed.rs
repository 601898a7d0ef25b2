//! DDPG training speed on the mapless TurtleBot3 world (environment + learning, one thread),
//! time per update, and the ratio to this machine's matrix-multiply arithmetic limit.
//!
//! `cargo run --release -p navrl-agents --example ddpg_speed -- [diffdrive|pendulum] [STEPS]
//! [HIDDEN...]` (default diffdrive, 2000 steps, networks 512 512 512). Prints one line per
//! measurement. `pendulum` is the like-for-like comparison with `bench/sb3_ddpg.py`.

use navrl_agents::ddpg::{Ddpg, DdpgConfig};
use navrl_agents::driver::run_episode;
use navrl_env::Env;
use navrl_env::classic::Pendulum;
use navrl_env::diffdrive::{DiffDrive, DiffDriveConfig};
use ndarray::Array2;
use std::time::Instant;

/// Multiply-adds of one forward pass of an MLP `input -> hidden -> output` (joined extra
/// columns at layer `join`).
fn macs(input: usize, hidden: &[usize], output: usize, join: Option<(usize, usize)>) -> f64 {
    let mut widths = vec![input];
    widths.extend_from_slice(hidden);
    widths.push(output);
    (0..widths.len() - 1)
        .map(|l| {
            let extra = join.filter(|j| j.0 == l).map_or(0, |j| j.1);
            ((widths[l] + extra) * widths[l + 1]) as f64
        })
        .sum()
}

/// Measured FLOP/s of an `n x k` by `k x m` f32 matrix product (ndarray / matrixmultiply).
fn matmul_flops(n: usize, k: usize, m: usize) -> f64 {
    let a = Array2::<f32>::from_elem((n, k), 0.5);
    let b = Array2::<f32>::from_elem((k, m), 0.25);
    let mut c = Array2::<f32>::zeros((n, m));
    let reps = 200;
    ndarray::linalg::general_mat_mul(1.0, &a, &b, 0.0, &mut c);
    let t = Instant::now();
    for _ in 0..reps {
        ndarray::linalg::general_mat_mul(1.0, &a, &b, 1.0, &mut c);
    }
    2.0 * (n * k * m * reps) as f64 / t.elapsed().as_secs_f64()
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let pendulum = args.first().is_some_and(|a| a == "pendulum");
    if args
        .first()
        .is_some_and(|a| a == "pendulum" || a == "diffdrive")
    {
        args.remove(0);
    }
    let steps: u64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(2000);
    let hidden: Vec<usize> = if args.len() > 1 {
        args[1..]
            .iter()
            .map(|s| s.parse().expect("hidden width"))
            .collect()
    } else {
        vec![512, 512, 512]
    };
    let peak = matmul_flops(128, 512, 512);
    println!(
        "matmul 128x512 by 512x512 (f32, one thread): {:.1} GFLOP/s",
        peak / 1e9
    );
    let mut env: Box<dyn Env> = if pendulum {
        Box::new(Pendulum::v1())
    } else {
        Box::new(
            DiffDrive::new(DiffDriveConfig::default())
                .unwrap()
                .with_time_limit(),
        )
    };
    let (o, a) = (env.observation_space(), env.action_space());
    let d = o.features.dim();
    let k = match &a {
        navrl_env::Space::Box(b) => b.dim(),
        navrl_env::Space::Discrete { .. } => unreachable!("box actions"),
    };
    for td3 in [false, true] {
        let base = if td3 {
            DdpgConfig::td3()
        } else {
            DdpgConfig::ddpg()
        };
        let cfg = DdpgConfig {
            actor_hidden: hidden.clone(),
            critic_hidden: hidden.clone(),
            learning_starts: 200,
            ..base
        };
        let b = cfg.batch_size as f64;
        let mut agent = Ddpg::new(cfg.clone(), &o, &a, 0).unwrap();
        // Warm-up (no learning), then time `steps` steps of acting + stepping + one update.
        while agent.steps() < 200 {
            run_episode(
                env.as_mut(),
                &mut agent,
                Some(0),
                true,
                200,
                |_, _| {},
                |_| {},
            )
            .unwrap();
        }
        let (s0, u0, a0) = (agent.steps(), agent.updates(), agent.actor_updates());
        let t = Instant::now();
        while agent.steps() < s0 + steps {
            let left = (s0 + steps - agent.steps()) as usize;
            run_episode(
                env.as_mut(),
                &mut agent,
                None,
                true,
                left,
                |_, _| {},
                |_| {},
            )
            .unwrap();
        }
        let secs = t.elapsed().as_secs_f64();
        let (n, nu, na) = (
            agent.steps() - s0,
            agent.updates() - u0,
            agent.actor_updates() - a0,
        );
        // FLOPs: critic forward ≈ 2·macs per row; backward ≈ 2× forward.
        let ca = macs(d, &hidden, 1, Some((1, k)));
        let aa = macs(d, &hidden, k, None);
        let nc = if cfg.twin_critics { 2.0 } else { 1.0 };
        let critic_update = 2.0 * b * (aa + nc * ca) + nc * 2.0 * b * ca * 3.0;
        let actor_update = 2.0 * b * (aa * 3.0 + ca * 3.0);
        let flops = nu as f64 * critic_update + na as f64 * actor_update;
        let per_update = secs / nu as f64;
        println!(
            "{} {} {:?}: {:.1} steps/s, {:.2} ms per step (env + act + update), {:.2} GFLOP per update, {:.1} GFLOP/s = {:.0}% of matmul peak",
            if pendulum { "pendulum" } else { "diffdrive" },
            if td3 { "TD3 " } else { "DDPG" },
            hidden,
            n as f64 / secs,
            1e3 * per_update,
            flops / nu as f64 / 1e9,
            flops / secs / 1e9,
            100.0 * flops / secs / peak
        );
    }
}
