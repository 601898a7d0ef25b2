//! Tests of the classic environments: Gymnasium's own trajectories, the checker, limits.

use super::{CartPole, Pendulum};
use crate::check::check_env;
use crate::{Action, Env};
use serde::Deserialize;

#[derive(Deserialize)]
struct Episode<A> {
    init: Vec<f64>,
    actions: Vec<A>,
    obs: Vec<Vec<f32>>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
}

#[derive(Deserialize)]
struct Fixture {
    cartpole: Vec<Episode<usize>>,
    pendulum: Vec<Episode<f32>>,
}

fn fixture() -> Fixture {
    serde_json::from_str(include_str!("fixtures/gymnasium.json")).unwrap()
}

fn close(a: &[f32], b: &[f32]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= 1e-6 * (1.0 + y.abs()))
}

#[test]
fn matches_gymnasium_cartpole() {
    for (e, ep) in fixture().cartpole.iter().enumerate() {
        let mut env = CartPole::new();
        env.set_state(ep.init.clone().try_into().unwrap());
        for (t, a) in ep.actions.iter().enumerate() {
            let s = env.step(&Action::Discrete(*a));
            assert!(
                close(&s.obs.features, &ep.obs[t]),
                "episode {e} step {t}: {:?} vs {:?}",
                s.obs.features,
                ep.obs[t]
            );
            assert_eq!(s.reward, ep.rewards[t]);
            assert_eq!(s.terminated, ep.terminated[t], "episode {e} step {t}");
        }
        assert!(ep.terminated.last().copied().unwrap_or(false));
    }
}

#[test]
fn matches_gymnasium_pendulum() {
    for (e, ep) in fixture().pendulum.iter().enumerate() {
        let mut env = Pendulum::default();
        env.set_state(ep.init.clone().try_into().unwrap());
        for (t, a) in ep.actions.iter().enumerate() {
            let s = env.step(&Action::Continuous(vec![*a]));
            assert!(
                close(&s.obs.features, &ep.obs[t]),
                "episode {e} step {t}: {:?} vs {:?}",
                s.obs.features,
                ep.obs[t]
            );
            assert!(
                (s.reward - ep.rewards[t]).abs() < 1e-9,
                "episode {e} step {t}"
            );
            assert!(!s.terminated);
        }
    }
}

#[test]
fn checker_passes() {
    check_env(&mut CartPole::v1(), 3, 5, 600).unwrap();
    check_env(&mut Pendulum::v1(), 3, 3, 250).unwrap();
}

#[test]
fn time_limits_are_gymnasiums() {
    let mut env = Pendulum::v1();
    env.reset(Some(1));
    let mut n = 1;
    while !env.step(&Action::Continuous(vec![0.0])).done() {
        n += 1;
    }
    assert_eq!(n, 200);
    assert_eq!(CartPole::v1().max_steps(), 500);
}

#[test]
fn resets_follow_the_documented_distributions() {
    let mut cp = CartPole::new();
    let mut pd = Pendulum::default();
    cp.reset(Some(9));
    pd.reset(Some(9));
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for _ in 0..500 {
        cp.reset(None);
        for v in cp.state() {
            assert!(v.abs() < 0.05);
            lo = lo.min(v);
            hi = hi.max(v);
        }
        pd.reset(None);
        let [th, thdot] = pd.state();
        assert!(th.abs() <= std::f64::consts::PI && thdot.abs() <= 1.0);
    }
    assert!(lo < -0.045 && hi > 0.045, "spread {lo}..{hi}");
    let (a, _) = cp.reset(Some(4));
    let (b, _) = cp.reset(Some(4));
    assert_eq!(a, b);
}
