//! A batch of environments stepped together, with Gymnasium 1.x's autoreset rules, writing
//! into caller-owned flat buffers (the Python package hands it NumPy arrays).
//!
//! [`VectorEnv`] holds `n` environments of one kind and steps them all with one call. Results
//! go into a [`Slots`]: flat slices with one row per environment (`features` is `n × dim`,
//! `automata` is `n × goals`, the rest have one entry per environment), so a front end can
//! allocate them once and no per-environment object is made.
//!
//! ## Autoreset ([`AutoresetMode`], as Gymnasium 1.x defines it)
//! - **`NextStep`** (Gymnasium's default): the step that ends an episode returns its real final
//!   observation, reward and `terminated`/`truncated` flags. The *next* call resets that
//!   environment instead of stepping it (its action is ignored) and returns the reset
//!   observation with reward 0 and both flags false. A truncated episode's final observation is
//!   therefore the ordinary observation of the step that truncated it: a learner bootstraps
//!   from it.
//! - **`SameStep`**: the step that ends an episode resets the environment at once and returns
//!   the reset observation; the real final observation goes to `final_features` /
//!   `final_automata`, its labels and success to `final_labels` / `final_success`, and
//!   `has_final` marks the rows that hold one (Gymnasium's `final_obs`, `final_info` and
//!   their `_final_obs` mask).
//!
//! ## Threads
//! [`VectorEnv::set_threads`] splits the batch into contiguous chunks stepped on scoped worker
//! threads. Each environment is stepped by exactly one thread with its own state and
//! generator, so results are bit-identical for any thread count (tested).

use crate::{Action, Env, Info, Obs, ObsSpace, Space};

/// When a finished environment is reset (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AutoresetMode {
    /// Reset on the call after the one that ended the episode (Gymnasium's default).
    #[default]
    NextStep,
    /// Reset in the call that ended the episode; the final observation goes to the `final_*`
    /// slots.
    SameStep,
}

/// One batch of actions: `n` discrete indices, or `n × dim` continuous values, row-major.
#[derive(Clone, Copy, Debug)]
pub enum Actions<'a> {
    /// One index per environment.
    Discrete(&'a [i64]),
    /// One row of `dim` values per environment.
    Continuous(&'a [f32]),
}

/// What a step or reset writes: flat slices, one row per environment. `success` holds `1`
/// (achieved), `0` (not achieved) or `-1` (the environment does not say); `labels` holds
/// [`crate::Labels`]' bits. The `final_*` slots and `has_final` are written in
/// [`AutoresetMode::SameStep`] only (`has_final` is cleared on every step in either mode);
/// they may be empty in `NextStep` mode.
#[derive(Debug)]
pub struct Slots<'a> {
    /// Observation features, `n × dim`.
    pub features: &'a mut [f32],
    /// Automaton states, `n × goals`.
    pub automata: &'a mut [i64],
    /// Rewards, `n`.
    pub rewards: &'a mut [f64],
    /// `terminated` flags, `n`.
    pub terminated: &'a mut [bool],
    /// `truncated` flags, `n`.
    pub truncated: &'a mut [bool],
    /// Labels of the step (or reset), `n`.
    pub labels: &'a mut [u64],
    /// Success of the step (or reset), `n`.
    pub success: &'a mut [i8],
    /// Which rows hold a final observation (`SameStep`), `n`.
    pub has_final: &'a mut [bool],
    /// Final observation features (`SameStep`), `n × dim`.
    pub final_features: &'a mut [f32],
    /// Final automaton states (`SameStep`), `n × goals`.
    pub final_automata: &'a mut [i64],
    /// Labels of the final step (`SameStep`), `n`.
    pub final_labels: &'a mut [u64],
    /// Success of the final step (`SameStep`), `n`.
    pub final_success: &'a mut [i8],
}

/// Splits a slice after `rows` rows of `width` (an empty slice stays empty on both sides).
fn split_rows<T>(s: &mut [T], rows: usize, width: usize) -> (&mut [T], &mut [T]) {
    if s.is_empty() {
        return (&mut [], &mut []);
    }
    s.split_at_mut(rows * width)
}

