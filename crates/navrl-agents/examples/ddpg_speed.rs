//! DDPG training speed on the mapless TurtleBot3 world (environment + learning, one thread),
//! time per update, and the ratio to this machine's matrix-multiply arithmetic limit.
//!
//! `cargo run --release -p navrl-agents --example ddpg_speed -- [diffdrive|pendulum] [STEPS]
//! [HIDDEN...] [--batch B] [--join L]` (default diffdrive, 2000 steps, networks 512 512 512,
//! batch 128, the action joined at critic layer 1). `--join 0` joins the action at the
//! critic's input, as SB3's critics do. Prints one line per measurement, then one JSON
//! object per agent (for `bench/sb3_ddpg.py`). `pendulum` is the like-for-like comparison
//! with `bench/sb3_ddpg.py`.
//!
//! `--network mask|onehot|separate|none` (diffdrive only) trains on a temporal mission
//! instead: the training map in mission mode with the sequence `F (r1 & F (r2 & F r3))`
//! over its first three regions (four automaton states), CRM on, the networks of that kind
//! (hidden widths per automaton state for `mask`). The FLOP counts are those of the plain
//! networks (`mask` computes only each row's block, so the same per row).
//!
//! FLOPs per update are counted from the layer shapes: a forward pass costs 2·B·(multiply-adds
//! per row), a backward pass twice that (input and weight gradients). A critic update is the
//! target actor and target critic(s) forward, then each critic forward and backward; an actor
//! update is the actor forward, critic 1 forward and backward (down to the action), and the
//! actor backward. SB3's `TD3.train` does the same passes on the same shapes.

use navrl_agents::ddpg::{Ddpg, DdpgConfig};
use navrl_agents::driver::run_episode;
use navrl_agents::network::NetworkKind;
use navrl_env::Env;
use navrl_env::classic::Pendulum;
use navrl_env::diffdrive::mission::MissionShaping;
use navrl_env::diffdrive::{DiffDrive, DiffDriveConfig};
use navrl_env::wrappers::temporal_goal::{GoalLogic, ShapingKind};
use navrl_env::wrappers::{TemporalGoal, TemporalGoalConfig, TimeLimit};
use ndarray::Array2;
use std::time::Instant;

#[path = "support/cpu.rs"]
mod cpu;

/// Multiply-adds of one forward pass of an MLP `input -> hidden -> output` (joined extra
/// columns at layer `join`, 0 = the input).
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

const USAGE: &str = "usage: ddpg_speed [diffdrive|pendulum] [STEPS] [HIDDEN...] [--batch B] \
                     [--join L] [--network mask|onehot|separate|none]";

