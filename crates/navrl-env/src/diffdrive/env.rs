//! [`DiffDrive`]: the mapless-navigation environment, and its [`DiffDriveConfig`].
//!
//! One step: read the wheel command (clip to the speed limit, add actuation noise, ramp by
//! the acceleration limit), cut the control period into sub-steps so that no footprint point
//! moves more than `robot.max_substep` between checks, and for each sub-step advance the
//! movers, integrate the exact arc and test the footprint; on contact the robot stays at the
//! last free pose, its wheels stop, and the episode terminates as a collision. Then the laser
//! scans, labels are computed from the exact (noise-free) ranges, and the reward is paid.
//! Cost: one scan plus `sub-steps × (movers + 1)` footprint queries per step.
//!
//! Determinism: every random draw (starts, targets, movers, laser and actuation noise) comes
//! from one `ChaCha8Rng`, seeded by `reset(Some(seed))`.

use super::InvalidField;
use super::generate::{Curriculum, Kind, generate};
use super::geometry::{Aabb, Circle, Segment, Vec2, wrap_angle};
use super::laser::{Laser, LaserConfig};
use super::map::{Map, MapError};
use super::movers::{Mover, MoverSpec};
use super::regions::Region;
use super::reward::{RewardConfig, StepOutcome};
use super::robot::{Footprint, RobotConfig, integrate, position};
use super::task::{
    EpisodeMode, EpisodeSpec, SampleFailure, TaskConfig, mission_pairs, outside_regions,
    reachable_pairs, sample_episode, sample_episode_where,
};
use super::world::{OccupancyGrid, Primitive, World};
use crate::env::LabelAlphabet;
use crate::replay::{Scene, Snapshot};
use crate::wrappers::TimeLimit;
use crate::{Action, BoxSpace, Env, Info, Labels, Obs, ObsSpace, Pose, Space, Step};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::sync::Arc;

/// Index of the `at_target` proposition.
pub const AT_TARGET: usize = 0;
/// Index of the `collision` proposition.
pub const COLLISION: usize = 1;
/// Index of the `unsafe` proposition.
pub const UNSAFE: usize = 2;
/// Index of the first region's proposition: region `i` of the map is proposition
/// `FIRST_REGION + i`.
pub const FIRST_REGION: usize = 3;

/// The names of [`Info::values`], in order.
pub const VALUE_NAMES: [&str; 5] = [
    "min_range",
    "target_distance",
    "target_angle",
    "linear_velocity",
    "angular_velocity",
];

/// Moving obstacles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MoversConfig {
    /// Whether the map's own `[[moving]]` obstacles move (and exist). Default true.
    pub from_map: bool,
    /// Extra random movers placed at each reset (free space, at least 1 m from the start).
    /// Default 0.
    pub random: usize,
    /// Radius of the random movers, metres. Default 0.15.
    pub radius: f64,
    /// Speed of the random movers, m/s (headings are uniform). Default 0.1.
    pub speed: f64,
    /// When set, each random mover's speed is drawn uniformly from `[speed, speed_max]`
    /// (pedestrians: 0.3–1.0 m/s). Default none.
    pub speed_max: Option<f64>,
    /// Multiplies every mover's speed (the map's too); 0 freezes them. Default 1.
    pub speed_scale: f64,
    /// The movers give way: one about to touch the robot bounces off it as off a wall
    /// (pedestrians who see the robot), so that a collision is always the robot driving into
    /// a mover. Default false: the movers do not see the robot and run into it.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub give_way: bool,
}

impl Default for MoversConfig {
    fn default() -> Self {
        Self {
            from_map: true,
            random: 0,
            radius: 0.15,
            speed: 0.1,
            speed_max: None,
            speed_scale: 1.0,
            give_way: false,
        }
    }
}

/// Everything that defines a [`DiffDrive`] environment. In a run's TOML it is the
/// `[environment]` section, with `[environment.robot]`, `[environment.laser]`,
/// `[environment.task]`, `[environment.reward]` and `[environment.movers]` tables; every
/// field may be left out for its default.
///
/// ```
/// use navrl_env::diffdrive::DiffDriveConfig;
/// let cfg: DiffDriveConfig = toml::from_str(r#"
///     map = "rooms"
///     [laser]
///     beams = 360
///     [reward]
///     kind = "db"
/// "#).unwrap();
/// assert_eq!(cfg.laser.beams, 360);
/// assert_eq!(cfg.robot.wheel_radius, 0.033);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DiffDriveConfig {
    /// A built-in map name (`train`, `corridors`, `clutter`, `utraps`, `rooms`) or a path to
    /// a ROS `.yaml` or vector `.toml` map. Default `"train"`.
    pub map: String,
    /// The robot (TurtleBot3 Burger by default).
    pub robot: RobotConfig,
    /// The laser (24 beams over 360°, 0.12–3.5 m, σ = 0.01 m by default).
    pub laser: LaserConfig,
    /// Start/target sampling, success radius, `d_safe`.
    pub task: TaskConfig,
    /// The reward function and its constants (DB-V by default).
    pub reward: RewardConfig,
    /// Moving obstacles (only the map's own by default; the built-ins declare none).
    pub movers: MoversConfig,
    /// The step limit [`DiffDrive::with_time_limit`] applies (the environment itself never
    /// truncates). Default 1000 (100 s at the default 0.1 s period).
    pub max_steps: usize,
    /// More maps to train on besides `map` (names, files or folders, as `map`). Default none.
    pub maps: Vec<String>,
    /// Training on many worlds: when `map` is a generator (`"generated:KIND"`, no seed), a
    /// folder of maps, or `maps` is not empty, random-mode resets move to another world every
    /// this many episodes (a fresh generated one, or one of the pool drawn uniformly), seeded
    /// by the reset seed. Default 10.
    pub regenerate_every: usize,
    /// Curriculum for generated worlds: the generator's difficulty (narrowest gap 1.0 m down
    /// to 0.45 m, largest side 6 m up to 15 m) rises linearly from `curriculum_start` to 1
    /// over this many episodes; 0 turns it off (full difficulty throughout). Default 0.
    pub curriculum_episodes: u64,
    /// The difficulty the curriculum starts at, in `[0, 1]`. Default 0.3.
    pub curriculum_start: f64,
    /// `"continuous"` (the wheel speeds, `Box(2)`) or `"discrete"` (five wheel commands,
    /// `Discrete(5)`, for DQN; see [`super::commands`]). Applied by the runner's environment
    /// stack. Default continuous.
    pub commands: super::commands::Commands,
    /// Frame stacking (memory as an option): the observation holds the last `frame_stack`
    /// laser scans. The newest stays in front, where a single scan is, and the `k − 1` older
    /// ones follow the wheel speeds, newest first, so every other feature keeps its index; at
    /// reset the history is filled with the first scan (zeros would read as walls touching
    /// the robot). 1 to 16. Default 1 (no memory).
    pub frame_stack: usize,
    /// Odometry memory (memory as an option, over tens of seconds): for each lag `k` (control
    /// steps, increasing, 1 to [`MAX_TRAIL_LAG`], at most [`MAX_TRAIL`] lags) the observation
    /// holds where the robot was `k` steps ago, in its own frame (forward, left), divided by
    /// the farthest it can drive in `k` steps (`k · control_period · max_linear_speed`), so
    /// every feature lies in `[-1, 1]`. Before `k` steps have passed the start stands in. The
    /// pairs follow every other feature (after the scan history). Default empty (no trail).
    pub trail: Vec<usize>,
}

