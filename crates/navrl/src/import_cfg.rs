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
//! | `TENSORFORCE.*_value` and the rest | `agent.deep.*` (without `_value`) |
//! | `RUNNER.episodes` | `training.episodes` |
//! | `RUNNER.goal_reward_reduction_rate` | `goals[0].reduction_rate`, with `shaping = "report"` |
//!
//! The report's project always used the continuous command set and its own reward shaping,
//! so the output says `commands = "continuous"` and `shaping = "report"`. Any key or section
//! not in the table is an error naming it and its line. Lines starting with `#` or `;` are
//! comments.

use crate::config::{Algorithm, Config};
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

/// Converts INI `text` (from `file`) to a navrl config.
pub fn convert(text: &str, file: &Path) -> Result<Config, IniError> {
    let mut cfg = Config {
        environment: navrl_env::sapientino::SapientinoConfig {
            commands: CommandSet::Continuous,
            ..Default::default()
        },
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
        let env = &mut cfg.environment;
        let deep = &mut cfg.agent.deep;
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
            ("TENSORFORCE", "batch_size") => deep.batch_size = int()? as usize,
            ("TENSORFORCE", "memory") => deep.memory = int()? as usize,
            ("TENSORFORCE", "learning_rate_initial_value") => deep.learning_rate_initial = num()?,
            ("TENSORFORCE", "learning_rate_final_value") => deep.learning_rate_final = num()?,
            ("TENSORFORCE", "learning_rate_decay_value") => deep.learning_rate_decay = num()?,
            ("TENSORFORCE", "exploration_initial_value") => deep.exploration_initial = num()?,
            ("TENSORFORCE", "exploration_final_value") => deep.exploration_final = num()?,
            ("TENSORFORCE", "exploration_decay_value") => deep.exploration_decay = num()?,
            ("TENSORFORCE", "entropy_bonus") => deep.entropy_bonus = num()?,
            ("TENSORFORCE", "hidden_size") => deep.hidden_size = int()? as usize,
            ("TENSORFORCE", "discount") => deep.discount = num()?,
            ("TENSORFORCE", "update_frequency") => deep.update_frequency = int()? as usize,
            ("TENSORFORCE", "target_sync_frequency") => {
                deep.target_sync_frequency = int()? as usize;
            }
            ("TENSORFORCE", "target_update_weights") => deep.target_update_weights = num()?,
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
    Ok(cfg)
}

/// The TOML text written for a converted config: a comment naming the source, then every
/// field (defaults included, so all knobs are visible).
pub fn to_toml(cfg: &Config, source: &Path) -> String {
    format!(
        "# Converted by `navrl import-cfg` from {}.\n\
         # The report's project used the continuous command set and its own reward shaping.\n\n{}",
        source.display(),
        cfg.to_toml()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const LISTING: &str = include_str!("../tests/fixtures/report-listing1.cfg");

    #[test]
    fn converts_the_reports_listing() {
        let cfg = convert(LISTING, Path::new("config.cfg")).unwrap();
        assert_eq!(cfg.environment.map, "MAP.txt");
        assert_eq!(cfg.environment.max_velocity, 0.4);
        assert_eq!(cfg.environment.angular_speed, 10.0);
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
        assert_eq!(cfg.agent.deep.learning_rate_decay, 0.0000025);
        assert_eq!(cfg.agent.deep.target_sync_frequency, 3);
        let text = to_toml(&cfg, Path::new("config.cfg"));
        let back = Config::parse(&text, Path::new("out.toml")).unwrap();
        assert_eq!(back.goals, cfg.goals);
        assert_eq!(back.agent.deep, cfg.agent.deep);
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
