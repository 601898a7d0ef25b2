//! Generated worlds: seeded random maps to train on, in the ROS `map_server` format navrl
//! reads (an 8-bit PGM at 0.05 m per pixel and its YAML), with stored start/target pairs.
//!
//! | kind | what it draws |
//! |---|---|
//! | `rooms` | a grid of 2–12 rooms, a spanning tree of doors (plus a few loops), furniture |
//! | `corridors` | a serpentine of parallel lanes joined at alternate ends, stubs that make chicanes, dead-end bays |
//! | `clutter` | a hall with dense pillars and crates, and U traps opening every way |
//! | `hall` | an open hall: a few obstacles and U traps |
//! | `mixed` | one of the four above, drawn per seed |
//!
//! Sizes are 5–15 m a side. Every opening that is meant to be passed (doors, lane joints,
//! the gap beside a stub) is at least the *narrowest gap* wide, from 1.0 m at difficulty 0 down
//! to 0.45 m (about twice the robot's diameter) at difficulty 1; the largest side grows with
//! difficulty from 6 to 15 m, so routes lengthen too. A [`Curriculum`] maps training
//! progress to a difficulty.
//!
//! **Reachability.** After drawing, the free space is checked on the world's occupancy grid
//! inflated by [`REACH_INFLATION`] (the robot's radius plus 5 cm,
//! [`World::occupancy_grid`](super::world::World::occupancy_grid)): every free region not
//! joined to the largest one is filled in, so the robot can drive between any two free
//! points with its clearance, and the stored pairs ([`reachable_pairs`]) are joined on the
//! same grid. The runner's tests also route every stored pair with the Theta* planner.
//!
//! **Determinism.** Everything comes from one `ChaCha8Rng` seeded by the seed: the same kind,
//! seed and difficulty give byte-identical files.
//!
//! **Not the benchmark.** Generated maps are rasters named `gen-KIND-SEED`; the five
//! built-in maps are hand-made (four are vector maps) and never produced here (a test
//! checks that no generated world has a built-in's name or the `rooms` raster).
//!
//! Cost: drawing is linear in the pixels (at most 300 × 300); the reachability grid is one
//! clearance query per 5 cm cell, and loading parses the PGM twice (before and after the
//! fill); about 0.1–0.3 s per 15 m world in a release build.

use super::geometry::Vec2;
use super::map::{Map, MapError};
use super::task::{EpisodeSpec, REACH_INFLATION, REACH_RESOLUTION, TaskConfig, reachable_pairs};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt;

/// Metres per pixel of generated maps.
pub const RESOLUTION: f64 = 0.05;

/// The narrowest passable gap at difficulty 1, metres.
pub const MIN_GAP: f64 = 0.45;

/// What kind of world to draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Rooms joined by doors.
    Rooms,
    /// A serpentine of corridors.
    Corridors,
    /// Dense clutter and U traps.
    Clutter,
    /// An open hall.
    Hall,
    /// One of the others, per seed.
    Mixed,
}

impl Kind {
    /// Every kind's name, as `--kind` and `generated:KIND` spell it.
    pub const NAMES: [&'static str; 5] = ["rooms", "corridors", "clutter", "hall", "mixed"];

    /// The kind named `s`.
    pub fn parse(s: &str) -> Option<Kind> {
        Some(match s {
            "rooms" => Kind::Rooms,
            "corridors" => Kind::Corridors,
            "clutter" => Kind::Clutter,
            "hall" => Kind::Hall,
            "mixed" => Kind::Mixed,
            _ => return None,
        })
    }

    /// The kind's name.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Rooms => "rooms",
            Kind::Corridors => "corridors",
            Kind::Clutter => "clutter",
            Kind::Hall => "hall",
            Kind::Mixed => "mixed",
        }
    }
}

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Easy to hard: the difficulty after `episode` training episodes rises linearly from
/// `start` to 1 over `episodes` episodes (`episodes = 0`: always 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Curriculum {
    /// Difficulty at the first episode, in `[0, 1]`.
    pub start: f64,
    /// Episodes until full difficulty.
    pub episodes: u64,
}

impl Curriculum {
    /// The difficulty at `episode`.
    pub fn difficulty(&self, episode: u64) -> f64 {
        if self.episodes == 0 {
            return 1.0;
        }
        let f = (episode as f64 / self.episodes as f64).min(1.0);
        (self.start + (1.0 - self.start) * f).clamp(0.0, 1.0)
    }
}

