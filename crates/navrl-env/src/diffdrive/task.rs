//! The task: where an episode starts and where its target is.
//!
//! Starts and targets are drawn by rejection sampling: a uniform point in the map's bounds is
//! kept if a disc of the configured clearance around it is free ([`World::is_free`]), and a
//! target also if it lies at least `min_distance` from the start. The heading is uniform.
//! Expected cost: (bounds area / free area) clearance queries per point; a map with no such
//! point is reported after `MAX_TRIES` draws instead of looping forever.
//!
//! For evaluation each map has a fixed list of [`EVAL_PAIRS`] start/target pairs, drawn once
//! from [`EVAL_SEED`] with the default task constants and stored beside the map (see
//! `data/maps/*.pairs.csv`), so every agent is scored on the same episodes.
//!
//! A mission episode (see [`super::mission`]) also starts outside every region of the map
//! ([`outside_regions`]): random starts are drawn under that condition
//! ([`sample_episode_where`]), and stored starts that break it are replaced by
//! [`mission_pairs`].

use super::InvalidField;
use super::geometry::{Circle, Vec2};
use super::regions::Region;
use super::world::World;
use crate::Pose;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// How many evaluation pairs each map stores.
pub const EVAL_PAIRS: usize = 300;

/// The seed the stored evaluation pairs were drawn from.
pub const EVAL_SEED: u64 = 20_190_501;

/// Draws per point before sampling gives up.
pub const MAX_TRIES: usize = 100_000;

/// Where episodes start and end.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskConfig {
    /// How resets choose episodes: `"random"` (fresh samples) or `"evaluation"` (the map's
    /// stored pairs in order, from the first after each seeded reset). Default `"random"`.
    pub episodes: EpisodeMode,
    /// Free radius around a start, metres. Default 0.3 (robot radius 0.105 plus 0.2).
    pub start_clearance: f64,
    /// Free radius around a target, metres. Default 0.35, so the robot can always reach it.
    pub target_clearance: f64,
    /// Least straight-line distance from start to target, metres. Default 1.5.
    pub min_distance: f64,
    /// The episode succeeds when the robot's centre is nearer than this to the target,
    /// metres. Default 0.2.
    pub target_radius: f64,
    /// Laser range below which the robot is `unsafe`, metres (from the robot's centre, so
    /// 0.145 m from its body at the default). Default 0.25.
    pub d_safe: f64,
    /// The observation's target-distance feature is `distance / distance_scale`, capped at
    /// 1, metres. A fixed constant, so that a distance means the same on every map (an agent
    /// trained on a 7 m room reads a 5 m target on a 10 m map as 5 m). Default 10.
    pub distance_scale: f64,
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self {
            episodes: EpisodeMode::Random,
            start_clearance: 0.3,
            target_clearance: 0.35,
            min_distance: 1.5,
            target_radius: 0.2,
            d_safe: 0.25,
            distance_scale: 10.0,
        }
    }
}

impl TaskConfig {
    /// Checks the constants; the error names the field.
    pub fn validate(&self) -> Result<(), InvalidField> {
        for (name, v) in [
            ("start_clearance", self.start_clearance),
            ("target_clearance", self.target_clearance),
            ("min_distance", self.min_distance),
            ("target_radius", self.target_radius),
            ("d_safe", self.d_safe),
            ("distance_scale", self.distance_scale),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(InvalidField::new(
                    format!("task.{name}"),
                    format!("must be zero or positive, got {v}"),
                ));
            }
        }
        if self.target_radius <= 0.0 {
            return Err(InvalidField::new("task.target_radius", "must be positive"));
        }
        if self.distance_scale <= 0.0 {
            return Err(InvalidField::new("task.distance_scale", "must be positive"));
        }
        Ok(())
    }
}

/// How resets choose episodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EpisodeMode {
    /// Fresh random starts and targets.
    Random,
    /// The map's stored evaluation pairs, in order.
    Evaluation,
}

