//! The run configuration: one TOML file with the sections `[environment]`, `[[goals]]`,
//! `[agent]`, `[training]` and `[evaluation]`.
//!
//! Every table rejects unknown keys, every key but a goal's `formula` has a default, and every
//! error names the file, line, column and field. [`Config::resolve`] fills the defaults that
//! depend on other keys (the ε ramp length, the evaluation seed) and makes map paths absolute,
//! so the copy written into a run folder as `config.toml` reproduces the run on its own.
//!
//! `[environment]` picks the world with `kind`: `"sapientino"` (the default; the other keys
//! are `navrl_env::sapientino::SapientinoConfig`'s) or `"diffdrive"` (mapless navigation; the
//! other keys are `navrl_env::diffdrive::DiffDriveConfig`'s, goals optional, see
//! `configs/navigation/`).
//!
//! ```toml
//! [environment]          # kind = "sapientino" (default) or "diffdrive"
//! map = "report-map3"    # a built-in map or a map file (relative to this file)
//! commands = "grid"
//!
//! [[goals]]              # navrl_env::wrappers::GoalConfig, one table per temporal goal
//! formula = "<!red*; red; !yellow*; yellow; !blue*; blue>end"
//! reward = 1.0           # paid on acceptance (the report's tg_reward)
//!
//! [agent]
//! algorithm = "qlearning"        # "qlearning" | "sarsa" | "ppo" | "dqn" | "ddpg"
//! [agent.qlearning]              # for qlearning and sarsa
//! learning_rate = 0.1
//! [agent.ppo]                    # navrl_agents::ppo::PpoConfig, for ppo
//! n_steps = 2048
//! [agent.dqn]                    # navrl_agents::dqn::DqnConfig, for dqn
//! batch_size = 32
//! [agent.ddpg]                   # navrl_agents::ddpg::DdpgConfig, for ddpg (and TD3)
//! twin_critics = false
//! network = "none"               # with [[goals]]: "mask" | "onehot" | "separate" | "none"
//! crm = false                    # with [[goals]]: counterfactual experience
//!
//! [training]
//! episodes = 1000
//! max_steps = 400
//!
//! [evaluation]
//! episodes = 100
//! ```

use crate::toml_error::{self, ConfigError};
use navrl_agents::ddpg::DdpgConfig;
use navrl_agents::dqn::DqnConfig;
use navrl_agents::network::NetworkKind;
use navrl_agents::ppo::PpoConfig;
use navrl_env::diffdrive::DiffDriveConfig;
use navrl_env::sapientino::{SapientinoConfig, SapientinoMap};
use navrl_env::wrappers::{GoalConfig, ShapingKind};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The embedded default run: the report's three-colour task on the grid command set, learnt
/// by tabular Q-learning (what `navrl train` runs without a config file).
pub const DEFAULT_CONFIG: &str = include_str!("../../../configs/default.toml");

/// The name shown for the embedded default config in messages.
pub const DEFAULT_CONFIG_NAME: &str = "<embedded default config>";

/// A whole run configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Config {
    /// The world.
    pub environment: Environment,
    /// The temporal goals, each with its own reward (`navrl_env::wrappers::GoalConfig`
    /// tables): at least one for Sapientino, any number for navigation.
    pub goals: Vec<GoalConfig>,
    /// The learner.
    #[serde(default)]
    pub agent: AgentSection,
    /// The training loop.
    #[serde(default)]
    pub training: TrainingSection,
    /// The final evaluation.
    pub evaluation: EvaluationSection,
}

/// `[environment]`: which world, and its settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
// One config per run, built once: the size difference between the kinds costs nothing.
#[allow(clippy::large_enum_variant)]
pub enum Environment {
    /// `kind = "sapientino"` (the default): the report's grid of coloured cells.
    Sapientino(SapientinoConfig),
    /// `kind = "diffdrive"`: the poster's TurtleBot3 with a laser, on a navigation map.
    Diffdrive(DiffDriveConfig),
}

impl Default for Environment {
    fn default() -> Self {
        Environment::Sapientino(SapientinoConfig::default())
    }
}

