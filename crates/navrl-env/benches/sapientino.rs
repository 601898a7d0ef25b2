//! Steps per second of continuous Sapientino with a three-colour temporal goal and a time
//! limit, random actions, one thread (the speed target: ≥ 1000 × gym-sapientino's
//! ~5,200 steps/s).
//!
//! Run: `cargo bench -p navrl-env --bench sapientino`. divan reports the time per
//! iteration and the throughput in steps per second (`item/s`). On a busy machine, time a
//! fixed run in CPU seconds instead: `NAVRL_STEPS=20000000 bash -c 'time target/release/deps/sapientino-*'`
//! (the binary `cargo bench --no-run` names).

use navrl_env::sapientino::{CommandSet, Sapientino, SapientinoConfig, task};
use navrl_env::wrappers::{TemporalGoal, TemporalGoalConfig, TimeLimit};
use navrl_env::{Env, Space};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Steps per benchmark iteration.
const STEPS: usize = 100_000;

fn main() {
    // `NAVRL_STEPS=N` runs N steps of the stack once, without divan, so that the run can
    // be timed in CPU seconds (`time`), which other processes on a busy machine do not inflate.
    if let Some(n) = std::env::var("NAVRL_STEPS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        let mut env = stack(CommandSet::Continuous);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let start = std::time::Instant::now();
        let mut check = 0.0;
        for _ in 0..n.div_ceil(STEPS) {
            check += run_steps(&mut env, &mut rng);
        }
        let secs = start.elapsed().as_secs_f64();
        let steps = n.div_ceil(STEPS) * STEPS;
        println!(
            "continuous Sapientino + TemporalGoal + TimeLimit: {steps} steps in {secs:.3} s wall = \
             {:.0} steps/s (checksum {check:.1})",
            steps as f64 / secs
        );
        return;
    }
    divan::main();
}

fn stack(commands: CommandSet) -> TimeLimit<TemporalGoal<Sapientino>> {
    let t = task("three-colours").expect("built-in task");
    let cfg = SapientinoConfig::default()
        .with_map(t.map)
        .with_commands(commands);
    let env = Sapientino::new(&cfg).expect("valid config");
    // The formula compiled by navrl-logic, as the runner does it.
    let goals = TemporalGoalConfig::single(t.formula);
    let tg = TemporalGoal::from_config(env, &goals, t.map).expect("goal compiles");
    TimeLimit::new(tg, 400)
}

fn run_steps<E: Env>(env: &mut E, rng: &mut ChaCha8Rng) -> f64 {
    let space = env.action_space();
    let Space::Discrete { n } = space else {
        unreachable!()
    };
    let mut total = 0.0;
    env.reset(Some(0));
    for _ in 0..STEPS {
        let a = navrl_env::Action::Discrete(rand::Rng::random_range(rng, 0..n));
        let s = env.step(&a);
        total += s.reward + f64::from(s.obs.features[0]);
        if s.done() {
            env.reset(None);
        }
    }
    total
}

/// The benchmark: continuous unicycle + three-colour goal + 400-step time limit.
#[divan::bench(sample_count = 20)]
fn continuous_temporal_goal(bencher: divan::Bencher) {
    let mut env = stack(CommandSet::Continuous);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    bencher
        .counter(divan::counter::ItemsCount::new(STEPS))
        .bench_local(|| run_steps(&mut env, &mut rng));
}

/// The bare continuous environment (no automaton, no time limit), as gym-sapientino was
/// measured.
#[divan::bench(sample_count = 20)]
fn continuous_bare(bencher: divan::Bencher) {
    let cfg = SapientinoConfig::default().with_map("report-map3");
    let mut env = Sapientino::new(&cfg).expect("valid config");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    bencher
        .counter(divan::counter::ItemsCount::new(STEPS))
        .bench_local(|| run_steps(&mut env, &mut rng));
}

/// The grid command set with the goal and the time limit (what tabular Q-learning trains on).
#[divan::bench(sample_count = 20)]
fn grid_temporal_goal(bencher: divan::Bencher) {
    let mut env = stack(CommandSet::Grid);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    bencher
        .counter(divan::counter::ItemsCount::new(STEPS))
        .bench_local(|| run_steps(&mut env, &mut rng));
}
