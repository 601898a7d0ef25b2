//! [`TemporalGoal`]: the product of an environment with the DFAs of temporal goals.
//!
//! Each goal is an LTLf or LDLf formula over the environment's propositions, compiled by
//! `navrl-logic` to a minimal DFA against the environment's [`LabelAlphabet`]. The wrapper
//! steps every goal's DFA on the labels of every step, puts the automaton states beside the
//! features in [`Obs::automata`] (and their state counts in [`ObsSpace::automata`]), and pays
//! a goal's reward on the step its DFA accepts. This is the "restraining bolt" / temporal-goal
//! construction of De Giacomo, Iocchi, Favorito and Patrizi (ICAPS 2019), the product MDP of
//! the report, and the reward-machine view of Toro Icarte et al. (JAIR 2022).
//!
//! ## Semantics
//! - The trace a DFA reads is the sequence of labels *after each step*; the labels at reset
//!   are not part of it (Sapientino never labels a reset).
//! - A goal whose DFA reaches an accepting state is **satisfied**: its reward is paid on that
//!   step and its automaton is frozen there until the episode ends (LDLf `<ρ>end` formulas
//!   would otherwise leave acceptance on the next letter). A goal whose initial state already
//!   accepts is satisfied from the start and pays nothing.
//! - The episode terminates when every goal is satisfied (`info.success = Some(true)`), or,
//!   for goals with `terminate_on_sink`, when a DFA enters a sink: a state from which no
//!   accepting state can be reached on the environment's labels (`success = Some(false)`),
//!   or when the inner environment terminates. `info.success` is set on every step.
//! - Several goals may run at once, each with its own reward and shaping. States are appended
//!   to whatever automata the inner observation already carries, so wrappers nest.
//!
//! ## Reward shaping
//! Per goal, with R its reward and d(q) the DFA's distance to acceptance (fewest letters the
//! environment can produce to reach an accepting state, computed here by breadth-first
//! search over the transition table):
//!
//! - [`Shaping::Report`] (the report's `goal_reward_reduction_rate` ρ, 0 < ρ ≤ 1): with
//!   n = d(q₀) (the report's number of colours, for its sequence formulas), pay
//!   s = round(R·ρ/n, 2) for each step of progress, i.e. each time d reaches a new minimum
//!   in the episode (s·k for k levels at once), and on acceptance also s·(1−ρ)·n instead of
//!   R. As the report's project did, this pays R·ρ·(2−ρ) in total (438.75 for R = 500,
//!   ρ = 0.65), which equals R only for ρ = 1, although the report says the total is
//!   unchanged. It is not potential-based, so it may change the optimal policy.
//! - [`Shaping::Potential`] (Ng, Harada and Russell, ICML 1999): pay R on acceptance plus
//!   F = γ·Φ(q') − Φ(q) on every step, with Φ(q) = −k·d(q) (k = `scale`, by default R/n).
//!   Φ is taken as 0 in every *terminal* state (acceptance of all goals, a terminating sink,
//!   or inner termination), which keeps optimal policies unchanged in episodic tasks (Grzes,
//!   AAMAS 2017). The price of that convention: entering a terminating sink from state q
//!   pays +k·d(q), so a shaped return never punishes failure; the goal reward must. A sink
//!   that does not terminate gets Φ = −k·(d_max + 1). γ must be the learner's discount.
//!
//! ## Counterfactual experience
//! With counterfactuals on, each step's `info.counterfactuals` lists, for every joint
//! automaton state that is not already terminal, the successor states, the reward and the
//! termination had the automata been there (the environment's reward and features are those
//! of the real step). Counterfactual rewards use the Markov form of the report shaping (the
//! progress minimum taken as d(q)). This is the experience counterfactual reasoning for
//! reward machines (CRM) learns from; it costs one entry per joint state per step.
//!
//! ## Example
//! ```
//! use navrl_env::{Action, Env};
//! use navrl_env::sapientino::{CommandSet, Sapientino, SapientinoConfig};
//! use navrl_env::wrappers::{TemporalGoal, TemporalGoalConfig, TimeLimit};
//! let cfg = SapientinoConfig::default().with_map("report-map1").with_commands(CommandSet::Grid);
//! let env = Sapientino::new(&cfg).unwrap();
//! let goals = TemporalGoalConfig::single("<!red*; red; !yellow*; yellow>end");
//! let mut env = TimeLimit::new(TemporalGoal::from_config(env, &goals, "map report-map1").unwrap(), 400);
//! // Four states: waiting for red, waiting for yellow, accepted, and the sink after acceptance.
//! assert_eq!(env.observation_space().automata, vec![4]);
//! env.reset(Some(0));
//! // down, down, beep (red at (0, 2)); down, right × 4, beep (yellow at (4, 3))
//! let mut last = None;
//! for a in [3, 3, 4, 3, 2, 2, 2, 2, 4] {
//!     last = Some(env.step(&Action::Discrete(a)));
//! }
//! let last = last.unwrap();
//! assert_eq!((last.reward, last.terminated, last.info.success), (500.0, true, Some(true)));
//! assert!(env.inner().goals()[0].automaton.is_accepting(last.obs.automata[0]));
//!
//! // A colour the map does not have is an error, not a panic.
//! let env = Sapientino::new(&cfg).unwrap();
//! let bad = TemporalGoalConfig::single("<!green*; green>end");
//! let err = TemporalGoal::from_config(env, &bad, "map report-map1").unwrap_err();
//! assert_eq!(err.to_string(), "goal 1 (`<!green*; green>end`): formula names `green`, \
//!     but map report-map1 has only red, yellow");
//! ```
//!
//! ## Cost
//! Construction compiles each formula (see `navrl-logic` for its limits) and builds a dense
//! table `states × letters`, letters being ∅ and one per atom for [`LabelAlphabet::AtMostOne`]
//! environments, and every subset of the formula's atoms (at most 16 atoms) otherwise. A step
//! is one table look-up per goal and one push onto the observation's automata vector: no
//! other allocation unless counterfactuals are on.

