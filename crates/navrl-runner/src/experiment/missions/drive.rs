//! Planner + learned control on a mission: the automaton plans the places
//! ([`crate::task_planner`]), Theta* plans each leg's route ([`crate::planner`]), and a
//! learned point-to-point controller (a DB-V DDPG/TD3 agent, as `experiment mapless` trains)
//! drives it, seeing its laser and the current waypoint as its target.
//!
//! The episode is the mission environment's (`MissionShaping(TemporalGoal(DiffDrive))`, built
//! by [`crate::setup::mission_env`], so success, violation, collision and the step limit are
//! judged exactly as for the learning agents). The DFA is stepped by that environment on the
//! robot's real labels; whenever its state changes (a place reached, or an unexpected move:
//! a place crossed that the plan did not foresee) or a leg's route stalls, the task planner
//! plans again from where the robot stands, in the state the DFA is in. Stalls are handled as
//! in `experiment mapless`: the waypoint follower skips a stuck waypoint, and a route that
//! has not shrunk by 5 cm for `replan_steps` steps triggers a back-out and a new plan.

use crate::experiment::PlannerConfig;
use crate::experiment::eval::{WaypointFollower, back_out};
use crate::experiment::shield::{LaserGuard, Shield};
use crate::experiment::tracker::{PathTracker, take_over};
use crate::planner::{LayeredPlanner, waypoints};
use crate::task_planner::{TaskPlanner, TaskPlannerConfig};
use navrl_agents::Agent;
use navrl_env::diffdrive::mission::MissionShaping;
use navrl_env::diffdrive::{COLLISION, Region};
use navrl_env::replay::{EpisodeReplay, ReplayStep};
use navrl_env::wrappers::GoalAutomaton;
use navrl_env::{Env, Obs, Step};
use serde::{Deserialize, Serialize};

/// How a mission episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MissionOutcome {
    /// The automaton accepted.
    Success,
    /// The automaton reached a state from which it can no longer accept.
    Violation,
    /// The robot hit an obstacle.
    Collision,
    /// The step limit (or no plan left: see [`DriveTrace::plan_failed`]).
    Timeout,
}

impl MissionOutcome {
    /// The outcome of a finished step (`None` while the episode goes on).
    pub fn of(step: &Step) -> Option<Self> {
        if !step.terminated {
            return None;
        }
        Some(if step.info.success == Some(true) {
            Self::Success
        } else if step.info.labels.contains(COLLISION) {
            Self::Collision
        } else {
            Self::Violation
        })
    }

    /// The lowercase name (`results.csv`'s metric).
    pub fn name(self) -> &'static str {
        match self {
            Self::Success => "success",
            Self::Violation => "violation",
            Self::Collision => "collision",
            Self::Timeout => "timeout",
        }
    }
}

/// One planner-driven mission episode.
#[derive(Debug, Clone)]
pub struct DriveTrace {
    /// How it ended.
    pub outcome: MissionOutcome,
    /// Steps taken.
    pub steps: usize,
    /// Plans made (the first, and one per DFA move or recovery).
    pub plans: usize,
    /// DFA moves the current plan did not foresee.
    pub unexpected: usize,
    /// Back-outs with a re-plan.
    pub recoveries: usize,
    /// Steps whose command the shield replaced.
    pub shielded: usize,
    /// Steps the path tracker drove (`planner.tracker_after`).
    pub tracked: usize,
    /// Whether the task planner found no plan at some point (the episode then stops).
    pub plan_failed: bool,
    /// The places in the first plan's order.
    pub first_plan: Vec<String>,
    /// The first plan's route length, metres (0 without a plan).
    pub first_length: f64,
    /// The episode as a replay (with automaton states), when recording was asked for.
    pub replay: Option<EpisodeReplay>,
}

/// What the driver needs besides the environment and the controller.
#[derive(Debug)]
pub struct Driver<'a> {
    /// The map's regions, in map order.
    pub regions: &'a [Region],
    /// The route planner of the map.
    pub planner: &'a LayeredPlanner,
    /// The mission's automaton (the environment's first goal).
    pub automaton: &'a GoalAutomaton,
    /// Waypoints, reach, stall and recovery settings.
    pub config: &'a PlannerConfig,
    /// The task planner's settings.
    pub task: TaskPlannerConfig,
    /// The safety shield on the controller's commands (`None`: none).
    pub shield: Option<Shield>,
}

