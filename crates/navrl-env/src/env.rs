//! The [`Env`] trait and the values that cross it.

use crate::space::{ObsSpace, Space};
use serde::{Deserialize, Serialize};

/// An observation: a feature vector plus the current state of each temporal goal's automaton.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Obs {
    /// Continuous (or integer-valued) features, in the environment's [`ObsSpace::features`].
    pub features: Vec<f32>,
    /// One automaton state per temporal goal, in wrapper order (empty without goals).
    pub automata: Vec<u32>,
}

impl Obs {
    /// An observation of features only.
    pub fn features(features: Vec<f32>) -> Self {
        Self {
            features,
            automata: Vec::new(),
        }
    }
}

/// An action: an index for discrete spaces, a vector for box spaces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Action {
    /// The index of a discrete action.
    Discrete(usize),
    /// A continuous action vector.
    Continuous(Vec<f32>),
}

impl Action {
    /// The discrete index, if this is a discrete action.
    pub fn as_discrete(&self) -> Option<usize> {
        match self {
            Action::Discrete(a) => Some(*a),
            Action::Continuous(_) => None,
        }
    }

    /// The continuous vector, if this is a continuous action.
    pub fn as_continuous(&self) -> Option<&[f32]> {
        match self {
            Action::Discrete(_) => None,
            Action::Continuous(v) => Some(v),
        }
    }
}

/// The atomic propositions true after a step, as a bit set over
/// [`Env::propositions`] (bit `i` set means proposition `i` holds). At most 64 propositions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Labels(pub u64);

impl Labels {
    /// No proposition true.
    pub const EMPTY: Labels = Labels(0);

    /// Only proposition `i` true.
    pub fn single(i: usize) -> Self {
        debug_assert!(i < 64);
        Labels(1 << i)
    }

    /// Whether proposition `i` is true.
    #[inline]
    pub fn contains(self, i: usize) -> bool {
        i < 64 && self.0 >> i & 1 == 1
    }

    /// Sets proposition `i`.
    #[inline]
    pub fn insert(&mut self, i: usize) {
        debug_assert!(i < 64);
        self.0 |= 1 << i;
    }

    /// Whether no proposition is true.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Indices of the true propositions, ascending.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..64).filter(move |i| self.contains(*i))
    }

    /// Names of the true propositions, given the environment's proposition list.
    pub fn names(self, propositions: &[String]) -> Vec<&str> {
        self.iter()
            .filter_map(|i| propositions.get(i).map(String::as_str))
            .collect()
    }
}

/// The label sets an environment can produce.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LabelAlphabet {
    /// Any subset of the propositions may be true at a step.
    #[default]
    Any,
    /// At most one proposition is true at a step (Sapientino beeps one colour at a time).
    AtMostOne,
    /// Exactly these label sets occur.
    Explicit(Vec<Labels>),
}

/// A planar pose, for rendering and replays: position and heading (radians,
/// counter-clockwise from +x in the environment's own frame).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
    /// Heading in radians.
    pub theta: f64,
}

/// A counterfactual outcome of the last step for one joint automaton state, produced by the
/// temporal-goal wrapper when asked (see "counterfactual reasoning" in reward machines,
/// Toro Icarte et al., JAIR 2022). The features are those of the real transition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Counterfactual {
    /// The automaton states before the step.
    pub automata: Vec<u32>,
    /// The automaton states after the step, had the automata been in `automata`.
    pub next_automata: Vec<u32>,
    /// The reward that would have been paid.
    pub reward: f64,
    /// Whether the episode would have terminated.
    pub terminated: bool,
}

/// Side information of a reset or a step. Learners must not depend on it; runners, loggers and
/// renderers may.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Info {
    /// The atomic propositions true after this step (or at reset).
    pub labels: Labels,
    /// Whether the episode's task was achieved, when the environment knows (goal reached,
    /// formula satisfied). `None` when it has no notion of success.
    pub success: Option<bool>,
    /// The agent's pose, for environments that have one.
    pub pose: Option<Pose>,
    /// Named scalar diagnostics (e.g. `"min_range"`), in a fixed order per environment.
    pub values: Vec<(String, f64)>,
    /// Counterfactual transitions, filled only by a temporal-goal wrapper asked for them.
    pub counterfactuals: Vec<Counterfactual>,
}

