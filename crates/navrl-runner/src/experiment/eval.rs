//! Greedy evaluation on the maps' stored start/target pairs, with or without the global
//! planner.
//!
//! **Planner + learned control.** For each pair, Theta* ([`crate::planner`]) plans on the
//! map's occupancy grid with obstacles inflated by the robot's radius plus a margin (or, where
//! that closes every path, plus the smaller `fallback_margin`), and the
//! path is resampled into waypoints `spacing` metres apart. The environment keeps the real
//! target (success, collision and the time limit are judged as without the planner); this
//! wrapper only rewrites the three target features of the agent's observation (distance over
//! `task.distance_scale`, sine and cosine of the bearing) to point at the current waypoint, and
//! moves to the next waypoint when the robot is within `reach` of it or nearer the next one,
//! or (when `stall_steps` > 0) when it has not come nearer its waypoint for `stall_steps`
//! steps (the last waypoint is the target itself). The planner knows the map; the agent still sees only its laser.
//! When planning fails (no path after inflation), the episode runs toward the real target
//! and counts in `plan_failures`.
//!
//! **Recovery.** When the remaining route (to the current waypoint, then along the path) has
//! not shrunk by 5 cm for `replan_steps` steps, the robot backs out for `backup_steps` steps
//! (full reverse; turning in place when the laser sees an obstacle within 0.25 m behind) and
//! the path is planned again from where it stands, as ROS move_base's recovery behaviours
//! do. Each counts in `recoveries`.
//!
//! **Path tracker.** With `planner.tracker_after = N`, from the `N`-th recovery of an episode
//! on, each re-planned route is driven by a pure-pursuit tracker ([`super::tracker`]) over its
//! start and its stretches near obstacles, the agent driving the rest; its commands count in
//! `tracked`.
//!
//! **Shield.** With `planner.shield`, every command (the back-out's too) passes the laser
//! collision shield ([`super::shield`]) before it is applied; replaced commands count in
//! `shielded`.
//!
//! **Moving obstacles.** The maps of `moving_maps` are evaluated a second time with
//! [`super::MovingEval`]'s discs; the planner plans on the static map only.

use super::shield::{LaserGuard, Shield};
use super::tracker::{PathTracker, take_over};
use super::{ExperimentConfig, Trained};
use crate::planner::{self, LayeredPlanner};
use navrl_agents::Agent;
use navrl_agents::ddpg::Ddpg;
use navrl_env::diffdrive::render::{Picture, Track};
use navrl_env::diffdrive::{COLLISION, DiffDrive, Map, MoversConfig, Vec2, World};
use navrl_env::replay::{EpisodeReplay, ReplayStep};
use navrl_env::{Env, Obs, Pose};
use serde::Serialize;
use std::path::Path;
use std::sync::Arc;

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// Reached the target.
    Success,
    /// Hit an obstacle.
    Collision,
    /// Ran out of steps.
    Timeout,
}

/// One evaluation episode, with its trajectory.
#[derive(Debug, Clone)]
pub struct Trace {
    /// How it ended.
    pub outcome: Outcome,
    /// Poses from the start, one per step.
    pub poses: Vec<Pose>,
    /// The planner's waypoints (empty without the planner).
    pub waypoints: Vec<[f64; 2]>,
    /// The target.
    pub target: Vec2,
    /// Path length, metres.
    pub length: f64,
    /// Steps taken.
    pub steps: usize,
    /// Back-outs with a re-plan (planner runs only).
    pub recoveries: usize,
    /// Commands the collision shield replaced (`planner.shield` runs only).
    pub shielded: usize,
    /// Commands the path tracker gave (`planner.tracker_after` runs only).
    pub tracked: usize,
    /// The closest the robot's centre came to the target, metres.
    pub closest: f64,
    /// The episode as a replay (`navrl report`'s format), when recording was asked for.
    pub replay: Option<EpisodeReplay>,
}

impl Trace {
    /// A picture of this episode on `world`: the path in `color` (a cross if it crashed),
    /// the target, the robot where it ended, and the last route's waypoints.
    pub fn picture<'a>(
        &self,
        world: &'a World,
        title: String,
        cfg: &ExperimentConfig,
        color: (u8, u8, u8),
    ) -> Picture<'a> {
        let mut pic = Picture::new(world, title);
        pic.robot_radius = cfg.environment.robot.footprint.bounding_radius();
        pic.target_radius = cfg.environment.task.target_radius;
        pic.robot = self.poses.last().copied();
        pic.dots = self
            .waypoints
            .iter()
            .map(|w| (Vec2::new(w[0], w[1]), (40, 120, 40)))
            .collect();
        pic.tracks.push(Track {
            poses: self.poses.clone(),
            target: Some(self.target),
            color,
            crashed: self.outcome == Outcome::Collision,
            states: Vec::new(),
        });
        pic
    }
}

