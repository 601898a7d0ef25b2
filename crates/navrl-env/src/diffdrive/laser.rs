//! The laser rangefinder: an LDS-01-like 2D lidar, simulated by exact ray casting.
//!
//! `beams` rays are spread evenly over the field of view, starting at `-fov / 2` relative
//! to the heading and turning counter-clockwise (for a full circle: −180°, −180° + 360°/n,
//! ...; the ROBOTIS RL examples use 24 beams of the LDS-01's 360). Each returns the exact distance to the nearest obstacle (see
//! [`World::cast_ray`]), clamped to `[range_min, range_max]` (the LDS-01's 0.12–3.5 m), plus
//! Gaussian noise of standard deviation `noise_std` (clamped again; a beam with no return
//! reads exactly `range_max`). Cost: one grid traversal per beam, or for dense full-circle scans (≥ 48 beams) one angular sweep over
//! the primitives in range ([`World::cast_circle_fan`]), with the same exact answers.

use super::InvalidField;
use super::geometry::{Circle, Vec2, ray_circle};
use super::world::{FanScratch, World};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// The laser's constants.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LaserConfig {
    /// Number of beams, 1 to 360. Default 24.
    pub beams: usize,
    /// Field of view in degrees (0 < fov ≤ 360). Default 360.
    pub fov_deg: f64,
    /// Shortest reported range in metres. Default 0.12 (LDS-01).
    pub range_min: f64,
    /// Longest reported range in metres (no hit reads this). Default 3.5 (LDS-01).
    pub range_max: f64,
    /// Standard deviation of Gaussian range noise in metres; 0 for none. Default 0.01.
    pub noise_std: f64,
}

impl Default for LaserConfig {
    fn default() -> Self {
        Self {
            beams: 24,
            fov_deg: 360.0,
            range_min: 0.12,
            range_max: 3.5,
            noise_std: 0.01,
        }
    }
}

impl LaserConfig {
    /// Checks the constants; the error names the field.
    pub fn validate(&self) -> Result<(), InvalidField> {
        if !(1..=360).contains(&self.beams) {
            return Err(InvalidField::new(
                "laser.beams",
                format!("must be 1 to 360, got {}", self.beams),
            ));
        }
        if !(self.fov_deg > 0.0 && self.fov_deg <= 360.0) {
            return Err(InvalidField::new(
                "laser.fov_deg",
                format!("must be in (0, 360], got {}", self.fov_deg),
            ));
        }
        if !(self.range_min >= 0.0 && self.range_min < self.range_max && self.range_max.is_finite())
        {
            return Err(InvalidField::new(
                "laser.range_min",
                format!(
                    "and range_max need 0 <= range_min < range_max, got {} and {}",
                    self.range_min, self.range_max
                ),
            ));
        }
        if !(self.noise_std >= 0.0 && self.noise_std.is_finite()) {
            return Err(InvalidField::new(
                "laser.noise_std",
                format!("must be zero or positive, got {}", self.noise_std),
            ));
        }
        Ok(())
    }

    /// The beam angles relative to the heading, in radians.
    pub fn beam_angles(&self) -> Vec<f64> {
        let fov = self.fov_deg.to_radians();
        let n = self.beams as f64;
        // A full circle has no duplicate end beam; a partial fan includes both edges.
        let full = (self.fov_deg - 360.0).abs() < 1e-9;
        (0..self.beams)
            .map(|i| {
                if full {
                    -fov / 2.0 + fov * i as f64 / n
                } else if self.beams == 1 {
                    0.0
                } else {
                    -fov / 2.0 + fov * i as f64 / (n - 1.0)
                }
            })
            .collect()
    }
}

/// A laser with precomputed beam directions.
#[derive(Clone, Debug)]
pub struct Laser {
    config: LaserConfig,
    angles: Vec<f64>,
    /// `(cos, sin)` of each beam angle, so a scan needs one rotation per beam, no trig.
    dirs: Vec<Vec2>,
    noise: Option<Normal<f64>>,
    /// A full circle of at least [`FAN_MIN_BEAMS`] beams is cast as one angular sweep.
    fan: bool,
    /// Scratch for the sweep: the rotated beam directions and de-duplication marks.
    world_dirs: Vec<Vec2>,
    scratch: FanScratch,
}

/// From this many beams over a full circle, a scan uses [`World::cast_circle_fan`] (one
/// sweep over the primitives) instead of one grid traversal per beam.
pub const FAN_MIN_BEAMS: usize = 48;

impl Laser {
    /// A laser with the given (validated) constants.
    pub fn new(config: LaserConfig) -> Self {
        let angles = config.beam_angles();
        let dirs = angles.iter().map(|a| Vec2::from_angle(*a)).collect();
        let noise = (config.noise_std > 0.0).then(|| Normal::new(0.0, config.noise_std).unwrap());
        let fan = config.beams >= FAN_MIN_BEAMS && (config.fov_deg - 360.0).abs() < 1e-9;
        Self {
            config,
            angles,
            dirs,
            noise,
            fan,
            world_dirs: Vec::new(),
            scratch: FanScratch::default(),
        }
    }

    /// The constants.
    pub fn config(&self) -> &LaserConfig {
        &self.config
    }

    /// The beam angles relative to the heading (radians).
    pub fn angles(&self) -> &[f64] {
        &self.angles
    }

    /// Scans from `origin` at `heading`: writes the exact clamped ranges into `exact` and
    /// the noisy ones into `noisy` (equal to `exact` when noise is off or `rng` is `None`).
    /// `movers` are extra solid discs (moving obstacles) tested against every beam.
    pub fn scan<R: Rng + ?Sized>(
        &mut self,
        world: &World,
        movers: &[Circle],
        origin: Vec2,
        heading: f64,
        rng: Option<&mut R>,
        exact: &mut Vec<f64>,
        noisy: &mut Vec<f64>,
    ) {
        let c = &self.config;
        let (s, co) = heading.sin_cos();
        exact.clear();
        self.world_dirs.clear();
        self.world_dirs.extend(
            self.dirs
                .iter()
                .map(|d| Vec2::new(co * d.x - s * d.y, s * d.x + co * d.y)),
        );
        if self.fan {
            exact.resize(self.dirs.len(), 0.0);
            let phi0 = heading + self.angles[0];
            world.cast_circle_fan(
                origin,
                phi0,
                &self.world_dirs,
                c.range_max,
                &mut self.scratch,
                exact,
            );
        } else {
            exact.extend(
                self.world_dirs
                    .iter()
                    .map(|d| world.cast_ray(origin, *d, c.range_max)),
            );
        }
        for (r, dir) in exact.iter_mut().zip(&self.world_dirs) {
            for m in movers {
                if let Some(t) = ray_circle(origin, *dir, m) {
                    *r = r.min(t);
                }
            }
            *r = r.clamp(c.range_min, c.range_max);
        }
        noisy.clear();
        match (self.noise, rng) {
            (Some(n), Some(rng)) => noisy.extend(exact.iter().map(|&r| {
                if r >= c.range_max {
                    r // no return: nothing to be noisy about
                } else {
                    (r + n.sample(rng)).clamp(c.range_min, c.range_max)
                }
            })),
            _ => noisy.extend_from_slice(exact),
        }
    }
}
