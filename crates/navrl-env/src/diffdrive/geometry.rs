//! Planar geometry: points, segments, circles, boxes, and the exact ray and distance tests
//! everything else is built from.
//!
//! All tests are closed-form (no sampling, no marching): a ray against a segment solves one
//! 2×2 linear system by cross products, a ray against a circle one quadratic (Ericson,
//! *Real-Time Collision Detection*, 2005, §5.3). Each costs a handful of flops. Rays are
//! half-lines `o + t·d` with `d` a unit vector, so `t` is a distance in metres.

use serde::{Deserialize, Serialize};
use std::ops::{Add, Mul, Neg, Sub};

/// A point or vector in the plane (metres).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vec2 {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
}

impl Vec2 {
    /// The vector `(x, y)`.
    #[inline]
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// The unit vector at angle `theta` (radians, counter-clockwise from +x).
    #[inline]
    pub fn from_angle(theta: f64) -> Self {
        let (s, c) = theta.sin_cos();
        Self { x: c, y: s }
    }

    /// Dot product.
    #[inline]
    pub fn dot(self, o: Self) -> f64 {
        self.x * o.x + self.y * o.y
    }

    /// The z component of the 3D cross product (positive when `o` is counter-clockwise
    /// of `self`).
    #[inline]
    pub fn cross(self, o: Self) -> f64 {
        self.x * o.y - self.y * o.x
    }

    /// Squared length.
    #[inline]
    pub fn norm2(self) -> f64 {
        self.dot(self)
    }

    /// Length.
    #[inline]
    pub fn norm(self) -> f64 {
        self.norm2().sqrt()
    }

    /// The vector rotated by `theta` radians counter-clockwise.
    #[inline]
    pub fn rotated(self, theta: f64) -> Self {
        let (s, c) = theta.sin_cos();
        Self::new(c * self.x - s * self.y, s * self.x + c * self.y)
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    #[inline]
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}

impl Sub for Vec2 {
    type Output = Vec2;
    #[inline]
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}

impl Mul<f64> for Vec2 {
    type Output = Vec2;
    #[inline]
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}

impl Neg for Vec2 {
    type Output = Vec2;
    #[inline]
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}

/// A line segment from `a` to `b`: a wall of zero thickness, or one edge of a solid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// One end.
    pub a: Vec2,
    /// The other end.
    pub b: Vec2,
}

impl Segment {
    /// The segment from `a` to `b`.
    pub const fn new(a: Vec2, b: Vec2) -> Self {
        Self { a, b }
    }

    /// The distance from `p` to the nearest point of the segment.
    #[inline]
    pub fn distance(&self, p: Vec2) -> f64 {
        self.distance2(p).sqrt()
    }

    /// The squared distance from `p` to the nearest point of the segment.
    #[inline]
    pub fn distance2(&self, p: Vec2) -> f64 {
        let e = self.b - self.a;
        let w = p - self.a;
        let len2 = e.norm2();
        let s = if len2 > 0.0 {
            (w.dot(e) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (w - e * s).norm2()
    }

    /// The bounding box.
    pub fn aabb(&self) -> Aabb {
        Aabb {
            min: Vec2::new(self.a.x.min(self.b.x), self.a.y.min(self.b.y)),
            max: Vec2::new(self.a.x.max(self.b.x), self.a.y.max(self.b.y)),
        }
    }

    /// Whether the segment meets the closed box `b` (Liang–Barsky clipping).
    pub fn intersects_aabb(&self, b: &Aabb) -> bool {
        let d = self.b - self.a;
        let mut t0: f64 = 0.0;
        let mut t1: f64 = 1.0;
        for (p, q) in [
            (-d.x, self.a.x - b.min.x),
            (d.x, b.max.x - self.a.x),
            (-d.y, self.a.y - b.min.y),
            (d.y, b.max.y - self.a.y),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
                if t0 > t1 {
                    return false;
                }
            }
        }
        true
    }
}

/// A solid disc.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Circle {
    /// Centre.
    pub center: Vec2,
    /// Radius (metres, positive).
    pub radius: f64,
}

impl Circle {
    /// The disc of `radius` around `center`.
    pub const fn new(center: Vec2, radius: f64) -> Self {
        Self { center, radius }
    }

    /// The distance from `p` to the disc (0 inside it).
    #[inline]
    pub fn distance(&self, p: Vec2) -> f64 {
        ((p - self.center).norm() - self.radius).max(0.0)
    }

    /// The bounding box.
    pub fn aabb(&self) -> Aabb {
        let r = Vec2::new(self.radius, self.radius);
        Aabb {
            min: self.center - r,
            max: self.center + r,
        }
    }
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Lower-left corner.
    pub min: Vec2,
    /// Upper-right corner.
    pub max: Vec2,
}

impl Aabb {
    /// The box spanned by two corners (in any order).
    pub fn new(a: Vec2, b: Vec2) -> Self {
        Self {
            min: Vec2::new(a.x.min(b.x), a.y.min(b.y)),
            max: Vec2::new(a.x.max(b.x), a.y.max(b.y)),
        }
    }

    /// An empty box that any [`Aabb::extend`] replaces.
    pub fn empty() -> Self {
        Self {
            min: Vec2::new(f64::INFINITY, f64::INFINITY),
            max: Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        }
    }

