//! When does counterfactual experience (CRM) pay? TD3 learns "go to `a`, then to `b`" (LTLf
//! `F (a & F b)`) in the 3 m room of the seeded learning test (`tests/ddpg_mission.rs`),
//! under three rewards, with four agents:
//!
//! - rewards: `dense` (DB's progress term toward the next place, 10 per metre, plus the
//!   DFA-distance potential, 5 per automaton step: the missions experiment's shape),
//!   `automaton` (the DFA-distance potential only: reward only where a place is entered) and
//!   `goal` (the goal's 10 on acceptance only); the DB-V speed term and the crash's −10 in
//!   all three;
//! - agents: `mask` + CRM, `onehot` (the product baseline), `onehot` + CRM and `mask`
//!   without CRM, so the network and the counterfactual experience are separated.
//!
//! Every `--every` steps the greedy actor drives 20 validation episodes (seeds of their own);
//! a run ends when 18 of them (90 %) succeed, or at `--steps`. The table gives, per reward and
//! agent, the seeds that got there and the mean ± sd of the training episodes (and steps)
//! until then, over those seeds; the median steps over every seed (one that never got there
//! counts as slower than the budget); and the best validation of the seeds that did not.
//!
//! `cargo run --release -p navrl-agents --example crm_probe -- [--seeds N] [--first S]
//! [--steps N] [--every N] [--jobs J] [--rewards dense,automaton,goal]
//! [--agents mask_crm,onehot,onehot_crm,mask] [--crm-batch B]`
//! (defaults: 5 seeds from 1, 80k steps, every 2k, 2 jobs, all rewards and agents, batch 64
//! for every agent). `--crm-batch B` gives the CRM agents batches of B: with CRM each real
//! step stores one transition per live automaton state (two here), so at the same batch a
//! CRM agent sees half as many transitions of the states it is actually in.

use navrl_agents::ddpg::{Ddpg, DdpgConfig, MaskInit, NoiseConfig};
use navrl_agents::driver::run_episode;
use navrl_agents::network::NetworkKind;
use navrl_agents::schedule::Linear;
use navrl_env::Env;
use navrl_env::diffdrive::mission::MissionShaping;
use navrl_env::wrappers::TimeLimit;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

#[path = "support/two_places.rs"]
mod two_places;
use two_places::{MAX_STEPS, Shaping, mission_env};

const VALIDATION_SEEDS: u64 = 80_000;
const VALIDATION_EPISODES: u64 = 20;
const LEVEL: usize = 18;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Reward {
    Dense,
    Automaton,
    Goal,
}

