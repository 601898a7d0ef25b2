//! Training along planned routes: in a share `route_fraction` of the training episodes the
//! agent's target is not the episode's goal but the global planner's current waypoint toward
//! it, exactly as under the planner at evaluation ([`super::eval`]: Theta* on the inflated
//! map, waypoints every `planner.spacing`, the next one within `planner.reach`). The reward's
//! progress term is paid toward that waypoint, and the episode succeeds at the goal.
//!
//! Why: the planner + DB-V agent is only as good as the agent at the short legs the planner
//! hands it, which run through doors and gaps that random targets seldom make it cross
//! (under the planner the agents of session 6 collided in 37 % of corridors' episodes and
//! timed out at its 0.7 m gaps). Training on both kinds of episode keeps the mapless skill
//! (random targets, no route) and teaches the legs.

use super::PlannerConfig;
use super::eval::{WaypointFollower, retarget, world_planner};
use crate::planner::{self, LayeredPlanner};
use navrl_env::diffdrive::{DiffDrive, Map};
use navrl_env::replay::{Scene, Snapshot};
use navrl_env::{Action, Env, Info, Obs, ObsSpace, Space, Step};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// A [`DiffDrive`] whose target follows planned routes in a share of its episodes.
pub struct Routed {
    env: DiffDrive,
    planner_cfg: PlannerConfig,
    fraction: f64,
    rng: ChaCha8Rng,
    /// The world the planner was built for and the planner.
    planner: Option<(Arc<Map>, LayeredPlanner)>,
    /// The episode's route, when it follows one, and its goal.
    route: Option<(WaypointFollower, [f64; 2])>,
}

impl std::fmt::Debug for Routed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Routed")
            .field("fraction", &self.fraction)
            .finish_non_exhaustive()
    }
}

impl Routed {
    /// Wraps `env`; `fraction` of its random-mode resets follow a planned route.
    pub fn new(env: DiffDrive, planner_cfg: PlannerConfig, fraction: f64) -> Self {
        Self {
            env,
            planner_cfg,
            fraction,
            rng: ChaCha8Rng::seed_from_u64(0),
            planner: None,
            route: None,
        }
    }

    /// The wrapped environment.
    pub fn inner(&self) -> &DiffDrive {
        &self.env
    }

    /// Whether the current episode follows a route.
    pub fn on_route(&self) -> bool {
        self.route.is_some()
    }

    /// Points the environment (reward) and `obs` (features) at the route's waypoint for the
    /// robot's position; the goal itself once the last waypoint is current.
    fn aim(&mut self, obs: &mut Obs) {
        let Some((follower, goal)) = &mut self.route else {
            return;
        };
        let p = self.env.pose();
        let mut w = match &self.planner {
            Some((_, pl)) => follower.update_seeing([p.x, p.y], |a, b| pl.visible(a, b)),
            None => follower.update([p.x, p.y]),
        };
        if follower.waypoints.last() == Some(&w) {
            w = *goal;
        }
        self.env
            .set_target(navrl_env::diffdrive::Vec2::new(w[0], w[1]));
        let env = &self.env;
        retarget(
            obs,
            env.config().laser.beams,
            |d| env.distance_feature(d),
            p,
            w,
        );
    }

    fn plan_route(&mut self) {
        self.route = None;
        if self.fraction <= 0.0 || self.rng.random::<f64>() >= self.fraction {
            return;
        }
        let map = self.env.map().clone();
        if self
            .planner
            .as_ref()
            .is_none_or(|(m, _)| !Arc::ptr_eq(m, &map))
        {
            let p = world_planner(&self.env, self.env.config(), &self.planner_cfg);
            self.planner = Some((map, p));
        }
        let Some((_, pl)) = &self.planner else {
            return;
        };
        let (s, t) = (self.env.pose(), self.env.target());
        if let Ok((path, _)) = pl.plan([s.x, s.y], [t.x, t.y]) {
            let wp = planner::waypoints(&path, self.planner_cfg.spacing);
            if !wp.is_empty() {
                self.route = Some((WaypointFollower::new(wp, &self.planner_cfg), [t.x, t.y]));
            }
        }
    }
}