impl Environment {
    /// The config spelling of the kind.
    pub fn kind(&self) -> &'static str {
        match self {
            Environment::Sapientino(_) => "sapientino",
            Environment::Diffdrive(_) => "diffdrive",
        }
    }

    /// The map name or path.
    pub fn map(&self) -> &str {
        match self {
            Environment::Sapientino(c) => &c.map,
            Environment::Diffdrive(c) => &c.map,
        }
    }

    /// Replaces the map.
    pub fn set_map(&mut self, map: String) {
        match self {
            Environment::Sapientino(c) => c.map = map,
            Environment::Diffdrive(c) => c.map = map,
        }
    }

    /// Whether the map names a built-in map of this kind (rather than a file).
    pub fn is_builtin_map(&self) -> bool {
        match self {
            Environment::Sapientino(c) => SapientinoMap::builtin(&c.map).is_some(),
            Environment::Diffdrive(c) => {
                navrl_env::diffdrive::BUILTIN_MAPS.contains(&c.map.as_str())
            }
        }
    }

    /// The Sapientino settings, if this is Sapientino.
    pub fn sapientino(&self) -> Option<&SapientinoConfig> {
        match self {
            Environment::Sapientino(c) => Some(c),
            Environment::Diffdrive(_) => None,
        }
    }
}

/// The document as deserialised for an environment kind `E` (the `kind` key aside).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig<E: Default> {
    #[serde(default)]
    environment: WithoutKind<E>,
    #[serde(default)]
    goals: Vec<GoalConfig>,
    #[serde(default)]
    agent: AgentSection,
    #[serde(default)]
    training: TrainingSection,
    #[serde(default)]
    evaluation: EvaluationSection,
}

impl<E: Default> RawConfig<E> {
    fn into_config(self, wrap: impl FnOnce(E) -> Environment) -> Config {
        Config {
            environment: wrap(self.environment.0),
            goals: self.goals,
            agent: self.agent,
            training: self.training,
            evaluation: self.evaluation,
        }
    }
}

/// A table deserialised as `E` with its `kind` key skipped. The other keys go straight to
/// `E` through the TOML deserialiser, so their errors keep their positions in the file.
#[derive(Default)]
struct WithoutKind<E>(E);

impl<'de, E: Deserialize<'de>> Deserialize<'de> for WithoutKind<E> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit<E>(std::marker::PhantomData<E>);
        impl<'de, E: Deserialize<'de>> serde::de::Visitor<'de> for Visit<E> {
            type Value = WithoutKind<E>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a table")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<Self::Value, A::Error> {
                E::deserialize(serde::de::value::MapAccessDeserializer::new(SkipKind(map)))
                    .map(WithoutKind)
            }
        }
        d.deserialize_map(Visit(std::marker::PhantomData))
    }
}

/// A map access that hides the `kind` entry.
struct SkipKind<A>(A);

impl<'de, A: serde::de::MapAccess<'de>> serde::de::MapAccess<'de> for SkipKind<A> {
    type Error = A::Error;
    fn next_key_seed<K: serde::de::DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, A::Error> {
        use serde::de::IntoDeserializer as _;
        loop {
            match self.0.next_key::<String>()? {
                Some(k) if k == "kind" => {
                    self.0.next_value::<serde::de::IgnoredAny>()?;
                }
                Some(k) => return seed.deserialize(k.into_deserializer()).map(Some),
                None => return Ok(None),
            }
        }
    }
    fn next_value_seed<V: serde::de::DeserializeSeed<'de>>(
        &mut self,
        seed: V,
    ) -> Result<V::Value, A::Error> {
        self.0.next_value_seed(seed)
    }
}

/// Which learner to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// Tabular Q-learning (`[agent.qlearning]`).
    #[default]
    QLearning,
    /// Tabular SARSA (also configured by `[agent.qlearning]`).
    Sarsa,
    /// Proximal Policy Optimisation (`[agent.ppo]`).
    Ppo,
    /// Double DQN (`[agent.dqn]`).
    Dqn,
    /// DDPG, or TD3 with its switches on (`[agent.ddpg]`), for continuous actions.
    Ddpg,
}