use crate::env::Counterfactual;
use crate::{Action, Env, Info, LabelAlphabet, Labels, Obs, ObsSpace, Space, Step};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// A DFA state index.
pub type StateId = u32;

/// The largest number of atoms for environments whose labels are arbitrary subsets.
pub const MAX_SUBSET_ATOMS: usize = 16;

/// How environment labels pick a table column.
#[derive(Clone, Debug)]
enum Columns {
    /// Column 0 is ∅; `col_of_prop[p]` is 1 + the atom index of proposition `p`, or 0 if the
    /// formula does not mention it.
    AtMostOne { col_of_prop: Vec<u32> },
    /// Column = bit set over the atoms; `prop_of_atom[k]` is atom k's proposition index.
    Subsets { prop_of_atom: Vec<usize> },
}

/// A goal's DFA as a dense transition table over the letters the environment can produce,
/// with acceptance, sinks and distances to acceptance precomputed.
#[derive(Clone, Debug)]
pub struct GoalAutomaton {
    atoms: Vec<String>,
    num_states: usize,
    initial: StateId,
    n_cols: usize,
    /// `table[q * n_cols + col]`: the successor of `q` on letter `col`.
    table: Vec<StateId>,
    accepting: Vec<bool>,
    distance: Vec<Option<u32>>,
    columns: Columns,
}

impl GoalAutomaton {
    /// Builds the table of a DFA given by its transition function. `atoms` are the
    /// DFA's proposition names; `step(q, letter)` returns the successor of `q` when exactly
    /// the atoms with indices in `letter` are true. Every atom must be one of
    /// `propositions` (the environment's); the letters enumerated are those `alphabet`
    /// allows. `describe` names the environment in errors (e.g. "map report-map1").
    pub fn from_fn(
        atoms: Vec<String>,
        num_states: usize,
        initial: StateId,
        accepting: &[bool],
        mut step: impl FnMut(StateId, &[usize]) -> StateId,
        propositions: &[String],
        alphabet: &LabelAlphabet,
        describe: &str,
    ) -> Result<Self, GoalErrorKind> {
        assert_eq!(accepting.len(), num_states, "one acceptance flag per state");
        assert!(
            (initial as usize) < num_states,
            "initial state out of range"
        );
        let mut prop_of_atom = Vec::with_capacity(atoms.len());
        for a in &atoms {
            match propositions.iter().position(|p| p == a) {
                Some(i) => prop_of_atom.push(i),
                None => {
                    return Err(GoalErrorKind::UnknownAtom {
                        atom: a.clone(),
                        environment: describe.to_string(),
                        available: propositions.to_vec(),
                    });
                }
            }
        }
        let (columns, letters): (Columns, Vec<Vec<usize>>) = match alphabet {
            LabelAlphabet::AtMostOne => {
                let mut col_of_prop = vec![0; propositions.len()];
                for (k, &p) in prop_of_atom.iter().enumerate() {
                    col_of_prop[p] = k as u32 + 1;
                }
                let letters = std::iter::once(Vec::new())
                    .chain((0..atoms.len()).map(|k| vec![k]))
                    .collect();
                (Columns::AtMostOne { col_of_prop }, letters)
            }
            LabelAlphabet::Any | LabelAlphabet::Explicit(_) => {
                if atoms.len() > MAX_SUBSET_ATOMS {
                    return Err(GoalErrorKind::TooManyAtoms(atoms.len()));
                }
                let letters = (0..1usize << atoms.len())
                    .map(|bits| (0..atoms.len()).filter(|k| bits >> k & 1 == 1).collect())
                    .collect();
                (Columns::Subsets { prop_of_atom }, letters)
            }
        };
        let n_cols = letters.len();
        let mut table = Vec::with_capacity(num_states * n_cols);
        for q in 0..num_states as StateId {
            for letter in &letters {
                let next = step(q, letter);
                assert!((next as usize) < num_states, "successor state out of range");
                table.push(next);
            }
        }
        // The letters the environment can really produce: for an explicit alphabet, only the
        // columns of its label sets (a distance over impossible letters, such as two
        // disjoint regions at once, would understate how far acceptance is).
        let possible: Vec<bool> = match (alphabet, &columns) {
            (LabelAlphabet::Explicit(sets), Columns::Subsets { prop_of_atom }) => {
                let mut ok = vec![false; n_cols];
                for l in sets {
                    let col = prop_of_atom
                        .iter()
                        .enumerate()
                        .fold(0, |acc, (k, &p)| acc | usize::from(l.contains(p)) << k);
                    ok[col] = true;
                }
                ok
            }
            _ => vec![true; n_cols],
        };
        // Distances to acceptance: breadth-first search backwards from the accepting states.
        let mut preds: Vec<Vec<StateId>> = vec![Vec::new(); num_states];
        for (i, &next) in table.iter().enumerate() {
            if possible[i % n_cols] {
                preds[next as usize].push((i / n_cols) as StateId);
            }
        }
        let mut distance = vec![None; num_states];
        let mut queue = VecDeque::new();
        for (q, &acc) in accepting.iter().enumerate() {
            if acc {
                distance[q] = Some(0);
                queue.push_back(q);
            }
        }
        while let Some(q) = queue.pop_front() {
            let d = distance[q].unwrap_or(0) + 1;
            for &p in &preds[q] {
                if distance[p as usize].is_none() {
                    distance[p as usize] = Some(d);
                    queue.push_back(p as usize);
                }
            }
        }
        Ok(Self {
            atoms,
            num_states,
            initial,
            n_cols,
            table,
            accepting: accepting.to_vec(),
            distance,
            columns,
        })
    }

