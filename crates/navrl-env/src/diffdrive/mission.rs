//! Temporal missions over a map's named places: what the robot observes of the regions, and
//! [`MissionShaping`], the progress reward toward the region the automaton needs next.
//!
//! A mission is a `[[goals]]` formula over the region names (and `collision`, `unsafe`), for
//! example `F (kitchen & F charger) & G !hazard`. The stack is
//! `TimeLimit(MissionShaping(TemporalGoal(DiffDrive in mission mode)))`:
//!
//! - [`DiffDrive::with_mission`] drops the target point: the observation carries, beside the
//!   laser and the wheel speeds, a triple per region ([`region_features`]).
//! - [`TemporalGoal`] runs the mission's DFA on the region labels, pays its reward on
//!   acceptance, adds the DFA-distance potential shaping (`shaping = "potential"`), and adds
//!   the automaton state to the observation.
//! - [`MissionShaping`] adds DB's progress term toward the next region, as a potential on
//!   the product state.
//!
//! ## Why every region is observed, not only the next one
//! The observation holds the distance and bearing to *every* region, in map order, not only
//! to those the automaton's next step needs. Three reasons: (1) counterfactual experience
//! (CRM) replays one transition's features under every automaton state, which is only sound
//! if the features do not depend on the automaton state; (2) the width stays fixed for every
//! mission on a map, so one controller architecture serves every formula; (3) which region
//! matters is exactly what the automaton-aware networks learn from the automaton state
//! (`mask`, `onehot`, `separate`), so nothing is lost. The price: a `none` network cannot
//! tell which region to head for, which is the point of that baseline.
//!
//! ## The progress shaping
//! For a goal in DFA state q, the *next regions* N(q) are those whose label alone moves q
//! to a state strictly closer to acceptance. With p the robot's position,
//! `Φ(p, q) = −k · Σ_goals min_{r ∈ N(q)} [dist(p, r) + R(q_r, r)]` (0 for a goal with no
//! next region), where `q_r` is the state after entering r and `R` the shortest route still
//! to drive from r to acceptance through next regions (straight lines between regions). With
//! `R` the potential does not drop when a region is entered (with `dist(p, r)` alone, entering
//! `a` of "a, then b" cost `k·dist(a, b)` at once, and the agents learned to stop at `a`'s rim);
//! and each step pays `F = γ_s·Φ(p', q') − Φ(p, q)`, with `γ_s` the `discount` given to
//! [`MissionShaping::new`] (the runner's `reward.progress_discount`, by default the learner's
//! γ). With `γ_s = γ` the term is potential-based shaping, which leaves optimal policies
//! unchanged but pays `k (1 − γ) |Φ|` per step for standing still, far more than a step of
//! progress far from the goal; with `γ_s = 1` it is DB's `β1 (d_t − d_{t+1})` along the
//! route, which pays nothing for standing still (see `configs/missions/experiment.toml` for
//! what that did to learning). Φ is not zeroed at termination:
//! acceptance has Φ = 0 by itself, and a crash or a violation keeps Φ where it happened (a
//! goal whose next state can no longer accept is measured in its state before), so an early
//! end refunds nothing; with Φ = 0 at every terminal state, as the temporal-goal wrapper's own
//! DFA potential has, a crash far from the goal paid back `k` × the route left. It is DB's
//! `β1 (d_t − d_{t+1})` toward the next region (potential-based in the sense of Ng et al.
//! (1999) on the non-terminal states when `γ_s = γ`), and recomputed for every
//! counterfactual automaton state: counterfactual rewards in `info.counterfactuals` get
//! their own `F`.
//!
//! ## Straight or around the walls
//! `dist(p, r)` and the gaps in `R` are straight lines by default. With
//! [`ProgressMetric::Geodesic`] (`reward.progress_metric = "geodesic"`,
//! [`MissionShaping::with_metric`]) they are the shortest drive around the map's obstacles
//! ([`DistanceField`]): with straight lines a place behind a wall makes the foot of the wall a
//! local minimum of the potential, where the agents learnt to wait until the time ran out.
//! The policy still sees only its laser and the straight-line features; the map is used
//! for the reward alone, as Habitat's PointNav reward uses the geodesic distance.