impl Default for DiffDriveConfig {
    fn default() -> Self {
        Self {
            map: "train".to_string(),
            robot: RobotConfig::default(),
            laser: LaserConfig::default(),
            task: TaskConfig::default(),
            reward: RewardConfig::default(),
            movers: MoversConfig::default(),
            max_steps: 1000,
            maps: Vec::new(),
            regenerate_every: 10,
            curriculum_episodes: 0,
            curriculum_start: 0.3,
            commands: super::commands::Commands::Continuous,
            frame_stack: 1,
            trail: Vec::new(),
        }
    }
}

impl DiffDriveConfig {
    /// Checks every constant; the error names the field.
    pub fn validate(&self) -> Result<(), InvalidField> {
        self.robot.validate()?;
        self.laser.validate()?;
        self.task.validate()?;
        self.reward.validate()?;
        let m = &self.movers;
        for (name, v) in [
            ("radius", m.radius),
            ("speed", m.speed),
            ("speed_scale", m.speed_scale),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(InvalidField::new(
                    format!("movers.{name}"),
                    format!("must be zero or positive, got {v}"),
                ));
            }
        }
        if let Some(hi) = m.speed_max
            && !(hi.is_finite() && hi >= m.speed)
        {
            return Err(InvalidField::new(
                "movers.speed_max",
                format!("must be at least movers.speed ({}), got {hi}", m.speed),
            ));
        }
        if m.random > 0 && m.radius <= 0.0 {
            return Err(InvalidField::new(
                "movers.radius",
                "must be positive when movers.random > 0",
            ));
        }
        if self.max_steps == 0 {
            return Err(InvalidField::new("max_steps", "must be at least 1"));
        }
        if self.regenerate_every == 0 {
            return Err(InvalidField::new("regenerate_every", "must be at least 1"));
        }
        if !(1..=MAX_FRAME_STACK).contains(&self.frame_stack) {
            return Err(InvalidField::new(
                "frame_stack",
                format!("must be 1 to {MAX_FRAME_STACK}, got {}", self.frame_stack),
            ));
        }
        if self.trail.len() > MAX_TRAIL {
            return Err(InvalidField::new(
                "trail",
                format!("at most {MAX_TRAIL} lags, got {}", self.trail.len()),
            ));
        }
        let mut prev = 0;
        for &k in &self.trail {
            if k <= prev || k > MAX_TRAIL_LAG {
                return Err(InvalidField::new(
                    "trail",
                    format!(
                        "lags must increase, each 1 to {MAX_TRAIL_LAG} control steps, got {:?}",
                        self.trail
                    ),
                ));
            }
            prev = k;
        }
        if !(0.0..=1.0).contains(&self.curriculum_start) {
            return Err(InvalidField::new(
                "curriculum_start",
                format!("must be in [0, 1], got {}", self.curriculum_start),
            ));
        }
        Ok(())
    }
}

/// Why a [`DiffDrive`] could not be built.
#[derive(Debug)]
pub struct DiffDriveError {
    kind: ErrorKind,
}

#[derive(Debug)]
enum ErrorKind {
    Config(String),
    Map(MapError),
    NoFreeSpace(String),
}

impl fmt::Display for DiffDriveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            ErrorKind::Config(m) => write!(f, "diffdrive config: {m}"),
            ErrorKind::Map(e) => write!(f, "{e}"),
            ErrorKind::NoFreeSpace(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for DiffDriveError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            ErrorKind::Map(e) => Some(e),
            _ => None,
        }
    }
}

impl From<MapError> for DiffDriveError {
    fn from(e: MapError) -> Self {
        Self {
            kind: ErrorKind::Map(e),
        }
    }
}

