//! The robot: TurtleBot3 Burger differential-drive kinematics, integrated exactly.
//!
//! Wheel angular velocities `ωL, ωR` (rad/s) give the body twist
//! `v = r (ωR + ωL) / 2`, `ω = r (ωR − ωL) / L` (r the wheel radius, L the wheel
//! separation), as in the TurtleBot3 OpenCR firmware's `turtlebot3_burger` kinematics. With the
//! wheel speeds held for `dt` the robot moves on a circular arc, integrated in closed form:
//! the chord has length `v·dt·sinc(ω·dt/2)` at heading `θ + ω·dt/2` (Thrun, Burgard & Fox,
//! *Probabilistic Robotics*, 2005, §5.3), which is exact for any `dt` and stable as
//! `ω → 0` (straight line). Cost: one `sin_cos` per arc.
//!
//! Defaults are the Burger's datasheet values: wheel radius 0.033 m, separation 0.160 m,
//! body radius 0.105 m, wheel speed limit 6.39 rad/s (61 rpm on the XL430 servos, so
//! `v ≤ 0.211 m/s` and `|ω| ≤ 2.64 rad/s`).

use super::InvalidField;
use super::geometry::{Vec2, wrap_angle};
use crate::Pose;
use serde::{Deserialize, Serialize};

/// The robot's collision footprint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Footprint {
    /// A disc of `radius` metres around the wheel axle's midpoint.
    Circle {
        /// Radius (Burger: 0.105 m).
        radius: f64,
    },
    /// A `length × width` rectangle centred on the axle's midpoint, aligned with the heading.
    Box {
        /// Extent along the heading (Burger: 0.14 m).
        length: f64,
        /// Extent across the heading (Burger: 0.14 m).
        width: f64,
    },
}

impl Footprint {
    /// The radius of the smallest disc around the centre that covers the footprint.
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            Footprint::Circle { radius } => radius,
            Footprint::Box { length, width } => 0.5 * length.hypot(width),
        }
    }
}

/// Robot constants: the kinematic model, limits and actuation imperfections.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Wheel radius in metres. Default 0.033 (Burger).
    pub wheel_radius: f64,
    /// Distance between the wheels in metres. Default 0.160 (Burger).
    pub wheel_separation: f64,
    /// Collision footprint. Default a circle of radius 0.105 m.
    pub footprint: Footprint,
    /// Wheel angular speed limit in rad/s; actions are clipped to ±this. Default 6.39.
    pub max_wheel_speed: f64,
    /// Wheel angular acceleration limit in rad/s², or 0 for none (wheels reach the
    /// commanded speed at once). Default 0.
    pub max_wheel_accel: f64,
    /// Standard deviation (rad/s) of Gaussian noise added to each commanded wheel speed
    /// every step. Default 0 (noise-free).
    pub actuation_noise: f64,
    /// Control period in seconds: how long one action is held. Default 0.1 (10 Hz).
    pub control_period: f64,
    /// Longest distance (metres) a footprint point may move between two collision checks;
    /// each control period is cut into as many sub-steps as needed. Default 0.02.
    pub max_substep: f64,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            wheel_radius: 0.033,
            wheel_separation: 0.160,
            footprint: Footprint::Circle { radius: 0.105 },
            max_wheel_speed: 6.39,
            max_wheel_accel: 0.0,
            actuation_noise: 0.0,
            control_period: 0.1,
            max_substep: 0.02,
        }
    }
}

impl RobotConfig {
    /// The body twist `(v, ω)` for wheel speeds `(ωL, ωR)`.
    #[inline]
    pub fn twist(&self, wl: f64, wr: f64) -> (f64, f64) {
        (
            self.wheel_radius * (wr + wl) * 0.5,
            self.wheel_radius * (wr - wl) / self.wheel_separation,
        )
    }

    /// The fastest forward speed, m/s.
    pub fn max_linear_speed(&self) -> f64 {
        self.wheel_radius * self.max_wheel_speed
    }