    /// Compiles `formula` with navrl-logic against the environment's propositions and label
    /// alphabet, and builds its table. `max_states` bounds the construction; `describe`
    /// names the environment in errors (e.g. "map report-map1").
    ///
    /// ```
    /// use navrl_env::{LabelAlphabet, Labels};
    /// use navrl_env::wrappers::temporal_goal::{GoalAutomaton, GoalLogic};
    /// let props = ["red".to_string(), "yellow".to_string()];
    /// let a = GoalAutomaton::compile("<!red*; red; !yellow*; yellow>end", GoalLogic::Ldlf,
    ///     &props, &LabelAlphabet::AtMostOne, 100_000, "map report-map1").unwrap();
    /// assert_eq!(a.distance_to_accept(a.initial()), Some(2));
    /// let err = GoalAutomaton::compile("<!red*; green>end", GoalLogic::Ldlf,
    ///     &props, &LabelAlphabet::AtMostOne, 100_000, "map report-map1").unwrap_err();
    /// assert_eq!(err.to_string(), "formula names `green`, but map report-map1 has only red, yellow");
    /// ```
    pub fn compile(
        formula: &str,
        logic: GoalLogic,
        propositions: &[String],
        alphabet: &LabelAlphabet,
        max_states: usize,
        describe: &str,
    ) -> Result<Self, GoalErrorKind> {
        let logic = match logic {
            GoalLogic::Ldlf => navrl_logic::Logic::Ldlf,
            GoalLogic::Ltlf => navrl_logic::Logic::Ltlf,
        };
        let config = navrl_logic::Config::new(logic).max_states(max_states);
        // Parse first so that an unknown atom is reported before any construction work.
        let parsed = config
            .parse(formula)
            .map_err(|e| GoalErrorKind::Compile(Box::new(e)))?;
        for atom in parsed.atoms() {
            if !propositions.contains(atom) {
                return Err(GoalErrorKind::UnknownAtom {
                    atom: atom.clone(),
                    environment: describe.to_string(),
                    available: propositions.to_vec(),
                });
            }
        }
        let logic_alphabet = match alphabet {
            LabelAlphabet::AtMostOne => navrl_logic::Alphabet::AtMostOne,
            // Explicit label sets may name propositions outside the formula; the dense table
            // over the formula's own atoms covers them (they read as absent), so compile over
            // all letters.
            LabelAlphabet::Any | LabelAlphabet::Explicit(_) => navrl_logic::Alphabet::All,
        };
        let dfa = config
            .alphabet(logic_alphabet)
            .compile(formula)
            .map_err(|e| GoalErrorKind::Compile(Box::new(e)))?;
        let accepting: Vec<bool> = (0..dfa.num_states() as StateId)
            .map(|q| dfa.is_accepting(q))
            .collect();
        Self::from_fn(
            dfa.atoms().to_vec(),
            dfa.num_states(),
            dfa.initial(),
            &accepting,
            |q, letter| dfa.step(q, &navrl_logic::Letter::from_indices(letter)),
            propositions,
            alphabet,
            describe,
        )
    }

