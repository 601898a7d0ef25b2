//! The 3 m room of the seeded mission learning test (`tests/ddpg_mission.rs`) and of the
//! `crm_probe` example: walls all round, place `a` near one corner and `b` near the opposite
//! one, the mission "`a`, then `b`" (LTLf `F (a & F b)`), with the stack a run uses:
//! `TimeLimit(MissionShaping(TemporalGoal(DiffDrive in mission mode)))`.

use navrl_env::diffdrive::mission::MissionShaping;
use navrl_env::diffdrive::{DiffDrive, DiffDriveConfig, Map, RewardKind};
use navrl_env::wrappers::temporal_goal::{GoalLogic, ShapingKind};
use navrl_env::wrappers::{TemporalGoal, TemporalGoalConfig, TimeLimit};
use std::sync::Arc;

/// The room: discs of 0.35 m radius at (0.8, 0.8) and (2.2, 2.2) (polygons label the same
/// way, see navrl-env's region tests).
const ROOM: &str = "name = \"two-places\"\nbounds = [[0.0, 0.0], [3.0, 3.0]]\nwalls = true\n\
    [[regions]]\nname = \"a\"\ncenter = [0.8, 0.8]\nradius = 0.35\n\
    [[regions]]\nname = \"b\"\ncenter = [2.2, 2.2]\nradius = 0.35\n";

/// The episodes' step limit (40 s at 10 Hz).
pub const MAX_STEPS: usize = 400;

/// The mission's rewards beside the goal's 10 on acceptance, DB-V's speed term (`beta2`
/// 0.3) and the crash's −10.
#[derive(Clone, Copy, Debug)]
pub struct Shaping {
    /// DB's progress toward the route through the places still needed, per metre
    /// ([`MissionShaping`]'s k; 0: none).
    pub progress: f64,
    /// The DFA-distance potential per automaton step (`None`: no automaton shaping).
    pub automaton: Option<f64>,
}

/// The learning test's shaping: progress 10 per metre, 5 per automaton step.
pub const DENSE: Shaping = Shaping {
    progress: 10.0,
    automaton: Some(5.0),
};

/// The mission stack with `shaping` (both shaping terms undiscounted); with
/// `counterfactuals`, every step's info reports the counterfactual experience CRM learns from.
pub fn mission_env(shaping: Shaping, counterfactuals: bool) -> TimeLimit<MissionShaping> {
    let map = Arc::new(Map::from_vector_str(ROOM, "two-places.toml").expect("the room parses"));
    let mut cfg = DiffDriveConfig {
        max_steps: MAX_STEPS,
        ..DiffDriveConfig::default()
    };
    cfg.task.min_distance = 0.5;
    cfg.reward.kind = RewardKind::DbV;
    cfg.reward.r_crash = -10.0;
    cfg.reward.beta2 = 0.3;
    let dd = DiffDrive::from_map(map, cfg)
        .expect("the room is a valid world")
        .with_mission()
        .expect("the room has places");
    let mut goals = TemporalGoalConfig::single("F (a & F b)");
    let g = &mut goals.goals[0];
    g.logic = GoalLogic::Ltlf;
    g.reward = 10.0;
    match shaping.automaton {
        Some(scale) => {
            g.shaping = ShapingKind::Potential;
            g.discount = 1.0;
            g.potential_scale = Some(scale);
        }
        None => g.shaping = ShapingKind::None,
    }
    goals.counterfactuals = counterfactuals;
    let tg = TemporalGoal::from_config(dd, &goals, "the two-places room").expect("the goal");
    TimeLimit::new(MissionShaping::new(tg, shaping.progress, 1.0), MAX_STEPS)
}
