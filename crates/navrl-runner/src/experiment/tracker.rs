//! The recovery of last resort under the planner: a pure-pursuit path tracker that drives the
//! stretches of the planned route where the learned controller stalls.
//!
//! A learned controller that will not enter a gap narrower than it was trained to pass
//! (`docs/mapless`: a seed that turns back at 0.45 m gaps, or at a lane along a wall) stalls
//! there however often it backs out and re-plans: the new plan leads into the same gap. With
//! `planner.tracker_after = N`, from the `N`-th recovery of an episode on, every re-planned
//! route is driven by this tracker over its first `planner.tracker_distance` metres and over
//! every stretch where the route's clearance (to the nearest obstacle of the map) is under
//! `planner.tracker_clearance`, padded by `PAD` metres either side; the learned controller
//! drives the rest. The tracker steers at a point [`LOOKAHEAD`] ahead along the route,
//! and the collision shield still checks every command. Its commands are counted (`tracked`
//! in `eval.json`, a line in `results.md`), so a result says how much of it the learned policy
//! drove.

use super::PlannerConfig;
use navrl_env::Pose;
use navrl_env::diffdrive::RobotConfig;
use navrl_env::diffdrive::geometry::wrap_angle;

/// How far ahead along the route the tracker steers, metres: the least clearance of the
/// route over the next `LOOKAHEAD.1` metres, within these bounds (a short look round the
/// corners of a narrow gap, where a long one cuts them into the shield's berth; a long one in
/// the open, where a short one weaves).
pub const LOOKAHEAD: (f64, f64) = (0.15, 0.5);

/// Spacing of the route's clearance samples, metres.
const SAMPLE: f64 = 0.05;

/// The tracker's top speed, as a fraction of the robot's (the shield slows it where needed).
pub const SPEED: f64 = 1.0;

/// Bearings to the tracked point beyond this, radians, are turned in place before the robot
/// drives on: driving while turning toward a point far off the heading leaves the route (on
/// a hairpin round a wall end, into the shield's berth of the wall end).
pub const TURN_IN_PLACE: f64 = 0.5;

/// Pure pursuit of `goal` (Coulter 1992): the wheel speeds (rad/s) of the arc from `pose`
/// through `goal`, tangent to the heading, with the faster wheel at `speed` times the top
/// wheel speed; turning in place (at half the top wheel speed) toward a goal more than
/// [`TURN_IN_PLACE`] off the heading.
pub fn pursue(robot: &RobotConfig, speed: f64, pose: Pose, goal: [f64; 2]) -> [f64; 2] {
    let max = robot.max_wheel_speed;
    let (dx, dy) = (goal[0] - pose.x, goal[1] - pose.y);
    let d = dx.hypot(dy);
    if d < 1e-9 {
        return [0.0, 0.0];
    }
    let alpha = wrap_angle(dy.atan2(dx) - pose.theta);
    if alpha.abs() > TURN_IN_PLACE {
        let w = 0.5 * max * alpha.signum();
        return [-w, w];
    }
    // Curvature 2 sin(alpha) / d; the wheels' speeds are v (1 -+ kappa b / 2) / r.
    let half = alpha.sin() / d * robot.wheel_separation;
    let (l, r) = (1.0 - half, 1.0 + half);
    let scale = speed * max / l.abs().max(r.abs());
    [scale * l, scale * r]
}

/// How far before and after a narrow stretch the tracker drives, metres.
pub const PAD: f64 = 0.5;

/// Where a route's clearance is under `threshold`, from its samples every [`SAMPLE`] metres
/// of arc length (`clearance[k]` at `k · SAMPLE`): arc-length intervals `[a, b)`, each
/// sample padded by [`PAD`] either side, merged, in order.
pub fn narrow_spans(clearance: &[f64], threshold: f64) -> Vec<(f64, f64)> {
    let mut spans = Vec::new();
    for (k, _) in clearance
        .iter()
        .enumerate()
        .filter(|(_, c)| **c < threshold)
    {
        let s = k as f64 * SAMPLE;
        merge(&mut spans, ((s - PAD).max(0.0), s + PAD));
    }
    spans
}

/// Appends `[a, b)` to the ordered intervals `spans`, merged with the last when they overlap.
fn merge(spans: &mut Vec<(f64, f64)>, (a, b): (f64, f64)) {
    match spans.last_mut() {
        Some(last) if a <= last.1 => last.1 = last.1.max(b),
        _ => spans.push((a, b)),
    }
}

