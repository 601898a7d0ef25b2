//! The runner: the report's `Runner` with `train` and `evaluate` (its Algorithms 2 and 3),
//! over any [`Env`] and [`Agent`].
//!
//! [`Runner::train`] runs training episodes with [`run_episode`] (the agent explores and
//! learns), logs one [`EpisodeRow`] per episode, runs a greedy evaluation every
//! `eval_every` episodes, and writes `metrics.csv`, `evals.csv` and a checkpoint every
//! `checkpoint_every` episodes, at the end, and when stopped (Ctrl-C). [`evaluate`] runs
//! greedy episodes that learn nothing and optionally records them for replays.
//!
//! ## Reproducibility
//! Episode `k` of training is reset with [`episode_seed`]`(seed, TRAIN, k)` and evaluation
//! episode `i` with `episode_seed(eval_seed, EVAL, i)`; the agent's generator is seeded from
//! the config seed and saved in checkpoints. So a resumed run repeats the uninterrupted run
//! exactly (only `wall_time_s` differs), and nothing depends on hash-map order.
//!
//! ## Cost and limits
//! The loop itself adds one row (a few numbers) per episode and nothing per step: the cost is
//! the environment's and the agent's (about 2 M steps/s for grid Sapientino with Q-learning,
//! `bench-notes/runner.md`). Rows stay in memory (≈100 bytes each). Ctrl-C is honoured
//! between episodes, so an episode in progress finishes first (at most `max_steps` steps).
//! Resuming is exact only for agents whose `save` captures their whole learning state
//! (Q-learning and PPO do, generator included).
//!
//! ## Files (in the run folder)
//! `metrics.csv` is brought up to date at each checkpoint, **before** the checkpoint is
//! written: the new rows are appended, so that a checkpoint costs time in
//! proportion to the episodes since the last one. At the end of a run (finished or stopped)
//! and at the first checkpoint after a resume it is rewritten whole, atomically. After a
//! crash it holds at least the checkpoint's episodes (possibly followed by more rows, or half
//! a row), and a resume reads exactly the checkpoint's rows. `evals.csv` is small and always
//! rewritten atomically.

use crate::checkpoint::{self, CheckpointError, RunnerState};
use crate::metrics::{self, EpisodeRow, EvalEpisode, EvalReport, EvalRow};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use navrl_agents::driver::run_episode;
use navrl_agents::{Agent, AgentError};
use navrl_env::Env;
use navrl_env::replay::{EpisodeReplay, ReplayStep};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Seed stream of training episodes.
pub const TRAIN: u64 = 1;
/// Seed stream of evaluation episodes.
pub const EVAL: u64 = 2;
/// Seed stream of the agent's generator.
pub const AGENT: u64 = 3;
/// Seed stream of validation episodes ([`evaluate_fresh`]): random starts held out from
/// both the training episodes and the stored evaluation episodes.
pub const VALIDATE: u64 = 4;

/// SplitMix64's output function (Steele, Lea & Flood, OOPSLA 2014): a bijective mixer.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The seed of item `index` of stream `stream` under the run seed `seed`.
pub fn episode_seed(seed: u64, stream: u64, index: u64) -> u64 {
    mix(mix(seed ^ mix(stream)) ^ index)
}

/// Settings of [`Runner::train`], from the config's `[training]` section.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSettings {
    /// Training episodes in total (a resumed run continues up to this).
    pub episodes: u64,
    /// Step limit of an episode (a safety bound beside the environment's own time limit).
    pub max_steps: usize,
    /// The run seed.
    pub seed: u64,
    /// Evaluate every this many episodes (0: never).
    pub eval_every: u64,
    /// Episodes per periodic evaluation.
    pub eval_episodes: usize,
    /// Seed of the evaluation episodes.
    pub eval_seed: u64,
    /// Checkpoint every this many episodes (0: only at the end).
    pub checkpoint_every: u64,
    /// Draw a progress bar (only when stderr is a terminal).
    pub progress: bool,
    /// Print nothing, not even the evaluation lines (a sweep draws its own progress).
    pub quiet: bool,
    /// Stop (as if interrupted) after this many episodes in this process (tests).
    pub stop_after: Option<u64>,
}

