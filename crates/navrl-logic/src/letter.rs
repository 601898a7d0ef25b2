//! Letters: the set of atoms true at one step of a trace.

use serde::{Deserialize, Serialize};

/// The set of atoms true at one step, as a bit set: bit `i` stands for the automaton's (or the
/// formula's) `atoms()[i]`. Any number of atoms; the first 64 are stored inline, so building and
/// reading a letter over at most 64 atoms never allocates.
///
/// ```
/// use navrl_logic::Letter;
/// let mut l = Letter::from_indices(&[0, 2]);
/// l.insert(70);
/// assert!(l.contains(2) && l.contains(70) && !l.contains(1));
/// assert_eq!(l.indices().collect::<Vec<_>>(), vec![0, 2, 70]);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Letter {
    /// Atoms 0..64.
    pub(crate) low: u64,
    /// Atoms 64.., in words of 64; never ends in a zero word.
    high: Vec<u64>,
}

impl Letter {
    /// The letter with no atom true.
    pub fn empty() -> Self {
        Self::default()
    }

    /// The letter with exactly the given atoms true.
    pub fn from_indices(indices: &[usize]) -> Self {
        let mut l = Self::empty();
        for &i in indices {
            l.insert(i);
        }
        l
    }

    /// A letter over at most 64 atoms from its bits (bit `i` = atom `i`).
    pub fn from_bits(bits: u64) -> Self {
        Self {
            low: bits,
            high: Vec::new(),
        }
    }

    /// Makes atom `i` true.
    pub fn insert(&mut self, i: usize) {
        if i < 64 {
            self.low |= 1 << i;
        } else {
            let w = (i - 64) / 64;
            if self.high.len() <= w {
                self.high.resize(w + 1, 0);
            }
            self.high[w] |= 1 << ((i - 64) % 64);
        }
    }

    /// Makes atom `i` false.
    pub fn remove(&mut self, i: usize) {
        if i < 64 {
            self.low &= !(1 << i);
        } else if let Some(w) = self.high.get_mut((i - 64) / 64) {
            *w &= !(1 << ((i - 64) % 64));
            while self.high.last() == Some(&0) {
                self.high.pop();
            }
        }
    }

    /// Whether atom `i` is true.
    #[inline]
    pub fn contains(&self, i: usize) -> bool {
        if i < 64 {
            self.low >> i & 1 == 1
        } else {
            self.high
                .get((i - 64) / 64)
                .is_some_and(|w| w >> ((i - 64) % 64) & 1 == 1)
        }
    }

    /// Whether no atom is true.
    pub fn is_empty(&self) -> bool {
        self.low == 0 && self.high.is_empty()
    }

    /// How many atoms are true.
    pub fn len(&self) -> usize {
        self.low.count_ones() as usize
            + self
                .high
                .iter()
                .map(|w| w.count_ones() as usize)
                .sum::<usize>()
    }

    /// The true atoms' indices, ascending.
    pub fn indices(&self) -> impl Iterator<Item = usize> + '_ {
        let words = std::iter::once(self.low).chain(self.high.iter().copied());
        words.enumerate().flat_map(|(w, bits)| {
            (0..64)
                .filter(move |b| bits >> b & 1 == 1)
                .map(move |b| w * 64 + b)
        })
    }
}
