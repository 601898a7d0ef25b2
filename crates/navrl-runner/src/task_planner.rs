//! The automaton as a task planner: the cheapest sequence of a map's places that satisfies a
//! temporal mission, by route length.
//!
//! **The graph** is the product of the mission's DFA and the map's places: a node is an
//! automaton state and a place (or the robot's start), and an edge drives from one place to
//! another along the route the global planner ([`crate::planner`], Theta*) finds between
//! them. Its cost is the route's length.
//!
//! **What a move may do.** Before a route is planned from a node in state `q`, every grid
//! cell whose labels would send `q` to a *dead* state (one from which acceptance is
//! unreachable, e.g. `G !hazard` after the hazard) is blocked, with `forbidden_margin` metres
//! around it, so the route detours around forbidden regions. Then the labels along the
//! planned route are checked, not only at its end: the route is sampled every half cell, each
//! sample labelled with the regions containing it, and the DFA is run on that label sequence
//! (consecutive equal labels read once); a route that passes a dead state is rejected, and the
//! state after the route (at the place) is the edge's target state. So passing through a
//! place on the way counts, as it does for the robot.
//!
//! **Search**: Dijkstra from the start node to the first node whose state accepts; ties are
//! broken by node index, so plans are deterministic. An unreachable acceptance is an error
//! that says which places could not be reached, not an empty plan.
//!
//! **Assumptions.** Reading each run of equal labels once is exact for stutter-invariant
//! formulas (no `X`/next operator, as every mission of `configs/missions`); the robot's
//! labels repeat for many steps. Only region labels are planned for: `collision` and `unsafe`
//! are taken as absent. A place's goal point is the free cell (after the planner's widest
//! inflation that has one) inside the region nearest to its centre; a region with no free
//! cell cannot be visited.
//!
//! Cost: at most `states × (places + 1) × places` Theta* queries per plan; the routes
//! between places are cached per automaton state across plans, so re-planning from a new
//! position costs `states × places` new queries at most.

use crate::planner::LayeredPlanner;
use navrl_env::Labels;
use navrl_env::diffdrive::{FIRST_REGION, Region, Vec2};
use navrl_env::wrappers::GoalAutomaton;
use std::collections::{BinaryHeap, HashMap};

/// A place the planner can send the robot to.
#[derive(Debug, Clone, PartialEq)]
pub struct Place {
    /// The region's name.
    pub name: String,
    /// The region's index on the map (its proposition is `FIRST_REGION + region`).
    pub region: usize,
    /// Where the robot is sent: a free point inside the region.
    pub goal: [f64; 2],
}

/// One leg of a plan: drive to `place` along `route`.
#[derive(Debug, Clone, PartialEq)]
pub struct Leg {
    /// Index into [`TaskPlanner::places`].
    pub place: usize,
    /// The route's corner points, from the leg's start to the place's goal point.
    pub route: Vec<[f64; 2]>,
    /// The route's length, metres.
    pub length: f64,
    /// The automaton states the route passes, in order, ending with the state at the place.
    pub states: Vec<u32>,
}

impl Leg {
    /// The automaton state at the end of the leg.
    pub fn end_state(&self) -> u32 {
        *self.states.last().expect("a leg passes at least one state")
    }
}

/// The cheapest accepting sequence of places.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskPlan {
    /// The legs, in driving order (empty when the start state already accepts).
    pub legs: Vec<Leg>,
    /// Total route length, metres.
    pub length: f64,
}

impl TaskPlan {
    /// The places visited, by name, in order.
    pub fn names<'a>(&self, places: &'a [Place]) -> Vec<&'a str> {
        self.legs
            .iter()
            .map(|l| places[l.place].name.as_str())
            .collect()
    }
}

/// Why no plan exists.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskPlanError {
    /// The automaton cannot accept from the start state at all.
    #[error("the mission can no longer be satisfied: automaton state {0} cannot reach acceptance")]
    Dead(u32),
    /// No sequence of reachable places leads to acceptance.
    #[error(
        "no sequence of places satisfies the mission on this map: {reached} of {states} \
         automaton states reached, none accepting{}",
        detail(unreachable)
    )]
    Unsatisfiable {
        /// Product states reached.
        reached: usize,
        /// Automaton states.
        states: usize,
        /// Places no route reached without a violation.
        unreachable: Vec<String>,
    },
    /// A region has no free point to drive to.
    #[error("region `{0}` has no free cell after inflating obstacles: the robot cannot enter it")]
    NoGoal(String),
}