/// The mapless-navigation environment: a TurtleBot3 Burger with a laser on a 2D map,
/// driving to a target it knows only by distance and bearing.
///
/// - **Action**: `Box(2)`, the left and right wheel angular velocities in rad/s within
///   ±`robot.max_wheel_speed` (values outside are clipped, non-finite ones read as 0).
/// - **Observation**: `beams + 5` features, all in `[0, 1]` or `[-1, 1]`: each range divided
///   by `range_max`; the target distance divided by `task.distance_scale` (capped at 1,
///   [`DiffDrive::distance_feature`]); the
///   sine and cosine of the target's bearing relative to the heading; the two applied wheel
///   speeds divided by `max_wheel_speed`; with `frame_stack = k > 1`, the `k − 1` previous
///   scans after those (`k·beams + 5` features); then two per `trail` lag (where the robot
///   was, [`DiffDriveConfig::trail`]).
/// - **Labels**: `at_target`, `collision`, `unsafe` (exact minimum range below `d_safe`).
/// - **Termination**: at the target or on a collision. The environment never truncates; wrap
///   it with [`DiffDrive::with_time_limit`].
/// - **Info**: `pose`, `labels`, `success` (at the target), and [`VALUE_NAMES`] in `values`.
///
/// `step` panics on a discrete action or one without exactly two values: that is a
/// programming error in the caller, not user input.
///
/// ```
/// use navrl_env::diffdrive::{DiffDrive, DiffDriveConfig};
/// use navrl_env::{Action, Env};
/// let mut env = DiffDrive::new(DiffDriveConfig::default()).unwrap();
/// let (obs, _) = env.reset(Some(1));
/// assert_eq!(obs.features.len(), 24 + 5);
/// let step = env.step(&Action::Continuous(vec![6.39, 6.39]));
/// assert!(step.info.pose.is_some());
/// ```
#[derive(Clone, Debug)]
pub struct DiffDrive {
    config: DiffDriveConfig,
    map: Arc<Map>,
    eval_pairs: Arc<Vec<EpisodeSpec>>,
    laser: Laser,
    rng: ChaCha8Rng,
    pose: Pose,
    /// Applied wheel speeds `[left, right]`, rad/s.
    wheels: [f64; 2],
    target: Vec2,
    movers: Vec<Mover>,
    /// The movers' discs, refreshed after they move (the laser's input).
    mover_discs: Vec<Circle>,
    /// Exact ranges (labels and rewards use these).
    exact: Vec<f64>,
    /// Ranges as observed (with noise).
    ranges: Vec<f64>,
    /// The `frame_stack − 1` previous observed scans, divided by `range_max`, newest first
    /// (empty without frame stacking).
    history: Vec<f32>,
    /// The positions of the last `max(trail)` steps, a ring ([`DiffDriveConfig::trail`]; empty
    /// without a trail), and the slot the next one goes to.
    trail: Vec<Vec2>,
    trail_head: usize,
    noise: bool,
    eval_cursor: usize,
    /// The last step's outcome (for labels at reset: all false).
    last: Option<StepOutcome>,
    /// The least distance to the target since the episode began or the target moved.
    closest: f64,
    actuation: Option<Normal<f64>>,
    /// Mission mode (see [`DiffDrive::with_mission`]): no target, regions observed instead.
    mission: bool,
    /// Where random-mode resets take their worlds from.
    worlds: Worlds,
    /// Random-mode resets since the last seeded one (the world switches every
    /// `regenerate_every`).
    episodes: u64,
}

/// The worlds a [`DiffDrive`] trains on.
#[derive(Clone, Debug)]
enum Worlds {
    /// One map.
    Fixed,
    /// Several maps with their evaluation pairs, one drawn per switch.
    Pool(Arc<Vec<PoolEntry>>),
    /// A fresh generated world per switch.
    Generator(Kind),
}

/// A map of a training pool with its evaluation pairs.
type PoolEntry = (Arc<Map>, Arc<Vec<EpisodeSpec>>);

/// How many stored pairs a world generated during training keeps (resets draw random
/// episodes; the pairs serve only as a fallback and for evaluation-mode resets).
const TRAINING_WORLD_PAIRS: usize = 10;

/// The largest [`DiffDriveConfig::frame_stack`].
pub const MAX_FRAME_STACK: usize = 16;

/// The most lags [`DiffDriveConfig::trail`] may hold.
pub const MAX_TRAIL: usize = 16;

/// The longest lag of [`DiffDriveConfig::trail`], in control steps.
pub const MAX_TRAIL_LAG: usize = 100_000;

/// The map files of a folder (`.yaml`, `.yml`, `.toml`), sorted; `None` if `p` is no folder.
fn folder_maps(p: &str) -> Option<Result<Vec<String>, MapError>> {
    let path = std::path::Path::new(p);
    if !path.is_dir() {
        return None;
    }
    let err = |m: String| MapError::new(p, None, m);
    let read = match std::fs::read_dir(path) {
        Ok(r) => r,
        Err(e) => return Some(Err(err(format!("cannot list the folder: {e}")))),
    };
    let mut files: Vec<String> = read
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|f| {
            f.extension()
                .is_some_and(|e| matches!(e.to_string_lossy().as_ref(), "yaml" | "yml" | "toml"))
        })
        .map(|f| f.to_string_lossy().into_owned())
        .collect();
    files.sort();
    if files.is_empty() {
        return Some(Err(err(
            "the folder holds no .yaml, .yml or .toml map".into()
        )));
    }
    Some(Ok(files))
}

/// The evaluation pairs of `map`: its stored ones, else reachable ones drawn as they were.
fn pairs_of(map: &Map) -> Result<Vec<EpisodeSpec>, SampleFailure> {
    match &map.stored_pairs {
        Some(p) if !p.is_empty() => Ok(p.clone()),
        // A map without stored pairs gets reachable ones, drawn as the stored ones were.
        _ => reachable_pairs(
            &map.world,
            &TaskConfig::default(),
            super::task::EVAL_PAIRS,
            super::task::EVAL_SEED,
        ),
    }
}

