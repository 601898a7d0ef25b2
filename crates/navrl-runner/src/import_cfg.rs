//! `navrl import-cfg`: converts the report's INI `config.cfg` (its Listing 1: sections
//! `[ENVIRONMENT]`, `[AGENT]`, `[TENSORFORCE]`, `[RUNNER]`) into a navrl TOML config.
//!
//! | INI key | navrl field |
//! |---|---|
//! | `ENVIRONMENT.map_file` | `environment.map` |
//! | `ENVIRONMENT.reward_per_step`, `reward_outside_grid`, `reward_duplicate_beep` | `environment.*` |
//! | `ENVIRONMENT.tg_reward` | `goals[0].reward` |
//! | `ENVIRONMENT.reward_ldlf` | `goals[0].formula` |
//! | `ENVIRONMENT.max_timesteps` | `training.max_steps` |
//! | `ENVIRONMENT.name_dir_experiment` | `training.name` |
//! | `AGENT.algorithm` (`PPO`, `DQN`/`DDQN`, `QLEARNING`, `SARSA`) | `agent.algorithm` |
//! | `AGENT.initial_position_x`, `initial_position_y` | `environment.start_x`, `start_y` |
//! | `AGENT.max_velocity`, `min_velocity`, `acceleration` | `environment.*` |
//! | `AGENT.angular_acceleration` (degrees per turn) | `environment.angular_speed` |
//! | `TENSORFORCE.learning_rate_initial_value`, `learning_rate_final_value` | `agent.ppo.learning_rate`, `final_learning_rate` |
//! | `TENSORFORCE.batch_size`, `memory` (steps per update), `discount`, `entropy_bonus` | `agent.ppo.batch_size`, `n_steps`, `gamma`, `ent_coef` |
//! | `TENSORFORCE.hidden_size` | `agent.ppo.hidden = [h, h]` (per automaton state, masked as in the report) |
//! | with `algorithm = DQN`: `learning_rate_*`, `exploration_*` (initial, final, per-step decay; a decay of 0 keeps DQN's default ramp length), `batch_size`, `memory`, `discount`, `hidden_size`, `update_frequency`, `target_sync_frequency`, `target_update_weights` | `agent.dqn.learning_rate`, `epsilon`, `batch_size`, `buffer_size`, `gamma`, `hidden`, `train_freq`, `target_update_interval`, `tau` |
//! | the other `TENSORFORCE` keys | kept as comments in the output: the algorithm has no use for them |
//! | `RUNNER.episodes` | `training.episodes` |
//! | `RUNNER.goal_reward_reduction_rate` | `goals[0].reduction_rate`, with `shaping = "report"` |
//!
//! The report's project always used the continuous command set and its own reward shaping,
//! so the output says `commands = "continuous"` and `shaping = "report"`. Any key or section
//! not in the table is an error naming it and its line. Lines starting with `#` or `;` are
//! comments.

use crate::config::{Algorithm, Config, Environment};
use navrl_agents::schedule::Linear;
use navrl_env::sapientino::CommandSet;
use navrl_env::wrappers::{GoalConfig, ShapingKind};
use std::fmt;
use std::path::{Path, PathBuf};

/// A problem in an INI file.
#[derive(Debug, Clone, PartialEq)]
pub struct IniError {
    /// The file.
    pub file: PathBuf,
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for IniError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file.display(), self.line, self.message)
    }
}

impl std::error::Error for IniError {}

/// The report's `[TENSORFORCE]` values, as read.
#[derive(Debug, Default)]
struct Tensorforce {
    /// `(key, value, line)` in file order.
    values: Vec<(String, f64, usize)>,
}

impl Tensorforce {
    fn get(&self, key: &str) -> Option<f64> {
        self.values
            .iter()
            .find(|(k, _, _)| k == key)
            .map(|(_, v, _)| *v)
    }
}

const TENSORFORCE_KEYS: &[&str] = &[
    "batch_size",
    "memory",
    "learning_rate_initial_value",
    "learning_rate_final_value",
    "exploration_initial_value",
    "exploration_final_value",
    "learning_rate_decay_value",
    "exploration_decay_value",
    "entropy_bonus",
    "hidden_size",
    "discount",
    "update_frequency",
    "target_sync_frequency",
    "target_update_weights",
];

/// Keys of `[TENSORFORCE]` that PPO uses.
const PPO_KEYS: &[&str] = &[
    "batch_size",
    "memory",
    "learning_rate_initial_value",
    "learning_rate_final_value",
    "entropy_bonus",
    "hidden_size",
    "discount",
];