/// Pure pursuit along a polyline for a bounded distance.
#[derive(Debug, Clone)]
pub struct PathTracker {
    path: Vec<[f64; 2]>,
    /// Arc length at the start of each segment.
    starts: Vec<f64>,
    /// The segment the robot was last projected on.
    seg: usize,
    /// Arc length of the robot's last projection.
    s: f64,
    /// The arc-length intervals the tracker drives, in order.
    spans: Vec<(f64, f64)>,
    /// The route's clearance every [`SAMPLE`] metres from its start (empty: unknown, the
    /// longest lookahead).
    clearance: Vec<f64>,
}

fn norm(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

impl PathTracker {
    /// Tracks `path` (from the robot's position, as the planner returns it) over the
    /// arc-length intervals `spans` (merged, in order; the path's end closes the last).
    /// `None` for a path without a segment.
    pub fn new(path: Vec<[f64; 2]>, spans: Vec<(f64, f64)>) -> Option<Self> {
        if path.len() < 2 {
            return None;
        }
        let mut starts = Vec::with_capacity(path.len());
        let mut s = 0.0;
        for w in path.windows(2) {
            starts.push(s);
            s += norm(w[0], w[1]);
        }
        starts.push(s);
        let mut t = Self {
            path,
            starts,
            seg: 0,
            s: 0.0,
            spans: Vec::new(),
            clearance: Vec::new(),
        };
        t.set_spans(spans);
        Some(t)
    }

    /// Tracks the intervals `spans` (merged, in order), cut to the route.
    fn set_spans(&mut self, spans: Vec<(f64, f64)>) {
        let end = self.length();
        self.spans = spans
            .into_iter()
            .map(|(a, b)| (a.max(0.0), b.min(end)))
            .filter(|(a, b)| a < b)
            .collect();
    }

    /// A re-planned route's tracker: its first `distance` metres and its stretches with a
    /// clearance under `threshold` ([`narrow_spans`]), the clearance sampled once for both
    /// and for the lookahead.
    pub fn for_route(
        path: Vec<[f64; 2]>,
        distance: f64,
        clearance: impl Fn([f64; 2]) -> f64,
        threshold: f64,
    ) -> Option<Self> {
        let mut t = Self::new(path, Vec::new())?;
        let n = (t.length() / SAMPLE).ceil() as usize;
        t.clearance = (0..=n)
            .map(|k| clearance(t.at(k as f64 * SAMPLE)))
            .collect();
        let mut spans = vec![(0.0, distance)];
        for span in narrow_spans(&t.clearance, threshold) {
            merge(&mut spans, span);
        }
        t.set_spans(spans);
        Some(t)
    }

    /// The tracker for a route planned after `recoveries` recoveries of an episode, when
    /// `pc.tracker_after` asks for one by then ([`PathTracker::for_route`] over the first
    /// `tracker_distance` metres, once more per recovery past `tracker_after`); `None`
    /// otherwise.
    pub fn after_recoveries(
        path: &[[f64; 2]],
        recoveries: usize,
        pc: &PlannerConfig,
        clearance: impl Fn([f64; 2]) -> f64,
    ) -> Option<Self> {
        if pc.tracker_after == 0 || recoveries < pc.tracker_after {
            return None;
        }
        let times = (1 + recoveries - pc.tracker_after) as f64;
        Self::for_route(
            path.to_vec(),
            times * pc.tracker_distance,
            clearance,
            pc.tracker_clearance,
        )
    }

    /// The lookahead at arc length `s` ([`LOOKAHEAD`]).
    fn lookahead(&self, s: f64) -> f64 {
        let (lo, hi) = LOOKAHEAD;
        if self.clearance.is_empty() {
            return hi;
        }
        let k0 = ((s / SAMPLE).floor() as usize).min(self.clearance.len() - 1);
        let k1 = (((s + hi) / SAMPLE).ceil() as usize).min(self.clearance.len() - 1);
        let least = self.clearance[k0..=k1]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        least.clamp(lo, hi)
    }

    /// Whether no interval is left ahead of the robot.
    pub fn finished(&self) -> bool {
        self.spans.last().is_none_or(|&(_, b)| self.s >= b - 1e-9)
    }

    /// The route's length, metres.
    fn length(&self) -> f64 {
        self.starts[self.starts.len() - 1]
    }

    /// The point `s` metres along the route.
    fn at(&self, s: f64) -> [f64; 2] {
        let s = s.clamp(0.0, self.length());
        let k = self
            .starts
            .partition_point(|&x| x <= s)
            .clamp(1, self.path.len() - 1)
            - 1;
        let (a, b) = (self.path[k], self.path[k + 1]);
        let l = norm(a, b);
        let t = if l > 0.0 {
            (s - self.starts[k]) / l
        } else {
            0.0
        };
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// Projects `p` on the route, looking only forward from the last projection (three
    /// segments on), so a route that doubles back is followed in order.
    fn project(&mut self, p: [f64; 2]) {
        let last = (self.seg + 3).min(self.path.len() - 2);
        let mut best = (f64::INFINITY, self.seg, self.s);
        for k in self.seg..=last {
            let (a, b) = (self.path[k], self.path[k + 1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l2 = dx * dx + dy * dy;
            let t = if l2 > 0.0 {
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = [a[0] + t * dx, a[1] + t * dy];
            let d = norm(p, q);
            if d < best.0 {
                best = (d, k, self.starts[k] + t * l2.sqrt());
            }
        }
        // Never backwards: a robot pushed back by the shield keeps its progress.
        if best.2 >= self.s {
            (self.seg, self.s) = (best.1, best.2);
        }
    }

    /// The wheel command (rad/s, [`pursue`]) for `robot` at `pose` while it is within one of
    /// the tracked intervals; `None` elsewhere (the learned controller drives).
    pub fn command(&mut self, robot: &RobotConfig, pose: Pose) -> Option<[f64; 2]> {
        self.project([pose.x, pose.y]);
        let s = self.s;
        let &(_, b) = self.spans.iter().find(|&&(a, b)| a <= s && s < b - 1e-9)?;
        let goal = self.at((s + self.lookahead(s)).min(b.max(s)));
        Some(pursue(robot, SPEED, pose, goal))
    }
}

/// The tracker's command for `robot` at `pose` as an action, counted in `tracked`; `None`
/// when the controller drives. A finished tracker is dropped.
pub fn take_over(
    tracker: &mut Option<PathTracker>,
    robot: &RobotConfig,
    pose: Pose,
    tracked: &mut usize,
) -> Option<navrl_env::Action> {
    let c = tracker.as_mut().and_then(|t| t.command(robot, pose));
    if tracker.as_ref().is_some_and(PathTracker::finished) {
        *tracker = None;
    }
    let c = c?;
    *tracked += 1;
    Some(navrl_env::Action::Continuous(c.map(|x| x as f32).to_vec()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use navrl_env::diffdrive::robot::integrate;

    fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        norm(p, [a[0] + t * dx, a[1] + t * dy])
    }

    #[test]
    fn short_paths_are_refused_and_points_lie_on_the_route() {
        assert!(PathTracker::new(vec![[0.0, 0.0]], vec![(0.0, 1.0)]).is_none());
        let t =
            PathTracker::new(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]], vec![(0.0, 10.0)]).unwrap();
        assert_eq!(t.length(), 3.0);
        assert_eq!(t.spans, vec![(0.0, 3.0)]);
        assert_eq!(t.at(0.5), [0.5, 0.0]);
        assert_eq!(t.at(2.0), [1.0, 1.0]);
        assert_eq!(t.at(9.0), [1.0, 2.0]);
    }

    #[test]
    fn follows_a_corner_to_the_end_of_its_stretch_then_hands_back() {
        // An L-shaped route; the robot starts on it facing away from the first leg.
        let path = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.5]];
        let mut t = PathTracker::new(path, vec![(0.0, 2.0)]).unwrap();
        let robot = RobotConfig::default();
        let mut pose = Pose {
            x: 0.0,
            y: 0.0,
            theta: std::f64::consts::PI,
        };
        let mut worst: f64 = 0.0;
        let mut steps = 0;
        while let Some([l, rw]) = t.command(&robot, pose) {
            let (v, om) = robot.twist(l, rw);
            pose = integrate(pose, v, om, 0.1);
            let off = seg_dist([pose.x, pose.y], [0.0, 0.0], [1.0, 0.0]).min(seg_dist(
                [pose.x, pose.y],
                [1.0, 0.0],
                [1.0, 1.5],
            ));
            worst = worst.max(off);
            steps += 1;
            assert!(steps < 400, "the tracker never finished: {pose:?}");
        }
        // It stopped 2 m along the route: 1 m up the second leg, having kept to the route.
        assert!(
            (pose.x - 1.0).abs() < 0.1 && (pose.y - 1.0).abs() < 0.1,
            "{pose:?}"
        );
        assert!(worst < 0.15, "left the route by {worst} m");
        assert!(t.finished());
    }

    #[test]
    fn pursuit_turns_in_place_far_off_the_heading_and_drives_the_arc_otherwise() {
        let robot = RobotConfig::default();
        let max = robot.max_wheel_speed;
        let at0 = Pose {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        };
        // Straight ahead: both wheels at top speed.
        assert_eq!(pursue(&robot, 1.0, at0, [1.0, 0.0]), [max, max]);
        // 1 rad to the left, 0.6 rad to the right: turning in place at half speed.
        assert_eq!(
            pursue(&robot, 1.0, at0, [1.0f64.cos(), 1.0f64.sin()]),
            [-0.5 * max, 0.5 * max]
        );
        assert_eq!(
            pursue(&robot, 1.0, at0, [0.6f64.cos(), -(0.6f64.sin())]),
            [0.5 * max, -0.5 * max]
        );
        // 0.3 rad to the left, 0.5 m away: the arc through the point, the right wheel at top
        // speed, and the curvature 2 sin(0.3) / 0.5 the wheels' speeds give.
        let goal = [0.5 * 0.3f64.cos(), 0.5 * 0.3f64.sin()];
        let [l, r] = pursue(&robot, 1.0, at0, goal);
        assert!((r - max).abs() < 1e-12 && l < r, "{l} {r}");
        let (v, om) = robot.twist(l, r);
        assert!(
            (om / v - 2.0 * 0.3f64.sin() / 0.5).abs() < 1e-9,
            "{}",
            om / v
        );
        // At the point itself: stop.
        assert_eq!(pursue(&robot, 1.0, at0, [0.0, 0.0]), [0.0, 0.0]);
    }

    #[test]
    fn keeps_to_a_hairpin_round_a_wall_end() {
        // Down a lane, 0.4 m across under a wall end, and up the next lane: two right-angle
        // turns, with a lookahead of 0.2 m (the route's clearance). The robot starts facing
        // up, away from the route; it turns in place rather than driving off the route.
        let path = vec![[0.0, 1.0], [0.0, 0.0], [0.4, 0.0], [0.4, 1.0]];
        let mut t = PathTracker::for_route(path.clone(), 10.0, |_| 0.2, 0.1).unwrap();
        let robot = RobotConfig::default();
        let mut pose = Pose {
            x: 0.0,
            y: 1.0,
            theta: std::f64::consts::FRAC_PI_2,
        };
        let off = |p: Pose| {
            path.windows(2)
                .map(|w| seg_dist([p.x, p.y], w[0], w[1]))
                .fold(f64::INFINITY, f64::min)
        };
        let (mut worst, mut steps): (f64, usize) = (0.0, 0);
        while let Some([l, rw]) = t.command(&robot, pose) {
            let (v, om) = robot.twist(l, rw);
            pose = integrate(pose, v, om, 0.1);
            worst = worst.max(off(pose));
            steps += 1;
            assert!(steps < 400, "the tracker never finished: {pose:?}");
        }
        assert!(
            (pose.x - 0.4).abs() < 0.05 && (pose.y - 1.0).abs() < 0.05,
            "{pose:?}"
        );
        // (A plain steer, driving on while it turns, left it by 5.8 cm.)
        assert!(worst < 0.05, "left the route by {worst} m");
    }

    #[test]
    fn narrow_stretches_are_found_padded_and_merged_and_only_they_are_tracked() {
        // A straight 10 m route; the clearance dips under 0.3 m at x in [2, 2.2] and [2.8, 3]
        // (merged: the pads overlap) and at x = 7.
        let path = vec![[0.0, 0.0], [10.0, 0.0]];
        let clearance = |p: [f64; 2]| {
            let x = p[0];
            if (1.999..=2.201).contains(&x)
                || (2.799..=3.001).contains(&x)
                || (x - 7.0).abs() < 0.01
            {
                0.2
            } else {
                1.0
            }
        };
        let mut t = PathTracker::for_route(path, 0.0, clearance, 0.3).unwrap();
        let spans = t.spans.clone();
        assert_eq!(spans.len(), 2, "{spans:?}");
        assert!(
            (spans[0].0 - 1.5).abs() < 0.06 && (spans[0].1 - 3.5).abs() < 0.06,
            "{spans:?}"
        );
        assert!(
            (spans[1].0 - 6.5).abs() < 0.06 && (spans[1].1 - 7.5).abs() < 0.06,
            "{spans:?}"
        );
        assert_eq!(
            narrow_spans(&[1.0, 0.2, 1.0], 0.3),
            vec![(0.0, SAMPLE + PAD)]
        );
        let at = |x: f64| Pose {
            x,
            y: 0.0,
            theta: 0.0,
        };
        let robot = RobotConfig::default();
        assert!(t.command(&robot, at(1.0)).is_none());
        assert!(t.command(&robot, at(2.0)).is_some());
        assert!(t.command(&robot, at(5.0)).is_none());
        assert!(!t.finished());
        assert!(t.command(&robot, at(7.0)).is_some());
        assert!(t.command(&robot, at(8.0)).is_none());
        assert!(t.finished());
    }
}