impl Algorithm {
    /// The config spelling.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::QLearning => "qlearning",
            Algorithm::Sarsa => "sarsa",
            Algorithm::Ppo => "ppo",
            Algorithm::Dqn => "dqn",
            Algorithm::Ddpg => "ddpg",
        }
    }
}

/// `[agent]`: the algorithm and its own table.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentSection {
    /// The algorithm. Default `"qlearning"`.
    #[serde(default)]
    pub algorithm: Algorithm,
    /// Tabular settings, for `qlearning` and `sarsa`.
    #[serde(default)]
    pub qlearning: TabularSection,
    /// PPO's own hyperparameters (`navrl_agents::ppo::PpoConfig`, defaults SB3's).
    #[serde(default)]
    pub ppo: PpoConfig,
    /// Double DQN's own hyperparameters (`navrl_agents::dqn::DqnConfig`, defaults SB3's).
    #[serde(default)]
    pub dqn: DqnConfig,
    /// DDPG's (and TD3's) hyperparameters (`navrl_agents::ddpg::DdpgConfig`, defaults from
    /// the mapless-navigation literature).
    #[serde(default)]
    pub ddpg: DdpgConfig,
}

impl AgentSection {
    /// Whether the learner uses counterfactual experience (`crm = true` for `dqn` or
    /// `ddpg`), so the temporal-goal wrapper must report counterfactual transitions.
    pub fn crm(&self) -> bool {
        match self.algorithm {
            Algorithm::Dqn => self.dqn.crm,
            Algorithm::Ddpg => self.ddpg.crm,
            _ => false,
        }
    }
}

/// What the ε schedule counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EpsilonUnit {
    /// Training episodes.
    #[default]
    Episodes,
    /// Training steps.
    Steps,
}

/// How features are cut into bins: `"auto"`, one count for all dimensions, or one per
/// dimension.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum BinsSetting {
    /// `"auto"`: one bin per integer for integer bounds, else 10.
    Named(String),
    /// The same count everywhere.
    Uniform(usize),
    /// One count per feature dimension.
    PerDimension(Vec<usize>),
}

impl Default for BinsSetting {
    fn default() -> Self {
        BinsSetting::Named("auto".into())
    }
}

/// `[agent.qlearning]`: tabular Q-learning / SARSA.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TabularSection {
    /// Step size α in (0, 1]. Default 0.1.
    pub learning_rate: f64,
    /// Discount γ in [0, 1]. Default 0.99.
    pub discount: f64,
    /// ε at the start. Default 1.
    pub epsilon_initial: f64,
    /// ε at the end of the ramp and after. Default 0.05.
    pub epsilon_final: f64,
    /// Length of the linear ramp, in `epsilon_unit`s. Default: 80% of `training.episodes`
    /// (episodes) or of `training.episodes × training.max_steps / 4` (steps).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub epsilon_decay: Option<u64>,
    /// What the ramp counts: `"episodes"` or `"steps"`. Default episodes.
    pub epsilon_unit: EpsilonUnit,
    /// Feature bins. Default `"auto"`.
    pub bins: BinsSetting,
    /// Initial table value. Default 0.
    pub initial_value: f64,
}

impl Default for TabularSection {
    fn default() -> Self {
        Self {
            learning_rate: 0.1,
            discount: 0.99,
            epsilon_initial: 1.0,
            epsilon_final: 0.05,
            epsilon_decay: None,
            epsilon_unit: EpsilonUnit::Episodes,
            bins: BinsSetting::default(),
            initial_value: 0.0,
        }
    }
}

/// The picture formats plots are written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlotFormat {
    /// `.png`
    Png,
    /// `.svg`
    Svg,
}

