//! The static world: obstacle geometry, a uniform-grid acceleration structure, exact ray
//! casting, collision and clearance queries, and occupancy grids for planners.
//!
//! Every obstacle is reduced to two primitives: **segments** (thin walls, and the edges of
//! solid rectangles, polygons and occupied raster cells) and **solid circles**. A
//! [`World`] buckets them into a uniform grid of square cells (Amanatides & Woo, "A fast
//! voxel traversal algorithm for ray tracing", Eurographics 1987): a ray walks the cells it
//! crosses in order and tests only the primitives stored there, stopping at the first cell
//! whose exit lies beyond the nearest hit found so far. The answer is exact (the nearest
//! intersection with the true geometry); the cost is proportional to the number of cells
//! crossed (range / cell size) times the primitives per cell, independent of the map's total
//! size. Disc queries (collision, clearance) visit only the cells under the disc.
//!
//! Limits: a primitive spanning many cells is stored in each of them, so memory grows with
//! total wall length / cell size; whether a point lies *inside* a solid is answered from the
//! solids themselves (polygons, circles) or from the raster of a grid map, not from the
//! segments.

use super::geometry::{Aabb, Circle, Segment, Vec2, point_in_polygon, ray_circle};

/// Cell states of a raster (an occupancy-grid map as loaded from an image).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellState {
    /// Known free.
    Free,
    /// Known occupied.
    Occupied,
    /// Unknown (treated as an obstacle: the robot may not enter it, the laser stops at it).
    Unknown,
}

/// An occupancy raster in the ROS `map_server` convention: `width × height` cells of side
/// `resolution`, row 0 at the **top** of the image (largest y), the lower-left corner of the
/// bottom-left cell at `origin`, rotated by `yaw` about it.
#[derive(Clone, Debug, PartialEq)]
pub struct Raster {
    /// Cells per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Cell side in metres.
    pub resolution: f64,
    /// World position of the lower-left corner of the image.
    pub origin: Vec2,
    /// Rotation of the image about `origin` (radians).
    pub yaw: f64,
    /// Row-major cells, top row first.
    pub cells: Vec<CellState>,
}

impl Raster {
    /// Whether the cell at column `c`, row-from-bottom `rb` blocks the robot; cells outside
    /// the image block too.
    fn blocked(&self, c: isize, rb: isize) -> bool {
        if c < 0 || rb < 0 || c as usize >= self.width || rb as usize >= self.height {
            return true;
        }
        let r = self.height - 1 - rb as usize;
        self.cells[r * self.width + c as usize] != CellState::Free
    }

    fn to_world(&self, local: Vec2) -> Vec2 {
        self.origin + local.rotated(self.yaw)
    }

    /// Whether the world point `p` lies in a non-free cell (or outside the image).
    pub fn blocked_at(&self, p: Vec2) -> bool {
        let l = (p - self.origin).rotated(-self.yaw);
        self.blocked(
            (l.x / self.resolution).floor() as isize,
            (l.y / self.resolution).floor() as isize,
        )
    }

    /// Number of free cells.
    pub fn free_cells(&self) -> usize {
        self.cells.iter().filter(|c| **c == CellState::Free).count()
    }

    /// The boundary between blocked and free cells as maximal straight segments, in world
    /// coordinates. Each horizontal and vertical cell edge with a free cell on one side and
    /// a blocked cell (or the image border) on the other is emitted, and collinear runs are
    /// merged, so a straight wall of any length is one segment.
    pub fn boundary_segments(&self) -> Vec<Segment> {
        let (w, h) = (self.width as isize, self.height as isize);
        let res = self.resolution;
        let mut out = Vec::new();
        let mut emit = |a: Vec2, b: Vec2| {
            out.push(Segment::new(self.to_world(a * res), self.to_world(b * res)));
        };
        // Horizontal edges at y = k (between rows-from-bottom k-1 and k).
        for k in 0..=h {
            let mut run: Option<isize> = None;
            for c in 0..=w {
                let edge = c < w && self.blocked(c, k - 1) != self.blocked(c, k);
                match (edge, run) {
                    (true, None) => run = Some(c),
                    (false, Some(s)) => {
                        emit(Vec2::new(s as f64, k as f64), Vec2::new(c as f64, k as f64));
                        run = None;
                    }
                    _ => {}
                }
            }
        }
        // Vertical edges at x = k.
        for k in 0..=w {
            let mut run: Option<isize> = None;
            for r in 0..=h {
                let edge = r < h && self.blocked(k - 1, r) != self.blocked(k, r);
                match (edge, run) {
                    (true, None) => run = Some(r),
                    (false, Some(s)) => {
                        emit(Vec2::new(k as f64, s as f64), Vec2::new(k as f64, r as f64));
                        run = None;
                    }
                    _ => {}
                }
            }
        }
        out
    }