/// An agent's results on one map.
#[derive(Debug, Clone, Serialize)]
pub struct MapResult {
    /// The map.
    pub map: String,
    /// Episodes run.
    pub episodes: usize,
    /// Fraction that reached the target.
    pub success_rate: f64,
    /// Fraction that collided.
    pub collision_rate: f64,
    /// Fraction that timed out.
    pub timeout_rate: f64,
    /// Mean path length of the successful episodes, metres (0 if none).
    pub mean_path_length: f64,
    /// Mean time of the successful episodes, seconds (0 if none).
    pub mean_time: f64,
    /// Pairs where the planner found no path (planner runs only).
    pub plan_failures: usize,
    /// Back-outs and re-plans, all episodes together (planner runs only).
    pub recoveries: usize,
    /// Commands the collision shield replaced, all episodes together (`planner.shield` only).
    pub shielded: usize,
    /// Commands the path tracker gave, all episodes together (`planner.tracker_after` only).
    pub tracked: usize,
    /// Commands given (steps), all episodes together.
    pub commands: usize,
    /// Timeouts in which the robot came within [`near_miss_distance`] of the target (it found
    /// the target but did not settle on it), the rest of the timeouts having stalled farther
    /// off.
    pub near_misses: usize,
    /// Each episode's outcome, in pair order.
    pub outcomes: Vec<Outcome>,
}

/// How far beyond `task.target_radius` (metres, the robot's centre) a timed-out episode may
/// have come closest to the target and still count as a near miss ([`near_miss_distance`]).
pub const NEAR_MISS_MARGIN: f64 = 0.3;

/// How near the target a timed-out episode must have come to count as a near miss
/// ([`MapResult::near_misses`]): [`NEAR_MISS_MARGIN`] beyond the target radius (0.5 m with
/// the default radius of 0.2 m).
pub fn near_miss_distance(cfg: &ExperimentConfig) -> f64 {
    cfg.environment.task.target_radius + NEAR_MISS_MARGIN
}

/// The evaluation environments (one per map, noise off) and their planners.
pub struct EvalMaps {
    /// `(name, environment, planner)` per map.
    pub maps: Vec<(String, DiffDrive, LayeredPlanner)>,
}

impl std::fmt::Debug for EvalMaps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EvalMaps")
            .field("maps", &self.maps.iter().map(|m| &m.0).collect::<Vec<_>>())
            .finish_non_exhaustive()
    }
}

/// The name a map entry is reported and drawn under: a built-in name as it is, a generated
/// map `generated:KIND:SEED` as `KIND-SEED`, a file by its stem (`/data/office.yaml` is
/// `office`); a name already taken gets `-2`, `-3`, ... (two `office.yaml` in two folders).
/// Labels never contain a path separator, so files named after them stay in their folder.
pub fn map_labels(entries: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(entries.len());
    for e in entries {
        let base = if let Some(rest) = e.strip_prefix("generated:") {
            format!("gen-{}", rest.replace(':', "-"))
        } else if navrl_env::diffdrive::BUILTIN_MAPS.contains(&e.as_str()) {
            e.clone()
        } else {
            Path::new(e)
                .file_stem()
                .map_or_else(|| "map".to_string(), |s| s.to_string_lossy().into_owned())
        };
        let base: String = base
            .chars()
            .map(|c| if c == '/' || c == '\\' { '_' } else { c })
            .collect();
        let mut label = base.clone();
        let mut k = 2;
        while out.contains(&label) {
            label = format!("{base}-{k}");
            k += 1;
        }
        out.push(label);
    }
    out
}

/// The planner's inflations for a robot, widest first: its bounding radius plus `margin`,
/// then plus the fallback margins that are set.
pub fn inflations(
    env: &navrl_env::diffdrive::DiffDriveConfig,
    p: &super::PlannerConfig,
) -> Vec<f64> {
    let radius = env.robot.footprint.bounding_radius();
    let mut out = vec![radius + p.margin];
    out.extend(p.fallback_margin.map(|m| radius + m));
    out.extend(p.last_margin.map(|m| radius + m));
    out
}

/// The layered planner of a diffdrive world ([`inflations`] on its occupancy grid).
pub fn world_planner(
    env: &DiffDrive,
    cfg: &navrl_env::diffdrive::DiffDriveConfig,
    p: &super::PlannerConfig,
) -> LayeredPlanner {
    let grid = planner::OccupancyGrid::from(&env.occupancy_grid(p.resolution, 0.0));
    LayeredPlanner::new(&grid, &inflations(cfg, p))
}

