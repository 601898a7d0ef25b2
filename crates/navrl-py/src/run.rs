//! `navrl.train`, `navrl.evaluate` and `navrl.load`: the runner's train and evaluate loops
//! and a run folder's trained agent, from Python.
//!
//! Training runs on a worker thread with the GIL released; the calling thread wakes every
//! 50 ms to let Python handle signals, so Ctrl-C (`KeyboardInterrupt`) stops training at the
//! end of the current episode with a loadable checkpoint, as in the CLI. `on_eval` is called
//! (with the GIL) after each periodic evaluation.

use crate::errors;
use crate::spaces;
use navrl_agents::Agent;
use navrl_env::{Action, Obs};
use navrl_runner::CliError;
use navrl_runner::evaluate::EvalArgs;
use navrl_runner::metrics::EvalRow;
use navrl_runner::setup::{self, Purpose};
use navrl_runner::train::TrainArgs;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// A JSON document (from Python's `json.dumps` of a config dict) as TOML text.
pub fn json_to_toml(json: &str, what: &str) -> Result<String, CliError> {
    let value: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| CliError::input(anyhow::anyhow!("{what}: not a JSON-like dict: {e}")))?;
    let table: toml::Table = toml::Table::try_from(value).map_err(|e| {
        CliError::input(anyhow::anyhow!(
            "{what}: cannot be a TOML config ({e}; None values are not allowed)"
        ))
    })?;
    toml::to_string(&table)
        .map_err(|e| CliError::input(anyhow::anyhow!("{what}: cannot be a TOML config: {e}")))
}

/// What stopped a training run besides its end.
#[derive(Default)]
struct Stops {
    /// `on_eval` returned `False`.
    by_hook: AtomicBool,
    /// `on_eval` raised.
    hook_error: Mutex<Option<PyErr>>,
    /// Python raised on a signal (Ctrl-C).
    signal: Mutex<Option<PyErr>>,
}

fn eval_row<'py>(py: Python<'py>, row: &EvalRow) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("episode", row.episode)?;
    d.set_item("global_step", row.global_step)?;
    d.set_item("success_rate", row.success_rate)?;
    d.set_item("mean_return", row.mean_return)?;
    d.set_item("mean_length", row.mean_length)?;
    Ok(d)
}

/// The bindings' `_train`: see `navrl.train` for the documentation.
#[pyfunction]
#[pyo3(signature = (config_path, config_json, out, seed, episodes, resume, on_eval))]
#[allow(clippy::too_many_arguments)]
pub fn train(
    py: Python<'_>,
    config_path: Option<PathBuf>,
    config_json: Option<String>,
    out: Option<PathBuf>,
    seed: Option<u64>,
    episodes: Option<u64>,
    resume: Option<PathBuf>,
    on_eval: Option<Py<PyAny>>,
) -> PyResult<PathBuf> {
    let config_text = config_json
        .map(|j| json_to_toml(&j, "config"))
        .transpose()
        .map_err(|e| errors::cli(&e))?;
    let config = match (&config_text, config_path) {
        (Some(_), _) => Some(PathBuf::from("<config dict>")),
        (None, p) => p,
    };
    if resume.is_some() && (config.is_some() || out.is_some() || seed.is_some()) {
        return Err(errors::InputError::new_err(
            "resume= continues a run folder with its own config: config, out and seed cannot be given with it",
        ));
    }
    let args = TrainArgs {
        config,
        out,
        seed,
        episodes,
        resume,
        stop_after: None,
        config_text,
    };
    let stop = AtomicBool::new(false);
    let stops = Stops::default();
    let result = py.detach(|| {
        std::thread::scope(|scope| {
            let worker = scope.spawn(|| {
                let hook = on_eval.as_ref().map(|cb| {
                    Box::new(|row: &EvalRow| {
                        Python::attach(|py| {
                            let go_on = eval_row(py, row)
                                .and_then(|d| cb.call1(py, (d,)))
                                .and_then(|v| {
                                    // Only an explicit `False` stops: `None` (say from
                                    // `on_eval=print`) goes on.
                                    let v = v.bind(py);
                                    Ok(!v.is_instance_of::<pyo3::types::PyBool>()
                                        || v.is_truthy()?)
                                });
                            match go_on {
                                Ok(true) => true,
                                Ok(false) => {
                                    stops.by_hook.store(true, Ordering::SeqCst);
                                    false
                                }
                                Err(e) => {
                                    *stops
                                        .hook_error
                                        .lock()
                                        .unwrap_or_else(std::sync::PoisonError::into_inner) =
                                        Some(e);
                                    false
                                }
                            }
                        })
                    }) as navrl_runner::runner::EvalHook<'_>
                });
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    navrl_runner::train::run_with(&args, &stop, hook)
                }))
            });
            while !worker.is_finished() {
                std::thread::sleep(Duration::from_millis(50));
                #[allow(clippy::redundant_closure_for_method_calls)]
                // the method's lifetime is not general enough
                let signal = Python::attach(|py| py.check_signals());
                if let Err(e) = signal {
                    *stops
                        .signal
                        .lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(e);
                    stop.store(true, Ordering::SeqCst);
                }
            }
            worker.join()
        })
    });
    let result = match result {
        Ok(Ok(r)) => r,
        Ok(Err(p)) | Err(p) => return Err(errors::panic(p.as_ref())),
    };
    let hook_error = stops
        .hook_error
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .take();
    let signal = stops
        .signal
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .take();
    match result {
        Ok(summary) => Ok(summary.dir),
        Err(e) => {
            if let Some(err) = hook_error {
                return Err(err);
            }
            if let Some(sig) = signal {
                if let Some(dir) = e.run_dir() {
                    let err = pyo3::exceptions::PyKeyboardInterrupt::new_err(format!(
                        "training interrupted; the checkpoint is kept in {} (continue with \
                         navrl.train(None, resume=...))",
                        dir.display()
                    ));
                    err.set_cause(py, Some(sig));
                    return Err(err);
                }
                return Err(sig);
            }
            if stops.by_hook.load(Ordering::SeqCst)
                && let Some(dir) = e.run_dir()
            {
                return Ok(dir.to_path_buf());
            }
            Err(errors::cli(&e))
        }
    }
}