/// One episode's start pose and target.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSpec {
    /// Start pose.
    pub start: Pose,
    /// Target position.
    pub target: Vec2,
}

/// Draws a uniform point with `clearance` free around it, or `None` after [`MAX_TRIES`].
pub fn sample_free<R: Rng + ?Sized>(
    world: &World,
    clearance: f64,
    rng: &mut R,
    accept: impl Fn(Vec2) -> bool,
) -> Option<Vec2> {
    let b = world.bounds().inflated(-clearance);
    if !(b.min.x < b.max.x && b.min.y < b.max.y) {
        return None;
    }
    for _ in 0..MAX_TRIES {
        let p = Vec2::new(
            rng.random_range(b.min.x..b.max.x),
            rng.random_range(b.min.y..b.max.y),
        );
        if accept(p) && world.is_free(p, clearance) {
            return Some(p);
        }
    }
    None
}

/// Why an episode could not be sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleFailure {
    /// No start with the clearance.
    Start,
    /// No target with the clearance at the minimum distance.
    Target,
}

/// Draws one episode: a start with `start_clearance`, a heading, and a target with
/// `target_clearance` at least `min_distance` away. Neither lies within its clearance of
/// a disc in `avoid` (moving obstacles' starting places).
pub fn sample_episode<R: Rng + ?Sized>(
    world: &World,
    task: &TaskConfig,
    avoid: &[Circle],
    rng: &mut R,
) -> Result<EpisodeSpec, SampleFailure> {
    sample_episode_where(world, task, avoid, |_| true, rng)
}

/// [`sample_episode`] with a further condition on the start (e.g. [`outside_regions`] for a
/// mission). The random draws are the same as [`sample_episode`]'s, so with an always-true
/// condition the episode is too.
pub fn sample_episode_where<R: Rng + ?Sized>(
    world: &World,
    task: &TaskConfig,
    avoid: &[Circle],
    start_ok: impl Fn(Vec2) -> bool,
    rng: &mut R,
) -> Result<EpisodeSpec, SampleFailure> {
    let clear_of = |p: Vec2, c: f64| avoid.iter().all(|a| a.distance(p) >= c);
    let start = sample_free(world, task.start_clearance, rng, |p| {
        clear_of(p, task.start_clearance) && start_ok(p)
    })
    .ok_or(SampleFailure::Start)?;
    let theta = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let min2 = task.min_distance * task.min_distance;
    let target = sample_free(world, task.target_clearance, rng, |p| {
        (p - start).norm2() >= min2 && clear_of(p, task.target_clearance)
    })
    .ok_or(SampleFailure::Target)?;
    Ok(EpisodeSpec {
        start: Pose {
            x: start.x,
            y: start.y,
            theta,
        },
        target,
    })
}

/// Whether `p` lies farther than `berth` from every region (so a robot of radius `berth`
/// centred there overlaps none): where a mission episode may start.
pub fn outside_regions(regions: &[Region], p: Vec2, berth: f64) -> bool {
    regions.iter().all(|r| r.distance(p) > berth)
}

/// The starts of a mission's stored episodes: `pairs` with every start that is not
/// [`outside_regions`] (by `berth`) moved to a fresh one that is, drawn with `task`'s start
/// clearance from a generator seeded with [`EVAL_SEED`] (so the same map always gets the
/// same episodes). Targets and headings are kept. `None` if no such start is found.
pub fn mission_pairs(
    world: &World,
    regions: &[Region],
    pairs: &[EpisodeSpec],
    task: &TaskConfig,
    berth: f64,
) -> Option<Vec<EpisodeSpec>> {
    let ok = |p: Vec2| outside_regions(regions, p, berth);
    let mut rng = ChaCha8Rng::seed_from_u64(EVAL_SEED);
    pairs
        .iter()
        .map(|e| {
            if ok(Vec2::new(e.start.x, e.start.y)) {
                return Some(*e);
            }
            let p = sample_free(world, task.start_clearance, &mut rng, ok)?;
            Some(EpisodeSpec {
                start: Pose {
                    x: p.x,
                    y: p.y,
                    theta: e.start.theta,
                },
                target: e.target,
            })
        })
        .collect()
}

