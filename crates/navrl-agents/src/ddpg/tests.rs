//! DDPG/TD3 with automaton states: the critic's action gradient through every network kind,
//! counterfactual experience in the replay memory, checkpoints of every kind, and a short
//! learning run on a continuous there-and-back corridor.

use super::*;
use crate::driver::run_episode;
use crate::test_envs::Shuttle;
use navrl_env::env::Counterfactual;
use navrl_env::wrappers::TimeLimit;
use navrl_env::{BoxSpace, Env};

const KINDS: [NetworkKind; 4] = [
    NetworkKind::Mask,
    NetworkKind::Onehot,
    NetworkKind::Separate,
    NetworkKind::None,
];

/// Three features, two goals of two states each (four joint states), a 2-d action box.
fn goal_spaces() -> (ObsSpace, Space) {
    (
        ObsSpace {
            features: BoxSpace::uniform(3, -1.0, 1.0),
            automata: vec![2, 2],
        },
        Space::Box(BoxSpace::new(vec![-2.0, 0.0], vec![2.0, 1.0])),
    )
}

/// The shuttle corridor with counterfactual states, 40 steps per episode.
fn shuttle_env() -> TimeLimit<Shuttle> {
    TimeLimit::new(Shuttle::with_counterfactuals(), 40)
}

/// A small TD3 with CRM on `network` that starts updating after 30 steps: the checkpoint
/// tests' agent.
fn small_crm(network: NetworkKind) -> DdpgConfig {
    DdpgConfig {
        actor_hidden: vec![8],
        critic_hidden: vec![8, 8],
        network,
        crm: true,
        learning_starts: 30,
        batch_size: 16,
        buffer_size: 5_000,
        ..DdpgConfig::td3()
    }
}