impl DiffDrive {
    /// Builds the environment, loading the map named by `config.map` (and `config.maps`).
    ///
    /// A generator (`generated:KIND`) starts on `generated:KIND:0`; a folder or a list starts
    /// on its first map. Random-mode resets then switch worlds (see
    /// [`DiffDriveConfig::regenerate_every`]); evaluation-mode resets keep the world.
    pub fn new(config: DiffDriveConfig) -> Result<Self, DiffDriveError> {
        config.validate().map_err(|m| DiffDriveError {
            kind: ErrorKind::Config(m.to_string()),
        })?;
        let generator = match super::generate::parse_spec(&config.map) {
            Some(Ok((kind, None))) => Some(kind),
            Some(Err(m)) => return Err(MapError::new(&config.map, None, m).into()),
            _ => None,
        };
        let mut names = Vec::new();
        for entry in std::iter::once(&config.map).chain(&config.maps) {
            match folder_maps(entry) {
                Some(files) => names.extend(files?),
                None => names.push(entry.clone()),
            }
        }
        let first = Map::resolve(&names[0])?;
        let mut env = Self::from_map(Arc::new(first), config)?;
        if let Some(kind) = generator {
            env.worlds = Worlds::Generator(kind);
        } else if names.len() > 1 {
            let mut pool = vec![(env.map.clone(), env.eval_pairs.clone())];
            for n in &names[1..] {
                let m = Map::resolve(n)?;
                let p = pairs_of(&m).map_err(|_| DiffDriveError {
                    kind: ErrorKind::NoFreeSpace(format!(
                        "{}: no reachable start/target pairs",
                        m.source
                    )),
                })?;
                pool.push((Arc::new(m), Arc::new(p)));
            }
            env.worlds = Worlds::Pool(Arc::new(pool));
        }
        Ok(env)
    }

    /// Moves to the next training world (a generated one, or one of the pool).
    fn next_world(&mut self) {
        match &self.worlds {
            Worlds::Fixed => {}
            Worlds::Pool(pool) => {
                let (m, p) = &pool[self.rng.random_range(0..pool.len())];
                self.map = m.clone();
                self.eval_pairs = p.clone();
            }
            Worlds::Generator(kind) => {
                let kind = *kind;
                let seed: u64 = self.rng.random();
                let difficulty = Curriculum {
                    start: self.config.curriculum_start,
                    episodes: self.config.curriculum_episodes,
                }
                .difficulty(self.episodes);
                // A draw that fails (it retries internally) keeps the current world.
                if let Ok(g) = generate(kind, seed, difficulty, TRAINING_WORLD_PAIRS, "training")
                    && let Some(p) = g.map.stored_pairs.clone()
                {
                    self.eval_pairs = Arc::new(p);
                    self.map = Arc::new(g.map);
                }
            }
        }
        self.eval_cursor = 0;
    }

    /// Whether resets switch among several worlds.
    pub fn has_many_worlds(&self) -> bool {
        !matches!(self.worlds, Worlds::Fixed)
    }

    /// Builds the environment on an already loaded map (`config.map` is then only a label).
    /// Maps are shared, so many environments on one map cost one copy.
    pub fn from_map(map: Arc<Map>, config: DiffDriveConfig) -> Result<Self, DiffDriveError> {
        config.validate().map_err(|m| DiffDriveError {
            kind: ErrorKind::Config(m.to_string()),
        })?;
        let no_space = |what: SampleFailure, task: &TaskConfig| {
            let m = match what {
                SampleFailure::Start => format!(
                    "{}: no free space for a start: no point with {} m clearance \
                     (task.start_clearance) found in {} draws",
                    map.source,
                    task.start_clearance,
                    super::task::MAX_TRIES
                ),
                SampleFailure::Target => format!(
                    "{}: no free space for a target: no point with {} m clearance \
                     (task.target_clearance) at least {} m (task.min_distance) from a start",
                    map.source, task.target_clearance, task.min_distance
                ),
            };
            DiffDriveError {
                kind: ErrorKind::NoFreeSpace(m),
            }
        };
        // One trial episode proves the map has room for this task.
        let mut trial = ChaCha8Rng::seed_from_u64(0);
        sample_episode(&map.world, &config.task, &[], &mut trial)
            .map_err(|w| no_space(w, &config.task))?;
        let eval_pairs = pairs_of(&map).map_err(|w| no_space(w, &TaskConfig::default()))?;
        let laser = Laser::new(config.laser.clone());
        let actuation = (config.robot.actuation_noise > 0.0)
            .then(|| Normal::new(0.0, config.robot.actuation_noise).unwrap());
        let mut env = Self {
            laser,
            rng: ChaCha8Rng::seed_from_u64(0),
            pose: Pose::default(),
            wheels: [0.0; 2],
            target: Vec2::default(),
            movers: Vec::new(),
            mover_discs: Vec::new(),
            exact: Vec::with_capacity(config.laser.beams),
            ranges: Vec::with_capacity(config.laser.beams),
            history: vec![0.0; (config.frame_stack.max(1) - 1) * config.laser.beams],
            trail: vec![Vec2::default(); config.trail.last().copied().unwrap_or(0)],
            trail_head: 0,
            noise: true,
            eval_cursor: 0,
            last: None,
            closest: f64::INFINITY,
            actuation,
            mission: false,
            worlds: Worlds::Fixed,
            episodes: 0,
            eval_pairs: Arc::new(eval_pairs),
            map,
            config,
        };
        let first = env.eval_pairs[0];
        env.place(&first);
        Ok(env)
    }

    /// The environment with its configured step limit (`config.max_steps`).
    pub fn with_time_limit(self) -> TimeLimit<Self> {
        let n = self.config.max_steps;
        TimeLimit::new(self, n)
    }

