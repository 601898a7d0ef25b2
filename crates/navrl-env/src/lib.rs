//! # navrl-env: environments and wrappers
//!
//! A small, stable environment API shaped like [Gymnasium]'s, and the environments navrl
//! trains on.
//!
//! | module | what it holds |
//! |---|---|
//! | [`space`] | [`Space`] (discrete or box) and [`ObsSpace`] (features plus automaton states) |
//! | [`env`] | the [`Env`] trait, [`Obs`], [`Action`], [`Step`], [`Info`], [`Labels`] |
//! | [`wrappers`] | [`wrappers::TimeLimit`] and the other composable wrappers |
//! | [`sapientino`] | the Sapientino grid of coloured cells, three command sets |
//! | [`classic`] | CartPole and Pendulum with Gymnasium's exact dynamics, to validate learners |
//! | [`diffdrive`] | a TurtleBot3 Burger with a laser rangefinder on 2D maps |
//! | [`render`] | shared drawing helpers: the bundled font, atomic image files |
//! | [`replay`] | recorded episodes ([`replay::EpisodeReplay`]) and the scenes they happen in |
//! | [`check`] | an environment checker, like Gymnasium's `check_env` |
//! | [`testing`] | tiny environments with known answers, for tests |
//! | [`vector`] | a batch of environments stepped together (Gymnasium 1.x autoreset, worker threads) |
//!
//! ## Conventions (the same as Gymnasium's)
//! - `reset(Some(seed))` seeds the environment's generator; `reset(None)` keeps it going.
//! - `terminated` means the MDP ended (goal reached, crash); `truncated` means the episode was
//!   stopped from outside (a time limit). Only [`wrappers::TimeLimit`] truncates. Learners
//!   bootstrap through truncation and never through termination.
//! - After each step an environment reports its **labels**: the atomic propositions true now
//!   (for example the colour just beeped). The temporal-goal wrapper feeds them to a DFA;
//!   nothing else needs to know how they were computed.
//! - The **automaton state** of every temporal goal travels beside the feature vector in
//!   [`Obs::automata`], so a network may use it as a one-hot input, a mask, or a head selector.
//!
//! ```
//! use navrl_env::{Action, Env, wrappers::TimeLimit};
//! # use navrl_env::testing::Corridor;
//! let mut env = TimeLimit::new(Corridor::new(5), 3);
//! let (obs, _info) = env.reset(Some(7));
//! assert_eq!(obs.features, vec![0.0]);
//! let mut step = env.step(&Action::Discrete(0));
//! while !step.done() {
//!     step = env.step(&Action::Discrete(0));
//! }
//! assert!(step.truncated && !step.terminated);
//! ```
//!
//! [Gymnasium]: https://gymnasium.farama.org/
#![deny(missing_docs)]

pub mod check;
pub mod classic;
pub mod diffdrive;
pub mod env;
pub mod render;
pub mod replay;
pub mod sapientino;
pub mod space;
pub mod testing;
pub mod vector;
pub mod wrappers;

pub use env::{Action, Env, Info, LabelAlphabet, Labels, Obs, Pose, Step};
pub use space::{BoxSpace, ObsSpace, Space};
