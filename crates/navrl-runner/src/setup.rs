//! From a config to the objects a run needs: the environment stack
//! `TimeLimit(TemporalGoal(Sapientino))`, or `TimeLimit(DiffDrive)` (with `TemporalGoal`
//! between them when goals are given), and the agent.
//!
//! Errors here are bad input (exit code 2) and name the config file, the line of the field
//! concerned and the field: a malformed map (its own file, line and column), a formula that
//! does not compile or names a colour the map lacks, an agent that cannot work on the spaces.

use crate::config::{Algorithm, Config, Environment, EpsilonUnit};
use crate::error::CliError;
use crate::runner::{AGENT, episode_seed};
use crate::toml_error::{self, ConfigError};
use navrl_agents::Agent;
use navrl_agents::ddpg::Ddpg;
use navrl_agents::dqn::Dqn;
use navrl_agents::ppo::Ppo;
use navrl_agents::qlearning::{Bins, DecayUnit, Method, QLearning, QLearningConfig};
use navrl_agents::schedule::Linear;
use navrl_env::diffdrive::DiffDrive;
use navrl_env::diffdrive::commands::{Commands, DiscreteCommands};
use navrl_env::diffdrive::mission::MissionShaping;
use navrl_env::sapientino::{ConfigError as SapConfigError, Sapientino, SapientinoMap};
use navrl_env::wrappers::temporal_goal::{GoalErrorKind, GoalLogic};
use navrl_env::wrappers::{TemporalGoal, TemporalGoalConfig, TimeLimit};
use navrl_env::{Env, LabelAlphabet, ObsSpace, Space};
use std::path::{Path, PathBuf};

/// A config with the text and file it came from, so that later errors can point into it.
#[derive(Debug, Clone)]
pub struct Source {
    /// The parsed config.
    pub config: Config,
    /// Its file (or the embedded config's name).
    pub file: PathBuf,
    /// Its text.
    pub text: String,
    /// Where the map name came from, for errors (default: the config's field).
    pub map_origin: Option<String>,
}

impl Source {
    /// An error about field `section.key` of this config (the `nth` occurrence for arrays
    /// of tables).
    pub fn error(&self, section: &str, key: &str, nth: usize, message: String) -> ConfigError {
        ConfigError {
            file: self.file.clone(),
            position: locate_nth(&self.text, section, key, nth),
            field: Some(if nth > 0 || section == "goals" {
                format!("{section}[{nth}].{key}")
            } else {
                format!("{section}.{key}")
            }),
            message,
        }
    }
}

/// Like [`toml_error::locate`] for the `nth` table of an array of tables.
fn locate_nth(text: &str, section: &str, key: &str, nth: usize) -> Option<(usize, usize)> {
    if nth == 0 {
        return toml_error::locate(text, section, key);
    }
    let header = format!("[[{section}]]");
    let mut starts = text
        .match_indices(&header)
        .map(|(i, _)| i)
        .filter(|i| *i == 0 || text.as_bytes()[i - 1] == b'\n');
    let start = starts.nth(nth)?;
    let (l0, _) = toml_error::line_col(text, start);
    toml_error::locate(&text[start..], section, key).map(|(l, c)| (l + l0 - 1, c))
}

/// Where the map name came from, for errors.
fn map_origin(src: &Source) -> String {
    src.map_origin
        .clone()
        .unwrap_or_else(|| format!("field `environment.map` of {}", src.file.display()))
}

/// The Sapientino map the config's environment names (an error for other kinds).
pub fn load_map(src: &Source) -> Result<SapientinoMap, CliError> {
    let Some(sc) = src.config.environment.sapientino() else {
        return Err(CliError::input(anyhow::anyhow!(
            "{}: the environment is {}, not sapientino",
            src.file.display(),
            src.config.environment.kind()
        )));
    };
    SapientinoMap::load(&sc.map)
        .map_err(|e| CliError::input(anyhow::anyhow!("{e} (named by {})", map_origin(src))))
}

/// What an environment is built for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    /// Training (sensor noise on).
    Train,
    /// Evaluation (sensor noise as `evaluation.noise` says).
    Eval,
}

