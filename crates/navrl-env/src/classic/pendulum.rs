//! Pendulum-v1: swing a pendulum up and hold it upright, as in Gymnasium.

use crate::wrappers::TimeLimit;
use crate::{Action, BoxSpace, Env, Info, Obs, ObsSpace, Space, Step};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f64 = 2.0;
const DT: f64 = 0.05;
const MASS: f64 = 1.0;
const LENGTH: f64 = 1.0;

/// The inverted pendulum of Gymnasium's `Pendulum-v1`.
///
/// State `(θ, θ̇)` with θ = 0 upright; observation `(cos θ, sin θ, θ̇)`; action a torque,
/// clipped to [-2, 2]. Reward `-(norm(θ)² + 0.1 θ̇² + 0.001 u²)` with θ normalised to
/// [-π, π); it never terminates. Initial state: θ uniform in [-π, π], θ̇ uniform in [-1, 1].
/// Gravity is 10 by default, as in Gymnasium (`g=10.0`).
#[derive(Debug, Clone)]
pub struct Pendulum {
    state: [f64; 2],
    g: f64,
    rng: ChaCha8Rng,
}

impl Default for Pendulum {
    fn default() -> Self {
        Self::new(10.0)
    }
}

/// Gymnasium's `angle_normalize`: Python's modulo (the result has the divisor's sign).
fn angle_normalize(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

impl Pendulum {
    /// The environment with gravity `g` (Gymnasium's default is 10.0), without a time limit.
    pub fn new(g: f64) -> Self {
        Self {
            state: [0.0; 2],
            g,
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }

    /// `Pendulum-v1`: gravity 10 under a 200-step [`TimeLimit`].
    pub fn v1() -> TimeLimit<Self> {
        TimeLimit::new(Self::default(), 200)
    }

    /// The state `(θ, θ̇)`.
    pub fn state(&self) -> [f64; 2] {
        self.state
    }

    /// Sets the state (for tests and for replaying recorded trajectories).
    pub fn set_state(&mut self, state: [f64; 2]) {
        self.state = state;
    }

    fn obs(&self) -> Obs {
        let [th, thdot] = self.state;
        Obs::features(vec![th.cos() as f32, th.sin() as f32, thdot as f32])
    }
}

impl Env for Pendulum {
    fn observation_space(&self) -> ObsSpace {
        let high = vec![1.0, 1.0, MAX_SPEED as f32];
        ObsSpace::features(BoxSpace::new(high.iter().map(|h| -h).collect(), high))
    }

    fn action_space(&self) -> Space {
        Space::Box(BoxSpace::uniform(1, -MAX_TORQUE as f32, MAX_TORQUE as f32))
    }

    fn reset(&mut self, seed: Option<u64>) -> (Obs, Info) {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        self.state = [
            self.rng.random_range(-PI..=PI),
            self.rng.random_range(-1.0..=1.0),
        ];
        (self.obs(), Info::default())
    }

    /// Steps the system. A discrete or empty action is a logic error (the runner checks
    /// actions against [`Env::action_space`]); it is treated as zero torque with a debug
    /// assertion. A NaN torque is also treated as zero.
    fn step(&mut self, action: &Action) -> Step {
        let raw = action.as_continuous().and_then(|a| a.first().copied());
        debug_assert!(raw.is_some(), "{action:?}");
        let raw = raw.filter(|u| !u.is_nan()).unwrap_or(0.0);
        // Gymnasium clips in float32, and NumPy keeps the terms that involve only `u` and
        // Python floats in float32 (`.001 * u**2`, `3.0 / (m * l**2) * u`); the rest is
        // float64.
        let u = raw.clamp(-MAX_TORQUE as f32, MAX_TORQUE as f32);
        let [th, thdot] = self.state;
        let u_cost = f64::from(0.001f32 * (u * u));
        let u_acc = f64::from((3.0 / (MASS * LENGTH * LENGTH)) as f32 * u);
        let costs = angle_normalize(th).powi(2) + 0.1 * thdot * thdot + u_cost;
        let g = self.g;
        let new_thdot = (thdot + (3.0 * g / (2.0 * LENGTH) * th.sin() + u_acc) * DT)
            .clamp(-MAX_SPEED, MAX_SPEED);
        let new_th = th + new_thdot * DT;
        self.state = [new_th, new_thdot];
        Step {
            obs: self.obs(),
            reward: -costs,
            terminated: false,
            truncated: false,
            info: Info::default(),
        }
    }
}