    /// Mission mode, for temporal goals over the map's regions (see [`super::mission`]): the
    /// episode has no target point, so `at_target` never holds and reaching the sampled
    /// target neither ends the episode nor pays; the observation's three target features
    /// are replaced by three per region (distance, sine and cosine of the bearing; see
    /// [`super::mission::region_features`]), and the reward keeps only the terms that do
    /// not depend on a target (collision, DB-V's speed and unsafe terms, `r_step`).
    ///
    /// Every episode starts outside every region, farther from each than the robot's
    /// (bounding) radius, so no step-0 label can satisfy or violate the mission: random
    /// resets draw such starts, and stored evaluation episodes whose start lies in or near a
    /// region get a replacement drawn from a fixed seed ([`super::task::mission_pairs`]; the
    /// others are unchanged). An error if the map declares no regions, or has no free start
    /// outside them (the message names the map).
    pub fn with_mission(mut self) -> Result<Self, DiffDriveError> {
        if self.map.regions.is_empty() {
            return Err(DiffDriveError {
                kind: ErrorKind::Config(format!(
                    "{}: the map declares no regions ([[regions]], or a STEM.regions.toml \
                     beside a ROS map), so it cannot carry a mission",
                    self.map.source
                )),
            });
        }
        let berth = self.config.robot.footprint.bounding_radius();
        let no_start = |map: &Map, task: &TaskConfig| DiffDriveError {
            kind: ErrorKind::NoFreeSpace(format!(
                "{}: no free start outside the map's regions: no point with {} m clearance \
                 (task.start_clearance) farther than the robot's radius ({berth} m) from every \
                 region found in {} draws; a mission starts outside every region, so shrink \
                 or move the regions",
                map.source,
                task.start_clearance,
                super::task::MAX_TRIES
            )),
        };
        // One trial episode proves random resets can start outside the regions.
        let regions = &self.map.regions;
        let mut trial = ChaCha8Rng::seed_from_u64(0);
        match sample_episode_where(
            &self.map.world,
            &self.config.task,
            &[],
            |p| outside_regions(regions, p, berth),
            &mut trial,
        ) {
            Ok(_) => {}
            Err(SampleFailure::Start) => return Err(no_start(&self.map, &self.config.task)),
            Err(SampleFailure::Target) => {
                return Err(DiffDriveError {
                    kind: ErrorKind::NoFreeSpace(format!(
                        "{}: no free space for a target: no point with {} m clearance \
                         (task.target_clearance) at least {} m (task.min_distance) from a \
                         start outside the map's regions",
                        self.map.source,
                        self.config.task.target_clearance,
                        self.config.task.min_distance
                    )),
                });
            }
        }
        // Stored episodes (drawn with the default task constants) as mission starts.
        let stored = TaskConfig::default();
        let convert = |map: &Map, pairs: &[EpisodeSpec]| {
            mission_pairs(&map.world, &map.regions, pairs, &stored, berth)
                .map(Arc::new)
                .ok_or_else(|| no_start(map, &stored))
        };
        self.eval_pairs = convert(&self.map, &self.eval_pairs)?;
        if let Worlds::Pool(pool) = &self.worlds {
            let converted = pool
                .iter()
                .map(|(m, p)| Ok((m.clone(), convert(m, p)?)))
                .collect::<Result<Vec<PoolEntry>, DiffDriveError>>()?;
            self.worlds = Worlds::Pool(Arc::new(converted));
        }
        self.mission = true;
        self.eval_cursor = 0;
        let first = self.eval_pairs[0];
        self.place(&first);
        Ok(self)
    }

    /// Whether the environment is in mission mode.
    pub fn is_mission(&self) -> bool {
        self.mission
    }

    /// The configuration.
    pub fn config(&self) -> &DiffDriveConfig {
        &self.config
    }

    /// The map.
    pub fn map(&self) -> &Arc<Map> {
        &self.map
    }

    /// The static world.
    pub fn world(&self) -> &World {
        &self.map.world
    }

    /// An occupancy grid of the static world for a planner (see [`World::occupancy_grid`]).
    pub fn occupancy_grid(&self, resolution: f64, inflation: f64) -> OccupancyGrid {
        self.map.world.occupancy_grid(resolution, inflation)
    }

    /// The robot's pose.
    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// Moves the target (e.g. to a planner's next waypoint) without resetting the episode.
    /// The next step's progress reward is measured toward the new target, and a target that
    /// moved restarts [`Progress::Record`](super::reward::Progress::Record)'s closest distance
    /// (setting the same target again keeps it).
    pub fn set_target(&mut self, target: Vec2) {
        if target != self.target {
            self.target = target;
            self.closest = (target - position(&self.pose)).norm();
        }
    }

    /// The target.
    pub fn target(&self) -> Vec2 {
        self.target
    }

    /// The applied wheel speeds `[left, right]`, rad/s.
    pub fn wheel_speeds(&self) -> [f64; 2] {
        self.wheels
    }

    /// The last scan as observed (metres, noise included), one per beam.
    pub fn ranges(&self) -> &[f64] {
        &self.ranges
    }

    /// The beam angles relative to the heading (radians).
    pub fn beam_angles(&self) -> &[f64] {
        self.laser.angles()
    }

    /// The moving obstacles now.
    pub fn movers(&self) -> &[Circle] {
        &self.mover_discs
    }

    /// The map's evaluation pairs ([`super::task::EVAL_PAIRS`] of them).
    pub fn evaluation_pairs(&self) -> &[EpisodeSpec] {
        &self.eval_pairs
    }

    /// Turns laser and actuation noise on or off (off for noise-free evaluation).
    pub fn set_noise(&mut self, on: bool) {
        self.noise = on;
    }

    /// Starts an episode at a given start and target (e.g. one of
    /// [`DiffDrive::evaluation_pairs`]). Moving obstacles are placed from the generator's
    /// current state.
    pub fn reset_to(&mut self, spec: &EpisodeSpec) -> (Obs, Info) {
        self.place(spec);
        (self.observe(), self.info())
    }