    /// The automaton of the LDLf sequence `<!c1*; c1; !c2*; c2; …; !cn*; cn>end` (beep the
    /// colours in order, other letters in between allowed), built directly: state i < n
    /// waits for c(i+1), state n accepts, and any letter after acceptance leads to the sink
    /// n + 1. This is the minimal DFA navrl-logic compiles for the report's formulas, and
    /// needs no formula compiler.
    ///
    /// ```
    /// use navrl_env::{LabelAlphabet, Labels};
    /// use navrl_env::wrappers::GoalAutomaton;
    /// let props = ["red".to_string(), "yellow".to_string()];
    /// let a = GoalAutomaton::sequence(&["red", "yellow"], &props, &LabelAlphabet::AtMostOne, "env")
    ///     .unwrap();
    /// assert_eq!(a.num_states(), 4);
    /// assert_eq!(a.distance_to_accept(a.initial()), Some(2));
    /// let q = a.step(a.step(a.initial(), Labels::single(0)), Labels::single(1));
    /// assert!(a.is_accepting(q));
    /// assert!(a.is_sink(a.step(q, Labels::EMPTY)));
    /// ```
    pub fn sequence(
        sequence: &[&str],
        propositions: &[String],
        alphabet: &LabelAlphabet,
        describe: &str,
    ) -> Result<Self, GoalErrorKind> {
        let mut atoms: Vec<String> = Vec::new();
        for c in sequence {
            if !atoms.iter().any(|a| a == c) {
                atoms.push((*c).to_string());
            }
        }
        let want: Vec<usize> = sequence
            .iter()
            .map(|c| atoms.iter().position(|a| a == c).unwrap_or(0))
            .collect();
        let n = sequence.len();
        let mut accepting = vec![false; n + 2];
        accepting[n] = true;
        let step = |q: StateId, letter: &[usize]| -> StateId {
            let q = q as usize;
            if q >= n {
                (n + 1) as StateId
            } else if letter.contains(&want[q]) {
                (q + 1) as StateId
            } else {
                q as StateId
            }
        };
        Self::from_fn(
            atoms,
            n + 2,
            0,
            &accepting,
            step,
            propositions,
            alphabet,
            describe,
        )
    }

    /// The formula's atoms (proposition names), in DFA order.
    pub fn atoms(&self) -> &[String] {
        &self.atoms
    }

    /// Number of DFA states.
    pub fn num_states(&self) -> usize {
        self.num_states
    }

    /// The initial state.
    pub fn initial(&self) -> StateId {
        self.initial
    }

    /// Whether `q` accepts.
    pub fn is_accepting(&self, q: StateId) -> bool {
        self.accepting[q as usize]
    }

    /// Whether no accepting state can be reached from `q` on the environment's labels.
    pub fn is_sink(&self, q: StateId) -> bool {
        self.distance[q as usize].is_none()
    }

    /// The fewest environment letters leading from `q` to acceptance (`None` for sinks).
    pub fn distance_to_accept(&self, q: StateId) -> Option<u32> {
        self.distance[q as usize]
    }

    /// The successor of `q` on the environment labels `labels`.
    #[inline]
    pub fn step(&self, q: StateId, labels: Labels) -> StateId {
        let col = match &self.columns {
            Columns::AtMostOne { col_of_prop } => {
                if labels.is_empty() {
                    0
                } else {
                    // An AtMostOne environment sets one bit; take the lowest if it sets more.
                    col_of_prop
                        .get(labels.0.trailing_zeros() as usize)
                        .map_or(0, |&c| c as usize)
                }
            }
            Columns::Subsets { prop_of_atom } => prop_of_atom
                .iter()
                .enumerate()
                .fold(0, |acc, (k, &p)| acc | usize::from(labels.contains(p)) << k),
        };
        self.table[q as usize * self.n_cols + col]
    }
}

/// A reward-shaping scheme for one goal (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shaping {
    /// Only the goal reward, on acceptance.
    None,
    /// The report's scheme, with its `goal_reward_reduction_rate` in (0, 1].
    Report {
        /// ρ, the share of the reward paid at progress steps.
        rate: f64,
    },
    /// Potential-based shaping with Φ(q) = −scale·d(q).
    Potential {
        /// The learner's discount γ.
        discount: f64,
        /// k in Φ(q) = −k·d(q).
        scale: f64,
    },
}

/// One temporal goal: an automaton, its reward, and how to shape and stop.
#[derive(Clone, Debug)]
pub struct Goal {
    /// A name for logs (by default the formula).
    pub name: String,
    /// The goal's DFA.
    pub automaton: GoalAutomaton,
    /// Paid when the DFA accepts.
    pub reward: f64,
    /// Reward shaping.
    pub shaping: Shaping,
    /// End the episode (unsuccessfully) when the DFA enters a sink.
    pub terminate_on_sink: bool,
}

