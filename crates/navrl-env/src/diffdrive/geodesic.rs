//! Geodesic distances to a region: the length of the shortest path a robot's centre can
//! drive to it around the obstacles, on an [`OccupancyGrid`] whose obstacles are inflated by
//! the robot's radius. Missions use it for the progress shaping toward the next region
//! (`reward.progress_metric = "geodesic"`): a straight-line distance to a place behind a
//! wall rewards driving into the wall, and the agent learns to wait there (a local minimum);
//! the geodesic one rewards going round it, as Habitat's PointNav reward does.
//!
//! [`DistanceField::to_region`] runs Dijkstra on the 8-connected grid (steps of one cell
//! and √2 cells, no diagonal that cuts a blocked corner) from the cells whose centre is in
//! the region, over the free cells; then a second pass extends the field into the blocked
//! cells (a robot's centre may be in a cell the inflated grid calls blocked, closer to a
//! wall than the grid's margin), as the free distance plus the way out. [`DistanceField::at`]
//! interpolates bilinearly between cell centres, so the distance changes smoothly along a
//! path instead of in steps of one cell. Its error against the true shortest path is at most
//! the 8-connected grid's (under 8 % on long diagonals, less along the axes) plus one cell.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::geometry::Vec2;
use super::regions::Region;
use super::world::OccupancyGrid;

/// Shortest-path distances (metres) from every grid cell to a region; see the
/// [module docs](self).
#[derive(Clone, Debug)]
pub struct DistanceField {
    origin: Vec2,
    resolution: f64,
    width: usize,
    height: usize,
    /// Row-major like the grid; `INFINITY` where the region cannot be reached.
    d: Vec<f64>,
}

/// A queue entry, ordered by distance (smallest first in a max-heap).
#[derive(PartialEq)]
struct Entry(f64, usize);

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

impl DistanceField {
    /// The field of distances to `region` over `grid`. The region's cells are those whose
    /// centre it contains (or, for a region smaller than a cell, the cell holding its
    /// centre); they are the sources even where the grid blocks them.
    pub fn to_region(grid: &OccupancyGrid, region: &Region) -> Self {
        let (w, h) = (grid.width, grid.height);
        let mut d = vec![f64::INFINITY; w * h];
        let sources = region_cells(grid, region);
        let mut heap = BinaryHeap::new();
        for &s in &sources {
            d[s] = 0.0;
            heap.push(Entry(0.0, s));
        }
        let free = |v: usize| !grid.blocked[v];
        // Pass 1: over the free cells (sources expand even when blocked).
        dijkstra(grid, &mut d, heap, free, |u| {
            free(u) || sources.binary_search(&u).is_ok()
        });
        // Pass 2: each blocked cell gets the distance of its nearest reached cell plus the
        // way there (nearest by the way, not by the sum: a sum would let the far side of a
        // wall pull the potential into the wall).
        let mut way = vec![f64::INFINITY; w * h];
        let mut heap = BinaryHeap::new();
        for u in 0..w * h {
            if d[u].is_finite() {
                way[u] = 0.0;
                heap.push(Entry(0.0, u));
            }
        }
        // `from[v]`: the reached cell whose way leads to `v` (pass 2 leaves `d` as it is).
        let mut from: Vec<usize> = (0..w * h).collect();
        dijkstra_with(
            grid,
            &mut way,
            heap,
            |v| !free(v) && !d[v].is_finite(),
            |_| true,
            |u, v| {
                from[v] = from[u];
            },
        );
        // Only cells with a way > 0 change, and each `from` has way 0: no read sees a write.
        for v in 0..w * h {
            if way[v] > 0.0 && way[v].is_finite() {
                d[v] = d[from[v]] + way[v];
            }
        }
        Self {
            origin: grid.origin,
            resolution: grid.resolution,
            width: w,
            height: h,
            d,
        }
    }