    fn place(&mut self, spec: &EpisodeSpec) {
        let start = position(&spec.start);
        self.pose = spec.start;
        self.target = spec.target;
        self.closest = (spec.target - start).norm();
        self.wheels = [0.0; 2];
        self.last = None;
        self.trail.fill(start);
        self.trail_head = 0;
        self.place_movers();
        self.scan();
        let beams = self.ranges.len();
        if !self.history.is_empty() && beams > 0 {
            let range_max = self.config.laser.range_max;
            for chunk in self.history.chunks_exact_mut(beams) {
                normalised_scan(&self.ranges, range_max, chunk);
            }
        }
    }

    fn place_movers(&mut self) {
        let mc = &self.config.movers;
        self.movers.clear();
        if mc.from_map {
            for s in &self.map.movers {
                let mut m = Mover::from_spec(s);
                m.velocity = m.velocity * mc.speed_scale;
                self.movers.push(m);
            }
        }
        let start = position(&self.pose);
        for _ in 0..mc.random {
            let (target, r) = (self.target, mc.radius);
            let keep_off = 1.0 + r;
            let p = super::task::sample_free(&self.map.world, r + 0.05, &mut self.rng, |p| {
                (p - start).norm() >= keep_off && (p - target).norm() >= r + 0.3
            });
            let heading = self
                .rng
                .random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let speed = match mc.speed_max {
                Some(hi) if hi > mc.speed => self.rng.random_range(mc.speed..hi),
                _ => mc.speed,
            };
            if let Some(p) = p {
                self.movers.push(Mover::from_spec(&MoverSpec {
                    center: [p.x, p.y],
                    radius: r,
                    velocity: [
                        speed * mc.speed_scale * heading.cos(),
                        speed * mc.speed_scale * heading.sin(),
                    ],
                }));
            }
        }
        self.refresh_discs();
    }

    fn refresh_discs(&mut self) {
        self.mover_discs.clear();
        self.mover_discs.extend(self.movers.iter().map(|m| m.disc));
    }

    fn scan(&mut self) {
        let rng = if self.noise {
            Some(&mut self.rng)
        } else {
            None
        };
        self.laser.scan(
            &self.map.world,
            &self.mover_discs,
            position(&self.pose),
            self.pose.theta,
            rng,
            &mut self.exact,
            &mut self.ranges,
        );
    }

    /// Whether the footprint at `pose` overlaps the world or a mover.
    fn collides(&self, pose: &Pose) -> bool {
        let p = position(pose);
        match self.config.robot.footprint {
            Footprint::Circle { radius } => {
                self.map.world.disc_collides(p, radius)
                    || self
                        .mover_discs
                        .iter()
                        .any(|m| (p - m.center).norm() < radius + m.radius)
            }
            Footprint::Box { length, width } => {
                let half = Vec2::new(length / 2.0, width / 2.0);
                let local = Aabb {
                    min: -half,
                    max: half,
                };
                let to_local = |q: Vec2| (q - p).rotated(-pose.theta);
                let circle_hit = |c: &Circle| local.distance(to_local(c.center)) < c.radius;
                self.map.world.any_near(p, half.norm(), |prim| match prim {
                    Primitive::Segment(s) => {
                        Segment::new(to_local(s.a), to_local(s.b)).intersects_aabb(&local)
                    }
                    Primitive::Circle(c) => circle_hit(c),
                }) || self.mover_discs.iter().any(circle_hit)
            }
        }
    }

    /// The observation's target-distance feature for a distance of `d` metres:
    /// `d / task.distance_scale`, capped at 1.
    pub fn distance_feature(&self, d: f64) -> f32 {
        (d / self.config.task.distance_scale).min(1.0) as f32
    }

    fn target_polar(&self) -> (f64, f64) {
        let rel = self.target - position(&self.pose);
        (rel.norm(), wrap_angle(rel.y.atan2(rel.x) - self.pose.theta))
    }

    fn observe(&self) -> Obs {
        let c = &self.config;
        let mut f = Vec::with_capacity(self.ranges.len() + 5 + self.history.len());
        f.resize(self.ranges.len(), 0.0);
        normalised_scan(&self.ranges, c.laser.range_max, &mut f);
        if self.mission {
            super::mission::region_features(
                &self.map.regions,
                &self.pose,
                c.task.distance_scale,
                &mut f,
            );
        } else {
            let (d, a) = self.target_polar();
            f.push(self.distance_feature(d));
            let (s, co) = a.sin_cos();
            f.push(s as f32);
            f.push(co as f32);
        }
        let inv_w = 1.0 / c.robot.max_wheel_speed;
        f.push((self.wheels[0] * inv_w).clamp(-1.0, 1.0) as f32);
        f.push((self.wheels[1] * inv_w).clamp(-1.0, 1.0) as f32);
        f.extend_from_slice(&self.history);
        self.trail_features(&mut f);
        Obs::features(f)
    }

    /// How many features follow the wheel speeds: the older scans of
    /// [`DiffDriveConfig::frame_stack`], then the pairs of [`DiffDriveConfig::trail`].
    pub fn memory_features(&self) -> usize {
        self.history.len() + 2 * self.config.trail.len()
    }

    /// Appends, per trail lag, where the robot was then, in its own frame, scaled to `[-1, 1]`.
    fn trail_features(&self, f: &mut Vec<f32>) {
        let cap = self.trail.len();
        if cap == 0 {
            return;
        }
        let rc = &self.config.robot;
        let step = rc.control_period * rc.max_linear_speed();
        let here = position(&self.pose);
        let (s, c) = self.pose.theta.sin_cos();
        for &k in &self.config.trail {
            let then = self.trail[(self.trail_head + cap - k) % cap];
            let (dx, dy) = (then.x - here.x, then.y - here.y);
            let inv = 1.0 / (k as f64 * step);
            f.push(((dx * c + dy * s) * inv).clamp(-1.0, 1.0) as f32);
            f.push(((-dx * s + dy * c) * inv).clamp(-1.0, 1.0) as f32);
        }
    }