impl<'a> Slots<'a> {
    /// The first `rows` environments' rows and the rest.
    fn split(self, rows: usize, dim: usize, goals: usize) -> (Slots<'a>, Slots<'a>) {
        let (f0, f1) = split_rows(self.features, rows, dim);
        let (a0, a1) = split_rows(self.automata, rows, goals);
        let (r0, r1) = split_rows(self.rewards, rows, 1);
        let (t0, t1) = split_rows(self.terminated, rows, 1);
        let (u0, u1) = split_rows(self.truncated, rows, 1);
        let (l0, l1) = split_rows(self.labels, rows, 1);
        let (s0, s1) = split_rows(self.success, rows, 1);
        let (h0, h1) = split_rows(self.has_final, rows, 1);
        let (ff0, ff1) = split_rows(self.final_features, rows, dim);
        let (fa0, fa1) = split_rows(self.final_automata, rows, goals);
        let (fl0, fl1) = split_rows(self.final_labels, rows, 1);
        let (fs0, fs1) = split_rows(self.final_success, rows, 1);
        (
            Slots {
                features: f0,
                automata: a0,
                rewards: r0,
                terminated: t0,
                truncated: u0,
                labels: l0,
                success: s0,
                has_final: h0,
                final_features: ff0,
                final_automata: fa0,
                final_labels: fl0,
                final_success: fs0,
            },
            Slots {
                features: f1,
                automata: a1,
                rewards: r1,
                terminated: t1,
                truncated: u1,
                labels: l1,
                success: s1,
                has_final: h1,
                final_features: ff1,
                final_automata: fa1,
                final_labels: fl1,
                final_success: fs1,
            },
        )
    }
}

/// Why a batch call was refused (before any environment was touched).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum VectorError {
    /// A slot or input has the wrong length.
    #[error("{what} has {got} entries, expected {want}")]
    Length {
        /// Which slot or input.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length needed.
        want: usize,
    },
    /// An action is outside the action space.
    #[error("action of environment {index} is outside the action space {space}")]
    Action {
        /// The environment.
        index: usize,
        /// The space, described.
        space: String,
    },
    /// The batch holds environments with different spaces.
    #[error("environment {index} has other spaces than environment 0")]
    Mixed {
        /// The first environment that differs.
        index: usize,
    },
    /// No environment at all.
    #[error("a vector environment needs at least one environment")]
    Empty,
}

/// `n` environments stepped together (see the module docs).
#[derive(Debug)]
pub struct VectorEnv<E> {
    envs: Vec<E>,
    /// `NextStep` mode: which environments reset instead of stepping on the next call.
    pending: Vec<bool>,
    mode: AutoresetMode,
    threads: usize,
    obs_space: ObsSpace,
    action_space: Space,
    dim: usize,
    goals: usize,
}

impl<E: Env + Send> VectorEnv<E> {
    /// A batch of `envs` (at least one, all with the same spaces) in `mode`, on one thread.
    pub fn new(envs: Vec<E>, mode: AutoresetMode) -> Result<Self, VectorError> {
        let first = envs.first().ok_or(VectorError::Empty)?;
        let obs_space = first.observation_space();
        let action_space = first.action_space();
        if let Some(index) = envs
            .iter()
            .position(|e| e.observation_space() != obs_space || e.action_space() != action_space)
        {
            return Err(VectorError::Mixed { index });
        }
        let n = envs.len();
        Ok(Self {
            envs,
            pending: vec![false; n],
            mode,
            threads: 1,
            dim: obs_space.features.dim(),
            goals: obs_space.automata.len(),
            obs_space,
            action_space,
        })
    }

    /// How many environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Always false: a batch holds at least one environment.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The autoreset mode.
    pub fn mode(&self) -> AutoresetMode {
        self.mode
    }

