//! Spaces: what an environment accepts as actions and returns as observations.
//!
//! [`Space`] is Gymnasium's `Discrete(n)` or `Box(low, high)`. An observation is always a
//! feature vector in a box plus zero or more automaton states, so [`ObsSpace`] holds the box
//! and, for each temporal goal, how many states its automaton has.

use serde::{Deserialize, Serialize};

/// A box: a vector of `f32` with per-dimension bounds (infinite bounds allowed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxSpace {
    /// Lower bound of each dimension.
    pub low: Vec<f32>,
    /// Upper bound of each dimension.
    pub high: Vec<f32>,
}

impl BoxSpace {
    /// A box with the given bounds. Panics if the lengths differ or `low > high` somewhere,
    /// which is a programming error in an environment, not bad user input.
    pub fn new(low: Vec<f32>, high: Vec<f32>) -> Self {
        assert_eq!(low.len(), high.len(), "box bounds of different lengths");
        assert!(
            low.iter().zip(&high).all(|(l, h)| l <= h),
            "box with low > high"
        );
        Self { low, high }
    }

    /// A box of `dim` dimensions, each in `[low, high]`.
    pub fn uniform(dim: usize, low: f32, high: f32) -> Self {
        Self::new(vec![low; dim], vec![high; dim])
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// Whether `x` has the right length, is finite, and lies within the bounds.
    pub fn contains(&self, x: &[f32]) -> bool {
        x.len() == self.dim()
            && x.iter()
                .zip(self.low.iter().zip(&self.high))
                .all(|(v, (l, h))| v.is_finite() && *v >= *l && *v <= *h)
    }

    /// Whether every bound is finite (needed to sample uniformly or to scale actions).
    pub fn is_bounded(&self) -> bool {
        self.low.iter().chain(&self.high).all(|v| v.is_finite())
    }
}

/// An action space.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Space {
    /// `n` actions, numbered `0..n`.
    Discrete {
        /// How many actions.
        n: usize,
    },
    /// A continuous vector.
    Box(BoxSpace),
}

impl Space {
    /// Whether `action` belongs to this space.
    pub fn contains(&self, action: &crate::Action) -> bool {
        match (self, action) {
            (Space::Discrete { n }, crate::Action::Discrete(a)) => a < n,
            (Space::Box(b), crate::Action::Continuous(x)) => b.contains(x),
            _ => false,
        }
    }

    /// Draws a uniformly random action (box spaces must be bounded).
    pub fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> crate::Action {
        match self {
            Space::Discrete { n } => crate::Action::Discrete(rng.random_range(0..*n)),
            Space::Box(b) => crate::Action::Continuous(
                b.low
                    .iter()
                    .zip(&b.high)
                    .map(|(l, h)| if l < h { rng.random_range(*l..=*h) } else { *l })
                    .collect(),
            ),
        }
    }

    /// A short human description, e.g. `Discrete(5)` or `Box(2)`.
    pub fn describe(&self) -> String {
        match self {
            Space::Discrete { n } => format!("Discrete({n})"),
            Space::Box(b) => format!("Box({})", b.dim()),
        }
    }
}

/// An observation space: a feature box plus the state count of each automaton.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObsSpace {
    /// The feature vector's space.
    pub features: BoxSpace,
    /// For each temporal goal, in order, the number of states of its automaton. Empty for an
    /// environment without temporal goals.
    pub automata: Vec<usize>,
}

impl ObsSpace {
    /// An observation space of features only.
    pub fn features(features: BoxSpace) -> Self {
        Self {
            features,
            automata: Vec::new(),
        }
    }

    /// Whether `obs` belongs to this space.
    pub fn contains(&self, obs: &crate::Obs) -> bool {
        self.features.contains(&obs.features)
            && obs.automata.len() == self.automata.len()
            && obs
                .automata
                .iter()
                .zip(&self.automata)
                .all(|(q, n)| (*q as usize) < *n)
    }

    /// The number of joint automaton states (the product of the state counts; 1 if none).
    pub fn joint_automaton_states(&self) -> usize {
        self.automata.iter().product()
    }

    /// The joint automaton state of `obs` as one index in `0..joint_automaton_states()`
    /// (mixed radix, first automaton most significant).
    pub fn joint_automaton_index(&self, obs: &crate::Obs) -> usize {
        self.joint_index(&obs.automata)
    }

    /// [`ObsSpace::joint_automaton_index`] of the automaton states `automata` alone.
    pub fn joint_index(&self, automata: &[u32]) -> usize {
        automata
            .iter()
            .zip(&self.automata)
            .fold(0, |acc, (q, n)| acc * n + *q as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Action, Obs};

    #[test]
    fn box_contains_checks_bounds_length_and_finiteness() {
        let b = BoxSpace::uniform(2, -1.0, 1.0);
        assert!(b.contains(&[0.0, 1.0]));
        assert!(!b.contains(&[0.0, 1.5]));
        assert!(!b.contains(&[0.0]));
        assert!(!b.contains(&[f32::NAN, 0.0]));
    }

    #[test]
    fn joint_index_is_mixed_radix() {
        let s = ObsSpace {
            features: BoxSpace::uniform(1, 0.0, 1.0),
            automata: vec![3, 4],
        };
        let obs = Obs {
            features: vec![0.5],
            automata: vec![2, 1],
        };
        assert!(s.contains(&obs));
        assert_eq!(s.joint_automaton_states(), 12);
        assert_eq!(s.joint_automaton_index(&obs), 9);
    }

    #[test]
    fn space_contains_matches_kind() {
        let d = Space::Discrete { n: 3 };
        assert!(d.contains(&Action::Discrete(2)));
        assert!(!d.contains(&Action::Discrete(3)));
        assert!(!d.contains(&Action::Continuous(vec![0.0])));
    }
}
