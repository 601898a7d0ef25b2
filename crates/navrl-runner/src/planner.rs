//! A global path planner for the learned low-level controller: Theta* on an inflated
//! occupancy grid, with waypoints a fixed spacing apart.
//!
//! The poster's third claim is that the mapless policy works as the low-level controller under
//! a global planner. The planner knows the map; the agent still sees only its laser and the
//! current waypoint as its target.
//!
//! 1. **Inflation**: every free cell closer than `inflation` metres (robot radius plus a margin)
//!    to an occupied cell is blocked, using the exact Euclidean distance transform of
//!    Felzenszwalb & Huttenlocher ("Distance Transforms of Sampled Functions", 2012), O(cells).
//! 2. **Search**: Theta* (Nash, Daniel, Koenig & Felner, AAAI 2007), A* on the 8-connected grid
//!    whose parent pointers shortcut along lines of sight, giving any-angle paths. O(cells log
//!    cells) heap operations, each with a line-of-sight check along a supercover line.
//! 3. **Waypoints**: the path is resampled every `spacing` metres, ending at the goal itself.
//!
//! If the start or goal cell is blocked after inflation (the robot starts hugging a wall), the
//! search starts from or ends at the nearest unblocked cell instead; an unreachable goal is an
//! error, not a silent straight line.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// An occupancy grid in world coordinates. Cell `(i, j)` (column `i`, row `j`) covers
/// `[origin_x + i·res, origin_x + (i+1)·res) × [origin_y + j·res, origin_y + (j+1)·res)`; row 0 is
/// at the lowest y (ROS's convention for the map origin).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Metres per cell.
    pub resolution: f64,
    /// World coordinates of the corner of cell (0, 0).
    pub origin: [f64; 2],
    /// Row-major occupancy, `width × height` entries.
    pub occupied: Vec<bool>,
}

/// Why planning failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The start or goal lies outside the grid.
    #[error("{which} ({x:.2}, {y:.2}) is outside the map")]
    OutsideMap {
        /// `"start"` or `"goal"`.
        which: &'static str,
        /// x coordinate.
        x: f64,
        /// y coordinate.
        y: f64,
    },
    /// No free cell connects start and goal once obstacles are inflated.
    #[error("no path from ({0:.2}, {1:.2}) to ({2:.2}, {3:.2}) after inflating obstacles")]
    NoPath(f64, f64, f64, f64),
}

/// A planner over one map: the inflated grid is computed once and reused for every query.
#[derive(Debug, Clone)]
pub struct Planner {
    grid: OccupancyGrid,
    blocked: Vec<bool>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    cell: usize,
}

impl Eq for Open {}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Open {
    // Min-heap on f, ties broken by cell index so the search is deterministic.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| other.cell.cmp(&self.cell))
    }
}

/// One-dimensional squared Euclidean distance transform (Felzenszwalb & Huttenlocher).
/// `f` holds 0 at sites and a large value elsewhere; the result is written to `d`.
fn edt_1d(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        loop {
            let p = v[k];
            let s = ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q - p) as f64);
            if s <= z[k] && k > 0 {
                k -= 1;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f64::INFINITY;
                break;
            }
        }
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        *dq = (q as f64 - p as f64).powi(2) + f[p];
    }
}

/// Squared distance (in cells) from every cell to the nearest occupied cell.
fn squared_distance_to_occupied(grid: &OccupancyGrid) -> Vec<f64> {
    let (w, h) = (grid.width, grid.height);
    let big = ((w * w + h * h) as f64 + 1.0) * 4.0;
    let mut out: Vec<f64> = grid
        .occupied
        .iter()
        .map(|&o| if o { 0.0 } else { big })
        .collect();
    let n = w.max(h);
    let (mut f, mut d, mut v, mut z) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0usize; n],
        vec![0.0; n + 1],
    );
    for j in 0..h {
        f[..w].copy_from_slice(&out[j * w..(j + 1) * w]);
        edt_1d(&f[..w], &mut d[..w], &mut v[..w], &mut z[..=w]);
        out[j * w..(j + 1) * w].copy_from_slice(&d[..w]);
    }
    for i in 0..w {
        for j in 0..h {
            f[j] = out[j * w + i];
        }
        edt_1d(&f[..h], &mut d[..h], &mut v[..h], &mut z[..=h]);
        for j in 0..h {
            out[j * w + i] = d[j];
        }
    }
    out
}