use super::env::{DiffDrive, FIRST_REGION};
use super::geodesic::DistanceField;
use super::geometry::{Vec2, wrap_angle};
use super::regions::Region;
use super::reward::ProgressMetric;
use crate::replay::{Scene, Snapshot};
use crate::wrappers::TemporalGoal;
use crate::{Action, Env, Info, LabelAlphabet, Labels, Obs, ObsSpace, Pose, Space, Step};

/// Appends three features per region to `out`: the distance from the robot's centre to the
/// region (0 inside) divided by `distance_scale` and capped at 1, then the sine and cosine
/// of the bearing of the region's centre relative to the heading.
pub fn region_features(regions: &[Region], pose: &Pose, distance_scale: f64, out: &mut Vec<f32>) {
    let p = Vec2::new(pose.x, pose.y);
    for r in regions {
        let d = r.distance(p);
        out.push((d / distance_scale).min(1.0) as f32);
        let rel = r.center() - p;
        let a = wrap_angle(rel.y.atan2(rel.x) - pose.theta);
        let (s, c) = a.sin_cos();
        out.push(s as f32);
        out.push(c as f32);
    }
}

/// For each state q and each next region `next[q][i]`: the shortest route still to drive
/// after entering it, through next regions until acceptance, with `gap(a, b)` the drive
/// from region a to region b. Each next region strictly
/// lowers the automaton's distance to acceptance, so the recursion ends; a state whose
/// next regions lead nowhere costs nothing more.
fn rest_of_route(
    a: &crate::wrappers::temporal_goal::GoalAutomaton,
    regions: usize,
    next: &[Vec<usize>],
    gap: &impl Fn(usize, usize) -> f64,
) -> Vec<Vec<f64>> {
    let n = next.len();
    // best[q][r]: the route from inside region r with the automaton in q (0 when q has no
    // next region), filled by increasing distance to acceptance.
    let mut order: Vec<usize> = (0..n)
        .filter(|&q| a.distance_to_accept(q as u32).is_some())
        .collect();
    order.sort_by_key(|&q| a.distance_to_accept(q as u32));
    // succ[q][k]: the state after entering q's k-th next region.
    let succ: Vec<Vec<usize>> = (0..n)
        .map(|q| {
            next[q]
                .iter()
                .map(|&r| a.step(q as u32, Labels::single(FIRST_REGION + r)) as usize)
                .collect()
        })
        .collect();
    let mut best = vec![vec![0.0f64; regions]; n];
    for &q in &order {
        if next[q].is_empty() {
            continue;
        }
        for from in 0..regions {
            best[q][from] = next[q]
                .iter()
                .zip(&succ[q])
                .map(|(&r, &q2)| gap(from, r) + best[q2][r])
                .fold(f64::INFINITY, f64::min);
        }
    }
    (0..n)
        .map(|q| {
            next[q]
                .iter()
                .zip(&succ[q])
                .map(|(&r, &q2)| best[q2][r])
                .collect()
        })
        .collect()
}

/// DB's progress term toward the automaton's next region, as potential-based shaping on the
/// product of positions and automaton states (see the [module docs](self)).
#[derive(Clone, Debug)]
pub struct MissionShaping {
    inner: TemporalGoal<DiffDrive>,
    regions: Vec<Region>,
    /// `next[g][q]`: the regions whose label moves goal g from q closer to acceptance.
    next: Vec<Vec<Vec<usize>>>,
    /// `after[g][q][i]`: the route still to drive once `next[g][q][i]` is entered (see
    /// [`rest_of_route`]).
    after: Vec<Vec<Vec<f64>>>,
    /// `alive[g][q]`: goal g can still accept from q.
    alive: Vec<Vec<bool>>,
    /// `reward.progress_metric = "geodesic"`: one distance field per region.
    fields: Option<Vec<DistanceField>>,
    scale: f64,
    discount: f64,
    position: Vec2,
}