/// Why training stopped early or failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The agent failed (non-finite values, ...).
    #[error("agent failed: {0}")]
    Agent(#[from] AgentError),
    /// A checkpoint could not be written or read.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// An output file could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The run folder's metrics do not match its checkpoint.
    #[error("{0}")]
    Inconsistent(String),
}

/// How a training call ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrainOutcome {
    /// All episodes done.
    Finished,
    /// Stopped by Ctrl-C (or `stop_after`); a checkpoint and the metrics were written.
    Interrupted,
}

/// A training run in a run folder.
pub struct Runner<'a> {
    /// The training environment.
    pub env: Box<dyn Env + 'a>,
    /// The environment of periodic evaluations (a second instance, so evaluation never
    /// disturbs the training environment's state).
    pub eval_env: Box<dyn Env + 'a>,
    /// The learner.
    pub agent: Box<dyn Agent + 'a>,
    /// The run folder.
    pub dir: PathBuf,
    /// The settings.
    pub settings: TrainSettings,
    /// Counters (restored on resume).
    pub state: RunnerState,
    /// Schedule names (the agent's, fixed at the start).
    pub schedule_names: Vec<String>,
    /// Rows so far.
    pub rows: Vec<EpisodeRow>,
    /// Periodic evaluations so far.
    pub evals: Vec<EvalRow>,
    /// How many of `rows` `metrics.csv` holds (0: rewrite it whole next time).
    written_rows: usize,
    /// Called after each periodic evaluation; returning `false` stops training as an
    /// interruption does (checkpoint kept). Sweeps report to their scheduler through it.
    on_eval: Option<EvalHook<'a>>,
}

/// A callback on each periodic evaluation ([`Runner::set_on_eval`]).
pub type EvalHook<'a> = Box<dyn FnMut(&EvalRow) -> bool + 'a>;

impl std::fmt::Debug for Runner<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Runner")
            .field("dir", &self.dir)
            .field("settings", &self.settings)
            .field("state", &self.state)
            .finish_non_exhaustive()
    }
}

/// The `metrics.csv` path of a run folder.
pub fn metrics_path(dir: &Path) -> PathBuf {
    dir.join("metrics.csv")
}

/// The `evals.csv` path of a run folder.
pub fn evals_path(dir: &Path) -> PathBuf {
    dir.join("evals.csv")
}

impl<'a> Runner<'a> {
    /// A fresh run (nothing trained yet) in `dir`, which must exist.
    pub fn new(
        env: Box<dyn Env + 'a>,
        eval_env: Box<dyn Env + 'a>,
        agent: Box<dyn Agent + 'a>,
        dir: PathBuf,
        settings: TrainSettings,
    ) -> Self {
        let schedule_names = agent
            .schedules()
            .iter()
            .map(|(n, _)| (*n).to_string())
            .collect();
        let state = RunnerState::new(agent.name());
        Self {
            env,
            eval_env,
            agent,
            dir,
            settings,
            state,
            schedule_names,
            rows: Vec::new(),
            evals: Vec::new(),
            written_rows: 0,
            on_eval: None,
        }
    }

    /// Sets the callback run after each periodic evaluation (see [`EvalHook`]).
    pub fn set_on_eval(&mut self, hook: EvalHook<'a>) {
        self.on_eval = Some(hook);
    }

    /// Restores the agent, the counters and the metrics from the run folder's checkpoint.
    /// Metrics rows past the checkpoint (written before a crash) are dropped.
    pub fn resume(&mut self) -> Result<(), RunError> {
        self.state = checkpoint::load(&self.dir, self.agent.as_mut())?;
        let done = self.state.episodes_done;
        let mpath = metrics_path(&self.dir);
        let (names, rows) =
            metrics::read_metrics(&mpath, Some(done as usize)).map_err(RunError::Inconsistent)?;
        if names != self.schedule_names {
            return Err(RunError::Inconsistent(format!(
                "{}: schedule columns {names:?}, but the agent logs {:?}",
                mpath.display(),
                self.schedule_names
            )));
        }
        if (rows.len() as u64) < done {
            return Err(RunError::Inconsistent(format!(
                "{}: {} rows, but the checkpoint is at episode {done}",
                mpath.display(),
                rows.len()
            )));
        }
        self.rows = rows;
        // The file may hold rows past the checkpoint: rewrite it whole at the next save.
        self.written_rows = 0;
        let epath = evals_path(&self.dir);
        self.evals = if epath.exists() {
            let mut e = metrics::read_evals(&epath).map_err(RunError::Inconsistent)?;
            e.retain(|r| r.episode <= done);
            e
        } else {
            Vec::new()
        };
        Ok(())
    }