/// Keys of `[TENSORFORCE]` that DQN uses.
const DQN_KEYS: &[&str] = &[
    "batch_size",
    "memory",
    "learning_rate_initial_value",
    "learning_rate_final_value",
    "learning_rate_decay_value",
    "exploration_initial_value",
    "exploration_final_value",
    "exploration_decay_value",
    "hidden_size",
    "discount",
    "update_frequency",
    "target_sync_frequency",
    "target_update_weights",
];

/// A linear schedule from `initial` to `final_value` falling by `decay` per step (the
/// report's Listing 3 decays linearly); `decay = 0` keeps `default_duration`.
fn ramp(initial: f64, final_value: f64, decay: f64, default_duration: u64) -> Linear {
    let duration = if decay > 0.0 {
        ((initial - final_value).abs() / decay).ceil() as u64
    } else {
        default_duration
    };
    Linear {
        initial,
        final_value,
        duration,
    }
}

/// A converted config, with notes on the INI values it could not use.
#[derive(Debug, Clone)]
pub struct Converted {
    /// The navrl config.
    pub config: Config,
    /// One line per INI value kept only as a comment.
    pub notes: Vec<String>,
}

/// Converts INI `text` (from `file`) to a navrl config.
pub fn convert(text: &str, file: &Path) -> Result<Converted, IniError> {
    let mut tf = Tensorforce::default();
    let mut sap = navrl_env::sapientino::SapientinoConfig {
        commands: CommandSet::Continuous,
        ..Default::default()
    };
    let mut cfg = Config {
        environment: Environment::default(),
        goals: Vec::new(),
        agent: crate::config::AgentSection::default(),
        training: crate::config::TrainingSection::default(),
        evaluation: crate::config::EvaluationSection::default(),
    };
    let mut goal = GoalConfig {
        shaping: ShapingKind::Report,
        ..GoalConfig::new(String::new())
    };
    let mut section = String::new();
    let mut seen: Vec<(String, String)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let err = |message: String| IniError {
            file: file.to_path_buf(),
            line,
            message,
        };
        let t = raw.trim();
        if t.is_empty() || t.starts_with('#') || t.starts_with(';') {
            continue;
        }
        if let Some(name) = t.strip_prefix('[') {
            let name = name
                .strip_suffix(']')
                .ok_or_else(|| err(format!("malformed section header {t:?}")))?
                .trim();
            if !["ENVIRONMENT", "AGENT", "TENSORFORCE", "RUNNER"].contains(&name) {
                return Err(err(format!(
                    "unknown section [{name}] (expected ENVIRONMENT, AGENT, TENSORFORCE or RUNNER)"
                )));
            }
            section = name.to_string();
            continue;
        }
        let (key, value) = t
            .split_once('=')
            .or_else(|| t.split_once(':'))
            .ok_or_else(|| err(format!("expected `key = value`, found {t:?}")))?;
        let (key, value) = (key.trim(), value.trim());
        if section.is_empty() {
            return Err(err(format!("key `{key}` before any section")));
        }
        if seen.iter().any(|(s, k)| *s == section && k == key) {
            return Err(err(format!("key `{key}` given twice in [{section}]")));
        }
        seen.push((section.clone(), key.to_string()));
        let num = || -> Result<f64, IniError> {
            value
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(format!("`{key}`: {value:?} is not a number")))
        };
        let int = || -> Result<u64, IniError> {
            value
                .parse::<f64>()
                .ok()
                .filter(|v| *v >= 0.0 && v.fract() == 0.0 && *v < 9.0e15)
                .map(|v| v as u64)
                .ok_or_else(|| err(format!("`{key}`: {value:?} is not a whole number")))
        };
        let env = &mut sap;
        match (section.as_str(), key) {
            ("ENVIRONMENT", "map_file") => env.map = value.to_string(),
            ("ENVIRONMENT", "reward_per_step") => env.reward_per_step = num()?,
            ("ENVIRONMENT", "reward_outside_grid") => env.reward_outside_grid = num()?,
            ("ENVIRONMENT", "reward_duplicate_beep") => env.reward_duplicate_beep = num()?,
            ("ENVIRONMENT", "tg_reward") => goal.reward = num()?,
            ("ENVIRONMENT", "reward_ldlf") => goal.formula = value.to_string(),
            ("ENVIRONMENT", "max_timesteps") => cfg.training.max_steps = int()? as usize,
            ("ENVIRONMENT", "name_dir_experiment") => cfg.training.name = value.to_string(),
            ("AGENT", "algorithm") => {
                cfg.agent.algorithm = match value.to_ascii_lowercase().as_str() {
                    "ppo" => Algorithm::Ppo,
                    "dqn" | "ddqn" | "double_dqn" => Algorithm::Dqn,
                    "qlearning" | "q-learning" => Algorithm::QLearning,
                    "sarsa" => Algorithm::Sarsa,
                    _ => {
                        return Err(err(format!(
                            "`algorithm`: {value:?} is not supported (PPO, DQN, DDQN, QLEARNING or SARSA)"
                        )));
                    }
                }
            }
            ("AGENT", "initial_position_x") => env.start_x = int()? as usize,
            ("AGENT", "initial_position_y") => env.start_y = int()? as usize,
            ("AGENT", "max_velocity") => env.max_velocity = num()?,
            ("AGENT", "min_velocity") => env.min_velocity = num()?,
            ("AGENT", "acceleration") => env.acceleration = num()?,
            ("AGENT", "angular_acceleration") => env.angular_speed = num()?,
            ("TENSORFORCE", k) if TENSORFORCE_KEYS.contains(&k) => {
                let v = num()?;
                let whole = ["batch_size", "memory", "hidden_size", "update_frequency"];
                if whole.contains(&k) && (v < 1.0 || v.fract() != 0.0) {
                    return Err(err(format!(
                        "`{key}`: {value:?} is not a positive whole number"
                    )));
                }
                tf.values.push((k.to_string(), v, line));
            }
            ("RUNNER", "episodes") => cfg.training.episodes = int()?,
            ("RUNNER", "goal_reward_reduction_rate") => goal.reduction_rate = num()?,
            _ => return Err(err(format!("unknown key `{key}` in [{section}]"))),
        }
    }
    if goal.formula.is_empty() {
        return Err(IniError {
            file: file.to_path_buf(),
            line: text.lines().count().max(1),
            message: "no `reward_ldlf` in [ENVIRONMENT]: the goal formula is required".into(),
        });
    }
    cfg.goals.push(goal);
    let mut notes = Vec::new();
    let ppo = cfg.agent.algorithm == Algorithm::Ppo;
    if ppo {
        let p = &mut cfg.agent.ppo;
        if let Some(v) = tf.get("learning_rate_initial_value") {
            p.learning_rate = v;
        }
        if let Some(v) = tf.get("learning_rate_final_value") {
            p.final_learning_rate = v;
        }
        if let Some(v) = tf.get("batch_size") {
            p.batch_size = v as usize;
        }
        if let Some(v) = tf.get("memory") {
            p.n_steps = v as usize;
        }
        if let Some(v) = tf.get("discount") {
            p.gamma = v;
        }
        if let Some(v) = tf.get("entropy_bonus") {
            p.ent_coef = v;
        }
        if let Some(v) = tf.get("hidden_size") {
            p.hidden = vec![v as usize; 2];
        }
    }
    let dqn = cfg.agent.algorithm == Algorithm::Dqn;
    if dqn {
        let d = &mut cfg.agent.dqn;
        let lr = ramp(
            tf.get("learning_rate_initial_value")
                .unwrap_or(d.learning_rate.initial),
            tf.get("learning_rate_final_value")
                .unwrap_or(d.learning_rate.final_value),
            tf.get("learning_rate_decay_value").unwrap_or(0.0),
            d.learning_rate.duration,
        );
        d.learning_rate = lr;
        let eps = ramp(
            tf.get("exploration_initial_value")
                .unwrap_or(d.epsilon.initial),
            tf.get("exploration_final_value")
                .unwrap_or(d.epsilon.final_value),
            tf.get("exploration_decay_value").unwrap_or(0.0),
            d.epsilon.duration,
        );
        d.epsilon = eps;
        if let Some(v) = tf.get("batch_size") {
            d.batch_size = v as usize;
        }
        if let Some(v) = tf.get("memory") {
            d.buffer_size = v as usize;
        }
        if let Some(v) = tf.get("discount") {
            d.gamma = v;
        }
        if let Some(v) = tf.get("hidden_size") {
            d.hidden = vec![v as usize; 2];
        }
        if let Some(v) = tf.get("update_frequency") {
            d.train_freq = v as u64;
        }
        if let Some(v) = tf.get("target_sync_frequency") {
            d.target_update_interval = (v as u64).max(1);
        }
        if let Some(v) = tf.get("target_update_weights") {
            d.tau = v;
        }
    }
    for (k, v, line) in &tf.values {
        let used =
            (ppo && PPO_KEYS.contains(&k.as_str())) || (dqn && DQN_KEYS.contains(&k.as_str()));
        if !used {
            notes.push(format!(
                "[TENSORFORCE] {k} = {v} (line {line}): not used by {}",
                cfg.agent.algorithm.name()
            ));
        }
    }
    cfg.environment = Environment::Sapientino(sap);
    Ok(Converted { config: cfg, notes })
}

