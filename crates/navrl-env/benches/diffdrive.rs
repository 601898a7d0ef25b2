//! Steps per second of the diffdrive environment: every built-in map, 24 and 360 beams,
//! one thread, uniformly random wheel speeds, laser noise on (the training setting); and a
//! mission's step (temporal goal, progress shaping, counterfactuals) with the progress
//! measured straight or round the walls, and the cost of the geodesic fields.
//!
//! ```text
//! cargo bench -p navrl-env --bench diffdrive
//! ```
//!
//! Each iteration is one `step` (a reset when an episode ends is included in the time, as in
//! training). Divan reports the time per step and, via the item counter, steps per second.
//! Targets: ≥ 200,000 steps/s with 24 beams and ≥ 20,000 with 360.

use divan::counter::ItemsCount;
use navrl_env::diffdrive::mission::MissionShaping;
use navrl_env::diffdrive::reward::ProgressMetric;
use navrl_env::diffdrive::{BUILTIN_MAPS, DiffDrive, DiffDriveConfig};
use navrl_env::wrappers::temporal_goal::GoalLogic;
use navrl_env::wrappers::{TemporalGoal, TemporalGoalConfig, TimeLimit};
use navrl_env::{Action, Env};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    divan::main();
}

fn bench_steps(bencher: divan::Bencher, map: &str, beams: usize) {
    let mut cfg = DiffDriveConfig {
        map: map.to_string(),
        ..DiffDriveConfig::default()
    };
    cfg.laser.beams = beams;
    let mut env = DiffDrive::new(cfg).unwrap().with_time_limit();
    random_steps(bencher, &mut env);
}

/// Times one `step` of `env` per iteration under uniformly random wheel speeds (a reset
/// when an episode ends is included in the time, as in training).
fn random_steps(bencher: divan::Bencher, env: &mut impl Env) {
    env.reset(Some(0));
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    // Pre-drawn actions, so the measurement is the environment, not the generator.
    let actions: Vec<Action> = (0..4096)
        .map(|_| {
            Action::Continuous(vec![
                rng.random_range(-6.39..6.39),
                rng.random_range(-6.39..6.39),
            ])
        })
        .collect();
    let mut i = 0usize;
    bencher.counter(ItemsCount::new(1usize)).bench_local(|| {
        let s = env.step(&actions[i & 4095]);
        i += 1;
        if s.done() {
            env.reset(None);
        }
        divan::black_box(s.reward)
    });
}

#[divan::bench(args = BUILTIN_MAPS, sample_count = 30, sample_size = 2000)]
fn beams_24(bencher: divan::Bencher, map: &str) {
    bench_steps(bencher, map, 24);
}

#[divan::bench(args = BUILTIN_MAPS, sample_count = 30, sample_size = 300)]
fn beams_360(bencher: divan::Bencher, map: &str) {
    bench_steps(bencher, map, 360);
}

/// A mission over the training room's places (`F (kitchen & F (office & F charger))`), with
/// counterfactual experience on, as TD3 + CRM trains: DiffDrive in mission mode, the
/// temporal goal and the progress shaping, measured straight or round the walls.
fn mission_env(metric: ProgressMetric) -> TimeLimit<MissionShaping> {
    let dd = DiffDrive::new(DiffDriveConfig::default())
        .unwrap()
        .with_mission()
        .unwrap();
    let mut goals = TemporalGoalConfig::single("F (kitchen & F (office & F charger))");
    goals.goals[0].logic = GoalLogic::Ltlf;
    goals.counterfactuals = true;
    let tg = TemporalGoal::from_config(dd, &goals, "train").unwrap();
    TimeLimit::new(MissionShaping::with_metric(tg, 10.0, 1.0, metric), 1200)
}

#[divan::bench(args = [ProgressMetric::Euclidean, ProgressMetric::Geodesic], sample_count = 30, sample_size = 2000)]
fn mission_step(bencher: divan::Bencher, metric: ProgressMetric) {
    random_steps(bencher, &mut mission_env(metric));
}

/// Building the geodesic distance fields (one Dijkstra per place, 5 cm grid) with the
/// environment: what `progress_metric = "geodesic"` adds to making a mission environment.
#[divan::bench(sample_count = 10, sample_size = 1)]
fn mission_env_with_geodesic_fields() -> TimeLimit<MissionShaping> {
    mission_env(ProgressMetric::Geodesic)
}