/// A generated world: the map as loaded, and its files.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The map as navrl loads it from the files below, with its stored pairs.
    pub map: Map,
    /// The kind drawn (never `Mixed`).
    pub kind: Kind,
    /// The narrowest opening drawn to be passed, metres.
    pub narrowest_gap: f64,
    /// The PGM image (binary `P5`, 0 occupied, 254 free).
    pub pgm: Vec<u8>,
    /// The YAML, naming the image `{stem}.pgm` for the stem given to [`generate`].
    pub yaml: String,
    /// The stored pairs as `STEM.pairs.csv` holds them ([`super::task::format_pairs`]).
    pub pairs_csv: String,
}

/// Why a world could not be generated.
#[derive(Debug)]
pub struct GenerateError(String);

impl fmt::Display for GenerateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for GenerateError {}

impl From<MapError> for GenerateError {
    fn from(e: MapError) -> Self {
        GenerateError(e.to_string())
    }
}

/// A pixel canvas, row 0 at the bottom, `true` = occupied.
struct Canvas {
    w: usize,
    h: usize,
    occ: Vec<bool>,
}

impl Canvas {
    fn new(width_m: f64, height_m: f64) -> Self {
        let w = (width_m / RESOLUTION).round() as usize;
        let h = (height_m / RESOLUTION).round() as usize;
        let mut c = Canvas {
            w,
            h,
            occ: vec![false; w * h],
        };
        // The outer wall, 0.1 m thick.
        let (wm, hm) = (w as f64 * RESOLUTION, h as f64 * RESOLUTION);
        c.rect(0.0, 0.0, wm, 0.1);
        c.rect(0.0, hm - 0.1, wm, hm);
        c.rect(0.0, 0.0, 0.1, hm);
        c.rect(wm - 0.1, 0.0, wm, hm);
        c
    }

    fn px(v: f64) -> isize {
        (v / RESOLUTION).round() as isize
    }

    fn set_px(&mut self, i: isize, j: isize, v: bool) {
        if i >= 0 && j >= 0 && (i as usize) < self.w && (j as usize) < self.h {
            self.occ[j as usize * self.w + i as usize] = v;
        }
    }

    /// Fills (or clears) the pixels of `[x0, x1) × [y0, y1)` (metres, any order).
    fn fill(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, v: bool) {
        let (i0, i1) = (Self::px(x0.min(x1)), Self::px(x0.max(x1)));
        let (j0, j1) = (Self::px(y0.min(y1)), Self::px(y0.max(y1)));
        for j in j0..j1 {
            for i in i0..i1 {
                self.set_px(i, j, v);
            }
        }
    }

    fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) {
        self.fill(x0, y0, x1, y1, true);
    }

    fn clear(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) {
        self.fill(x0, y0, x1, y1, false);
    }

    fn disc(&mut self, c: Vec2, r: f64) {
        let (i0, i1) = (Self::px(c.x - r) - 1, Self::px(c.x + r) + 1);
        let (j0, j1) = (Self::px(c.y - r) - 1, Self::px(c.y + r) + 1);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let p = Vec2::new((i as f64 + 0.5) * RESOLUTION, (j as f64 + 0.5) * RESOLUTION);
                if (p - c).norm() <= r {
                    self.set_px(i, j, true);
                }
            }
        }
    }

    fn pgm(&self) -> Vec<u8> {
        let mut out = format!("P5\n{} {}\n255\n", self.w, self.h).into_bytes();
        for j in (0..self.h).rev() {
            out.extend(
                self.occ[j * self.w..(j + 1) * self.w]
                    .iter()
                    .map(|&o| if o { 0u8 } else { 254u8 }),
            );
        }
        out
    }
}

/// Parameters shared by the drawers.
struct Params {
    width: f64,
    height: f64,
    gap: f64,
    difficulty: f64,
}

/// A door width: at least the narrowest gap, at most 1.2 m, narrow ones common at high
/// difficulty.
fn door<R: Rng>(p: &Params, rng: &mut R) -> f64 {
    let hi = 1.2f64.max(p.gap + 0.05);
    if rng.random_bool(0.3 + 0.4 * p.difficulty) {
        rng.random_range(p.gap..(p.gap + 0.2).min(hi))
    } else {
        rng.random_range(p.gap..hi)
    }
}