    /// Brings `metrics.csv` up to date: a whole atomic rewrite when `whole` (the end of a
    /// run) or when the file does not hold exactly the first `written_rows` rows yet, else an
    /// append of the new rows (so periodic checkpoints cost O(new rows), not O(all rows)).
    fn write_metrics(&mut self, whole: bool) -> Result<(), RunError> {
        use std::io::Write as _;
        let io = |path: PathBuf| move |source| RunError::Io { path, source };
        let m = metrics_path(&self.dir);
        if whole || self.written_rows == 0 {
            metrics::write_atomic(
                &m,
                metrics::metrics_csv(&self.schedule_names, &self.rows).as_bytes(),
            )
            .map_err(io(m.clone()))?;
        } else {
            let mut text = String::new();
            for r in &self.rows[self.written_rows..] {
                text.push_str(&r.to_csv());
                text.push('\n');
            }
            let mut f = std::fs::OpenOptions::new()
                .append(true)
                .open(&m)
                .map_err(io(m.clone()))?;
            f.write_all(text.as_bytes()).map_err(io(m.clone()))?;
        }
        self.written_rows = self.rows.len();
        let e = evals_path(&self.dir);
        metrics::write_atomic(&e, metrics::evals_csv(&self.evals).as_bytes()).map_err(io(e))?;
        Ok(())
    }

    /// Writes the metrics and then a checkpoint (`whole`: rewrite `metrics.csv` atomically
    /// rather than append to it).
    pub fn save(&mut self, whole: bool) -> Result<(), RunError> {
        self.write_metrics(whole)?;
        checkpoint::save(&self.dir, self.agent.as_ref(), &self.state)?;
        Ok(())
    }

    /// Trains until `settings.episodes` are done or `stop` is raised, checkpointing as
    /// configured. Returns how it ended; on `Interrupted` the run can be resumed.
    pub fn train(&mut self, stop: &AtomicBool) -> Result<TrainOutcome, RunError> {
        let s = self.settings.clone();
        let bar = progress_bar(s.progress && !s.quiet, s.episodes, self.state.episodes_done);
        let start = Instant::now();
        let wall0 = self.state.wall_time_s;
        let mut this_process = 0u64;
        let mut outcome = TrainOutcome::Finished;
        let mut recent: std::collections::VecDeque<bool> = std::collections::VecDeque::new();
        while self.state.episodes_done < s.episodes {
            if stop.load(Ordering::SeqCst) || s.stop_after.is_some_and(|n| this_process >= n) {
                outcome = TrainOutcome::Interrupted;
                break;
            }
            let k = self.state.episodes_done;
            let schedules: Vec<f64> = self.agent.schedules().iter().map(|(_, v)| *v).collect();
            let summary = run_episode(
                self.env.as_mut(),
                self.agent.as_mut(),
                Some(episode_seed(s.seed, TRAIN, k)),
                true,
                s.max_steps,
                |_, _| {},
                |_| {},
            )?;
            this_process += 1;
            self.state.episodes_done += 1;
            self.state.global_step += summary.length as u64;
            self.state.wall_time_s = wall0 + start.elapsed().as_secs_f64();
            let success = summary.success;
            self.rows.push(EpisodeRow {
                episode: self.state.episodes_done,
                global_step: self.state.global_step,
                ret: summary.ret,
                length: summary.length,
                success,
                terminated: summary.terminated,
                automata: summary.final_automata.clone(),
                schedules,
                wall_time_s: self.state.wall_time_s,
            });
            recent.push_back(success == Some(true));
            if recent.len() > 100 {
                recent.pop_front();
            }
            bar.set_position(self.state.episodes_done);
            bar.set_message(format!(
                "success(last {}) {:.0}%",
                recent.len(),
                100.0 * recent.iter().filter(|b| **b).count() as f64 / recent.len() as f64
            ));
            let done = self.state.episodes_done;
            if s.eval_every > 0 && done % s.eval_every == 0 {
                let (report, _) = evaluate(
                    self.eval_env.as_mut(),
                    self.agent.as_mut(),
                    s.eval_episodes,
                    s.eval_seed,
                    s.max_steps,
                    0,
                )?;
                self.state.evals_done += 1;
                let row = EvalRow {
                    episode: done,
                    global_step: self.state.global_step,
                    success_rate: report.success_rate,
                    mean_return: report.mean_return,
                    mean_length: report.mean_length,
                };
                let line = format!(
                    "eval at episode {done} (step {}): success {:.0}%, mean return {:.3}, mean length {:.1}",
                    row.global_step,
                    100.0 * row.success_rate,
                    row.mean_return,
                    row.mean_length
                );
                if !s.quiet {
                    if bar.is_hidden() {
                        eprintln!("{line}");
                    } else {
                        bar.println(line);
                    }
                }
                let go_on = self.on_eval.as_mut().is_none_or(|hook| hook(&row));
                self.evals.push(row);
                if !go_on {
                    outcome = TrainOutcome::Interrupted;
                    break;
                }
            }
            if s.checkpoint_every > 0 && done % s.checkpoint_every == 0 && done < s.episodes {
                self.save(false)?;
            }
        }
        bar.finish_and_clear();
        self.state.finished = self.state.episodes_done >= s.episodes;
        self.save(true)?;
        Ok(outcome)
    }
}