impl Goal {
    /// A goal paying `reward` on acceptance, without shaping, ending episodes on sinks.
    pub fn new(name: impl Into<String>, automaton: GoalAutomaton, reward: f64) -> Self {
        Self {
            name: name.into(),
            automaton,
            reward,
            shaping: Shaping::None,
            terminate_on_sink: true,
        }
    }

    /// This goal with another shaping.
    pub fn with_shaping(mut self, shaping: Shaping) -> Self {
        self.shaping = shaping;
        self
    }

    /// This goal with sink termination on or off.
    pub fn with_terminate_on_sink(mut self, on: bool) -> Self {
        self.terminate_on_sink = on;
        self
    }
}

/// Per-goal numbers fixed at construction.
#[derive(Clone, Debug)]
struct Prepared {
    /// Report shaping: the share s and the acceptance bonus s·(1−ρ)·n.
    share: f64,
    bonus: f64,
    /// Potential shaping: Φ of each state (for non-terminal use).
    potential: Vec<f64>,
    discount: f64,
}

/// Why a temporal goal could not be set up.
#[derive(Debug, thiserror::Error)]
#[error("goal {index} (`{formula}`): {kind}")]
pub struct GoalError {
    /// The goal's position in the list, from 1.
    pub index: usize,
    /// Its formula (or name).
    pub formula: String,
    /// What went wrong (already part of the message, so not repeated as a `source`).
    pub kind: GoalErrorKind,
}

/// The kinds of [`GoalError`].
#[derive(Debug, thiserror::Error)]
pub enum GoalErrorKind {
    /// The formula does not compile.
    #[error(transparent)]
    Compile(Box<navrl_logic::Error>),
    /// The formula names a proposition the environment does not have.
    #[error(
        "formula names `{atom}`, but {environment} has only {}",
        list(available)
    )]
    UnknownAtom {
        /// The offending atom.
        atom: String,
        /// The environment, as described by the caller (e.g. "map report-map1").
        environment: String,
        /// The environment's propositions.
        available: Vec<String>,
    },
    /// Too many atoms for a dense table over label subsets.
    #[error(
        "the formula has {0} atoms; at most {MAX_SUBSET_ATOMS} are supported for environments \
         whose labels are arbitrary subsets"
    )]
    TooManyAtoms(usize),
    /// No accepting state can be reached on the environment's labels.
    #[error("the formula can never be satisfied by this environment's labels")]
    Unsatisfiable,
    /// A goal parameter is out of range.
    #[error("`{field}`: {message}")]
    Parameter {
        /// The config field.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "no propositions".into()
    } else {
        names.join(", ")
    }
}

/// Which temporal logic a goal's formula is written in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GoalLogic {
    /// Linear Dynamic Logic on finite traces (the report's `<!red*; red>end`).
    #[default]
    Ldlf,
    /// Linear Temporal Logic on finite traces (`F(red & X F yellow)`).
    Ltlf,
}

/// Which reward shaping a goal uses (see the [module docs](self)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapingKind {
    /// The goal reward only, on acceptance.
    #[default]
    None,
    /// The report's `goal_reward_reduction_rate` scheme (uses `reduction_rate`).
    Report,
    /// Potential-based shaping from the distance to acceptance (uses `discount` and
    /// `potential_scale`).
    Potential,
}

/// One goal as the runner's config holds it (TOML: a `[[goals]]` table).
///
/// ```
/// # use navrl_env::wrappers::temporal_goal::{GoalConfig, ShapingKind};
/// let g: GoalConfig = toml::from_str(r#"
///     formula = "<!red*; red; !yellow*; yellow>end"
///     shaping = "report"
///     reduction_rate = 0.65
/// "#).unwrap();
/// assert_eq!((g.reward, g.shaping), (500.0, ShapingKind::Report));
/// assert!(toml::from_str::<GoalConfig>("formula = \"x\"\nrewrd = 1.0").is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalConfig {
    /// The formula over the environment's propositions (required).
    pub formula: String,
    /// A name for logs. Default: the formula.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The formula's logic, `"ldlf"` or `"ltlf"`. Default `"ldlf"`.
    #[serde(default)]
    pub logic: GoalLogic,
    /// Paid when the formula is satisfied (the report's `tg_reward`). Default 500.
    #[serde(default = "default_reward")]
    pub reward: f64,
    /// `"none"`, `"report"` or `"potential"`. Default `"none"`.
    #[serde(default)]
    pub shaping: ShapingKind,
    /// The report's `goal_reward_reduction_rate` ρ in (0, 1], for `shaping = "report"`.
    /// Default 1.
    #[serde(default = "default_rate")]
    pub reduction_rate: f64,
    /// The discount γ of potential shaping; set it to the learner's. Default 0.99.
    #[serde(default = "default_discount")]
    pub discount: f64,
    /// k in Φ(q) = −k·d(q), for `shaping = "potential"`. Default: reward / d(q₀).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub potential_scale: Option<f64>,
    /// End the episode when the DFA enters a state from which it can never accept.
    /// Default true.
    #[serde(default = "default_true")]
    pub terminate_on_sink: bool,
}