/// `v` parsed as a count, or an error naming `what`.
fn count(what: &str, v: Option<&str>) -> Result<usize, String> {
    let v = v.ok_or(format!("{what} needs a value; {USAGE}"))?;
    v.parse().map_err(|e| format!("{what} {v}: {e}; {USAGE}"))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut pos: Vec<String> = Vec::new();
    let (mut batch, mut join) = (None::<usize>, None::<usize>);
    let mut network = None::<NetworkKind>;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--batch" => batch = Some(count("--batch", it.next().as_deref())?),
            "--join" => join = Some(count("--join", it.next().as_deref())?),
            "--network" => {
                network = Some(match it.next().as_deref() {
                    Some("mask") => NetworkKind::Mask,
                    Some("onehot") => NetworkKind::Onehot,
                    Some("separate") => NetworkKind::Separate,
                    Some("none") => NetworkKind::None,
                    other => {
                        return Err(format!(
                            "--network {other:?}: expected mask, onehot, separate or none; {USAGE}"
                        )
                        .into());
                    }
                });
            }
            _ => pos.push(a),
        }
    }
    let pendulum = pos.first().is_some_and(|a| a == "pendulum");
    if pos
        .first()
        .is_some_and(|a| a == "pendulum" || a == "diffdrive")
    {
        pos.remove(0);
    }
    let steps = match pos.first() {
        Some(s) => count("STEPS", Some(s))? as u64,
        None => 2000,
    };
    let hidden: Vec<usize> = if pos.len() > 1 {
        pos[1..]
            .iter()
            .map(|s| count("hidden width", Some(s)))
            .collect::<Result<_, _>>()?
    } else {
        vec![512, 512, 512]
    };
    let peak = matmul_flops(128, 512, 512);
    println!(
        "matmul 128x512 by 512x512 (f32, one thread): {:.1} GFLOP/s",
        peak / 1e9
    );
    if pendulum && network.is_some() {
        return Err(format!("--network needs the diffdrive world; {USAGE}").into());
    }
    let mut env: Box<dyn Env> = if pendulum {
        Box::new(Pendulum::v1())
    } else if network.is_some() {
        let dd = DiffDrive::new(DiffDriveConfig::default())?.with_mission()?;
        let names: Vec<String> = dd.map().regions.iter().map(|r| r.name.clone()).collect();
        if names.len() < 3 {
            return Err(format!(
                "the training map has {} regions, the mission needs 3",
                names.len()
            )
            .into());
        }
        let formula = format!("F ({} & F ({} & F {}))", names[0], names[1], names[2]);
        println!("mission: {formula}");
        let mut goals = TemporalGoalConfig::single(formula);
        goals.goals[0].logic = GoalLogic::Ltlf;
        goals.goals[0].shaping = ShapingKind::Potential;
        goals.counterfactuals = true;
        let n = dd.config().max_steps;
        let tg = TemporalGoal::from_config(dd, &goals, "the training map")?;
        Box::new(TimeLimit::new(MissionShaping::new(tg, 10.0, 0.99), n))
    } else {
        Box::new(DiffDrive::new(DiffDriveConfig::default())?.with_time_limit())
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
            batch_size: batch.unwrap_or(base.batch_size),
            critic_join_layer: join.unwrap_or(base.critic_join_layer),
            network: network.unwrap_or(NetworkKind::None),
            crm: network.is_some(),
            ..base
        };
        let b = cfg.batch_size as f64;
        let mut agent = Ddpg::new(cfg.clone(), &o, &a, 0)?;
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
            )?;
        }
        let (s0, u0, a0) = (agent.steps(), agent.updates(), agent.actor_updates());
        let c0 = cpu::thread_cpu_seconds();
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
            )?;
        }
        let secs = t.elapsed().as_secs_f64();
        let cpu_secs = c0.zip(cpu::thread_cpu_seconds()).map(|(a, b)| b - a);
        let (n, nu, na) = (
            agent.steps() - s0,
            agent.updates() - u0,
            agent.actor_updates() - a0,
        );
        let ca = macs(d, &hidden, 1, Some((cfg.critic_join_layer, k)));
        let aa = macs(d, &hidden, k, None);
        let nc = if cfg.twin_critics { 2.0 } else { 1.0 };
        let critic_update = 2.0 * b * (aa + nc * ca) + nc * 2.0 * b * ca * 3.0;
        let actor_update = 2.0 * b * (aa * 3.0 + ca * 3.0);
        let flops = nu as f64 * critic_update + na as f64 * actor_update;
        let per_update = secs / nu as f64;
        let name = if td3 { "TD3" } else { "DDPG" };
        println!(
            "{}{} {name:<4} {:?} batch {} join {}: {:.1} steps/s, {:.2} ms per step (env + act + update), {:.3} GFLOP per update, {:.1} GFLOP/s = {:.0}% of matmul peak",
            if pendulum { "pendulum" } else { "diffdrive" },
            network.map_or(String::new(), |k| format!(
                " {} (S = {})",
                k.name(),
                o.joint_automaton_states()
            )),
            hidden,
            cfg.batch_size,
            cfg.critic_join_layer,
            n as f64 / secs,
            1e3 * per_update,
            flops / nu as f64 / 1e9,
            flops / secs / 1e9,
            100.0 * flops / secs / peak
        );
        println!(
            "{{\"agent\":\"{name}\",\"network\":\"{}\",\"hidden\":{hidden:?},\"batch\":{},\"join\":{},\"steps\":{n},\"updates\":{nu},\"wall_s\":{secs:.4},\"cpu_s\":{},\"ms_per_step\":{:.4},\"cpu_ms_per_step\":{},\"gflop_per_update\":{:.5},\"matmul_gflops\":{:.2}}}",
            cfg.network.name(),
            cfg.batch_size,
            cfg.critic_join_layer,
            cpu_secs.map_or("null".into(), |c| format!("{c:.4}")),
            1e3 * per_update,
            cpu_secs.map_or("null".into(), |c| format!("{:.4}", 1e3 * c / nu as f64)),
            flops / nu as f64 / 1e9,
            peak / 1e9
        );
    }
    Ok(())
}