    /// The world-space bounding box of the image.
    pub fn aabb(&self) -> Aabb {
        let (w, h) = (
            self.width as f64 * self.resolution,
            self.height as f64 * self.resolution,
        );
        let mut b = Aabb::empty();
        for c in [
            Vec2::new(0.0, 0.0),
            Vec2::new(w, 0.0),
            Vec2::new(0.0, h),
            Vec2::new(w, h),
        ] {
            let p = self.to_world(c);
            b.extend(&Aabb::new(p, p));
        }
        b
    }
}

/// A solid region of a vector map (for inside tests and drawing; its edges are also stored
/// as segments for ray casting).
#[derive(Clone, Debug, PartialEq)]
pub enum Solid {
    /// A simple polygon (a rectangle has four corners), either winding.
    Polygon(Vec<Vec2>),
}

/// One obstacle primitive, as offered by [`World::any_near`].
#[derive(Clone, Copy, Debug)]
pub enum Primitive<'a> {
    /// A wall segment.
    Segment(&'a Segment),
    /// A solid disc.
    Circle(&'a Circle),
}

/// Everything needed to build a [`World`].
#[derive(Clone, Debug, Default)]
pub struct WorldBuilder {
    bounds: Option<Aabb>,
    segments: Vec<Segment>,
    circles: Vec<Circle>,
    solids: Vec<Solid>,
    raster: Option<Raster>,
    cell_size: Option<f64>,
}

impl WorldBuilder {
    /// An empty world.
    pub fn new() -> Self {
        Self::default()
    }

    /// The region the robot may occupy (start and target positions are sampled in it; by
    /// default the bounding box of all obstacles).
    pub fn bounds(mut self, b: Aabb) -> Self {
        self.bounds = Some(b);
        self
    }

    /// Adds a wall of zero thickness.
    pub fn segment(mut self, s: Segment) -> Self {
        self.segments.push(s);
        self
    }

    /// Adds a solid disc.
    pub fn circle(mut self, c: Circle) -> Self {
        self.circles.push(c);
        self
    }

    /// Adds a solid polygon (its edges become segments).
    pub fn polygon(mut self, pts: Vec<Vec2>) -> Self {
        for i in 0..pts.len() {
            self.segments
                .push(Segment::new(pts[i], pts[(i + 1) % pts.len()]));
        }
        self.solids.push(Solid::Polygon(pts));
        self
    }

    /// Adds an axis-aligned solid rectangle.
    pub fn rect(self, min: Vec2, max: Vec2) -> Self {
        self.polygon(vec![
            min,
            Vec2::new(max.x, min.y),
            max,
            Vec2::new(min.x, max.y),
        ])
    }

    /// Uses an occupancy raster (its free/blocked boundary becomes segments).
    pub fn raster(mut self, r: Raster) -> Self {
        self.segments.extend(r.boundary_segments());
        self.raster = Some(r);
        self
    }

    /// The acceleration grid's cell side (default 0.5 m: about a corridor's width, which
    /// measured fewest instructions per scan on the built-in maps).
    pub fn cell_size(mut self, h: f64) -> Self {
        self.cell_size = Some(h);
        self
    }

    /// Builds the world and its acceleration grid.
    pub fn build(self) -> World {
        let mut all = Aabb::empty();
        for s in &self.segments {
            all.extend(&s.aabb());
        }
        for c in &self.circles {
            all.extend(&c.aabb());
        }
        if let Some(r) = &self.raster {
            all.extend(&r.aabb());
        }
        let bounds = self.bounds.unwrap_or(all);
        all.extend(&bounds);
        let grid = Grid::build(
            all.inflated(0.01),
            self.cell_size.unwrap_or(0.5),
            &self.segments,
            &self.circles,
        );
        World {
            bounds,
            seg_data: self
                .segments
                .iter()
                .map(|s| [s.a.x, s.a.y, s.b.x - s.a.x, s.b.y - s.a.y])
                .collect(),
            segments: self.segments,
            circles: self.circles,
            solids: self.solids,
            raster: self.raster,
            grid,
        }
    }
}

/// The uniform grid: for each cell, the indices of the primitives touching it
/// (compressed rows: `items[start[c]..start[c + 1]]`). Index `i < n_segments` is segment
/// `i`, otherwise circle `i - n_segments`.
#[derive(Clone, Debug)]
struct Grid {
    origin: Vec2,
    cell: f64,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
    n_segments: u32,
    /// Per cell, its Chebyshev distance (in cells) to the nearest non-empty cell, capped:
    /// a ray in a cell with `skip = m ≥ 2` may jump across the `(2m − 1)²` empty block
    /// around it (empty-space skipping).
    skip: Vec<u16>,
}

impl Grid {
    fn build(area: Aabb, cell: f64, segments: &[Segment], circles: &[Circle]) -> Grid {
        let size = area.size();
        let nx = ((size.x / cell).ceil() as usize).max(1);
        let ny = ((size.y / cell).ceil() as usize).max(1);
        let mut g = Grid {
            origin: area.min,
            cell,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            start: Vec::new(),
            items: Vec::new(),
            n_segments: segments.len() as u32,
            skip: Vec::new(),
        };
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (i, s) in segments.iter().enumerate() {
            let (x0, y0, x1, y1) = g.cell_range(&s.aabb().inflated(1e-9));
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    if s.intersects_aabb(&g.cell_box(ix, iy).inflated(1e-9)) {
                        buckets[iy * nx + ix].push(i as u32);
                    }
                }
            }
        }
        for (i, c) in circles.iter().enumerate() {
            let (x0, y0, x1, y1) = g.cell_range(&c.aabb());
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    if g.cell_box(ix, iy).distance(c.center) <= c.radius {
                        buckets[iy * nx + ix].push(g.n_segments + i as u32);
                    }
                }
            }
        }
        g.skip = chebyshev_distance(&buckets, nx, ny);
        g.start.reserve(nx * ny + 1);
        g.start.push(0);
        for b in &buckets {
            g.items.extend_from_slice(b);
            g.start.push(g.items.len() as u32);
        }
        g
    }

    fn cell_box(&self, ix: usize, iy: usize) -> Aabb {
        let min = self.origin + Vec2::new(ix as f64 * self.cell, iy as f64 * self.cell);
        Aabb {
            min,
            max: min + Vec2::new(self.cell, self.cell),
        }
    }

    #[inline]
    fn clamp_x(&self, x: f64) -> usize {
        // Truncation is floor for the non-negative values left after `max(0)` (and cheaper).
        (((x - self.origin.x) * self.inv_cell).max(0.0) as usize).min(self.nx - 1)
    }

    #[inline]
    fn clamp_y(&self, y: f64) -> usize {
        (((y - self.origin.y) * self.inv_cell).max(0.0) as usize).min(self.ny - 1)
    }

    /// Inclusive cell index ranges covering `b` (clamped to the grid).
    #[inline]
    fn cell_range(&self, b: &Aabb) -> (usize, usize, usize, usize) {
        (
            self.clamp_x(b.min.x),
            self.clamp_y(b.min.y),
            self.clamp_x(b.max.x),
            self.clamp_y(b.max.y),
        )
    }

    #[inline]
    fn cell_items(&self, ix: usize, iy: usize) -> &[u32] {
        let c = iy * self.nx + ix;
        &self.items[self.start[c] as usize..self.start[c + 1] as usize]
    }

    fn area(&self) -> Aabb {
        Aabb {
            min: self.origin,
            max: self.origin + Vec2::new(self.nx as f64 * self.cell, self.ny as f64 * self.cell),
        }
    }
}