fn default_reward() -> f64 {
    500.0
}
fn default_rate() -> f64 {
    1.0
}
fn default_discount() -> f64 {
    0.99
}
fn default_true() -> bool {
    true
}
fn default_max_states() -> usize {
    100_000
}

impl GoalConfig {
    /// A goal for `formula` with every other field at its default.
    pub fn new(formula: impl Into<String>) -> Self {
        Self {
            formula: formula.into(),
            name: None,
            logic: GoalLogic::Ldlf,
            reward: default_reward(),
            shaping: ShapingKind::None,
            reduction_rate: default_rate(),
            discount: default_discount(),
            potential_scale: None,
            terminate_on_sink: true,
        }
    }

    /// Turns this config into a [`Goal`] over an already built automaton.
    pub fn goal(&self, automaton: GoalAutomaton) -> Goal {
        let n = automaton
            .distance_to_accept(automaton.initial())
            .unwrap_or(1)
            .max(1);
        let shaping = match self.shaping {
            ShapingKind::None => Shaping::None,
            ShapingKind::Report => Shaping::Report {
                rate: self.reduction_rate,
            },
            ShapingKind::Potential => Shaping::Potential {
                discount: self.discount,
                scale: self.potential_scale.unwrap_or(self.reward / f64::from(n)),
            },
        };
        Goal {
            name: self.name.clone().unwrap_or_else(|| self.formula.clone()),
            automaton,
            reward: self.reward,
            shaping,
            terminate_on_sink: self.terminate_on_sink,
        }
    }
}

/// The temporal goals of a run, as the runner's config holds them.
///
/// ```
/// # use navrl_env::wrappers::temporal_goal::TemporalGoalConfig;
/// let c: TemporalGoalConfig = toml::from_str(r#"
///     counterfactuals = true
///     [[goals]]
///     formula = "<!red*; red>end"
///     [[goals]]
///     formula = "<!blue*; blue>end"
///     reward = 10.0
/// "#).unwrap();
/// assert_eq!(c.goals.len(), 2);
/// assert_eq!(c.max_states, 100_000);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemporalGoalConfig {
    /// The goals, in observation order (at least one).
    pub goals: Vec<GoalConfig>,
    /// Fill `info.counterfactuals` on every step (for CRM). Default false.
    #[serde(default)]
    pub counterfactuals: bool,
    /// The most DFA states a formula may compile to before it is rejected. Default 100000.
    #[serde(default = "default_max_states")]
    pub max_states: usize,
}

impl TemporalGoalConfig {
    /// One goal for `formula`, defaults elsewhere.
    pub fn single(formula: impl Into<String>) -> Self {
        Self {
            goals: vec![GoalConfig::new(formula)],
            counterfactuals: false,
            max_states: default_max_states(),
        }
    }
}

/// The product of an environment with temporal goals (see the [module docs](self)).
#[derive(Clone, Debug)]
pub struct TemporalGoal<E> {
    inner: E,
    goals: Vec<Goal>,
    prepared: Vec<Prepared>,
    states: Vec<StateId>,
    /// Report shaping: the lowest distance to acceptance reached so far, per goal.
    best: Vec<u32>,
    /// Scratch for the successor states during a step, so that the step does not allocate.
    next: Vec<StateId>,
    counterfactuals: bool,
}

