//! PPO tests: GAE by hand, timeout bootstrapping, learning (discrete, continuous, every
//! network kind, KL penalty), determinism, checkpoints, bad input.

use super::*;
use crate::driver::run_episode;
use crate::test_envs::{Forever, Imitate, ThereAndBack};
use navrl_env::classic::CartPole;
use navrl_env::wrappers::TimeLimit;
use navrl_env::{BoxSpace, Env};

fn train<E: Env>(env: &mut E, agent: &mut Ppo, episodes: usize, seed: u64) -> Vec<f64> {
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

fn train_steps<E: Env>(env: &mut E, agent: &mut Ppo, steps: u64, seed: u64) -> Vec<f64> {
    let mut rets = Vec::new();
    let mut first = true;
    while agent.steps() < steps {
        let s = run_episode(
            env,
            agent,
            first.then_some(seed),
            true,
            10_000,
            |_, _| {},
            |_| {},
        )
        .unwrap();
        first = false;
        rets.push(s.ret);
    }
    rets
}

#[test]
fn gae_matches_a_hand_computation() {
    let space = ObsSpace::features(BoxSpace::uniform(1, 0.0, 1.0));
    let cfg = PpoConfig {
        n_steps: 4,
        gamma: 0.9,
        gae_lambda: 0.8,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(cfg, &space, &Space::Discrete { n: 2 }, 0).unwrap();
    ppo.buf.rewards = vec![1.0, 2.0, 0.5, -1.0];
    ppo.buf.values = vec![0.3, 0.6, 0.1, 0.4];
    // The episode ends after step 1; steps 2 and 3 belong to the next one.
    ppo.buf.dones = vec![false, true, false, false];
    ppo.compute_gae(0.7);
    let (g, l) = (0.9f32, 0.8f32);
    let d3 = -1.0 + g * 0.7 - 0.4;
    let a3 = d3;
    let d2 = 0.5 + g * 0.4 - 0.1;
    let a2 = d2 + g * l * a3;
    let d1 = 2.0 - 0.6; // terminal: no bootstrap
    let a1 = d1;
    let d0 = 1.0 + g * 0.6 - 0.3;
    let a0 = d0 + g * l * a1;
    let (_, adv, ret) = ppo.gae_view();
    for (got, want) in adv.iter().zip([a0, a1, a2, a3]) {
        assert!((got - want).abs() < 1e-6, "{adv:?}");
    }
    for (i, r) in ret.iter().enumerate() {
        assert!((r - (adv[i] + ppo.buf.values[i])).abs() < 1e-6);
    }
}

/// Pays 1 forever under a 20-step limit, γ = 0.9: the value must approach 1/(1−γ) = 10 (not
/// the ≈6.5 mean of truncated returns that treating the timeout as terminal would learn).
#[test]
fn truncation_is_bootstrapped_from_the_final_observation() {
    let mut env = TimeLimit::new(Forever, 20);
    let cfg = PpoConfig {
        n_steps: 200,
        batch_size: 50,
        gamma: 0.9,
        learning_rate: 3e-3,
        max_grad_norm: 10.0,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(cfg, &env.observation_space(), &env.action_space(), 1).unwrap();
    train(&mut env, &mut ppo, 300, 1);
    let v = ppo.value(&Obs::features(vec![0.5]));
    assert!((v - 10.0).abs() < 0.8, "V = {v}");
}

#[test]
fn learns_cartpole_quickly() {
    let mut env = CartPole::v1();
    let cfg = PpoConfig {
        n_steps: 256,
        batch_size: 64,
        n_epochs: 10,
        learning_rate: 1e-3,
        gae_lambda: 0.8,
        gamma: 0.98,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(cfg, &env.observation_space(), &env.action_space(), 3).unwrap();
    let rets = train_steps(&mut env, &mut ppo, 30_000, 3);
    let last: f64 = rets[rets.len() - 10..].iter().sum::<f64>() / 10.0;
    let first: f64 = rets[..10].iter().sum::<f64>() / 10.0;
    assert!(
        last > 150.0 && last > 3.0 * first,
        "first {first}, last {last}"
    );
}

#[test]
fn learns_a_continuous_action() {
    let mut env = Imitate::default();
    let cfg = PpoConfig {
        n_steps: 256,
        batch_size: 64,
        learning_rate: 3e-3,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(cfg, &env.observation_space(), &env.action_space(), 4).unwrap();
    let start = ppo.log_std[0];
    train(&mut env, &mut ppo, 6_000, 4);
    let mut err = 0.0;
    for x in [-0.8f32, -0.3, 0.0, 0.4, 0.9] {
        let a = ppo.act(&Obs::features(vec![x]), false);
        err += (a.as_continuous().unwrap()[0] - x).abs();
    }
    assert!(err / 5.0 < 0.1, "mean error {}", err / 5.0);
    assert!(
        ppo.log_std[0] < start - 0.5,
        "σ did not shrink: {}",
        ppo.log_std[0]
    );
}

#[test]
fn adaptive_kl_penalty_learns_and_adapts_beta() {
    let mut env = Imitate::default();
    let cfg = PpoConfig {
        n_steps: 256,
        batch_size: 64,
        learning_rate: 3e-3,
        kl_penalty: Some(KlPenalty::default()),
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(cfg, &env.observation_space(), &env.action_space(), 5).unwrap();
    let rets = train(&mut env, &mut ppo, 6_000, 5);
    let early = rets[..500].iter().sum::<f64>() / 500.0;
    let late = rets[rets.len() - 500..].iter().sum::<f64>() / 500.0;
    assert!(late > early + 0.2, "early {early}, late {late}");
    assert!(ppo.kl_beta != 1.0, "β never adapted");
}

fn greedy_success<E: Env>(env: &mut E, agent: &mut Ppo) -> bool {
    run_episode(env, agent, Some(0), false, 100, |_, _| {}, |_| {})
        .unwrap()
        .success
        .unwrap_or(false)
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
        let cfg = PpoConfig {
            n_steps: 256,
            batch_size: 64,
            learning_rate: 3e-3,
            ent_coef: 0.01,
            hidden: vec![16, 16],
            network: kind,
            ..PpoConfig::default()
        };
        let mut ppo = Ppo::new(cfg, &env.observation_space(), &env.action_space(), 6).unwrap();
        train(&mut env, &mut ppo, 400, 6);
        let ok = greedy_success(&mut env, &mut ppo);
        // Without the automaton state a deterministic policy cannot walk both legs.
        assert_eq!(ok, kind != NetworkKind::None, "{kind:?}");
    }
}

#[test]
fn same_seed_same_numbers() {
    let run = || {
        let mut env = CartPole::v1();
        let cfg = PpoConfig {
            n_steps: 128,
            batch_size: 32,
            n_epochs: 2,
            ..PpoConfig::default()
        };
        let mut ppo = Ppo::new(cfg, &env.observation_space(), &env.action_space(), 11).unwrap();
        let r = train(&mut env, &mut ppo, 30, 2);
        (r, ppo.actor.nets()[0].params().to_vec())
    };
    assert_eq!(run(), run());
}

#[test]
fn checkpoints_continue_exactly() {
    let dir = std::env::temp_dir().join(format!("navrl-ppo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = PpoConfig {
        n_steps: 100,
        batch_size: 25,
        n_epochs: 2,
        ..PpoConfig::default()
    };
    let mut env = CartPole::v1();
    let mut a = Ppo::new(
        cfg.clone(),
        &env.observation_space(),
        &env.action_space(),
        8,
    )
    .unwrap();
    train(&mut env, &mut a, 12, 8); // mid-rollout after this
    assert!(a.buf.pos > 0);
    a.save(&dir).unwrap();
    let mut b = Ppo::new(
        cfg.clone(),
        &env.observation_space(),
        &env.action_space(),
        99,
    )
    .unwrap();
    b.load(&dir).unwrap();
    let mut env_a = CartPole::v1();
    let mut env_b = CartPole::v1();
    let ra = train(&mut env_a, &mut a, 10, 5);
    let rb = train(&mut env_b, &mut b, 10, 5);
    assert_eq!(ra, rb);
    assert!(
        a.actor.nets()[0].params() == b.actor.nets()[0].params(),
        "weights differ"
    );
    // Another action space is refused, naming the file.
    let mut c = Ppo::new(cfg, &env.observation_space(), &Space::Discrete { n: 3 }, 0).unwrap();
    let err = c.load(&dir).unwrap_err().to_string();
    assert!(
        err.contains("ppo.json") && err.contains("action space"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_refused_clearly() {
    let space = ObsSpace::features(BoxSpace::uniform(1, 0.0, 1.0));
    let err = Ppo::new(PpoConfig::default(), &space, &Space::Discrete { n: 0 }, 0).unwrap_err();
    assert!(matches!(err, AgentError::UnsupportedSpace(_)), "{err}");
    let err = Ppo::new(
        PpoConfig {
            batch_size: 0,
            ..PpoConfig::default()
        },
        &space,
        &Space::Discrete { n: 2 },
        0,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("batch_size"), "{err}");
    let err = toml::from_str::<PpoConfig>("n_stepz = 5")
        .unwrap_err()
        .to_string();
    assert!(err.contains("n_stepz"), "{err}");
    let err = toml::from_str::<PpoConfig>("network = \"masked\"")
        .unwrap_err()
        .to_string();
    assert!(err.contains("masked"), "{err}");
    let cfg: PpoConfig =
        toml::from_str("n_steps = 512\nnetwork = \"onehot\"\n[kl_penalty]\ntarget = 0.02").unwrap();
    assert_eq!(cfg.n_steps, 512);
    assert_eq!(cfg.kl_penalty.unwrap().target, 0.02);
    assert_eq!(cfg.batch_size, 64);
}

#[test]
fn non_finite_reward_names_the_step() {
    let mut env = CartPole::v1();
    let mut ppo = Ppo::new(
        PpoConfig::default(),
        &env.observation_space(),
        &env.action_space(),
        0,
    )
    .unwrap();
    let (obs, _) = env.reset(Some(0));
    let a = ppo.act(&obs, true);
    let s = env.step(&a);
    let t = Transition {
        obs: &obs,
        action: &a,
        reward: f64::NAN,
        next_obs: &s.obs,
        terminated: false,
        truncated: false,
        counterfactuals: &[],
    };
    let err = ppo.observe(&t).unwrap_err().to_string();
    assert!(
        err.contains("non-finite") && err.contains("step 0"),
        "{err}"
    );
}

/// `mask_init = "block"` rescales the layers after the masked first layer by `√S` (each
/// block's rows as wide as one block's network would have them), keeps the first layer,
/// and is refused for a network that is not `mask`.
#[test]
fn block_init_scales_the_layers_after_a_masked_one_and_needs_a_mask() {
    let space = ObsSpace {
        features: BoxSpace::uniform(3, -1.0, 1.0),
        automata: vec![4],
    };
    let act = Space::Discrete { n: 2 };
    let cfg = PpoConfig {
        hidden: vec![8, 8],
        ..PpoConfig::default()
    };
    let dense = Ppo::new(cfg.clone(), &space, &act, 7).unwrap();
    let block = Ppo::new(
        PpoConfig {
            mask_init: MaskInit::Block,
            ..cfg.clone()
        },
        &space,
        &act,
        7,
    )
    .unwrap();
    for (d, b) in [(&dense.actor, &block.actor), (&dense.critic, &block.critic)] {
        // The first layer (3 inputs to 4 blocks of 8 units, and their biases) is kept.
        crate::network::assert_rescaled_after(
            d.nets()[0].params(),
            b.nets()[0].params(),
            32 * 3 + 32,
            2.0,
        );
    }
    let e = Ppo::new(
        PpoConfig {
            network: NetworkKind::Onehot,
            mask_init: MaskInit::Block,
            ..cfg
        },
        &space,
        &act,
        7,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("mask_init") && e.contains("\"onehot\""), "{e}");
    // Written out only when set.
    assert!(
        !toml::to_string(&PpoConfig::default())
            .unwrap()
            .contains("mask_init")
    );
}