    /// Shifts the scan history by one and puts the current scan at its front (before the
    /// next scan replaces it).
    fn push_history(&mut self) {
        let beams = self.ranges.len();
        let n = self.history.len();
        if n == 0 || beams == 0 {
            return;
        }
        self.history.copy_within(0..n - beams, beams);
        normalised_scan(
            &self.ranges,
            self.config.laser.range_max,
            &mut self.history[..beams],
        );
    }

    fn min_range(&self) -> f64 {
        self.exact.iter().copied().fold(f64::INFINITY, f64::min)
    }

    fn info(&self) -> Info {
        let (d, a) = self.target_polar();
        let (v, w) = self.config.robot.twist(self.wheels[0], self.wheels[1]);
        let mut labels = Labels::EMPTY;
        let at = !self.mission
            && d < self.config.task.target_radius
            && !self.last.is_some_and(|o| o.collision);
        if at {
            labels.insert(AT_TARGET);
        }
        if self.last.is_some_and(|o| o.collision) {
            labels.insert(COLLISION);
        }
        let min = self.min_range();
        if min < self.config.task.d_safe {
            labels.insert(UNSAFE);
        }
        for i in super::regions::containing(&self.map.regions, position(&self.pose)) {
            labels.insert(FIRST_REGION + i);
        }
        Info {
            labels,
            success: Some(at),
            pose: Some(self.pose),
            values: VALUE_NAMES
                .iter()
                .zip([min, d, a, v, w])
                .map(|(n, x)| ((*n).to_string(), x))
                .collect(),
            counterfactuals: Vec::new(),
        }
    }

    /// Reads the wheel command from an action.
    fn command(&mut self, action: &Action) -> [f64; 2] {
        let Some(a) = action.as_continuous() else {
            panic!("DiffDrive takes a continuous action [left, right] in rad/s, got {action:?}");
        };
        assert!(
            a.len() == 2,
            "DiffDrive takes 2 wheel speeds, got {} values",
            a.len()
        );
        let max = self.config.robot.max_wheel_speed;
        let mut cmd = [0.0; 2];
        for (c, &x) in cmd.iter_mut().zip(a) {
            let x = if x.is_finite() { f64::from(x) } else { 0.0 };
            *c = x;
        }
        if let (true, Some(n)) = (self.noise, self.actuation) {
            for c in &mut cmd {
                *c += n.sample(&mut self.rng);
            }
        }
        cmd.map(|c| c.clamp(-max, max))
    }
}

/// Writes a scan as the observation carries it, each range divided by `range_max`, into
/// `out` (the current scan's features and each frame of the history alike).
fn normalised_scan(ranges: &[f64], range_max: f64, out: &mut [f32]) {
    let inv_max = 1.0 / range_max;
    for (o, r) in out.iter_mut().zip(ranges) {
        *o = (r * inv_max) as f32;
    }
}

impl Env for DiffDrive {
    fn observation_space(&self) -> ObsSpace {
        let n = self.config.laser.beams;
        // Target (or region) triples: distance in [0, 1], sine and cosine in [-1, 1].
        let triples = if self.mission {
            self.map.regions.len()
        } else {
            1
        };
        let mut low = vec![0.0f32; n];
        let mut high = vec![1.0f32; n];
        for _ in 0..triples {
            low.extend([0.0, -1.0, -1.0]);
            high.extend([1.0, 1.0, 1.0]);
        }
        low.extend([-1.0, -1.0]);
        high.extend([1.0, 1.0]);
        let older = (self.config.frame_stack.max(1) - 1) * n;
        low.extend(std::iter::repeat_n(0.0, older));
        high.extend(std::iter::repeat_n(1.0, older));
        let trail = 2 * self.config.trail.len();
        low.extend(std::iter::repeat_n(-1.0, trail));
        high.extend(std::iter::repeat_n(1.0, trail));
        ObsSpace::features(BoxSpace::new(low, high))
    }

    fn action_space(&self) -> Space {
        let m = self.config.robot.max_wheel_speed as f32;
        Space::Box(BoxSpace::uniform(2, -m, m))
    }

    fn propositions(&self) -> Vec<String> {
        let mut p: Vec<String> = vec!["at_target".into(), "collision".into(), "unsafe".into()];
        p.extend(self.map.regions.iter().map(|r| r.name.clone()));
        p
    }

    fn label_alphabet(&self) -> LabelAlphabet {
        // Collision outranks reaching the target, so those two never hold together.
        let l = |bits: &[usize]| {
            let mut x = Labels::EMPTY;
            for b in bits {
                x.insert(*b);
            }
            x
        };
        let base = [
            l(&[]),
            l(&[AT_TARGET]),
            l(&[COLLISION]),
            l(&[UNSAFE]),
            l(&[AT_TARGET, UNSAFE]),
            l(&[COLLISION, UNSAFE]),
        ];
        // Each of those with each set of regions that may hold at once.
        let sets = super::regions::possible_sets(&self.map.regions);
        let mut all = Vec::with_capacity(base.len() * sets.len());
        for set in &sets {
            for b in base {
                let mut x = b;
                for r in set {
                    x.insert(FIRST_REGION + r);
                }
                all.push(x);
            }
        }
        LabelAlphabet::Explicit(all)
    }

    fn scene(&self) -> Option<Scene> {
        let w = &self.map.world;
        let b = w.bounds();
        Some(Scene {
            env: "diffdrive".into(),
            bounds: [b.min.x, b.min.y, b.max.x, b.max.y],
            y_down: false,
            cells: Vec::new(),
            segments: w
                .segments()
                .iter()
                .map(|s| [s.a.x, s.a.y, s.b.x, s.b.y])
                .collect(),
            circles: w
                .circles()
                .iter()
                .map(|c| [c.center.x, c.center.y, c.radius])
                .collect(),
            robot_radius: self.config.robot.footprint.bounding_radius(),
            beam_angles: self.laser.angles().iter().map(|a| *a as f32).collect(),
            regions: self.map.regions.iter().map(Region::to_scene).collect(),
        })
    }