/// The training or evaluation environment of a config.
pub fn build_env(src: &Source, purpose: Purpose) -> Result<Box<dyn Env + Send>, CliError> {
    build_env_with(src, purpose, None)
}

/// [`build_env`] with the temporal-goal wrapper's counterfactual transitions switched on or
/// off (`None`: only for DQN and DDPG/TD3 with CRM, the learners that use them). The Python
/// environments ask for them through this.
pub fn build_env_with(
    src: &Source,
    purpose: Purpose,
    counterfactuals: Option<bool>,
) -> Result<Box<dyn Env + Send>, CliError> {
    let cfg = &src.config;
    match &cfg.environment {
        Environment::Sapientino(sc) => {
            let map = load_map(src)?;
            let describe = format!("map {}", map.name());
            let sap = Sapientino::with_map(map, sc).map_err(|e| match e {
                SapConfigError::Invalid { field, message } => {
                    CliError::input(src.error("environment", field, 0, message))
                }
                other @ SapConfigError::Map(_) => {
                    CliError::input(anyhow::anyhow!("{}: {other}", src.file.display()))
                }
            })?;
            with_goals(src, sap, &describe, counterfactuals)
        }
        Environment::Diffdrive(dc) => {
            let mut dd = DiffDrive::new(dc.clone()).map_err(|e| {
                CliError::input(anyhow::anyhow!("{e} (named by {})", map_origin(src)))
            })?;
            if purpose == Purpose::Eval && !cfg.evaluation.noise {
                dd.set_noise(false);
            }
            let max_wheel = dc.robot.max_wheel_speed;
            let n = cfg.training.max_steps;
            let wrap = |env: Box<dyn Env + Send>| -> Box<dyn Env + Send> {
                if dc.commands == Commands::Discrete {
                    Box::new(TimeLimit::new(DiscreteCommands::new(env, max_wheel), n))
                } else {
                    Box::new(TimeLimit::new(env, n))
                }
            };
            if cfg.goals.is_empty() {
                Ok(wrap(Box::new(dd)))
            } else if is_mission(cfg, &dd) {
                Ok(wrap(Box::new(mission_env(src, dd, counterfactuals)?)))
            } else {
                // Goals over `at_target`, `collision` and `unsafe` only: target navigation
                // with temporal goals.
                let describe = format!("the diffdrive world (map {})", dc.map);
                Ok(wrap(Box::new(temporal_goal(
                    src,
                    dd,
                    &describe,
                    counterfactuals,
                )?)))
            }
        }
    }
}

/// Whether a diffdrive config's goals are a mission: some formula names a region of the map
/// (else they are temporal goals over `at_target`, `collision` and `unsafe`, on the sampled
/// target). A formula that does not parse counts as no mission; compiling it reports the
/// error.
pub fn is_mission(cfg: &Config, dd: &DiffDrive) -> bool {
    let regions = &dd.map().regions;
    cfg.goals.iter().any(|g| {
        let logic = match g.logic {
            GoalLogic::Ldlf => navrl_logic::Logic::Ldlf,
            GoalLogic::Ltlf => navrl_logic::Logic::Ltlf,
        };
        navrl_logic::Config::new(logic)
            .parse(&g.formula)
            .is_ok_and(|f| {
                f.atoms()
                    .iter()
                    .any(|a| regions.iter().any(|r| &r.name == a))
            })
    })
}