    /// The distance from `p` to the region, interpolated bilinearly between the centres of
    /// the four cells around `p`; where one of them cannot reach the region, the value of
    /// `p`'s own cell. `None` when that cannot reach it either, or `p` is off the grid.
    pub fn at(&self, p: Vec2) -> Option<f64> {
        let (w, h) = (self.width, self.height);
        let l = (p - self.origin) * (1.0 / self.resolution);
        if !(l.x >= 0.0 && l.y >= 0.0 && l.x < w as f64 && l.y < h as f64) {
            return None;
        }
        let own = self.d[(l.y as usize) * w + l.x as usize];
        let (fx, fy) = (l.x - 0.5, l.y - 0.5);
        let i0 = (fx.floor().max(0.0) as usize).min(w - 1);
        let j0 = (fy.floor().max(0.0) as usize).min(h - 1);
        let (i1, j1) = ((i0 + 1).min(w - 1), (j0 + 1).min(h - 1));
        let tx = (fx - i0 as f64).clamp(0.0, 1.0);
        let ty = (fy - j0 as f64).clamp(0.0, 1.0);
        let v = |i: usize, j: usize| self.d[j * w + i];
        let (a, b, c, e) = (v(i0, j0), v(i1, j0), v(i0, j1), v(i1, j1));
        if a.is_finite() && b.is_finite() && c.is_finite() && e.is_finite() {
            let bottom = a + (b - a) * tx;
            let top = c + (e - c) * tx;
            Some(bottom + (top - bottom) * ty)
        } else {
            own.is_finite().then_some(own)
        }
    }

    /// The smallest distance at a cell of `region` (see [`DistanceField::to_region`]): the
    /// shortest drive from that region to this field's. `None` when none reaches it.
    pub fn from_region(&self, grid: &OccupancyGrid, region: &Region) -> Option<f64> {
        let m = region_cells(grid, region)
            .into_iter()
            .map(|c| self.d[c])
            .fold(f64::INFINITY, f64::min);
        m.is_finite().then_some(m)
    }
}

/// The cells whose centre `region` contains, in increasing index order; for a region smaller
/// than a cell, the cell holding its centre.
fn region_cells(grid: &OccupancyGrid, region: &Region) -> Vec<usize> {
    let (lo, hi) = region.bounds();
    let (Some((i0, j0)), Some((i1, j1))) = (
        grid.cell_of(clamp_to(grid, lo)),
        grid.cell_of(clamp_to(grid, hi)),
    ) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for j in j0..=j1 {
        for i in i0..=i1 {
            if region.contains(grid.center(i, j)) {
                out.push(j * grid.width + i);
            }
        }
    }
    if out.is_empty()
        && let Some((i, j)) = grid.cell_of(region.center())
    {
        out.push(j * grid.width + i);
    }
    out
}

/// `p` moved onto the grid (just inside its far edges).
fn clamp_to(grid: &OccupancyGrid, p: Vec2) -> Vec2 {
    let r = grid.resolution;
    let hi = grid.origin + Vec2::new(grid.width as f64 * r, grid.height as f64 * r);
    Vec2::new(
        p.x.clamp(grid.origin.x, hi.x - 1e-9 * r.max(1.0)),
        p.y.clamp(grid.origin.y, hi.y - 1e-9 * r.max(1.0)),
    )
}

/// Dijkstra on the 8-connected grid from the queued cells: a cell is entered when
/// `enter(v)` holds, expanded when `expand(u)` holds; a diagonal step needs both cells
/// beside it enterable.
fn dijkstra(
    grid: &OccupancyGrid,
    d: &mut [f64],
    heap: BinaryHeap<Entry>,
    enter: impl Fn(usize) -> bool,
    expand: impl Fn(usize) -> bool,
) {
    dijkstra_with(grid, d, heap, enter, expand, |_, _| {});
}