impl<E: Env> TemporalGoal<E> {
    /// Wraps `inner` with `goals` (at least one), whose automata must have been built against
    /// `inner`'s propositions and label alphabet.
    pub fn new(inner: E, goals: Vec<Goal>) -> Result<Self, GoalError> {
        assert!(!goals.is_empty(), "TemporalGoal needs at least one goal");
        let mut prepared = Vec::with_capacity(goals.len());
        for (i, g) in goals.iter().enumerate() {
            let err = |kind| GoalError {
                index: i + 1,
                formula: g.name.clone(),
                kind,
            };
            let a = &g.automaton;
            let Some(n) = a.distance_to_accept(a.initial()) else {
                return Err(err(GoalErrorKind::Unsatisfiable));
            };
            if !g.reward.is_finite() {
                return Err(err(GoalErrorKind::Parameter {
                    field: "reward",
                    message: format!("{} is not finite", g.reward),
                }));
            }
            let mut p = Prepared {
                share: 0.0,
                bonus: 0.0,
                potential: vec![0.0; a.num_states()],
                discount: 1.0,
            };
            match g.shaping {
                Shaping::None => {}
                Shaping::Report { rate } => {
                    if !(rate > 0.0 && rate <= 1.0) {
                        return Err(err(GoalErrorKind::Parameter {
                            field: "reduction_rate",
                            message: format!("{rate} is not in (0, 1]"),
                        }));
                    }
                    let n = f64::from(n.max(1));
                    p.share = (g.reward * rate / n * 100.0).round() / 100.0;
                    p.bonus = p.share * (1.0 - rate) * n;
                }
                Shaping::Potential { discount, scale } => {
                    if !(0.0..=1.0).contains(&discount) {
                        return Err(err(GoalErrorKind::Parameter {
                            field: "discount",
                            message: format!("{discount} is not in [0, 1]"),
                        }));
                    }
                    if !scale.is_finite() {
                        return Err(err(GoalErrorKind::Parameter {
                            field: "potential_scale",
                            message: format!("{scale} is not finite"),
                        }));
                    }
                    let d_max = (0..a.num_states() as StateId)
                        .filter_map(|q| a.distance_to_accept(q))
                        .max()
                        .unwrap_or(0);
                    p.discount = discount;
                    for q in 0..a.num_states() as StateId {
                        let d = a.distance_to_accept(q).unwrap_or(d_max + 1);
                        p.potential[q as usize] = -scale * f64::from(d);
                    }
                }
            }
            prepared.push(p);
        }
        let states = goals.iter().map(|g| g.automaton.initial()).collect();
        let best = goals
            .iter()
            .map(|g| {
                g.automaton
                    .distance_to_accept(g.automaton.initial())
                    .unwrap_or(0)
            })
            .collect();
        Ok(Self {
            inner,
            next: vec![0; goals.len()],
            goals,
            prepared,
            states,
            best,
            counterfactuals: false,
        })
    }

    /// Compiles the goals of `config` against `inner`'s propositions and label alphabet and
    /// wraps it. `describe` names the environment in errors, e.g. "map report-map1" gives
    /// "goal 1 (`<!green*; green>end`): formula names `green`, but map report-map1 has only
    /// red, yellow".
    pub fn from_config(
        inner: E,
        config: &TemporalGoalConfig,
        describe: &str,
    ) -> Result<Self, GoalError> {
        if config.goals.is_empty() {
            return Err(GoalError {
                index: 0,
                formula: String::new(),
                kind: GoalErrorKind::Parameter {
                    field: "goals",
                    message: "at least one goal is needed".into(),
                },
            });
        }
        let props = inner.propositions();
        let alphabet = inner.label_alphabet();
        let mut goals = Vec::with_capacity(config.goals.len());
        for (i, g) in config.goals.iter().enumerate() {
            let automaton = GoalAutomaton::compile(
                &g.formula,
                g.logic,
                &props,
                &alphabet,
                config.max_states,
                describe,
            )
            .map_err(|kind| GoalError {
                index: i + 1,
                formula: g.formula.clone(),
                kind,
            })?;
            goals.push(g.goal(automaton));
        }
        let mut tg = Self::new(inner, goals)?;
        tg.counterfactuals = config.counterfactuals;
        Ok(tg)
    }

    /// Turns counterfactual experience in `info.counterfactuals` on or off (off by default).
    pub fn with_counterfactuals(mut self, on: bool) -> Self {
        self.counterfactuals = on;
        self
    }

    /// The goals.
    pub fn goals(&self) -> &[Goal] {
        &self.goals
    }

    /// The current automaton state of each goal.
    pub fn states(&self) -> &[StateId] {
        &self.states
    }

    /// Puts every goal in its initial state and adds the automaton states to a fresh
    /// episode's first observation.
    fn start(&mut self, mut obs: Obs, mut info: Info) -> (Obs, Info) {
        for (g, goal) in self.goals.iter().enumerate() {
            let a = &goal.automaton;
            self.states[g] = a.initial();
            self.best[g] = a.distance_to_accept(a.initial()).unwrap_or(0);
        }
        obs.automata.extend_from_slice(&self.states);
        let (all, _) = self.joint_terminal(&self.states);
        info.success = Some(all);
        (obs, info)
    }

    /// The wrapped environment.
    pub fn inner(&self) -> &E {
        &self.inner
    }

    /// The wrapped environment, mutably.
    pub fn inner_mut(&mut self) -> &mut E {
        &mut self.inner
    }

    /// Unwraps the environment.
    pub fn into_inner(self) -> E {
        self.inner
    }

    /// One goal's transition from `q` on `labels`: the successor and the goal's reward
    /// before potential shaping. `best` is the report shaping's progress minimum (updated).
    #[inline]
    fn goal_step(&self, g: usize, q: StateId, labels: Labels, best: &mut u32) -> (StateId, f64) {
        let goal = &self.goals[g];
        let a = &goal.automaton;
        if a.is_accepting(q) {
            return (q, 0.0);
        }
        let next = a.step(q, labels);
        let mut r = 0.0;
        if let Shaping::Report { .. } = goal.shaping {
            let p = &self.prepared[g];
            match a.distance_to_accept(next) {
                Some(d) if d < *best => {
                    r += p.share * f64::from(*best - d);
                    *best = d;
                }
                _ => {}
            }
            if a.is_accepting(next) {
                r += p.bonus;
            }
        } else if a.is_accepting(next) {
            r += goal.reward;
        }
        (next, r)
    }

