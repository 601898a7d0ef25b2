//! The seeded learning test of temporal missions on the robot: TD3 with the `mask` network
//! and counterfactual experience learns "go to `a`, then to `b`" (LTLf `F (a & F b)`) in a
//! small walled room, with the stack a run uses:
//! `TimeLimit(MissionShaping(TemporalGoal(DiffDrive in mission mode)))`, the DFA-distance
//! potential of the temporal-goal wrapper and DB's progress term toward the next region.

use navrl_agents::ddpg::{Ddpg, DdpgConfig, NoiseConfig};
use navrl_agents::driver::run_episode;
use navrl_agents::network::NetworkKind;
use navrl_agents::schedule::Linear;
use navrl_env::Env;
use navrl_env::diffdrive::mission::MissionShaping;
use navrl_env::diffdrive::{DiffDrive, DiffDriveConfig, Map, RewardKind};
use navrl_env::wrappers::temporal_goal::{GoalLogic, ShapingKind};
use navrl_env::wrappers::{TemporalGoal, TemporalGoalConfig, TimeLimit};
use std::sync::Arc;

/// The room: 2.5 m square with walls, place `a` (a disc) in one corner and `b` (a square) in
/// the opposite one.
const ROOM: &str = "name = \"two-places\"\nbounds = [[0.0, 0.0], [2.5, 2.5]]\nwalls = true\n\
    [[regions]]\nname = \"a\"\ncenter = [0.6, 0.6]\nradius = 0.3\n\
    [[regions]]\nname = \"b\"\npoints = [[1.6, 1.6], [2.1, 1.6], [2.1, 2.1], [1.6, 2.1]]\n";

const GAMMA: f64 = 0.99;
const MAX_STEPS: usize = 300;

fn mission_env() -> TimeLimit<MissionShaping> {
    let map = Arc::new(Map::from_vector_str(ROOM, "two-places.toml").unwrap());
    let mut cfg = DiffDriveConfig {
        max_steps: MAX_STEPS,
        ..DiffDriveConfig::default()
    };
    cfg.task.min_distance = 0.5;
    // DB in mission mode: only the crash term is left of the world's own reward (no target).
    cfg.reward.kind = RewardKind::Db;
    cfg.reward.r_crash = -10.0;
    let dd = DiffDrive::from_map(map, cfg)
        .unwrap()
        .with_mission()
        .unwrap();
    let mut goals = TemporalGoalConfig::single("F (a & F b)");
    let g = &mut goals.goals[0];
    g.logic = GoalLogic::Ltlf;
    g.reward = 10.0;
    g.shaping = ShapingKind::Potential;
    g.discount = GAMMA;
    goals.counterfactuals = true;
    let tg = TemporalGoal::from_config(dd, &goals, "the two-places room").unwrap();
    // k = β1 = 10 per metre toward the region the automaton waits for.
    TimeLimit::new(MissionShaping::new(tg, 10.0, GAMMA), MAX_STEPS)
}

fn successes(env: &mut TimeLimit<MissionShaping>, agent: &mut Ddpg, episodes: u64) -> usize {
    (0..episodes)
        .filter(|e| {
            run_episode(
                env,
                agent,
                Some(70_000 + e),
                false,
                MAX_STEPS,
                |_, _| {},
                |_| {},
            )
            .unwrap()
            .success
                == Some(true)
        })
        .count()
}

/// 20 seeded greedy episodes from random starts: an untrained actor completes almost none;
/// after `STEPS` training steps TD3 + `mask` + CRM completes at least `THRESHOLD`.
#[test]
fn td3_mask_crm_learns_two_places_in_sequence() {
    const STEPS: u64 = 30_000;
    const THRESHOLD: usize = 14;
    let mut env = mission_env();
    let (o, a) = (env.observation_space(), env.action_space());
    assert_eq!(o.automata.len(), 1);
    let cfg = DdpgConfig {
        actor_hidden: vec![64, 64],
        critic_hidden: vec![64, 64],
        actor_lr: 1e-3,
        critic_lr: 1e-3,
        gamma: GAMMA,
        tau: 0.005,
        batch_size: 64,
        buffer_size: 200_000,
        learning_starts: 1_000,
        network: NetworkKind::Mask,
        crm: true,
        noise: NoiseConfig {
            sigma: Linear::constant(0.2),
            ..NoiseConfig::default()
        },
        ..DdpgConfig::td3()
    };
    let mut agent = Ddpg::new(cfg, &o, &a, 3).unwrap();
    let before = successes(&mut env, &mut agent, 20);
    let start = std::time::Instant::now();
    let mut episode = 0;
    while agent.steps() < STEPS {
        run_episode(
            &mut env,
            &mut agent,
            Some(episode),
            true,
            MAX_STEPS,
            |_, _| {},
            |_| {},
        )
        .unwrap();
        episode += 1;
    }
    let seconds = start.elapsed().as_secs_f64();
    let after = successes(&mut env, &mut agent, 20);
    eprintln!(
        "two places: {before}/20 before, {after}/20 after {} steps ({episode} episodes, \
         {} stored transitions) in {seconds:.1} s",
        agent.steps(),
        agent.replay_len()
    );
    assert!(before <= 3, "untrained policy already good? {before}/20");
    assert!(
        after >= THRESHOLD,
        "did not learn: {before}/20 -> {after}/20"
    );
}
