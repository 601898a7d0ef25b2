//! The deep agents as the runner uses them: configuration from a TOML `[agent]` table,
//! construction from an environment's spaces, training through `run_episode` behind
//! `Box<dyn Agent>`, and a checkpoint round trip in a fresh folder.

use navrl_agents::Agent;
use navrl_agents::dqn::{Dqn, DqnConfig};
use navrl_agents::driver::run_episode;
use navrl_agents::ppo::{Ppo, PpoConfig};
use navrl_env::Env;
use navrl_env::classic::{CartPole, Pendulum};

#[derive(serde::Deserialize)]
struct File<T> {
    agent: T,
}

fn build(kind: &str, text: &str, env: &impl Env) -> Box<dyn Agent> {
    let (obs, act) = (env.observation_space(), env.action_space());
    if kind == "ppo" {
        let f: File<PpoConfig> = toml::from_str(text).unwrap();
        Box::new(Ppo::new(f.agent, &obs, &act, 3).unwrap())
    } else {
        let f: File<DqnConfig> = toml::from_str(text).unwrap();
        Box::new(Dqn::new(f.agent, &obs, &act, 3).unwrap())
    }
}

fn train(agent: &mut dyn Agent, env: &mut impl Env, episodes: usize) -> Vec<f64> {
    (0..episodes)
        .map(|e| {
            run_episode(
                env,
                agent,
                (e == 0).then_some(1),
                true,
                1_000,
                |_, _| {},
                |_| {},
            )
            .unwrap()
            .ret
        })
        .collect()
}

#[test]
fn toml_configured_agents_train_save_and_resume() {
    let cases = [
        (
            "ppo",
            "[agent]\nn_steps = 128\nbatch_size = 32\nn_epochs = 4\nnetwork = \"none\"\n",
        ),
        (
            "dqn",
            "[agent]\nlearning_starts = 50\nbuffer_size = 5000\nnetwork = \"onehot\"\n[agent.epsilon]\ninitial = 1.0\nfinal_value = 0.1\nduration = 500\n",
        ),
    ];
    for (kind, text) in cases {
        let dir = std::env::temp_dir().join(format!("navrl-deep-{kind}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut env = CartPole::v1();
        let mut a = build(kind, text, &env);
        assert_eq!(a.name(), kind);
        train(a.as_mut(), &mut env, 15);
        a.save(&dir).unwrap();
        let mut b = build(kind, text, &env);
        b.load(&dir).unwrap();
        let (mut ea, mut eb) = (CartPole::v1(), CartPole::v1());
        assert_eq!(
            train(a.as_mut(), &mut ea, 5),
            train(b.as_mut(), &mut eb, 5),
            "{kind}"
        );
        assert_eq!(a.schedules(), b.schedules());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn a_loadable_checkpoint_survives_a_failed_load() {
    let dir = std::env::temp_dir().join(format!("navrl-deep-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut env = CartPole::v1();
    let mut a = build("dqn", "[agent]\nlearning_starts = 10\n", &env);
    train(a.as_mut(), &mut env, 3);
    a.save(&dir).unwrap();
    // Corrupt the weights: loading fails with the file's name and leaves the agent usable.
    std::fs::write(dir.join("dqn.safetensors"), b"not a tensor file").unwrap();
    let err = a.load(&dir).unwrap_err().to_string();
    assert!(err.contains("dqn.safetensors"), "{err}");
    train(a.as_mut(), &mut env, 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ppo_drives_pendulum_with_a_gaussian_policy() {
    let mut env = Pendulum::v1();
    let mut a = build("ppo", "[agent]\nn_steps = 200\nbatch_size = 50\n", &env);
    let rets = train(a.as_mut(), &mut env, 3);
    assert!(rets.iter().all(|r| r.is_finite() && *r < 0.0));
    let s = run_episode(
        &mut env,
        a.as_mut(),
        Some(2),
        false,
        1_000,
        |_, _| {},
        |v| {
            let u = v.action.as_continuous().unwrap()[0];
            assert!((-2.0..=2.0).contains(&u));
        },
    )
    .unwrap();
    assert_eq!(s.length, 200);
}
