//! Differential-drive mapless navigation: a TurtleBot3 Burger with a laser rangefinder on
//! 2D maps, driving to a target it knows only by distance and bearing (the setting of de
//! Villiers & Brink, "Learning fine-grained control for mapless navigation").
//!
//! | module | what it builds |
//! |---|---|
//! | [`commands`] | discrete wheel commands (`Discrete(5)`) for DQN |
//! | [`geometry`] | points, segments, discs, boxes; exact ray and distance tests |
//! | [`world`] | the static world, its uniform-grid acceleration structure, ray casting, collision, clearance and free-space queries, occupancy grids for planners |
//! | [`map`] | ROS `map_server` maps (YAML + PGM/PNG), the TOML vector format, the built-in maps |
//! | [`geodesic`] | shortest-drive distance fields to regions on an occupancy grid |
//! | [`generate`] | seeded generated worlds (rooms, corridors, clutter, halls) with reachable stored pairs |
//! | [`robot`] | Burger kinematics, integrated exactly on arcs |
//! | [`laser`] | the LDS-01-like laser |
//! | [`mission`] | temporal missions: region features, progress shaping toward the next region |
//! | [`movers`] | optional moving obstacles that bounce |
//! | [`regions`] | named places (circles, polygons) for temporal missions |
//! | [`task`] | seeded start/target sampling and the stored evaluation pairs |
//! | [`reward`] | the DB and DB-V rewards |
//! | [`render`] | PNG/SVG pictures: map, robot, beams, target, trajectories |
//!
//! [`DiffDrive`] puts them together as an [`Env`](crate::Env): a step holds the wheel speeds
//! for one control period (0.1 s), cut into sub-steps of at most 2 cm of travel; after each
//! sub-step the footprint is tested against the world and the movers, and on contact the
//! robot stops at the last free pose and the episode terminates. Then the laser scans.
//!
//! ```
//! use navrl_env::diffdrive::{DiffDrive, DiffDriveConfig};
//! use navrl_env::{Action, Env};
//! let mut env = DiffDrive::new(DiffDriveConfig { map: "utraps".into(), ..Default::default() })
//!     .unwrap()
//!     .with_time_limit();
//! let (_obs, info) = env.reset(Some(3));
//! let mut step = env.step(&Action::Continuous(vec![3.0, 3.5]));
//! while !step.done() {
//!     step = env.step(&Action::Continuous(vec![3.0, 3.5]));
//! }
//! assert!(info.pose.is_some());
//! ```
//!
//! ## Speed
//! On one unshared core: roughly 250–450 thousand steps per second with 24 beams and
//! 90–180 thousand with 360 (see `bench-notes/diffdrive.md`;
//! `cargo bench -p navrl-env --bench diffdrive`). Gazebo trains at about 5 steps per second.
//! Scans of up to 47 beams walk the grid once per beam; denser full-circle scans use one
//! angular sweep over the primitives in range ([`world::World::cast_circle_fan`]).
//!
//! ## Limits
//! - The world is 2D and the floor flat; wheels do not slip (add `robot.actuation_noise`).
//! - Collision is checked at sub-step ends, not swept continuously: with the default 2 cm
//!   sub-step a disc footprint of radius 0.105 m cannot pass any wall (the path's covered
//!   band is at least 0.104 m wide on each side), but a 1 mm sliver at a corner may be
//!   grazed without contact being reported.
//! - Movers ignore each other and only bounce off static obstacles.
//! - Unknown cells of a ROS map count as obstacles.

pub mod commands;
pub mod env;
pub mod generate;
pub mod geodesic;
pub mod geometry;
pub mod laser;
pub mod map;
pub mod mission;
pub mod movers;
pub mod regions;
pub mod render;
pub mod reward;
pub mod robot;
pub mod task;
pub mod world;

pub use env::{
    AT_TARGET, COLLISION, DiffDrive, DiffDriveConfig, DiffDriveError, FIRST_REGION, MAX_TRAIL,
    MAX_TRAIL_LAG, MoversConfig, UNSAFE, VALUE_NAMES,
};
pub use geometry::Vec2;

/// A config constant out of range: the dotted field (`"reward.beta1"`, `"max_steps"`, relative
/// to [`DiffDriveConfig`]) and what is wrong with it. Displays as `"{field} {message}"`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InvalidField {
    /// The field's dotted path inside [`DiffDriveConfig`].
    pub field: String,
    /// What is wrong, e.g. `"must be zero or positive, got -1"`.
    pub message: String,
}

impl InvalidField {
    /// An error for `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for InvalidField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}", self.field, self.message)
    }
}

impl std::error::Error for InvalidField {}
pub use laser::LaserConfig;
pub use map::{BUILTIN_MAPS, Map, MapError};
pub use regions::{Region, RegionShape};
pub use reward::{Progress, RewardConfig, RewardKind};
pub use robot::{Footprint, RobotConfig};
pub use task::{EpisodeMode, EpisodeSpec, TaskConfig};
pub use world::{OccupancyGrid, World};