impl EvalMaps {
    /// Loads every map of the config; each is named by [`map_labels`].
    pub fn load(cfg: &ExperimentConfig) -> anyhow::Result<Self> {
        let mut maps = Vec::new();
        let inflations = inflations(&cfg.environment, &cfg.planner);
        for (name, label) in cfg.maps.iter().zip(map_labels(&cfg.maps)) {
            let map = Map::resolve(name).map_err(|e| anyhow::anyhow!("map {name}: {e}"))?;
            let mut env_cfg = cfg.environment.clone();
            env_cfg.map.clone_from(name);
            // Static maps are evaluated without the training environment's random movers
            // (a map's own movers stay); `moving_maps` below add them.
            env_cfg.movers = MoversConfig::default();
            let mut env = DiffDrive::from_map(Arc::new(map), env_cfg)
                .map_err(|e| anyhow::anyhow!("map {name}: {e}"))?;
            env.set_noise(false);
            let grid =
                planner::OccupancyGrid::from(&env.occupancy_grid(cfg.planner.resolution, 0.0));
            maps.push((label, env, LayeredPlanner::new(&grid, &inflations)));
        }
        // The same maps again with moving obstacles.
        let mv = &cfg.movers;
        for (name, label) in cfg.moving_maps.iter().zip(map_labels(&cfg.moving_maps)) {
            let map = Map::resolve(name).map_err(|e| anyhow::anyhow!("map {name}: {e}"))?;
            let mut env_cfg = cfg.environment.clone();
            env_cfg.map.clone_from(name);
            env_cfg.movers = MoversConfig {
                from_map: true,
                random: mv.count,
                radius: mv.radius,
                speed: mv.speed_min,
                speed_max: Some(mv.speed_max),
                speed_scale: 1.0,
                give_way: mv.give_way,
            };
            let mut env = DiffDrive::from_map(Arc::new(map), env_cfg)
                .map_err(|e| anyhow::anyhow!("moving_maps {name}: {e}"))?;
            env.set_noise(false);
            let grid =
                planner::OccupancyGrid::from(&env.occupancy_grid(cfg.planner.resolution, 0.0));
            // Movers that give way are another experiment: named apart in every table.
            let kind = if mv.give_way {
                "movers-give-way"
            } else {
                "movers"
            };
            maps.push((
                format!("{label}+{kind}"),
                env,
                LayeredPlanner::new(&grid, &inflations),
            ));
        }
        Ok(Self { maps })
    }

    /// Evaluates `agent` on the first `cfg.episodes` stored pairs of every map, and records
    /// the first `record` pairs of each map as replays (scene, poses, actions, rewards,
    /// laser beams and target per step; `navrl report` draws them).
    pub fn evaluate(
        &mut self,
        agent: &mut Ddpg,
        cfg: &ExperimentConfig,
        with_planner: bool,
        record: usize,
    ) -> (Vec<MapResult>, Vec<EpisodeReplay>) {
        let mut out = Vec::new();
        let mut replays = Vec::new();
        for (name, env, planner) in &mut self.maps {
            let n = cfg.episodes.min(env.evaluation_pairs().len());
            let mut outcomes = Vec::with_capacity(n);
            let (mut len, mut time, mut plan_failures, mut recoveries) = (0.0, 0.0, 0, 0);
            let (mut shielded, mut tracked, mut commands, mut near_misses) = (0, 0, 0, 0);
            let period = cfg.environment.robot.control_period;
            let near = near_miss_distance(cfg);
            for i in 0..n {
                let (t, planned) = run_pair(
                    env,
                    with_planner.then_some(&*planner),
                    agent,
                    i,
                    cfg,
                    i < record,
                );
                if with_planner && !planned {
                    plan_failures += 1;
                }
                recoveries += t.recoveries;
                shielded += t.shielded;
                tracked += t.tracked;
                commands += t.steps;
                near_misses += usize::from(t.outcome == Outcome::Timeout && t.closest <= near);
                if t.outcome == Outcome::Success {
                    len += t.length;
                    time += t.steps as f64 * period;
                }
                outcomes.push(t.outcome);
                replays.extend(t.replay);
            }
            let count = |o: Outcome| outcomes.iter().filter(|x| **x == o).count() as f64;
            let succ = count(Outcome::Success);
            out.push(MapResult {
                map: name.clone(),
                episodes: n,
                success_rate: succ / n as f64,
                collision_rate: count(Outcome::Collision) / n as f64,
                timeout_rate: count(Outcome::Timeout) / n as f64,
                mean_path_length: if succ > 0.0 { len / succ } else { 0.0 },
                mean_time: if succ > 0.0 { time / succ } else { 0.0 },
                plan_failures,
                recoveries,
                shielded,
                tracked,
                commands,
                near_misses,
                outcomes,
            });
        }
        (out, replays)
    }
}

/// How long a map's stored routes are: the planner's path for each pair, and how many of them
/// cannot be driven within the evaluation step limit even at the robot's top speed (an upper
/// bound on any agent's success rate there).
#[derive(Debug, Clone, Serialize)]
pub struct RouteStats {
    /// The map.
    pub map: String,
    /// Mean planned route length over the pairs with a plan, metres.
    pub mean_length: f64,
    /// Longest planned route, metres.
    pub max_length: f64,
    /// Pairs whose route at top speed takes longer than the step limit, as a fraction of
    /// the pairs evaluated (pairs without a plan are not counted here).
    pub too_long: f64,
    /// Pairs the planner found no route for.
    pub no_route: usize,
    /// Pairs routed only with `planner.fallback_margin` (a gap narrower than the main
    /// margin's berth).
    pub narrow: usize,
}

