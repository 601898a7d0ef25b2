//! A safety shield for planner + learned control: the controller's wheel command is checked
//! before it is applied, and replaced when it would carry the robot's centre where it must
//! not go: into a place the mission forbids (`G !hazard`, [`Shield::filter`] with the task
//! planner's forbidden points) or against an obstacle the laser sees ([`LaserGuard`]).
//!
//! The learned point-to-point controller sees the laser and its waypoint, not the places: a
//! forbidden zone is invisible to it. The task planner routes around such zones with a berth,
//! but a controller that swings wide at a corner, or a start beside the zone, can still cross
//! its rim; and a controller that cuts the corner round a wall end it has not learnt to
//! respect crashes whatever the route. The shield (after Alshiekh et al., "Safe reinforcement
//! learning via shielding", AAAI 2018) predicts the robot's arc under a command for `horizon`
//! control periods with the robot's own kinematics and, when the arc comes within `margin` of
//! a forbidden point, tries in order: a plain steer toward the waypoint, turning in place
//! toward it, and stopping. A diff-drive robot turning in place keeps its centre where it is,
//! so from a safe pose a safe command always exists (with instantaneous wheels,
//! `max_wheel_accel = 0`; with an acceleration limit the wheels' ramp is predicted too).
//!
//! The laser guard needs no map: its obstacles are the points where the last scan's beams
//! ended, so it works on a real robot as on the simulated one. It cannot see between beams
//! (24 beams are 15 degrees apart: 8 cm at 0.3 m) nor predict moving obstacles, so it lowers
//! collisions without ruling them out.

use navrl_env::Pose;
use navrl_env::diffdrive::robot::integrate;
use navrl_env::diffdrive::{DiffDrive, RobotConfig};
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
        let bearing = bearing_to(p, waypoint);
        let spin = if bearing >= 0.0 {
            0.5 * max
        } else {
            -0.5 * max
        };
        let candidates = [
            steer_toward(max, 0.5, p, waypoint),
            [-spin, spin],
            [0.0, 0.0],
        ];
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

    /// `action` for `env`'s robot through [`Shield::filter`]: the action to apply, and
    /// whether the shield replaced it. Anything but a two-wheel continuous command passes
    /// unchanged.
    pub fn apply(
        &self,
        env: &DiffDrive,
        action: navrl_env::Action,
        waypoint: [f64; 2],
        forbidden: impl Fn([f64; 2]) -> bool,
    ) -> (navrl_env::Action, bool) {
        let Some(&[l, r]) = action.as_continuous() else {
            return (action, false);
        };
        let motion = Motion {
            robot: &env.config().robot,
            pose: env.pose(),
            wheels: env.wheel_speeds(),
        };
        let d = self.filter(&motion, [l.into(), r.into()], waypoint, forbidden);
        let command = navrl_env::Action::Continuous(d.command.map(|c| c as f32).to_vec());
        (command, d.replaced)
    }
}

/// The bearing of `point` from the robot at `pose`, radians in (-π, π], 0 straight ahead.
fn bearing_to(pose: Pose, point: [f64; 2]) -> f64 {
    navrl_env::diffdrive::geometry::wrap_angle(
        (point[1] - pose.y).atan2(point[0] - pose.x) - pose.theta,
    )
}

/// A plain steer toward `point` (wheel speeds, rad/s, up to `max_wheel`): forward at up to
/// `speed` times the top speed when it is ahead (scaled by cos⁴ of its bearing), turning
/// toward it.
fn steer_toward(max_wheel: f64, speed: f64, pose: Pose, point: [f64; 2]) -> [f64; 2] {
    let bearing = bearing_to(pose, point);
    let base = speed * max_wheel * bearing.cos().max(0.0).powi(4);
    let turn = (2.0 * bearing).clamp(-0.5 * max_wheel, 0.5 * max_wheel);
    [base - turn, base + turn]
}

/// Obstacles as the laser sees them, for [`Shield::filter`]: a predicted centre is blocked
/// when it comes within the robot's radius plus a margin of a point where a beam of the last
/// scan ended, and nearer that point than the robot is now (so a robot already inside the
/// berth, in a narrow gap, may still turn in place or move away).
#[derive(Debug, Clone)]
pub struct LaserGuard {
    points: Vec<[f64; 2]>,
    clearance: f64,
    now: f64,
}

impl LaserGuard {
    /// The guard for `env`'s last scan (returns shorter than the laser's `range_max`), with
    /// `margin` metres beyond the footprint's bounding radius.
    pub fn new(env: &DiffDrive, margin: f64) -> Self {
        let c = env.config();
        let p = env.pose();
        let far = c.laser.range_max - 1e-6;
        let points = env
            .beam_angles()
            .iter()
            .zip(env.ranges())
            .filter(|(_, r)| **r < far)
            .map(|(a, r)| {
                let t = p.theta + a;
                [p.x + r * t.cos(), p.y + r * t.sin()]
            })
            .collect();
        Self::from_points(
            points,
            c.robot.footprint.bounding_radius() + margin,
            [p.x, p.y],
        )
    }

