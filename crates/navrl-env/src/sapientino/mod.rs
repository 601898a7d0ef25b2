//! Sapientino: a robot on a grid of coloured cells, which must beep colours in some order.
//!
//! A reimplementation of [gym-sapientino] (Favorito and Iocchi), the environment of the
//! report's project, with its map files, its three command sets and its rewards. The task
//! (which colours, in which order) is not part of the environment: it is a temporal goal
//! added by [`crate::wrappers::TemporalGoal`], fed by the labels this environment emits.
//!
//! | item | what it is |
//! |---|---|
//! | [`Sapientino`] | the environment ([`Env`]) |
//! | [`SapientinoConfig`], [`CommandSet`] | its settings (serde; the runner's `[environment]`) |
//! | [`SapientinoMap`], [`Cell`], [`Colour`], [`MapError`] | maps and their parser |
//! | [`BUILTIN_MAPS`], [`TASKS`] | the report's four maps and gym-sapientino's two; the report's five tasks |
//! | [`render_trajectory`] | a picture of a map with a trajectory and its numbered beeps |
//!
//! ## Dynamics
//! Cell (column j, row i) is centred at (x = j, y = i) and spans ±0.5; y grows downward, so
//! the grid is the rectangle [−0.5, cols − 0.5] × [−0.5, rows − 0.5]. Headings θ are in
//! degrees, counter-clockwise as drawn: 0 = right (+x), 90 = up (−y). Actions are
//! `Discrete(6)` in every command set, and action 4 is always the beep.
//!
//! - **Grid**: 0 left, 1 up, 2 right, 3 down move one cell; 4 beep; 5 no-op.
//! - **Differential**: 0 turns left 90°, 2 turns right 90°, 1 moves one cell forward along
//!   the heading, 3 one cell backward; 4 beep; 5 no-op.
//! - **Continuous** (a unicycle): 0 turns left by `angular_speed` degrees, 2 turns right;
//!   1 adds `acceleration` to the speed v, 3 subtracts it; v is clipped to
//!   [`min_velocity`, `max_velocity`]. Then *every* action (beep and no-op too) moves the
//!   robot with the new speed: x += v·cos θ, y −= v·sin θ.
//!
//! A move that would leave the grid clamps the robot to the border; a move whose end lies in
//! a wall cell is undone. Either way the robot stops (speed 0) and the step pays
//! `reward_outside_grid` (once). A beep (after the step's move) marks the cell under the
//! robot; beeping a cell already beeped in this episode pays `reward_duplicate_beep`. Every
//! step pays `reward_per_step`. The cell under the robot is the one containing its centre.
//!
//! **Labels**: the propositions are the names of the colours present on the map, in
//! [`Colour::ALL`] order (`red green blue yellow pink orange brown gray purple`). After a beep
//! on a coloured cell that colour is true, otherwise nothing is: the label alphabet is
//! [`LabelAlphabet::AtMostOne`]. The environment itself never terminates.
//!
//! **Observations** (all `f32`):
//! - continuous: `x, y, cos θ, sin θ, vx, vy, beep, colour…` where (vx, vy) = (v·cos θ,
//!   −v·sin θ) is the displacement per step in map coordinates, `beep` is 1 after a beep,
//!   and `colour…` is a one-hot vector over the map's colours (all 0 on blank cells);
//! - grid: `x, y` (cell indices); differential: `x, y, h` with h = θ/90 in {0, 1, 2, 3}.
//!
//! `info.pose` holds (x, y, θ in radians); `info.labels` the labels. `info.values` stays
//! empty (a string per step would cost more than the step): a beep is action [`BEEP`], and the
//! continuous observation carries the beep flag.
//!
//! ## Where navrl differs from gym-sapientino, on purpose
//! Against gym-sapientino master at commit 42df30e (0.4.0, the version with continuous
//! commands). `bench/sapientino_parity.py` replays the same seeded action sequences in both
//! on every built-in map and command set and names the difference behind each divergence;
//! `tests/sapientino_upstream.rs` pins each one with a short action sequence.
//! 1. *Bug fixed*: gym-sapientino tests `x < cols − 1` (and `y < rows − 1`) where `x < cols`
//!    is meant, so standing in the last column or row counts as leaving the grid (it pays
//!    `reward_outside_grid` at every step there and stops); it also counts the outer half
//!    of the first column and row (x or y in [−0.5, 0)) as outside, snapping the robot back
//!    to the cell centre. Here the whole rectangle [−0.5, cols − 0.5] × [−0.5, rows − 0.5]
//!    is inside: every cell is the same size.
//! 2. *Bug fixed*: gym-sapientino reports the y velocity as +v·sin θ while moving y by
//!    −v·sin θ. Here (vx, vy) is the real displacement.
//! 3. Leaving the grid clamps the robot onto the border, not onto the centre of the edge cell,
//!    and pays `reward_outside_grid` once per step even when both coordinates left the grid
//!    (gym-sapientino pays once per coordinate, and a continuous move that ends more than half
//!    a cell beyond the first row or column is undone like a wall move, without a penalty).
//!    Reason: one rule for every way out, and a position that stays where the robot stopped.
//! 4. Entering a wall pays `reward_outside_grid` in every command set, as the issue's rules
//!    ask (gym-sapientino undoes the move without a penalty).
//! 5. Speeds must stay below 1 cell per step, so that a move cannot jump over a wall.
//! 6. The observation is a flat feature vector (above) instead of a dictionary, and
//!    includes the colour under the robot.
//! 7. There is no randomness: the reset seed is accepted and ignored.
//! 8. In the grid and differential command sets, a move off the grid pays
//!    `reward_outside_grid` (the robot stays); gym-sapientino treats it like a wall move:
//!    undone, nothing paid. Reason: the issue's rule that leaving the grid costs, the same in
//!    every command set (gym-sapientino itself pays it for the continuous commands, and for
//!    standing in the last column, difference 1), so that an agent learns the border the same
//!    way whatever its commands.
//! 9. A position exactly on a cell boundary (x or y = k + 0.5) belongs to the upper cell
//!    k + 1 (the cell is `⌊x + 0.5⌋`); gym-sapientino rounds half to even (`np.round`), so
//!    0.5 and 2.5 go down to cells 0 and 2 but 1.5 up to cell 2. Reason: every cell is then
//!    the same half-open interval [k − 0.5, k + 0.5), whatever the parity of k, and the
//!    look-up is a truncation in the step's hot path. It shows only where a position lands
//!    exactly on k + 0.5 with k even (a beep's cell, a wall test); the border clamp of
//!    difference 3 and the report's speeds do not produce such positions.
//!
//! ## Cost
//! A step is a few floating-point operations, a table look-up for the cell, and one
//! allocation (the observation's feature vector); no other allocation.
//!
//! ```
//! use navrl_env::{Action, Env};
//! use navrl_env::sapientino::{CommandSet, Sapientino, SapientinoConfig};
//! let cfg = SapientinoConfig::default().with_map("report-map1").with_commands(CommandSet::Grid);
//! let mut env = Sapientino::new(&cfg).unwrap();
//! assert_eq!(env.propositions(), vec!["red", "yellow"]);
//! env.reset(Some(0));
//! env.step(&Action::Discrete(3)); // down
//! env.step(&Action::Discrete(3)); // down, onto the red cell (0, 2)
//! let s = env.step(&Action::Discrete(4)); // beep
//! assert_eq!(s.info.labels.names(&env.propositions()), vec!["red"]);
//! ```
//!
//! [gym-sapientino]: https://github.com/whitemech/gym-sapientino

