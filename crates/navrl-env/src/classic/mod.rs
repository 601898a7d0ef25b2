//! Classic control environments with Gymnasium's exact dynamics, to validate learners against
//! published results.
//!
//! | environment | Gymnasium id | observation | action | time limit |
//! |---|---|---|---|---|
//! | [`CartPole`] | `CartPole-v1` | Box(4) | Discrete(2) | 500 ([`CartPole::v1`]) |
//! | [`Pendulum`] | `Pendulum-v1` | Box(3) | Box(1) in [-2, 2] | 200 ([`Pendulum::v1`]) |
//!
//! The dynamics, constants, termination rules, rewards and reset distributions are those of
//! Gymnasium 1.x (`gymnasium/envs/classic_control/{cartpole,pendulum}.py`); the internal
//! state is `f64` and observations are rounded to `f32`, as there. A test replays
//! trajectories recorded from Gymnasium itself (`classic/fixtures/gymnasium.json`) and
//! requires agreement to `f32` rounding. Neither environment truncates: the episode limit
//! comes from [`crate::wrappers::TimeLimit`], which [`CartPole::v1`] and [`Pendulum::v1`]
//! apply.
//!
//! Limits: the random generator is `ChaCha8Rng`, not NumPy's PCG64, so a given seed gives a
//! different (identically distributed) initial state than in Gymnasium. There is no
//! rendering.
//!
//! ```
//! use navrl_env::{Action, Env, classic::CartPole};
//! let mut env = CartPole::v1();
//! let (obs, _) = env.reset(Some(0));
//! assert!(obs.features.iter().all(|x| x.abs() <= 0.05));
//! let mut steps = 1;
//! while !env.step(&Action::Discrete(1)).done() {
//!     steps += 1;
//! }
//! assert!(steps < 20, "always pushing right drops the pole quickly");
//! ```

mod cartpole;
mod pendulum;

pub use cartpole::CartPole;
pub use pendulum::Pendulum;

#[cfg(test)]
mod tests;