/// The TOML text written for a converted config: a comment naming the source and the
/// values left out, then every field (defaults included, so all knobs are visible).
pub fn to_toml(c: &Converted, source: &Path) -> String {
    let mut head = format!(
        "# Converted by `navrl import-cfg` from {}.\n\
         # The report's project used the continuous command set and its own reward shaping.\n",
        source.display()
    );
    for n in &c.notes {
        head.push_str("# ");
        head.push_str(n);
        head.push('\n');
    }
    format!("{head}\n{}", c.config.to_toml())
}

#[cfg(test)]
mod tests {
    use super::*;

    const LISTING: &str = include_str!("../tests/fixtures/report-listing1.cfg");

    #[test]
    fn converts_the_reports_listing() {
        let converted = convert(LISTING, Path::new("config.cfg")).unwrap();
        let cfg = &converted.config;
        let sap = cfg.environment.sapientino().unwrap();
        assert_eq!(sap.map, "MAP.txt");
        assert_eq!(sap.max_velocity, 0.4);
        assert_eq!(sap.angular_speed, 10.0);
        assert_eq!(
            cfg.goals[0].formula,
            "<!red*; red; !yellow*; yellow; !blue*; blue>end"
        );
        assert_eq!(cfg.goals[0].reward, 500.0);
        assert_eq!(cfg.goals[0].shaping, ShapingKind::Report);
        assert_eq!(cfg.training.max_steps, 400);
        assert_eq!(cfg.training.episodes, 1500);
        assert_eq!(cfg.training.name, "case4");
        assert_eq!(cfg.agent.algorithm, Algorithm::Ppo);
        assert_eq!(cfg.agent.ppo.learning_rate, 0.001);
        assert_eq!(cfg.agent.ppo.final_learning_rate, 0.00001);
        assert_eq!(cfg.agent.ppo.n_steps, 128);
        assert_eq!(cfg.agent.ppo.hidden, vec![64, 64]);
        assert_eq!(converted.notes.len(), 7, "{:?}", converted.notes);
        assert!(converted.notes[0].contains("exploration_initial_value = 0.8 (line 25)"));
        let text = to_toml(&converted, Path::new("config.cfg"));
        let back = Config::parse(&text, Path::new("out.toml")).unwrap();
        assert_eq!(back.goals, cfg.goals);
        assert_eq!(back.agent.ppo, cfg.agent.ppo);
    }