/// `[training]`: the training loop and the run folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainingSection {
    /// Run name, the start of the run folder's name. Default `"run"`.
    pub name: String,
    /// Seed of every random generator of the run. Default 0.
    pub seed: u64,
    /// Training episodes. Default 500.
    pub episodes: u64,
    /// Step limit of an episode (training and evaluation). Default 400 (the report's).
    pub max_steps: usize,
    /// Greedy evaluation every this many training episodes; 0 turns it off. Default 50.
    pub eval_every: u64,
    /// Episodes of each periodic evaluation. Default 10.
    pub eval_episodes: usize,
    /// Checkpoint (and metrics) every this many episodes, besides the end. Default 100.
    pub checkpoint_every: u64,
    /// Moving-average window of the plots, in episodes. Default 50.
    pub plot_window: usize,
    /// Plot formats. Default `["png", "svg"]`.
    pub plot_formats: Vec<PlotFormat>,
}

impl Default for TrainingSection {
    fn default() -> Self {
        Self {
            name: "run".into(),
            seed: 0,
            episodes: 500,
            max_steps: 400,
            eval_every: 50,
            eval_episodes: 10,
            checkpoint_every: 100,
            plot_window: 50,
            plot_formats: vec![PlotFormat::Png, PlotFormat::Svg],
        }
    }
}

/// `[evaluation]`: the greedy evaluation at the end of training and by `navrl eval`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvaluationSection {
    /// Episodes. Default 100.
    pub episodes: usize,
    /// Seed of the evaluation episodes. Default: `training.seed + 1000003`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// How many of the first episodes to record into `episodes.json` (for `navrl report`
    /// and `navrl render`). Default 1.
    pub record: usize,
    /// Sensor and actuation noise during evaluation (navigation only; Sapientino has none).
    /// `false` evaluates on exact laser ranges, as the poster's experiment does. Default true.
    pub noise: bool,
}

impl Default for EvaluationSection {
    fn default() -> Self {
        Self {
            episodes: 100,
            seed: None,
            record: 1,
            noise: true,
        }
    }
}

/// Offset of the default evaluation seed from the training seed.
const EVAL_SEED_OFFSET: u64 = 1_000_003;

impl Config {
    /// The discount of the config's learner (what policy-invariant potential shaping uses).
    pub fn learner_discount(&self) -> f64 {
        match self.agent.algorithm {
            Algorithm::QLearning | Algorithm::Sarsa => self.agent.qlearning.discount,
            Algorithm::Ppo => self.agent.ppo.gamma,
            Algorithm::Dqn => self.agent.dqn.gamma,
            Algorithm::Ddpg => self.agent.ddpg.gamma,
        }
    }

    /// Parses and checks the config in `text`, read from `file` (whose folder relative map
    /// paths are taken from), and fills the dependent defaults.
    pub fn parse(text: &str, file: &Path) -> Result<Self, ConfigError> {
        let mut cfg = Self::parse_unresolved(text, file)?;
        cfg.resolve(file.parent());
        Ok(cfg)
    }