    /// The guard for obstacle `points` (world frame), a centre-to-point `clearance`, and the
    /// robot's centre now.
    pub fn from_points(points: Vec<[f64; 2]>, clearance: f64, centre: [f64; 2]) -> Self {
        let mut g = Self {
            points,
            clearance,
            now: f64::INFINITY,
        };
        g.now = g.nearest(centre);
        g
    }

    /// The distance from `p` to the nearest obstacle point (infinite when none was seen).
    pub fn nearest(&self, p: [f64; 2]) -> f64 {
        self.points
            .iter()
            .map(|q| (q[0] - p[0]).hypot(q[1] - p[1]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether a predicted centre at `p` is blocked.
    pub fn blocks(&self, p: [f64; 2]) -> bool {
        let d = self.nearest(p);
        d < self.clearance && d < self.now - 1e-9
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

    #[test]
    fn the_laser_guard_blocks_approach_within_the_berth_but_not_retreat() {
        // A wall of points along x = 1.
        let wall: Vec<[f64; 2]> = (-50..=50).map(|k| [1.0, k as f64 * 0.02]).collect();
        let g = LaserGuard::from_points(wall.clone(), 0.135, [0.0, 0.0]);
        assert!(!g.blocks([0.8, 0.0]));
        assert!(g.blocks([0.9, 0.0]));
        assert!((g.nearest([0.5, 0.0]) - 0.5).abs() < 1e-12);
        // Already inside the berth (a tight gap): moving away or staying is allowed.
        let tight = LaserGuard::from_points(wall, 0.135, [0.9, 0.0]);
        assert!(!tight.blocks([0.9, 0.0]));
        assert!(!tight.blocks([0.85, 0.0]));
        assert!(tight.blocks([0.92, 0.0]));
        // Nothing seen: nothing blocked.
        assert!(!LaserGuard::from_points(Vec::new(), 0.135, [0.0, 0.0]).blocks([0.0, 0.0]));
    }

    #[test]
    fn a_robot_driven_at_a_wall_under_the_laser_guard_never_touches_it() {
        let rc = robot();
        let max = rc.max_wheel_speed;
        let radius = rc.footprint.bounding_radius();
        let wall: Vec<[f64; 2]> = (-100..=100).map(|k| [1.0, k as f64 * 0.01]).collect();
        let s = Shield::default();
        for heading in [-0.6f64, -0.2, 0.0, 0.3, 0.7] {
            let mut pose = Pose {
                x: 0.0,
                y: 0.0,
                theta: heading,
            };
            let mut wheels = [0.0, 0.0];
            for _ in 0..300 {
                let g = LaserGuard::from_points(wall.clone(), radius + 0.03, [pose.x, pose.y]);
                let motion = Motion {
                    robot: &rc,
                    pose,
                    wheels,
                };
                // Full speed ahead, the waypoint behind the wall.
                let d = s.filter(&motion, [max, max], [3.0, 0.0], |x| g.blocks(x));
                wheels = d.command;
                let (v, om) = rc.twist(wheels[0], wheels[1]);
                pose = integrate(pose, v, om, rc.control_period);
                assert!(
                    1.0 - pose.x > radius,
                    "heading {heading}: touched the wall at {pose:?}"
                );
            }
            // It got close, then held off.
            assert!(
                1.0 - pose.x < radius + 0.1,
                "heading {heading}: stopped at {pose:?}"
            );
        }
    }

    #[test]
    fn the_laser_guard_sees_what_the_scan_sees() {
        use navrl_env::diffdrive::{DiffDriveConfig, EpisodeSpec, Map, Vec2};
        let map = std::sync::Arc::new(Map::resolve("train").unwrap());
        let mut env = DiffDrive::from_map(map, DiffDriveConfig::default()).unwrap();
        env.set_noise(false);
        let spec = env.evaluation_pairs()[0];
        env.reset_to(&EpisodeSpec {
            start: spec.start,
            target: Vec2::new(spec.target.x, spec.target.y),
        });
        let g = LaserGuard::new(&env, 0.03);
        let p = env.pose();
        let nearest = env.ranges().iter().copied().fold(f64::INFINITY, f64::min);
        assert!((g.nearest([p.x, p.y]) - nearest).abs() < 1e-9);
        let radius = env.config().robot.footprint.bounding_radius();
        assert!((g.clearance - radius - 0.03).abs() < 1e-12);
    }
}
