//! [`SapientinoConfig`]: everything that defines a Sapientino environment, as the runner's
//! TOML `[environment]` section holds it, and the report's five tasks.

use super::map::{MapError, SapientinoMap};
use serde::{Deserialize, Serialize};

/// Which command set the robot obeys (gym-sapientino's three).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CommandSet {
    /// Grid moves: 0 left, 1 up, 2 right, 3 down, 4 beep, 5 no-op.
    Grid,
    /// Differential grid moves: 0 turn left 90°, 1 forward, 2 turn right 90°, 3 backward,
    /// 4 beep, 5 no-op.
    Differential,
    /// The continuous unicycle: 0 turn left, 1 accelerate, 2 turn right, 3 decelerate,
    /// 4 beep, 5 no-op; every action then moves the robot with its speed.
    #[default]
    Continuous,
}

/// A Sapientino environment's settings. The defaults are the report's project settings
/// (continuous commands, start in cell (0, 0) facing up, speed in [0, 0.4], all environment
/// rewards 0, the three-colour map); [`SapientinoConfig::gym_sapientino`] gives
/// gym-sapientino's own defaults.
///
/// In TOML (every key optional):
/// ```
/// # use navrl_env::sapientino::{SapientinoConfig, CommandSet};
/// let cfg: SapientinoConfig = toml::from_str(r#"
///     map = "report-map1"
///     commands = "grid"
///     reward_per_step = -0.01
/// "#).unwrap();
/// assert_eq!(cfg.commands, CommandSet::Grid);
/// assert_eq!(cfg.max_velocity, 0.4);
/// assert!(toml::from_str::<SapientinoConfig>("mapp = \"x\"").is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SapientinoConfig {
    /// The map: a built-in name (`report-map1` … `report-map4`, `gym-sapientino-default`,
    /// `gym-sapientino-map1`) or a path to a map file. Default `"report-map3"`.
    pub map: String,
    /// The command set. Default `"continuous"`.
    pub commands: CommandSet,
    /// Start column (cell index, 0 = left). Default 0.
    pub start_x: usize,
    /// Start row (cell index, 0 = top). Default 0.
    pub start_y: usize,
    /// Start heading in degrees, counter-clockwise from +x as drawn (90 = up, toward −y).
    /// Must be a multiple of 90 for the differential command set. Default 90.
    pub start_heading: f64,
    /// Start speed (continuous only), within [min_velocity, max_velocity]. Default 0.
    pub start_velocity: f64,
    /// Heading change per turn action, in degrees (continuous only). Default 10.
    pub angular_speed: f64,
    /// Speed change per accelerate/decelerate action, in cells per step (continuous only).
    /// Default 0.2.
    pub acceleration: f64,
    /// Highest speed, in cells per step (continuous only). Default 0.4.
    pub max_velocity: f64,
    /// Lowest speed (negative drives backward), in cells per step (continuous only).
    /// Default 0.
    pub min_velocity: f64,
    /// Reward added at every step. Default 0.
    pub reward_per_step: f64,
    /// Reward when a move would leave the grid or enter a wall (the robot stops). Default 0.
    pub reward_outside_grid: f64,
    /// Reward for beeping a cell that was already beeped in this episode. Default 0.
    pub reward_duplicate_beep: f64,
}

impl Default for SapientinoConfig {
    fn default() -> Self {
        Self {
            map: "report-map3".into(),
            commands: CommandSet::Continuous,
            start_x: 0,
            start_y: 0,
            start_heading: 90.0,
            start_velocity: 0.0,
            angular_speed: 10.0,
            acceleration: 0.2,
            max_velocity: 0.4,
            min_velocity: 0.0,
            reward_per_step: 0.0,
            reward_outside_grid: 0.0,
            reward_duplicate_beep: 0.0,
        }
    }
}

impl SapientinoConfig {
    /// gym-sapientino's defaults (angular speed 20°, acceleration 0.02, speed in
    /// [−0.1, 0.2], rewards −0.01 per step, −1 outside the grid, −1 per duplicate beep) on
    /// its default map, starting in cell (0, 0) facing up.
    pub fn gym_sapientino() -> Self {
        Self {
            map: "gym-sapientino-default".into(),
            angular_speed: 20.0,
            acceleration: 0.02,
            max_velocity: 0.2,
            min_velocity: -0.1,
            reward_per_step: -0.01,
            reward_outside_grid: -1.0,
            reward_duplicate_beep: -1.0,
            ..Self::default()
        }
    }

    /// This config with another map.
    pub fn with_map(mut self, map: &str) -> Self {
        self.map = map.into();
        self
    }