impl EvalMaps {
    /// The planned route of each evaluated pair of every map ([`RouteStats`]).
    pub fn routes(&self, cfg: &ExperimentConfig) -> Vec<RouteStats> {
        let reach = cfg.environment.robot.max_linear_speed()
            * cfg.environment.robot.control_period
            * cfg.eval_steps() as f64;
        self.maps
            .iter()
            .map(|(name, env, planner)| {
                let pairs = env.evaluation_pairs();
                let n = cfg.episodes.min(pairs.len());
                let plans: Vec<(Vec<[f64; 2]>, f64)> = pairs[..n]
                    .iter()
                    .filter_map(|p| {
                        planner
                            .plan([p.start.x, p.start.y], [p.target.x, p.target.y])
                            .ok()
                    })
                    .collect();
                let lengths: Vec<f64> = plans
                    .iter()
                    .map(|(path, _)| {
                        path.windows(2)
                            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                            .sum::<f64>()
                    })
                    .collect();
                let k = lengths.len().max(1) as f64;
                RouteStats {
                    map: name.clone(),
                    mean_length: lengths.iter().sum::<f64>() / k,
                    max_length: lengths.iter().copied().fold(0.0, f64::max),
                    too_long: lengths.iter().filter(|&&l| l > reach).count() as f64
                        / n.max(1) as f64,
                    no_route: n - lengths.len(),
                    narrow: plans.iter().filter(|p| p.1 < planner.widest()).count(),
                }
            })
            .collect()
    }
}

/// How far a route must lead away from its target: the greatest rise of the straight-line
/// distance to `target` above the lowest it has been so far along `path` (sampled every 5 cm),
/// in metres. A mapless agent sees the target's distance and bearing but not the map, so a
/// route with a large retreat runs through a local minimum of that distance (a wall between
/// robot and target) that the agent must leave without seeing which way round leads on. 0 for
/// a route that never leads farther from the target than it has already been.
pub fn route_retreat(path: &[[f64; 2]], target: [f64; 2]) -> f64 {
    const STEP: f64 = 0.05;
    let dist = |p: [f64; 2]| (p[0] - target[0]).hypot(p[1] - target[1]);
    let Some(&first) = path.first() else {
        return 0.0;
    };
    let (mut lowest, mut retreat) = (dist(first), 0.0f64);
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = ((b[0] - a[0]).hypot(b[1] - a[1]) / STEP).ceil().max(1.0) as usize;
        for k in 1..=n {
            let t = k as f64 / n as f64;
            let d = dist([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            lowest = lowest.min(d);
            retreat = retreat.max(d - lowest);
        }
    }
    retreat
}

/// What a pair's route asks of an agent that cannot see the map ([`EvalMaps::detours`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detour {
    /// The target is in sight from the start: the straight segment between them keeps half
    /// the planner's narrowest inflation from every obstacle.
    pub in_sight: bool,
    /// [`route_retreat`] along the shortest route, metres.
    pub retreat: f64,
}

impl EvalMaps {
    /// Per static map (`cfg.maps`, not the movers' copies), each evaluated pair's [`Detour`]:
    /// whether its target is in sight from its start, and the [`route_retreat`] of the
    /// shortest route the planner finds for it (Theta* on its least inflated layer: the
    /// narrowest gaps the robot fits through); `None` where there is no route.
    pub fn detours(&self, cfg: &ExperimentConfig) -> Vec<Vec<Option<Detour>>> {
        self.maps
            .iter()
            .take(cfg.maps.len())
            .map(|(_, env, planner)| {
                let pairs = env.evaluation_pairs();
                let n = cfg.episodes.min(pairs.len());
                let narrowest = planner.layers().last().map(|l| &l.1);
                pairs[..n]
                    .iter()
                    .map(|p| {
                        let target = [p.target.x, p.target.y];
                        let start = [p.start.x, p.start.y];
                        let path = narrowest?.plan(start, target).ok()?;
                        Some(Detour {
                            in_sight: planner.visible(start, target),
                            retreat: route_retreat(&path, target),
                        })
                    })
                    .collect()
            })
            .collect()
    }
}

impl From<&navrl_env::diffdrive::OccupancyGrid> for planner::OccupancyGrid {
    fn from(g: &navrl_env::diffdrive::OccupancyGrid) -> Self {
        Self {
            width: g.width,
            height: g.height,
            resolution: g.resolution,
            origin: [g.origin.x, g.origin.y],
            occupied: g.blocked.clone(),
        }
    }
}

/// Points the observation's target features at `wp` (see the module doc).
pub(crate) fn retarget(
    obs: &mut Obs,
    beams: usize,
    distance: impl Fn(f64) -> f32,
    pose: Pose,
    wp: [f64; 2],
) {
    let (dx, dy) = (wp[0] - pose.x, wp[1] - pose.y);
    let d = dx.hypot(dy);
    let bearing = dy.atan2(dx) - pose.theta;
    obs.features[beams] = distance(d);
    obs.features[beams + 1] = bearing.sin() as f32;
    obs.features[beams + 2] = bearing.cos() as f32;
}

/// Which waypoint the agent drives to (see the module doc): the next one when the robot is
/// within `reach` of the current one or nearer the next, or when it has not come 2 cm nearer
/// the current one for `stall_steps` steps (a recovery behaviour, as in ROS move_base).
#[derive(Debug, Clone)]
pub struct WaypointFollower {
    /// The waypoints, the last one the target.
    pub waypoints: Vec<[f64; 2]>,
    current: usize,
    reach: f64,
    stall_steps: usize,
    /// The nearest the robot has come to the current waypoint.
    best: f64,
    /// Steps since it last came 2 cm nearer.
    stalled: usize,
}