/// A U trap at `c` (its inside `w × d`), opening toward `dir` (0: +x, 1: +y, 2: −x, 3: −y).
fn u_trap(cv: &mut Canvas, c: Vec2, w: f64, d: f64, dir: u8) {
    let t = 0.1;
    // Drawn opening +y, then rotated by swapping/mirroring offsets.
    let pieces = [
        (-w / 2.0 - t, -d / 2.0 - t, w / 2.0 + t, -d / 2.0),
        (-w / 2.0 - t, -d / 2.0, -w / 2.0, d / 2.0),
        (w / 2.0, -d / 2.0, w / 2.0 + t, d / 2.0),
    ];
    for (x0, y0, x1, y1) in pieces {
        let rot = |x: f64, y: f64| match dir {
            0 => (-y, x),
            2 => (y, -x),
            3 => (x, -y),
            _ => (x, y),
        };
        let (a, b) = (rot(x0, y0), rot(x1, y1));
        cv.rect(c.x + a.0, c.y + a.1, c.x + b.0, c.y + b.1);
    }
}

fn draw_rooms<R: Rng>(p: &Params, rng: &mut R, cv: &mut Canvas) {
    let t = 0.1;
    let nx = ((p.width / rng.random_range(2.5..4.0)).round() as usize).clamp(1, 4);
    let ny = ((p.height / rng.random_range(2.5..4.0)).round() as usize).clamp(1, 4);
    let (nx, ny) = if nx * ny < 2 {
        (2, ny.max(1))
    } else {
        (nx, ny)
    };
    // Wall lines, jittered.
    let cuts = |n: usize, len: f64, rng: &mut R| -> Vec<f64> {
        let mut v = vec![0.0];
        for k in 1..n {
            let base = len * k as f64 / n as f64;
            v.push(base + rng.random_range(-0.15..0.15) * len / n as f64);
        }
        v.push(len);
        v
    };
    let xs = cuts(nx, p.width, rng);
    let ys = cuts(ny, p.height, rng);
    for x in &xs[1..nx] {
        cv.rect(x - t / 2.0, 0.0, x + t / 2.0, p.height);
    }
    for y in &ys[1..ny] {
        cv.rect(0.0, y - t / 2.0, p.width, y + t / 2.0);
    }
    // Doors: a random spanning tree over the rooms (Kruskal on shuffled walls), plus loops.
    let room = |i: usize, j: usize| j * nx + i;
    let mut walls: Vec<(usize, usize, bool)> = Vec::new(); // (i, j, vertical wall to the right)
    for j in 0..ny {
        for i in 0..nx {
            if i + 1 < nx {
                walls.push((i, j, true));
            }
            if j + 1 < ny {
                walls.push((i, j, false));
            }
        }
    }
    for k in (1..walls.len()).rev() {
        walls.swap(k, rng.random_range(0..=k));
    }
    let mut parent: Vec<usize> = (0..nx * ny).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut doors: Vec<Vec2> = Vec::new();
    for (i, j, vertical) in walls {
        let (a, b) = if vertical {
            (room(i, j), room(i + 1, j))
        } else {
            (room(i, j), room(i, j + 1))
        };
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        let joins = ra != rb;
        if !joins && !rng.random_bool(0.25) {
            continue;
        }
        parent[ra] = rb;
        let w = door(p, rng);
        if vertical {
            let (lo, hi) = (ys[j] + t + 0.2, ys[j + 1] - t - 0.2 - w);
            let y = if hi > lo {
                rng.random_range(lo..hi)
            } else {
                lo
            };
            let x = xs[i + 1];
            cv.clear(x - t, y, x + t, y + w);
            doors.push(Vec2::new(x, y + w / 2.0));
        } else {
            let (lo, hi) = (xs[i] + t + 0.2, xs[i + 1] - t - 0.2 - w);
            let x = if hi > lo {
                rng.random_range(lo..hi)
            } else {
                lo
            };
            let y = ys[j + 1];
            cv.clear(x, y - t, x + w, y + t);
            doors.push(Vec2::new(x + w / 2.0, y));
        }
    }
    // Furniture, kept 0.7 m from doors; against a wall it makes a dead-end bay.
    for j in 0..ny {
        for i in 0..nx {
            let n = rng.random_range(0..=(1 + (3.0 * p.difficulty) as usize));
            for _ in 0..n {
                let (sw, sh) = (rng.random_range(0.3..1.1), rng.random_range(0.3..0.8));
                let (x0, x1) = (xs[i] + t, xs[i + 1] - t - sw);
                let (y0, y1) = (ys[j] + t, ys[j + 1] - t - sh);
                if x1 <= x0 || y1 <= y0 {
                    continue;
                }
                let (x, y) = (rng.random_range(x0..x1), rng.random_range(y0..y1));
                let c = Vec2::new(x + sw / 2.0, y + sh / 2.0);
                if doors
                    .iter()
                    .all(|d| (*d - c).norm() > 0.7 + sw.max(sh) / 2.0)
                {
                    cv.rect(x, y, x + sw, y + sh);
                }
            }
        }
    }
}

