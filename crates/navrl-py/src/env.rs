//! One environment for Python (`navrl/Sapientino-v0`, `navrl/TurtleBot3-v0`): the stack
//! `navrl train` builds (`navrl_runner::setup`), stepped from Python. `navrl/_envs.py` wraps
//! it in a `gymnasium.Env`.
//!
//! Observations are a float32 `features` array, plus an int64 `automata` array when the
//! config has temporal goals (a dict `{"features", "automata"}`). `info` holds `labels` (the
//! set of proposition names true now), `success` (when the environment knows it),
//! `collision` (where the environment has that proposition) and, when asked for,
//! `counterfactuals` (one dict per joint automaton state).

use crate::config::env_source;
use crate::errors;
use crate::spaces;
use navrl_env::replay::{EpisodeReplay, ReplayStep};
use navrl_env::sapientino::SapientinoMap;
use navrl_env::{Action, Env, Info, Obs, ObsSpace, Pose, Space, Step};
use navrl_runner::config::Environment;
use navrl_runner::setup::{self, Purpose};
use numpy::{PyArray1, PyArray3, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFrozenSet, PyList, PyTuple};
use std::path::PathBuf;
use std::sync::Mutex;

/// What a picture is drawn from.
#[derive(Debug)]
enum Drawing {
    /// A Sapientino map (the trajectory and beeps drawn on it).
    Sapientino(SapientinoMap),
    /// A diffdrive world (from the environment's scene).
    Diffdrive,
}

/// The episode so far, for pictures.
#[derive(Debug, Default)]
struct Track {
    poses: Vec<Pose>,
    beeps: Vec<usize>,
    ret: f64,
    success: Option<bool>,
}

struct Inner {
    env: Box<dyn Env + Send>,
    /// Whether an episode is running (reset called, not yet ended).
    running: bool,
    track: Track,
}

/// The Rust side of a navrl Gymnasium environment.
#[pyclass(module = "navrl", name = "_Env")]
pub struct PyEnv {
    inner: Mutex<Inner>,
    obs_space: ObsSpace,
    action_space: Space,
    propositions: Vec<String>,
    collision: Option<usize>,
    counterfactuals: bool,
    record: bool,
    drawing: Drawing,
    max_steps: usize,
    config_toml: String,
}

impl std::fmt::Debug for PyEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PyEnv").finish_non_exhaustive()
    }
}

/// An observation as Python sees it.
pub fn obs_to_py<'py>(py: Python<'py>, obs: &Obs) -> PyResult<Bound<'py, PyAny>> {
    let features = PyArray1::from_slice(py, &obs.features);
    if obs.automata.is_empty() {
        return Ok(features.into_any());
    }
    let d = PyDict::new(py);
    d.set_item("features", features)?;
    let automata: Vec<i64> = obs.automata.iter().map(|q| i64::from(*q)).collect();
    d.set_item("automata", PyArray1::from_vec(py, automata))?;
    Ok(d.into_any())
}

impl PyEnv {
    fn info<'py>(&self, py: Python<'py>, info: &Info) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let names = info.labels.names(&self.propositions);
        d.set_item("labels", PyFrozenSet::new(py, &names)?)?;
        if let Some(s) = info.success {
            d.set_item("success", s)?;
        }
        if let Some(c) = self.collision {
            d.set_item("collision", info.labels.contains(c))?;
        }
        if self.counterfactuals {
            let list = PyList::empty(py);
            for c in &info.counterfactuals {
                let e = PyDict::new(py);
                e.set_item("automata", c.automata.clone())?;
                e.set_item("next_automata", c.next_automata.clone())?;
                e.set_item("reward", c.reward)?;
                e.set_item("terminated", c.terminated)?;
                list.append(e)?;
            }
            d.set_item("counterfactuals", list)?;
        }
        Ok(d)
    }

    fn action(&self, action: &Bound<'_, PyAny>) -> PyResult<Action> {
        let a = match &self.action_space {
            Space::Discrete { .. } => {
                let i: i64 = action.extract().map_err(|_| {
                    errors::InputError::new_err(format!(
                        "action {action}: expected an integer for {}",
                        self.action_space.describe()
                    ))
                })?;
                Action::Discrete(usize::try_from(i).unwrap_or(usize::MAX))
            }
            Space::Box(_) => {
                let np = action.py().import("numpy")?;
                let arr = np.call_method1("asarray", (action, "float32"))?;
                let arr: PyReadonlyArray1<'_, f32> = arr.call_method0("ravel")?.extract()?;
                Action::Continuous(arr.as_slice()?.to_vec())
            }
        };
        if !self.action_space.contains(&a) {
            return Err(errors::InputError::new_err(format!(
                "action {action} is outside the action space {}",
                describe_space(&self.action_space)
            )));
        }
        Ok(a)
    }
}

fn describe_space(space: &Space) -> String {
    match space {
        Space::Discrete { n } => format!("Discrete({n})"),
        Space::Box(b) => format!("Box(low={:?}, high={:?})", b.low, b.high),
    }
}

