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

/// The room: 3 m square with walls, place `a` near one corner and `b` near the opposite one
/// (discs of 0.35 m radius; polygons label the same way, see navrl-env's region tests).
const ROOM: &str = "name = \"two-places\"\nbounds = [[0.0, 0.0], [3.0, 3.0]]\nwalls = true\n\
    [[regions]]\nname = \"a\"\ncenter = [0.8, 0.8]\nradius = 0.35\n\
    [[regions]]\nname = \"b\"\ncenter = [2.2, 2.2]\nradius = 0.35\n";

const GAMMA: f64 = 0.99;
const MAX_STEPS: usize = 400;

/// The mission stack. Constants, and why (probe runs of 20–40k steps, one seed each unless
/// said):
/// - DB-V in mission mode keeps its speed and unsafe terms and the crash penalty. The crash
///   penalty is −100 because both shapings set the potential to 0 on termination, which
///   refunds up to `k·d ≈ 36` (mission) + 10 (DFA) on a crash: at −50 the agents crashed or
///   never reached `a` (0–16/20 over seeds 3–5), at −100 they learned (0–20/20 over seeds
///   3–6, see the test's doc).
/// - The progress term toward the next region with discount 1 (DB's `β1 (d_t − d_{t+1})`,
///   k = β1 = 10 per metre) and the DFA-distance term with discount 1 (+5 per automaton
///   step toward acceptance). With the learner's γ (exactly potential-based) the agents
///   loitered (goal 10, crash −10: 0/20, episodes ran to the limit), crashed (goal 100,
///   crash −100: 0/20) or reached `a` and stopped (crash −100, DB-V, seed 6: 20/20 left the
///   first state, 0/20 finished).
/// - The goal pays 10, as the mapless test's `r_found`.
fn mission_env() -> TimeLimit<MissionShaping> {
    let map = Arc::new(Map::from_vector_str(ROOM, "two-places.toml").unwrap());
    let mut cfg = DiffDriveConfig {
        max_steps: MAX_STEPS,
        ..DiffDriveConfig::default()
    };
    cfg.task.min_distance = 0.5;
    cfg.reward.kind = RewardKind::DbV;
    cfg.reward.r_crash = -100.0;
    let dd = DiffDrive::from_map(map, cfg)
        .unwrap()
        .with_mission()
        .unwrap();
    let mut goals = TemporalGoalConfig::single("F (a & F b)");
    let g = &mut goals.goals[0];
    g.logic = GoalLogic::Ltlf;
    g.reward = 10.0;
    g.shaping = ShapingKind::Potential;
    g.discount = 1.0;
    g.potential_scale = Some(5.0);
    goals.counterfactuals = true;
    let tg = TemporalGoal::from_config(dd, &goals, "the two-places room").unwrap();
    TimeLimit::new(MissionShaping::new(tg, 10.0, 1.0), MAX_STEPS)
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

/// 20 seeded greedy episodes from random starts: the untrained actor completes none (3 of
/// them start inside `a`, none reaches `b`); after 30k training steps (106 episodes)
/// TD3 + `mask` + CRM completes 20/20 with this seed, so the assertion asks 16. Other seeds
/// (same constants, 30k steps): 18/20 (seed 4), 11/20 (3), 0/20 (6: the greedy robot stops
/// before `a`), so this is a regression test of one learning run, not a success-rate claim.
#[test]
fn td3_mask_crm_learns_two_places_in_sequence() {
    const STEPS: u64 = 30_000;
    const THRESHOLD: usize = 16;
    let mut env = mission_env();
    let (o, a) = (env.observation_space(), env.action_space());
    assert_eq!(o.automata, [3]);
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
        // One update every two steps: half the cost, and it learned as well as every step.
        train_freq: 2,
        network: NetworkKind::Mask,
        crm: true,
        noise: NoiseConfig {
            sigma: Linear::constant(0.2),
            ..NoiseConfig::default()
        },
        ..DdpgConfig::td3()
    };
    let mut agent = Ddpg::new(cfg, &o, &a, 5).unwrap();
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