fn progress_bar(show: bool, total: u64, pos: u64) -> ProgressBar {
    use std::io::IsTerminal;
    let visible = show && std::io::stderr().is_terminal() && std::io::stdout().is_terminal();
    let target = if visible {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    if let Ok(style) = ProgressStyle::with_template(
        "{elapsed_precise} [{bar:30}] {pos}/{len} episodes, eta {eta} {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_position(pos);
    bar
}

/// Runs `episodes` greedy episodes (no learning) and records the first `record` of them as
/// replays. Episode `i` is the environment's stored evaluation episode `i` where it has them
/// (a navigation map's start/target pairs, with the generator reseeded from the episode
/// seed), else a reset with `episode_seed(seed, EVAL, i)` ([`Env::reset_episode`]).
pub fn evaluate(
    env: &mut (dyn Env + '_),
    agent: &mut (dyn Agent + '_),
    episodes: usize,
    seed: u64,
    max_steps: usize,
    record: usize,
) -> Result<(EvalReport, Vec<EpisodeReplay>), AgentError> {
    evaluate_from(env, agent, episodes, seed, true, max_steps, record)
}

/// Runs `episodes` greedy episodes as [`evaluate`] does, but episode `i` is a fresh reset
/// with `episode_seed(seed, VALIDATE, i)` even where the environment stores evaluation
/// episodes: held-out starts for model selection, which must not peek at the evaluation.
pub fn evaluate_fresh(
    env: &mut (dyn Env + '_),
    agent: &mut (dyn Agent + '_),
    episodes: usize,
    seed: u64,
    max_steps: usize,
) -> Result<EvalReport, AgentError> {
    Ok(evaluate_from(env, agent, episodes, seed, false, max_steps, 0)?.0)
}

/// [`evaluate`] with `stored`, else [`evaluate_fresh`] (seed stream [`EVAL`] or
/// [`VALIDATE`]).
fn evaluate_from(
    env: &mut (dyn Env + '_),
    agent: &mut (dyn Agent + '_),
    episodes: usize,
    seed: u64,
    stored: bool,
    max_steps: usize,
    record: usize,
) -> Result<(EvalReport, Vec<EpisodeReplay>), AgentError> {
    let mut per_episode = Vec::with_capacity(episodes);
    let mut replays = Vec::new();
    let propositions = env.propositions();
    let collision = propositions.iter().position(|p| p == "collision");
    let has_goals = !env.observation_space().automata.is_empty();
    let stream = if stored { EVAL } else { VALIDATE };
    for i in 0..episodes {
        let ep_seed = episode_seed(seed, stream, i as u64);
        let mut view = EvalView::new(&mut *env, stored.then_some(i), ep_seed, i < record);
        let summary = run_episode(
            &mut view,
            &mut *agent,
            Some(ep_seed),
            false,
            max_steps,
            |_, _| {},
            |_| {},
        )?;
        let success = summary.success == Some(true);
        let collided = collision.is_some_and(|c| view.last_labels.contains(c));
        let path_length = view.path_length;
        if let Some(steps) = view.steps.take() {
            replays.push(EpisodeReplay {
                scene: env.scene().unwrap_or_default(),
                propositions: propositions.clone(),
                steps,
                ret: summary.ret,
                success: summary.success,
                seed: Some(ep_seed),
            });
        }
        per_episode.push(EvalEpisode {
            seed: ep_seed,
            ret: summary.ret,
            length: summary.length,
            success,
            terminated: summary.terminated,
            collision: collided,
            // With goals, a terminal state that is neither success nor a collision is a
            // DFA that can no longer accept (the temporal-goal wrapper's sink termination).
            violation: has_goals && summary.terminated && !success && !collided,
            path_length,
            automata: summary.final_automata,
        });
    }
    let mut report = EvalReport::from_episodes(per_episode, collision.is_some());
    if has_goals {
        report = report.with_violations();
    }
    report.seed = seed;
    Ok((report, replays))
}

/// Records evaluation episode `index` (as [`evaluate`] starts it) driven by uniformly random
/// actions drawn from a generator seeded with `seed`: what a world looks like before any
/// learning (`navrl render --random`).
pub fn rollout_random(
    env: &mut (dyn Env + '_),
    index: usize,
    seed: u64,
    max_steps: usize,
) -> EpisodeReplay {
    use rand::SeedableRng as _;
    let ep_seed = episode_seed(seed, EVAL, index as u64);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(episode_seed(seed, AGENT, index as u64));
    let space = env.action_space();
    let propositions = env.propositions();
    let mut view = EvalView::new(&mut *env, Some(index), ep_seed, true);
    let (_, info) = view.reset(None);
    let mut ret = 0.0;
    let mut success = info.success;
    for _ in 0..max_steps {
        let step = view.step(&space.sample(&mut rng));
        ret += step.reward;
        success = step.info.success;
        if step.done() {
            break;
        }
    }
    EpisodeReplay {
        steps: view.steps.take().unwrap_or_default(),
        scene: env.scene().unwrap_or_default(),
        propositions,
        ret,
        success,
        seed: Some(ep_seed),
    }
}

/// One evaluation episode's view of an environment: `reset` starts stored evaluation
/// episode `index` (or, with `None`, a fresh episode of the seed), and every reset and step
/// is measured (distance travelled, last labels) and, when `steps` is `Some`, recorded with
/// the environment's snapshot.
struct EvalView<'e, 'a> {
    env: &'e mut (dyn Env + 'a),
    index: Option<usize>,
    seed: u64,
    steps: Option<Vec<ReplayStep>>,
    path_length: f64,
    last_pose: Option<navrl_env::Pose>,
    last_labels: navrl_env::Labels,
}

impl<'e, 'a> EvalView<'e, 'a> {
    fn new(env: &'e mut (dyn Env + 'a), index: Option<usize>, seed: u64, record: bool) -> Self {
        Self {
            env,
            index,
            seed,
            steps: record.then(Vec::new),
            path_length: 0.0,
            last_pose: None,
            last_labels: navrl_env::Labels::EMPTY,
        }
    }

    fn note(
        &mut self,
        action: Option<&navrl_env::Action>,
        reward: f64,
        obs: &navrl_env::Obs,
        info: &navrl_env::Info,
    ) {
        if let Some(p) = info.pose {
            if let Some(q) = self.last_pose {
                self.path_length += (p.x - q.x).hypot(p.y - q.y);
            }
            self.last_pose = Some(p);
        }
        self.last_labels = info.labels;
        if let Some(steps) = &mut self.steps {
            steps.push(ReplayStep {
                pose: info.pose.unwrap_or_default(),
                action: action.cloned(),
                reward,
                automata: obs.automata.clone(),
                labels: info.labels,
                snapshot: self.env.snapshot(),
            });
        }
    }
}

impl Env for EvalView<'_, '_> {
    fn observation_space(&self) -> navrl_env::ObsSpace {
        self.env.observation_space()
    }
    fn action_space(&self) -> navrl_env::Space {
        self.env.action_space()
    }
    fn propositions(&self) -> Vec<String> {
        self.env.propositions()
    }
    fn label_alphabet(&self) -> navrl_env::LabelAlphabet {
        self.env.label_alphabet()
    }
    fn scene(&self) -> Option<navrl_env::replay::Scene> {
        self.env.scene()
    }
    fn snapshot(&self) -> Option<navrl_env::replay::Snapshot> {
        self.env.snapshot()
    }
    fn reset(&mut self, _seed: Option<u64>) -> (navrl_env::Obs, navrl_env::Info) {
        let (obs, info) = match self.index {
            Some(i) => self.env.reset_episode(i, self.seed),
            None => self.env.reset(Some(self.seed)),
        };
        self.note(None, 0.0, &obs, &info);
        (obs, info)
    }
    fn step(&mut self, action: &navrl_env::Action) -> navrl_env::Step {
        let step = self.env.step(action);
        self.note(Some(action), step.reward, &step.obs, &step.info);
        step
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use navrl_agents::qlearning::{QLearning, QLearningConfig};
    use navrl_agents::schedule::Linear;
    use navrl_env::testing::Corridor;
    use navrl_env::wrappers::TimeLimit;

    fn env() -> Box<dyn Env> {
        Box::new(TimeLimit::new(Corridor::new(6), 30))
    }

    fn runner(dir: &Path, episodes: u64, stop_after: Option<u64>) -> Runner<'static> {
        let e = env();
        let cfg = QLearningConfig {
            epsilon: Linear {
                initial: 1.0,
                final_value: 0.05,
                duration: 60,
            },
            ..QLearningConfig::default()
        };
        let agent = QLearning::new(cfg, &e.observation_space(), &e.action_space(), 5).unwrap();
        Runner::new(
            e,
            env(),
            Box::new(agent),
            dir.to_path_buf(),
            TrainSettings {
                episodes,
                max_steps: 30,
                seed: 5,
                eval_every: 25,
                eval_episodes: 3,
                eval_seed: 77,
                checkpoint_every: 20,
                progress: false,
                quiet: false,
                stop_after,
            },
        )
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("navrl-runner-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn without_wall_time(dir: &Path) -> Vec<String> {
        std::fs::read_to_string(metrics_path(dir))
            .unwrap()
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string())
            .collect()
    }

    #[test]
    fn trains_the_corridor_and_resume_matches_an_uninterrupted_run() {
        let (a, b) = (tmp("a"), tmp("b"));
        let never = AtomicBool::new(false);
        let mut r = runner(&a, 100, None);
        assert_eq!(r.train(&never).unwrap(), TrainOutcome::Finished);
        let last = r.evals.last().unwrap();
        assert_eq!(last.success_rate, 1.0);
        assert_eq!(last.mean_length, 5.0);

        let mut r1 = runner(&b, 100, Some(37));
        assert_eq!(r1.train(&never).unwrap(), TrainOutcome::Interrupted);
        assert_eq!(r1.state.episodes_done, 37);
        // A crash after appending rows past the checkpoint, in the middle of a row.
        let mut m = std::fs::read_to_string(metrics_path(&b)).unwrap();
        m.push_str("38,999,1,5,1,1,,0.5,0.1\n39,10");
        std::fs::write(metrics_path(&b), m).unwrap();
        let mut r2 = runner(&b, 100, None);
        r2.resume().unwrap();
        assert_eq!(r2.state.episodes_done, 37);
        assert_eq!(r2.train(&never).unwrap(), TrainOutcome::Finished);
        assert_eq!(r2.state.global_step, r.state.global_step);
        assert_eq!(without_wall_time(&a), without_wall_time(&b));
        assert_eq!(
            std::fs::read_to_string(evals_path(&a)).unwrap(),
            std::fs::read_to_string(evals_path(&b)).unwrap()
        );
        for d in [a, b] {
            std::fs::remove_dir_all(d).unwrap();
        }
    }

    #[test]
    fn stop_flag_keeps_a_loadable_checkpoint() {
        let d = tmp("stop");
        let stop = AtomicBool::new(true);
        let mut r = runner(&d, 50, None);
        assert_eq!(r.train(&stop).unwrap(), TrainOutcome::Interrupted);
        let mut again = runner(&d, 50, None);
        again.resume().unwrap();
        assert_eq!(again.state.episodes_done, 0);
        std::fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn seeds_differ_by_stream_and_index() {
        let s: std::collections::BTreeSet<u64> = (0..100)
            .flat_map(|i| [episode_seed(1, TRAIN, i), episode_seed(1, EVAL, i)])
            .collect();
        assert_eq!(s.len(), 200);
    }
}