    fn snapshot(&self) -> Option<Snapshot> {
        Some(Snapshot {
            target: Some([self.target.x, self.target.y]),
            beams: Vec::new(),
            // Millimetres are finer than the laser's noise, and keep episodes.json short.
            ranges: self
                .ranges
                .iter()
                .map(|r| ((r * 1000.0).round() / 1000.0) as f32)
                .collect(),
            moving: self
                .mover_discs
                .iter()
                .map(|c| [c.center.x, c.center.y, c.radius])
                .collect(),
        })
    }

    fn stored_episodes(&self) -> usize {
        self.eval_pairs.len()
    }

    fn reset_episode(&mut self, index: usize, seed: u64) -> (Obs, Info) {
        match self.eval_pairs.get(index).copied() {
            Some(spec) => {
                self.rng = ChaCha8Rng::seed_from_u64(seed);
                self.reset_to(&spec)
            }
            None => self.reset(Some(seed)),
        }
    }

    fn reset(&mut self, seed: Option<u64>) -> (Obs, Info) {
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
            self.eval_cursor = 0;
            self.episodes = 0;
        }
        if self.config.task.episodes == EpisodeMode::Random
            && self.has_many_worlds()
            && self.episodes % self.config.regenerate_every as u64 == 0
        {
            self.next_world();
        }
        if self.config.task.episodes == EpisodeMode::Random {
            self.episodes += 1;
        }
        let spec = match self.config.task.episodes {
            EpisodeMode::Evaluation => {
                let s = self.eval_pairs[self.eval_cursor % self.eval_pairs.len()];
                self.eval_cursor += 1;
                s
            }
            EpisodeMode::Random => {
                let avoid: Vec<Circle> = if self.config.movers.from_map {
                    self.map
                        .movers
                        .iter()
                        .map(|m| Circle::new(Vec2::new(m.center[0], m.center[1]), m.radius))
                        .collect()
                } else {
                    Vec::new()
                };
                // A mission starts outside every region (see `with_mission`); otherwise the
                // condition holds everywhere and the draws are those of `sample_episode`.
                let (mission, regions) = (self.mission, &self.map.regions);
                let berth = self.config.robot.footprint.bounding_radius();
                // Construction proved sampling succeeds on this map, so this cannot fail
                // short of astronomically bad luck; fall back to the first stored pair.
                sample_episode_where(
                    &self.map.world,
                    &self.config.task,
                    &avoid,
                    |p| !mission || outside_regions(regions, p, berth),
                    &mut self.rng,
                )
                .unwrap_or(self.eval_pairs[0])
            }
        };
        self.reset_to(&spec)
    }

    fn step(&mut self, action: &Action) -> Step {
        let cmd = self.command(action);
        let rc = self.config.robot.clone();
        let dt = rc.control_period;
        let d_before = (self.target - position(&self.pose)).norm();
        if !self.trail.is_empty() {
            self.trail[self.trail_head] = position(&self.pose);
            self.trail_head = (self.trail_head + 1) % self.trail.len();
        }
        // How many sub-steps: no footprint point may move more than `max_substep` between
        // collision checks (the body's reach for rotation is its bounding radius).
        let reach = match rc.footprint {
            Footprint::Circle { .. } => 0.0,
            Footprint::Box { .. } => rc.footprint.bounding_radius(),
        };
        let fastest = |w: [f64; 2]| {
            let (v, om) = rc.twist(w[0], w[1]);
            v.abs() + om.abs() * reach
        };
        let mover_speed = self
            .movers
            .iter()
            .map(|m| m.velocity.norm())
            .fold(0.0, f64::max);
        let travel = (fastest(cmd).max(fastest(self.wheels)) + mover_speed) * dt;
        let n = ((travel / rc.max_substep).ceil() as usize).clamp(1, 10_000);
        let h = dt / n as f64;
        let accel = rc.max_wheel_accel;
        let mut collision = false;
        let mut distance = 0.0;
        for _ in 0..n {
            if accel > 0.0 {
                let dw = accel * h;
                for (w, c) in self.wheels.iter_mut().zip(cmd) {
                    *w += (c - *w).clamp(-dw, dw);
                }
            } else {
                self.wheels = cmd;
            }
            let (v, om) = rc.twist(self.wheels[0], self.wheels[1]);
            if !self.movers.is_empty() {
                let robot = self.config.movers.give_way.then(|| {
                    Circle::new(
                        position(&self.pose),
                        self.config.robot.footprint.bounding_radius(),
                    )
                });
                for m in &mut self.movers {
                    m.advance_around(&self.map.world, h, robot);
                }
                self.refresh_discs();
                if self.collides(&self.pose) {
                    collision = true;
                    break;
                }
            }
            let next = integrate(self.pose, v, om, h);
            if self.collides(&next) {
                collision = true;
                break;
            }
            self.pose = next;
            distance += v * h;
        }
        if collision {
            self.wheels = [0.0; 2];
        }
        self.push_history();
        self.scan();
        let mut d_after = (self.target - position(&self.pose)).norm();
        let mut d_before = d_before;
        let mut d_closest = self.closest.min(d_before);
        self.closest = d_closest.min(d_after);
        if self.mission {
            // No target: no progress term and no arrival (the mission wrapper pays progress).
            (d_before, d_after, d_closest) = (0.0, 0.0, 0.0);
        }
        let outcome = StepOutcome {
            collision,
            at_target: !self.mission && !collision && d_after < self.config.task.target_radius,
            unsafe_: self.min_range() < self.config.task.d_safe,
            d_before,
            d_after,
            d_closest,
            v: distance / dt,
        };
        self.last = Some(outcome);
        let reward = self.config.reward.reward(&outcome);
        Step {
            obs: self.observe(),
            reward,
            terminated: outcome.collision || outcome.at_target,
            truncated: false,
            info: self.info(),
        }
    }
}