    /// Steps on up to `threads` worker threads (1, the default, steps on the caller's).
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }

    /// The worker thread count.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Every environment's observation space (the same for all).
    pub fn observation_space(&self) -> &ObsSpace {
        &self.obs_space
    }

    /// Every environment's action space (the same for all).
    pub fn action_space(&self) -> &Space {
        &self.action_space
    }

    /// The environments, e.g. to read their propositions.
    pub fn envs(&self) -> &[E] {
        &self.envs
    }

    fn check_slots(&self, s: &Slots<'_>, finals: bool) -> Result<(), VectorError> {
        let n = self.envs.len();
        let need = |what, got, want| {
            if got == want {
                Ok(())
            } else {
                Err(VectorError::Length { what, got, want })
            }
        };
        need("features", s.features.len(), n * self.dim)?;
        need("automata", s.automata.len(), n * self.goals)?;
        need("rewards", s.rewards.len(), n)?;
        need("terminated", s.terminated.len(), n)?;
        need("truncated", s.truncated.len(), n)?;
        need("labels", s.labels.len(), n)?;
        need("success", s.success.len(), n)?;
        need("has_final", s.has_final.len(), n)?;
        if finals {
            need("final_features", s.final_features.len(), n * self.dim)?;
            need("final_automata", s.final_automata.len(), n * self.goals)?;
            need("final_labels", s.final_labels.len(), n)?;
            need("final_success", s.final_success.len(), n)?;
        }
        Ok(())
    }

    /// Resets the environments whose `mask` entry is true (all without a mask), environment
    /// `i` with `seeds[i]` (`None` keeps its generator going; no `seeds` at all means `None`
    /// for every one). Writes their observation, labels and success; rewards and flags of the
    /// reset rows become 0 / false, other rows are left as they are.
    pub fn reset(
        &mut self,
        seeds: Option<&[Option<u64>]>,
        mask: Option<&[bool]>,
        slots: Slots<'_>,
    ) -> Result<(), VectorError> {
        let n = self.envs.len();
        self.check_slots(&slots, false)?;
        if let Some(s) = seeds
            && s.len() != n
        {
            return Err(VectorError::Length {
                what: "seeds",
                got: s.len(),
                want: n,
            });
        }
        if let Some(m) = mask
            && m.len() != n
        {
            return Err(VectorError::Length {
                what: "reset mask",
                got: m.len(),
                want: n,
            });
        }
        let (dim, goals) = (self.dim, self.goals);
        for i in 0..n {
            if mask.is_some_and(|m| !m[i]) {
                continue;
            }
            let seed = seeds.and_then(|s| s[i]);
            let (obs, info) = self.envs[i].reset(seed);
            self.pending[i] = false;
            write_obs(
                &obs,
                &mut slots.features[i * dim..(i + 1) * dim],
                &mut slots.automata[i * goals..(i + 1) * goals],
            );
            slots.labels[i] = info.labels.0;
            slots.success[i] = success_code(&info);
            slots.rewards[i] = 0.0;
            slots.terminated[i] = false;
            slots.truncated[i] = false;
            slots.has_final[i] = false;
        }
        Ok(())
    }

    /// Steps every environment with its action (or, in `NextStep` mode, resets the ones that
    /// finished on the previous call), writing the results into `slots`. Every action is
    /// checked against the action space first; nothing is stepped if one is outside it.
    pub fn step(&mut self, actions: Actions<'_>, slots: Slots<'_>) -> Result<(), VectorError> {
        let n = self.envs.len();
        let finals = self.mode == AutoresetMode::SameStep;
        self.check_slots(&slots, finals)?;
        let actions = self.actions(actions)?;
        debug_assert_eq!(actions.len(), n);
        let (dim, goals, mode) = (self.dim, self.goals, self.mode);
        let threads = self.threads.min(n);
        if threads <= 1 {
            step_chunk(
                &mut self.envs,
                &mut self.pending,
                &actions,
                slots,
                dim,
                goals,
                mode,
            );
            return Ok(());
        }
        // Contiguous chunks, the first `n % threads` one environment longer.
        let (base, extra) = (n / threads, n % threads);
        std::thread::scope(|scope| {
            let mut envs: &mut [E] = &mut self.envs;
            let mut pending: &mut [bool] = &mut self.pending;
            let mut acts: &[Action] = &actions;
            let mut rest = slots;
            for t in 0..threads {
                let rows = base + usize::from(t < extra);
                let (e, e_rest) = envs.split_at_mut(rows);
                let (p, p_rest) = pending.split_at_mut(rows);
                let (a, a_rest) = acts.split_at(rows);
                let (s, s_rest) = rest.split(rows, dim, goals);
                (envs, pending, acts, rest) = (e_rest, p_rest, a_rest, s_rest);
                if t + 1 == threads {
                    // The caller's thread takes the last chunk.
                    step_chunk(e, p, a, s, dim, goals, mode);
                } else {
                    scope.spawn(move || step_chunk(e, p, a, s, dim, goals, mode));
                }
            }
        });
        Ok(())
    }

    /// The batch's actions as [`Action`]s, each checked against the action space.
    fn actions(&self, actions: Actions<'_>) -> Result<Vec<Action>, VectorError> {
        let n = self.envs.len();
        let out: Vec<Action> = match (&self.action_space, actions) {
            (Space::Discrete { .. }, Actions::Discrete(a)) => {
                if a.len() != n {
                    return Err(VectorError::Length {
                        what: "actions",
                        got: a.len(),
                        want: n,
                    });
                }
                a.iter()
                    .map(|&x| Action::Discrete(usize::try_from(x).unwrap_or(usize::MAX)))
                    .collect()
            }
            (Space::Box(b), Actions::Continuous(a)) => {
                let d = b.dim();
                if a.len() != n * d {
                    return Err(VectorError::Length {
                        what: "actions",
                        got: a.len(),
                        want: n * d,
                    });
                }
                if d == 0 {
                    vec![Action::Continuous(Vec::new()); n]
                } else {
                    a.chunks(d)
                        .map(|c| Action::Continuous(c.to_vec()))
                        .collect()
                }
            }
            _ => {
                return Err(VectorError::Action {
                    index: 0,
                    space: self.action_space.describe(),
                });
            }
        };
        if let Some(index) = out.iter().position(|a| !self.action_space.contains(a)) {
            return Err(VectorError::Action {
                index,
                space: self.action_space.describe(),
            });
        }
        Ok(out)
    }
}