    /// This config with another command set.
    pub fn with_commands(mut self, commands: CommandSet) -> Self {
        self.commands = commands;
        self
    }

    /// Checks every field against `map` (the map the config names, already loaded).
    pub fn validate(&self, map: &SapientinoMap) -> Result<(), ConfigError> {
        let bad = |field: &'static str, message: String| ConfigError::Invalid { field, message };
        for (field, v) in [
            ("start_heading", self.start_heading),
            ("start_velocity", self.start_velocity),
            ("angular_speed", self.angular_speed),
            ("acceleration", self.acceleration),
            ("max_velocity", self.max_velocity),
            ("min_velocity", self.min_velocity),
            ("reward_per_step", self.reward_per_step),
            ("reward_outside_grid", self.reward_outside_grid),
            ("reward_duplicate_beep", self.reward_duplicate_beep),
        ] {
            if !v.is_finite() {
                return Err(bad(field, format!("{v} is not a finite number")));
            }
        }
        if self.start_x >= map.cols() || self.start_y >= map.rows() {
            return Err(bad(
                "start_x",
                format!(
                    "start cell ({}, {}) is outside map {} ({} columns × {} rows)",
                    self.start_x,
                    self.start_y,
                    map.name(),
                    map.cols(),
                    map.rows()
                ),
            ));
        }
        if !map.cell(self.start_x, self.start_y).is_free() {
            return Err(bad(
                "start_x",
                format!(
                    "start cell ({}, {}) is a wall in map {}",
                    self.start_x,
                    self.start_y,
                    map.name()
                ),
            ));
        }
        if self.commands == CommandSet::Differential && self.start_heading.rem_euclid(90.0) != 0.0 {
            return Err(bad(
                "start_heading",
                format!(
                    "{} is not a multiple of 90 (required by the differential command set)",
                    self.start_heading
                ),
            ));
        }
        if self.commands == CommandSet::Continuous {
            if self.min_velocity > self.max_velocity {
                return Err(bad(
                    "min_velocity",
                    format!(
                        "{} is above max_velocity {}",
                        self.min_velocity, self.max_velocity
                    ),
                ));
            }
            if self.max_velocity.abs().max(self.min_velocity.abs()) >= 1.0 {
                return Err(bad(
                    "max_velocity",
                    "speeds must stay below 1 cell per step (the robot could jump over walls)"
                        .into(),
                ));
            }
            if self.acceleration < 0.0 {
                return Err(bad("acceleration", "must not be negative".into()));
            }
            if !(self.min_velocity..=self.max_velocity).contains(&self.start_velocity) {
                return Err(bad(
                    "start_velocity",
                    format!(
                        "{} is outside [min_velocity, max_velocity] = [{}, {}]",
                        self.start_velocity, self.min_velocity, self.max_velocity
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Why a Sapientino environment could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The map could not be loaded.
    #[error(transparent)]
    Map(#[from] MapError),
    /// A field has a value the environment cannot use.
    #[error("environment field `{field}`: {message}")]
    Invalid {
        /// The config field.
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
}

/// One of the report's tasks: a map and a goal formula (LDLf).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Task {
    /// A short name, e.g. `"three-colours"`.
    pub name: &'static str,
    /// What it asks, in words.
    pub description: &'static str,
    /// The built-in map it runs on.
    pub map: &'static str,
    /// The LDLf formula over the map's colours.
    pub formula: &'static str,
}

/// The report's five tasks, in order of difficulty.
pub const TASKS: &[Task] = &[
    Task {
        name: "one-colour",
        description: "beep red (a Markovian warm-up)",
        map: "report-map1",
        formula: "<!red*; red>end",
    },
    Task {
        name: "two-colours",
        description: "beep red, then yellow",
        map: "report-map1",
        formula: "<!red*; red; !yellow*; yellow>end",
    },
    Task {
        name: "two-colours-wall",
        description: "beep red, then blue behind a wall",
        map: "report-map2",
        formula: "<!red*; red; !blue*; blue>end",
    },
    Task {
        name: "three-colours",
        description: "beep red, yellow, then blue",
        map: "report-map3",
        formula: "<!red*; red; !yellow*; yellow; !blue*; blue>end",
    },
    Task {
        name: "three-colours-obstacles",
        description: "beep red, yellow, then blue, around obstacles",
        map: "report-map4",
        formula: "<!red*; red; !yellow*; yellow; !blue*; blue>end",
    },
];

/// The report's task named `name`.
pub fn task(name: &str) -> Option<&'static Task> {
    TASKS.iter().find(|t| t.name == name)
}