    /// Whether the joint state `qs` is terminal by the wrapper's rules.
    #[inline]
    fn joint_terminal(&self, qs: &[StateId]) -> (bool, bool) {
        let all = self
            .goals
            .iter()
            .zip(qs)
            .all(|(g, &q)| g.automaton.is_accepting(q));
        let sunk = self
            .goals
            .iter()
            .zip(qs)
            .any(|(g, &q)| g.terminate_on_sink && g.automaton.is_sink(q));
        (all, sunk)
    }

    #[inline]
    fn potential_term(&self, g: usize, q: StateId, next: StateId, terminal: bool) -> f64 {
        if let Shaping::Potential { .. } = self.goals[g].shaping {
            let p = &self.prepared[g];
            let phi_next = if terminal {
                0.0
            } else {
                p.potential[next as usize]
            };
            p.discount * phi_next - p.potential[q as usize]
        } else {
            0.0
        }
    }

    fn counterfactuals_for(
        &self,
        labels: Labels,
        env_reward: f64,
        env_term: bool,
    ) -> Vec<Counterfactual> {
        let sizes: Vec<usize> = self
            .goals
            .iter()
            .map(|g| g.automaton.num_states())
            .collect();
        let total: usize = sizes.iter().product();
        let mut out = Vec::new();
        let mut qs = vec![0 as StateId; sizes.len()];
        for joint in 0..total {
            // Mixed radix, first goal most significant (as ObsSpace::joint_automaton_index).
            let mut rest = joint;
            for (k, n) in sizes.iter().enumerate().rev() {
                qs[k] = (rest % n) as StateId;
                rest /= n;
            }
            let (all, sunk) = self.joint_terminal(&qs);
            if all || sunk {
                continue;
            }
            let mut next = Vec::with_capacity(qs.len());
            let mut reward = env_reward;
            for (g, &q) in qs.iter().enumerate() {
                let mut best = self.goals[g]
                    .automaton
                    .distance_to_accept(q)
                    .unwrap_or(u32::MAX);
                let (n, r) = self.goal_step(g, q, labels, &mut best);
                next.push(n);
                reward += r;
            }
            let (all, sunk) = self.joint_terminal(&next);
            let terminated = env_term || all || sunk;
            for (g, &q) in qs.iter().enumerate() {
                reward += self.potential_term(g, q, next[g], terminated);
            }
            out.push(Counterfactual {
                automata: qs.clone(),
                next_automata: next,
                reward,
                terminated,
            });
        }
        out
    }
}

impl<E: Env> Env for TemporalGoal<E> {
    fn observation_space(&self) -> ObsSpace {
        let mut space = self.inner.observation_space();
        space
            .automata
            .extend(self.goals.iter().map(|g| g.automaton.num_states()));
        space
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

    fn scene(&self) -> Option<crate::replay::Scene> {
        self.inner.scene()
    }

    fn snapshot(&self) -> Option<crate::replay::Snapshot> {
        self.inner.snapshot()
    }

    fn reset(&mut self, seed: Option<u64>) -> (Obs, Info) {
        let (obs, info) = self.inner.reset(seed);
        self.start(obs, info)
    }

    fn stored_episodes(&self) -> usize {
        self.inner.stored_episodes()
    }

    fn reset_episode(&mut self, index: usize, seed: u64) -> (Obs, Info) {
        let (obs, info) = self.inner.reset_episode(index, seed);
        self.start(obs, info)
    }

    #[inline]
    fn step(&mut self, action: &Action) -> Step {
        let mut step = self.inner.step(action);
        let labels = step.info.labels;
        if self.counterfactuals {
            step.info.counterfactuals =
                self.counterfactuals_for(labels, step.reward, step.terminated);
        }
        let mut reward = step.reward;
        let mut all = true;
        let mut sunk = false;
        // Advance each goal into `next`; `self.states` keeps the old states until the
        // potential terms (which need both, and the termination) are added.
        for g in 0..self.goals.len() {
            let mut best = self.best[g];
            let (next, r) = self.goal_step(g, self.states[g], labels, &mut best);
            self.best[g] = best;
            reward += r;
            let a = &self.goals[g].automaton;
            all &= a.is_accepting(next);
            sunk |= self.goals[g].terminate_on_sink && a.is_sink(next);
            self.next[g] = next;
        }
        let terminated = step.terminated || all || sunk;
        for g in 0..self.goals.len() {
            reward += self.potential_term(g, self.states[g], self.next[g], terminated);
            self.states[g] = self.next[g];
        }
        let automata = &mut step.obs.automata;
        automata.reserve_exact(self.states.len());
        for &q in &self.states {
            automata.push(q);
        }
        step.reward = reward;
        step.terminated = terminated;
        step.info.success = Some(all);
        step
    }
}