    #[test]
    fn dqn_listing_maps_the_schedules() {
        let text = LISTING.replace("algorithm = PPO", "algorithm = DDQN");
        let c = convert(&text, Path::new("config.cfg")).unwrap();
        let d = &c.config.agent.dqn;
        assert_eq!(c.config.agent.algorithm, Algorithm::Dqn);
        assert_eq!(
            (d.learning_rate.initial, d.learning_rate.final_value),
            (0.001, 0.00001)
        );
        assert_eq!(d.learning_rate.duration, 396);
        assert_eq!((d.epsilon.initial, d.epsilon.final_value), (0.8, 0.005));
        assert_eq!(
            (d.buffer_size, d.train_freq, d.target_update_interval),
            (128, 20, 3)
        );
        assert_eq!(d.tau, 0.8);
        assert_eq!(c.notes.len(), 1, "{:?}", c.notes);
        assert!(c.notes[0].contains("entropy_bonus"));
        let back = Config::parse(&to_toml(&c, Path::new("c.cfg")), Path::new("o.toml")).unwrap();
        assert_eq!(&back.agent.dqn, d);
    }

    #[test]
    fn unknown_key_and_bad_values_name_the_line() {
        let e = convert(
            "[ENVIRONMENT]\nreward_ldlf = <red>end\nfoo = 1\n",
            Path::new("c.cfg"),
        )
        .unwrap_err();
        assert_eq!(e.line, 3);
        assert_eq!(e.to_string(), "c.cfg:3: unknown key `foo` in [ENVIRONMENT]");
        let e = convert("[RUNNER]\nepisodes = lots\n", Path::new("c.cfg")).unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.message.contains("episodes"));
        let e = convert("[MISC]\n", Path::new("c.cfg")).unwrap_err();
        assert!(e.message.contains("unknown section [MISC]"));
        let e = convert("[AGENT]\nalgorithm = DDPG\n", Path::new("c.cfg")).unwrap_err();
        assert_eq!(e.line, 2);
    }
}
