//! CartPole-v1: balance a pole on a cart (Barto, Sutton & Anderson, 1983), as in Gymnasium.

use crate::wrappers::TimeLimit;
use crate::{Action, BoxSpace, Env, Info, Obs, ObsSpace, Space, Step};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const GRAVITY: f64 = 9.8;
const MASS_CART: f64 = 1.0;
const MASS_POLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASS_POLE + MASS_CART;
/// Half the pole's length.
const LENGTH: f64 = 0.5;
const POLEMASS_LENGTH: f64 = MASS_POLE * LENGTH;
const FORCE_MAG: f64 = 10.0;
/// Seconds between state updates (explicit Euler integration).
const TAU: f64 = 0.02;
const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
const X_THRESHOLD: f64 = 2.4;

/// The cart-pole system of Gymnasium's `CartPole-v1`.
///
/// State `(x, ẋ, θ, θ̇)`; action 0 pushes the cart left and 1 right with a force of 10 N;
/// every step pays +1, including the step that ends the episode. The episode terminates
/// when |x| > 2.4 or |θ| > 12°. Initial state: each component uniform in (-0.05, 0.05).
/// Observation bounds: ±4.8, ±∞, ±24° (in radians), ±∞, as Gymnasium declares them.
#[derive(Debug, Clone)]
pub struct CartPole {
    state: [f64; 4],
    rng: ChaCha8Rng,
}

impl Default for CartPole {
    fn default() -> Self {
        Self::new()
    }
}

impl CartPole {
    /// The environment without a time limit.
    pub fn new() -> Self {
        Self {
            state: [0.0; 4],
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }

    /// `CartPole-v1`: the environment under a 500-step [`TimeLimit`].
    pub fn v1() -> TimeLimit<Self> {
        TimeLimit::new(Self::new(), 500)
    }

    /// The state `(x, ẋ, θ, θ̇)`.
    pub fn state(&self) -> [f64; 4] {
        self.state
    }

    /// Sets the state (for tests and for replaying recorded trajectories).
    pub fn set_state(&mut self, state: [f64; 4]) {
        self.state = state;
    }

    fn obs(&self) -> Obs {
        Obs::features(self.state.iter().map(|v| *v as f32).collect())
    }
}

impl Env for CartPole {
    fn observation_space(&self) -> ObsSpace {
        let high = [
            (X_THRESHOLD * 2.0) as f32,
            f32::INFINITY,
            (THETA_THRESHOLD * 2.0) as f32,
            f32::INFINITY,
        ];
        ObsSpace::features(BoxSpace::new(
            high.iter().map(|h| -h).collect(),
            high.to_vec(),
        ))
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 2 }
    }

    fn reset(&mut self, seed: Option<u64>) -> (Obs, Info) {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        for v in &mut self.state {
            *v = self.rng.random_range(-0.05..0.05);
        }
        (self.obs(), Info::default())
    }

    /// Steps the system. An action other than `Discrete(0)` or `Discrete(1)` is a logic error
    /// (the runner checks actions against [`Env::action_space`]); it is treated as 1 with a
    /// debug assertion.
    fn step(&mut self, action: &Action) -> Step {
        debug_assert!(matches!(action, Action::Discrete(0 | 1)), "{action:?}");
        let [x, x_dot, theta, theta_dot] = self.state;
        let force = if matches!(action, Action::Discrete(0)) {
            -FORCE_MAG
        } else {
            FORCE_MAG
        };
        let (sintheta, costheta) = theta.sin_cos();
        // The equations of motion, exactly as Gymnasium writes them (Florian, 2007).
        let temp = (force + POLEMASS_LENGTH * theta_dot * theta_dot * sintheta) / TOTAL_MASS;
        let thetaacc = (GRAVITY * sintheta - costheta * temp)
            / (LENGTH * (4.0 / 3.0 - MASS_POLE * costheta * costheta / TOTAL_MASS));
        let xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS;
        self.state = [
            x + TAU * x_dot,
            x_dot + TAU * xacc,
            theta + TAU * theta_dot,
            theta_dot + TAU * thetaacc,
        ];
        let [x, _, theta, _] = self.state;
        let terminated = !(-X_THRESHOLD..=X_THRESHOLD).contains(&x)
            || !(-THETA_THRESHOLD..=THETA_THRESHOLD).contains(&theta);
        Step {
            obs: self.obs(),
            reward: 1.0,
            terminated,
            truncated: false,
            info: Info::default(),
        }
    }
}
