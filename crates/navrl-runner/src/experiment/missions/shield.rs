//! A safety shield for planner + learned control: the controller's wheel command is checked
//! against the mission's forbidden places before it is applied, and replaced when it would
//! carry the robot's centre into one.
//!
//! The learned point-to-point controller sees the laser and its waypoint, not the places: a
//! forbidden zone (`G !hazard`) is invisible to it. The task planner routes around such zones
//! with a berth, but a controller that swings wide at a corner, or a start beside the zone,
//! can still cross its rim. The shield (after Alshiekh et al., "Safe reinforcement learning
//! via shielding", AAAI 2018) predicts the robot's arc under a command for `horizon` control
//! periods with the robot's own kinematics and, when the arc comes within `margin` of a point
//! whose labels would kill the automaton, tries in order: a plain steer toward the waypoint,
//! turning in place toward it, and stopping. A diff-drive robot turning in place keeps its
//! centre where it is, so from a safe pose a safe command always exists (with instantaneous
//! wheels, `max_wheel_accel = 0`; with an acceleration limit the wheels' ramp is predicted too).

use navrl_env::Pose;
use navrl_env::diffdrive::RobotConfig;
use navrl_env::diffdrive::robot::integrate;
use serde::{Deserialize, Serialize};

/// The experiment's `[shield]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShieldConfig {
    /// Whether planner + learned control runs shielded. Default true.
    pub enabled: bool,
    /// Control periods a command is predicted for. Default 3.
    pub horizon: usize,
    /// The berth, metres, kept from a forbidden place. Default 0.05.
    pub margin: f64,
}

impl Default for ShieldConfig {
    fn default() -> Self {
        let s = Shield::default();
        Self {
            enabled: true,
            horizon: s.horizon,
            margin: s.margin,
        }
    }
}

impl ShieldConfig {
    /// The shield, when enabled.
    pub fn shield(&self) -> Option<Shield> {
        self.enabled.then_some(Shield {
            horizon: self.horizon,
            margin: self.margin,
        })
    }

    /// Checks the ranges; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.horizon == 0 || self.horizon > 100 {
            return Err(format!(
                "shield.horizon must be 1-100, got {}",
                self.horizon
            ));
        }
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return Err(format!("shield.margin must be >= 0, got {}", self.margin));
        }
        Ok(())
    }
}

/// Shield settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shield {
    /// Control periods the command is predicted for.
    pub horizon: usize,
    /// The berth, metres, kept between the predicted centre and a forbidden point.
    pub margin: f64,
}

impl Default for Shield {
    fn default() -> Self {
        Self {
            horizon: 3,
            margin: 0.05,
        }
    }
}

/// The robot's state the prediction starts from.
#[derive(Debug, Clone, Copy)]
pub struct Motion<'a> {
    /// The robot's constants.
    pub robot: &'a RobotConfig,
    /// Its pose now.
    pub pose: Pose,
    /// Its wheel speeds now, rad/s.
    pub wheels: [f64; 2],
}

impl Motion<'_> {
    /// Whether every predicted centre under `cmd` for `horizon` periods keeps clear of
    /// `forbidden` (a point within the margin of a forbidden place).
    fn safe(&self, cmd: [f64; 2], horizon: usize, forbidden: &dyn Fn([f64; 2]) -> bool) -> bool {
        let rc = self.robot;
        let max = rc.max_wheel_speed;
        let cmd = cmd.map(|c| {
            if c.is_finite() {
                c.clamp(-max, max)
            } else {
                0.0
            }
        });
        // Five substeps per control period (4 mm each at the Burger's top speed).
        let (mut pose, mut wheels) = (self.pose, self.wheels);
        let sub = 5;
        let h = rc.control_period / sub as f64;
        for _ in 0..horizon * sub {
            if rc.max_wheel_accel > 0.0 {
                let dw = rc.max_wheel_accel * h;
                for (w, c) in wheels.iter_mut().zip(cmd) {
                    *w += (c - *w).clamp(-dw, dw);
                }
            } else {
                wheels = cmd;
            }
            let (v, om) = rc.twist(wheels[0], wheels[1]);
            pose = integrate(pose, v, om, h);
            if forbidden([pose.x, pose.y]) {
                return false;
            }
        }
        true
    }
}

/// What the shield decided for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The command to apply.
    pub command: [f64; 2],
    /// Whether it replaced the controller's.
    pub replaced: bool,
}

