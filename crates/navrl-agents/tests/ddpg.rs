//! DDPG/TD3: the target rule by hand, truncation vs termination, save/load, determinism, and
//! short seeded learning runs on Pendulum-v1 and in an empty navigation room.

use navrl_agents::ddpg::{Ddpg, DdpgConfig, NoiseKind};
use navrl_agents::driver::run_episode;
use navrl_agents::{Agent, AgentError, Transition};
use navrl_env::classic::Pendulum;
use navrl_env::space::BoxSpace;
use navrl_env::{Action, Env, Obs, ObsSpace, Space};

fn tiny_spaces() -> (ObsSpace, Space) {
    (
        ObsSpace::features(BoxSpace::uniform(2, -1.0, 1.0)),
        Space::Box(BoxSpace::new(vec![-2.0, 0.0], vec![2.0, 1.0])),
    )
}

fn tiny(cfg: DdpgConfig) -> Ddpg {
    let (o, a) = tiny_spaces();
    Ddpg::new(cfg, &o, &a, 7).unwrap()
}

/// Sets the target networks so that `u' = tanh(b)` per dimension and
/// `Q'_i(s', u') = w · relu(u'_0 + u'_1) + c_i`.
fn set_targets(agent: &mut Ddpg, b: [f32; 2], w: f32, c: [f32; 2]) {
    let actor = agent.actor_target_mut();
    actor.params_mut().fill(0.0);
    let layout = actor.tensor_layout();
    let (_, _, off) = layout.last().unwrap().clone();
    actor.params_mut()[off..off + 2].copy_from_slice(&b);
    for (i, critic) in agent.critic_targets_mut().iter_mut().enumerate() {
        critic.params_mut().fill(0.0);
        let spec = critic.spec().clone();
        let layout = critic.tensor_layout();
        // layers.1.weight is [h2, h1 + 2]: unit 0 reads both action columns with weight 1.
        let (_, shape, w1) = layout[2].clone();
        let cols = shape[1];
        assert_eq!(cols, spec.hidden[0] + 2);
        critic.params_mut()[w1 + cols - 2] = 1.0;
        critic.params_mut()[w1 + cols - 1] = 1.0;
        // Output layer: weight w on unit 0 of the last hidden layer, bias c_i.
        let (_, _, wo) = layout[layout.len() - 2].clone();
        let (_, _, bo) = layout[layout.len() - 1].clone();
        critic.params_mut()[wo] = w;
        critic.params_mut()[bo] = c[i];
    }
}

#[test]
fn ddpg_target_rule_by_hand() {
    let cfg = DdpgConfig {
        actor_hidden: vec![4],
        critic_hidden: vec![3, 3],
        gamma: 0.9,
        ..DdpgConfig::ddpg()
    };
    let mut agent = tiny(cfg);
    // The second critic layer must be [h2, h1 + act]: the action joins there, so with one
    // hidden layer between the join and the output, Q' = 2·relu(u0 + u1) + 0.5.
    set_targets(&mut agent, [0.5, 0.2], 2.0, [0.5, 0.0]);
    let (u0, u1) = (0.5f32.tanh(), 0.2f32.tanh());
    let q = 2.0 * (u0 + u1) + 0.5;
    let y = agent.td_targets(
        &[vec![0.3, -0.1], vec![0.0, 0.0]],
        &[1.0, -2.0],
        &[false, true],
    );
    assert!((y[0] - (1.0 + 0.9 * q)).abs() < 1e-5, "bootstrapped: {y:?}");
    assert!(
        (y[1] - -2.0).abs() < 1e-6,
        "terminated: no bootstrap, {y:?}"
    );
}

