//! Validation on CartPole-v1: train PPO or Double DQN for up to 100,000 steps and report when
//! greedy evaluation first reaches a mean return of 475, and the training throughput.
//!
//! ```text
//! cargo run --release -p navrl-agents --example cartpole -- ppo|dqn SEED [--steps N] [--sb3-defaults] [--dqn-lr-decay N]
//! ```
//!
//! Every 5,000 steps (and at the end) the greedy policy plays 10 episodes on a separate
//! environment (seeds 10,000+); the run "solves" CartPole at the first evaluation whose mean
//! return is ≥ 475. Hyperparameters: the RL Baselines3 Zoo's tuned CartPole-v1 settings
//! adapted to one environment (listed below), or, with `--sb3-defaults`, SB3 2.x's defaults
//! exactly for a run of `--steps N` steps: PPO's are [`PpoConfig::default`]; DQN's are
//! [`DqnConfig::sb3`] (plain DQN, ε annealed over 10% of N, the target copied every 10,000
//! environment steps).
//! `--dqn-lr-decay N` anneals DQN's learning rate linearly to 1% over N steps (the zoo's
//! settings are tuned for 50,000 steps and keep it constant, which lets Q-learning
//! forget a solved policy later). Throughput counts training only (acting, stepping, learning), not the evaluations.
//! The last line is one JSON object, for scripts.

use navrl_agents::dqn::{Dqn, DqnConfig};
use navrl_agents::driver::run_episode;
use navrl_agents::ppo::{Ppo, PpoConfig};
use navrl_agents::schedule::Linear;
use navrl_agents::{Agent, AgentError};
use navrl_env::Env;
use navrl_env::classic::CartPole;
use std::time::{Duration, Instant};

#[path = "support/cpu.rs"]
mod cpu;

/// PPO for CartPole with one environment: the zoo's settings (8 envs × 32 steps, batch 256,
/// 20 epochs, γ 0.98, λ 0.8, lr 1e-3 annealed) scaled to 256 steps per rollout.
fn ppo_config(total: u64) -> PpoConfig {
    PpoConfig {
        n_steps: 256,
        batch_size: 64,
        n_epochs: 10,
        gamma: 0.98,
        gae_lambda: 0.8,
        learning_rate: 1e-3,
        anneal_lr_steps: total,
        final_learning_rate: 0.0,
        ..PpoConfig::default()
    }
}

/// Double DQN for CartPole: the zoo's DQN settings (lr 2.3e-3, batch 64, buffer 100k,
/// 1,000 warm-up steps, 128 updates every 256 steps, target copied after each such round,
/// ε 1 → 0.04 over 8,000 steps, 256-256 ReLU).
fn dqn_config() -> DqnConfig {
    DqnConfig {
        learning_rate: Linear::constant(2.3e-3),
        epsilon: Linear {
            initial: 1.0,
            final_value: 0.04,
            duration: 8_000,
        },
        buffer_size: 100_000,
        learning_starts: 1_000,
        batch_size: 64,
        gamma: 0.99,
        train_freq: 256,
        gradient_steps: 128,
        target_update_interval: 128,
        hidden: vec![256, 256],
        ..DqnConfig::default()
    }
}

fn evaluate<A: Agent>(agent: &mut A, episodes: u64) -> Result<f64, AgentError> {
    let mut env = CartPole::v1();
    let mut sum = 0.0;
    for i in 0..episodes {
        sum += run_episode(
            &mut env,
            agent,
            Some(10_000 + i),
            false,
            1_000,
            |_, _| {},
            |_| {},
        )?
        .ret;
    }
    Ok(sum / episodes as f64)
}

struct Outcome {
    solved_at: Option<u64>,
    best_eval: f64,
    steps: u64,
    episodes: u64,
    train_time: Duration,
    /// CPU seconds of the training episodes (evaluations excluded), when measurable.
    train_cpu: Option<f64>,
}