impl Reward {
    fn parse(s: &str) -> Result<Self, String> {
        match s {
            "dense" => Ok(Self::Dense),
            "automaton" => Ok(Self::Automaton),
            "goal" => Ok(Self::Goal),
            _ => Err(format!(
                "unknown reward `{s}` (expected dense, automaton or goal)"
            )),
        }
    }
    fn name(self) -> &'static str {
        match self {
            Self::Dense => "dense",
            Self::Automaton => "automaton",
            Self::Goal => "goal",
        }
    }
    fn shaping(self) -> Shaping {
        match self {
            Self::Dense => two_places::DENSE,
            Self::Automaton => Shaping {
                progress: 0.0,
                automaton: Some(5.0),
            },
            Self::Goal => Shaping {
                progress: 0.0,
                automaton: None,
            },
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Variant {
    name: &'static str,
    network: NetworkKind,
    crm: bool,
}

const VARIANTS: [Variant; 4] = [
    Variant {
        name: "mask_crm",
        network: NetworkKind::Mask,
        crm: true,
    },
    Variant {
        name: "onehot",
        network: NetworkKind::Onehot,
        crm: false,
    },
    Variant {
        name: "onehot_crm",
        network: NetworkKind::Onehot,
        crm: true,
    },
    Variant {
        name: "mask",
        network: NetworkKind::Mask,
        crm: false,
    },
];

fn successes(env: &mut TimeLimit<MissionShaping>, agent: &mut Ddpg) -> usize {
    (0..VALIDATION_EPISODES)
        .filter(|e| {
            run_episode(
                env,
                agent,
                Some(VALIDATION_SEEDS + e),
                false,
                MAX_STEPS,
                |_, _| {},
                |_| {},
            )
            .expect("validation episode")
            .success
                == Some(true)
        })
        .count()
}

/// One training: `Some((episodes, steps))` when a validation first reached the level, and
/// the best validation.
struct Outcome {
    reached: Option<(u64, u64)>,
    best: usize,
    seconds: f64,
}

fn train(reward: Reward, v: Variant, seed: u64, args: &Args) -> Outcome {
    let (steps, every) = (args.steps, args.every);
    // Counterfactuals are computed only for the agents that learn from them.
    let mut env = mission_env(reward.shaping(), v.crm);
    let (o, a) = (env.observation_space(), env.action_space());
    let cfg = DdpgConfig {
        actor_hidden: vec![64, 64],
        critic_hidden: vec![64, 64],
        actor_lr: 1e-3,
        critic_lr: 1e-3,
        gamma: 0.99,
        tau: 0.005,
        batch_size: if v.crm { args.crm_batch } else { 64 },
        buffer_size: 200_000,
        learning_starts: 1_000,
        train_freq: 2,
        network: v.network,
        // Each state's block initialised at its own width (the missions experiment's).
        mask_init: if v.network == NetworkKind::Mask {
            MaskInit::Block
        } else {
            MaskInit::Dense
        },
        crm: v.crm,
        noise: NoiseConfig {
            sigma: Linear::constant(0.2),
            ..NoiseConfig::default()
        },
        ..DdpgConfig::td3()
    };
    let mut agent = Ddpg::new(cfg, &o, &a, seed).expect("agent");
    let start = Instant::now();
    let mut episode = 0u64;
    let mut next = every;
    let mut best = 0;
    while agent.steps() < steps {
        if agent.steps() >= next {
            next += every;
            let s = successes(&mut env, &mut agent);
            best = best.max(s);
            if s >= LEVEL {
                return Outcome {
                    reached: Some((episode, agent.steps())),
                    best,
                    seconds: start.elapsed().as_secs_f64(),
                };
            }
        }
        run_episode(
            &mut env,
            &mut agent,
            Some(seed * 1_000_000 + episode),
            true,
            MAX_STEPS,
            |_, _| {},
            |_| {},
        )
        .expect("training episode");
        episode += 1;
    }
    Outcome {
        reached: None,
        best,
        seconds: start.elapsed().as_secs_f64(),
    }
}

fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let var = if xs.len() > 1 {
        xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, var.sqrt())
}

struct Args {
    seeds: u64,
    first: u64,
    steps: u64,
    every: u64,
    jobs: usize,
    crm_batch: usize,
    rewards: Vec<Reward>,
    variants: Vec<Variant>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        seeds: 5,
        first: 1,
        steps: 80_000,
        every: 2_000,
        jobs: 2,
        crm_batch: 64,
        rewards: vec![Reward::Dense, Reward::Automaton, Reward::Goal],
        variants: VARIANTS.to_vec(),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().ok_or_else(|| format!("{flag} needs a value"))?;
        let number = |v: &str| v.parse::<u64>().map_err(|e| format!("{flag} {v}: {e}"));
        match flag.as_str() {
            "--seeds" => a.seeds = number(&value)?,
            "--first" => a.first = number(&value)?,
            "--steps" => a.steps = number(&value)?,
            "--every" => a.every = number(&value)?.max(1),
            "--jobs" => a.jobs = number(&value)?.max(1) as usize,
            "--crm-batch" => a.crm_batch = number(&value)?.max(1) as usize,
            "--rewards" => {
                a.rewards = value
                    .split(',')
                    .map(Reward::parse)
                    .collect::<Result<_, _>>()?;
            }
            "--agents" => {
                a.variants = value
                    .split(',')
                    .map(|n| {
                        VARIANTS
                            .iter()
                            .find(|v| v.name == n)
                            .copied()
                            .ok_or_else(|| {
                                format!(
                                    "unknown agent `{n}` (expected mask_crm, onehot, \
                                     onehot_crm or mask)"
                                )
                            })
                    })
                    .collect::<Result<_, _>>()?;
            }
            _ => return Err(format!("unknown flag {flag}")),
        }
    }
    Ok(a)
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("crm_probe: {e}");
            std::process::exit(2);
        }
    };
    let mut runs = Vec::new();
    for &r in &args.rewards {
        for &v in &args.variants {
            for s in args.first..args.first + args.seeds {
                runs.push((r, v, s));
            }
        }
    }
    let results: Mutex<Vec<Option<Outcome>>> = Mutex::new((0..runs.len()).map(|_| None).collect());
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..args.jobs {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(r, v, s)) = runs.get(i) else {
                        break;
                    };
                    let out = train(r, v, s, &args);
                    eprintln!(
                        "{} {} seed {s}: {} (best {}/{VALIDATION_EPISODES}) in {:.0} s",
                        r.name(),
                        v.name,
                        match out.reached {
                            Some((e, st)) => format!("90 % after {e} episodes, {st} steps"),
                            None => format!("not 90 % in {} steps", args.steps),
                        },
                        out.best,
                        out.seconds
                    );
                    results.lock().expect("results")[i] = Some(out);
                }
            });
        }
    });
    let results: Vec<Outcome> = results
        .into_inner()
        .expect("results")
        .into_iter()
        .map(|o| o.expect("every run finished"))
        .collect();
    println!(
        "{} seeds from {}, at most {} steps, a 20-episode greedy validation every {} steps; \
         batch 64 (CRM agents: {})\n",
        args.seeds, args.first, args.steps, args.every, args.crm_batch
    );
    println!(
        "| reward | agent | seeds at 90 % | episodes to 90 % | steps to 90 % | median steps to 90 % | best validation of the others | seconds per run |"
    );
    println!("|---|---|---:|---:|---:|---:|---|---:|");
    for &r in &args.rewards {
        for &v in &args.variants {
            let mine: Vec<&Outcome> = runs
                .iter()
                .zip(&results)
                .filter(|((rr, vv, _), _)| *rr == r && vv.name == v.name)
                .map(|(_, o)| o)
                .collect();
            let reached: Vec<(f64, f64)> = mine
                .iter()
                .filter_map(|o| o.reached.map(|(e, s)| (e as f64, s as f64)))
                .collect();
            let (em, es) = mean_sd(&reached.iter().map(|x| x.0).collect::<Vec<_>>());
            let (sm, ss) = mean_sd(&reached.iter().map(|x| x.1).collect::<Vec<_>>());
            let others: Vec<String> = mine
                .iter()
                .filter(|o| o.reached.is_none())
                .map(|o| format!("{}/{VALIDATION_EPISODES}", o.best))
                .collect();
            let (tm, _) = mean_sd(&mine.iter().map(|o| o.seconds).collect::<Vec<_>>());
            let cell = |m: f64, s: f64, scale: f64, unit: &str| {
                if reached.is_empty() {
                    "–".to_string()
                } else {
                    format!("{:.0}{unit} ± {:.0}{unit}", m / scale, s / scale)
                }
            };
            // The median over every seed, a seed that never got there counted as slower
            // than all that did (so the median says "more than the budget" if half failed).
            let mut all: Vec<f64> = mine
                .iter()
                .map(|o| o.reached.map_or(f64::INFINITY, |(_, s)| s as f64))
                .collect();
            all.sort_by(f64::total_cmp);
            let median = match all.len() {
                0 => f64::NAN,
                n if n % 2 == 1 => all[n / 2],
                n => f64::midpoint(all[n / 2 - 1], all[n / 2]),
            };
            println!(
                "| {} | {} | {}/{} | {} | {} | {} | {} | {:.0} |",
                r.name(),
                v.name,
                reached.len(),
                mine.len(),
                cell(em, es, 1.0, ""),
                cell(sm, ss, 1000.0, "k"),
                if median.is_finite() {
                    format!("{:.0}k", median / 1000.0)
                } else {
                    format!("> {}k", args.steps / 1000)
                },
                if others.is_empty() {
                    "–".to_string()
                } else {
                    others.join(", ")
                },
                tm
            );
        }
    }
}