fn draw_corridors<R: Rng>(p: &Params, rng: &mut R, cv: &mut Canvas) {
    let t = 0.1;
    // Lanes run along the longer side (x; a transposed copy swaps coordinates), two to five
    // of them filling the shorter side.
    let transpose = p.height > p.width;
    let (len, across) = if transpose {
        (p.height, p.width)
    } else {
        (p.width, p.height)
    };
    let rect = |cv: &mut Canvas, x0: f64, y0: f64, x1: f64, y1: f64| {
        if transpose {
            cv.rect(y0, x0, y1, x1);
        } else {
            cv.rect(x0, y0, x1, y1);
        }
    };
    let lane_lo = (p.gap + 0.25).max(0.7);
    let lanes = ((across / rng.random_range(1.0..1.8)).floor() as usize).clamp(2, 5);
    // Lanes are measured between wall faces (the outer wall is 0.1 m thick).
    let mean_lane = (across - 0.2 - t * (lanes - 1) as f64) / lanes as f64;
    let mut y = 0.1;
    for k in 0..lanes - 1 {
        let lane = (mean_lane * rng.random_range(0.8..1.2)).max(lane_lo);
        let wall_y = y + lane;
        if wall_y + lane_lo + t > across - 0.1 {
            break;
        }
        // A wall across with the joint at alternating ends: a serpentine.
        let g = door(p, rng);
        // (The outer wall is 0.1 m thick: the joint is measured from its face.)
        let (a, b) = if k % 2 == 0 {
            (0.0, len - 0.1 - g)
        } else {
            (0.1 + g, len)
        };
        rect(cv, a, wall_y, b, wall_y + t);
        // Half the walls also have a gap in the middle third: a shortcut.
        if rng.random_bool(0.5) {
            let w = door(p, rng);
            let x = rng.random_range(len / 3.0..(2.0 * len / 3.0 - w).max(len / 3.0 + 0.01));
            if transpose {
                cv.clear(wall_y - 0.01, x, wall_y + t + 0.01, x + w);
            } else {
                cv.clear(x, wall_y - 0.01, x + w, wall_y + t + 0.01);
            }
        }
        // Stubs from this wall into the lane below, leaving at least the gap: chicanes.
        let stubs = rng.random_range(0..=(1 + (2.0 * p.difficulty) as usize));
        for _ in 0..stubs {
            let depth = (lane - door(p, rng)).max(0.0);
            if depth < 0.2 {
                continue;
            }
            let x = rng.random_range(1.0..(len - 1.0).max(1.1));
            rect(cv, x, wall_y - depth, x + t, wall_y);
        }
        // A dead-end bay: a short wall parallel to the lane near the closed end.
        if rng.random_bool(0.5) && lane > 0.9 {
            let closed_end = if k % 2 == 0 { len - g - 0.2 } else { g + 0.2 };
            let bay = rng.random_range(0.6..1.2);
            let (x0, x1) = if k % 2 == 0 {
                (closed_end - bay, closed_end)
            } else {
                (closed_end, closed_end + bay)
            };
            let yb = y + lane / 2.0;
            rect(cv, x0.max(0.0), yb, x1.min(len), yb + t);
        }
        y = wall_y + t;
    }
}