impl Shield {
    /// The command to apply instead of `cmd` (the controller's, rad/s) for a robot in
    /// `motion` heading for `waypoint`; `forbidden(p)` says whether point `p` is within the
    /// margin of a place the mission forbids now.
    pub fn filter(
        &self,
        motion: &Motion<'_>,
        cmd: [f64; 2],
        waypoint: [f64; 2],
        forbidden: impl Fn([f64; 2]) -> bool,
    ) -> Decision {
        let f = &forbidden;
        if motion.safe(cmd, self.horizon, f) {
            return Decision {
                command: cmd,
                replaced: false,
            };
        }
        let max = motion.robot.max_wheel_speed;
        let p = motion.pose;
        let bearing = navrl_env::diffdrive::geometry::wrap_angle(
            (waypoint[1] - p.y).atan2(waypoint[0] - p.x) - p.theta,
        );
        // A plain steer: forward when the waypoint is ahead, turning toward it.
        let base = 0.5 * max * bearing.cos().max(0.0).powi(4);
        let turn = (2.0 * bearing).clamp(-0.5 * max, 0.5 * max);
        let spin = if bearing >= 0.0 {
            0.5 * max
        } else {
            -0.5 * max
        };
        let candidates = [[base - turn, base + turn], [-spin, spin], [0.0, 0.0]];
        let command = candidates
            .into_iter()
            .find(|c| motion.safe(*c, self.horizon, f))
            // Nothing predicted safe (only with slow wheels already heading in): stop.
            .unwrap_or([0.0, 0.0]);
        Decision {
            command,
            replaced: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot() -> RobotConfig {
        RobotConfig::default()
    }

    #[test]
    fn a_safe_command_passes_and_one_into_a_zone_is_replaced_by_a_safe_one() {
        let rc = robot();
        let max = rc.max_wheel_speed;
        // A zone: the half plane x > 1.0; the robot at x = 0.97 facing it.
        let forbidden = |p: [f64; 2]| p[0] > 1.0 - 0.05;
        let motion = Motion {
            robot: &rc,
            pose: Pose {
                x: 0.9,
                y: 0.0,
                theta: 0.0,
            },
            wheels: [0.0, 0.0],
        };
        let s = Shield::default();
        // Backing away is left alone.
        let back = s.filter(&motion, [-max, -max], [0.0, 0.0], forbidden);
        assert_eq!(back.command, [-max, -max]);
        assert!(!back.replaced);
        // Full speed ahead (0.21 m/s for 0.3 s crosses 0.95) is replaced.
        let ahead = s.filter(&motion, [max, max], [2.0, 0.0], forbidden);
        assert!(ahead.replaced);
        assert!(motion.safe(ahead.command, s.horizon, &forbidden));
        // The waypoint behind the zone's rim: the shield turns or stops, never advances in x.
        let (v, _) = rc.twist(ahead.command[0], ahead.command[1]);
        assert!(v * s.horizon as f64 * rc.control_period < 0.05 + 1e-9);
    }

    #[test]
    fn from_any_safe_pose_the_shielded_robot_never_enters_the_zone() {
        // A disc zone of radius 0.5 at the origin; robots start around it facing it and are
        // driven straight at it by a "controller" that ignores it.
        let rc = robot();
        let max = rc.max_wheel_speed;
        let s = Shield::default();
        let inside = |p: [f64; 2]| p[0].hypot(p[1]) < 0.5;
        let forbidden = |p: [f64; 2]| p[0].hypot(p[1]) < 0.5 + s.margin;
        for k in 0..16 {
            let a = k as f64 * std::f64::consts::TAU / 16.0;
            let mut pose = Pose {
                x: 0.6 * a.cos(),
                y: 0.6 * a.sin(),
                theta: a + std::f64::consts::PI + 0.3,
            };
            let mut wheels = [0.0, 0.0];
            for _ in 0..200 {
                let motion = Motion {
                    robot: &rc,
                    pose,
                    wheels,
                };
                // The waypoint is across the zone.
                let wp = [-2.0 * a.cos(), -2.0 * a.sin()];
                let d = s.filter(&motion, [max, 0.8 * max], wp, forbidden);
                wheels = d.command.map(|c| c.clamp(-max, max));
                let (v, om) = rc.twist(wheels[0], wheels[1]);
                pose = integrate(pose, v, om, rc.control_period);
                assert!(!inside([pose.x, pose.y]), "start {k}: entered at {pose:?}");
            }
        }
    }
}