#[pymethods]
impl PyEnv {
    /// Builds the environment of `kind` from a config file or dict (JSON) with keyword
    /// overrides (a JSON document of config sections).
    #[new]
    #[pyo3(signature = (kind, config_path, config_json, overrides, counterfactuals, evaluation, record))]
    fn new(
        kind: &str,
        config_path: Option<PathBuf>,
        config_json: Option<String>,
        overrides: &str,
        counterfactuals: bool,
        evaluation: bool,
        record: bool,
    ) -> PyResult<Self> {
        let src = env_source(kind, config_path, config_json.as_deref(), overrides)
            .map_err(|e| errors::cli(&e))?;
        let purpose = if evaluation {
            Purpose::Eval
        } else {
            Purpose::Train
        };
        let env = setup::build_env_with(&src, purpose, Some(counterfactuals))
            .map_err(|e| errors::cli(&e))?;
        let drawing = match &src.config.environment {
            Environment::Sapientino(_) => {
                Drawing::Sapientino(setup::load_map(&src).map_err(|e| errors::cli(&e))?)
            }
            Environment::Diffdrive(_) => Drawing::Diffdrive,
        };
        let propositions = env.propositions();
        Ok(Self {
            obs_space: env.observation_space(),
            action_space: env.action_space(),
            collision: propositions.iter().position(|p| p == "collision"),
            propositions,
            counterfactuals,
            record,
            drawing,
            max_steps: src.config.training.max_steps,
            config_toml: src.config.to_toml(),
            inner: Mutex::new(Inner {
                env,
                running: false,
                track: Track::default(),
            }),
        })
    }

    /// The spaces (see `spaces::describe`).
    fn spaces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spaces::describe(py, &self.obs_space, &self.action_space)
    }

    /// The proposition names, indexed as the labels' bits.
    #[getter]
    fn propositions(&self) -> Vec<String> {
        self.propositions.clone()
    }

    /// The step limit (`training.max_steps`) after which episodes are truncated.
    #[getter]
    fn max_steps(&self) -> usize {
        self.max_steps
    }

    /// The resolved config as TOML (what `navrl train` would write as `config.toml`).
    #[getter]
    fn config_toml(&self) -> String {
        self.config_toml.clone()
    }

    /// How many stored evaluation episodes the environment has (a navigation map's pairs).
    #[getter]
    fn stored_episodes(&self) -> usize {
        self.inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .env
            .stored_episodes()
    }

    /// Starts an episode: `(obs, info)`. With `episode`, the stored evaluation episode of
    /// that index (reseeded from `seed`, as `navrl eval` starts it).
    #[pyo3(signature = (seed=None, episode=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
        episode: Option<usize>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let mut inner = self
            .inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let (obs, info) =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match episode {
                Some(i) => inner.env.reset_episode(i, seed.unwrap_or(0)),
                None => inner.env.reset(seed),
            }))
            .map_err(|p| errors::panic(p.as_ref()))?;
        inner.running = true;
        inner.track = Track::default();
        if self.record
            && let Some(p) = info.pose
        {
            inner.track.poses.push(p);
        }
        PyTuple::new(py, [obs_to_py(py, &obs)?, self.info(py, &info)?.into_any()])
    }

    /// One step: `(obs, reward, terminated, truncated, info)`.
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let a = self.action(action)?;
        let mut inner = self
            .inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if !inner.running {
            return Err(errors::RunError::new_err(
                "step() without a running episode: call reset() first (after the start and \
                 after every terminated or truncated step)",
            ));
        }
        let step: Step =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| inner.env.step(&a)))
                .map_err(|p| errors::panic(p.as_ref()))?;
        inner.running = !step.done();
        if self.record {
            let t = &mut inner.track;
            if let Some(p) = step.info.pose {
                t.poses.push(p);
            }
            if a.as_discrete() == Some(navrl_env::sapientino::BEEP)
                && matches!(self.drawing, Drawing::Sapientino(_))
            {
                t.beeps.push(t.poses.len().saturating_sub(1));
            }
            t.ret += step.reward;
            t.success = step.info.success.or(t.success);
        }
        drop(inner);
        PyTuple::new(
            py,
            [
                obs_to_py(py, &step.obs)?,
                step.reward.into_pyobject(py)?.into_any(),
                pyo3::types::PyBool::new(py, step.terminated)
                    .to_owned()
                    .into_any(),
                pyo3::types::PyBool::new(py, step.truncated)
                    .to_owned()
                    .into_any(),
                self.info(py, &step.info)?.into_any(),
            ],
        )
    }

    /// The picture navrl draws of the episode so far, as an `H × W × 3` uint8 array
    /// (needs `record=True`, which `render_mode="rgb_array"` sets).
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let inner = self
            .inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let t = &inner.track;
        let title = format!(
            "{} steps, return {:.3}{}",
            t.poses.len().saturating_sub(1),
            t.ret,
            match t.success {
                Some(true) => ", success",
                _ => "",
            }
        );
        let drawn = match &self.drawing {
            Drawing::Sapientino(map) => {
                navrl_env::sapientino::trajectory_rgb(map, &t.poses, &t.beeps, Some(&title))
                    .map_err(|e| e.to_string())
            }
            Drawing::Diffdrive => {
                let mut steps: Vec<ReplayStep> = t
                    .poses
                    .iter()
                    .map(|p| ReplayStep {
                        pose: *p,
                        action: None,
                        reward: 0.0,
                        automata: Vec::new(),
                        labels: navrl_env::Labels::EMPTY,
                        snapshot: None,
                    })
                    .collect();
                if let Some(last) = steps.last_mut() {
                    last.snapshot = inner.env.snapshot();
                }
                let replay = EpisodeReplay {
                    scene: inner.env.scene().unwrap_or_default(),
                    propositions: self.propositions.clone(),
                    steps,
                    ret: t.ret,
                    success: t.success,
                    seed: None,
                };
                navrl_env::diffdrive::render::replay_rgb(&replay, "navrl/TurtleBot3-v0")
                    .map_err(|e| e.to_string())
            }
        };
        let (w, h, pixels) =
            drawn.map_err(|e| errors::RunError::new_err(format!("render: {e}")))?;
        drop(inner);
        let flat = PyArray1::from_vec(py, pixels);
        flat.reshape([h as usize, w as usize, 3])
    }
}