fn train<E: Env>(env: &mut E, agent: &mut Ddpg, episodes: u64, first_seed: u64) -> Vec<f64> {
    (0..episodes)
        .map(|e| {
            run_episode(
                env,
                agent,
                (e == 0).then_some(first_seed),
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

/// `dL/du` that the actor update reads from the critic ([`AutoNet::extra_grad`]) equals
/// central finite differences of `L = Σ_i w_i·Q(s_i, u_i, q_i)`, for every network kind
/// (and `mask` with a shared first layer) and both join layers, with rows of several
/// automaton states in one batch.
#[test]
fn critic_action_gradient_matches_finite_differences_for_every_kind() {
    let (o, a) = goal_spaces();
    let variants = KINDS
        .iter()
        .map(|k| (*k, 0))
        .chain([(NetworkKind::Mask, 1)]);
    for (kind, shared_layers) in variants {
        for join in [0, 1] {
            let cfg = DdpgConfig {
                actor_hidden: vec![5, 5],
                critic_hidden: vec![6, 4],
                critic_join_layer: join,
                activation: Activation::Tanh,
                network: kind,
                shared_layers,
                ..DdpgConfig::td3()
            };
            let agent = Ddpg::new(cfg, &o, &a, 3).unwrap();
            let mut critic = agent.critics[0].clone();
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            let x = Array2::from_shape_fn((6, 3), |_| rng.random_range(-1.0f32..1.0));
            let u = Array2::from_shape_fn((6, 2), |_| rng.random_range(-0.9f32..0.9));
            let states = [0, 3, 1, 3, 2, 0];
            let w: Vec<f32> = (0..6).map(|i| 0.5 + i as f32 * 0.25).collect();
            let mut ws = AutoWorkspace::default();
            critic.forward_joined(&mut ws, x.view(), Some(u.view()), &states);
            critic.zero_grad();
            let dq = Array2::from_shape_vec((6, 1), w.clone()).unwrap();
            critic.backward(&mut ws, dq.view());
            let du = critic.extra_grad(&mut ws).to_owned();
            let loss = |u: &Array2<f32>| -> f64 {
                let q = critic_forward(&critic, &mut AutoWorkspace::default(), &x, u, &states);
                q.iter()
                    .zip(&w)
                    .map(|(q, w)| f64::from(*q) * f64::from(*w))
                    .sum()
            };
            let eps = 1e-2f32;
            for i in 0..6 {
                for k in 0..2 {
                    let (mut up, mut dn) = (u.clone(), u.clone());
                    up[[i, k]] += eps;
                    dn[[i, k]] -= eps;
                    let fd = (loss(&up) - loss(&dn)) / (2.0 * f64::from(eps));
                    let g = f64::from(du[[i, k]]);
                    assert!(
                        (fd - g).abs() < 1e-3 + 1e-2 * g.abs(),
                        "{kind:?} join {join} row {i} dim {k}: analytic {g}, numeric {fd}"
                    );
                }
            }
            assert!(du.iter().any(|g| g.abs() > 1e-3), "{kind:?}: zero gradient");
        }
    }
}

/// `shared_layers` is for `mask` only, and leaves at least one layer of each network masked.
#[test]
fn shared_layers_are_checked_against_the_kind_and_the_layer_counts() {
    let (o, a) = goal_spaces();
    let base = DdpgConfig {
        actor_hidden: vec![8, 8],
        critic_hidden: vec![8, 8, 8],
        network: NetworkKind::Mask,
        shared_layers: 1,
        ..DdpgConfig::td3()
    };
    let agent = Ddpg::new(base.clone(), &o, &a, 1).unwrap();
    // The actor's trunk is 8 wide and shared; the masked layer is 8 per joint state.
    let spec = agent.actor_net().nets()[0].spec().clone();
    assert_eq!((spec.hidden, spec.mask_shared), (vec![8, 32], 1));
    for (cfg, want) in [
        (
            DdpgConfig {
                network: NetworkKind::Onehot,
                ..base.clone()
            },
            "network = \"onehot\"",
        ),
        (
            DdpgConfig {
                shared_layers: 2,
                ..base.clone()
            },
            "fewer than the hidden layers of actor and critic (2)",
        ),
    ] {
        let e = Ddpg::new(cfg, &o, &a, 1).unwrap_err().to_string();
        assert!(e.contains("shared_layers") && e.contains(want), "{e}");
    }
    let e = Ddpg::new(
        DdpgConfig {
            network: NetworkKind::Separate,
            shared_layers: 0,
            mask_init: MaskInit::Block,
            ..base.clone()
        },
        &o,
        &a,
        1,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("mask_init") && e.contains("\"separate\""), "{e}");
    // The block init changes the weights after the masked layers, not the trunk.
    let blocky = Ddpg::new(
        DdpgConfig {
            mask_init: MaskInit::Block,
            ..base.clone()
        },
        &o,
        &a,
        1,
    )
    .unwrap();
    let (x, y) = (
        agent.actor_net().nets()[0].params(),
        blocky.actor_net().nets()[0].params(),
    );
    let trunk = 8 * (3 + 1);
    assert_eq!(x[..trunk], y[..trunk]);
    assert_ne!(x[trunk..], y[trunk..]);
    // Written out only when set, so configs without it keep their text.
    let text = toml::to_string(&DdpgConfig::td3()).unwrap();
    assert!(!text.contains("shared_layers"), "{text}");
    assert!(
        toml::to_string(&base)
            .unwrap()
            .contains("shared_layers = 1")
    );
}

/// With `crm`, one real transition is stored once per joint automaton state the wrapper
/// reports (the real state's entry once, with the real reward); without, once.
#[test]
fn crm_stores_one_transition_per_counterfactual_state() {
    let (o, a) = goal_spaces();
    for crm in [false, true] {
        let cfg = DdpgConfig {
            actor_hidden: vec![4],
            critic_hidden: vec![4],
            network: NetworkKind::Mask,
            crm,
            ..DdpgConfig::td3()
        };
        let mut agent = Ddpg::new(cfg, &o, &a, 1).unwrap();
        let obs = Obs {
            features: vec![0.1, 0.2, 0.3],
            automata: vec![0, 1],
        };
        let next = Obs {
            features: vec![0.2, 0.2, 0.3],
            automata: vec![1, 1],
        };
        // Goal 1 moves to 1 from anywhere; goal 2 stays. Joint index = 2·q1 + q2.
        let cfs: Vec<Counterfactual> = (0..2u32)
            .flat_map(|q1| {
                (0..2u32).map(move |q2| Counterfactual {
                    automata: vec![q1, q2],
                    next_automata: vec![1, q2],
                    reward: f64::from(q1 + 2 * q2),
                    terminated: q1 == 1 && q2 == 1,
                })
            })
            .collect();
        let action = agent.act(&obs, true);
        agent
            .observe(&Transition {
                obs: &obs,
                action: &action,
                reward: 5.0,
                next_obs: &next,
                terminated: false,
                truncated: false,
                counterfactuals: &cfs,
            })
            .unwrap();
        if !crm {
            assert_eq!(agent.replay_len(), 1);
            assert_eq!(agent.replay_states(0), Some((1, 3)));
            continue;
        }
        assert_eq!(agent.replay_len(), 4);
        let rows: Vec<(u32, u32, f32, bool)> = (0..4)
            .map(|i| {
                let (q, nq) = agent.replay_states(i).unwrap();
                let (_, _, r, _, t) = agent.replay_get(i).unwrap();
                (q, nq, r, t)
            })
            .collect();
        assert_eq!(
            rows,
            [
                (1, 3, 5.0, false),
                (0, 2, 0.0, false),
                (2, 2, 1.0, false),
                (3, 3, 3.0, true)
            ]
        );
        let first = agent.replay_get(0).unwrap();
        for i in 1..4 {
            let row = agent.replay_get(i).unwrap();
            assert_eq!((row.0, row.1, row.3), (first.0, first.1, first.3));
        }
    }
}

/// Save, load into a fresh agent, continue: identical numbers for every kind (with CRM on
/// a goal environment); `none` keeps the tensor names of an automaton-blind checkpoint,
/// `separate` writes one network per state; another kind is refused naming both.
#[test]
fn checkpoints_round_trip_for_every_kind() {
    for kind in KINDS {
        let dir =
            std::env::temp_dir().join(format!("navrl-ddpg-{}-{}", kind.name(), std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cfg = small_crm(kind);
        let mut env = shuttle_env();
        let (o, a) = (env.observation_space(), env.action_space());
        let mut agent = Ddpg::new(cfg.clone(), &o, &a, 5).unwrap();
        train(&mut env, &mut agent, 3, 0);
        assert!(agent.updates() > 0, "{kind:?}");
        agent.save(&dir).unwrap();
        let f = TensorFile::read(&dir.join("ddpg.safetensors")).unwrap();
        let separate = kind == NetworkKind::Separate;
        for name in ["actor", "actor_target", "critic1", "critic2_target"] {
            assert_eq!(
                f.shape(&format!("{name}.layers.0.weight")).is_some(),
                !separate,
                "{kind:?} {name}"
            );
            assert_eq!(
                f.shape(&format!("{name}.1.layers.0.weight")).is_some(),
                separate,
                "{kind:?} {name}"
            );
        }
        let mut loaded = Ddpg::new(cfg.clone(), &o, &a, 99).unwrap();
        loaded.load(&dir).unwrap();
        assert_eq!(loaded.all_params(), agent.all_params(), "{kind:?}");
        assert_eq!(loaded.replay_len(), agent.replay_len());
        let mut env2 = env.clone();
        let ra = train(&mut env, &mut agent, 2, 7);
        let rb = train(&mut env2, &mut loaded, 2, 7);
        assert_eq!(ra, rb, "{kind:?}");
        assert_eq!(loaded.all_params(), agent.all_params(), "{kind:?}");
        let other = if kind == NetworkKind::Mask {
            NetworkKind::Onehot
        } else {
            NetworkKind::Mask
        };
        let mut wrong = Ddpg::new(
            DdpgConfig {
                network: other,
                ..cfg
            },
            &o,
            &a,
            5,
        )
        .unwrap();
        let e = wrong.load(&dir).unwrap_err().to_string();
        assert!(
            e.contains("ddpg.json")
                && e.contains(&format!("network = {:?}", kind.name()))
                && e.contains(&format!("network = {:?}", other.name())),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// A policy snapshot ([`Agent::save_policy`]) puts back every network and nothing else:
/// the replay memory and counters of the agent it is loaded into stay as they were.
#[test]
fn policy_snapshots_restore_the_networks_only() {
    let dir = std::env::temp_dir().join(format!("navrl-ddpg-policy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut env = shuttle_env();
    let (o, a) = (env.observation_space(), env.action_space());
    let mut agent = Ddpg::new(small_crm(NetworkKind::Mask), &o, &a, 5).unwrap();
    train(&mut env, &mut agent, 2, 0);
    assert!(agent.save_policy(&dir).unwrap());
    let (params, replay) = (agent.all_params(), agent.replay_len());
    train(&mut env, &mut agent, 2, 3);
    let (steps, later) = (agent.steps(), agent.replay_len());
    assert!(later > replay);
    assert_ne!(agent.all_params(), params);
    agent.load_policy(&dir).unwrap();
    assert_eq!(agent.all_params(), params);
    assert_eq!((agent.steps(), agent.replay_len()), (steps, later));
    // Networks of another shape are refused, naming the file.
    let mut wide = Ddpg::new(
        DdpgConfig {
            actor_hidden: vec![9],
            ..small_crm(NetworkKind::Mask)
        },
        &o,
        &a,
        5,
    )
    .unwrap();
    let e = wide.load_policy(&dir).unwrap_err().to_string();
    assert!(e.contains("ddpg-policy.safetensors"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `actor_network` gives the actor its own variant: an `onehot` actor over `mask` critics
/// (block init on the critics only) trains, round-trips through a checkpoint, and is
/// refused by an agent whose actor is the critics' variant.
#[test]
fn an_onehot_actor_over_mask_critics() {
    let dir = std::env::temp_dir().join(format!("navrl-ddpg-actor-kind-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = DdpgConfig {
        actor_network: Some(NetworkKind::Onehot),
        mask_init: MaskInit::Block,
        shared_layers: 1,
        ..small_crm(NetworkKind::Mask)
    };
    let mut env = shuttle_env();
    let (o, a) = (env.observation_space(), env.action_space());
    let mut agent = Ddpg::new(cfg.clone(), &o, &a, 5).unwrap();
    assert_eq!(agent.actor_net().kind(), NetworkKind::Onehot);
    train(&mut env, &mut agent, 3, 0);
    agent.save(&dir).unwrap();
    let f = TensorFile::read(&dir.join("ddpg.safetensors")).unwrap();
    // One feature and two automaton states: the actor reads 1 + 2 inputs at width 8; the
    // critics' shared first layer is 8 wide, their masked second layer 2 × 8.
    assert_eq!(f.shape("actor.layers.0.weight"), Some(vec![8, 3]));
    assert_eq!(f.shape("critic1.layers.0.weight"), Some(vec![8, 1]));
    assert_eq!(f.shape("critic1.layers.1.weight").map(|s| s[0]), Some(16));
    let mut loaded = Ddpg::new(cfg.clone(), &o, &a, 99).unwrap();
    loaded.load(&dir).unwrap();
    assert_eq!(loaded.all_params(), agent.all_params());
    let text = toml::to_string(&cfg).unwrap();
    assert!(text.contains("actor_network = \"onehot\""), "{text}");
    assert!(
        !toml::to_string(&DdpgConfig::td3())
            .unwrap()
            .contains("actor_network")
    );
    let mut same = Ddpg::new(
        DdpgConfig {
            actor_network: None,
            actor_hidden: vec![8, 8],
            ..cfg.clone()
        },
        &o,
        &a,
        5,
    )
    .unwrap();
    let e = same.load(&dir).unwrap_err().to_string();
    assert!(
        e.contains("actor") && e.contains("\"onehot\"") && e.contains("\"mask\""),
        "{e}"
    );
    // Block init and shared layers need a `mask` network somewhere.
    for (field, c) in [
        (
            "mask_init",
            DdpgConfig {
                network: NetworkKind::Onehot,
                shared_layers: 0,
                ..cfg.clone()
            },
        ),
        (
            "shared_layers",
            DdpgConfig {
                network: NetworkKind::Onehot,
                mask_init: MaskInit::Dense,
                ..cfg.clone()
            },
        ),
    ] {
        let e = Ddpg::new(c, &o, &a, 1).unwrap_err().to_string();
        assert!(e.contains(field), "{field}: {e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The greedy action depends on the automaton state exactly when the network reads it.
#[test]
fn greedy_actions_read_the_automaton_state_unless_none() {
    let (o, a) = goal_spaces();
    for kind in KINDS {
        let cfg = DdpgConfig {
            actor_hidden: vec![6],
            critic_hidden: vec![6],
            network: kind,
            ..DdpgConfig::td3()
        };
        let mut agent = Ddpg::new(cfg, &o, &a, 2).unwrap();
        let features = vec![0.4, -0.3, 0.8];
        let act = |agent: &mut Ddpg, automata: Vec<u32>| {
            agent.act(
                &Obs {
                    features: features.clone(),
                    automata,
                },
                false,
            )
        };
        let (x, y) = (act(&mut agent, vec![0, 0]), act(&mut agent, vec![1, 1]));
        assert_eq!(kind == NetworkKind::None, x == y, "{kind:?}");
    }
}

/// TD3 with `mask` and CRM learns the continuous there-and-back corridor within 3,000
/// steps (10 of 10 greedy episodes succeed; the untrained actor succeeds in none).
#[test]
fn td3_mask_crm_learns_there_and_back() {
    let cfg = DdpgConfig {
        actor_hidden: vec![32, 32],
        critic_hidden: vec![32, 32],
        network: NetworkKind::Mask,
        crm: true,
        learning_starts: 200,
        batch_size: 64,
        buffer_size: 20_000,
        actor_lr: 1e-3,
        tau: 0.01,
        gamma: 0.95,
        noise: NoiseConfig {
            sigma: Linear::constant(0.3),
            ..NoiseConfig::default()
        },
        ..DdpgConfig::td3()
    };
    let mut env = shuttle_env();
    let (o, a) = (env.observation_space(), env.action_space());
    let mut agent = Ddpg::new(cfg, &o, &a, 11).unwrap();
    let greedy = |env: &mut TimeLimit<Shuttle>, agent: &mut Ddpg| {
        (0..10)
            .filter(|e| {
                run_episode(env, agent, Some(1000 + e), false, 40, |_, _| {}, |_| {})
                    .unwrap()
                    .ret
                    >= 1.0
            })
            .count()
    };
    let before = greedy(&mut env, &mut agent);
    while agent.steps() < 3_000 {
        let seed = agent.steps();
        train(&mut env, &mut agent, 1, seed);
    }
    let after = greedy(&mut env, &mut agent);
    assert_eq!((before, after), (0, 10));
}