/// Above this many primitives [`World::cast_circle_fan`] gathers candidates from the grid
/// instead of visiting every primitive.
const FAN_BRUTE_LIMIT: usize = 400;

/// Reusable scratch space for [`World::cast_circle_fan`].
#[derive(Clone, Debug, Default)]
pub struct FanScratch {
    seen: Vec<bool>,
    list: Vec<u32>,
}

/// A static 2D world: obstacles, the region the robot may use, and fast queries on them.
///
/// ```
/// use navrl_env::diffdrive::geometry::Vec2;
/// use navrl_env::diffdrive::world::WorldBuilder;
/// // One square pillar; the ray from 1 m to its left hits it 1 m away.
/// let world = WorldBuilder::new()
///     .rect(Vec2::new(1.0, 1.0), Vec2::new(1.5, 1.5))
///     .build();
/// let d = world.cast_ray(Vec2::new(0.0, 1.25), Vec2::new(1.0, 0.0), 3.5);
/// assert!((d - 1.0).abs() < 1e-12);
/// ```
#[derive(Clone, Debug)]
pub struct World {
    bounds: Aabb,
    segments: Vec<Segment>,
    /// `[a.x, a.y, (b - a).x, (b - a).y]` per segment: what the ray test needs, contiguous.
    seg_data: Vec<[f64; 4]>,
    circles: Vec<Circle>,
    solids: Vec<Solid>,
    raster: Option<Raster>,
    grid: Grid,
}

impl World {
    /// The region the robot may use.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// All wall segments (thin walls and the edges of solids and raster obstacles).
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The solid discs.
    pub fn circles(&self) -> &[Circle] {
        &self.circles
    }

    /// The solid polygons of a vector map.
    pub fn solids(&self) -> &[Solid] {
        &self.solids
    }

    /// The raster of a grid map.
    pub fn raster(&self) -> Option<&Raster> {
        self.raster.as_ref()
    }

