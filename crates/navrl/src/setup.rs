//! From a config to the objects a run needs: the environment stack
//! `TimeLimit(TemporalGoal(Sapientino))` and the agent.
//!
//! Errors here are bad input (exit code 2) and name the config file, the line of the field
//! concerned and the field: a malformed map (its own file, line and column), a formula that
//! does not compile or names a colour the map lacks, an agent that cannot work on the spaces.

use crate::config::{Algorithm, Config, EpsilonUnit, Shaping};
use crate::error::CliError;
use crate::runner::{AGENT, episode_seed};
use crate::toml_error::{self, ConfigError};
use navrl_agents::Agent;
use navrl_agents::qlearning::{Bins, DecayUnit, Method, QLearning, QLearningConfig};
use navrl_agents::schedule::Linear;
use navrl_env::sapientino::{Sapientino, SapientinoMap};
use navrl_env::wrappers::{self, Goal, GoalAutomaton, TemporalGoal, TimeLimit};
use navrl_env::{Env, ObsSpace, Space};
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

/// The map the config's environment names.
pub fn load_map(src: &Source) -> Result<SapientinoMap, CliError> {
    SapientinoMap::load(&src.config.environment.map).map_err(|e| {
        CliError::input(anyhow::anyhow!(
            "{} (named by field `environment.map` of {})",
            e,
            src.file.display()
        ))
    })
}

/// The training or evaluation environment of a config.
pub fn build_env(src: &Source) -> Result<Box<dyn Env>, CliError> {
    let cfg = &src.config;
    let map = load_map(src)?;
    let describe = format!("map {}", map.name());
    let sap = Sapientino::with_map(map, &cfg.environment)
        .map_err(|e| CliError::input(anyhow::anyhow!("{}: {e}", src.file.display())))?;
    let props = sap.propositions();
    let alphabet = sap.label_alphabet();
    let mut goals = Vec::with_capacity(cfg.goals.len());
    for (i, g) in cfg.goals.iter().enumerate() {
        let automaton = compile_goal(&g.formula, &props, &alphabet, &describe)
            .map_err(|e| CliError::input(src.error("goals", "formula", i, e.to_string())))?;
        let shaping = match g.shaping {
            Shaping::None => wrappers::Shaping::None,
            Shaping::Report => wrappers::Shaping::Report {
                rate: g.goal_reward_reduction_rate,
            },
            Shaping::Potential => {
                let d = automaton
                    .distance_to_accept(automaton.initial())
                    .unwrap_or(1);
                wrappers::Shaping::Potential {
                    discount: discount(cfg),
                    scale: g.reward / f64::from(d.max(1)),
                }
            }
        };
        goals.push(
            Goal::new(g.formula.clone(), automaton, g.reward)
                .with_shaping(shaping)
                .with_terminate_on_sink(g.end_on_failure),
        );
    }
    let tg = TemporalGoal::new(sap, goals).map_err(|e| {
        let nth = e.index.saturating_sub(1);
        CliError::input(src.error("goals", "formula", nth, e.kind.to_string()))
    })?;
    Ok(Box::new(TimeLimit::new(tg, cfg.training.max_steps)))
}

/// Compiles a goal formula against the environment's propositions.
///
/// Interim, until navrl-logic's compiler is wired in: only the report's sequence formulas
/// `<!c1*; c1; !c2*; c2; ...>end` ("beep c1, then c2, ...") are recognised, and built with
/// [`GoalAutomaton::sequence`] (their minimal DFA); any other formula is an error saying so.
fn compile_goal(
    formula: &str,
    props: &[String],
    alphabet: &navrl_env::LabelAlphabet,
    describe: &str,
) -> Result<GoalAutomaton, wrappers::temporal_goal::GoalErrorKind> {
    let unsupported = || {
        wrappers::temporal_goal::GoalErrorKind::Compile(format!(
            "`{formula}`: this build only understands sequence formulas \
             `<!c1*; c1; !c2*; c2; ...>end` (the LTLf/LDLf compiler is not wired in yet)"
        ))
    };
    let body = formula
        .trim()
        .strip_prefix('<')
        .and_then(|f| f.strip_suffix(">end"))
        .ok_or_else(unsupported)?;
    let parts: Vec<&str> = body.split(';').map(str::trim).collect();
    if parts.is_empty() || parts.len() % 2 != 0 {
        return Err(unsupported());
    }
    let mut seq = Vec::new();
    for pair in parts.chunks(2) {
        let c = pair[1];
        let ok = !c.is_empty()
            && c.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
            && pair[0].strip_prefix('!').and_then(|x| x.strip_suffix('*')) == Some(c);
        if !ok {
            return Err(unsupported());
        }
        seq.push(c);
    }
    GoalAutomaton::sequence(&seq, props, alphabet, describe)
}

/// The learner's discount (for potential-based shaping).
fn discount(cfg: &Config) -> f64 {
    match cfg.agent.algorithm {
        Algorithm::QLearning | Algorithm::Sarsa => cfg.agent.qlearning.discount,
        Algorithm::Ppo | Algorithm::Dqn => cfg.agent.deep.discount,
    }
}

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
pub fn build_agent(src: &Source, obs: &ObsSpace, act: &Space) -> Result<Box<dyn Agent>, CliError> {
    let cfg = &src.config;
    let seed = episode_seed(cfg.training.seed, AGENT, 0);
    match cfg.agent.algorithm {
        Algorithm::QLearning | Algorithm::Sarsa => {
            let agent = QLearning::new(qlearning_config(cfg), obs, act, seed)
                .map_err(|e| CliError::input(src.error("agent", "algorithm", 0, e.to_string())))?;
            Ok(Box::new(agent))
        }
        Algorithm::Ppo | Algorithm::Dqn => Err(CliError::input(src.error(
            "agent",
            "algorithm",
            0,
            format!(
                "\"{}\" is not available in this build yet (use \"qlearning\" or \"sarsa\")",
                cfg.agent.algorithm.name()
            ),
        ))),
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
    Ok(Source { config, file, text })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locate_nth_finds_later_goal_tables() {
        let text = "[[goals]]\nformula = \"a\"\n\n[[goals]]\nreward = 2\nformula = \"b\"\n";
        assert_eq!(locate_nth(text, "goals", "formula", 0), Some((2, 1)));
        assert_eq!(locate_nth(text, "goals", "formula", 1), Some((6, 1)));
        assert_eq!(locate_nth(text, "goals", "formula", 2), None);
    }
}