impl Planner {
    /// Prepares a planner: cells closer than `inflation` metres to an obstacle are blocked
    /// (the distance is measured between cell centres).
    pub fn new(grid: OccupancyGrid, inflation: f64) -> Self {
        assert_eq!(grid.occupied.len(), grid.width * grid.height);
        let d2 = squared_distance_to_occupied(&grid);
        Self::from_distances(grid, &d2, inflation)
    }

    /// [`Planner::new`] from the grid's squared distance transform (in cells², as
    /// `squared_distance_to_occupied` gives it), so several inflations share one transform.
    fn from_distances(grid: OccupancyGrid, d2: &[f64], inflation: f64) -> Self {
        let limit = (inflation / grid.resolution).powi(2);
        let blocked = d2.iter().map(|&d2| d2 < limit).collect();
        Self { grid, blocked }
    }

    /// This planner with every free cell whose centre satisfies `forbid` blocked as well
    /// (e.g. the cells of a region the robot must not enter). O(cells).
    pub fn with_blocked(&self, forbid: impl Fn([f64; 2]) -> bool) -> Self {
        let mut out = self.clone();
        for c in 0..out.blocked.len() {
            if !out.blocked[c] && forbid(self.centre(c)) {
                out.blocked[c] = true;
            }
        }
        out
    }

    /// The grid's cell size, metres.
    pub fn resolution(&self) -> f64 {
        self.grid.resolution
    }

    /// The centres of the unblocked cells for which `keep` holds, in cell order.
    pub fn free_centres(&self, keep: impl Fn([f64; 2]) -> bool) -> Vec<[f64; 2]> {
        (0..self.blocked.len())
            .filter(|&c| !self.blocked[c])
            .map(|c| self.centre(c))
            .filter(|&p| keep(p))
            .collect()
    }

    /// Whether the straight segment from `a` to `b` (world points) crosses no blocked cell
    /// (the start cell itself is not checked: a robot's centre may sit in the inflation band).
    /// Points outside the grid are not visible.
    pub fn visible(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        match (self.cell_of(a[0], a[1]), self.cell_of(b[0], b[1])) {
            (Some(ca), Some(cb)) => ca == cb || self.line_of_sight(ca, cb),
            _ => false,
        }
    }

    /// Whether the cell under world point `(x, y)` is blocked after inflation (outside counts
    /// as blocked).
    pub fn is_blocked(&self, x: f64, y: f64) -> bool {
        self.cell_of(x, y).is_none_or(|c| self.blocked[c])
    }

    fn cell_of(&self, x: f64, y: f64) -> Option<usize> {
        let g = &self.grid;
        let i = ((x - g.origin[0]) / g.resolution).floor();
        let j = ((y - g.origin[1]) / g.resolution).floor();
        if i < 0.0 || j < 0.0 || i >= g.width as f64 || j >= g.height as f64 {
            return None;
        }
        Some(j as usize * g.width + i as usize)
    }

    fn centre(&self, c: usize) -> [f64; 2] {
        let g = &self.grid;
        let (i, j) = (c % g.width, c / g.width);
        [
            g.origin[0] + (i as f64 + 0.5) * g.resolution,
            g.origin[1] + (j as f64 + 0.5) * g.resolution,
        ]
    }

    fn dist(&self, a: usize, b: usize) -> f64 {
        let w = self.grid.width;
        let (ai, aj) = ((a % w) as f64, (a / w) as f64);
        let (bi, bj) = ((b % w) as f64, (b / w) as f64);
        (ai - bi).hypot(aj - bj)
    }

