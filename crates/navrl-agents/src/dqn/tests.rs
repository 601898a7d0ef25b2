//! Double DQN tests: the target rule, timeout bootstrapping, learning with every network kind
//! and with CRM, determinism, checkpoints, bad input.

use super::*;
use crate::driver::run_episode;
use crate::test_envs::{Forever, ThereAndBack};
use navrl_env::classic::CartPole;
use navrl_env::env::Counterfactual;
use navrl_env::wrappers::TimeLimit;
use navrl_env::{BoxSpace, Env};

fn train<E: Env>(env: &mut E, agent: &mut Dqn, episodes: usize, seed: u64) -> Vec<f64> {
    (0..episodes)
        .map(|e| {
            run_episode(
                env,
                agent,
                (e == 0).then_some(seed),
                true,
                10_000,
                |_, _| {},
                |_| {},
            )
            .unwrap()
            .ret
        })
        .collect()
}

fn small() -> DqnConfig {
    DqnConfig {
        learning_rate: Linear::constant(1e-3),
        epsilon: Linear {
            initial: 1.0,
            final_value: 0.05,
            duration: 2_000,
        },
        buffer_size: 10_000,
        learning_starts: 200,
        batch_size: 32,
        train_freq: 1,
        target_update_interval: 100,
        hidden: vec![32, 32],
        ..DqnConfig::default()
    }
}

#[test]
fn targets_follow_the_double_dqn_rule() {
    for double in [true, false] {
        let space = ObsSpace::features(BoxSpace::uniform(2, -1.0, 1.0));
        let cfg = DqnConfig {
            batch_size: 8,
            double,
            gamma: 0.9,
            ..DqnConfig::default()
        };
        let mut dqn = Dqn::new(cfg, &space, &Space::Discrete { n: 3 }, 0).unwrap();
        // Make the target network differ from the online one.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let other = AutoNet::new(
            NetworkKind::None,
            &space,
            &[64, 64],
            3,
            Activation::Relu,
            AdamConfig::default(),
            &mut rng,
        );
        dqn.target.copy_from(&other);
        for i in 0..20 {
            let x = i as f32 / 20.0;
            dqn.replay.push(
                &[x, -x],
                0,
                i % 3,
                f64::from(x),
                &[-x, x * 0.5],
                0,
                i % 4 == 0,
            );
        }
        dqn.update(0.0).unwrap();
        for j in 0..8 {
            let i = dqn.batch.idx[j];
            let next = dqn.replay.next_obs[i * 2..i * 2 + 2].to_vec();
            let next_obs = Obs::features(next.clone());
            let q_online = dqn.q_values(&next_obs);
            let mut ws = AutoWorkspace::default();
            let q_target = dqn.target.forward_one(&mut ws, &next, 0).to_vec();
            let bootstrap = if double {
                q_target[argmax(&q_online)]
            } else {
                q_target.iter().copied().fold(f32::MIN, f32::max)
            };
            let not_done = if dqn.replay.terminal[i] { 0.0 } else { 1.0 };
            let want = dqn.replay.reward[i] + 0.9 * not_done * bootstrap;
            assert!(
                (dqn.batch.target[j] - want).abs() < 1e-5,
                "double={double} row {j}"
            );
        }
    }
}

/// Pays 1 forever under a 20-step limit, γ = 0.9: Q must approach 1/(1−γ) = 10.
#[test]
fn truncation_is_bootstrapped_from_the_final_observation() {
    let mut env = TimeLimit::new(Forever, 20);
    let cfg = DqnConfig {
        gamma: 0.9,
        network: NetworkKind::None,
        ..small()
    };
    let mut dqn = Dqn::new(cfg, &env.observation_space(), &env.action_space(), 1).unwrap();
    train(&mut env, &mut dqn, 300, 1);
    let q = dqn.q_values(&Obs::features(vec![0.5]));
    for v in q {
        assert!((v - 10.0).abs() < 0.8, "Q = {v}");
    }
}