#[test]
fn td3_target_takes_the_min_and_smooths_within_the_clip() {
    let cfg = DdpgConfig {
        actor_hidden: vec![4],
        critic_hidden: vec![3, 3],
        gamma: 0.5,
        target_noise: 0.0,
        ..DdpgConfig::td3()
    };
    let mut agent = tiny(cfg.clone());
    set_targets(&mut agent, [0.1, 0.1], 1.0, [3.0, 1.0]);
    let u = 0.1f32.tanh();
    let y = agent.td_targets(&[vec![0.0, 0.0]], &[0.0], &[false]);
    assert!(
        (y[0] - 0.5 * (2.0 * u + 1.0)).abs() < 1e-5,
        "min of the twins: {y:?}"
    );

    // With smoothing, each u' moves by at most the clip, so y stays in a known band and varies.
    let mut agent = tiny(DdpgConfig {
        target_noise: 0.2,
        target_noise_clip: 0.1,
        ..cfg
    });
    set_targets(&mut agent, [0.1, 0.1], 1.0, [3.0, 1.0]);
    let rows = vec![vec![0.0, 0.0]; 200];
    let y = agent.td_targets(&rows, &[0.0; 200], &[false; 200]);
    let lo = 0.5 * (2.0 * (u - 0.1) + 1.0) - 1e-5;
    let hi = 0.5 * (2.0 * (u + 0.1) + 1.0) + 1e-5;
    assert!(
        y.iter().all(|v| (lo..=hi).contains(v)),
        "outside [{lo}, {hi}]"
    );
    let spread =
        y.iter().copied().fold(f32::MIN, f32::max) - y.iter().copied().fold(f32::MAX, f32::min);
    assert!(
        spread > 0.05,
        "smoothing noise had no effect: spread {spread}"
    );
}

#[test]
fn truncation_is_stored_as_bootstrapping_and_actions_normalised() {
    let mut agent = tiny(DdpgConfig {
        actor_hidden: vec![4],
        critic_hidden: vec![4],
        ..DdpgConfig::default()
    });
    let o = Obs::features(vec![0.1, 0.2]);
    let n = Obs::features(vec![0.3, 0.4]);
    let a = Action::Continuous(vec![2.0, 0.5]);
    for (terminated, truncated) in [(false, true), (true, false)] {
        agent
            .observe(&Transition {
                obs: &o,
                action: &a,
                reward: 1.5,
                next_obs: &n,
                terminated,
                truncated,
                counterfactuals: &[],
            })
            .unwrap();
    }
    let (_, u, r, next, term) = agent.replay_get(0).unwrap();
    assert_eq!(
        (u, r, next, term),
        (&[1.0f32, 0.0][..], 1.5, &[0.3f32, 0.4][..], false)
    );
    assert!(agent.replay_get(1).unwrap().4, "termination is stored");
}

#[test]
fn bad_config_and_spaces_are_refused_with_the_field() {
    let (o, a) = tiny_spaces();
    let err = Ddpg::new(
        DdpgConfig {
            tau: 0.0,
            ..DdpgConfig::default()
        },
        &o,
        &a,
        0,
    )
    .unwrap_err();
    assert!(
        matches!(err, AgentError::InvalidConfig { ref field, .. } if field == "tau"),
        "{err}"
    );
    let err = Ddpg::new(
        DdpgConfig {
            critic_join_layer: 4,
            ..DdpgConfig::default()
        },
        &o,
        &a,
        0,
    )
    .unwrap_err();
    assert!(err.to_string().contains("critic_join_layer"), "{err}");
    let err = Ddpg::new(DdpgConfig::default(), &o, &Space::Discrete { n: 3 }, 0).unwrap_err();
    assert!(matches!(err, AgentError::UnsupportedSpace(_)), "{err}");
    let unbounded = Space::Box(BoxSpace::uniform(1, f32::NEG_INFINITY, f32::INFINITY));
    assert!(Ddpg::new(DdpgConfig::default(), &o, &unbounded, 0).is_err());
}

fn small(kind: NoiseKind, td3: bool) -> DdpgConfig {
    let base = if td3 {
        DdpgConfig::td3()
    } else {
        DdpgConfig::ddpg()
    };
    DdpgConfig {
        actor_hidden: vec![64, 64],
        critic_hidden: vec![64, 64],
        actor_lr: 1e-3,
        critic_lr: 1e-3,
        tau: 0.005,
        batch_size: 64,
        buffer_size: 50_000,
        learning_starts: 400,
        noise: navrl_agents::ddpg::NoiseConfig {
            kind,
            sigma: navrl_agents::schedule::Linear::constant(0.1),
            ..Default::default()
        },
        ..base
    }
}