fn detail(unreachable: &[String]) -> String {
    if unreachable.is_empty() {
        String::new()
    } else {
        format!(
            " (never reached without a violation: {})",
            unreachable.join(", ")
        )
    }
}

/// Settings of the task planner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskPlannerConfig {
    /// The berth kept around cells that would violate the mission, metres. Default 0.3.
    pub forbidden_margin: f64,
}

impl Default for TaskPlannerConfig {
    fn default() -> Self {
        Self {
            forbidden_margin: 0.3,
        }
    }
}

/// Plans missions over one map's places (see the [module docs](self)).
#[derive(Debug)]
pub struct TaskPlanner<'a> {
    automaton: &'a GoalAutomaton,
    regions: &'a [Region],
    planner: &'a LayeredPlanner,
    config: TaskPlannerConfig,
    places: Vec<Place>,
    /// Per automaton state: the route planner with that state's forbidden cells blocked.
    blocked: HashMap<u32, LayeredPlanner>,
    /// Routes between places per (state, from, to): `None` when there is none.
    routes: HashMap<(u32, usize, usize), Option<Leg>>,
}

/// A product node in Dijkstra's queue.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Open {
    cost: f64,
    node: usize,
}

impl Eq for Open {}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Open {
    // A min-heap on cost, ties by node index (deterministic plans).
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other
            .cost
            .total_cmp(&self.cost)
            .then_with(|| other.node.cmp(&self.node))
    }
}

/// The labels of a point: the regions containing it.
fn labels_at(regions: &[Region], p: [f64; 2]) -> Labels {
    let mut l = Labels::EMPTY;
    for i in navrl_env::diffdrive::regions::containing(regions, Vec2::new(p[0], p[1])) {
        l.insert(FIRST_REGION + i);
    }
    l
}