/// The controller's observation: the laser part of the mission observation, the target
/// triple toward `wp`, and the wheel speeds.
fn controller_obs(env: &MissionShaping, obs: &Obs, beams: usize, wp: [f64; 2]) -> Obs {
    let dd = env.inner().inner();
    let p = dd.pose();
    let (dx, dy) = (wp[0] - p.x, wp[1] - p.y);
    let bearing = dy.atan2(dx) - p.theta;
    // The memory (older scans, trail) follows the wheel speeds (`DiffDrive::memory_features`).
    let n = obs.features.len() - dd.memory_features();
    let mut f = Vec::with_capacity(obs.features.len());
    f.extend_from_slice(&obs.features[..beams]);
    f.push(dd.distance_feature(dx.hypot(dy)));
    f.push(bearing.sin() as f32);
    f.push(bearing.cos() as f32);
    f.extend_from_slice(&obs.features[n - 2..]);
    Obs::features(f)
}

impl Driver<'_> {
    /// Runs stored episode `index` of `env` (reset with `seed`, as `runner::evaluate` resets
    /// its episode `index`) for at most `max_steps` steps.
    pub fn run(
        &self,
        env: &mut MissionShaping,
        controller: &mut dyn Agent,
        index: usize,
        seed: u64,
        max_steps: usize,
        record: bool,
    ) -> DriveTrace {
        let beams = env.inner().inner().config().laser.beams;
        let max_wheel = env.inner().inner().config().robot.max_wheel_speed;
        let (mut obs, info) = env.reset_episode(index, seed);
        let mut rec: Option<Vec<ReplayStep>> = record.then(|| {
            vec![ReplayStep {
                pose: env.inner().inner().pose(),
                action: None,
                reward: 0.0,
                automata: obs.automata.clone(),
                labels: info.labels,
                snapshot: env.snapshot(),
            }]
        });
        let mut tp = TaskPlanner::new(self.automaton, self.regions, self.planner, self.task).ok();
        let mut trace = DriveTrace {
            outcome: MissionOutcome::Timeout,
            steps: 0,
            plans: 0,
            unexpected: 0,
            recoveries: 0,
            shielded: 0,
            tracked: 0,
            plan_failed: tp.is_none(),
            first_plan: Vec::new(),
            first_length: 0.0,
            replay: None,
        };
        let mut ret = 0.0;
        // The current leg: its follower and the DFA states its route foresees.
        let mut leg: Option<(WaypointFollower, Vec<u32>)> = None;
        let mut planned_state = None;
        let (mut best_left, mut no_progress, mut backing) = (f64::INFINITY, 0, 0);
        // The path tracker on the current leg, from the `tracker_after`-th recovery on.
        let mut tracker: Option<PathTracker> = None;
        let pc = self.config;
        while trace.steps < max_steps && !trace.plan_failed {
            let q = obs.automata[obs.automata.len() - 1];
            let p = env.inner().inner().pose();
            if backing == 0 && planned_state != Some(q) {
                if let Some((_, foreseen)) = &leg
                    && !foreseen.contains(&q)
                {
                    trace.unexpected += 1;
                }
                leg = None;
                if let Some(tp) = tp.as_mut() {
                    let Ok(plan) = tp.plan([p.x, p.y], q) else {
                        trace.plan_failed = true;
                        break;
                    };
                    trace.plans += 1;
                    if trace.plans == 1 {
                        trace.first_length = plan.length;
                    }
                    if trace.first_plan.is_empty() {
                        trace.first_plan = plan
                            .names(tp.places())
                            .iter()
                            .map(ToString::to_string)
                            .collect();
                    }
                    leg = plan.legs.first().map(|l| {
                        (
                            WaypointFollower::new(waypoints(&l.route, pc.spacing), pc),
                            l.states.clone(),
                        )
                    });
                    // The controller has stalled `tracker_after` times: the tracker drives
                    // the start of every new leg (one more stretch per further recovery)
                    // and its narrow stretches.
                    tracker = plan.legs.first().and_then(|l| {
                        let sight = tp.route_planner(q);
                        PathTracker::after_recoveries(&l.route, trace.recoveries, pc, |x| {
                            sight.clearance(x)
                        })
                    });
                }
                planned_state = Some(q);
                (best_left, no_progress) = (f64::INFINITY, 0);
            }
            // Recovery: the route has not shrunk by 5 cm for `replan_steps` steps.
            if backing == 0
                && let Some((f, _)) = &leg
            {
                let left = f.remaining([p.x, p.y]);
                if left < best_left - 0.05 {
                    (best_left, no_progress) = (left, 0);
                } else {
                    no_progress += 1;
                }
                if pc.replan_steps > 0 && no_progress >= pc.replan_steps && pc.backup_steps > 0 {
                    backing = pc.backup_steps;
                    trace.recoveries += 1;
                }
            }
            // The command and the waypoint it heads for (the robot's own position when
            // there is none: backing out, or no leg left).
            let (action, w) = if backing > 0 {
                backing -= 1;
                if backing == 0 {
                    // Plan again from wherever the back-out ends.
                    planned_state = None;
                }
                let w = leg
                    .as_ref()
                    .and_then(|(f, _)| f.current())
                    .unwrap_or([p.x, p.y]);
                (back_out(env.inner().inner(), max_wheel), w)
            } else if let (Some((f, _)), Some(tp)) = (leg.as_mut(), tp.as_mut()) {
                // What is in sight in state q: forbidden cells block the view, so the
                // follower never skips ahead across a place the mission forbids.
                let sight = tp.route_planner(q);
                let w = f.update_seeing([p.x, p.y], |a, b| sight.visible(a, b));
                let robot = &env.inner().inner().config().robot;
                let action = take_over(&mut tracker, robot, p, &mut trace.tracked)
                    .unwrap_or_else(|| controller.act(&controller_obs(env, &obs, beams, w), false));
                (action, w)
            } else {
                // An accepting state needs no leg; the environment has ended the episode.
                (navrl_env::Action::Continuous(vec![0.0, 0.0]), [p.x, p.y])
            };
            // Every command, the back-out's too, passes the shields: the places the mission
            // forbids now (`[shield]`) and the obstacles the laser sees (`planner.shield`).
            let dd = env.inner().inner();
            let places = self.shield.zip(tp.as_ref());
            let laser = pc.shield.then(|| LaserGuard::new(dd, pc.shield_margin));
            let action = if places.is_some() || laser.is_some() {
                let shield = self.shield.unwrap_or_default();
                let (a, replaced) = shield.apply(dd, action, w, |x| {
                    places.is_some_and(|(s, tp)| tp.forbidden(q, x, s.margin))
                        || laser.as_ref().is_some_and(|g| g.blocks(x))
                });
                trace.shielded += usize::from(replaced);
                a
            } else {
                action
            };
            let step = env.step(&action);
            trace.steps += 1;
            ret += step.reward;
            if let Some(r) = &mut rec {
                r.push(ReplayStep {
                    pose: env.inner().inner().pose(),
                    action: Some(action),
                    reward: step.reward,
                    automata: step.obs.automata.clone(),
                    labels: step.info.labels,
                    snapshot: env.snapshot(),
                });
            }
            if let Some(o) = MissionOutcome::of(&step) {
                trace.outcome = o;
                break;
            }
            obs = step.obs;
        }
        trace.replay = rec.map(|steps| EpisodeReplay {
            scene: env.scene().unwrap_or_default(),
            propositions: env.propositions(),
            steps,
            ret,
            success: Some(trace.outcome == MissionOutcome::Success),
            seed: Some(seed),
        });
        trace
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::setup::{Source, mission_env};
    use navrl_agents::ddpg::Ddpg;
    use navrl_env::diffdrive::{DiffDrive, DiffDriveConfig, Map};
    use std::sync::Arc;

    /// A hand-written point-to-point controller: turn toward the target's bearing, drive
    /// forward when it is ahead (a stand-in for a learned one), its wheel speeds times `gain`
    /// (0: a controller that never moves).
    struct Steer {
        beams: usize,
        gain: f64,
    }

    impl Agent for Steer {
        fn name(&self) -> &'static str {
            "steer"
        }
        fn act(&mut self, obs: &Obs, _: bool) -> navrl_env::Action {
            let f = &obs.features;
            let b = f[self.beams + 1].atan2(f[self.beams + 2]);
            let base = 5.0 * b.cos().max(0.0).powi(8);
            let turn = (4.0 * b).clamp(-3.0, 3.0);
            let g = self.gain as f32;
            navrl_env::Action::Continuous(vec![g * (base - turn), g * (base + turn)])
        }
        fn observe(
            &mut self,
            _: &navrl_agents::Transition<'_>,
        ) -> Result<Option<navrl_agents::TrainStats>, navrl_agents::AgentError> {
            Ok(None)
        }
        fn save(&self, _: &std::path::Path) -> Result<(), navrl_agents::AgentError> {
            Ok(())
        }
        fn load(&mut self, _: &std::path::Path) -> Result<(), navrl_agents::AgentError> {
            Ok(())
        }
    }

    /// A trained point-to-point controller from an experiment's agent or controller folder
    /// (`experiment.toml` and `checkpoint/`), with its experiment config.
    fn load_controller(dir: &std::path::Path) -> (crate::experiment::ExperimentConfig, Ddpg) {
        let text = std::fs::read_to_string(dir.join("experiment.toml")).unwrap();
        let ecfg: crate::experiment::ExperimentConfig = toml::from_str(&text).unwrap();
        let probe = DiffDrive::new(ecfg.environment.clone()).unwrap();
        let mut a = Ddpg::new(
            ecfg.agent.clone(),
            &probe.observation_space(),
            &probe.action_space(),
            0,
        )
        .unwrap();
        a.load(&dir.join("checkpoint")).unwrap();
        (ecfg, a)
    }

    fn source(formula: &str) -> Source {
        let text = format!(
            "[environment]\nkind = \"diffdrive\"\nmax_steps = 2000\n[[goals]]\n\
             logic = \"ltlf\"\nformula = \"{formula}\"\nreward = 10.0\n"
        );
        let config = Config::parse(&text, std::path::Path::new("m.toml")).unwrap();
        Source {
            config,
            file: "m.toml".into(),
            text,
            map_origin: None,
        }
    }

    #[test]
    #[ignore = "a survey: [CONTROLLER=DIR] [FORMULA=F] [DEBUG=1 [PICTURES=DIR]] cargo test --release -p navrl-runner --lib -- --ignored survey --nocapture"]
    fn survey_planner_with_scripted_control() {
        let shipped = super::super::parse_config(super::super::DEFAULT_CONFIG, "x").unwrap();
        let spacing: f64 =
            std::env::var("SPACING").map_or(shipped.planner.spacing, |v| v.parse().unwrap());
        let reach: f64 =
            std::env::var("REACH").map_or(shipped.planner.reach, |v| v.parse().unwrap());
        let margin: f64 =
            std::env::var("MARGIN").map_or(shipped.forbidden_margin, |v| v.parse().unwrap());
        let pc = PlannerConfig {
            spacing,
            reach,
            ..shipped.planner.clone()
        };
        // CONTROLLER=DIR drives with a trained controller (an experiment's
        // `controller/seedS`) instead of the scripted one, with its robot and laser.
        let trained = std::env::var("CONTROLLER")
            .ok()
            .map(|dir| load_controller(std::path::Path::new(&dir)));
        let mut dc = DiffDriveConfig::default();
        if let Some((e, _)) = &trained {
            dc.robot = e.environment.robot.clone();
            dc.laser = e.environment.laser.clone();
            dc.frame_stack = e.environment.frame_stack;
            dc.trail.clone_from(&e.environment.trail);
        }
        let formula = std::env::var("FORMULA")
            .unwrap_or_else(|_| "F (kitchen & F charger) & G !hazard".into());
        for name in ["train", "corridors", "utraps"] {
            let map = Arc::new(Map::resolve(name).unwrap());
            let src = source(&formula);
            let mut dd = DiffDrive::from_map(map.clone(), dc.clone()).unwrap();
            dd.set_noise(false);
            let planner = crate::experiment::eval::world_planner(&dd, &dc, &pc);
            let mut env = mission_env(&src, dd, Some(false)).unwrap();
            let automaton = env.inner().goals()[0].automaton.clone();
            let driver = Driver {
                regions: &map.regions,
                planner: &planner,
                automaton: &automaton,
                config: &pc,
                task: TaskPlannerConfig {
                    forbidden_margin: margin,
                },
                shield: std::env::var("NO_SHIELD").is_err().then(Shield::default),
            };
            let mut control: Box<dyn Agent> = match &trained {
                Some((_, a)) => Box::new(a.clone()),
                None => Box::new(Steer {
                    beams: 24,
                    gain: 1.0,
                }),
            };
            let mut counts = std::collections::BTreeMap::new();
            for i in 0..30 {
                let t = driver.run(&mut env, control.as_mut(), i, 11 + i as u64, 3000, false);
                *counts.entry(t.outcome.name()).or_insert(0) += 1;
                if t.outcome != MissionOutcome::Success {
                    eprintln!(
                        "{name} pair {i}: {} after {} steps, plan {:?}, {} plans, {} recoveries, {} shielded",
                        t.outcome.name(),
                        t.steps,
                        t.first_plan,
                        t.plans,
                        t.recoveries,
                        t.shielded
                    );
                    if std::env::var("DEBUG").is_ok() {
                        let t =
                            driver.run(&mut env, control.as_mut(), i, 11 + i as u64, 3000, true);
                        let r = t.replay.unwrap();
                        for st in r.steps.iter().rev().take(3) {
                            eprintln!(
                                "   pose {:?} labels {:?} q {:?}",
                                st.pose, st.labels, st.automata
                            );
                        }
                        eprintln!("   first {:?}", r.steps[0].pose);
                        if let Ok(dir) = std::env::var("PICTURES") {
                            let file = std::path::Path::new(&dir).join(format!("{name}_{i}.png"));
                            navrl_env::diffdrive::render::draw_replay_on(
                                &map.world,
                                &map.regions,
                                &r,
                                &format!("{name} pair {i}: {}", t.outcome.name()),
                                &file,
                            )
                            .unwrap();
                        }
                    }
                }
            }
            eprintln!("{name}: {counts:?}");
        }
    }

    /// Does a trained point-to-point controller (`CONTROLLER=DIR`, an experiment's agent or
    /// controller folder) drive through corridors' 1 m passage between the bottom corridor's
    /// block and the wall? Five placements in front of it, the target straight ahead; prints
    /// each outcome and the nearest laser reading where the robot ended (bench-notes/ddpg.md,
    /// session 8).
    #[test]
    #[ignore = "a probe: CONTROLLER=DIR cargo test -p navrl-runner --lib -- --ignored probe_gap --nocapture"]
    fn probe_gap() {
        let (ecfg, mut a) =
            load_controller(std::path::Path::new(&std::env::var("CONTROLLER").unwrap()));
        let map = Arc::new(Map::resolve("corridors").unwrap());
        let mut dd = DiffDrive::from_map(map, ecfg.environment.clone()).unwrap();
        dd.set_noise(false);
        for (sx, sy, th, tx, ty) in [
            (6.3, 1.4, std::f64::consts::PI, 4.5, 1.4),
            (6.3, 1.4, std::f64::consts::PI, 5.5, 1.45),
            (6.8, 1.4, std::f64::consts::PI, 4.5, 1.4),
            (6.3, 1.5, std::f64::consts::PI, 4.5, 1.5),
            (4.5, 1.4, 0.0, 6.5, 1.4),
        ] {
            let spec = navrl_env::diffdrive::EpisodeSpec {
                start: navrl_env::Pose {
                    x: sx,
                    y: sy,
                    theta: th,
                },
                target: navrl_env::diffdrive::Vec2::new(tx, ty),
            };
            let (mut obs, _) = dd.reset_to(&spec);
            let mut end = "timeout";
            let mut n = 0;
            for k in 0..300 {
                n = k;
                let act = a.act(&obs, false);
                let st = dd.step(&act);
                if st.terminated {
                    end = if st.info.success == Some(true) {
                        "success"
                    } else {
                        "crash"
                    };
                    break;
                }
                obs = st.obs;
            }
            let p = dd.pose();
            eprintln!(
                "({sx},{sy}) -> ({tx},{ty}): {end} after {n}, at ({:.2},{:.2}) ranges min {:.2}",
                p.x,
                p.y,
                dd.ranges().iter().copied().fold(9.0, f64::min)
            );
        }
    }

    /// Runs `f` with a driver for `formula` on the training map with planner settings `pc`
    /// (the default robot, noise off), its environment and the mission's automaton.
    fn on_train_map<R>(
        formula: &str,
        pc: &PlannerConfig,
        f: impl FnOnce(&Driver<'_>, &mut MissionShaping, &GoalAutomaton) -> R,
    ) -> R {
        let map = Arc::new(Map::resolve("train").unwrap());
        let dc = DiffDriveConfig::default();
        let mut dd = DiffDrive::from_map(map.clone(), dc.clone()).unwrap();
        dd.set_noise(false);
        let planner = crate::experiment::eval::world_planner(&dd, &dc, pc);
        let mut env = mission_env(&source(formula), dd, Some(false)).unwrap();
        let automaton = env.inner().goals()[0].automaton.clone();
        let driver = Driver {
            regions: &map.regions,
            planner: &planner,
            automaton: &automaton,
            config: pc,
            task: TaskPlannerConfig::default(),
            shield: Some(Shield::default()),
        };
        f(&driver, &mut env, &automaton)
    }

    #[test]
    fn the_path_tracker_drives_legs_a_motionless_controller_cannot() {
        let shipped = super::super::parse_config(super::super::DEFAULT_CONFIG, "x").unwrap();
        let run = |tracker_after: usize| {
            let mut pc = shipped.planner.clone();
            pc.tracker_after = tracker_after;
            on_train_map(
                "F (kitchen & F charger) & G !hazard",
                &pc,
                |driver, env, _| {
                    let mut still = Steer {
                        beams: 24,
                        gain: 0.0,
                    };
                    driver.run(env, &mut still, 0, 11, 3000, false)
                },
            )
        };
        let without = run(0);
        assert_eq!(without.outcome, MissionOutcome::Timeout, "{without:?}");
        assert_eq!(without.tracked, 0);
        let with = run(1);
        assert_eq!(with.outcome, MissionOutcome::Success, "{with:?}");
        assert!(with.recoveries >= 1 && with.tracked > 0 && with.tracked < with.steps);
    }

    #[test]
    fn the_planner_drives_missions_without_violations_on_the_training_map() {
        let shipped = super::super::parse_config(super::super::DEFAULT_CONFIG, "x").unwrap();
        for formula in [
            "F (kitchen & F charger) & G !hazard",
            "F (kitchen | office) & F charger",
        ] {
            on_train_map(formula, &shipped.planner, |driver, env, automaton| {
                let mut steer = Steer {
                    beams: 24,
                    gain: 1.0,
                };
                let mut outcomes = Vec::new();
                for i in 0..6 {
                    let t = driver.run(env, &mut steer, i, 11 + i as u64, 2000, i == 0);
                    assert!(!t.plan_failed && t.plans >= 1, "{formula}: {t:?}");
                    assert_ne!(t.outcome, MissionOutcome::Violation, "{formula} pair {i}");
                    outcomes.push(t.outcome);
                    if let Some(r) = &t.replay {
                        // The recorded states end accepting on success.
                        let last = r.steps.last().unwrap().automata[0];
                        assert_eq!(
                            automaton.is_accepting(last),
                            t.outcome == MissionOutcome::Success
                        );
                    }
                }
                let ok = outcomes
                    .iter()
                    .filter(|o| **o == MissionOutcome::Success)
                    .count();
                assert!(ok >= 5, "{formula}: {outcomes:?}");
            });
        }
    }
}
