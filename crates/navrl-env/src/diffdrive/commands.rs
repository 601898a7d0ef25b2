//! Discrete wheel commands, for value-based learners (DQN) on the TurtleBot3: a wrapper that
//! turns `Discrete(5)` actions into wheel speeds.
//!
//! | action | command | left, right (× `max_wheel_speed`) |
//! |---:|---|---|
//! | 0 | forward | 1, 1 |
//! | 1 | forward, bearing left | 0.5, 1 |
//! | 2 | forward, bearing right | 1, 0.5 |
//! | 3 | turn left in place | −0.5, 0.5 |
//! | 4 | turn right in place | 0.5, −0.5 |
//!
//! The set follows the discrete TurtleBot3 DQN examples (ROBOTIS' `turtlebot3_machine_learning`
//! uses five angular speeds at a fixed forward speed); in-place turns are kept so that a
//! robot facing a wall can get out. Everything but the action space passes through.

use crate::replay::{Scene, Snapshot};
use crate::{Action, Env, Info, LabelAlphabet, Obs, ObsSpace, Space, Step};
use serde::{Deserialize, Serialize};

/// How a diffdrive run is commanded (`[environment] commands`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Commands {
    /// `Box(2)`: the wheel speeds themselves (the default).
    #[default]
    Continuous,
    /// `Discrete(5)`: the commands of [`COMMANDS`].
    Discrete,
}

/// The discrete commands: `(left, right)` as fractions of the top wheel speed.
pub const COMMANDS: [(f32, f32); 5] =
    [(1.0, 1.0), (0.5, 1.0), (1.0, 0.5), (-0.5, 0.5), (0.5, -0.5)];

/// A diffdrive stack commanded by [`COMMANDS`] (see the [module docs](self)).
#[derive(Clone, Debug)]
pub struct DiscreteCommands<E> {
    inner: E,
    max_wheel_speed: f32,
}

impl<E: Env> DiscreteCommands<E> {
    /// Wraps `inner`, whose action space is the two wheel speeds up to `max_wheel_speed`.
    pub fn new(inner: E, max_wheel_speed: f64) -> Self {
        Self {
            inner,
            max_wheel_speed: max_wheel_speed as f32,
        }
    }

    /// The wrapped environment.
    pub fn inner(&self) -> &E {
        &self.inner
    }

    /// The wheel speeds of discrete action `a` (an out-of-range index stops the robot).
    pub fn wheels(&self, a: usize) -> [f32; 2] {
        COMMANDS.get(a).map_or([0.0, 0.0], |(l, r)| {
            [l * self.max_wheel_speed, r * self.max_wheel_speed]
        })
    }
}

impl<E: Env> Env for DiscreteCommands<E> {
    fn observation_space(&self) -> ObsSpace {
        self.inner.observation_space()
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: COMMANDS.len() }
    }

    fn propositions(&self) -> Vec<String> {
        self.inner.propositions()
    }

    fn label_alphabet(&self) -> LabelAlphabet {
        self.inner.label_alphabet()
    }

    fn scene(&self) -> Option<Scene> {
        self.inner.scene()
    }

    fn snapshot(&self) -> Option<Snapshot> {
        self.inner.snapshot()
    }

    fn reset(&mut self, seed: Option<u64>) -> (Obs, Info) {
        self.inner.reset(seed)
    }

    fn stored_episodes(&self) -> usize {
        self.inner.stored_episodes()
    }

    fn reset_episode(&mut self, index: usize, seed: u64) -> (Obs, Info) {
        self.inner.reset_episode(index, seed)
    }

    fn step(&mut self, action: &Action) -> Step {
        let w = match action {
            Action::Discrete(a) => self.wheels(*a),
            // A continuous action passes through (callers that drive the wheels directly).
            Action::Continuous(v) => return self.inner.step(&Action::Continuous(v.clone())),
        };
        self.inner.step(&Action::Continuous(w.to_vec()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffdrive::{DiffDrive, DiffDriveConfig};

    #[test]
    fn discrete_commands_drive_the_wheels() {
        let dd = DiffDrive::new(DiffDriveConfig::default()).unwrap();
        let max = dd.config().robot.max_wheel_speed;
        let mut env = DiscreteCommands::new(dd, max);
        assert_eq!(env.action_space(), Space::Discrete { n: 5 });
        env.reset(Some(3));
        let before = env.inner().pose();
        let s = env.step(&Action::Discrete(3));
        let after = env.inner().pose();
        // Turning left in place: left wheel back, right wheel forward, the position stays.
        let [l, r] = env.inner().wheel_speeds();
        assert!(l < 0.0 && r > 0.0 && (l + r).abs() < 1e-9, "{l} {r}");
        assert!((after.x - before.x).hypot(after.y - before.y) < 1e-9);
        assert!(after.theta != before.theta);
        assert!(!s.terminated);
        assert_eq!(env.wheels(0), [max as f32, max as f32]);
        assert_eq!(env.wheels(9), [0.0, 0.0]);
    }
}