    /// Parses and checks, without filling the dependent defaults (call [`Config::resolve`]
    /// after applying overrides).
    pub fn parse_unresolved(text: &str, file: &Path) -> Result<Self, ConfigError> {
        // A first, loose read finds the environment kind (a syntax error is left for the
        // typed read below, which reports it with its position).
        let raw: Option<toml::Table> = toml::from_str(text).ok();
        let kind = raw
            .as_ref()
            .and_then(|t| t.get("environment"))
            .and_then(|e| e.get("kind"));
        let err = |key: &str, message: String| ConfigError {
            file: file.to_path_buf(),
            position: toml_error::locate(text, "environment", key),
            field: Some(format!("environment.{key}")),
            message,
        };
        let mut cfg = match kind.map(|k| k.as_str().ok_or(k)) {
            None | Some(Ok("sapientino")) => {
                toml_error::parse::<RawConfig<SapientinoConfig>>(text, file)?
                    .into_config(Environment::Sapientino)
            }
            Some(Ok("diffdrive")) => toml_error::parse::<RawConfig<DiffDriveConfig>>(text, file)?
                .into_config(Environment::Diffdrive),
            Some(Ok(other)) => {
                return Err(err(
                    "kind",
                    format!(
                        "unknown environment kind {other:?}: expected \"sapientino\" or \"diffdrive\""
                    ),
                ));
            }
            Some(Err(v)) => {
                return Err(err(
                    "kind",
                    format!(
                        "expected a string (\"sapientino\" or \"diffdrive\"), found {}",
                        v.type_str()
                    ),
                ));
            }
        };
        if let Environment::Diffdrive(d) = &mut cfg.environment {
            // One step limit: the environment's `max_steps` and the runner's
            // `training.max_steps` are the same number, whichever of them is written.
            let has = |section: &str| {
                raw.as_ref()
                    .and_then(|t| t.get(section))
                    .and_then(|s| s.get("max_steps"))
                    .is_some()
            };
            match (has("environment"), has("training")) {
                (true, true) if d.max_steps != cfg.training.max_steps => {
                    return Err(err(
                        "max_steps",
                        format!(
                            "{} differs from training.max_steps = {}: write the step limit once",
                            d.max_steps, cfg.training.max_steps
                        ),
                    ));
                }
                (false, true) => d.max_steps = cfg.training.max_steps,
                _ => cfg.training.max_steps = d.max_steps,
            }
            d.validate().map_err(|e| {
                let (section, key) = match e.field.rsplit_once('.') {
                    Some((sub, key)) => (format!("environment.{sub}"), key),
                    None => ("environment".to_string(), e.field.as_str()),
                };
                ConfigError {
                    file: file.to_path_buf(),
                    position: toml_error::locate(text, &section, key)
                        .or_else(|| toml_error::locate(text, "environment", "kind")),
                    field: Some(format!("{section}.{key}")),
                    message: e.to_string(),
                }
            })?;
        }
        cfg.check(text, file)?;
        Ok(cfg)
    }

    /// Fills the defaults that depend on other keys, and makes a relative map path absolute
    /// (relative to `base`) when it names a file rather than a built-in map.
    pub fn resolve(&mut self, base: Option<&Path>) {
        let t = &self.training;
        let q = &mut self.agent.qlearning;
        if q.epsilon_decay.is_none() {
            q.epsilon_decay = Some(match q.epsilon_unit {
                EpsilonUnit::Episodes => t.episodes * 4 / 5,
                EpsilonUnit::Steps => t.episodes * t.max_steps as u64 / 5,
            });
        }
        if self.evaluation.seed.is_none() {
            self.evaluation.seed = Some(t.seed.wrapping_add(EVAL_SEED_OFFSET));
        }
        // A generated world (`generated:KIND[:SEED]`) names no file.
        let generated = self.environment.map().starts_with("generated:");
        let base = base.filter(|b| !b.as_os_str().is_empty());
        if !self.environment.is_builtin_map() && !generated {
            let p = PathBuf::from(self.environment.map());
            match base {
                Some(base) if p.is_relative() => {
                    self.environment
                        .set_map(base.join(p).to_string_lossy().into_owned());
                }
                _ => {}
            }
        }
        // So are the further training maps of a navigation run.
        if let (Environment::Diffdrive(d), Some(base)) = (&mut self.environment, base) {
            for m in &mut d.maps {
                let p = PathBuf::from(&*m);
                let builtin = navrl_env::diffdrive::BUILTIN_MAPS.contains(&m.as_str());
                if !builtin && !m.starts_with("generated:") && p.is_relative() {
                    *m = base.join(p).to_string_lossy().into_owned();
                }
            }
        }
    }

