//! The one episode loop every caller shares: runners, evaluations, tests and examples.
//!
//! [`run_episode`] resets the environment, asks the agent for actions, steps, and (when
//! learning) hands each [`Transition`] to the agent. Truncation and termination are passed
//! through untouched so that agents bootstrap correctly.

use crate::{Agent, AgentError, TrainStats, Transition};
use navrl_env::{Action, Env, Info, Obs, Step};

/// What happened in one episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EpisodeSummary {
    /// Sum of rewards.
    pub ret: f64,
    /// Number of steps.
    pub length: usize,
    /// The environment's verdict on the last step, if it has one.
    pub success: Option<bool>,
    /// Whether the episode ended by termination (as opposed to truncation).
    pub terminated: bool,
    /// The automaton states at the end of the episode.
    pub final_automata: Vec<u32>,
    /// The last statistics the agent reported while learning in this episode.
    pub last_stats: Option<TrainStats>,
}

/// One step as seen by a [`run_episode`] observer.
#[derive(Debug)]
pub struct StepView<'a> {
    /// Index of the step in the episode, from 0.
    pub t: usize,
    /// The observation the action was chosen from.
    pub obs: &'a Obs,
    /// The action taken.
    pub action: &'a Action,
    /// What the environment returned.
    pub step: &'a Step,
}

/// Runs one episode of `env` with `agent`, at most `max_steps` steps (a safety bound; use
/// [`navrl_env::wrappers::TimeLimit`] for real limits). With `learn`, the agent explores
/// and observes every transition; without, it acts greedily and learns nothing.
/// `on_reset` sees the first observation and info; `on_step` sees every step.
pub fn run_episode<E, A>(
    env: &mut E,
    agent: &mut A,
    seed: Option<u64>,
    learn: bool,
    max_steps: usize,
    mut on_reset: impl FnMut(&Obs, &Info),
    mut on_step: impl FnMut(&StepView<'_>),
) -> Result<EpisodeSummary, AgentError>
where
    E: Env + ?Sized,
    A: Agent + ?Sized,
{
    let (mut obs, info) = env.reset(seed);
    on_reset(&obs, &info);
    let mut summary = EpisodeSummary {
        final_automata: obs.automata.clone(),
        ..EpisodeSummary::default()
    };
    for t in 0..max_steps {
        let action = agent.act(&obs, learn);
        let step = env.step(&action);
        if learn {
            let transition = Transition {
                obs: &obs,
                action: &action,
                reward: step.reward,
                next_obs: &step.obs,
                terminated: step.terminated,
                truncated: step.truncated,
                counterfactuals: &step.info.counterfactuals,
            };
            if let Some(stats) = agent.observe(&transition)? {
                summary.last_stats = Some(stats);
            }
        }
        on_step(&StepView {
            t,
            obs: &obs,
            action: &action,
            step: &step,
        });
        summary.ret += step.reward;
        summary.length = t + 1;
        summary.success = step.info.success;
        let done = step.done();
        summary.terminated = step.terminated;
        obs = step.obs;
        if done {
            break;
        }
    }
    summary.final_automata = obs.automata;
    if learn {
        agent.end_episode();
    }
    Ok(summary)
}