#[test]
fn every_network_kind_learns_there_and_back_except_none() {
    for kind in [
        NetworkKind::Mask,
        NetworkKind::Onehot,
        NetworkKind::Separate,
        NetworkKind::None,
    ] {
        let mut env = TimeLimit::new(ThereAndBack::new(4), 30);
        let cfg = DqnConfig {
            network: kind,
            hidden: vec![16, 16],
            ..small()
        };
        let mut dqn = Dqn::new(cfg, &env.observation_space(), &env.action_space(), 2).unwrap();
        train(&mut env, &mut dqn, 300, 2);
        let s = run_episode(&mut env, &mut dqn, Some(0), false, 100, |_, _| {}, |_| {}).unwrap();
        assert_eq!(
            s.success == Some(true),
            kind != NetworkKind::None,
            "{kind:?}"
        );
    }
}

#[test]
fn crm_stores_every_counterfactual_and_learns() {
    let space = ObsSpace {
        features: BoxSpace::uniform(1, 0.0, 1.0),
        automata: vec![3],
    };
    let mut dqn = Dqn::new(
        DqnConfig {
            crm: true,
            ..small()
        },
        &space,
        &Space::Discrete { n: 2 },
        0,
    )
    .unwrap();
    let obs = Obs {
        features: vec![0.5],
        automata: vec![1],
    };
    let next = Obs {
        features: vec![0.6],
        automata: vec![2],
    };
    let cf = |from: u32, to: u32, r: f64| Counterfactual {
        automata: vec![from],
        next_automata: vec![to],
        reward: r,
        terminated: to == 2,
    };
    let cfs = [cf(0, 0, 0.0), cf(1, 2, 1.0), cf(2, 2, 0.0)];
    let t = Transition {
        obs: &obs,
        action: &Action::Discrete(1),
        reward: 1.0,
        next_obs: &next,
        terminated: true,
        truncated: false,
        counterfactuals: &cfs,
    };
    dqn.observe(&t).unwrap();
    // The real one plus the two other states; the counterfactual equal to the real state is
    // not stored twice.
    assert_eq!(dqn.replay_len(), 3);
    assert_eq!(dqn.replay.state, vec![1, 0, 2]);
    assert_eq!(dqn.replay.next_state, vec![2, 0, 2]);
    assert_eq!(dqn.replay.terminal, vec![true, false, true]);

    let mut env = ThereAndBack::new(4);
    env.counterfactuals = true;
    let mut env = TimeLimit::new(env, 30);
    let mut dqn = Dqn::new(
        DqnConfig {
            crm: true,
            ..small()
        },
        &env.observation_space(),
        &env.action_space(),
        3,
    )
    .unwrap();
    train(&mut env, &mut dqn, 200, 3);
    assert!(dqn.replay_len() as u64 > dqn.steps() * 3 / 2);
    let s = run_episode(&mut env, &mut dqn, Some(0), false, 100, |_, _| {}, |_| {}).unwrap();
    assert_eq!(s.success, Some(true));
}

#[test]
fn learns_cartpole_somewhat() {
    let mut env = CartPole::v1();
    let cfg = DqnConfig {
        learning_rate: Linear::constant(2.3e-3),
        epsilon: Linear {
            initial: 1.0,
            final_value: 0.04,
            duration: 8_000,
        },
        buffer_size: 50_000,
        learning_starts: 1_000,
        batch_size: 64,
        train_freq: 64,
        gradient_steps: 32,
        target_update_interval: 32,
        hidden: vec![64, 64],
        ..DqnConfig::default()
    };
    let mut dqn = Dqn::new(cfg, &env.observation_space(), &env.action_space(), 4).unwrap();
    let mut rets = Vec::new();
    let mut first = true;
    while dqn.steps() < 25_000 {
        let s = run_episode(
            &mut env,
            &mut dqn,
            first.then_some(4),
            true,
            600,
            |_, _| {},
            |_| {},
        )
        .unwrap();
        first = false;
        rets.push(s.ret);
    }
    let eval: f64 = (0..5)
        .map(|i| {
            run_episode(
                &mut env,
                &mut dqn,
                Some(100 + i),
                false,
                600,
                |_, _| {},
                |_| {},
            )
            .unwrap()
            .ret
        })
        .sum::<f64>()
        / 5.0;
    // A uniformly random policy averages about 22.
    assert!(eval > 100.0, "greedy mean return {eval}");
}

#[test]
fn same_seed_same_numbers() {
    let run = || {
        let mut env = CartPole::v1();
        let mut dqn = Dqn::new(small(), &env.observation_space(), &env.action_space(), 11).unwrap();
        let r = train(&mut env, &mut dqn, 30, 2);
        (r, dqn.online.nets()[0].params().to_vec())
    };
    assert!(run() == run());
}