    /// The distance along the ray from `o` in unit direction `d` to the nearest obstacle,
    /// or `max_range` if none is nearer. Exact: see the module doc for the traversal.
    pub fn cast_ray(&self, o: Vec2, d: Vec2, max_range: f64) -> f64 {
        let g = &self.grid;
        // Clip the ray to the grid's box (slab test).
        let area = g.area();
        let (mut t0, mut t1) = (0.0f64, max_range);
        for (oc, dc, lo, hi) in [
            (o.x, d.x, area.min.x, area.max.x),
            (o.y, d.y, area.min.y, area.max.y),
        ] {
            if dc == 0.0 {
                if oc < lo || oc > hi {
                    return max_range;
                }
            } else {
                let (a, b) = ((lo - oc) / dc, (hi - oc) / dc);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
        }
        if t0 > t1 {
            return max_range;
        }
        let p = o + d * t0;
        let mut ix = g.clamp_x(p.x) as isize;
        let mut iy = g.clamp_y(p.y) as isize;
        let (step_x, step_y) = (
            if d.x >= 0.0 { 1isize } else { -1 },
            if d.y >= 0.0 { 1isize } else { -1 },
        );
        let next_boundary = |i: isize, step: isize, org: f64| {
            org + (if step > 0 { i + 1 } else { i }) as f64 * g.cell
        };
        let mut t_max_x = if d.x == 0.0 {
            f64::INFINITY
        } else {
            (next_boundary(ix, step_x, g.origin.x) - o.x) / d.x
        };
        let mut t_max_y = if d.y == 0.0 {
            f64::INFINITY
        } else {
            (next_boundary(iy, step_y, g.origin.y) - o.y) / d.y
        };
        let t_delta_x = if d.x == 0.0 {
            f64::INFINITY
        } else {
            g.cell / d.x.abs()
        };
        let t_delta_y = if d.y == 0.0 {
            f64::INFINITY
        } else {
            g.cell / d.y.abs()
        };
        let mut best = max_range;
        // The traversal proper: test this cell's primitives, then step to the neighbour
        // whose boundary the ray crosses first.
        loop {
            let k = g.skip[iy as usize * g.nx + ix as usize] as isize - 1;
            if k >= 1 {
                // Empty-space skipping: every cell within Chebyshev distance k is empty, so
                // jump to where the ray leaves that block and resume the walk there.
                let bx = g.origin.x + (if d.x > 0.0 { ix + k + 1 } else { ix - k }) as f64 * g.cell;
                let by = g.origin.y + (if d.y > 0.0 { iy + k + 1 } else { iy - k }) as f64 * g.cell;
                let tx = if d.x == 0.0 {
                    f64::INFINITY
                } else {
                    (bx - o.x) / d.x
                };
                let ty = if d.y == 0.0 {
                    f64::INFINITY
                } else {
                    (by - o.y) / d.y
                };
                let te = tx.min(ty);
                if te >= t1 || best <= te {
                    break;
                }
                if tx <= ty {
                    let ny = (g.clamp_y(o.y + d.y * te) as isize).clamp(iy - k, iy + k);
                    ix += step_x * (k + 1);
                    iy = ny;
                } else {
                    let nx = (g.clamp_x(o.x + d.x * te) as isize).clamp(ix - k, ix + k);
                    iy += step_y * (k + 1);
                    ix = nx;
                }
                if ix < 0 || iy < 0 || ix as usize >= g.nx || iy as usize >= g.ny {
                    break;
                }
                if d.x != 0.0 {
                    t_max_x = (next_boundary(ix, step_x, g.origin.x) - o.x) / d.x;
                }
                if d.y != 0.0 {
                    t_max_y = (next_boundary(iy, step_y, g.origin.y) - o.y) / d.y;
                }
                continue;
            }
            for &it in g.cell_items(ix as usize, iy as usize) {
                if it < g.n_segments {
                    // `ray_segment` without its divisions: with `denom = d × e`, a hit needs
                    // `t·denom = w × e` and `s·denom = w × d` in range; compare before dividing.
                    let [ax, ay, ex, ey] = self.seg_data[it as usize];
                    let denom = d.x * ey - d.y * ex;
                    let (wx, wy) = (ax - o.x, ay - o.y);
                    let tn = wx * ey - wy * ex;
                    let sn = wx * d.y - wy * d.x;
                    let (tn, sn, den) = if denom > 0.0 {
                        (tn, sn, denom)
                    } else {
                        (-tn, -sn, -denom)
                    };
                    if den > 1e-12 && tn >= 0.0 && sn >= 0.0 && sn <= den && tn < best * den {
                        best = tn / den;
                    }
                } else if let Some(t) =
                    ray_circle(o, d, &self.circles[(it - g.n_segments) as usize])
                    && t < best
                {
                    best = t;
                }
            }
            let t_exit = t_max_x.min(t_max_y);
            if best <= t_exit || t_exit >= t1 {
                break;
            }
            if t_max_x < t_max_y {
                ix += step_x;
                t_max_x += t_delta_x;
                if ix < 0 || ix as usize >= g.nx {
                    break;
                }
            } else {
                iy += step_y;
                t_max_y += t_delta_y;
                if iy < 0 || iy as usize >= g.ny {
                    break;
                }
            }
        }
        best
    }

    /// Casts a full circle of `n` rays from `o`: ray `k` points at angle `phi0 + k·2π/n`
    /// with unit direction `dirs[k]`, and `out[k]` receives its range (at most `max_range`).
    /// The same exact answers as `n` calls of [`World::cast_ray`], computed the other way
    /// round (an *angular sweep*): each primitive within range is visited once and tested only
    /// against the rays inside the angle it subtends (padded by one ray each side), so the
    /// cost is `O(primitives in range + Σ rays per primitive)` instead of `O(n · cells)`,
    /// which wins for dense scans (360 beams). `scratch` holds the de-duplication marks for
    /// large maps and may be reused across calls.
    pub fn cast_circle_fan(
        &self,
        o: Vec2,
        phi0: f64,
        dirs: &[Vec2],
        max_range: f64,
        scratch: &mut FanScratch,
        out: &mut [f64],
    ) {
        use std::f64::consts::TAU;
        let n = dirs.len();
        debug_assert_eq!(out.len(), n);
        out.fill(max_range);
        if n == 0 {
            return;
        }
        let step = TAU / n as f64;
        let inv_step = 1.0 / step;
        let seg_count = self.segments.len();
        let visit = |it: usize, out: &mut [f64]| {
            // The angular interval [start, start + width] (relative to phi0) to test.
            let (start, width) = if it < seg_count {
                let s = &self.segments[it];
                let d2 = s.distance2(o);
                if d2 >= max_range * max_range {
                    return;
                }
                if d2 < 1e-18 {
                    (0.0, TAU)
                } else {
                    let (ra, rb) = (s.a - o, s.b - o);
                    let pa = ra.y.atan2(ra.x);
                    let span = super::geometry::wrap_angle(rb.y.atan2(rb.x) - pa);
                    if span >= 0.0 {
                        (pa - phi0, span)
                    } else {
                        (pa + span - phi0, -span)
                    }
                }
            } else {
                let c = &self.circles[it - seg_count];
                let rc = c.center - o;
                let dc = rc.norm();
                if dc - c.radius >= max_range {
                    return;
                }
                if dc <= c.radius {
                    (0.0, TAU)
                } else {
                    let half = (c.radius / dc).asin();
                    (rc.y.atan2(rc.x) - half - phi0, 2.0 * half)
                }
            };
            let (i0, i1) = if width >= TAU - 1e-12 {
                (0isize, n as isize - 1)
            } else {
                (
                    (start * inv_step).floor() as isize - 1,
                    ((start + width) * inv_step).ceil() as isize + 1,
                )
            };
            let count = (i1 - i0 + 1).min(n as isize);
            let first = i0.rem_euclid(n as isize) as usize;
            for j in 0..count as usize {
                let k = (first + j) % n;
                let d = dirs[k];
                if it < seg_count {
                    let [ax, ay, ex, ey] = self.seg_data[it];
                    let denom = d.x * ey - d.y * ex;
                    let (wx, wy) = (ax - o.x, ay - o.y);
                    let tn = wx * ey - wy * ex;
                    let sn = wx * d.y - wy * d.x;
                    let (tn, sn, den) = if denom > 0.0 {
                        (tn, sn, denom)
                    } else {
                        (-tn, -sn, -denom)
                    };
                    if den > 1e-12 && tn >= 0.0 && sn >= 0.0 && sn <= den && tn < out[k] * den {
                        out[k] = tn / den;
                    }
                } else if let Some(t) = ray_circle(o, d, &self.circles[it - seg_count])
                    && t < out[k]
                {
                    out[k] = t;
                }
            }
        };
        let total = seg_count + self.circles.len();
        if total <= FAN_BRUTE_LIMIT {
            for it in 0..total {
                visit(it, out);
            }
            return;
        }
        // Large maps: gather the primitives in the cells within range, each once.
        scratch.seen.resize(total, false);
        scratch.list.clear();
        let g = &self.grid;
        let (x0, y0, x1, y1) = g.cell_range(&Aabb::new(o, o).inflated(max_range));
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                for &it in g.cell_items(ix, iy) {
                    let it = it as usize;
                    if !scratch.seen[it] {
                        scratch.seen[it] = true;
                        scratch.list.push(it as u32);
                    }
                }
            }
        }
        for &it in &scratch.list {
            scratch.seen[it as usize] = false;
            visit(it as usize, out);
        }
    }

    /// Whether a disc of `radius` at `p` overlaps an obstacle (touching counts as free).
    pub fn disc_collides(&self, p: Vec2, radius: f64) -> bool {
        let g = &self.grid;
        let r2 = radius * radius;
        let (x0, y0, x1, y1) = g.cell_range(&Aabb::new(p, p).inflated(radius));
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                for &it in g.cell_items(ix, iy) {
                    let hit = if it < g.n_segments {
                        self.segments[it as usize].distance2(p) < r2
                    } else {
                        let c = &self.circles[(it - g.n_segments) as usize];
                        (p - c.center).norm() < radius + c.radius
                    };
                    if hit {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Whether `pred` holds for any primitive stored in the cells under the disc of `radius`
    /// around `p` (a primitive may be offered more than once). The building block of
    /// footprint tests other than a disc.
    pub fn any_near(
        &self,
        p: Vec2,
        radius: f64,
        mut pred: impl FnMut(Primitive<'_>) -> bool,
    ) -> bool {
        let g = &self.grid;
        let (x0, y0, x1, y1) = g.cell_range(&Aabb::new(p, p).inflated(radius));
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                for &it in g.cell_items(ix, iy) {
                    let prim = if it < g.n_segments {
                        Primitive::Segment(&self.segments[it as usize])
                    } else {
                        Primitive::Circle(&self.circles[(it - g.n_segments) as usize])
                    };
                    if pred(prim) {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Whether the segment `s` crosses any obstacle primitive.
    pub fn segment_collides(&self, s: &Segment) -> bool {
        let g = &self.grid;
        let (x0, y0, x1, y1) = g.cell_range(&s.aabb());
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                for &it in g.cell_items(ix, iy) {
                    let hit = if it < g.n_segments {
                        segments_intersect(s, &self.segments[it as usize])
                    } else {
                        let c = &self.circles[(it - g.n_segments) as usize];
                        s.distance(c.center) < c.radius
                    };
                    if hit {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// The distance from `p` to the nearest obstacle primitive, capped at `max` (the search
    /// visits only cells within `max` of `p`). Inside a solid this is the distance to its
    /// boundary; combine with [`World::inside_solid`].
    pub fn clearance(&self, p: Vec2, max: f64) -> f64 {
        let g = &self.grid;
        let mut best2 = max * max;
        let (x0, y0, x1, y1) = g.cell_range(&Aabb::new(p, p).inflated(max));
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                for &it in g.cell_items(ix, iy) {
                    let d2 = if it < g.n_segments {
                        self.segments[it as usize].distance2(p)
                    } else {
                        let c = &self.circles[(it - g.n_segments) as usize];
                        let d = c.distance(p);
                        d * d
                    };
                    best2 = best2.min(d2);
                }
            }
        }
        best2.sqrt()
    }

    /// Whether `p` lies inside a solid obstacle (a polygon, a disc, or a blocked raster
    /// cell).
    pub fn inside_solid(&self, p: Vec2) -> bool {
        if let Some(r) = &self.raster
            && r.blocked_at(p)
        {
            return true;
        }
        if self
            .circles
            .iter()
            .any(|c| (p - c.center).norm2() < c.radius * c.radius)
        {
            return true;
        }
        self.solids.iter().any(|s| match s {
            Solid::Polygon(pts) => point_in_polygon(p, pts),
        })
    }

    /// Whether a robot disc of radius `clearance` centred at `p` fits: inside the bounds, not
    /// inside a solid, and at least `clearance` from every obstacle. This is the free-space
    /// query planners and samplers use.
    pub fn is_free(&self, p: Vec2, clearance: f64) -> bool {
        self.bounds.inflated(-clearance).contains(p)
            && !self.inside_solid(p)
            && self.clearance(p, clearance) >= clearance
    }

    /// An occupancy grid of the world at `resolution` metres per cell covering the bounds,
    /// with obstacles inflated by `inflation` metres (use the robot radius plus a margin for
    /// a planner). A cell is blocked when its centre is not [`World::is_free`] for a disc of
    /// radius `inflation + resolution / 2`, so no blocked-cell-free path passes closer than
    /// `inflation` to an obstacle.
    pub fn occupancy_grid(&self, resolution: f64, inflation: f64) -> OccupancyGrid {
        assert!(
            resolution > 0.0,
            "occupancy grid resolution must be positive"
        );
        let size = self.bounds.size();
        let width = ((size.x / resolution).ceil() as usize).max(1);
        let height = ((size.y / resolution).ceil() as usize).max(1);
        let r = inflation + resolution / 2.0;
        let mut blocked = Vec::with_capacity(width * height);
        for j in 0..height {
            for i in 0..width {
                let c = self.bounds.min
                    + Vec2::new((i as f64 + 0.5) * resolution, (j as f64 + 0.5) * resolution);
                blocked.push(!self.is_free(c, r));
            }
        }
        OccupancyGrid {
            origin: self.bounds.min,
            resolution,
            width,
            height,
            blocked,
        }
    }
}

/// The Chebyshev distance transform of the empty cells: two chamfer passes with unit
/// weights over the 8-neighbourhood, exact for this metric (Rosenfeld & Pfaltz 1966).
fn chebyshev_distance(buckets: &[Vec<u32>], nx: usize, ny: usize) -> Vec<u16> {
    let cap = u16::try_from(nx.max(ny)).unwrap_or(u16::MAX - 1);
    let mut d: Vec<u16> = buckets
        .iter()
        .map(|b| if b.is_empty() { cap } else { 0 })
        .collect();
    let at = |d: &[u16], x: isize, y: isize| -> u16 {
        if x < 0 || y < 0 || x as usize >= nx || y as usize >= ny {
            cap
        } else {
            d[y as usize * nx + x as usize]
        }
    };
    for y in 0..ny as isize {
        for x in 0..nx as isize {
            let m = at(&d, x - 1, y)
                .min(at(&d, x - 1, y - 1))
                .min(at(&d, x, y - 1))
                .min(at(&d, x + 1, y - 1));
            let c = &mut d[y as usize * nx + x as usize];
            *c = (*c).min(m.saturating_add(1)).min(cap);
        }
    }
    for y in (0..ny as isize).rev() {
        for x in (0..nx as isize).rev() {
            let m = at(&d, x + 1, y)
                .min(at(&d, x + 1, y + 1))
                .min(at(&d, x, y + 1))
                .min(at(&d, x - 1, y + 1));
            let c = &mut d[y as usize * nx + x as usize];
            *c = (*c).min(m.saturating_add(1)).min(cap);
        }
    }
    d
}

/// Whether two segments intersect (proper crossings and touching both count).
fn segments_intersect(p: &Segment, q: &Segment) -> bool {
    let d1 = p.b - p.a;
    let d2 = q.b - q.a;
    let denom = d1.cross(d2);
    let w = q.a - p.a;
    if denom.abs() < 1e-15 {
        // Parallel: intersect only if collinear and overlapping.
        return w.cross(d1).abs() < 1e-12 && q.distance2(p.a).min(p.distance2(q.a)) < 1e-18;
    }
    let t = w.cross(d2) / denom;
    let u = w.cross(d1) / denom;
    (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)
}

/// A planner's view of a world: square cells, blocked or free. Cell `(i, j)` has its
/// lower-left corner at `origin + (i, j) · resolution`; row `j = 0` is at the bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    /// World position of the lower-left corner of cell `(0, 0)`.
    pub origin: Vec2,
    /// Cell side in metres.
    pub resolution: f64,
    /// Cells per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Row-major, bottom row first: `blocked[j * width + i]`.
    pub blocked: Vec<bool>,
}

impl OccupancyGrid {
    /// Whether cell `(i, j)` is blocked (cells outside the grid are).
    pub fn is_blocked(&self, i: isize, j: isize) -> bool {
        if i < 0 || j < 0 || i as usize >= self.width || j as usize >= self.height {
            return true;
        }
        self.blocked[j as usize * self.width + i as usize]
    }

    /// The cell containing world point `p`, if inside the grid.
    pub fn cell_of(&self, p: Vec2) -> Option<(usize, usize)> {
        let l = (p - self.origin) * (1.0 / self.resolution);
        (l.x >= 0.0 && l.y >= 0.0 && (l.x as usize) < self.width && (l.y as usize) < self.height)
            .then_some((l.x as usize, l.y as usize))
    }

    /// The world position of the centre of cell `(i, j)`.
    pub fn center(&self, i: usize, j: usize) -> Vec2 {
        self.origin
            + Vec2::new(
                (i as f64 + 0.5) * self.resolution,
                (j as f64 + 0.5) * self.resolution,
            )
    }

    /// The number of free cells.
    pub fn free_cells(&self) -> usize {
        self.blocked.iter().filter(|b| !**b).count()
    }

    /// The 4-connected components of the free cells: a label per cell (`u32::MAX` for
    /// blocked cells, else `0..n`) and each component's cell count. Two free cells are
    /// joined by a blocked-cell-free path exactly when their labels agree. One breadth-first
    /// pass, O(cells).
    pub fn components(&self) -> (Vec<u32>, Vec<usize>) {
        let (w, h) = (self.width, self.height);
        let mut label = vec![u32::MAX; w * h];
        let mut sizes = Vec::new();
        let mut queue = std::collections::VecDeque::new();
        for seed in 0..w * h {
            if self.blocked[seed] || label[seed] != u32::MAX {
                continue;
            }
            let id = sizes.len() as u32;
            label[seed] = id;
            queue.push_back(seed);
            let mut n = 0;
            while let Some(u) = queue.pop_front() {
                n += 1;
                let (i, j) = (u % w, u / w);
                let mut visit = |v: usize| {
                    if !self.blocked[v] && label[v] == u32::MAX {
                        label[v] = id;
                        queue.push_back(v);
                    }
                };
                if i > 0 {
                    visit(u - 1);
                }
                if i + 1 < w {
                    visit(u + 1);
                }
                if j > 0 {
                    visit(u - w);
                }
                if j + 1 < h {
                    visit(u + w);
                }
            }
            sizes.push(n);
        }
        (label, sizes)
    }
}

#[cfg(test)]
mod tests {
    use super::super::geometry::ray_segment;
    use super::*;

    fn room() -> World {
        WorldBuilder::new()
            .bounds(Aabb::new(Vec2::new(0.0, 0.0), Vec2::new(4.0, 3.0)))
            .segment(Segment::new(Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0)))
            .segment(Segment::new(Vec2::new(4.0, 0.0), Vec2::new(4.0, 3.0)))
            .segment(Segment::new(Vec2::new(4.0, 3.0), Vec2::new(0.0, 3.0)))
            .segment(Segment::new(Vec2::new(0.0, 3.0), Vec2::new(0.0, 0.0)))
            .circle(Circle::new(Vec2::new(2.0, 2.0), 0.3))
            .rect(Vec2::new(1.0, 0.5), Vec2::new(1.4, 0.9))
            .build()
    }

    /// Brute force over every primitive: the reference the grid traversal must match.
    fn brute(w: &World, o: Vec2, d: Vec2, max: f64) -> f64 {
        let mut best = max;
        for s in w.segments() {
            if let Some(t) = ray_segment(o, d, s) {
                best = best.min(t);
            }
        }
        for c in w.circles() {
            if let Some(t) = ray_circle(o, d, c) {
                best = best.min(t);
            }
        }
        best
    }

    #[test]
    fn grid_traversal_matches_brute_force() {
        let w = room();
        for k in 0..720 {
            let d = Vec2::from_angle(k as f64 * std::f64::consts::TAU / 720.0);
            for o in [
                Vec2::new(0.5, 2.5),
                Vec2::new(3.1, 1.7),
                Vec2::new(2.0, 1.0),
            ] {
                let a = w.cast_ray(o, d, 3.5);
                let b = brute(&w, o, d, 3.5);
                assert!(
                    (a - b).abs() < 1e-9,
                    "ray {k} from {o:?}: grid {a} brute {b}"
                );
            }
        }
    }

    #[test]
    fn circle_fan_matches_single_rays() {
        // A small world (visits every primitive) and a raster-sized one (gathers from cells).
        let mut big = WorldBuilder::new();
        for k in 0..500 {
            let x = (k % 25) as f64 * 0.4;
            let y = (k / 25) as f64 * 0.5;
            big = big.segment(Segment::new(Vec2::new(x, y), Vec2::new(x + 0.2, y + 0.1)));
        }
        for w in [
            room(),
            big.circle(Circle::new(Vec2::new(3.3, 3.3), 0.2)).build(),
        ] {
            let mut scratch = FanScratch::default();
            for (n, o, phi0) in [
                (360, Vec2::new(0.5, 2.5), 0.3),
                (360, Vec2::new(3.1, 1.7), -3.0),
                (7, Vec2::new(2.0, 1.0), 1.0),
                (360, Vec2::new(2.05, 1.23), 0.0),
            ] {
                let dirs: Vec<Vec2> = (0..n)
                    .map(|k| Vec2::from_angle(phi0 + k as f64 * std::f64::consts::TAU / n as f64))
                    .collect();
                let mut out = vec![0.0; n];
                w.cast_circle_fan(o, phi0, &dirs, 3.5, &mut scratch, &mut out);
                for (k, d) in dirs.iter().enumerate() {
                    let single = w.cast_ray(o, *d, 3.5);
                    assert!(
                        (out[k] - single).abs() < 1e-9,
                        "beam {k}: fan {} ray {single}",
                        out[k]
                    );
                }
            }
        }
    }

    #[test]
    fn known_distances_and_queries() {
        let w = room();
        let d = w.cast_ray(Vec2::new(0.5, 2.0), Vec2::new(1.0, 0.0), 3.5);
        assert!((d - 1.2).abs() < 1e-12, "{d}");
        let d = w.cast_ray(Vec2::new(0.5, 2.0), Vec2::new(-1.0, 0.0), 3.5);
        assert!((d - 0.5).abs() < 1e-12);
        assert!(w.inside_solid(Vec2::new(1.2, 0.7)));
        assert!(w.inside_solid(Vec2::new(2.0, 2.1)));
        assert!(!w.is_free(Vec2::new(1.2, 0.7), 0.1));
        assert!(w.is_free(Vec2::new(3.0, 1.5), 0.3));
        assert!(!w.is_free(Vec2::new(3.85, 1.5), 0.2));
        assert!(w.disc_collides(Vec2::new(2.0, 1.6), 0.105));
        assert!(!w.disc_collides(Vec2::new(2.0, 1.5), 0.105));
        assert!((w.clearance(Vec2::new(2.0, 1.5), 1.0) - 0.2).abs() < 1e-12);
        let g = w.occupancy_grid(0.1, 0.1);
        assert!(g.is_blocked(0, 0) && !g.is_blocked(30, 15));
        assert!(g.is_blocked(12, 7), "the rectangle's cells are blocked");
    }

    #[test]
    fn raster_boundary_is_merged_and_exact() {
        // 4 × 3 cells of 0.5 m: a free 2 × 1 pocket inside blocked cells.
        use CellState::{Free as F, Occupied as O};
        let r = Raster {
            width: 4,
            height: 3,
            resolution: 0.5,
            origin: Vec2::new(-1.0, 0.0),
            yaw: 0.0,
            cells: vec![O, O, O, O, O, F, F, O, O, O, O, O],
        };
        let segs = r.boundary_segments();
        assert_eq!(segs.len(), 4, "{segs:?}");
        let w = WorldBuilder::new().raster(r).build();
        // The pocket spans x in [-0.5, 0.5], y in [0.5, 1.0].
        let d = w.cast_ray(Vec2::new(0.0, 0.75), Vec2::new(1.0, 0.0), 3.5);
        assert!((d - 0.5).abs() < 1e-12);
        assert!(w.inside_solid(Vec2::new(0.8, 0.75)));
        assert!(!w.inside_solid(Vec2::new(0.2, 0.75)));
    }
}