/// The bindings' `_evaluate`: runs `navrl eval` and returns `eval.json`'s text.
#[pyfunction]
#[pyo3(signature = (run_dir, episodes, map, formula, seed))]
pub fn evaluate(
    py: Python<'_>,
    run_dir: PathBuf,
    episodes: Option<usize>,
    map: Option<String>,
    formula: Option<String>,
    seed: Option<u64>,
) -> PyResult<String> {
    let args = EvalArgs {
        run_dir,
        episodes,
        map,
        formula,
        seed,
        out: None,
    };
    let report = py
        .detach(|| {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                navrl_runner::evaluate::run(&args)
            }))
        })
        .map_err(|p| errors::panic(p.as_ref()))?
        .map_err(|e| errors::cli(&e))?;
    serde_json::to_string(&report).map_err(|e| errors::RunError::new_err(e.to_string()))
}

/// The bindings' `_export`: `navrl export RUN_DIR --onnx PATH [--samples N]`; returns the
/// export summary as JSON text.
#[pyfunction]
#[pyo3(signature = (run_dir, path, samples))]
pub fn export(
    py: Python<'_>,
    run_dir: PathBuf,
    path: PathBuf,
    samples: Option<usize>,
) -> PyResult<String> {
    let args = navrl_runner::export::ExportArgs {
        run_dir,
        onnx: path,
        samples,
    };
    let summary = py
        .detach(|| {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                navrl_runner::export::run(&args)
            }))
        })
        .map_err(|p| errors::panic(p.as_ref()))?
        .map_err(|e| errors::cli(&e))?;
    let json = serde_json::json!({
        "path": summary.path,
        "bytes": summary.bytes,
        "algorithm": summary.algorithm,
        "network": summary.network,
        "inputs": summary.inputs,
        "outputs": summary.outputs,
        "parameters": summary.parameters,
    });
    Ok(json.to_string())
}

/// A trained agent loaded from a run folder's checkpoint (`navrl.load`): it acts exactly as
/// in `navrl eval` when `deterministic` is true.
#[pyclass(module = "navrl", name = "_Policy")]
pub struct Policy {
    agent: Mutex<Box<dyn Agent + Send>>,
    obs_space: navrl_env::ObsSpace,
    action_space: navrl_env::Space,
    name: &'static str,
    episodes: u64,
}

impl std::fmt::Debug for Policy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Policy")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