fn draw_clutter<R: Rng>(p: &Params, rng: &mut R, cv: &mut Canvas, density: f64, traps: usize) {
    let area = p.width * p.height;
    let n = (area * density) as usize;
    for _ in 0..traps {
        let (w, d): (f64, f64) = (rng.random_range(0.8..1.8), rng.random_range(0.7..1.5));
        let m = w.max(d) / 2.0 + 0.4;
        if p.width <= 2.0 * m || p.height <= 2.0 * m {
            continue;
        }
        let c = Vec2::new(
            rng.random_range(m..p.width - m),
            rng.random_range(m..p.height - m),
        );
        u_trap(cv, c, w, d, rng.random_range(0..4));
    }
    for _ in 0..n {
        let c = Vec2::new(
            rng.random_range(0.3..p.width - 0.3),
            rng.random_range(0.3..p.height - 0.3),
        );
        if rng.random_bool(0.5) {
            cv.disc(c, rng.random_range(0.08..0.3));
        } else {
            let (hw, hh) = (rng.random_range(0.1..0.5), rng.random_range(0.1..0.4));
            cv.rect(c.x - hw, c.y - hh, c.x + hw, c.y + hh);
        }
    }
}

/// The YAML of a generated map whose image is `image`.
fn yaml_for(image: &str) -> String {
    format!(
        "image: {image}\nresolution: {RESOLUTION}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n\
         occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
    )
}

/// Generates one world of `kind` from `seed` at `difficulty` (in `[0, 1]`) with `pairs`
/// stored start/target pairs (drawn with the default task), the files named for `stem`.
/// Fails only when no reachable pairs can be drawn after several redraws.
pub fn generate(
    kind: Kind,
    seed: u64,
    difficulty: f64,
    pairs: usize,
    stem: &str,
) -> Result<Generated, GenerateError> {
    let difficulty = difficulty.clamp(0.0, 1.0);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _attempt in 0..8 {
        let drawn = match kind {
            Kind::Mixed => {
                [Kind::Rooms, Kind::Corridors, Kind::Clutter, Kind::Hall][rng.random_range(0..4)]
            }
            k => k,
        };
        let max_side = 6.0 + 9.0 * difficulty;
        let side = |rng: &mut ChaCha8Rng| {
            (rng.random_range(5.0..max_side.max(5.1)) / RESOLUTION).round() * RESOLUTION
        };
        let p = Params {
            width: side(&mut rng),
            height: side(&mut rng),
            gap: 1.0 - (1.0 - MIN_GAP) * difficulty,
            difficulty,
        };
        let mut cv = Canvas::new(p.width, p.height);
        match drawn {
            Kind::Rooms => draw_rooms(&p, &mut rng, &mut cv),
            Kind::Corridors => draw_corridors(&p, &mut rng, &mut cv),
            Kind::Clutter => {
                let density = rng.random_range(0.15..0.3 + 0.3 * difficulty);
                let traps = rng.random_range(1..=3);
                draw_clutter(&p, &mut rng, &mut cv, density, traps);
            }
            Kind::Hall | Kind::Mixed => {
                let density = rng.random_range(0.0..0.05);
                let traps = rng.random_range(0..=2);
                draw_clutter(&p, &mut rng, &mut cv, density, traps);
            }
        }
        let image = format!("{stem}.pgm");
        let yaml = yaml_for(&image);
        let file = format!("{stem}.yaml");
        let load = |pgm: &[u8]| {
            Map::from_ros_str(&yaml, &file, |_| Ok(pgm.to_vec())).map_err(GenerateError::from)
        };
        // Fill every free region the robot cannot reach from the largest one.
        let first = load(&cv.pgm())?;
        let grid = first
            .world
            .occupancy_grid(REACH_RESOLUTION, REACH_INFLATION);
        let (label, sizes) = grid.components();
        let Some(main) = (0..sizes.len()).max_by_key(|&k| (sizes[k], usize::MAX - k)) else {
            continue;
        };
        if sizes[main] * 2 < grid.free_cells() || sizes[main] < 400 {
            continue; // the largest region is under half the free space: draw again
        }
        let main = main as u32;
        let o = grid.origin;
        for j in 0..grid.height {
            for i in 0..grid.width {
                let l = label[j * grid.width + i];
                if l != u32::MAX && l != main {
                    let c = grid.center(i, j);
                    let (pi, pj) = (
                        ((c.x - o.x) / RESOLUTION).floor() as isize,
                        ((c.y - o.y) / RESOLUTION).floor() as isize,
                    );
                    cv.set_px(pi, pj, true);
                }
            }
        }
        let pgm = cv.pgm();
        let mut map = load(&pgm)?;
        let Ok(stored) = reachable_pairs(&map.world, &TaskConfig::default(), pairs, seed) else {
            continue;
        };
        map.name = format!("gen-{}-{seed}", kind.name());
        map.description = format!(
            "generated {drawn} world, {:.2} m x {:.2} m, narrowest gap {:.2} m (seed {seed}, difficulty {difficulty:.2})",
            p.width, p.height, p.gap
        );
        map.source = format!("generated:{}:{seed}", kind.name());
        let pairs_csv = super::task::format_pairs(&stored);
        map.stored_pairs = Some(stored);
        return Ok(Generated {
            map,
            kind: drawn,
            narrowest_gap: p.gap,
            pgm,
            yaml,
            pairs_csv,
        });
    }
    Err(GenerateError(format!(
        "generated:{}:{seed}: no world with {pairs} reachable start/target pairs after 8 draws",
        kind.name()
    )))
}