    /// Line of sight between cell centres: every cell the segment touches is free
    /// (a supercover traversal, Amanatides & Woo).
    fn line_of_sight(&self, a: usize, b: usize) -> bool {
        let w = self.grid.width as i64;
        let (mut x, mut y) = (a as i64 % w, a as i64 / w);
        let (x1, y1) = (b as i64 % w, b as i64 / w);
        let (dx, dy) = ((x1 - x).abs(), (y1 - y).abs());
        let (sx, sy) = ((x1 - x).signum(), (y1 - y).signum());
        let (mut nx, mut ny) = (0i64, 0i64);
        while nx < dx || ny < dy {
            // Compare the crossing times of the next vertical and horizontal cell borders.
            let decision = (1 + 2 * nx) * dy - (1 + 2 * ny) * dx;
            match decision.cmp(&0) {
                Ordering::Equal => {
                    // Through a corner: both side cells must be free.
                    if self.blocked[(y * w + x + sx) as usize]
                        || self.blocked[((y + sy) * w + x) as usize]
                    {
                        return false;
                    }
                    x += sx;
                    y += sy;
                    nx += 1;
                    ny += 1;
                }
                Ordering::Less => {
                    x += sx;
                    nx += 1;
                }
                Ordering::Greater => {
                    y += sy;
                    ny += 1;
                }
            }
            if self.blocked[(y * w + x) as usize] {
                return false;
            }
        }
        true
    }

    /// The nearest unblocked cell to `c` (breadth-first over the grid), if any.
    fn nearest_free(&self, c: usize) -> Option<usize> {
        if !self.blocked[c] {
            return Some(c);
        }
        let (w, h) = (self.grid.width, self.grid.height);
        let mut seen = vec![false; w * h];
        let mut queue = std::collections::VecDeque::from([c]);
        seen[c] = true;
        while let Some(u) = queue.pop_front() {
            if !self.blocked[u] {
                return Some(u);
            }
            let (i, j) = (u % w, u / w);
            let mut push = |v: usize| {
                if !seen[v] {
                    seen[v] = true;
                    queue.push_back(v);
                }
            };
            if i > 0 {
                push(u - 1);
            }
            if i + 1 < w {
                push(u + 1);
            }
            if j > 0 {
                push(u - w);
            }
            if j + 1 < h {
                push(u + w);
            }
        }
        None
    }

    /// Plans from `start` to `goal` (world coordinates) and returns the any-angle path's
    /// corner points, from start to goal inclusive.
    pub fn plan(&self, start: [f64; 2], goal: [f64; 2]) -> Result<Vec<[f64; 2]>, PlanError> {
        let no_path = PlanError::NoPath(start[0], start[1], goal[0], goal[1]);
        let s = self
            .cell_of(start[0], start[1])
            .ok_or(PlanError::OutsideMap {
                which: "start",
                x: start[0],
                y: start[1],
            })?;
        let t = self
            .cell_of(goal[0], goal[1])
            .ok_or(PlanError::OutsideMap {
                which: "goal",
                x: goal[0],
                y: goal[1],
            })?;
        let s = self.nearest_free(s).ok_or_else(|| no_path.clone())?;
        let t = self.nearest_free(t).ok_or_else(|| no_path.clone())?;
        let (w, h) = (self.grid.width, self.grid.height);
        let n = w * h;
        let mut g = vec![f64::INFINITY; n];
        let mut parent = vec![usize::MAX; n];
        let mut closed = vec![false; n];
        let mut open = BinaryHeap::new();
        g[s] = 0.0;
        parent[s] = s;
        open.push(Open {
            f: self.dist(s, t),
            cell: s,
        });
        // The Theta* loop proper: A* whose relaxation tries the grandparent first.
        while let Some(Open { cell: u, .. }) = open.pop() {
            if closed[u] {
                continue;
            }
            if u == t {
                break;
            }
            closed[u] = true;
            let (ui, uj) = ((u % w) as i64, (u / w) as i64);
            for (di, dj) in [
                (-1, -1),
                (0, -1),
                (1, -1),
                (-1, 0),
                (1, 0),
                (-1, 1),
                (0, 1),
                (1, 1),
            ] {
                let (vi, vj) = (ui + di, uj + dj);
                if vi < 0 || vj < 0 || vi >= w as i64 || vj >= h as i64 {
                    continue;
                }
                let v = (vj * w as i64 + vi) as usize;
                if self.blocked[v] || closed[v] {
                    continue;
                }
                // No diagonal corner cutting.
                if di != 0
                    && dj != 0
                    && (self.blocked[(uj * w as i64 + vi) as usize]
                        || self.blocked[(vj * w as i64 + ui) as usize])
                {
                    continue;
                }
                let pu = parent[u];
                let (from, cost) = if self.line_of_sight(pu, v) {
                    (pu, g[pu] + self.dist(pu, v))
                } else {
                    (u, g[u] + self.dist(u, v))
                };
                if cost < g[v] {
                    g[v] = cost;
                    parent[v] = from;
                    open.push(Open {
                        f: cost + self.dist(v, t),
                        cell: v,
                    });
                }
            }
        }
        if !g[t].is_finite() {
            return Err(no_path);
        }
        let mut cells = vec![t];
        while *cells.last().expect("non-empty") != s {
            cells.push(parent[*cells.last().expect("non-empty")]);
        }
        cells.reverse();
        let mut path: Vec<[f64; 2]> = cells.iter().map(|&c| self.centre(c)).collect();
        path[0] = start;
        *path.last_mut().expect("non-empty") = goal;
        Ok(path)
    }
}