/// An observation from Python: a dict with `features` (and `automata`), or a features array.
pub fn obs_from_py(obs: &Bound<'_, PyAny>, space: &navrl_env::ObsSpace) -> PyResult<Obs> {
    let (features, automata) = if let Ok(d) = obs.cast::<PyDict>() {
        let f = d.get_item("features")?.ok_or_else(|| {
            errors::InputError::new_err("observation dict without a \"features\" entry")
        })?;
        let a = d.get_item("automata")?;
        (f, a)
    } else {
        (obs.clone(), None)
    };
    let np = obs.py().import("numpy")?;
    let f = np.call_method1("asarray", (features, "float32"))?;
    let f: PyReadonlyArray1<'_, f32> = f.call_method0("ravel")?.extract()?;
    let features = f.as_slice()?.to_vec();
    let automata: Vec<u32> = match a_or_none(automata) {
        Some(a) => {
            let a = np.call_method1("asarray", (a, "int64"))?;
            let a: PyReadonlyArray1<'_, i64> = a.call_method0("ravel")?.extract()?;
            a.as_slice()?
                .iter()
                .map(|&q| u32::try_from(q).unwrap_or(u32::MAX))
                .collect()
        }
        None => Vec::new(),
    };
    let o = Obs { features, automata };
    if o.features.len() != space.features.dim() || o.automata.len() != space.automata.len() {
        return Err(errors::InputError::new_err(format!(
            "observation with {} features and {} automaton states; the policy expects {} and {}",
            o.features.len(),
            o.automata.len(),
            space.features.dim(),
            space.automata.len()
        )));
    }
    if let Some(i) = o
        .automata
        .iter()
        .zip(&space.automata)
        .position(|(q, n)| (*q as usize) >= *n)
    {
        return Err(errors::InputError::new_err(format!(
            "automaton state {} of goal {i} is out of range (0..{})",
            o.automata[i], space.automata[i]
        )));
    }
    Ok(o)
}

fn a_or_none(a: Option<Bound<'_, PyAny>>) -> Option<Bound<'_, PyAny>> {
    a.filter(|x| !x.is_none())
}

/// An action as Python sees it: an int for a discrete space, a float32 array for a box.
pub fn action_to_py<'py>(py: Python<'py>, action: &Action) -> PyResult<Bound<'py, PyAny>> {
    match action {
        Action::Discrete(a) => Ok(a.into_pyobject(py)?.into_any()),
        Action::Continuous(v) => Ok(PyArray1::from_slice(py, v).into_any()),
    }
}

#[pymethods]
impl Policy {
    /// The action for `obs` (greedy when `deterministic`, else exploring as in training).
    #[pyo3(signature = (obs, deterministic=true))]
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
        deterministic: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let o = obs_from_py(obs, &self.obs_space)?;
        let mut agent = self
            .agent
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let action = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            agent.act(&o, !deterministic)
        }))
        .map_err(|p| errors::panic(p.as_ref()))?;
        action_to_py(py, &action)
    }

    /// The spaces, for building Gymnasium spaces on the Python side.
    fn spaces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spaces::describe(py, &self.obs_space, &self.action_space)
    }

    /// The algorithm's name (`"ppo"`, `"dqn"`, ...).
    #[getter]
    fn algorithm(&self) -> &'static str {
        self.name
    }

    /// Training episodes of the loaded checkpoint.
    #[getter]
    fn trained_episodes(&self) -> u64 {
        self.episodes
    }
}

/// The bindings' `_load`: a run folder's agent from its checkpoint.
#[pyfunction]
pub fn load(run_dir: PathBuf) -> PyResult<Policy> {
    let load = || -> Result<Policy, CliError> {
        let src = navrl_runner::evaluate::run_source(&run_dir, None, None)?;
        let env = setup::build_env(&src, Purpose::Eval)?;
        let (obs_space, action_space) = (env.observation_space(), env.action_space());
        let mut agent = setup::build_agent(&src, &obs_space, &action_space)?;
        let state =
            navrl_runner::checkpoint::load(&run_dir, agent.as_mut()).map_err(CliError::input)?;
        Ok(Policy {
            name: agent.name(),
            agent: Mutex::new(agent),
            obs_space,
            action_space,
            episodes: state.episodes_done,
        })
    };
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(load))
        .map_err(|p| errors::panic(p.as_ref()))?
        .map_err(|e| errors::cli(&e))
}

/// The bindings' `_experiment_cell`: one training of `navrl experiment ... --backend ray`,
/// run in a Ray worker by `navrl.sweep_ray` (`spec`: the plan's JSON for it). Returns the
/// value the trial reports to Tune.
#[pyfunction]
pub fn experiment_cell(py: Python<'_>, spec: String) -> PyResult<f64> {
    py.detach(|| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            navrl_runner::experiment::ray::run_cell(&spec)
        }))
    })
    .map_err(|p| errors::panic(p.as_ref()))?
    .map_err(|e| errors::cli(&e))
}