impl Env for Routed {
    fn observation_space(&self) -> ObsSpace {
        self.env.observation_space()
    }

    fn action_space(&self) -> Space {
        self.env.action_space()
    }

    fn propositions(&self) -> Vec<String> {
        self.env.propositions()
    }

    fn label_alphabet(&self) -> navrl_env::LabelAlphabet {
        self.env.label_alphabet()
    }

    fn scene(&self) -> Option<Scene> {
        self.env.scene()
    }

    fn snapshot(&self) -> Option<Snapshot> {
        self.env.snapshot()
    }

    fn reset(&mut self, seed: Option<u64>) -> (Obs, Info) {
        if let Some(s) = seed {
            // A stream of its own, so the environment's draws stay those of plain training.
            self.rng = ChaCha8Rng::seed_from_u64(s ^ 0x726f_7574_6573);
        }
        let (mut obs, info) = self.env.reset(seed);
        self.plan_route();
        self.aim(&mut obs);
        (obs, info)
    }

    fn stored_episodes(&self) -> usize {
        self.env.stored_episodes()
    }

    fn reset_episode(&mut self, index: usize, seed: u64) -> (Obs, Info) {
        self.route = None;
        self.env.reset_episode(index, seed)
    }

    fn step(&mut self, action: &Action) -> Step {
        let mut step = self.env.step(action);
        if !step.terminated {
            self.aim(&mut step.obs);
        }
        step
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use navrl_env::diffdrive::DiffDriveConfig;

    fn routed(fraction: f64) -> Routed {
        let env = DiffDrive::new(DiffDriveConfig {
            map: "generated:rooms:5".into(),
            ..DiffDriveConfig::default()
        })
        .unwrap();
        Routed::new(env, PlannerConfig::default(), fraction)
    }

    /// Steers at the observed target: turn toward its bearing, drive when facing it.
    fn steer(obs: &Obs, beams: usize) -> Action {
        let (s, c) = (obs.features[beams + 1], obs.features[beams + 2]);
        let turn = 3.0 * s.atan2(c);
        let fwd = if c > 0.7 { 5.0 } else { 0.0 };
        Action::Continuous(vec![fwd - turn, fwd + turn])
    }

    #[test]
    fn routes_move_the_target_along_the_plan_and_succeed_only_at_the_goal() {
        let mut env = routed(1.0);
        let beams = env.inner().config().laser.beams;
        let scale = env.inner().config().task.distance_scale;
        let mut on_route = 0;
        let mut successes = 0;
        for ep in 0..6 {
            let (mut obs, _) = env.reset((ep == 0).then_some(3));
            if !env.on_route() {
                continue;
            }
            on_route += 1;
            let goal = env.route.as_ref().unwrap().1;
            // The first target is a waypoint at most one spacing along the route away.
            assert!(f64::from(obs.features[beams]) * scale <= 0.75 + 1e-6);
            for _ in 0..3000 {
                let step = env.step(&steer(&obs, beams));
                if step.terminated {
                    if step.info.success == Some(true) {
                        successes += 1;
                        let t = env.inner().target();
                        assert_eq!([t.x, t.y], goal, "success only at the goal");
                    }
                    break;
                }
                obs = step.obs;
            }
        }
        assert!(on_route >= 5, "{on_route}");
        assert!(successes >= 1, "the route-following probe reached no goal");
    }

    #[test]
    fn without_routes_the_episodes_are_plain_training_episodes() {
        let mut plain = DiffDrive::new(DiffDriveConfig {
            map: "generated:rooms:5".into(),
            ..DiffDriveConfig::default()
        })
        .unwrap();
        let mut env = routed(0.0);
        for ep in 0..3 {
            let seed = (ep == 0).then_some(9);
            let (a, _) = plain.reset(seed);
            let (b, _) = env.reset(seed);
            assert!(!env.on_route());
            assert_eq!(a.features, b.features);
        }
    }
}