fn route_length(route: &[[f64; 2]]) -> f64 {
    route
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

impl<'a> TaskPlanner<'a> {
    /// A planner for the mission `automaton` (compiled against the map's propositions, so
    /// region `i` is proposition `FIRST_REGION + i`) over `regions`, routing with `planner`.
    /// Errors when a region has no free point.
    pub fn new(
        automaton: &'a GoalAutomaton,
        regions: &'a [Region],
        planner: &'a LayeredPlanner,
        config: TaskPlannerConfig,
    ) -> Result<Self, TaskPlanError> {
        let mut places = Vec::with_capacity(regions.len());
        for (i, r) in regions.iter().enumerate() {
            let c = r.center();
            let goal = planner
                .layers()
                .iter()
                .find_map(|(_, p)| {
                    p.free_centres(|q| r.contains(Vec2::new(q[0], q[1])))
                        .into_iter()
                        .min_by(|a, b| {
                            let da = (a[0] - c.x).hypot(a[1] - c.y);
                            let db = (b[0] - c.x).hypot(b[1] - c.y);
                            da.total_cmp(&db)
                        })
                })
                .ok_or_else(|| TaskPlanError::NoGoal(r.name.clone()))?;
            places.push(Place {
                name: r.name.clone(),
                region: i,
                goal,
            });
        }
        Ok(Self {
            automaton,
            regions,
            planner,
            config,
            places,
            blocked: HashMap::new(),
            routes: HashMap::new(),
        })
    }

    /// The places, in map order.
    pub fn places(&self) -> &[Place] {
        &self.places
    }

    /// Whether the automaton is dead in `q` (acceptance unreachable).
    fn dead(&self, q: u32) -> bool {
        self.automaton.is_sink(q)
    }

    /// The route planner of automaton state `q`: cells within the margin of a point whose
    /// labels kill `q` are blocked, for routes and for [`LayeredPlanner::visible`] (a waypoint
    /// follower driving a leg in state `q` should ask this planner what is in sight).
    pub fn route_planner(&mut self, q: u32) -> &LayeredPlanner {
        if !self.blocked.contains_key(&q) {
            let a = self.automaton;
            let regions = self.regions;
            let margin = self.config.forbidden_margin;
            // The regions whose label alone kills q; and, for overlaps, the sets of them.
            let killers: Vec<usize> = (0..regions.len())
                .filter(|&r| a.is_sink(a.step(q, Labels::single(FIRST_REGION + r))))
                .collect();
            let p = if killers.is_empty() {
                self.planner.clone()
            } else {
                self.planner.with_blocked(|c| {
                    let v = Vec2::new(c[0], c[1]);
                    let here = labels_at(regions, c);
                    a.is_sink(a.step(q, here))
                        || killers.iter().any(|&r| regions[r].distance(v) <= margin)
                })
            };
            self.blocked.insert(q, p);
        }
        &self.blocked[&q]
    }

    /// Whether point `p` is forbidden in automaton state `q`: its labels would kill `q`, or it
    /// lies within `margin` metres of a region whose label alone kills `q` (what a shield
    /// keeps the robot's centre out of).
    pub fn forbidden(&self, q: u32, p: [f64; 2], margin: f64) -> bool {
        let a = self.automaton;
        let v = Vec2::new(p[0], p[1]);
        a.is_sink(a.step(q, labels_at(self.regions, p)))
            || self.regions.iter().enumerate().any(|(r, region)| {
                region.distance(v) <= margin
                    && a.is_sink(a.step(q, Labels::single(FIRST_REGION + r)))
            })
    }

    /// Plans a route from `from` to place `to` in state `q` and runs the automaton along
    /// it; `None` when there is no route or it passes a dead state.
    fn leg(&mut self, q: u32, from: [f64; 2], to: usize) -> Option<Leg> {
        let goal = self.places[to].goal;
        let (route, _) = self.route_planner(q).plan(from, goal).ok()?;
        let step = self.planner.layers()[0].1.resolution() / 2.0;
        let mut states = vec![q];
        let mut state = q;
        let mut last: Option<Labels> = None;
        let mut read = |p: [f64; 2], state: &mut u32, states: &mut Vec<u32>| -> bool {
            let l = labels_at(self.regions, p);
            if last != Some(l) {
                last = Some(l);
                let next = self.automaton.step(*state, l);
                if next != *state {
                    states.push(next);
                    *state = next;
                }
                if self.automaton.is_sink(next) {
                    return false;
                }
            }
            true
        };
        for w in route.windows(2) {
            let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            let n = (len / step).ceil().max(1.0) as usize;
            for k in 0..n {
                let f = k as f64 / n as f64;
                let p = [
                    w[0][0] + f * (w[1][0] - w[0][0]),
                    w[0][1] + f * (w[1][1] - w[0][1]),
                ];
                if !read(p, &mut state, &mut states) {
                    return None;
                }
            }
        }
        let end = *route.last()?;
        if !read(end, &mut state, &mut states) {
            return None;
        }
        Some(Leg {
            place: to,
            length: route_length(&route),
            route,
            states,
        })
    }

    /// The cheapest plan from position `start` in automaton state `q`.
    pub fn plan(&mut self, start: [f64; 2], q: u32) -> Result<TaskPlan, TaskPlanError> {
        if self.dead(q) {
            return Err(TaskPlanError::Dead(q));
        }
        let a = self.automaton;
        if a.is_accepting(q) {
            return Ok(TaskPlan {
                legs: Vec::new(),
                length: 0.0,
            });
        }
        let np = self.places.len();
        let ns = a.num_states();
        // Node index: state * (places + 1) + at, `at == places` being the start.
        let node = |q: u32, at: usize| q as usize * (np + 1) + at;
        let mut dist = vec![f64::INFINITY; ns * (np + 1)];
        let mut prev: Vec<Option<(usize, Leg)>> = vec![None; ns * (np + 1)];
        let mut heap = BinaryHeap::new();
        let s = node(q, np);
        dist[s] = 0.0;
        heap.push(Open { cost: 0.0, node: s });
        let mut reached_place = vec![false; np];
        let mut reached = 0;
        // Dijkstra proper over the product graph.
        while let Some(Open { cost, node: u }) = heap.pop() {
            if cost > dist[u] {
                continue;
            }
            reached += 1;
            let (qu, at) = ((u / (np + 1)) as u32, u % (np + 1));
            if a.is_accepting(qu) {
                let mut legs = Vec::new();
                let mut v = u;
                while let Some((p, leg)) = prev[v].clone() {
                    legs.push(leg);
                    v = p;
                }
                legs.reverse();
                return Ok(TaskPlan { legs, length: cost });
            }
            #[allow(clippy::needless_range_loop)] // `to` also names the place
            for to in 0..np {
                if to == at {
                    continue;
                }
                let leg = if at == np {
                    self.leg(qu, start, to)
                } else {
                    let key = (qu, at, to);
                    if !self.routes.contains_key(&key) {
                        let from = self.places[at].goal;
                        let l = self.leg(qu, from, to);
                        self.routes.insert(key, l);
                    }
                    self.routes[&key].clone()
                };
                let Some(leg) = leg else { continue };
                reached_place[to] = true;
                let v = node(leg.end_state(), to);
                let c = cost + leg.length;
                if c < dist[v] {
                    dist[v] = c;
                    prev[v] = Some((u, leg));
                    heap.push(Open { cost: c, node: v });
                }
            }
        }
        Err(TaskPlanError::Unsatisfiable {
            reached,
            states: ns,
            unreachable: self
                .places
                .iter()
                .zip(&reached_place)
                .filter(|(_, r)| !**r)
                .map(|(p, _)| p.name.clone())
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::OccupancyGrid;
    use navrl_env::Env as _;
    use navrl_env::diffdrive::{DiffDrive, DiffDriveConfig, Map};
    use navrl_env::wrappers::temporal_goal::GoalLogic;
    use std::sync::Arc;

    /// A map from vector text, its planner (0.05 m cells, inflation 0.15 m) and its
    /// propositions and alphabet.
    fn setup(text: &str) -> (Arc<Map>, LayeredPlanner, DiffDrive) {
        let map = Arc::new(Map::from_vector_str(text, "test.toml").unwrap());
        let dd = DiffDrive::from_map(map.clone(), DiffDriveConfig::default()).unwrap();
        let g = OccupancyGrid::from(&dd.occupancy_grid(0.05, 0.0));
        (map, LayeredPlanner::new(&g, &[0.15]), dd)
    }

    fn compile(formula: &str, dd: &DiffDrive) -> GoalAutomaton {
        GoalAutomaton::compile(
            formula,
            GoalLogic::Ltlf,
            &dd.propositions(),
            &dd.label_alphabet(),
            10_000,
            "test map",
        )
        .unwrap()
    }

    /// An open 10 m x 4 m hall: `a` near the start, `b` far, `c` at the far right.
    const HALL: &str = "bounds = [[0.0, 0.0], [10.0, 4.0]]\nwalls = true\n\
        [[regions]]\nname = \"a\"\ncenter = [2.0, 2.0]\nradius = 0.3\n\
        [[regions]]\nname = \"b\"\ncenter = [8.0, 3.0]\nradius = 0.3\n\
        [[regions]]\nname = \"c\"\ncenter = [9.0, 1.0]\nradius = 0.3\n";

    #[test]
    fn a_choice_takes_the_cheaper_alternative_in_the_cheaper_order() {
        let (map, planner, dd) = setup(HALL);
        // `F (a | b) & F c` from (1, 1): a then c (1.4 + 7.3 m) beats c then b and b then c.
        let dfa = compile("F (a | b) & F c", &dd);
        let mut tp =
            TaskPlanner::new(&dfa, &map.regions, &planner, TaskPlannerConfig::default()).unwrap();
        let plan = tp.plan([1.0, 1.0], dfa.initial()).unwrap();
        assert_eq!(plan.names(tp.places()), ["a", "c"]);
        assert!(dfa.is_accepting(plan.legs[1].end_state()));
        // Starting near c, the order flips: c first, then b (nearer than a).
        let plan = tp.plan([9.0, 2.0], dfa.initial()).unwrap();
        assert_eq!(plan.names(tp.places()), ["c", "b"]);
        // The total is the sum of the legs, and each leg ends at its place's goal point.
        let sum: f64 = plan.legs.iter().map(|l| l.length).sum();
        assert!((plan.length - sum).abs() < 1e-9);
        for l in &plan.legs {
            assert_eq!(*l.route.last().unwrap(), tp.places()[l.place].goal);
        }
    }

    #[test]
    fn a_sequence_visits_in_order_and_an_accepting_start_needs_nothing() {
        let (map, planner, dd) = setup(HALL);
        let dfa = compile("F (c & F (a & F b))", &dd);
        let mut tp =
            TaskPlanner::new(&dfa, &map.regions, &planner, TaskPlannerConfig::default()).unwrap();
        let plan = tp.plan([1.0, 1.0], dfa.initial()).unwrap();
        assert_eq!(plan.names(tp.places()), ["c", "a", "b"]);
        let done = plan.legs[2].end_state();
        assert!(tp.plan([5.0, 2.0], done).unwrap().legs.is_empty());
    }

    /// A 6 m x 6 m room cut by a wall at y = 3 with two gaps: a hazard fills the short one.
    const DETOUR: &str = "bounds = [[0.0, 0.0], [6.0, 6.0]]\nwalls = true\n\
        [[rect]]\nmin = [0.0, 2.9]\nmax = [2.0, 3.1]\n\
        [[rect]]\nmin = [3.0, 2.9]\nmax = [5.0, 3.1]\n\
        [[regions]]\nname = \"goal\"\ncenter = [2.5, 5.0]\nradius = 0.3\n\
        [[regions]]\nname = \"hazard\"\npoints = [[1.9, 2.4], [3.1, 2.4], [3.1, 3.6], [1.9, 3.6]]\n";

    #[test]
    fn forbidden_points_and_sight_follow_the_automaton_state() {
        let (map, planner, dd) = setup(DETOUR);
        let dfa = compile("F goal & G !hazard", &dd);
        let mut tp =
            TaskPlanner::new(&dfa, &map.regions, &planner, TaskPlannerConfig::default()).unwrap();
        let q = dfa.initial();
        // Inside the hazard, and within the margin of its rim (x = 1.9), is forbidden.
        assert!(tp.forbidden(q, [2.5, 3.0], 0.0));
        assert!(tp.forbidden(q, [1.85, 3.0], 0.1));
        assert!(!tp.forbidden(q, [1.85, 3.0], 0.0));
        assert!(!tp.forbidden(q, [4.0, 1.0], 0.3));
        // The goal is not forbidden.
        assert!(!tp.forbidden(q, [2.5, 5.0], 0.3));
        // State q's planner does not see across the hazard; the map's plain planner does.
        let (below, above) = ([2.5, 2.0], [2.5, 4.0]);
        assert!(planner.visible(below, above));
        assert!(!tp.route_planner(q).visible(below, above));
    }

    #[test]
    fn a_forbidden_zone_forces_a_detour_checked_along_the_route() {
        let (map, planner, dd) = setup(DETOUR);
        let start = [2.5, 1.0];
        // Without the rule, the route goes straight through the near gap (and the hazard).
        let free = compile("F goal", &dd);
        let mut tp =
            TaskPlanner::new(&free, &map.regions, &planner, TaskPlannerConfig::default()).unwrap();
        let direct = tp.plan(start, free.initial()).unwrap();
        assert_eq!(direct.names(tp.places()), ["goal"]);
        assert!(direct.length < 4.5, "{}", direct.length);
        // With `G !hazard` the route takes the far gap (x in [5, 6]): 2.9 m longer, and no
        // point of it is in the hazard.
        let safe = compile("F goal & G !hazard", &dd);
        let mut tp =
            TaskPlanner::new(&safe, &map.regions, &planner, TaskPlannerConfig::default()).unwrap();
        let plan = tp.plan(start, safe.initial()).unwrap();
        assert_eq!(plan.names(tp.places()), ["goal"]);
        assert!(
            plan.length > direct.length + 2.5,
            "{} vs {}",
            plan.length,
            direct.length
        );
        let leg = &plan.legs[0];
        assert!(leg.route.iter().any(|p| p[0] > 5.0), "{:?}", leg.route);
        for w in crate::planner::waypoints(&leg.route, 0.02) {
            assert!(!map.regions[1].contains(Vec2::new(w[0], w[1])), "{w:?}");
        }
        assert!(safe.is_accepting(leg.end_state()));
    }

    #[test]
    fn an_unsatisfiable_mission_is_a_clear_error() {
        // The only way to `goal` is the near gap, and the hazard fills it.
        let closed = DETOUR.replace(
            "min = [3.0, 2.9]\nmax = [5.0, 3.1]",
            "min = [3.0, 2.9]\nmax = [6.0, 3.1]",
        );
        let (map, planner, dd) = setup(&closed);
        let dfa = compile("F goal & G !hazard", &dd);
        let mut tp =
            TaskPlanner::new(&dfa, &map.regions, &planner, TaskPlannerConfig::default()).unwrap();
        let e = tp.plan([2.5, 1.0], dfa.initial()).unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(&e, TaskPlanError::Unsatisfiable { unreachable, .. } if unreachable.contains(&"goal".to_string())),
            "{msg}"
        );
        assert!(
            msg.contains("no sequence of places") && msg.contains("goal"),
            "{msg}"
        );
        // A dead start state says so.
        let dead = dfa.step(dfa.initial(), Labels::single(FIRST_REGION + 1));
        let e = tp.plan([2.5, 1.0], dead).unwrap_err();
        assert_eq!(e, TaskPlanError::Dead(dead));
    }
}