impl WaypointFollower {
    /// Starts at the first waypoint.
    pub fn new(waypoints: Vec<[f64; 2]>, cfg: &super::PlannerConfig) -> Self {
        Self {
            waypoints,
            current: 0,
            reach: cfg.reach,
            stall_steps: cfg.stall_steps,
            best: f64::INFINITY,
            stalled: 0,
        }
    }

    /// The waypoint driven to now (`None` without waypoints).
    pub fn current(&self) -> Option<[f64; 2]> {
        self.waypoints.get(self.current).copied()
    }

    /// The route still to drive from `p`: to the current waypoint, then along the rest.
    pub fn remaining(&self, p: [f64; 2]) -> f64 {
        let wp = &self.waypoints;
        let Some(cur) = wp.get(self.current) else {
            return 0.0;
        };
        let along: f64 = wp[self.current..]
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        (cur[0] - p[0]).hypot(cur[1] - p[1]) + along
    }

    /// The waypoint to drive to from position `p` (call once per step). Panics without
    /// waypoints.
    pub fn update(&mut self, p: [f64; 2]) -> [f64; 2] {
        self.update_seeing(p, |_, _| true)
    }

    /// [`WaypointFollower::update`], switching to a waypoint only when `visible(p, it)`
    /// ([`LayeredPlanner::visible`]): a robot knocked into the next corridor does not take the
    /// waypoints beyond the wall, which are nearer by straight line, as its next ones, and a
    /// robot at a corner keeps the corner's waypoint until it sees round it, or stands within
    /// half the reach of it.
    pub fn update_seeing(
        &mut self,
        p: [f64; 2],
        visible: impl Fn([f64; 2], [f64; 2]) -> bool,
    ) -> [f64; 2] {
        let wp = &self.waypoints;
        let dist = |w: [f64; 2]| (w[0] - p[0]).hypot(w[1] - p[1]);
        let before = self.current;
        // Within half the reach the waypoint is passed whether or not the next is in sight
        // (the robot stands on it; route training needs it, see `routes`).
        while self.current + 1 < wp.len()
            && (dist(wp[self.current]) < 0.5 * self.reach
                || ((dist(wp[self.current]) < self.reach
                    || dist(wp[self.current + 1]) <= dist(wp[self.current]))
                    && visible(p, wp[self.current + 1])))
        {
            self.current += 1;
        }
        let d = dist(wp[self.current]);
        if self.current != before || d < self.best - 0.02 {
            (self.best, self.stalled) = (d, 0);
        } else {
            self.stalled += 1;
            if self.stall_steps > 0
                && self.stalled >= self.stall_steps
                && self.current + 1 < wp.len()
            {
                self.current += 1;
                (self.best, self.stalled) = (dist(wp[self.current]), 0);
            }
        }
        wp[self.current]
    }
}

/// The recovery's wheel command: full reverse, or turning in place (left) when the laser
/// sees an obstacle within 0.25 m of the robot's centre in the rear 60 degrees.
pub(crate) fn back_out(env: &DiffDrive, max_wheel: f64) -> navrl_env::Action {
    let behind = env
        .beam_angles()
        .iter()
        .zip(env.ranges())
        .filter(|(a, _)| {
            navrl_env::diffdrive::geometry::wrap_angle(**a - std::f64::consts::PI).abs() < 0.53
        })
        .map(|(_, r)| *r)
        .fold(f64::INFINITY, f64::min);
    let w = max_wheel as f32;
    navrl_env::Action::Continuous(if behind < 0.25 {
        vec![-w, w]
    } else {
        vec![-w, -w]
    })
}