mod config;
mod map;
mod render;

pub use config::{CommandSet, ConfigError, SapientinoConfig, TASKS, Task, task};
pub use map::{BUILTIN_MAPS, Cell, Colour, MapError, MapErrorKind, SapientinoMap};
pub use render::{RenderError, render_map, render_trajectory, trajectory_rgb};

use crate::replay::Scene;
use crate::{Action, BoxSpace, Env, Info, LabelAlphabet, Labels, Obs, ObsSpace, Pose, Space, Step};

/// The beep action's index, the same in every command set.
pub const BEEP: usize = 4;

/// Cell codes in the lookup table: blank, wall, or `COLOUR_BASE + proposition index`.
const BLANK: u8 = 0;
const WALL: u8 = 1;
const COLOUR_BASE: u8 = 2;

/// The Sapientino environment (see the [module docs](self) for the dynamics).
#[derive(Clone, Debug)]
pub struct Sapientino {
    cfg: SapientinoConfig,
    map: SapientinoMap,
    colours: Vec<Colour>,
    /// Row-major cell codes (see [`BLANK`], [`WALL`], [`COLOUR_BASE`]), for a branch-light
    /// look-up in the step.
    codes: Vec<u8>,
    x: f64,
    y: f64,
    /// Heading in degrees, in [0, 360).
    heading: f64,
    /// cos and sin of the heading, recomputed only when it changes.
    cos: f64,
    sin: f64,
    v: f64,
    beeped: bool,
    /// How often each cell was beeped in this episode (row-major).
    beeps: Vec<u32>,
    /// The headings reachable by turning, as (degrees, sin, cos) after k left turns from the
    /// start, when one turn divides 360° exactly (10°, 20°, 90°, ...): a turn is then an index
    /// step instead of a `sin_cos` call. Empty otherwise.
    turns: Vec<(f64, f64, f64)>,
    /// Index into `turns` of the current heading.
    turn: usize,
}