fn run<A: Agent>(
    agent: &mut A,
    seed: u64,
    total: u64,
    steps_of: impl Fn(&A) -> u64,
) -> Result<Outcome, AgentError> {
    let mut env = CartPole::v1();
    let mut train_time = Duration::ZERO;
    let (mut episodes, mut next_eval) = (0u64, 5_000u64);
    let mut out = Outcome {
        solved_at: None,
        best_eval: 0.0,
        steps: 0,
        episodes: 0,
        train_time,
        train_cpu: cpu::thread_cpu_seconds().map(|_| 0.0),
    };
    let mut recent = std::collections::VecDeque::new();
    while steps_of(agent) < total {
        let t0 = Instant::now();
        let c0 = cpu::thread_cpu_seconds();
        let s = run_episode(
            &mut env,
            agent,
            (episodes == 0).then_some(seed),
            true,
            1_000,
            |_, _| {},
            |_| {},
        )?;
        train_time += t0.elapsed();
        if let (Some(total), Some(c0), Some(c1)) =
            (out.train_cpu.as_mut(), c0, cpu::thread_cpu_seconds())
        {
            *total += c1 - c0;
        }
        episodes += 1;
        recent.push_back(s.ret);
        if recent.len() > 20 {
            recent.pop_front();
        }
        let steps = steps_of(agent);
        if steps >= next_eval || steps >= total {
            next_eval += 5_000;
            let e = evaluate(agent, 10)?;
            out.best_eval = out.best_eval.max(e);
            let train_mean = recent.iter().sum::<f64>() / recent.len() as f64;
            println!(
                "step {steps:>6}  episodes {episodes:>4}  train mean(20) {train_mean:>6.1}  greedy eval(10) {e:>6.1}"
            );
            if e >= 475.0 && out.solved_at.is_none() {
                out.solved_at = Some(steps);
            }
        }
    }
    out.steps = steps_of(agent);
    out.episodes = episodes;
    out.train_time = train_time;
    Ok(out)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: cartpole ppo|dqn SEED [--steps N] [--sb3-defaults] [--dqn-lr-decay N]";
    let algo = args.first().ok_or(usage)?.clone();
    let seed: u64 = args
        .get(1)
        .ok_or(usage)?
        .parse()
        .map_err(|e| format!("SEED: {e}"))?;
    let mut total = 100_000u64;
    let mut sb3 = false;
    let mut lr_decay = 0u64;
    let mut i = 2;
    while i < args.len() {
        match args[i].as_str() {
            "--steps" => {
                total = args
                    .get(i + 1)
                    .ok_or(usage)?
                    .parse()
                    .map_err(|e| format!("--steps: {e}"))?;
                i += 1;
            }
            "--sb3-defaults" => sb3 = true,
            "--dqn-lr-decay" => {
                lr_decay = args
                    .get(i + 1)
                    .ok_or(usage)?
                    .parse()
                    .map_err(|e| format!("--dqn-lr-decay: {e}"))?;
                i += 1;
            }
            other => return Err(format!("unknown argument {other}; {usage}").into()),
        }
        i += 1;
    }
    let env = CartPole::v1();
    let (obs, act) = (env.observation_space(), env.action_space());
    let config: String;
    let out = match algo.as_str() {
        "ppo" => {
            let cfg = if sb3 {
                PpoConfig::default()
            } else {
                ppo_config(total)
            };
            config = serde_json::to_string(&cfg)?;
            let mut agent = Ppo::new(cfg, &obs, &act, seed)?;
            run(&mut agent, seed, total, Ppo::steps)?
        }
        "dqn" => {
            let mut cfg = if sb3 {
                DqnConfig::sb3(total)
            } else {
                dqn_config()
            };
            if lr_decay > 0 {
                let lr = cfg.learning_rate.initial;
                cfg.learning_rate = Linear {
                    initial: lr,
                    final_value: lr / 100.0,
                    duration: lr_decay,
                };
            }
            config = serde_json::to_string(&cfg)?;
            let mut agent = Dqn::new(cfg, &obs, &act, seed)?;
            run(&mut agent, seed, total, Dqn::steps)?
        }
        other => return Err(format!("unknown algorithm {other}; {usage}").into()),
    };
    let sps = out.steps as f64 / out.train_time.as_secs_f64();
    let cpu_sps = out.train_cpu.map_or("null".to_string(), |c| {
        format!("{:.0}", out.steps as f64 / c)
    });
    println!(
        "{algo} seed {seed}: solved (greedy eval ≥ 475) at {}, best eval {:.1}, {} episodes, {:.0} env steps/s (training only)",
        out.solved_at
            .map_or("never".to_string(), |s| format!("step {s}")),
        out.best_eval,
        out.episodes,
        sps
    );
    println!(
        "{{\"algo\":\"{algo}\",\"seed\":{seed},\"sb3_defaults\":{sb3},\"solved_at\":{},\"best_eval\":{:.1},\"steps\":{},\"steps_per_s\":{sps:.0},\"cpu_steps_per_s\":{cpu_sps},\"config\":{config}}}",
        out.solved_at.map_or("null".to_string(), |s| s.to_string()),
        out.best_eval,
        out.steps
    );
    Ok(())
}