fn success_code(info: &Info) -> i8 {
    match info.success {
        Some(true) => 1,
        Some(false) => 0,
        None => -1,
    }
}

fn write_obs(obs: &Obs, features: &mut [f32], automata: &mut [i64]) {
    features.copy_from_slice(&obs.features);
    for (slot, q) in automata.iter_mut().zip(&obs.automata) {
        *slot = i64::from(*q);
    }
}

/// Steps one contiguous chunk of the batch: the loop every thread runs.
fn step_chunk<E: Env>(
    envs: &mut [E],
    pending: &mut [bool],
    actions: &[Action],
    s: Slots<'_>,
    dim: usize,
    goals: usize,
    mode: AutoresetMode,
) {
    for (i, env) in envs.iter_mut().enumerate() {
        let (f, a) = (i * dim..(i + 1) * dim, i * goals..(i + 1) * goals);
        s.has_final[i] = false;
        if pending[i] {
            // NextStep: the episode ended on the previous call; reset, ignore the action.
            let (obs, info) = env.reset(None);
            pending[i] = false;
            write_obs(&obs, &mut s.features[f], &mut s.automata[a]);
            s.labels[i] = info.labels.0;
            s.success[i] = success_code(&info);
            s.rewards[i] = 0.0;
            s.terminated[i] = false;
            s.truncated[i] = false;
            continue;
        }
        let step = env.step(&actions[i]);
        s.rewards[i] = step.reward;
        s.terminated[i] = step.terminated;
        s.truncated[i] = step.truncated;
        let done = step.done();
        match mode {
            AutoresetMode::NextStep => {
                write_obs(&step.obs, &mut s.features[f], &mut s.automata[a]);
                s.labels[i] = step.info.labels.0;
                s.success[i] = success_code(&step.info);
                pending[i] = done;
            }
            AutoresetMode::SameStep if done => {
                write_obs(
                    &step.obs,
                    &mut s.final_features[f.clone()],
                    &mut s.final_automata[a.clone()],
                );
                s.final_labels[i] = step.info.labels.0;
                s.final_success[i] = success_code(&step.info);
                s.has_final[i] = true;
                let (obs, info) = env.reset(None);
                write_obs(&obs, &mut s.features[f], &mut s.automata[a]);
                s.labels[i] = info.labels.0;
                s.success[i] = success_code(&info);
            }
            AutoresetMode::SameStep => {
                write_obs(&step.obs, &mut s.features[f], &mut s.automata[a]);
                s.labels[i] = step.info.labels.0;
                s.success[i] = success_code(&step.info);
            }
        }
    }
}