    /// The resolved config as TOML text (what a run folder's `config.toml` holds).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a config always serialises to TOML")
    }

    /// The evaluation seed (resolved).
    pub fn eval_seed(&self) -> u64 {
        self.evaluation
            .seed
            .unwrap_or(self.training.seed.wrapping_add(EVAL_SEED_OFFSET))
    }

    fn check(&self, text: &str, file: &Path) -> Result<(), ConfigError> {
        let err = |section: &str, key: &str, message: String| ConfigError {
            file: file.to_path_buf(),
            position: toml_error::locate(text, section, key),
            field: Some(if section.is_empty() {
                key.to_string()
            } else {
                format!("{section}.{key}")
            }),
            message,
        };
        let t = &self.training;
        if t.episodes == 0 {
            return Err(err("training", "episodes", "must be at least 1".into()));
        }
        if t.max_steps == 0 {
            return Err(err("training", "max_steps", "must be at least 1".into()));
        }
        if t.eval_every > 0 && t.eval_episodes == 0 {
            return Err(err(
                "training",
                "eval_episodes",
                "must be at least 1 when eval_every > 0".into(),
            ));
        }
        if t.plot_window == 0 {
            return Err(err("training", "plot_window", "must be at least 1".into()));
        }
        if t.name.is_empty()
            || t.name
                .chars()
                .any(|c| !(c.is_alphanumeric() || "-_.".contains(c)))
        {
            return Err(err(
                "training",
                "name",
                format!("{:?}: use letters, digits, '-', '_' or '.'", t.name),
            ));
        }
        if self.evaluation.episodes == 0 {
            return Err(err("evaluation", "episodes", "must be at least 1".into()));
        }
        if self.agent.algorithm == Algorithm::Dqn && self.goals.is_empty() && self.agent.dqn.crm {
            return Err(err(
                "agent.dqn",
                "crm",
                "counterfactual experience replays each step from the goals' other automaton \
                 states, but the config has no [[goals]]: add one or set crm = false"
                    .into(),
            ));
        }
        if self.agent.algorithm == Algorithm::Ddpg && self.goals.is_empty() {
            let d = &self.agent.ddpg;
            if d.crm {
                return Err(err(
                    "agent.ddpg",
                    "crm",
                    "counterfactual experience replays each step from the goals' other \
                     automaton states, but the config has no [[goals]]: add one or set \
                     crm = false"
                        .into(),
                ));
            }
            for (field, kind) in [("network", d.network), ("actor_network", d.actor_kind())] {
                if kind != NetworkKind::None {
                    return Err(err(
                        "agent.ddpg",
                        field,
                        format!(
                            "{:?} reads the goals' automaton states, but the config has no \
                             [[goals]]: add one or use {field} = \"none\"",
                            kind.name()
                        ),
                    ));
                }
            }
        }
        if self.goals.is_empty() && matches!(self.environment, Environment::Sapientino(_)) {
            return Err(ConfigError {
                file: file.to_path_buf(),
                position: None,
                field: Some("goals".into()),
                message: "at least one [[goals]] table with a formula is needed".into(),
            });
        }
        let learner_discount = self.learner_discount();
        for g in &self.goals {
            if g.formula.trim().is_empty() {
                return Err(err("goals", "formula", "is empty".into()));
            }
            if !g.reward.is_finite() {
                return Err(err("goals", "reward", "must be a finite number".into()));
            }
            if !(g.reduction_rate > 0.0 && g.reduction_rate <= 1.0) {
                return Err(err(
                    "goals",
                    "reduction_rate",
                    format!("{} is not in (0, 1]", g.reduction_rate),
                ));
            }
            // Potential shaping preserves optimal policies only with the learner's discount;
            // 1 is the undiscounted difference of the potential (DB's form of progress).
            if g.shaping == ShapingKind::Potential
                && g.discount != learner_discount
                && g.discount != 1.0
            {
                return Err(err(
                    "goals",
                    "discount",
                    format!(
                        "{} differs from the agent's discount {learner_discount}: potential \
                         shaping uses the learner's discount (policy-invariant) or 1 (the \
                         potential's undiscounted difference)",
                        g.discount
                    ),
                ));
            }
        }
        let q = &self.agent.qlearning;
        let s = "agent.qlearning";
        if !(q.learning_rate > 0.0 && q.learning_rate <= 1.0) {
            return Err(err(
                s,
                "learning_rate",
                format!("{} is not in (0, 1]", q.learning_rate),
            ));
        }
        if !(0.0..=1.0).contains(&q.discount) {
            return Err(err(
                s,
                "discount",
                format!("{} is not in [0, 1]", q.discount),
            ));
        }
        for (key, v) in [
            ("epsilon_initial", q.epsilon_initial),
            ("epsilon_final", q.epsilon_final),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(err(s, key, format!("{v} is not in [0, 1]")));
            }
        }
        if !q.initial_value.is_finite() {
            return Err(err(s, "initial_value", "must be a finite number".into()));
        }
        match &q.bins {
            BinsSetting::Named(n) if n != "auto" => {
                return Err(err(
                    s,
                    "bins",
                    format!("{n:?}: expected \"auto\", a count, or a list of counts"),
                ));
            }
            BinsSetting::Uniform(0) => return Err(err(s, "bins", "must be at least 1".into())),
            BinsSetting::PerDimension(v) if v.is_empty() || v.contains(&0) => {
                return Err(err(s, "bins", "counts must be at least 1".into()));
            }
            _ => {}
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Config, ConfigError> {
        Config::parse(text, Path::new("c.toml"))
    }

    #[test]
    fn embedded_default_parses_and_round_trips() {
        let cfg = Config::parse(DEFAULT_CONFIG, Path::new(DEFAULT_CONFIG_NAME)).unwrap();
        assert_eq!(cfg.agent.algorithm, Algorithm::QLearning);
        let again = Config::parse(&cfg.to_toml(), Path::new("resolved.toml")).unwrap();
        assert_eq!(again, cfg);
    }

    #[test]
    fn unknown_key_names_file_line_and_field() {
        let e = parse("[[goals]]\nformula = \"<red>end\"\n[agent]\nalgorithm = \"qlearning\"\nlerning_rate = 0.1\n")
            .unwrap_err();
        assert_eq!(e.position, Some((5, 1)));
        assert_eq!(e.field.as_deref(), Some("agent.lerning_rate"));
        assert!(e.message.contains("unknown field `lerning_rate`"), "{e}");
        assert!(
            e.to_string()
                .starts_with("c.toml:5:1: field `agent.lerning_rate`")
        );
    }

    #[test]
    fn wrong_type_names_the_field() {
        let e = parse("[[goals]]\nformula = \"<red>end\"\n[training]\nepisodes = \"many\"\n")
            .unwrap_err();
        assert_eq!(e.position.map(|p| p.0), Some(4));
        assert_eq!(e.field.as_deref(), Some("training.episodes"));
    }

    #[test]
    fn range_checks_name_the_field() {
        let e = parse("[[goals]]\nformula = \"<red>end\"\n[agent.qlearning]\ndiscount = 1.5\n")
            .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("agent.qlearning.discount"));
        assert_eq!(e.position, Some((4, 1)));
        let e = parse("[training]\nepisodes = 3\n").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("goals"));
        let e = parse("[[goals]]\nformula = \"x\"\n[environment]\nmapp = \"report-map1\"\n")
            .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("environment.mapp"));
        assert_eq!(e.position, Some((4, 1)));
    }

    #[test]
    fn potential_shaping_takes_the_learners_discount_or_one() {
        let goal = |d: f64| {
            format!(
                "[[goals]]\nformula = \"<red>end\"\nshaping = \"potential\"\ndiscount = {d}\n\
                 [agent.qlearning]\ndiscount = 0.9\n"
            )
        };
        assert!(parse(&goal(0.9)).is_ok());
        assert!(parse(&goal(1.0)).is_ok());
        let e = parse(&goal(0.5)).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("goals.discount"), "{e}");
        assert_eq!(e.position.map(|p| p.0), Some(4));
    }

    #[test]
    fn diffdrive_kind_round_trips_and_shares_the_step_limit() {
        let cfg = parse(
            "[environment]\nmap = \"clutter\"\nkind = \"diffdrive\"\n[environment.laser]\nbeams = 36\n[agent]\nalgorithm = \"ddpg\"\n",
        )
        .unwrap();
        let Environment::Diffdrive(d) = &cfg.environment else {
            panic!("not diffdrive: {cfg:?}");
        };
        assert_eq!((d.laser.beams, d.max_steps), (36, 1000));
        assert_eq!(cfg.training.max_steps, 1000);
        assert!(cfg.goals.is_empty());
        let text = cfg.to_toml();
        assert!(text.contains("kind = \"diffdrive\""), "{text}");
        assert_eq!(parse(&text).unwrap(), cfg);
        // Either spelling of the step limit sets both.
        let cfg = parse("[environment]\nkind = \"diffdrive\"\n[training]\nmax_steps = 300\n[agent]\nalgorithm = \"ddpg\"\n").unwrap();
        let Environment::Diffdrive(d) = &cfg.environment else {
            panic!("not diffdrive");
        };
        assert_eq!((d.max_steps, cfg.training.max_steps), (300, 300));
        // Sapientino stays the default, and says so when written.
        let cfg = parse("[[goals]]\nformula = \"<red>end\"\n").unwrap();
        assert_eq!(cfg.environment.kind(), "sapientino");
        assert!(cfg.to_toml().contains("kind = \"sapientino\""));
        let e = parse("[environment]\nkind = 3\n").unwrap_err();
        assert_eq!(e.position, Some((2, 1)));
        assert!(e.message.contains("found integer"), "{e}");
    }

    #[test]
    fn resolve_fills_dependent_defaults_and_map_paths() {
        let cfg = Config::parse(
            "[environment]\nmap = \"maps/m.txt\"\n[[goals]]\nformula = \"<red>end\"\n[training]\nepisodes = 100\n",
            Path::new("/cfgs/x.toml"),
        )
        .unwrap();
        assert_eq!(cfg.agent.qlearning.epsilon_decay, Some(80));
        assert_eq!(cfg.environment.map(), "/cfgs/maps/m.txt");
        assert_eq!(cfg.evaluation.seed, Some(1_000_003));
    }

    #[test]
    fn dqn_crm_without_goals_is_refused() {
        let text = "[environment]\nkind = \"diffdrive\"\ncommands = \"discrete\"\n\
                    [agent]\nalgorithm = \"dqn\"\n[agent.dqn]\ncrm = true\n";
        let e = Config::parse(text, Path::new("c.toml")).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("agent.dqn.crm"), "{e}");
        assert!(e.to_string().contains("no [[goals]]"), "{e}");
    }

    #[test]
    fn ddpg_takes_goals_with_a_network_and_crm_and_refuses_them_without() {
        let dd = "[environment]\nkind = \"diffdrive\"\n";
        let goal = "[[goals]]\nformula = \"F at_target\"\nlogic = \"ltlf\"\n";
        let agent = "[agent]\nalgorithm = \"ddpg\"\n[agent.ddpg]\nnetwork = \"mask\"\ncrm = true\n";
        let cfg = parse(&format!("{dd}{goal}{agent}")).unwrap();
        assert_eq!(cfg.agent.ddpg.network, NetworkKind::Mask);
        assert!(cfg.agent.crm());
        assert_eq!(parse(&cfg.to_toml()).unwrap(), cfg);
        let e = parse(&format!("{dd}{agent}")).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("agent.ddpg.crm"));
        assert_eq!(e.position, Some((7, 1)));
        assert!(e.message.contains("no [[goals]]"), "{e}");
        let e = parse(&format!(
            "{dd}[agent]\nalgorithm = \"ddpg\"\n[agent.ddpg]\nnetwork = \"separate\"\n"
        ))
        .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("agent.ddpg.network"));
        assert!(
            e.message.contains("\"separate\"") && e.message.contains("network = \"none\""),
            "{e}"
        );
        let e = parse(&format!(
            "{dd}{goal}[agent]\nalgorithm = \"ddpg\"\n[agent.ddpg]\nnetwork = \"masked\"\n"
        ))
        .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("agent.ddpg.network"));
        assert!(e.message.contains("onehot"), "{e}");
        let e = parse(&format!(
            "{dd}[agent]\nalgorithm = \"ddpg\"\n[agent.ddpg]\nactor_network = \"onehot\"\n"
        ))
        .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("agent.ddpg.actor_network"), "{e}");
        let cfg = parse(&format!("{dd}{goal}{agent}actor_network = \"onehot\"\n")).unwrap();
        assert_eq!(cfg.agent.ddpg.actor_kind(), NetworkKind::Onehot);
        assert_eq!(parse(&cfg.to_toml()).unwrap(), cfg);
        // Without goals the default networks ignore the automaton and parse as before.
        assert!(parse(&format!("{dd}[agent]\nalgorithm = \"ddpg\"\n")).is_ok());
    }
}