    /// Grows the box to cover `o`.
    pub fn extend(&mut self, o: &Aabb) {
        self.min = Vec2::new(self.min.x.min(o.min.x), self.min.y.min(o.min.y));
        self.max = Vec2::new(self.max.x.max(o.max.x), self.max.y.max(o.max.y));
    }

    /// Width and height.
    pub fn size(&self) -> Vec2 {
        self.max - self.min
    }

    /// Whether `p` lies inside (boundary included).
    #[inline]
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// The distance from `p` to the box (0 inside).
    #[inline]
    pub fn distance(&self, p: Vec2) -> f64 {
        let dx = (self.min.x - p.x).max(p.x - self.max.x).max(0.0);
        let dy = (self.min.y - p.y).max(p.y - self.max.y).max(0.0);
        dx.hypot(dy)
    }

    /// The box grown by `m` on every side.
    pub fn inflated(&self, m: f64) -> Self {
        Self {
            min: self.min - Vec2::new(m, m),
            max: self.max + Vec2::new(m, m),
        }
    }
}

/// The distance along the ray `o + t·d` (`d` a unit vector, `t ≥ 0`) to the segment, or
/// `None` if it misses. A ray parallel to the segment misses it (its end points belong to
/// neighbouring edges, which the ray then hits).
#[inline]
pub fn ray_segment(o: Vec2, d: Vec2, seg: &Segment) -> Option<f64> {
    let e = seg.b - seg.a;
    let denom = d.cross(e);
    if denom.abs() < 1e-12 {
        return None;
    }
    let w = seg.a - o;
    let t = w.cross(e) / denom;
    let s = w.cross(d) / denom;
    (t >= 0.0 && (0.0..=1.0).contains(&s)).then_some(t)
}

/// The distance along the ray `o + t·d` (`d` a unit vector) to the disc, or `None` if it
/// misses. A tangent ray hits at the point of tangency; a ray starting inside hits at 0.
#[inline]
pub fn ray_circle(o: Vec2, d: Vec2, c: &Circle) -> Option<f64> {
    let m = o - c.center;
    let b = m.dot(d);
    let cc = m.norm2() - c.radius * c.radius;
    if cc <= 0.0 {
        return Some(0.0);
    }
    if b > 0.0 {
        return None;
    }
    let disc = b * b - cc;
    if disc < 0.0 {
        return None;
    }
    Some(-b - disc.sqrt())
}

/// Whether `p` lies inside the polygon `pts` (any simple polygon, either winding; the
/// crossing-number test).
pub fn point_in_polygon(p: Vec2, pts: &[Vec2]) -> bool {
    let mut inside = false;
    let n = pts.len();
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (pts[i], pts[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Wraps an angle to `(-π, π]`.
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut r = a % TAU;
    if r > PI {
        r -= TAU;
    } else if r <= -PI {
        r += TAU;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_hits_wall_at_known_distance() {
        let wall = Segment::new(Vec2::new(2.0, -1.0), Vec2::new(2.0, 1.0));
        let t = ray_segment(Vec2::new(0.5, 0.0), Vec2::new(1.0, 0.0), &wall).unwrap();
        assert!((t - 1.5).abs() < 1e-12);
        // At 45° the ray reaches x = 2 at y = 1.5, past the wall's end: a miss.
        let d = Vec2::from_angle(std::f64::consts::FRAC_PI_4);
        assert!(ray_segment(Vec2::new(0.5, 0.0), d, &wall).is_none());
        let d = Vec2::from_angle(30f64.to_radians());
        let t = ray_segment(Vec2::new(0.5, 0.0), d, &wall).unwrap();
        assert!((t - 1.5 / 30f64.to_radians().cos()).abs() < 1e-12);
        // Behind the ray: no hit.
        assert!(ray_segment(Vec2::new(3.0, 0.0), Vec2::new(1.0, 0.0), &wall).is_none());
    }

    #[test]
    fn ray_tangent_to_circle_hits_at_tangency() {
        let c = Circle::new(Vec2::new(2.0, 1.0), 1.0);
        let t = ray_circle(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), &c).unwrap();
        assert_eq!(t, 2.0);
        // Slightly above the tangent line (toward the centre): a real hit, a little nearer.
        let t = ray_circle(Vec2::new(0.0, 0.001), Vec2::new(1.0, 0.0), &c).unwrap();
        assert!(t < 2.0 && t > 1.9);
        // Slightly below: a miss.
        assert!(ray_circle(Vec2::new(0.0, -0.001), Vec2::new(1.0, 0.0), &c).is_none());
        // Head on: distance to the centre minus the radius.
        let t = ray_circle(Vec2::new(-3.0, 1.0), Vec2::new(1.0, 0.0), &c).unwrap();
        assert!((t - 4.0).abs() < 1e-12);
    }

    #[test]
    fn distances_and_polygon() {
        let s = Segment::new(Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0));
        assert!((s.distance(Vec2::new(1.0, 0.5)) - 0.5).abs() < 1e-12);
        assert!((s.distance(Vec2::new(3.0, 0.0)) - 1.0).abs() < 1e-12);
        let sq = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        assert!(point_in_polygon(Vec2::new(0.5, 0.5), &sq));
        assert!(!point_in_polygon(Vec2::new(1.5, 0.5), &sq));
        assert!(s.intersects_aabb(&Aabb::new(Vec2::new(0.5, -0.1), Vec2::new(0.6, 0.1))));
        assert!(!s.intersects_aabb(&Aabb::new(Vec2::new(0.5, 0.1), Vec2::new(0.6, 0.2))));
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
    }
}