/// Owned buffers for a [`VectorEnv`] of `n` environments, for Rust callers and tests.
#[derive(Debug, Clone, PartialEq)]
pub struct Buffers {
    /// See [`Slots::features`].
    pub features: Vec<f32>,
    /// See [`Slots::automata`].
    pub automata: Vec<i64>,
    /// See [`Slots::rewards`].
    pub rewards: Vec<f64>,
    /// See [`Slots::terminated`].
    pub terminated: Vec<bool>,
    /// See [`Slots::truncated`].
    pub truncated: Vec<bool>,
    /// See [`Slots::labels`].
    pub labels: Vec<u64>,
    /// See [`Slots::success`].
    pub success: Vec<i8>,
    /// See [`Slots::has_final`].
    pub has_final: Vec<bool>,
    /// See [`Slots::final_features`].
    pub final_features: Vec<f32>,
    /// See [`Slots::final_automata`].
    pub final_automata: Vec<i64>,
    /// See [`Slots::final_labels`].
    pub final_labels: Vec<u64>,
    /// See [`Slots::final_success`].
    pub final_success: Vec<i8>,
}

impl Buffers {
    /// Zeroed buffers for `venv`.
    pub fn new<E: Env + Send>(venv: &VectorEnv<E>) -> Self {
        let n = venv.len();
        let (d, g) = (venv.dim, venv.goals);
        Self {
            features: vec![0.0; n * d],
            automata: vec![0; n * g],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            labels: vec![0; n],
            success: vec![-1; n],
            has_final: vec![false; n],
            final_features: vec![0.0; n * d],
            final_automata: vec![0; n * g],
            final_labels: vec![0; n],
            final_success: vec![-1; n],
        }
    }