/// Runs stored pair `i` of `env` greedily; returns the trace (with its replay when `record`)
/// and whether a plan was used.
pub fn run_pair(
    env: &mut DiffDrive,
    planner: Option<&LayeredPlanner>,
    agent: &mut Ddpg,
    i: usize,
    cfg: &ExperimentConfig,
    record: bool,
) -> (Trace, bool) {
    let spec = env.evaluation_pairs()[i];
    let (mut obs, info) = env.reset_to(&spec);
    let mut rec: Option<Vec<ReplayStep>> = record.then(|| {
        vec![ReplayStep {
            pose: env.pose(),
            action: None,
            reward: 0.0,
            automata: Vec::new(),
            labels: info.labels,
            snapshot: env.snapshot(),
        }]
    });
    let mut ret = 0.0;
    let beams = cfg.environment.laser.beams;
    let waypoints = planner
        .and_then(|p| {
            p.plan([spec.start.x, spec.start.y], [spec.target.x, spec.target.y])
                .ok()
        })
        .map(|(path, _)| planner::waypoints(&path, cfg.planner.spacing))
        .unwrap_or_default();
    let planned = !waypoints.is_empty();
    let mut follower = WaypointFollower::new(waypoints, &cfg.planner);
    let mut poses = vec![env.pose()];
    let mut length = 0.0;
    let mut outcome = Outcome::Timeout;
    let mut steps = 0;
    // Recovery state: the shortest remaining route so far, steps since it last shrank by
    // 5 cm, and the back-out steps left.
    let (mut best_left, mut no_progress, mut backing, mut recoveries) = (f64::INFINITY, 0, 0, 0);
    let mut shielded = 0;
    // The path tracker driving now, and the commands it gave.
    let (mut tracker, mut tracked): (Option<PathTracker>, usize) = (None, 0);
    let pc = &cfg.planner;
    for _ in 0..cfg.eval_steps() {
        if planned && backing == 0 {
            let p = env.pose();
            let left = follower.remaining([p.x, p.y]);
            if left < best_left - 0.05 {
                (best_left, no_progress) = (left, 0);
            } else {
                no_progress += 1;
            }
            if pc.replan_steps > 0 && no_progress >= pc.replan_steps && pc.backup_steps > 0 {
                backing = pc.backup_steps;
                recoveries += 1;
            }
        }
        let action = if backing > 0 {
            backing -= 1;
            let a = back_out(env, cfg.environment.robot.max_wheel_speed);
            if backing == 0 {
                // Plan again from here; keep the old route if there is none.
                let p = env.pose();
                if let Some((path, _)) =
                    planner.and_then(|pl| pl.plan([p.x, p.y], [spec.target.x, spec.target.y]).ok())
                {
                    follower =
                        WaypointFollower::new(planner::waypoints(&path, pc.spacing), &cfg.planner);
                    // The learned controller has stalled `tracker_after` times: the tracker
                    // drives the start of the new route and its narrow stretches.
                    tracker = planner.and_then(|pl| {
                        PathTracker::after_recoveries(&path, recoveries, pc, |x| pl.clearance(x))
                    });
                }
                (best_left, no_progress) = (f64::INFINITY, 0);
            }
            a
        } else {
            // The tracker's command while it drives, else the agent's.
            let tracked_action = if planned {
                let p = env.pose();
                let w = match planner {
                    Some(pl) => follower.update_seeing([p.x, p.y], |a, b| pl.visible(a, b)),
                    None => follower.update([p.x, p.y]),
                };
                retarget(&mut obs, beams, |d| env.distance_feature(d), p, w);
                take_over(&mut tracker, &cfg.environment.robot, p, &mut tracked)
            } else {
                None
            };
            tracked_action.unwrap_or_else(|| agent.act(&obs, false))
        };
        // The collision shield, the back-out's commands included.
        let action = if pc.shield && planned {
            let w = follower.current().unwrap_or([spec.target.x, spec.target.y]);
            let guard = LaserGuard::new(env, pc.shield_margin);
            let (a, replaced) = Shield::default().apply(env, action, w, |x| guard.blocks(x));
            shielded += usize::from(replaced);
            a
        } else {
            action
        };
        let step = env.step(&action);
        steps += 1;
        ret += step.reward;
        if let Some(r) = &mut rec {
            r.push(ReplayStep {
                pose: env.pose(),
                action: Some(action),
                reward: step.reward,
                automata: Vec::new(),
                labels: step.info.labels,
                snapshot: env.snapshot(),
            });
        }
        let p = env.pose();
        let last = poses.last().copied().unwrap_or(p);
        length += (p.x - last.x).hypot(p.y - last.y);
        poses.push(p);
        if step.terminated {
            outcome = if step.info.success == Some(true) {
                Outcome::Success
            } else if step.info.labels.contains(COLLISION) {
                Outcome::Collision
            } else {
                Outcome::Timeout
            };
            break;
        }
        obs = step.obs;
    }
    let replay = rec.map(|steps| EpisodeReplay {
        scene: env.scene().unwrap_or_default(),
        propositions: env.propositions(),
        steps,
        ret,
        success: Some(outcome == Outcome::Success),
        seed: None,
    });
    let closest = poses
        .iter()
        .map(|p| (p.x - spec.target.x).hypot(p.y - spec.target.y))
        .fold(f64::INFINITY, f64::min);
    (
        Trace {
            outcome,
            closest,
            poses,
            waypoints: follower.waypoints,
            target: spec.target,
            length,
            steps,
            recoveries,
            shielded,
            tracked,
            replay,
        },
        planned,
    )
}

/// Writes `episodes.json` (a JSON array of [`EpisodeReplay`], the format `navrl report`
/// reads) beside an agent's `eval.json`.
pub fn write_episodes_json(path: &Path, replays: &[EpisodeReplay]) -> anyhow::Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    let text = serde_json::to_string(replays)?;
    navrl_agents::checkpoint::write_atomic(path, text.as_bytes())?;
    Ok(())
}