/// Planners over one map at several inflations, widest first: a query is answered by the
/// widest inflation that has a path. A wide berth keeps the path out of the agent's unsafe
/// band where there is room, and the narrower ones still find the way through gaps the wide
/// one closes.
#[derive(Debug, Clone)]
pub struct LayeredPlanner {
    layers: Vec<(f64, Planner)>,
    /// The grid inflated by half the narrowest inflation, for [`LayeredPlanner::visible`].
    sight: Planner,
    /// Per cell, the distance from its centre to the nearest occupied cell's centre, metres.
    clearance: Vec<f64>,
}

impl LayeredPlanner {
    /// One [`Planner`] per inflation (metres), tried from the widest down.
    pub fn new(grid: &OccupancyGrid, inflations: &[f64]) -> Self {
        assert!(!inflations.is_empty(), "at least one inflation");
        let mut inf = inflations.to_vec();
        inf.sort_by(|a, b| b.total_cmp(a));
        inf.dedup();
        let narrowest = inf[inf.len() - 1];
        assert_eq!(grid.occupied.len(), grid.width * grid.height);
        // One distance transform serves every layer, the sight grid and the clearance.
        let d2 = squared_distance_to_occupied(grid);
        Self {
            layers: inf
                .into_iter()
                .map(|r| (r, Planner::from_distances(grid.clone(), &d2, r)))
                .collect(),
            sight: Planner::from_distances(grid.clone(), &d2, narrowest * 0.5),
            clearance: d2.iter().map(|d2| d2.sqrt() * grid.resolution).collect(),
        }
    }

    /// The distance, metres, from world point `p`'s cell centre to the nearest obstacle cell's
    /// centre on the uninflated grid (0 outside the grid).
    pub fn clearance(&self, p: [f64; 2]) -> f64 {
        self.sight
            .cell_of(p[0], p[1])
            .map_or(0.0, |c| self.clearance[c])
    }

    /// Whether `b` is in sight of `a`: the segment between them keeps half the narrowest
    /// inflation from every obstacle (a robot's centre is never that close to one, so its own
    /// cell is free; a wall between them blocks the view).
    pub fn visible(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.sight.visible(a, b)
    }

    /// The widest inflation, metres (the one tried first).
    pub fn widest(&self) -> f64 {
        self.layers[0].0
    }

    /// Every layer, widest first: `(inflation, planner)`.
    pub fn layers(&self) -> &[(f64, Planner)] {
        &self.layers
    }

    /// These planners with the cells whose centres satisfy `forbid` blocked in every layer
    /// ([`Planner::with_blocked`]), and in the sight grid: [`LayeredPlanner::visible`] does not
    /// see across a forbidden cell either, so a waypoint follower asking it never cuts
    /// through what the routes avoid.
    pub fn with_blocked(&self, forbid: impl Fn([f64; 2]) -> bool) -> Self {
        Self {
            layers: self
                .layers
                .iter()
                .map(|(r, p)| (*r, p.with_blocked(&forbid)))
                .collect(),
            sight: self.sight.with_blocked(&forbid),
            clearance: self.clearance.clone(),
        }
    }

    /// The path at the widest inflation that has one, and that inflation; the narrowest
    /// layer's error if none has.
    pub fn plan(&self, start: [f64; 2], goal: [f64; 2]) -> Result<(Vec<[f64; 2]>, f64), PlanError> {
        let mut last = None;
        for (r, p) in &self.layers {
            match p.plan(start, goal) {
                Ok(path) => return Ok((path, *r)),
                Err(e) => last = Some(e),
            }
        }
        Err(last.expect("at least one layer"))
    }
}