/// The grid the geodesic progress metric plans on, metres per cell.
pub const GEODESIC_RESOLUTION: f64 = 0.05;

impl MissionShaping {
    /// Wraps a temporal goal over a diffdrive world, measuring distances by straight lines.
    /// `scale` is k in Φ (per metre; DB's β1 is the natural choice), `discount` is γ_s.
    pub fn new(inner: TemporalGoal<DiffDrive>, scale: f64, discount: f64) -> Self {
        Self::with_metric(inner, scale, discount, ProgressMetric::Euclidean)
    }

    /// [`MissionShaping::new`] with distances measured by `metric`. With
    /// [`ProgressMetric::Geodesic`], `dist(p, r)` is the shortest drive around the map's
    /// obstacles ([`DistanceField`] on a [`GEODESIC_RESOLUTION`] grid inflated by the robot's
    /// bounding radius) and the route between regions too; where a region cannot be reached
    /// on that grid (walled off, or the robot's centre off the grid) the straight line stands
    /// in.
    pub fn with_metric(
        inner: TemporalGoal<DiffDrive>,
        scale: f64,
        discount: f64,
        metric: ProgressMetric,
    ) -> Self {
        let regions = inner.inner().map().regions.clone();
        let fields = (metric == ProgressMetric::Geodesic).then(|| {
            let dd = inner.inner();
            let grid = dd.occupancy_grid(
                GEODESIC_RESOLUTION,
                dd.config().robot.footprint.bounding_radius(),
            );
            let fields: Vec<DistanceField> = regions
                .iter()
                .map(|r| DistanceField::to_region(&grid, r))
                .collect();
            (grid, fields)
        });
        let gap = |a: usize, b: usize| match &fields {
            Some((grid, f)) => f[b]
                .from_region(grid, &regions[a])
                .unwrap_or_else(|| regions[a].gap_to(&regions[b])),
            None => regions[a].gap_to(&regions[b]),
        };
        let next: Vec<Vec<Vec<usize>>> = inner
            .goals()
            .iter()
            .map(|g| {
                let a = &g.automaton;
                (0..a.num_states() as u32)
                    .map(|q| {
                        let Some(d) = a.distance_to_accept(q) else {
                            return Vec::new();
                        };
                        if a.is_accepting(q) {
                            return Vec::new();
                        }
                        (0..regions.len())
                            .filter(|r| {
                                let n = a.step(q, Labels::single(FIRST_REGION + r));
                                a.distance_to_accept(n).is_some_and(|dn| dn < d)
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let after = inner
            .goals()
            .iter()
            .zip(&next)
            .map(|(g, n)| rest_of_route(&g.automaton, regions.len(), n.as_slice(), &gap))
            .collect();
        let alive = inner
            .goals()
            .iter()
            .map(|g| {
                let a = &g.automaton;
                (0..a.num_states() as u32)
                    .map(|q| a.distance_to_accept(q).is_some())
                    .collect()
            })
            .collect();
        let position = {
            let p = inner.inner().pose();
            Vec2::new(p.x, p.y)
        };
        Self {
            inner,
            regions,
            next,
            after,
            alive,
            fields: fields.map(|(_, f)| f),
            scale,
            discount,
            position,
        }
    }

    /// The wrapped temporal goal.
    pub fn inner(&self) -> &TemporalGoal<DiffDrive> {
        &self.inner
    }

    /// The wrapped temporal goal, mutably.
    pub fn inner_mut(&mut self) -> &mut TemporalGoal<DiffDrive> {
        &mut self.inner
    }

    /// The regions that move goal `goal` from state `q` closer to acceptance, as indices
    /// into the map's regions.
    pub fn next_regions(&self, goal: usize, q: u32) -> &[usize] {
        &self.next[goal][q as usize]
    }

    /// The distance from `p` to region `r` by the metric chosen (see
    /// [`MissionShaping::with_metric`]).
    pub fn distance(&self, r: usize, p: Vec2) -> f64 {
        self.fields
            .as_ref()
            .and_then(|f| f[r].at(p))
            .unwrap_or_else(|| self.regions[r].distance(p))
    }

    /// Φ(p, qs) (see the module doc).
    pub fn potential(&self, p: Vec2, states: &[u32]) -> f64 {
        let mut sum = 0.0;
        for (g, &q) in states.iter().enumerate().take(self.next.len()) {
            let q = q as usize;
            let d = self.next[g][q]
                .iter()
                .zip(&self.after[g][q])
                .map(|(&r, rest)| self.distance(r, p) + rest)
                .fold(f64::INFINITY, f64::min);
            if d.is_finite() {
                sum += d;
            }
        }
        -self.scale * sum
    }

    /// The shaping term of a step from `(before, qs)` to `(after, next)`. The next potential
    /// is never zeroed at termination: acceptance has potential 0 by itself (no route left),
    /// and a crash or a violation keeps the potential where it happened, so ending an episode
    /// early refunds nothing (with Φ = 0 at every terminal state a crash far from the goal
    /// paid back `k` × the route left). A goal whose next state can no longer accept (a
    /// violation) is measured as in the state before it.
    fn term(&self, before: Vec2, after: Vec2, qs: &[u32], next: &[u32]) -> f64 {
        let next: Vec<u32> = next
            .iter()
            .zip(qs)
            .enumerate()
            .map(|(g, (&n, &q))| match self.alive.get(g) {
                Some(alive) if !alive[n as usize] => q,
                _ => n,
            })
            .collect();
        self.discount * self.potential(after, &next) - self.potential(before, qs)
    }

    fn remember(&mut self, info: &Info) {
        if let Some(p) = info.pose {
            self.position = Vec2::new(p.x, p.y);
        }
    }
}

impl Env for MissionShaping {
    fn observation_space(&self) -> ObsSpace {
        self.inner.observation_space()
    }

    fn action_space(&self) -> Space {
        self.inner.action_space()
    }

    fn propositions(&self) -> Vec<String> {
        self.inner.propositions()
    }

    fn label_alphabet(&self) -> LabelAlphabet {
        self.inner.label_alphabet()
    }

    fn scene(&self) -> Option<Scene> {
        self.inner.scene()
    }

    fn snapshot(&self) -> Option<Snapshot> {
        self.inner.snapshot()
    }

    fn reset(&mut self, seed: Option<u64>) -> (Obs, Info) {
        let (obs, info) = self.inner.reset(seed);
        self.remember(&info);
        (obs, info)
    }

    fn stored_episodes(&self) -> usize {
        self.inner.stored_episodes()
    }

    fn reset_episode(&mut self, index: usize, seed: u64) -> (Obs, Info) {
        let (obs, info) = self.inner.reset_episode(index, seed);
        self.remember(&info);
        (obs, info)
    }

    fn step(&mut self, action: &Action) -> Step {
        let before = self.position;
        let states: Vec<u32> = self.inner.states().to_vec();
        let mut step = self.inner.step(action);
        self.remember(&step.info);
        let after = self.position;
        let g = self.next.len();
        let next_states = &step.obs.automata[step.obs.automata.len() - g..];
        step.reward += self.term(before, after, &states, next_states);
        let mut cfs = std::mem::take(&mut step.info.counterfactuals);
        for c in &mut cfs {
            c.reward += self.term(before, after, &c.automata, &c.next_automata);
        }
        step.info.counterfactuals = cfs;
        step
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffdrive::{DiffDriveConfig, Map};
    use crate::wrappers::TemporalGoalConfig;
    use std::sync::Arc;

    fn room() -> Arc<Map> {
        Arc::new(
            Map::from_vector_str(
                "bounds = [[0.0, 0.0], [3.0, 3.0]]\n\
                 [[regions]]\nname = \"a\"\ncenter = [0.6, 0.6]\nradius = 0.3\n\
                 [[regions]]\nname = \"b\"\npoints = [[2.0, 2.0], [2.8, 2.0], [2.8, 2.8], [2.0, 2.8]]\n",
                "room.toml",
            )
            .unwrap(),
        )
    }

    #[test]
    fn regions_label_steps_and_are_observed() {
        let dd = DiffDrive::from_map(room(), DiffDriveConfig::default())
            .unwrap()
            .with_mission()
            .unwrap();
        assert_eq!(
            dd.propositions(),
            ["at_target", "collision", "unsafe", "a", "b"]
        );
        assert_eq!(dd.observation_space().features.dim(), 24 + 3 * 2 + 2);
        let mut dd = dd;
        let (obs, _) = dd.reset_to(&crate::diffdrive::EpisodeSpec {
            start: Pose {
                x: 0.6,
                y: 0.6,
                theta: 0.0,
            },
            target: Vec2::new(2.5, 2.5),
        });
        assert!(dd.observation_space().contains(&obs));
        // Inside `a`: its distance feature is 0; `b`'s bearing is 45° to the left.
        assert_eq!(obs.features[24], 0.0);
        assert!((obs.features[28] - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-4);
        let step = dd.step(&Action::Continuous(vec![0.0, 0.0]));
        assert_eq!(step.info.labels.names(&dd.propositions()), ["a"]);
        // The replay scene records the places, and they survive a round trip through JSON.
        let scene = dd.scene().unwrap();
        assert_eq!(scene.regions.len(), 2);
        assert_eq!(scene.regions[0].circle, Some([0.6, 0.6, 0.3]));
        assert_eq!(scene.regions[1].points.len(), 4);
        let back: Scene = serde_json::from_str(&serde_json::to_string(&scene).unwrap()).unwrap();
        assert_eq!(back, scene);
        let shapes: Vec<Region> = scene
            .regions
            .iter()
            .filter_map(Region::from_scene)
            .collect();
        assert_eq!(shapes, dd.map().regions);
        // A scene written before places were recorded has none.
        let mut old = serde_json::to_value(&scene).unwrap();
        old.as_object_mut().unwrap().remove("regions");
        let old: Scene = serde_json::from_value(old).unwrap();
        assert!(old.regions.is_empty());
        assert!(!step.terminated);
        // A map without regions cannot carry a mission.
        let e = DiffDrive::new(DiffDriveConfig::default())
            .unwrap()
            .with_mission();
        assert!(e.is_ok(), "the training map has regions");
        let bare =
            Map::from_vector_str("bounds = [[0.0, 0.0], [3.0, 3.0]]\n", "bare.toml").unwrap();
        let e = DiffDrive::from_map(Arc::new(bare), DiffDriveConfig::default())
            .unwrap()
            .with_mission()
            .unwrap_err()
            .to_string();
        assert!(e.contains("bare.toml") && e.contains("no regions"), "{e}");
    }

    /// Whether `pose` is farther than `berth` from every region of `map`.
    fn outside(map: &Map, pose: &Pose, berth: f64) -> bool {
        map.regions
            .iter()
            .all(|r| r.distance(Vec2::new(pose.x, pose.y)) > berth)
    }

    #[test]
    fn mission_episodes_start_outside_every_region() {
        let mut moved = 0;
        for name in ["train", "corridors", "clutter", "utraps", "rooms"] {
            let cfg = DiffDriveConfig {
                map: name.into(),
                ..DiffDriveConfig::default()
            };
            let plain = DiffDrive::new(cfg.clone()).unwrap();
            let berth = plain.config().robot.footprint.bounding_radius();
            let map = plain.map().clone();
            let mut env = plain.clone().with_mission().unwrap();
            // Stored evaluation episodes: starts in or near a region are replaced, the
            // others (and every target) kept.
            assert_eq!(env.stored_episodes(), plain.stored_episodes());
            for (i, (a, b)) in plain
                .evaluation_pairs()
                .iter()
                .zip(env.evaluation_pairs().to_vec())
                .enumerate()
            {
                assert!(outside(&map, &b.start, berth), "{name}: stored episode {i}");
                assert_eq!(a.target, b.target);
                if outside(&map, &a.start, berth) {
                    assert_eq!(*a, b, "{name}: stored episode {i} was fine");
                } else {
                    moved += 1;
                }
                let (_, info) = env.reset_episode(i, 7);
                assert!(
                    info.labels.iter().all(|l| l < FIRST_REGION),
                    "{name}: stored episode {i} starts in a region"
                );
            }
            // Random resets, seeded and not, and deterministic per seed.
            let mut twin = plain.with_mission().unwrap();
            for k in 0..200 {
                let seed = (k % 3 == 0).then_some(k);
                let (_, info) = env.reset(seed);
                twin.reset(seed);
                assert!(outside(&map, &env.pose(), berth), "{name}: reset {k}");
                assert!(info.labels.iter().all(|l| l < FIRST_REGION));
                assert_eq!(env.pose(), twin.pose(), "{name}: reset {k} is seeded");
            }
        }
        assert!(
            moved > 0,
            "some stored starts of the built-in maps lie in a region"
        );
        // A region over the whole map leaves no start: a clear error naming the map.
        let covered = Map::from_vector_str(
            "bounds = [[0.0, 0.0], [3.0, 3.0]]\n\
             [[regions]]\nname = \"hall\"\npoints = [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [0.0, 3.0]]\n",
            "covered.toml",
        )
        .unwrap();
        let e = DiffDrive::from_map(Arc::new(covered), DiffDriveConfig::default())
            .unwrap()
            .with_mission()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("covered.toml") && e.contains("outside the map's regions"),
            "{e}"
        );
    }

    #[test]
    fn shaping_pays_progress_toward_the_next_region_and_for_counterfactuals() {
        let mut cfg = DiffDriveConfig::default();
        // DB: no speed term, so the reward is the shaping alone.
        cfg.reward.kind = crate::diffdrive::RewardKind::Db;
        let dd = DiffDrive::from_map(room(), cfg)
            .unwrap()
            .with_mission()
            .unwrap();
        let mut goals = TemporalGoalConfig::single("F (a & F b)");
        goals.goals[0].logic = crate::wrappers::temporal_goal::GoalLogic::Ltlf;
        goals.counterfactuals = true;
        let tg = TemporalGoal::from_config(dd, &goals, "room").unwrap();
        let mut env = MissionShaping::new(tg, 10.0, 1.0);
        let q0 = env.inner().states()[0];
        assert_eq!(env.next_regions(0, q0), [0]);
        env.inner_mut()
            .inner_mut()
            .reset_to(&crate::diffdrive::EpisodeSpec {
                start: Pose {
                    x: 1.5,
                    y: 0.6,
                    theta: std::f64::consts::PI,
                },
                target: Vec2::new(2.5, 2.5),
            });
        env.remember(&Info {
            pose: Some(env.inner().inner().pose()),
            ..Info::default()
        });
        // Drive straight toward `a` (west): the reward is 10 × the distance gained.
        let before = env.inner().inner().pose();
        let step = env.step(&Action::Continuous(vec![6.0, 6.0]));
        let after = env.inner().inner().pose();
        let gained = before.x - after.x;
        assert!(gained > 0.01);
        assert!(
            (step.reward - 10.0 * gained).abs() < 1e-6,
            "{}",
            step.reward
        );
        // The counterfactual from the state waiting for `b` is paid toward `b` instead.
        let cf = step
            .info
            .counterfactuals
            .iter()
            .find(|c| c.automata[0] != q0)
            .unwrap();
        let qb = cf.automata[0];
        let nb = env.next_regions(0, qb);
        assert_eq!(nb, [1], "the state after `a` waits for `b`");
        // Entering `a` costs nothing: the potential counts the route on to `b`, so just
        // outside `a` (waiting for it) and just inside (waiting for `b`) are worth the same
        // up to the few centimetres between them.
        let (ra, rb) = (&env.regions[0], &env.regions[1]);
        let c = ra.center();
        let toward_b = (rb.center() - c) * (1.0 / (rb.center() - c).norm());
        let edge = |off: f64| c + toward_b * off;
        let radius = (0..200)
            .map(|i| f64::from(i) * 0.005)
            .find(|&o| ra.distance(edge(o)) > 0.0)
            .unwrap();
        let (outside, inside) = (edge(radius + 0.01), edge(radius - 0.01));
        let jump = env.potential(inside, &[qb]) - env.potential(outside, &[q0]);
        assert!(
            jump.abs() < 10.0 * 0.05,
            "entering `a` changes the potential by {jump}"
        );
        // At `a`'s centre, waiting for `a`, what is left is the gap from `a` to `b`.
        let gap = ra.gap_to(rb);
        assert!(gap > 0.5 && gap < rb.distance(c) - 0.25, "{gap}");
        assert!((env.potential(c, &[q0]) + 10.0 * gap).abs() < 1e-9);
    }

    #[test]
    fn geodesic_progress_goes_round_a_wall_straight_lines_go_through() {
        // A wall from the floor to y = 2 at x = 1.5: `b` is behind it, seen from the left.
        let map = Arc::new(
            Map::from_vector_str(
                "bounds = [[0.0, 0.0], [3.0, 3.0]]\n\
                 [[rect]]\nmin = [1.45, 0.0]\nmax = [1.55, 2.0]\n\
                 [[regions]]\nname = \"a\"\ncenter = [0.5, 2.6]\nradius = 0.2\n\
                 [[regions]]\nname = \"b\"\ncenter = [2.3, 0.5]\nradius = 0.2\n",
                "wall.toml",
            )
            .unwrap(),
        );
        let build = |metric| {
            let dd = DiffDrive::from_map(map.clone(), DiffDriveConfig::default())
                .unwrap()
                .with_mission()
                .unwrap();
            let mut goals = TemporalGoalConfig::single("F b");
            goals.goals[0].logic = crate::wrappers::temporal_goal::GoalLogic::Ltlf;
            let tg = TemporalGoal::from_config(dd, &goals, "wall").unwrap();
            MissionShaping::with_metric(tg, 10.0, 1.0, metric)
        };
        let straight = build(ProgressMetric::Euclidean);
        let geodesic = build(ProgressMetric::Geodesic);
        let q = [straight.inner().states()[0]];
        let at_wall = Vec2::new(1.3, 0.5);
        let up = Vec2::new(1.3, 1.5);
        // Straight lines: the foot of the wall is closer than a point up toward its end.
        assert!(straight.potential(at_wall, &q) > straight.potential(up, &q));
        // Around the wall: going up toward its end is progress, and the drive is longer
        // than the line (the wall inflated by 0.13 m: 1.63 up, 0.36 across, 1.54 down to
        // b's rim, plus the 8-connected grid's few %).
        assert!(geodesic.potential(up, &q) > geodesic.potential(at_wall, &q));
        let d = geodesic.distance(1, at_wall);
        assert!(d > 3.5 && d < 3.9, "{d}");
        assert!((straight.distance(1, at_wall) - 0.8).abs() < 1e-9);
        // Nearer the wall along the floor is no closer by the drive.
        assert!(geodesic.distance(1, Vec2::new(1.33, 0.5)) >= d - 0.05);
    }
}