/// Parses `generated:KIND` or `generated:KIND:SEED`: the kind and the seed (`None` without
/// one). `None` if `s` does not start with `generated:`; an error naming the bad part.
pub fn parse_spec(s: &str) -> Option<Result<(Kind, Option<u64>), String>> {
    let rest = s.strip_prefix("generated:")?;
    let (k, seed) = match rest.split_once(':') {
        Some((k, seed)) => (k, Some(seed)),
        None => (rest, None),
    };
    let Some(kind) = Kind::parse(k) else {
        return Some(Err(format!(
            "{s}: unknown generator kind {k:?} (kinds: {})",
            Kind::NAMES.join(", ")
        )));
    };
    match seed.map(str::parse::<u64>) {
        None => Some(Ok((kind, None))),
        Some(Ok(v)) => Some(Ok((kind, Some(v)))),
        Some(Err(_)) => Some(Err(format!(
            "{s}: the seed after the kind must be a whole number"
        ))),
    }
}

/// The episode pairs and world of `generated:KIND[:SEED]` as [`Map::resolve`] loads it: seed
/// 0 without one, full difficulty, [`super::task::EVAL_PAIRS`] pairs.
pub fn resolve(spec: &str) -> Result<Map, MapError> {
    let err = |m: String| MapError::new(spec, None, m);
    let (kind, seed) = parse_spec(spec)
        .unwrap_or_else(|| Err(format!("{spec}: not a generated:KIND[:SEED] name")))
        .map_err(err)?;
    let seed = seed.unwrap_or(0);
    let stem = format!("gen-{}-{seed}", kind.name());
    generate(kind, seed, 1.0, super::task::EVAL_PAIRS, &stem)
        .map(|g| g.map)
        .map_err(|e| err(e.to_string()))
}