/// A diffdrive world with `[[goals]]` naming its places as a temporal mission over them
/// (see `navrl_env::diffdrive::mission` and [`is_mission`]): `MissionShaping(TemporalGoal(
/// DiffDrive in mission mode))`. The robot observes its laser, the distance and bearing to *every* region of the
/// map (in map order: features that do not depend on the automaton state, as counterfactual
/// experience needs, and one width for every mission on a map) and the automaton states.
/// The episode ends on acceptance (success), on a violation (a DFA enters a state from which
/// acceptance is unreachable), on a collision, or at the step limit. DB's progress weight
/// `reward.beta1` scales the progress potential toward the region the automaton needs next;
/// `reward.progress_discount` (default: the learner's γ) is its discount, and
/// `reward.progress_metric` (default `"euclidean"`; `"geodesic"`: the drive around the
/// obstacles) how it measures distance.
///
/// Errors name the config field: a map without regions (`environment.map`), a formula atom
/// that is no region of the map (`goals[i].formula`, with the goal and the atom), or
/// `at_target`, which never holds in a mission.
pub fn mission_env(
    src: &Source,
    dd: DiffDrive,
    counterfactuals: Option<bool>,
) -> Result<MissionShaping, CliError> {
    let cfg = &src.config;
    let map = dd.map().clone();
    let dd = dd
        .with_mission()
        .map_err(|e| CliError::input(src.error("environment", "map", 0, e.to_string())))?;
    let names: Vec<&str> = map.regions.iter().map(|r| r.name.as_str()).collect();
    let describe = format!(
        "map {} (regions {}; built-in collision, unsafe)",
        map.name,
        names.join(", ")
    );
    let tg = temporal_goal(src, dd, &describe, counterfactuals)?;
    for (i, g) in tg.goals().iter().enumerate() {
        if g.automaton.atoms().iter().any(|a| a == "at_target") {
            return Err(CliError::input(src.error(
                "goals",
                "formula",
                i,
                format!(
                    "goal {} (`{}`): `at_target` never holds in a mission (the episode has no \
                     target point): name a region of map {} instead ({})",
                    i + 1,
                    cfg.goals[i].formula,
                    map.name,
                    names.join(", ")
                ),
            )));
        }
    }
    let Environment::Diffdrive(dc) = &cfg.environment else {
        unreachable!("mission_env is only called for diffdrive configs");
    };
    Ok(MissionShaping::with_metric(
        tg,
        dc.reward.beta1,
        dc.reward
            .progress_discount
            .unwrap_or_else(|| cfg.learner_discount()),
        dc.reward.progress_metric,
    ))
}

/// `TimeLimit(TemporalGoal(env))` with the config's goals.
fn with_goals<E: Env + Send + 'static>(
    src: &Source,
    env: E,
    describe: &str,
    counterfactuals: Option<bool>,
) -> Result<Box<dyn Env + Send>, CliError> {
    let tg = temporal_goal(src, env, describe, counterfactuals)?;
    Ok(Box::new(TimeLimit::new(tg, src.config.training.max_steps)))
}

/// `TemporalGoal(env)` with the config's goals; errors name the goal's field.
fn temporal_goal<E: Env>(
    src: &Source,
    env: E,
    describe: &str,
    counterfactuals: Option<bool>,
) -> Result<TemporalGoal<E>, CliError> {
    let cfg = &src.config;
    let goals = TemporalGoalConfig {
        goals: cfg.goals.clone(),
        // Counterfactual experience costs one entry per joint automaton state per step: only
        // for the learners that use it (DQN and DDPG/TD3 with CRM).
        counterfactuals: counterfactuals.unwrap_or(cfg.agent.crm()),
        max_states: MAX_DFA_STATES,
    };
    let tg = TemporalGoal::from_config(env, &goals, describe).map_err(|e| {
        let nth = e.index.saturating_sub(1);
        let key = match &e.kind {
            GoalErrorKind::Parameter { field, .. } => field,
            _ => "formula",
        };
        CliError::input(src.error("goals", key, nth, e.to_string()))
    })?;
    Ok(tg)
}