/// Resamples a polyline every `spacing` metres along its length; the last point is always the
/// polyline's end. The first point (the start) is not included.
pub fn waypoints(path: &[[f64; 2]], spacing: f64) -> Vec<[f64; 2]> {
    assert!(spacing > 0.0, "waypoint spacing must be positive");
    let mut out = Vec::new();
    let mut carried = 0.0; // distance travelled since the last waypoint
    for seg in path.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let mut s = spacing - carried;
        while s <= len {
            let f = s / len;
            out.push([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]);
            s += spacing;
        }
        carried = len - (s - spacing);
    }
    if let Some(&end) = path.last()
        && out
            .last()
            .is_none_or(|w| (w[0] - end[0]).hypot(w[1] - end[1]) > 1e-9)
    {
        out.push(end);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 m × 10 m room at 0.1 m resolution with a wall at x ∈ [4.5, 5.5) from y = 0 to 8.
    fn room_with_wall() -> OccupancyGrid {
        let (w, h) = (100, 100);
        let mut occupied = vec![false; w * h];
        for j in 0..h {
            for i in 0..w {
                let border = i == 0 || j == 0 || i == w - 1 || j == h - 1;
                let wall = (45..55).contains(&i) && j < 80;
                occupied[j * w + i] = border || wall;
            }
        }
        OccupancyGrid {
            width: w,
            height: h,
            resolution: 0.1,
            origin: [0.0, 0.0],
            occupied,
        }
    }

    #[test]
    fn distance_transform_is_exact_on_a_single_site() {
        let mut occupied = vec![false; 25];
        occupied[12] = true;
        let g = OccupancyGrid {
            width: 5,
            height: 5,
            resolution: 1.0,
            origin: [0.0, 0.0],
            occupied,
        };
        let d = squared_distance_to_occupied(&g);
        for j in 0..5 {
            for i in 0..5 {
                let expect = (i as f64 - 2.0).powi(2) + (j as f64 - 2.0).powi(2);
                assert_eq!(d[j * 5 + i], expect, "cell ({i},{j})");
            }
        }
    }

    #[test]
    fn open_room_path_is_a_straight_line() {
        let p = Planner::new(room_with_wall(), 0.2);
        let path = p.plan([1.0, 1.0], [3.0, 3.0]).unwrap();
        assert_eq!(path.len(), 2, "any-angle path in free space: {path:?}");
    }

    #[test]
    fn path_goes_around_the_wall_with_clearance() {
        let p = Planner::new(room_with_wall(), 0.25);
        let path = p.plan([2.0, 2.0], [8.0, 2.0]).unwrap();
        // It must pass above the wall's end at y = 8.0 plus the inflation.
        assert!(path.iter().any(|q| q[1] > 8.2), "{path:?}");
        let len: f64 = path
            .windows(2)
            .map(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]))
            .sum();
        // The shortest route with 0.25 m clearance: two legs of hypot(2.25, 6.25) each, the
        // wall's 1 m top and two small arcs: about 14.7 m. Theta* is near-optimal, not optimal.
        let shortest = 2.0 * 2.25f64.hypot(6.25) + 1.0;
        assert!(len > shortest && len < shortest * 1.05, "length {len}");
        // Every sample along the path keeps clear of obstacles.
        for q in waypoints(&path, 0.05) {
            assert!(!p.is_blocked(q[0], q[1]), "{q:?} is blocked");
        }
    }

    #[test]
    fn unreachable_goal_is_an_error() {
        let mut g = room_with_wall();
        for j in 0..100 {
            for i in 45..55 {
                g.occupied[j * 100 + i] = true;
            }
        }
        let p = Planner::new(g, 0.2);
        assert!(matches!(
            p.plan([2.0, 2.0], [8.0, 2.0]),
            Err(PlanError::NoPath(..))
        ));
        assert!(matches!(
            p.plan([-1.0, 2.0], [8.0, 2.0]),
            Err(PlanError::OutsideMap { which: "start", .. })
        ));
    }

    #[test]
    fn waypoints_are_evenly_spaced_and_end_at_goal() {
        let w = waypoints(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], 0.5);
        assert_eq!(w, vec![[0.5, 0.0], [1.0, 0.0], [1.0, 0.5], [1.0, 1.0]]);
        let w = waypoints(&[[0.0, 0.0], [0.7, 0.0]], 0.5);
        assert_eq!(w, vec![[0.5, 0.0], [0.7, 0.0]]);
    }
}