impl Sapientino {
    /// Builds the environment from a config, loading the map it names.
    pub fn new(cfg: &SapientinoConfig) -> Result<Self, ConfigError> {
        let map = SapientinoMap::load(&cfg.map)?;
        Self::with_map(map, cfg)
    }

    /// Builds the environment on an already loaded map (`cfg.map` is ignored).
    pub fn with_map(map: SapientinoMap, cfg: &SapientinoConfig) -> Result<Self, ConfigError> {
        cfg.validate(&map)?;
        let colours = map.colours();
        let mut codes = Vec::with_capacity(map.rows() * map.cols());
        for row in 0..map.rows() {
            for col in 0..map.cols() {
                codes.push(match map.cell(col, row) {
                    Cell::Blank => BLANK,
                    Cell::Wall => WALL,
                    Cell::Colour(c) => {
                        COLOUR_BASE + colours.iter().position(|k| *k == c).unwrap_or(0) as u8
                    }
                });
            }
        }
        let mut cfg = cfg.clone();
        cfg.map = map.name().to_string();
        let mut env = Self {
            beeps: vec![0; codes.len()],
            codes,
            colours,
            map,
            cfg,
            x: 0.0,
            y: 0.0,
            heading: 0.0,
            cos: 1.0,
            sin: 0.0,
            v: 0.0,
            beeped: false,
            turns: Vec::new(),
            turn: 0,
        };
        let step = match env.cfg.commands {
            CommandSet::Grid => 0.0,
            CommandSet::Differential => 90.0,
            CommandSet::Continuous => env.cfg.angular_speed.abs(),
        };
        let n = (360.0 / step).round();
        if step > 0.0 && (1.0..=100_000.0).contains(&n) && (n * step - 360.0).abs() < 1e-9 {
            let sign = env.cfg.angular_speed.signum();
            let sign = if env.cfg.commands == CommandSet::Differential {
                1.0
            } else {
                sign
            };
            env.turns = (0..n as usize)
                .map(|k| {
                    let h = (env.cfg.start_heading + sign * k as f64 * step).rem_euclid(360.0);
                    let (sin, cos) = axis_sin_cos(h);
                    (h, sin, cos)
                })
                .collect();
        }
        env.restart();
        Ok(env)
    }

    /// The map.
    pub fn map(&self) -> &SapientinoMap {
        &self.map
    }

    /// The config (with `map` set to the loaded map's name).
    pub fn config(&self) -> &SapientinoConfig {
        &self.cfg
    }

    /// The colours on the map, in proposition order.
    pub fn colours(&self) -> &[Colour] {
        &self.colours
    }

    /// The robot's pose now (θ in radians).
    pub fn pose(&self) -> Pose {
        Pose {
            x: self.x,
            y: self.y,
            theta: self.heading.to_radians(),
        }
    }

    /// The robot's heading now, in degrees in [0, 360) (exact: [`Sapientino::pose`] holds
    /// it in radians).
    pub fn heading_degrees(&self) -> f64 {
        self.heading
    }

