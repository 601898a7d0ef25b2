//! The seeded learning test of temporal missions on the robot: TD3 with the `mask` network
//! and counterfactual experience learns "go to `a`, then to `b`" (LTLf `F (a & F b)`) in a
//! small walled room, with the stack a run uses:
//! `TimeLimit(MissionShaping(TemporalGoal(DiffDrive in mission mode)))`, the DFA-distance
//! potential of the temporal-goal wrapper and DB's progress term toward the next region.

use navrl_agents::ddpg::{Ddpg, DdpgConfig, DdpgNetworks, NoiseConfig};
use navrl_agents::driver::run_episode;
use navrl_agents::network::NetworkKind;
use navrl_agents::schedule::Linear;
use navrl_env::Env;
use navrl_env::diffdrive::mission::MissionShaping;
use navrl_env::wrappers::TimeLimit;

/// The room (3 m square with walls, places `a` and `b` near opposite corners) and the
/// mission stack, shared with the `crm_probe` example.
#[path = "../examples/support/two_places.rs"]
mod two_places;
use two_places::MAX_STEPS;

const GAMMA: f64 = 0.99;
/// The seeds of the 20 scored episodes and of the 10 validation episodes.
const TEST_SEEDS: u64 = 70_000;
const VALIDATION_SEEDS: u64 = 80_000;

/// The mission stack. Constants, and why (session 7, probe runs of 30–36k steps over seeds
/// 1–6; earlier probes are in the git history of this file):
/// - Mission starts lie outside every region (navrl-env), so the robot must drive to `a`.
/// - The mission shaping's potential counts the whole route left (to the next region, then on
///   through the regions the automaton still needs) and refunds nothing on a crash: with the
///   distance to the next region alone, entering `a` cost `k·dist(a, b)` at once and the
///   greedy robots stopped at `a`'s rim; with Φ = 0 at every terminal state a crash paid the
///   route back, which is why this test once needed a crash penalty of −100.
/// - Crash −10 (the mapless experiment's): at −100 and −30 with the new shaping the agents
///   grew timid (3, 1, 0 and 0, 18, 14 of 20 over seeds 5, 1, 2).
/// - DB-V's speed weight `beta2` 0.3 instead of 1: at 1 a loop at full speed pays about
///   0.21 per step forever, worth about 21 at γ = 0.99, more than the goal's 10; seeds 5, 1,
///   2 reached 20, 0, 19 of 20 at 1 and 18, 20, 14 at 0.3.
/// - The progress term toward the route (k = β1 = 10 per metre) and the DFA-distance term
///   (+5 per automaton step) with discount 1; the goal pays 10, as the mapless test's
///   `r_found`.
fn mission_env() -> TimeLimit<MissionShaping> {
    two_places::mission_env(two_places::DENSE, true)
}

/// Greedy successes over the episodes seeded `first`, `first + 1`, ...
fn successes(
    env: &mut TimeLimit<MissionShaping>,
    agent: &mut Ddpg,
    first: u64,
    episodes: u64,
) -> usize {
    (0..episodes)
        .filter(|e| {
            run_episode(
                env,
                agent,
                Some(first + e),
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

/// 20 seeded greedy episodes from random starts (outside both places): the untrained actor
/// completes none. TD3 + `mask` + CRM trains for 36k steps (about 150 episodes, 16–18 s in
/// release); every 3k steps the greedy actor drives 10 validation episodes (seeds of their
/// own), and the best networks are kept, as SB3's `EvalCallback` keeps its best model: DDPG
/// runs here rise and then collapse (one reached 19/20 at 36k steps and ended at 1/20). With
/// this selection seeds 1, 2, 3, 5 and 6 complete 20/20; without it (30k steps, last networks)
/// seeds 1–6 gave 20, 14, 20, 18, 18, 12. The assertion asks 18 of 20.
#[test]
fn td3_mask_crm_learns_two_places_in_sequence() {
    const STEPS: u64 = 36_000;
    const VALIDATE_EVERY: u64 = 3_000;
    const THRESHOLD: usize = 18;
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
    let before = successes(&mut env, &mut agent, TEST_SEEDS, 20);
    let start = std::time::Instant::now();
    let mut episode = 0;
    let mut next_validation = VALIDATE_EVERY;
    let mut best: Option<(usize, DdpgNetworks)> = None;
    let mut keep_best = |agent: &mut Ddpg, env: &mut TimeLimit<MissionShaping>| {
        let v = successes(env, agent, VALIDATION_SEEDS, 10);
        if best.as_ref().is_none_or(|(b, _)| v >= *b) {
            best = Some((v, agent.networks()));
        }
    };
    while agent.steps() < STEPS {
        if agent.steps() >= next_validation {
            next_validation += VALIDATE_EVERY;
            keep_best(&mut agent, &mut env);
        }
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
    keep_best(&mut agent, &mut env);
    let (validated, nets) = best.expect("validated at least once");
    agent.restore_networks(nets);
    let seconds = start.elapsed().as_secs_f64();
    let after = successes(&mut env, &mut agent, TEST_SEEDS, 20);
    eprintln!(
        "two places: {before}/20 before, {after}/20 after {} steps ({episode} episodes, \
         {} stored transitions; kept networks scored {validated}/10 in validation) in {seconds:.1} s",
        agent.steps(),
        agent.replay_len()
    );
    assert!(before <= 2, "untrained policy already good? {before}/20");
    assert!(
        after >= THRESHOLD,
        "did not learn: {before}/20 -> {after}/20"
    );
}