/// Writes `eval.json` for one agent: per map, the rates and means (and the outcomes).
pub fn write_eval_json(
    path: &Path,
    agent: &str,
    t: &Trained,
    results: &[MapResult],
) -> anyhow::Result<()> {
    #[derive(Serialize)]
    struct EvalFile<'a> {
        agent: &'a str,
        seed: u64,
        training_steps: u64,
        training_seconds: f64,
        /// The training map's (first map's) rates, at the top level for scripts.
        success_rate: f64,
        collision_rate: f64,
        timeout_rate: f64,
        maps: &'a [MapResult],
    }
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    let first = &results[0];
    let text = serde_json::to_string_pretty(&EvalFile {
        agent,
        seed: t.seed,
        training_steps: t.agent.steps(),
        training_seconds: t.seconds,
        success_rate: first.success_rate,
        collision_rate: first.collision_rate,
        timeout_rate: first.timeout_rate,
        maps: results,
    })?;
    navrl_agents::checkpoint::write_atomic(path, text.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_route_retreats_by_how_far_it_leads_back_from_the_target() {
        let target = [0.0, 0.0];
        // Straight at the target, or sideways past it and on: never farther than before.
        assert_eq!(route_retreat(&[[3.0, 0.0], [0.0, 0.0]], target), 0.0);
        assert_eq!(route_retreat(&[[2.0, 0.0]], target), 0.0);
        assert_eq!(route_retreat(&[], target), 0.0);
        // Round a wall: from 1 m away out to 3 m away, then in: a retreat of 2 m.
        let round = [[1.0, 0.0], [3.0, 0.0], [3.0, 2.0], [0.0, 0.0]];
        let r = route_retreat(&round, target);
        assert!((r - (13f64.sqrt() - 1.0)).abs() < 1e-9, "{r}");
        // The rise is measured from the lowest point so far, not from the start: in to 0.5 m
        // and back out to 2 m retreats 1.5 m although the start was 3 m away.
        let r = route_retreat(&[[3.0, 0.0], [0.5, 0.0], [2.0, 0.0], [0.0, 0.0]], target);
        assert!((r - 1.5).abs() < 1e-9, "{r}");
    }

    #[test]
    fn a_near_miss_is_measured_beyond_the_target_radius() {
        let mut cfg = ExperimentConfig::default();
        let d = near_miss_distance(&cfg);
        assert!((d - (cfg.environment.task.target_radius + NEAR_MISS_MARGIN)).abs() < 1e-12);
        // A wider target widens the band, so a near miss never falls inside the target.
        cfg.environment.task.target_radius = 0.6;
        assert!((near_miss_distance(&cfg) - 0.9).abs() < 1e-12);
    }

    #[test]
    fn retarget_points_the_features_at_the_waypoint() {
        let mut obs = Obs::features(vec![0.0; 3 + 5]);
        let pose = Pose {
            x: 1.0,
            y: 1.0,
            theta: std::f64::consts::FRAC_PI_2,
        };
        // Waypoint 2 m straight ahead (the robot faces +y).
        let scale = |s: f64| move |d: f64| (d / s).min(1.0) as f32;
        retarget(&mut obs, 3, scale(10.0), pose, [1.0, 3.0]);
        assert!((obs.features[3] - 0.2).abs() < 1e-6);
        assert!(obs.features[4].abs() < 1e-6 && (obs.features[5] - 1.0).abs() < 1e-6);
        // Waypoint to the robot's left (−x in the world): bearing +90°.
        retarget(&mut obs, 3, scale(10.0), pose, [0.0, 1.0]);
        assert!((obs.features[4] - 1.0).abs() < 1e-6 && obs.features[5].abs() < 1e-6);
        // Far away: capped at 1.
        retarget(&mut obs, 3, scale(1.0), pose, [9.0, 9.0]);
        assert_eq!(obs.features[3], 1.0);
    }
}

#[cfg(test)]
mod follower_tests {
    use super::*;

    #[test]
    fn follower_advances_on_reach_on_passing_and_on_stalls() {
        let wps = vec![[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]];
        let cfg = crate::experiment::PlannerConfig {
            reach: 0.3,
            stall_steps: 3,
            ..Default::default()
        };
        let mut f = WaypointFollower::new(wps.clone(), &cfg);
        assert_eq!(f.update([0.0, 0.0]), [1.0, 0.0]);
        // Within reach of the first: the second.
        assert_eq!(f.update([0.8, 0.0]), [2.0, 0.0]);
        // Passed the second without reaching it (1 m to the side): nearer the third.
        assert_eq!(f.update([2.6, 1.0]), [3.0, 0.0]);
        // The last waypoint is kept however long the robot stalls.
        for _ in 0..10 {
            assert_eq!(f.update([2.6, 1.0]), [3.0, 0.0]);
        }
        // Stalling before the first waypoint: the second after 3 steps without progress.
        let mut f = WaypointFollower::new(wps, &cfg);
        assert_eq!(f.update([0.0, 1.0]), [1.0, 0.0]);
        assert_eq!(f.update([0.0, 1.0]), [1.0, 0.0]);
        assert_eq!(f.update([0.0, 1.0]), [1.0, 0.0]);
        assert_eq!(f.update([0.0, 1.0]), [2.0, 0.0]);
        // Without stall recovery it waits.
        let cfg = crate::experiment::PlannerConfig {
            stall_steps: 0,
            ..cfg
        };
        let mut f = WaypointFollower::new(vec![[1.0, 0.0], [2.0, 0.0]], &cfg);
        for _ in 0..10 {
            assert_eq!(f.update([0.0, 1.0]), [1.0, 0.0]);
        }
    }