/// The result of [`Env::step`].
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The observation after the step (for a finished episode: the real final observation).
    pub obs: Obs,
    /// The reward for the transition.
    pub reward: f64,
    /// The MDP reached a terminal state: do not bootstrap.
    pub terminated: bool,
    /// The episode was cut from outside (a time limit): bootstrap from `obs`.
    pub truncated: bool,
    /// Side information.
    pub info: Info,
}

impl Step {
    /// Whether the episode is over, either way.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// An environment, in Gymnasium's shape.
///
/// Implementations must be deterministic given the seed passed to `reset` and the sequence
/// of actions (checked by [`crate::check::check_env`]).
pub trait Env {
    /// The space of observations.
    fn observation_space(&self) -> ObsSpace;

    /// The space of actions.
    fn action_space(&self) -> Space;

    /// Names of the atomic propositions this environment labels its steps with, indexed as
    /// in [`Labels`]. Empty by default.
    fn propositions(&self) -> Vec<String> {
        Vec::new()
    }

    /// Which label sets can occur, so that automata can be compiled against the real alphabet
    /// (smaller automata, smaller tables). [`LabelAlphabet::Any`] by default.
    fn label_alphabet(&self) -> LabelAlphabet {
        LabelAlphabet::Any
    }

    /// The static world, for replays and pictures. `None` by default.
    fn scene(&self) -> Option<crate::replay::Scene> {
        None
    }

    /// The moving parts of the world now (target, beams), for replays. Called only while
    /// recording. `None` by default.
    fn snapshot(&self) -> Option<crate::replay::Snapshot> {
        None
    }

    /// Starts a new episode. `Some(seed)` reseeds the environment's generator; `None` keeps
    /// its current state (so a sequence of resets after one seeded reset is reproducible).
    fn reset(&mut self, seed: Option<u64>) -> (Obs, Info);

    /// How many stored evaluation episodes the environment holds (a navigation map's 300
    /// start/target pairs, say); 0, the default, when evaluation episodes come from seeds.
    fn stored_episodes(&self) -> usize {
        0
    }

    /// Starts evaluation episode `index`: the stored episode `index` when
    /// `index < stored_episodes()`, with the generator (noise, moving obstacles) reseeded
    /// from `seed`; otherwise, and by default, `reset(Some(seed))`.
    fn reset_episode(&mut self, index: usize, seed: u64) -> (Obs, Info) {
        let _ = index;
        self.reset(Some(seed))
    }

    /// Applies an action. Calling `step` after a finished episode without `reset` is a
    /// logic error; environments may panic or continue.
    fn step(&mut self, action: &Action) -> Step;
}

impl<E: Env + ?Sized> Env for Box<E> {
    fn observation_space(&self) -> ObsSpace {
        (**self).observation_space()
    }
    fn action_space(&self) -> Space {
        (**self).action_space()
    }
    fn propositions(&self) -> Vec<String> {
        (**self).propositions()
    }
    fn label_alphabet(&self) -> LabelAlphabet {
        (**self).label_alphabet()
    }
    fn scene(&self) -> Option<crate::replay::Scene> {
        (**self).scene()
    }
    fn snapshot(&self) -> Option<crate::replay::Snapshot> {
        (**self).snapshot()
    }
    fn reset(&mut self, seed: Option<u64>) -> (Obs, Info) {
        (**self).reset(seed)
    }
    fn stored_episodes(&self) -> usize {
        (**self).stored_episodes()
    }
    fn reset_episode(&mut self, index: usize, seed: u64) -> (Obs, Info) {
        (**self).reset_episode(index, seed)
    }
    fn step(&mut self, action: &Action) -> Step {
        (**self).step(action)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_set_and_names() {
        let mut l = Labels::EMPTY;
        assert!(l.is_empty());
        l.insert(2);
        l.insert(0);
        assert!(l.contains(2) && !l.contains(1));
        let props = vec!["red".to_string(), "green".to_string(), "blue".to_string()];
        assert_eq!(l.names(&props), vec!["red", "blue"]);
        assert_eq!(Labels::single(1).iter().collect::<Vec<_>>(), vec![1]);
    }
}