/// The goals' automata as `automata.json` (for `navrl-report`'s automaton drawings): one
/// `{ name, formula, alphabet, dfa }` per goal, in observation order, `dfa` being
/// navrl-logic's JSON export of the same DFA the temporal-goal wrapper runs (compiled with
/// the same settings, so state numbers match the replays' automaton states).
pub fn automata_json(src: &Source, env: &dyn Env) -> Result<String, CliError> {
    // The alphabet the temporal-goal wrapper compiles against (see `GoalAutomaton::compile`).
    let (alphabet, alphabet_name) = match env.label_alphabet() {
        LabelAlphabet::AtMostOne => (navrl_logic::Alphabet::AtMostOne, "AtMostOne"),
        LabelAlphabet::Any | LabelAlphabet::Explicit(_) => (navrl_logic::Alphabet::All, "All"),
    };
    let mut out = Vec::with_capacity(src.config.goals.len());
    for g in &src.config.goals {
        let logic = match g.logic {
            GoalLogic::Ldlf => navrl_logic::Logic::Ldlf,
            GoalLogic::Ltlf => navrl_logic::Logic::Ltlf,
        };
        let dfa = navrl_logic::Config::new(logic)
            .max_states(MAX_DFA_STATES)
            .alphabet(alphabet.clone())
            .compile(&g.formula)
            .map_err(|e| anyhow::anyhow!("compiling `{}`: {e}", g.formula))?;
        let dfa: serde_json::Value =
            serde_json::from_str(&dfa.to_json()).map_err(anyhow::Error::from)?;
        out.push(serde_json::json!({
            "name": g.name.clone().unwrap_or_else(|| g.formula.clone()),
            "formula": g.formula,
            "alphabet": alphabet_name,
            "dfa": dfa,
        }));
    }
    Ok(serde_json::to_string_pretty(&out).map_err(anyhow::Error::from)?)
}

/// The most DFA states a goal formula may compile to.
const MAX_DFA_STATES: usize = 100_000;

/// The Q-learning configuration of a config's `[agent.qlearning]`.
pub fn qlearning_config(cfg: &Config) -> QLearningConfig {
    let q = &cfg.agent.qlearning;
    QLearningConfig {
        method: if cfg.agent.algorithm == Algorithm::Sarsa {
            Method::Sarsa
        } else {
            Method::QLearning
        },
        learning_rate: q.learning_rate,
        discount: q.discount,
        epsilon: Linear {
            initial: q.epsilon_initial,
            final_value: q.epsilon_final,
            duration: q.epsilon_decay.unwrap_or(0),
        },
        decay_unit: match q.epsilon_unit {
            EpsilonUnit::Episodes => DecayUnit::Episodes,
            EpsilonUnit::Steps => DecayUnit::Steps,
        },
        bins: match &q.bins {
            crate::config::BinsSetting::Named(_) => Bins::Auto,
            crate::config::BinsSetting::Uniform(n) => Bins::Uniform(*n),
            crate::config::BinsSetting::PerDimension(v) => Bins::PerDimension(v.clone()),
        },
        initial_value: q.initial_value,
    }
}

/// The agent of a config, for these spaces, seeded from the config seed.
pub fn build_agent(
    src: &Source,
    obs: &ObsSpace,
    act: &Space,
) -> Result<Box<dyn Agent + Send>, CliError> {
    let cfg = &src.config;
    let seed = episode_seed(cfg.training.seed, AGENT, 0);
    match cfg.agent.algorithm {
        Algorithm::QLearning | Algorithm::Sarsa => {
            let agent = QLearning::new(qlearning_config(cfg), obs, act, seed)
                .map_err(|e| CliError::input(src.error("agent", "algorithm", 0, e.to_string())))?;
            Ok(Box::new(agent))
        }
        Algorithm::Ppo => {
            let agent = Ppo::new(cfg.agent.ppo.clone(), obs, act, seed)
                .map_err(|e| CliError::input(src.error("agent", "ppo", 0, e.to_string())))?;
            Ok(Box::new(agent))
        }
        Algorithm::Dqn => {
            let agent = Dqn::new(cfg.agent.dqn.clone(), obs, act, seed)
                .map_err(|e| CliError::input(src.error("agent", "dqn", 0, e.to_string())))?;
            Ok(Box::new(agent))
        }
        Algorithm::Ddpg => {
            let agent = Ddpg::new(cfg.agent.ddpg.clone(), obs, act, seed)
                .map_err(|e| CliError::input(src.error("agent", "ddpg", 0, e.to_string())))?;
            Ok(Box::new(agent))
        }
    }
}

