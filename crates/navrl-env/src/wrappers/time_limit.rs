//! [`TimeLimit`]: truncate episodes after a number of steps.

use crate::{Action, Env, Info, Obs, ObsSpace, Space, Step};

/// Ends an episode with `truncated = true` once `max_steps` steps have been taken.
///
/// This is the only wrapper that truncates. If the inner environment terminates on the very
/// step the limit is reached, the step is reported as terminated *and* truncated, as
/// Gymnasium does; learners must treat it as terminal.
#[derive(Debug, Clone)]
pub struct TimeLimit<E> {
    inner: E,
    max_steps: usize,
    elapsed: usize,
}

impl<E: Env> TimeLimit<E> {
    /// Wraps `inner` with a limit of `max_steps` steps per episode (`max_steps > 0`).
    pub fn new(inner: E, max_steps: usize) -> Self {
        assert!(max_steps > 0, "TimeLimit needs max_steps > 0");
        Self {
            inner,
            max_steps,
            elapsed: 0,
        }
    }

    /// Steps taken in the current episode.
    pub fn elapsed(&self) -> usize {
        self.elapsed
    }

    /// The step limit.
    pub fn max_steps(&self) -> usize {
        self.max_steps
    }

    /// The wrapped environment.
    pub fn inner(&self) -> &E {
        &self.inner
    }

    /// The wrapped environment, mutably.
    pub fn inner_mut(&mut self) -> &mut E {
        &mut self.inner
    }
}

impl<E: Env> Env for TimeLimit<E> {
    fn observation_space(&self) -> ObsSpace {
        self.inner.observation_space()
    }

    fn action_space(&self) -> Space {
        self.inner.action_space()
    }

    fn propositions(&self) -> Vec<String> {
        self.inner.propositions()
    }

    fn label_alphabet(&self) -> crate::env::LabelAlphabet {
        self.inner.label_alphabet()
    }

    fn scene(&self) -> Option<crate::replay::Scene> {
        self.inner.scene()
    }

    fn snapshot(&self) -> Option<crate::replay::Snapshot> {
        self.inner.snapshot()
    }

    fn reset(&mut self, seed: Option<u64>) -> (Obs, Info) {
        self.elapsed = 0;
        self.inner.reset(seed)
    }

    fn stored_episodes(&self) -> usize {
        self.inner.stored_episodes()
    }

    fn reset_episode(&mut self, index: usize, seed: u64) -> (Obs, Info) {
        self.elapsed = 0;
        self.inner.reset_episode(index, seed)
    }

    fn step(&mut self, action: &Action) -> Step {
        let mut step = self.inner.step(action);
        self.elapsed += 1;
        if self.elapsed >= self.max_steps {
            step.truncated = true;
        }
        step
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Corridor;

    #[test]
    fn truncates_at_limit_and_resets_counter() {
        let mut env = TimeLimit::new(Corridor::new(10), 3);
        env.reset(Some(0));
        assert!(!env.step(&Action::Discrete(0)).truncated);
        assert!(!env.step(&Action::Discrete(0)).truncated);
        let last = env.step(&Action::Discrete(0));
        assert!(last.truncated && !last.terminated);
        env.reset(None);
        assert_eq!(env.elapsed(), 0);
    }

    #[test]
    fn termination_on_the_last_step_is_kept() {
        let mut env = TimeLimit::new(Corridor::new(2), 2);
        env.reset(Some(0));
        env.step(&Action::Discrete(1));
        let s = env.step(&Action::Discrete(1));
        assert!(s.terminated && s.truncated);
    }
}