fn train(agent: &mut Ddpg, env: &mut impl Env, episodes: u64, first_seed: u64) {
    for e in 0..episodes {
        run_episode(
            env,
            agent,
            Some(first_seed + e),
            true,
            1000,
            |_, _| {},
            |_| {},
        )
        .unwrap();
    }
}

#[test]
fn save_load_round_trip_continues_identically() {
    let mut env = Pendulum::v1();
    let (o, a) = (env.observation_space(), env.action_space());
    let cfg = DdpgConfig {
        buffer_size: 500, // wraps, so the ring position matters
        ..small(NoiseKind::OrnsteinUhlenbeck, true)
    };
    let mut agent = Ddpg::new(cfg.clone(), &o, &a, 3).unwrap();
    train(&mut agent, &mut env, 3, 0);
    run_episode(&mut env, &mut agent, Some(50), true, 37, |_, _| {}, |_| {}).unwrap(); // mid-episode OU state
    let dir = std::env::temp_dir().join(format!("navrl-ddpg-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    agent.save(&dir).unwrap();
    let mut restored = Ddpg::new(cfg.clone(), &o, &a, 99).unwrap();
    restored.load(&dir).unwrap();
    assert_eq!(restored.all_params(), agent.all_params());
    assert_eq!(
        (restored.steps(), restored.updates()),
        (agent.steps(), agent.updates())
    );
    let mut env2 = Pendulum::v1();
    train(&mut agent, &mut env, 1, 10);
    train(&mut restored, &mut env2, 1, 10);
    assert_eq!(
        restored.all_params(),
        agent.all_params(),
        "training diverged after load"
    );
    // A checkpoint refuses a differently configured agent.
    let mut other = Ddpg::new(DdpgConfig { gamma: 0.5, ..cfg }, &o, &a, 0).unwrap();
    assert!(other.load(&dir).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn same_seed_same_numbers() {
    let run = || {
        let mut env = Pendulum::v1();
        let mut agent = Ddpg::new(
            small(NoiseKind::Gaussian, false),
            &env.observation_space(),
            &env.action_space(),
            5,
        )
        .unwrap();
        train(&mut agent, &mut env, 3, 0);
        agent.all_params()
    };
    assert_eq!(run(), run());
}

fn greedy_return(agent: &mut Ddpg, episodes: u64) -> f64 {
    let mut env = Pendulum::v1();
    (0..episodes)
        .map(|e| {
            run_episode(
                &mut env,
                agent,
                Some(10_000 + e),
                false,
                1000,
                |_, _| {},
                |_| {},
            )
            .unwrap()
            .ret
        })
        .sum::<f64>()
        / episodes as f64
}

/// Pendulum-v1: a random or untrained policy scores about −1200; swinging up and balancing
/// scores above −400. TD3 with small networks gets there in 40 episodes (8,000 steps).
#[test]
fn td3_learns_pendulum_swing_up() {
    let mut env = Pendulum::v1();
    let mut agent = Ddpg::new(
        small(NoiseKind::Gaussian, true),
        &env.observation_space(),
        &env.action_space(),
        1,
    )
    .unwrap();
    let before = greedy_return(&mut agent, 5);
    train(&mut agent, &mut env, 40, 0);
    let after = greedy_return(&mut agent, 5);
    eprintln!("pendulum greedy return: before {before:.0}, after {after:.0}");
    assert!(before < -700.0, "untrained policy already good? {before}");
    assert!(after > -450.0, "did not learn: {before:.0} -> {after:.0}");
}

/// The mapless-navigation world reduced to an empty 4 m room: TD3 with small networks learns
/// to drive to the target within 20k steps. An untrained policy reaches almost none of 20
/// seeded targets.
#[test]
fn td3_learns_to_reach_targets_in_an_empty_room() {
    use navrl_env::diffdrive::{DiffDrive, DiffDriveConfig};
    let dir = std::env::temp_dir().join(format!("navrl-ddpg-room-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("room.toml");
    std::fs::write(
        &map,
        "name = \"room\"\nbounds = [[0.0, 0.0], [4.0, 4.0]]\nwalls = true\n",
    )
    .unwrap();
    let mut cfg = DiffDriveConfig {
        map: map.display().to_string(),
        max_steps: 200,
        ..DiffDriveConfig::default()
    };
    cfg.task.min_distance = 1.0;
    cfg.reward.r_found = 10.0;
    cfg.reward.r_found_v = 10.0;
    cfg.reward.r_crash = -10.0;
    let mut env = DiffDrive::new(cfg).unwrap().with_time_limit();
    let mut agent_cfg = small(NoiseKind::Gaussian, true);
    agent_cfg.learning_starts = 1000;
    agent_cfg.noise.sigma = navrl_agents::schedule::Linear::constant(0.2);
    let mut agent = Ddpg::new(agent_cfg, &env.observation_space(), &env.action_space(), 3).unwrap();
    let successes = |agent: &mut Ddpg, env: &mut _| {
        (0..20)
            .filter(|e| {
                run_episode(env, agent, Some(50_000 + e), false, 200, |_, _| {}, |_| {})
                    .unwrap()
                    .success
                    == Some(true)
            })
            .count()
    };
    let before = successes(&mut agent, &mut env);
    let mut episode = 0;
    // 20k steps (about 10 s): 0/20 -> 18/20 here; 10k steps gave 14/20.
    while agent.steps() < 20_000 {
        run_episode(
            &mut env,
            &mut agent,
            Some(episode),
            true,
            200,
            |_, _| {},
            |_| {},
        )
        .unwrap();
        episode += 1;
    }
    let after = successes(&mut agent, &mut env);
    eprintln!(
        "empty room: {before}/20 targets before, {after}/20 after {} steps",
        agent.steps()
    );
    std::fs::remove_dir_all(&dir).ok();
    assert!(before <= 4, "untrained policy already good? {before}/20");
    assert!(after >= 15, "did not learn: {before}/20 -> {after}/20");
}

/// `critic_join_layer = 0`: the critic is one MLP on `[s | u]` (SB3's layout), and training
/// through it runs and is deterministic.
#[test]
fn critic_joined_at_the_input_is_a_plain_mlp_on_obs_and_action() {
    use navrl_agents::nn::{MlpSpec, Workspace};
    let mut env = Pendulum::v1();
    let (o, a) = (env.observation_space(), env.action_space());
    let cfg = DdpgConfig {
        critic_join_layer: 0,
        learning_starts: 100,
        ..small(NoiseKind::Gaussian, true)
    };
    let mut agent = Ddpg::new(cfg.clone(), &o, &a, 4).unwrap();
    let spec = agent.critics()[0].spec().clone();
    assert_eq!(spec.layer_in(0), 3 + 1);
    assert_eq!(spec.layer_in(1), 64);
    train(&mut agent, &mut env, 2, 0);
    assert!(agent.updates() > 0);
    // Q(s, a) of the agent equals the same weights as a plain MLP on the concatenation.
    let mut plain = navrl_agents::nn::Mlp::new(
        &MlpSpec::new(4, &spec.hidden, 1, spec.activation),
        &mut <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0),
    );
    plain
        .params_mut()
        .copy_from_slice(agent.critics()[0].params());
    let obs = Obs::features(vec![0.3, -0.9, 1.5]);
    let u = 0.25f32; // environment units: torque in [−2, 2] → normalised 0.125
    let x = ndarray::Array2::from_shape_vec((1, 4), vec![0.3, -0.9, 1.5, u / 2.0]).unwrap();
    let want = plain.forward(&mut Workspace::default(), x.view(), None, None)[[0, 0]];
    assert!((agent.q_value(&obs, &[u]) - want).abs() < 1e-6);
    let mut again = Ddpg::new(cfg, &o, &a, 4).unwrap();
    train(&mut again, &mut Pendulum::v1(), 2, 0);
    assert_eq!(again.all_params(), agent.all_params());
}
