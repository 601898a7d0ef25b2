//! Wrappers: environments built from environments.
//!
//! Each wrapper changes one thing and forwards the rest; a wrapper that changes a space
//! reports the new space. They compose in any order that type-checks, e.g.
//! `TimeLimit::new(TemporalGoal::new(Sapientino::new(..), goals)?, 400)`.

pub mod temporal_goal;
mod time_limit;

pub use temporal_goal::{
    Goal, GoalAutomaton, GoalConfig, GoalError, Shaping, ShapingKind, TemporalGoal,
    TemporalGoalConfig,
};
pub use time_limit::TimeLimit;