    /// The robot's speed now, in cells per step (always 0 for the grid command sets).
    pub fn velocity(&self) -> f64 {
        self.v
    }

    /// How often the cell (col, row) was beeped in this episode.
    pub fn beep_count(&self, col: usize, row: usize) -> u32 {
        self.beeps[row * self.map.cols() + col]
    }

    fn restart(&mut self) {
        self.x = self.cfg.start_x as f64;
        self.y = self.cfg.start_y as f64;
        self.turn = 0;
        if let Some(&(h, sin, cos)) = self.turns.first() {
            (self.heading, self.sin, self.cos) = (h, sin, cos);
        } else {
            self.set_heading(self.cfg.start_heading);
        }
        self.v = if self.cfg.commands == CommandSet::Continuous {
            self.cfg.start_velocity
        } else {
            0.0
        };
        self.beeped = false;
        self.beeps.fill(0);
    }

    fn set_heading(&mut self, degrees: f64) {
        let h = degrees.rem_euclid(360.0);
        self.heading = h;
        (self.sin, self.cos) = axis_sin_cos(h);
    }

    /// Turns left (`left`) or right by one turn step (90° for the differential commands,
    /// `angular_speed` for the continuous ones).
    #[inline]
    fn turn(&mut self, left: bool, step: f64) {
        let n = self.turns.len();
        if n == 0 {
            self.set_heading(self.heading + if left { step } else { -step });
        } else {
            self.turn = if left {
                (self.turn + 1) % n
            } else {
                (self.turn + n - 1) % n
            };
            (self.heading, self.sin, self.cos) = self.turns[self.turn];
        }
    }

    /// The index of the cell containing (x, y), which must lie within the grid rectangle.
    #[inline]
    fn cell_index(&self, x: f64, y: f64) -> usize {
        let cols = self.map.cols();
        // x + 0.5 >= 0 inside the grid, where truncation is floor (and much cheaper).
        let col = ((x + 0.5) as usize).min(cols - 1);
        let row = ((y + 0.5) as usize).min(self.map.rows() - 1);
        row * cols + col
    }

    /// Moves by (dx, dy); returns whether the move was blocked (outside or wall).
    #[inline]
    fn try_move(&mut self, dx: f64, dy: f64) -> bool {
        let (lx, hx) = (-0.5, self.map.cols() as f64 - 0.5);
        let (ly, hy) = (-0.5, self.map.rows() as f64 - 0.5);
        let (mut nx, mut ny) = (self.x + dx, self.y + dy);
        let mut blocked = false;
        if !(lx..=hx).contains(&nx) || !(ly..=hy).contains(&ny) {
            blocked = true;
            nx = nx.clamp(lx, hx);
            ny = ny.clamp(ly, hy);
            if self.cfg.commands != CommandSet::Continuous {
                // Grid moves stay on cell centres.
                nx = self.x;
                ny = self.y;
            }
        }
        if self.codes[self.cell_index(nx, ny)] == WALL {
            blocked = true;
            nx = self.x;
            ny = self.y;
        }
        self.x = nx;
        self.y = ny;
        blocked
    }

    fn features(&self) -> Vec<f32> {
        match self.cfg.commands {
            CommandSet::Grid => vec![self.x as f32, self.y as f32],
            CommandSet::Differential => {
                vec![self.x as f32, self.y as f32, (self.heading / 90.0) as f32]
            }
            CommandSet::Continuous => {
                // Written in place into a zeroed vector: no temporary, no copy.
                let mut f = vec![0.0f32; 7 + self.colours.len()];
                f[0] = self.x as f32;
                f[1] = self.y as f32;
                f[2] = self.cos as f32;
                f[3] = self.sin as f32;
                f[4] = (self.v * self.cos) as f32;
                f[5] = (-self.v * self.sin) as f32;
                f[6] = f32::from(u8::from(self.beeped));
                let code = self.codes[self.cell_index(self.x, self.y)];
                if code >= COLOUR_BASE {
                    f[7 + usize::from(code - COLOUR_BASE)] = 1.0;
                }
                f
            }
        }
    }
}