    /// Slots borrowing these buffers.
    pub fn slots(&mut self) -> Slots<'_> {
        Slots {
            features: &mut self.features,
            automata: &mut self.automata,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            labels: &mut self.labels,
            success: &mut self.success,
            has_final: &mut self.has_final,
            final_features: &mut self.final_features,
            final_automata: &mut self.final_automata,
            final_labels: &mut self.final_labels,
            final_success: &mut self.final_success,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Corridor;
    use crate::wrappers::TimeLimit;

    /// Corridors of 5 cells under a 3-step limit: every episode is truncated (the end,
    /// cell 4, is 4 steps away).
    fn batch(n: usize, mode: AutoresetMode) -> VectorEnv<TimeLimit<Corridor>> {
        let envs = (0..n)
            .map(|_| TimeLimit::new(Corridor::new(5), 3))
            .collect();
        VectorEnv::new(envs, mode).unwrap()
    }

    #[test]
    fn next_step_keeps_the_truncated_final_observation_and_resets_on_the_next_call() {
        let mut v = batch(2, AutoresetMode::NextStep);
        let mut b = Buffers::new(&v);
        v.reset(Some(&[Some(1), Some(2)]), None, b.slots()).unwrap();
        assert_eq!(b.features, vec![0.0, 0.0]);
        // Env 0 moves right three times: cell 3 at step 3, truncated by the limit (not the
        // end of the 5-cell corridor). Env 1 moves left (stays at 0).
        for _ in 0..3 {
            v.step(Actions::Discrete(&[1, 0]), b.slots()).unwrap();
        }
        assert_eq!(
            b.features,
            vec![3.0, 0.0],
            "the final observation is returned"
        );
        assert_eq!(b.truncated, vec![true, true]);
        assert_eq!(b.terminated, vec![false, false]);
        assert!(!b.has_final.iter().any(|h| *h));
        // The next call resets both, ignoring the actions.
        v.step(Actions::Discrete(&[1, 1]), b.slots()).unwrap();
        assert_eq!(b.features, vec![0.0, 0.0]);
        assert_eq!(b.rewards, vec![0.0, 0.0]);
        assert_eq!(b.truncated, vec![false, false]);
        // And the one after steps again.
        v.step(Actions::Discrete(&[1, 1]), b.slots()).unwrap();
        assert_eq!(b.features, vec![1.0, 1.0]);
    }

    #[test]
    fn same_step_resets_at_once_and_reports_the_final_observation() {
        let envs = vec![
            TimeLimit::new(Corridor::new(3), 5),
            TimeLimit::new(Corridor::new(3), 5),
        ];
        let mut v = VectorEnv::new(envs, AutoresetMode::SameStep).unwrap();
        let mut b = Buffers::new(&v);
        v.reset(None, None, b.slots()).unwrap();
        v.step(Actions::Discrete(&[1, 0]), b.slots()).unwrap();
        assert_eq!(b.features, vec![1.0, 0.0]);
        v.step(Actions::Discrete(&[1, 0]), b.slots()).unwrap();
        // Env 0 reached cell 2 (the end): terminated, reward 1, reset at once.
        assert_eq!(b.terminated, vec![true, false]);
        assert_eq!(b.rewards, vec![1.0, 0.0]);
        assert_eq!(b.features, vec![0.0, 0.0], "the reset observation");
        assert_eq!(b.has_final, vec![true, false]);
        assert_eq!(b.final_features[0], 2.0, "the final observation");
        assert_eq!(b.final_success[0], 1);
        assert_eq!(b.final_labels[0], 1, "the `end` label of the final step");
        assert_eq!(b.labels[0], 2, "the `start` label of the reset");
        // The next step is an ordinary step from the reset state.
        v.step(Actions::Discrete(&[1, 0]), b.slots()).unwrap();
        assert_eq!(b.features, vec![1.0, 0.0]);
        assert_eq!(b.has_final, vec![false, false]);
        // Truncation: env 1 hits the 5-step limit at cell 0; its final observation is kept.
        for _ in 0..2 {
            v.step(Actions::Discrete(&[0, 0]), b.slots()).unwrap();
        }
        assert_eq!(b.truncated, vec![false, true]);
        assert_eq!(b.has_final, vec![false, true]);
        assert_eq!(b.final_features[1], 0.0);
    }

    #[test]
    fn threads_give_bit_identical_results() {
        use crate::sapientino::{Sapientino, SapientinoConfig};
        let make = || -> Vec<TimeLimit<Sapientino>> {
            (0..7)
                .map(|_| TimeLimit::new(Sapientino::new(&SapientinoConfig::default()).unwrap(), 20))
                .collect()
        };
        let mut results = Vec::new();
        for threads in [1, 2, 3] {
            let mut v = VectorEnv::new(make(), AutoresetMode::SameStep).unwrap();
            v.set_threads(threads);
            let mut b = Buffers::new(&v);
            let seeds: Vec<Option<u64>> = (0..7).map(|i| Some(10 + i)).collect();
            v.reset(Some(&seeds), None, b.slots()).unwrap();
            let Space::Discrete { n } = *v.action_space() else {
                panic!("Sapientino is discrete")
            };
            let mut trace = Vec::new();
            for t in 0..60_i64 {
                let acts: Vec<i64> = (0..7).map(|i| (t * 7 + i * 3) % n as i64).collect();
                v.step(Actions::Discrete(&acts), b.slots()).unwrap();
                trace.push(b.clone());
            }
            results.push(trace);
        }
        assert!(results[0].iter().any(|b| b.has_final.iter().any(|h| *h)));
        assert_eq!(results[0], results[1]);
        assert_eq!(results[0], results[2]);
    }

    #[test]
    fn bad_lengths_and_actions_are_refused() {
        let mut v = batch(2, AutoresetMode::NextStep);
        let mut b = Buffers::new(&v);
        v.reset(None, None, b.slots()).unwrap();
        assert!(matches!(
            v.step(Actions::Discrete(&[1]), b.slots()),
            Err(VectorError::Length {
                what: "actions",
                ..
            })
        ));
        assert!(matches!(
            v.step(Actions::Discrete(&[1, 2]), b.slots()),
            Err(VectorError::Action { index: 1, .. })
        ));
        assert!(matches!(
            v.step(Actions::Continuous(&[0.0, 0.0]), b.slots()),
            Err(VectorError::Action { .. })
        ));
        assert_eq!(
            VectorEnv::<Corridor>::new(Vec::new(), AutoresetMode::NextStep).unwrap_err(),
            VectorError::Empty
        );
    }
}