/// Reads a config file into a [`Source`] (bad input on any error).
pub fn read_source(file: &Path) -> Result<Source, CliError> {
    let text = std::fs::read_to_string(file).map_err(|e| {
        CliError::input(anyhow::anyhow!(
            "{}: cannot read the config: {e}",
            file.display()
        ))
    })?;
    parse_source(text, file.to_path_buf(), |_| {})
}

/// Parses config text into a [`Source`], applying `overrides` before the dependent defaults
/// are resolved (so `--seed` also moves the default evaluation seed).
pub fn parse_source(
    text: String,
    file: PathBuf,
    overrides: impl FnOnce(&mut Config),
) -> Result<Source, CliError> {
    let mut config = Config::parse_unresolved(&text, &file).map_err(CliError::input)?;
    overrides(&mut config);
    config.resolve(file.parent());
    Ok(Source {
        config,
        file,
        text,
        map_origin: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Drives straight ahead at 0.2 m/s (a fixed policy for episode-outcome tests).
    struct Cruise;

    impl Agent for Cruise {
        fn name(&self) -> &'static str {
            "cruise"
        }
        fn act(&mut self, _: &navrl_env::Obs, _: bool) -> navrl_env::Action {
            navrl_env::Action::Continuous(vec![6.0, 6.0])
        }
        fn observe(
            &mut self,
            _: &navrl_agents::Transition<'_>,
        ) -> Result<Option<navrl_agents::TrainStats>, navrl_agents::AgentError> {
            Ok(None)
        }
        fn save(&self, _: &Path) -> Result<(), navrl_agents::AgentError> {
            Ok(())
        }
        fn load(&mut self, _: &Path) -> Result<(), navrl_agents::AgentError> {
            Ok(())
        }
    }

    fn mission_source(text: &str) -> Result<Source, CliError> {
        parse_source(text.to_string(), PathBuf::from("mission.toml"), |_| {})
    }

    #[test]
    fn shipped_missions_build_as_missions() {
        for (name, text) in [
            (
                "sequence",
                include_str!("../../../configs/missions/sequence.toml"),
            ),
            (
                "hazard",
                include_str!("../../../configs/missions/hazard.toml"),
            ),
            (
                "choice",
                include_str!("../../../configs/missions/choice.toml"),
            ),
            (
                "choice-dqn",
                include_str!("../../../configs/missions/choice-dqn.toml"),
            ),
        ] {
            let src = mission_source(text).unwrap();
            let mut env = build_env(&src, Purpose::Train).unwrap();
            let space = env.observation_space();
            // 24 beams, a triple per region (kitchen, office, charger, hazard), two wheels.
            assert_eq!(space.features.dim(), 24 + 3 * 4 + 2, "{name}");
            assert_eq!(space.automata.len(), 1, "{name}");
            let (obs, _) = env.reset(Some(1));
            assert!(space.contains(&obs), "{name}");
            let mut agent = build_agent(&src, &space, &env.action_space()).unwrap();
            if name.ends_with("dqn") {
                // Five wheel commands for DQN.
                assert_eq!(env.action_space(), navrl_env::Space::Discrete { n: 5 });
                assert_eq!(agent.name(), "dqn");
            } else {
                assert_eq!(agent.name(), "ppo");
            }
            let step = env.step(&agent.act(&obs, true));
            assert!(space.contains(&step.obs), "{name}");
            assert!(
                automata_json(&src, env.as_ref())
                    .unwrap()
                    .contains("kitchen")
            );
        }
    }

    #[test]
    fn mission_errors_name_the_goal_and_the_atom() {
        let base = "[environment]\nkind = \"diffdrive\"\n[agent]\nalgorithm = \"ppo\"\n\
                    [[goals]]\nlogic = \"ltlf\"\nformula = \"F kitchen\"\n[[goals]]\n\
                    logic = \"ltlf\"\n";
        let err = |f: &str| {
            let src = mission_source(&format!("{base}formula = \"{f}\"\n")).unwrap();
            match build_env(&src, Purpose::Train) {
                Ok(_) => panic!("{f} built"),
                Err(e) => e.to_string(),
            }
        };
        let e = err("F (kitchen & F kitchn)");
        assert!(
            e.contains("mission.toml:10") && e.contains("goals[1].formula"),
            "{e}"
        );
        assert!(e.contains("goal 2") && e.contains("`kitchn`"), "{e}");
        assert!(e.contains("kitchen, office, charger, hazard"), "{e}");
        let e = err("F at_target");
        assert!(
            e.contains("goals[1].formula") && e.contains("never holds"),
            "{e}"
        );
        // On a map without regions, a place name is an unknown atom.
        let src = mission_source(
            "[environment]\nkind = \"diffdrive\"\nmap = \"generated:rooms:3\"\n\
             [[goals]]\nlogic = \"ltlf\"\nformula = \"F kitchen\"\n",
        )
        .unwrap();
        let e = build_env(&src, Purpose::Train).err().unwrap().to_string();
        assert!(
            e.contains("goals[0].formula") && e.contains("`kitchen`"),
            "{e}"
        );
    }

    #[test]
    fn missions_end_in_success_or_violation_and_evaluation_counts_them() {
        // Four regions frame a free 0.8 m pocket in the middle of the room, where every
        // mission episode starts (outside every region); driving straight ahead leaves the
        // pocket within the step limit but reaches neither a wall nor `goal`.
        let dir = std::env::temp_dir().join(format!("navrl-mission-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let map = dir.join("room.toml");
        std::fs::write(
            &map,
            "bounds = [[0.0, 0.0], [4.0, 4.0]]\nwalls = true\n\
             [[regions]]\nname = \"north\"\npoints = [[0.0, 2.4], [4.0, 2.4], [4.0, 4.0], [0.0, 4.0]]\n\
             [[regions]]\nname = \"south\"\npoints = [[0.0, 0.0], [4.0, 0.0], [4.0, 1.6], [0.0, 1.6]]\n\
             [[regions]]\nname = \"west\"\npoints = [[0.0, 1.6], [1.6, 1.6], [1.6, 2.4], [0.0, 2.4]]\n\
             [[regions]]\nname = \"east\"\npoints = [[2.4, 1.6], [4.0, 1.6], [4.0, 2.4], [2.4, 2.4]]\n\
             [[regions]]\nname = \"goal\"\ncenter = [3.5, 3.5]\nradius = 0.2\n",
        )
        .unwrap();
        let run = |formula: &str| {
            let text = format!(
                "[environment]\nkind = \"diffdrive\"\nmap = \"{}\"\nmax_steps = 60\n\
                 [[goals]]\nlogic = \"ltlf\"\nformula = \"{formula}\"\n",
                map.display()
            );
            let src = mission_source(&text).unwrap();
            let mut env = build_env(&src, Purpose::Eval).unwrap();
            let (report, _) =
                crate::runner::evaluate(env.as_mut(), &mut Cruise, 3, 7, 60, 0).unwrap();
            report
        };
        let frame = "(north | south | east | west)";
        let r = run(&format!("F goal & G !{frame}"));
        assert_eq!(r.violation_rate, Some(1.0), "{}", r.summary());
        assert_eq!((r.success_rate, r.collision_rate), (0.0, Some(0.0)));
        // Not at the reset: the episodes start outside every region.
        assert!(
            r.per_episode
                .iter()
                .all(|e| e.length > 1 && e.length < 60 && e.violation)
        );
        let r = run(&format!("F {frame}"));
        assert_eq!((r.success_rate, r.violation_rate), (1.0, Some(0.0)));
        // A mission that neither succeeds nor fails runs to the step limit.
        let r = run("F goal");
        assert_eq!(r.violation_rate, Some(0.0));
        assert!(r.timeout_rate > 0.0, "{}", r.summary());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn locate_nth_finds_later_goal_tables() {
        let text = "[[goals]]\nformula = \"a\"\n\n[[goals]]\nreward = 2\nformula = \"b\"\n";
        assert_eq!(locate_nth(text, "goals", "formula", 0), Some((2, 1)));
        assert_eq!(locate_nth(text, "goals", "formula", 1), Some((6, 1)));
        assert_eq!(locate_nth(text, "goals", "formula", 2), None);
    }
}