/// [`dijkstra`], calling `relaxed(u, v)` whenever `v`'s distance improves through `u`.
fn dijkstra_with(
    grid: &OccupancyGrid,
    d: &mut [f64],
    mut heap: BinaryHeap<Entry>,
    enter: impl Fn(usize) -> bool,
    expand: impl Fn(usize) -> bool,
    mut relaxed: impl FnMut(usize, usize),
) {
    let (w, h) = (grid.width as isize, grid.height as isize);
    let r = grid.resolution;
    let diag = r * std::f64::consts::SQRT_2;
    while let Some(Entry(du, u)) = heap.pop() {
        if du > d[u] || !expand(u) {
            continue;
        }
        let (i, j) = ((u as isize) % w, (u as isize) / w);
        for (di, dj) in [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ] {
            let (ni, nj) = (i + di, j + dj);
            if ni < 0 || nj < 0 || ni >= w || nj >= h {
                continue;
            }
            let v = (nj * w + ni) as usize;
            if !enter(v) {
                continue;
            }
            let step = if di != 0 && dj != 0 {
                let a = (j * w + ni) as usize;
                let b = (nj * w + i) as usize;
                if !enter(a) || !enter(b) {
                    continue;
                }
                diag
            } else {
                r
            };
            let nd = du + step;
            if nd < d[v] {
                d[v] = nd;
                relaxed(u, v);
                heap.push(Entry(nd, v));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffdrive::regions::RegionShape;

    /// A 4 m × 2 m grid at 0.1 m with a wall at x ∈ [1.9, 2.1) from y = 0 to 1.5.
    fn walled() -> OccupancyGrid {
        let (w, h) = (40, 20);
        let mut blocked = vec![false; w * h];
        for j in 0..15 {
            for i in 19..21 {
                blocked[j * w + i] = true;
            }
        }
        OccupancyGrid {
            origin: Vec2::new(0.0, 0.0),
            resolution: 0.1,
            width: w,
            height: h,
            blocked,
        }
    }

    fn disc(x: f64, y: f64, r: f64) -> Region {
        Region {
            name: "goal".into(),
            shape: RegionShape::Circle {
                center: Vec2::new(x, y),
                radius: r,
            },
        }
    }

    #[test]
    fn open_space_distance_is_close_to_the_straight_line() {
        let g = OccupancyGrid {
            blocked: vec![false; 40 * 20],
            ..walled()
        };
        let goal = disc(3.5, 1.0, 0.2);
        let f = DistanceField::to_region(&g, &goal);
        for p in [
            Vec2::new(0.5, 1.0),
            Vec2::new(1.23, 0.47),
            Vec2::new(3.0, 1.9),
        ] {
            let exact = goal.distance(p);
            let got = f.at(p).unwrap();
            assert!(
                got >= exact - 0.15 && got <= exact * 1.09 + 0.15,
                "{p:?}: {got} vs {exact}"
            );
        }
        assert_eq!(f.at(Vec2::new(3.5, 1.0)), Some(0.0));
        assert_eq!(f.at(Vec2::new(-0.1, 1.0)), None);
    }

    #[test]
    fn the_path_goes_round_the_wall_and_blocked_cells_get_a_way_out() {
        let g = walled();
        let goal = disc(3.0, 0.5, 0.2);
        let f = DistanceField::to_region(&g, &goal);
        let p = Vec2::new(1.0, 0.5);
        // Straight: 1.8 m through the wall. Round its end at (2, 1.5): 1.35 up to the
        // corner, 0.3 across, 1.15 down to the disc; the 8-connected grid adds a few %.
        let d = f.at(p).unwrap();
        assert!(d > 2.75 && d < 3.1, "{d}");
        // Down the wall's face, away from its end, is farther (by about 0.6), though the
        // straight line to the disc is the same from both points.
        let (high, low) = (Vec2::new(1.8, 0.8), Vec2::new(1.8, 0.2));
        assert!((goal.distance(high) - goal.distance(low)).abs() < 1e-9);
        assert!(f.at(low).unwrap() > f.at(high).unwrap() + 0.45);
        // Inside the wall: finite, and more than on the free side next to it.
        let inside = f.at(Vec2::new(1.95, 0.5)).unwrap();
        assert!(inside.is_finite() && inside > f.at(Vec2::new(1.85, 0.5)).unwrap());
        // From a region on the far side.
        let start = disc(1.0, 0.5, 0.15);
        let gap = f.from_region(&g, &start).unwrap();
        assert!(gap > 2.2 && gap < d, "{gap}");
    }

    #[test]
    fn an_enclosed_region_is_unreachable_from_outside() {
        let mut g = walled();
        // Close the wall to the top: the right half is cut off.
        for j in 15..20 {
            for i in 19..21 {
                g.blocked[j * 40 + i] = true;
            }
        }
        let f = DistanceField::to_region(&g, &disc(3.0, 0.5, 0.2));
        assert_eq!(f.at(Vec2::new(1.0, 0.5)), None);
        assert!(f.at(Vec2::new(2.5, 1.5)).is_some());
    }
}