/// The evaluation pairs of a world: [`EVAL_PAIRS`] episodes drawn from [`EVAL_SEED`] with
/// the default [`TaskConfig`].
pub fn generate_eval_pairs(world: &World) -> Result<Vec<EpisodeSpec>, SampleFailure> {
    let mut rng = ChaCha8Rng::seed_from_u64(EVAL_SEED);
    let task = TaskConfig::default();
    (0..EVAL_PAIRS)
        .map(|_| sample_episode(world, &task, &[], &mut rng))
        .collect()
}

/// Cell side of the grid on which [`reachable_pairs`] checks connectivity, metres.
pub const REACH_RESOLUTION: f64 = 0.05;

/// Obstacle inflation of that grid, metres: the Burger's 0.105 m radius plus 0.05 m, so a
/// pair joined on it is joined for the robot's disc with a few centimetres to spare (a gap
/// must be wider than about 0.36 m at this resolution).
pub const REACH_INFLATION: f64 = 0.155;

/// `n` episodes drawn from `seed` with `task`'s constants whose start and target are joined
/// on the world's occupancy grid inflated by [`REACH_INFLATION`] (4-connected free cells,
/// [`super::world::OccupancyGrid::components`]): pairs the robot can drive, unlike
/// [`generate_eval_pairs`]' which only keep their clearance. Unjoined draws are discarded;
/// after `n × 100` draws without `n` pairs it gives up. Cost: one grid (a clearance query
/// per cell) plus the draws.
pub fn reachable_pairs(
    world: &World,
    task: &TaskConfig,
    n: usize,
    seed: u64,
) -> Result<Vec<EpisodeSpec>, SampleFailure> {
    let grid = world.occupancy_grid(REACH_RESOLUTION, REACH_INFLATION);
    let (label, _) = grid.components();
    let label_at = |p: Vec2| {
        grid.cell_of(p)
            .map(|(i, j)| label[j * grid.width + i])
            .filter(|l| *l != u32::MAX)
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(n);
    let mut last = SampleFailure::Target;
    for _ in 0..n.saturating_mul(100).max(100) {
        if out.len() == n {
            break;
        }
        match sample_episode(world, task, &[], &mut rng) {
            Ok(e) => {
                let a = label_at(Vec2::new(e.start.x, e.start.y));
                if a.is_some() && a == label_at(e.target) {
                    out.push(e);
                }
            }
            Err(f) => {
                last = f;
                break;
            }
        }
    }
    if out.len() == n { Ok(out) } else { Err(last) }
}

/// The stored form of evaluation pairs: a CSV with header
/// `start_x,start_y,start_theta,target_x,target_y`, values in metres and radians with six
/// decimals.
pub fn format_pairs(pairs: &[EpisodeSpec]) -> String {
    let mut s = String::from("start_x,start_y,start_theta,target_x,target_y\n");
    for p in pairs {
        let _ = writeln!(
            s,
            "{:.6},{:.6},{:.6},{:.6},{:.6}",
            p.start.x, p.start.y, p.start.theta, p.target.x, p.target.y
        );
    }
    s
}

/// Parses [`format_pairs`]' output; the error gives the line number.
pub fn parse_pairs(text: &str) -> Result<Vec<EpisodeSpec>, String> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if i == 0 || line.is_empty() || line.starts_with('#') {
            continue;
        }
        let v: Vec<f64> = line
            .split(',')
            .map(|f| f.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("line {}: {e}", i + 1))?;
        if v.len() != 5 || v.iter().any(|x| !x.is_finite()) {
            return Err(format!("line {}: expected 5 finite numbers", i + 1));
        }
        out.push(EpisodeSpec {
            start: Pose {
                x: v[0],
                y: v[1],
                theta: v[2],
            },
            target: Vec2::new(v[3], v[4]),
        });
    }
    Ok(out)
}