/// The episodes of a generated map, for callers that hold only the [`Generated`].
pub fn pairs(g: &Generated) -> &[EpisodeSpec] {
    g.map.stored_pairs.as_deref().unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffdrive::BUILTIN_MAPS;

    #[test]
    fn same_seed_same_bytes_other_seed_other_world() {
        for kind in [Kind::Rooms, Kind::Corridors, Kind::Clutter, Kind::Mixed] {
            let a = generate(kind, 7, 1.0, 20, "m").unwrap();
            let b = generate(kind, 7, 1.0, 20, "m").unwrap();
            assert_eq!(a.pgm, b.pgm, "{kind}");
            assert_eq!(a.pairs_csv, b.pairs_csv, "{kind}");
            let c = generate(kind, 8, 1.0, 20, "m").unwrap();
            assert_ne!(a.pgm, c.pgm, "{kind}");
        }
    }

    #[test]
    fn sizes_gaps_and_pairs_are_in_range() {
        for seed in 0..12 {
            let g = generate(Kind::Mixed, seed, 1.0, 30, "m").unwrap();
            let b = g.map.world.bounds().size();
            assert!(
                (5.0..=15.05).contains(&b.x) && (5.0..=15.05).contains(&b.y),
                "{b:?}"
            );
            assert!((g.narrowest_gap - MIN_GAP).abs() < 1e-9);
            assert_eq!(pairs(&g).len(), 30);
            // Every stored pair is joined on the inflated grid.
            let grid = g
                .map
                .world
                .occupancy_grid(REACH_RESOLUTION, REACH_INFLATION);
            let (label, _) = grid.components();
            let at = |p: Vec2| {
                let (i, j) = grid.cell_of(p).unwrap();
                label[j * grid.width + i]
            };
            for e in pairs(&g) {
                let s = at(Vec2::new(e.start.x, e.start.y));
                assert!(s != u32::MAX && s == at(e.target), "seed {seed}: {e:?}");
            }
        }
        let easy = generate(Kind::Rooms, 3, 0.0, 5, "m").unwrap();
        assert!((easy.narrowest_gap - 1.0).abs() < 1e-9);
        assert!(easy.map.world.bounds().size().x <= 6.0 + 1e-9);
    }

    #[test]
    fn files_load_back_to_the_same_world() {
        let g = generate(Kind::Corridors, 11, 0.8, 10, "corr").unwrap();
        assert!(g.yaml.contains("image: corr.pgm"));
        let again = Map::from_ros_str(&g.yaml, "corr.yaml", |img| {
            assert_eq!(img, "corr.pgm");
            Ok(g.pgm.clone())
        })
        .unwrap();
        assert_eq!(again.world.segments(), g.map.world.segments());
        let parsed = super::super::task::parse_pairs(&g.pairs_csv).unwrap();
        assert_eq!(parsed.len(), 10);
    }

    #[test]
    fn generated_worlds_are_never_the_benchmark() {
        let rooms = Map::builtin("rooms").unwrap();
        let rooms_raster = rooms.world.raster().unwrap();
        for seed in 0..6 {
            let g = generate(Kind::Mixed, seed, 1.0, 5, "m").unwrap();
            assert!(!BUILTIN_MAPS.contains(&g.map.name.as_str()));
            let r = g.map.world.raster().unwrap();
            assert!(r.cells != rooms_raster.cells || r.width != rooms_raster.width);
        }
    }

    #[test]
    fn specs_parse_and_bad_ones_are_named() {
        assert_eq!(
            parse_spec("generated:rooms:5"),
            Some(Ok((Kind::Rooms, Some(5))))
        );
        assert_eq!(parse_spec("generated:mixed"), Some(Ok((Kind::Mixed, None))));
        assert_eq!(parse_spec("rooms"), None);
        let e = parse_spec("generated:caves").unwrap().unwrap_err();
        assert!(e.contains("caves") && e.contains("corridors"), "{e}");
        assert!(parse_spec("generated:rooms:x").unwrap().is_err());
    }

    #[test]
    fn training_env_switches_generated_worlds_deterministically() {
        use crate::Env;
        use crate::diffdrive::{DiffDrive, DiffDriveConfig};
        let cfg = DiffDriveConfig {
            map: "generated:mixed".into(),
            regenerate_every: 2,
            curriculum_episodes: 4,
            ..Default::default()
        };
        let (mut a, mut b) = (
            DiffDrive::new(cfg.clone()).unwrap(),
            DiffDrive::new(cfg).unwrap(),
        );
        assert_eq!(a.map().name, "gen-mixed-0");
        let mut names = Vec::new();
        for k in 0..6 {
            let seed = (k == 0).then_some(5);
            a.reset(seed);
            b.reset(seed);
            assert_eq!(a.map().name, b.map().name);
            assert_eq!(a.pose(), b.pose());
            names.push(a.map().description.clone());
        }
        assert_eq!(names[0], names[1]);
        assert_ne!(names[1], names[2]);
        assert_eq!(names[2], names[3]);
        assert_ne!(names[3], names[4]);
        // The curriculum: easy first (difficulty 0.3), full from episode 4.
        assert!(names[0].contains("difficulty 0.30"), "{}", names[0]);
        assert!(names[4].contains("difficulty 1.00"), "{}", names[4]);
        // A list of maps is a pool: both are visited.
        let mut pool = DiffDrive::new(DiffDriveConfig {
            map: "train".into(),
            maps: vec!["utraps".into()],
            regenerate_every: 1,
            ..Default::default()
        })
        .unwrap();
        let mut seen = std::collections::BTreeSet::new();
        pool.reset(Some(1));
        for _ in 0..20 {
            pool.reset(None);
            seen.insert(pool.map().name.clone());
        }
        assert_eq!(seen.len(), 2, "{seen:?}");
        let e = DiffDrive::new(DiffDriveConfig {
            map: "generated:caves".into(),
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("caves"), "{e}");
    }

    #[test]
    fn curriculum_rises_to_one() {
        let c = Curriculum {
            start: 0.2,
            episodes: 100,
        };
        assert!((c.difficulty(0) - 0.2).abs() < 1e-12);
        assert!((c.difficulty(50) - 0.6).abs() < 1e-12);
        assert_eq!(c.difficulty(500), 1.0);
        assert_eq!(
            Curriculum {
                start: 0.0,
                episodes: 0
            }
            .difficulty(0),
            1.0
        );
    }
}
