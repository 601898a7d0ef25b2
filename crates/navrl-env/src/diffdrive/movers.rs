//! Moving obstacles: solid discs that travel in straight lines at constant speed and bounce
//! off the static world.
//!
//! Each mover advances by `velocity · dt` per sub-step; if that would make it overlap a
//! static obstacle or leave the bounds, it stays put and its velocity is mirrored about the
//! contact normal (the direction from the nearest obstacle point, estimated from the
//! clearance gradient) — a specular bounce, as a billiard ball. Movers pass through one
//! another and through the robot's *target* region; they collide with the robot, which then
//! counts as a crash, unless they are asked to give way ([`Mover::advance_around`]: a mover
//! about to touch the robot bounces off it as off a wall, so that every collision is the
//! robot's own drive into a mover). The laser sees them. Cost per step: one disc query per
//! mover, plus one ray–circle test per beam per mover.

use super::geometry::{Circle, Vec2};
use super::world::World;
use serde::{Deserialize, Serialize};

/// A moving obstacle as a map file declares it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MoverSpec {
    /// Starting centre `[x, y]` in metres.
    pub center: [f64; 2],
    /// Radius in metres.
    pub radius: f64,
    /// Velocity `[vx, vy]` in m/s.
    pub velocity: [f64; 2],
}

/// A moving obstacle's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mover {
    /// The disc now.
    pub disc: Circle,
    /// Velocity in m/s.
    pub velocity: Vec2,
}

impl Mover {
    /// The mover a spec starts as.
    pub fn from_spec(s: &MoverSpec) -> Self {
        Self {
            disc: Circle::new(Vec2::new(s.center[0], s.center[1]), s.radius),
            velocity: Vec2::new(s.velocity[0], s.velocity[1]),
        }
    }

    /// Advances the mover by `dt` seconds in `world`, bouncing off what it would hit.
    pub fn advance(&mut self, world: &World, dt: f64) {
        self.advance_around(world, dt, None);
    }

    /// [`Mover::advance`], also bouncing off the disc `avoid` (the robot, for movers that
    /// give way) when the step would bring the two into contact while approaching it.
    pub fn advance_around(&mut self, world: &World, dt: f64, avoid: Option<Circle>) {
        let next = self.disc.center + self.velocity * dt;
        if let Some(c) = avoid {
            let away = next - c.center;
            let gap = away.norm();
            if gap < self.disc.radius + c.radius && self.velocity.dot(away) < 0.0 {
                self.velocity = mirror(self.velocity, away * (1.0 / gap.max(1e-12)));
                return;
            }
        }
        let r = self.disc.radius;
        let b = world.bounds();
        let mut v = self.velocity;
        let mut blocked = false;
        if next.x - r < b.min.x || next.x + r > b.max.x {
            v.x = -v.x;
            blocked = true;
        }
        if next.y - r < b.min.y || next.y + r > b.max.y {
            v.y = -v.y;
            blocked = true;
        }
        if !blocked && world.disc_collides(next, r) {
            // Contact normal: the clearance gradient at the blocked position, by central
            // differences (points away from the obstacle).
            let h = 0.25 * r;
            let probe = r + 2.0 * h;
            let gx = world.clearance(next + Vec2::new(h, 0.0), probe)
                - world.clearance(next - Vec2::new(h, 0.0), probe);
            let gy = world.clearance(next + Vec2::new(0.0, h), probe)
                - world.clearance(next - Vec2::new(0.0, h), probe);
            let g = Vec2::new(gx, gy);
            let n = if g.norm2() > 1e-18 {
                g * (1.0 / g.norm())
            } else {
                -v * (1.0 / v.norm().max(1e-12))
            };
            // Reflect only the approaching component; reverse outright if the estimate is off.
            v = if v.dot(n) < 0.0 { mirror(v, n) } else { -v };
            blocked = true;
        }
        if blocked {
            self.velocity = v;
        } else {
            self.disc.center = next;
        }
    }
}

/// `v` mirrored about the unit normal `n` (a specular bounce).
fn mirror(v: Vec2, n: Vec2) -> Vec2 {
    v - n * (2.0 * v.dot(n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffdrive::world::WorldBuilder;

    #[test]
    fn bounces_off_a_wall_and_keeps_speed() {
        let world = WorldBuilder::new()
            .bounds(super::super::geometry::Aabb::new(
                Vec2::new(0.0, 0.0),
                Vec2::new(4.0, 4.0),
            ))
            .rect(Vec2::new(3.0, 0.0), Vec2::new(3.2, 4.0))
            .build();
        let mut m = Mover::from_spec(&MoverSpec {
            center: [1.0, 2.0],
            radius: 0.2,
            velocity: [0.5, 0.0],
        });
        for _ in 0..50 {
            m.advance(&world, 0.1);
            assert!(!world.disc_collides(m.disc.center, m.disc.radius));
        }
        // 5 s at 0.5 m/s: meets the wall (x = 2.8) after ~3.6 s and heads back.
        assert!(m.velocity.x < 0.0, "{m:?}");
        assert!((m.velocity.norm() - 0.5).abs() < 1e-9);
    }

    #[test]
    fn gives_way_to_a_disc_in_its_path_and_passes_one_it_moves_away_from() {
        let world = WorldBuilder::new()
            .bounds(super::super::geometry::Aabb::new(
                Vec2::new(0.0, 0.0),
                Vec2::new(6.0, 6.0),
            ))
            .build();
        let robot = Circle::new(Vec2::new(3.0, 3.0), 0.1);
        let spec = MoverSpec {
            center: [1.0, 3.0],
            radius: 0.2,
            velocity: [1.0, 0.0],
        };
        let (mut blind, mut polite) = (Mover::from_spec(&spec), Mover::from_spec(&spec));
        let touches = |m: &Mover| (m.disc.center - robot.center).norm() < 0.3;
        let mut blind_hit = false;
        for _ in 0..300 {
            blind.advance(&world, 0.01);
            blind_hit |= touches(&blind);
            polite.advance_around(&world, 0.01, Some(robot));
            assert!(!touches(&polite), "{polite:?}");
        }
        assert!(blind_hit);
        // Turned back head-on, at its speed.
        assert!(polite.velocity.x < 0.0 && (polite.velocity.norm() - 1.0).abs() < 1e-9);
        // Already moving away from the disc: not turned.
        let mut leaving = Mover::from_spec(&MoverSpec {
            center: [3.25, 3.0],
            radius: 0.2,
            velocity: [1.0, 0.0],
        });
        leaving.advance_around(&world, 0.01, Some(robot));
        assert_eq!(leaving.velocity, Vec2::new(1.0, 0.0));
        assert!(leaving.disc.center.x > 3.25);
    }
}
