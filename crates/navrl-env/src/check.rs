//! An environment checker, in the spirit of Gymnasium's `check_env`.
//!
//! [`check_env`] resets and steps an environment with seeded random actions and reports the
//! first violation of the API's promises: observations inside the observation space, finite
//! rewards, labels within the declared propositions, and determinism (the same seed and the
//! same actions give the same trajectory).

use crate::{Action, Env, Obs};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt;

/// A broken promise found by [`check_env`].
#[derive(Debug, Clone, PartialEq)]
pub struct CheckError {
    /// Which episode and step (0 = reset) it was found at.
    pub episode: usize,
    /// The step within the episode (0 = the reset).
    pub step: usize,
    /// What was wrong.
    pub message: String,
}

impl fmt::Display for CheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "episode {} step {}: {}",
            self.episode, self.step, self.message
        )
    }
}

impl std::error::Error for CheckError {}

type Trajectory = Vec<(Obs, f64, bool, bool, u64)>;

fn rollout<E: Env>(
    env: &mut E,
    seed: u64,
    episodes: usize,
    max_steps: usize,
) -> Result<Trajectory, CheckError> {
    let obs_space = env.observation_space();
    let act_space = env.action_space();
    let n_props = env.propositions().len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut out = Vec::new();
    let err = |episode, step, message: String| CheckError {
        episode,
        step,
        message,
    };
    for ep in 0..episodes {
        let (obs, info) = env.reset(if ep == 0 { Some(seed) } else { None });
        if !obs_space.contains(&obs) {
            return Err(err(
                ep,
                0,
                format!("reset observation {obs:?} outside {obs_space:?}"),
            ));
        }
        if n_props < 64 && info.labels.0 >> n_props != 0 {
            return Err(err(
                ep,
                0,
                format!("labels {:b} beyond {n_props} propositions", info.labels.0),
            ));
        }
        out.push((obs, 0.0, false, false, info.labels.0));
        for t in 1..=max_steps {
            let action: Action = act_space.sample(&mut rng);
            let s = env.step(&action);
            if !obs_space.contains(&s.obs) {
                return Err(err(
                    ep,
                    t,
                    format!("observation {:?} outside {obs_space:?}", s.obs),
                ));
            }
            if !s.reward.is_finite() {
                return Err(err(ep, t, format!("reward {} is not finite", s.reward)));
            }
            if n_props < 64 && s.info.labels.0 >> n_props != 0 {
                return Err(err(
                    ep,
                    t,
                    format!("labels {:b} beyond {n_props} propositions", s.info.labels.0),
                ));
            }
            let done = s.done();
            out.push((s.obs, s.reward, s.terminated, s.truncated, s.info.labels.0));
            if done {
                break;
            }
        }
    }
    Ok(out)
}

/// Checks `env` over `episodes` episodes of at most `max_steps` random steps each, twice
/// with the same seed, and compares the two trajectories.
pub fn check_env<E: Env>(
    env: &mut E,
    seed: u64,
    episodes: usize,
    max_steps: usize,
) -> Result<(), CheckError> {
    let a = rollout(env, seed, episodes, max_steps)?;
    let b = rollout(env, seed, episodes, max_steps)?;
    if let Some(i) = a.iter().zip(&b).position(|(x, y)| x != y) {
        return Err(CheckError {
            episode: 0,
            step: i,
            message: format!(
                "not deterministic: same seed and actions gave {:?} then {:?} at transition {i}",
                a[i], b[i]
            ),
        });
    }
    if a.len() != b.len() {
        return Err(CheckError {
            episode: 0,
            step: a.len().min(b.len()),
            message: "not deterministic: trajectories of different lengths".into(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Corridor;
    use crate::wrappers::TimeLimit;

    #[test]
    fn corridor_passes() {
        check_env(&mut TimeLimit::new(Corridor::new(4), 20), 1, 5, 50).unwrap();
    }
}