/// sin and cos of `h` degrees, exact on the axes (so that grid-aligned motion stays exact).
fn axis_sin_cos(h: f64) -> (f64, f64) {
    if h == 0.0 {
        (0.0, 1.0)
    } else if h == 90.0 {
        (1.0, 0.0)
    } else if h == 180.0 {
        (0.0, -1.0)
    } else if h == 270.0 {
        (-1.0, 0.0)
    } else {
        h.to_radians().sin_cos()
    }
}

impl Env for Sapientino {
    fn observation_space(&self) -> ObsSpace {
        let (cols, rows) = (self.map.cols() as f32, self.map.rows() as f32);
        match self.cfg.commands {
            CommandSet::Grid => {
                ObsSpace::features(BoxSpace::new(vec![0.0, 0.0], vec![cols - 1.0, rows - 1.0]))
            }
            CommandSet::Differential => ObsSpace::features(BoxSpace::new(
                vec![0.0, 0.0, 0.0],
                vec![cols - 1.0, rows - 1.0, 3.0],
            )),
            CommandSet::Continuous => {
                let vmax = self.cfg.max_velocity.abs().max(self.cfg.min_velocity.abs()) as f32;
                let mut low = vec![-0.5, -0.5, -1.0, -1.0, -vmax, -vmax, 0.0];
                let mut high = vec![cols - 0.5, rows - 0.5, 1.0, 1.0, vmax, vmax, 1.0];
                low.resize(low.len() + self.colours.len(), 0.0);
                high.resize(high.len() + self.colours.len(), 1.0);
                ObsSpace::features(BoxSpace::new(low, high))
            }
        }
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 6 }
    }

    fn propositions(&self) -> Vec<String> {
        self.colours.iter().map(|c| c.name().to_string()).collect()
    }

    fn label_alphabet(&self) -> LabelAlphabet {
        LabelAlphabet::AtMostOne
    }

    fn scene(&self) -> Option<Scene> {
        Some(self.map.to_scene())
    }

    fn reset(&mut self, _seed: Option<u64>) -> (Obs, Info) {
        self.restart();
        let info = Info {
            pose: Some(self.pose()),
            success: None,
            ..Info::default()
        };
        (Obs::features(self.features()), info)
    }

    #[inline]
    fn step(&mut self, action: &Action) -> Step {
        let a = action.as_discrete().unwrap_or(usize::MAX);
        assert!(
            a < 6,
            "Sapientino takes Discrete(6) actions, got {action:?}"
        );
        let mut reward = self.cfg.reward_per_step;
        let blocked = match self.cfg.commands {
            CommandSet::Grid => match a {
                0 => self.try_move(-1.0, 0.0),
                1 => self.try_move(0.0, -1.0),
                2 => self.try_move(1.0, 0.0),
                3 => self.try_move(0.0, 1.0),
                _ => false,
            },
            CommandSet::Differential => match a {
                0 | 2 => {
                    self.turn(a == 0, 90.0);
                    false
                }
                1 => self.try_move(self.cos, -self.sin),
                3 => self.try_move(-self.cos, self.sin),
                _ => false,
            },
            CommandSet::Continuous => {
                match a {
                    0 | 2 => self.turn(a == 0, self.cfg.angular_speed),
                    1 => self.v += self.cfg.acceleration,
                    3 => self.v -= self.cfg.acceleration,
                    _ => {}
                }
                self.v = self.v.clamp(self.cfg.min_velocity, self.cfg.max_velocity);
                let blocked = self.try_move(self.v * self.cos, -self.v * self.sin);
                if blocked {
                    self.v = 0.0;
                }
                blocked
            }
        };
        if blocked {
            reward += self.cfg.reward_outside_grid;
        }
        let mut labels = Labels::EMPTY;
        self.beeped = a == BEEP;
        if self.beeped {
            let i = self.cell_index(self.x, self.y);
            self.beeps[i] += 1;
            if self.beeps[i] >= 2 {
                reward += self.cfg.reward_duplicate_beep;
            }
            let code = self.codes[i];
            if code >= COLOUR_BASE {
                labels = Labels::single(usize::from(code - COLOUR_BASE));
            }
        }
        Step {
            obs: Obs::features(self.features()),
            reward,
            terminated: false,
            truncated: false,
            info: Info {
                labels,
                success: None,
                pose: Some(self.pose()),
                ..Info::default()
            },
        }
    }
}