#[test]
fn checkpoints_continue_exactly_with_the_replay_memory() {
    let dir = std::env::temp_dir().join(format!("navrl-dqn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut env = CartPole::v1();
    let mut a = Dqn::new(small(), &env.observation_space(), &env.action_space(), 8).unwrap();
    train(&mut env, &mut a, 20, 8);
    a.save(&dir).unwrap();
    let mut b = Dqn::new(small(), &env.observation_space(), &env.action_space(), 99).unwrap();
    b.load(&dir).unwrap();
    assert_eq!(b.replay_len(), a.replay_len());
    let (mut ea, mut eb) = (CartPole::v1(), CartPole::v1());
    let ra = train(&mut ea, &mut a, 10, 5);
    let rb = train(&mut eb, &mut b, 10, 5);
    assert_eq!(ra, rb);
    assert!(
        a.online.nets()[0].params() == b.online.nets()[0].params(),
        "weights differ"
    );
    assert!(
        a.target.nets()[0].params() == b.target.nets()[0].params(),
        "targets differ"
    );
    // Another network shape is refused, naming the tensor.
    let mut c = Dqn::new(
        DqnConfig {
            hidden: vec![8],
            ..small()
        },
        &env.observation_space(),
        &env.action_space(),
        0,
    )
    .unwrap();
    let err = c.load(&dir).unwrap_err().to_string();
    assert!(err.contains("online.0.layers.0.weight"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_refused_clearly() {
    let space = ObsSpace::features(BoxSpace::uniform(1, 0.0, 1.0));
    let err = Dqn::new(
        DqnConfig::default(),
        &space,
        &Space::Box(BoxSpace::uniform(1, -1.0, 1.0)),
        0,
    )
    .unwrap_err();
    assert!(matches!(err, AgentError::UnsupportedSpace(_)), "{err}");
    assert!(err.to_string().contains("Box(1)"));
    let err = Dqn::new(
        DqnConfig {
            tau: 0.0,
            ..DqnConfig::default()
        },
        &space,
        &Space::Discrete { n: 2 },
        0,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("tau"), "{err}");
    let err = toml::from_str::<DqnConfig>("buffer_sise = 5")
        .unwrap_err()
        .to_string();
    assert!(err.contains("buffer_sise"), "{err}");
    let cfg: DqnConfig = toml::from_str(
        "decay_unit = \"episodes\"\ncrm = true\n[epsilon]\ninitial = 0.75\nfinal_value = 0.01\nduration = 300\n",
    )
    .unwrap();
    assert_eq!(cfg.epsilon.duration, 300);
    assert!(cfg.crm);
    assert_eq!(cfg.decay_unit, DecayUnit::Episodes);
}

#[test]
fn schedules_count_episodes_when_asked() {
    let mut env = TimeLimit::new(ThereAndBack::new(3), 5);
    let cfg = DqnConfig {
        decay_unit: DecayUnit::Episodes,
        epsilon: Linear {
            initial: 0.75,
            final_value: 0.01,
            duration: 10,
        },
        learning_rate: Linear {
            initial: 1e-3,
            final_value: 1e-4,
            duration: 10,
        },
        ..small()
    };
    let mut dqn = Dqn::new(cfg, &env.observation_space(), &env.action_space(), 0).unwrap();
    train(&mut env, &mut dqn, 5, 0);
    assert!((dqn.epsilon() - (0.75 - 0.5 * 0.74)).abs() < 1e-12);
    assert!((dqn.learning_rate() - 5.5e-4).abs() < 1e-12);
    let names: Vec<_> = dqn.schedules().iter().map(|(n, _)| *n).collect();
    assert_eq!(names, ["epsilon", "learning_rate"]);
}

/// Steps `dqn` once on a constant transition of `Forever`.
fn observe_once(dqn: &mut Dqn) {
    let obs = Obs::features(vec![0.5]);
    let a = dqn.act(&obs, true);
    let t = Transition {
        obs: &obs,
        action: &a,
        reward: 1.0,
        next_obs: &obs,
        terminated: false,
        truncated: false,
        counterfactuals: &[],
    };
    dqn.observe(&t).unwrap();
}

#[test]
fn target_moves_every_n_steps_before_that_steps_update_when_counting_steps() {
    let space = Forever.observation_space();
    let cfg = DqnConfig {
        learning_starts: 10,
        train_freq: 1,
        target_update_interval: 5,
        target_update_unit: TargetUpdateUnit::Steps,
        ..small()
    };
    let mut dqn = Dqn::new(cfg, &space, &Forever.action_space(), 3).unwrap();
    let params = |n: &AutoNet| n.nets()[0].params().to_vec();
    for step in 1..=30u64 {
        let (online_before, target_before) = (params(&dqn.online), params(&dqn.target));
        observe_once(&mut dqn);
        let target = params(&dqn.target);
        if step % 5 == 0 {
            // SB3's order: the target takes the online weights, then this step learns.
            assert_eq!(target, online_before, "step {step}");
        } else {
            assert_eq!(target, target_before, "step {step}");
        }
        if step > 10 {
            assert_ne!(params(&dqn.online), online_before, "step {step} learns");
        }
    }
    assert_eq!(dqn.updates, 20);
    // Counting updates (the default): the copy follows every 5th update.
    let cfg = DqnConfig {
        target_update_unit: TargetUpdateUnit::Updates,
        ..dqn.cfg.clone()
    };
    let mut dqn = Dqn::new(cfg, &space, &Forever.action_space(), 3).unwrap();
    for _ in 0..30 {
        observe_once(&mut dqn);
        let synced = params(&dqn.target) == params(&dqn.online);
        assert_eq!(synced, dqn.updates % 5 == 0, "update {}", dqn.updates);
    }
}

#[test]
fn sb3_config_is_plain_dqn_with_run_length_schedules() {
    let c = DqnConfig::sb3(20_480);
    assert!(!c.double);
    assert_eq!(c.epsilon.duration, 2_048);
    assert_eq!((c.epsilon.initial, c.epsilon.final_value), (1.0, 0.05));
    assert_eq!(c.target_update_interval, 10_000);
    assert_eq!(c.target_update_unit, TargetUpdateUnit::Steps);
    let d = DqnConfig::default();
    assert_eq!(
        (
            c.learning_starts,
            c.train_freq,
            c.gradient_steps,
            c.batch_size,
            c.buffer_size
        ),
        (
            d.learning_starts,
            d.train_freq,
            d.gradient_steps,
            d.batch_size,
            d.buffer_size
        )
    );
    assert!(d.double);
    // Old configs (no `target_update_unit` key) still read, counting updates.
    let old: DqnConfig = serde_json::from_str(r#"{"target_update_interval": 7}"#).unwrap();
    assert_eq!(old.target_update_unit, TargetUpdateUnit::Updates);
    let steps: DqnConfig = serde_json::from_str(r#"{"target_update_unit": "steps"}"#).unwrap();
    assert_eq!(steps.target_update_unit, TargetUpdateUnit::Steps);
}

/// `mask_init = "block"` rescales the layers after the masked first layer by `√S`, keeps
/// the first layer, starts the target network equal to the online one, and is refused for a
/// network that is not `mask`.
#[test]
fn block_init_scales_the_layers_after_a_masked_one_and_needs_a_mask() {
    let space = ObsSpace {
        features: BoxSpace::uniform(3, -1.0, 1.0),
        automata: vec![4],
    };
    let act = Space::Discrete { n: 2 };
    let cfg = DqnConfig {
        hidden: vec![8, 8],
        ..DqnConfig::default()
    };
    let dense = Dqn::new(cfg.clone(), &space, &act, 7).unwrap();
    let block = Dqn::new(
        DqnConfig {
            mask_init: MaskInit::Block,
            ..cfg.clone()
        },
        &space,
        &act,
        7,
    )
    .unwrap();
    let y = block.online.nets()[0].params();
    crate::network::assert_rescaled_after(dense.online.nets()[0].params(), y, 32 * 3 + 32, 2.0);
    assert_eq!(block.target.nets()[0].params(), y);
    let e = Dqn::new(
        DqnConfig {
            network: NetworkKind::Separate,
            mask_init: MaskInit::Block,
            ..cfg
        },
        &space,
        &act,
        7,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("mask_init") && e.contains("\"separate\""), "{e}");
    assert!(
        !toml::to_string(&DqnConfig::default())
            .unwrap()
            .contains("mask_init")
    );
}