    #[test]
    fn waypoints_behind_a_wall_are_not_taken() {
        // A 4 m x 4 m room, a wall along y = 2 from x = 0 to 3: the route from (0.5, 1) to
        // (0.5, 3) goes round its end at x = 3.5.
        let res = 0.05;
        let n = 80;
        let mut occupied = vec![false; n * n];
        for i in 0..60 {
            for j in 39..41 {
                occupied[j * n + i] = true;
            }
        }
        let grid = planner::OccupancyGrid {
            width: n,
            height: n,
            resolution: res,
            origin: [0.0, 0.0],
            occupied,
        };
        let pl = LayeredPlanner::new(&grid, &[0.2]);
        assert!(pl.visible([0.5, 1.0], [3.0, 1.0]));
        assert!(
            !pl.visible([0.5, 2.4], [0.5, 1.6]),
            "the wall blocks the view"
        );
        // A route along the wall's lower side, leftwards.
        let wps = vec![[3.0, 1.5], [2.25, 1.5], [1.5, 1.5], [0.75, 1.5]];
        let cfg = crate::experiment::PlannerConfig {
            reach: 0.5,
            stall_steps: 0,
            ..Default::default()
        };
        // The robot was knocked round the wall's end and drives along its upper side: by
        // straight line the next waypoints are nearer, but the wall is between them.
        let mut blind = WaypointFollower::new(wps.clone(), &cfg);
        assert_eq!(
            blind.update([2.25, 2.5]),
            [2.25, 1.5],
            "without sight it jumps ahead"
        );
        let mut f = WaypointFollower::new(wps, &cfg);
        let seen = f.update_seeing([2.25, 2.5], |a, b| pl.visible(a, b));
        assert_eq!(
            seen,
            [3.0, 1.5],
            "the waypoint behind the wall is not taken"
        );
        // Back below the wall the usual rules apply: within reach of the first, the second.
        let next = f.update_seeing([3.0, 1.2], |a, b| pl.visible(a, b));
        assert_eq!(next, [2.25, 1.5]);
    }
}

#[cfg(test)]
mod route_tests {
    use super::*;

    #[test]
    fn stored_pairs_of_the_shipped_maps_have_routes() {
        let mut cfg: ExperimentConfig =
            super::super::parse_config(super::super::DEFAULT_CONFIG, "experiment.toml").unwrap();
        // The first pairs of each map (all 300: `navrl experiment mapless` reports them).
        cfg.episodes = 20;
        cfg.eval_max_steps = Some(500);
        let maps = EvalMaps::load(&cfg).unwrap();
        for r in maps.routes(&cfg) {
            eprintln!("{r:?}");
            assert_eq!(r.no_route, 0, "{r:?}");
            // Stored targets are at least 1.5 m away in a straight line.
            assert!(
                r.mean_length >= 1.5 && r.max_length >= r.mean_length,
                "{r:?}"
            );
            // 500 steps reach 10.5 m at top speed: enough on the 7 m training room.
            if r.map == "train" {
                assert_eq!(r.too_long, 0.0, "{r:?}");
            }
        }
    }
}

#[cfg(test)]
mod tracker_tests {
    use super::*;

    /// The shipped config on one built-in map, and an untrained (seeded) DB-V agent: a
    /// controller that gets nowhere on its own.
    fn untrained_on(map: &str, tracker_after: usize) -> (ExperimentConfig, EvalMaps, Ddpg) {
        let mut cfg: ExperimentConfig =
            super::super::parse_config(super::super::DEFAULT_CONFIG, "experiment.toml").unwrap();
        cfg.maps = vec![map.to_string()];
        cfg.moving_maps = Vec::new();
        cfg.planner.tracker_after = tracker_after;
        let maps = EvalMaps::load(&cfg).unwrap();
        let env = &maps.maps[0].1;
        let agent = Ddpg::new(
            cfg.agent.clone(),
            &env.observation_space(),
            &env.action_space(),
            7,
        )
        .unwrap();
        (cfg, maps, agent)
    }

    #[test]
    fn the_path_tracker_takes_a_stalled_controller_to_the_target_and_is_counted() {
        let run = |tracker_after: usize| {
            let (cfg, mut maps, mut agent) = untrained_on("rooms", tracker_after);
            let (_, env, planner) = &mut maps.maps[0];
            let planner = planner.clone();
            (0..3)
                .map(|i| run_pair(env, Some(&planner), &mut agent, i, &cfg, false).0)
                .collect::<Vec<_>>()
        };
        let without = run(0);
        assert!(without.iter().all(|t| t.tracked == 0));
        assert!(
            without.iter().all(|t| t.outcome != Outcome::Success),
            "an untrained controller reached a target: {:?}",
            without.iter().map(|t| t.outcome).collect::<Vec<_>>()
        );
        let with = run(1);
        for t in &with {
            assert_eq!(t.outcome, Outcome::Success, "{} recoveries", t.recoveries);
            assert!(t.recoveries >= 1 && t.tracked > 0 && t.tracked < t.steps);
        }
    }
}