    /// The fastest spin in place, rad/s.
    pub fn max_angular_speed(&self) -> f64 {
        2.0 * self.wheel_radius * self.max_wheel_speed / self.wheel_separation
    }

    /// Checks the constants; the error names the field.
    pub fn validate(&self) -> Result<(), InvalidField> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(InvalidField::new(
                    format!("robot.{name}"),
                    format!("must be a positive number, got {v}"),
                ))
            }
        };
        let nonneg = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(InvalidField::new(
                    format!("robot.{name}"),
                    format!("must be zero or positive, got {v}"),
                ))
            }
        };
        pos("wheel_radius", self.wheel_radius)?;
        pos("wheel_separation", self.wheel_separation)?;
        pos("max_wheel_speed", self.max_wheel_speed)?;
        pos("control_period", self.control_period)?;
        pos("max_substep", self.max_substep)?;
        nonneg("max_wheel_accel", self.max_wheel_accel)?;
        nonneg("actuation_noise", self.actuation_noise)?;
        match self.footprint {
            Footprint::Circle { radius } => pos("footprint.radius", radius),
            Footprint::Box { length, width } => {
                pos("footprint.length", length)?;
                pos("footprint.width", width)
            }
        }
    }
}

/// `sin(x) / x`, accurate near 0.
#[inline]
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// The pose after moving with twist `(v, ω)` for `dt` seconds from `p`: the exact arc.
#[inline]
pub fn integrate(p: Pose, v: f64, omega: f64, dt: f64) -> Pose {
    let half = 0.5 * omega * dt;
    let chord = v * dt * sinc(half);
    let (s, c) = (p.theta + half).sin_cos();
    Pose {
        x: p.x + chord * c,
        y: p.y + chord * s,
        theta: wrap_angle(p.theta + omega * dt),
    }
}

/// The position of a pose as a vector.
#[inline]
pub fn position(p: &Pose) -> Vec2 {
    Vec2::new(p.x, p.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_at_full_speed() {
        let cfg = RobotConfig::default();
        let (v, w) = cfg.twist(6.39, 6.39);
        assert!((v - 0.21087).abs() < 1e-9 && w == 0.0);
        let p = integrate(
            Pose {
                x: 1.0,
                y: 2.0,
                theta: std::f64::consts::FRAC_PI_2,
            },
            v,
            w,
            1.0,
        );
        assert!((p.x - 1.0).abs() < 1e-12 && (p.y - 2.21087).abs() < 1e-9);
    }

    #[test]
    fn spin_in_place() {
        let cfg = RobotConfig::default();
        let (v, w) = cfg.twist(-6.39, 6.39);
        assert_eq!(v, 0.0);
        assert!((w - cfg.max_angular_speed()).abs() < 1e-12);
        assert!((w - 2.635875).abs() < 1e-6);
        let p = integrate(Pose::default(), v, w, 0.5);
        assert!(p.x.abs() < 1e-15 && p.y.abs() < 1e-15);
        assert!((p.theta - w * 0.5).abs() < 1e-12);
    }

    #[test]
    fn arc_radius_matches_v_over_omega() {
        let cfg = RobotConfig::default();
        // Left wheel half speed: the centre moves on a circle of radius v / ω.
        let (v, w) = cfg.twist(3.0, 6.0);
        let radius = v / w;
        assert!(
            (radius - 0.24).abs() < 1e-12,
            "R = (L/2)(ωR+ωL)/(ωR-ωL) = 0.24"
        );
        // The circle's centre is to the left of the start heading, at (0, R).
        let center = Vec2::new(0.0, radius);
        let mut p = Pose::default();
        for _ in 0..37 {
            p = integrate(p, v, w, 0.173);
            let d = (position(&p) - center).norm();
            assert!((d - radius).abs() < 1e-12);
        }
        // One big step equals many small ones (exactness).
        let q = integrate(Pose::default(), v, w, 37.0 * 0.173);
        assert!((q.x - p.x).abs() < 1e-9 && (q.y - p.y).abs() < 1e-9);
        assert!(wrap_angle(q.theta - p.theta).abs() < 1e-9);
    }
}
