//! The batch behind `gymnasium.make_vec("navrl/...", num_envs=N)`: `navrl_env::vector::
//! VectorEnv` over the stack `navrl train` builds, stepped with the GIL released, writing
//! into NumPy arrays this object allocates once (`buffers()`), so no per-environment Python
//! object is made. `navrl/_vector.py` wraps it in a `gymnasium.vector.VectorEnv`.

use crate::config::env_source;
use crate::errors;
use crate::spaces;
use navrl_env::vector::{Actions, AutoresetMode, Slots, VectorEnv};
use navrl_env::{Env, Space};
use navrl_runner::setup::{self, Purpose};
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadwriteArray1, PyReadwriteArray2,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Mutex;

/// The preallocated result arrays.
struct Arrays {
    features: Py<PyArray2<f32>>,
    automata: Py<PyArray2<i64>>,
    rewards: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
    truncated: Py<PyArray1<bool>>,
    labels: Py<PyArray1<u64>>,
    success: Py<PyArray1<i8>>,
    has_final: Py<PyArray1<bool>>,
    final_features: Py<PyArray2<f32>>,
    final_automata: Py<PyArray2<i64>>,
    final_labels: Py<PyArray1<u64>>,
    final_success: Py<PyArray1<i8>>,
}

/// The Rust side of a navrl vector environment.
#[pyclass(module = "navrl", name = "_VectorEnv")]
pub struct PyVectorEnv {
    venv: Mutex<VectorEnv<Box<dyn Env + Send>>>,
    arrays: Arrays,
    propositions: Vec<String>,
    discrete: bool,
    action_dim: usize,
}

impl std::fmt::Debug for PyVectorEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PyVectorEnv").finish_non_exhaustive()
    }
}

/// Borrowed views of every array, held while a batch call runs.
struct Views<'py> {
    features: PyReadwriteArray2<'py, f32>,
    automata: PyReadwriteArray2<'py, i64>,
    rewards: PyReadwriteArray1<'py, f64>,
    terminated: PyReadwriteArray1<'py, bool>,
    truncated: PyReadwriteArray1<'py, bool>,
    labels: PyReadwriteArray1<'py, u64>,
    success: PyReadwriteArray1<'py, i8>,
    has_final: PyReadwriteArray1<'py, bool>,
    final_features: PyReadwriteArray2<'py, f32>,
    final_automata: PyReadwriteArray2<'py, i64>,
    final_labels: PyReadwriteArray1<'py, u64>,
    final_success: PyReadwriteArray1<'py, i8>,
}

fn contiguous<T>(r: Result<&mut [T], numpy::AsSliceError>) -> PyResult<&mut [T]> {
    r.map_err(|e| errors::RunError::new_err(format!("a result array is not contiguous: {e}")))
}

impl<'py> Views<'py> {
    fn new(py: Python<'py>, a: &Arrays) -> PyResult<Self> {
        let rw = |e: numpy::BorrowError| {
            errors::RunError::new_err(format!(
                "a result array is borrowed elsewhere (do not step from two threads): {e}"
            ))
        };
        Ok(Self {
            features: a.features.bind(py).try_readwrite().map_err(rw)?,
            automata: a.automata.bind(py).try_readwrite().map_err(rw)?,
            rewards: a.rewards.bind(py).try_readwrite().map_err(rw)?,
            terminated: a.terminated.bind(py).try_readwrite().map_err(rw)?,
            truncated: a.truncated.bind(py).try_readwrite().map_err(rw)?,
            labels: a.labels.bind(py).try_readwrite().map_err(rw)?,
            success: a.success.bind(py).try_readwrite().map_err(rw)?,
            has_final: a.has_final.bind(py).try_readwrite().map_err(rw)?,
            final_features: a.final_features.bind(py).try_readwrite().map_err(rw)?,
            final_automata: a.final_automata.bind(py).try_readwrite().map_err(rw)?,
            final_labels: a.final_labels.bind(py).try_readwrite().map_err(rw)?,
            final_success: a.final_success.bind(py).try_readwrite().map_err(rw)?,
        })
    }

    fn slots(&mut self) -> PyResult<Slots<'_>> {
        Ok(Slots {
            features: contiguous(self.features.as_slice_mut())?,
            automata: contiguous(self.automata.as_slice_mut())?,
            rewards: contiguous(self.rewards.as_slice_mut())?,
            terminated: contiguous(self.terminated.as_slice_mut())?,
            truncated: contiguous(self.truncated.as_slice_mut())?,
            labels: contiguous(self.labels.as_slice_mut())?,
            success: contiguous(self.success.as_slice_mut())?,
            has_final: contiguous(self.has_final.as_slice_mut())?,
            final_features: contiguous(self.final_features.as_slice_mut())?,
            final_automata: contiguous(self.final_automata.as_slice_mut())?,
            final_labels: contiguous(self.final_labels.as_slice_mut())?,
            final_success: contiguous(self.final_success.as_slice_mut())?,
        })
    }
}

fn vector_error(e: &navrl_env::vector::VectorError) -> PyErr {
    errors::InputError::new_err(e.to_string())
}

#[pymethods]
impl PyVectorEnv {
    /// `num_envs` environments of `kind` from one config (as `_Env` takes it), autoreset
    /// `mode` `"next_step"` or `"same_step"`, stepped on `threads` threads.
    #[new]
    #[pyo3(signature = (kind, config_path, config_json, overrides, num_envs, mode, threads, evaluation))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        kind: &str,
        config_path: Option<PathBuf>,
        config_json: Option<String>,
        overrides: &str,
        num_envs: usize,
        mode: &str,
        threads: usize,
        evaluation: bool,
    ) -> PyResult<Self> {
        let mode = match mode {
            "next_step" => AutoresetMode::NextStep,
            "same_step" => AutoresetMode::SameStep,
            other => {
                return Err(errors::InputError::new_err(format!(
                    "autoreset_mode {other:?}: navrl's vector environments support NEXT_STEP \
                     and SAME_STEP"
                )));
            }
        };
        if num_envs == 0 {
            return Err(errors::InputError::new_err("num_envs must be at least 1"));
        }
        if threads == 0 {
            return Err(errors::InputError::new_err("threads must be at least 1"));
        }
        let src = env_source(kind, config_path, config_json.as_deref(), overrides)
            .map_err(|e| errors::cli(&e))?;
        let purpose = if evaluation {
            Purpose::Eval
        } else {
            Purpose::Train
        };
        let mut envs = Vec::with_capacity(num_envs);
        for _ in 0..num_envs {
            envs.push(
                setup::build_env_with(&src, purpose, Some(false)).map_err(|e| errors::cli(&e))?,
            );
        }
        let propositions = envs[0].propositions();
        let mut venv = VectorEnv::new(envs, mode).map_err(|e| vector_error(&e))?;
        venv.set_threads(threads);
        let dim = venv.observation_space().features.dim();
        let goals = venv.observation_space().automata.len();
        let n = num_envs;
        let (discrete, action_dim) = match venv.action_space() {
            Space::Discrete { .. } => (true, 1),
            Space::Box(b) => (false, b.dim()),
        };
        let arrays = Arrays {
            features: PyArray2::zeros(py, [n, dim], false).unbind(),
            automata: PyArray2::zeros(py, [n, goals], false).unbind(),
            rewards: PyArray1::zeros(py, [n], false).unbind(),
            terminated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            truncated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            labels: PyArray1::zeros(py, [n], false).unbind(),
            success: PyArray1::from_vec(py, vec![-1i8; n]).unbind(),
            has_final: PyArray1::from_vec(py, vec![false; n]).unbind(),
            final_features: PyArray2::zeros(py, [n, dim], false).unbind(),
            final_automata: PyArray2::zeros(py, [n, goals], false).unbind(),
            final_labels: PyArray1::zeros(py, [n], false).unbind(),
            final_success: PyArray1::from_vec(py, vec![-1i8; n]).unbind(),
        };
        Ok(Self {
            venv: Mutex::new(venv),
            arrays,
            propositions,
            discrete,
            action_dim,
        })
    }

    /// The spaces of one environment (see `spaces::describe`).
    fn spaces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let v = self
            .venv
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        spaces::describe(py, v.observation_space(), v.action_space())
    }

    /// The proposition names, indexed as the labels' bits.
    #[getter]
    fn propositions(&self) -> Vec<String> {
        self.propositions.clone()
    }

    /// The result arrays every call writes into, by name (`features`, `automata`,
    /// `rewards`, `terminated`, `truncated`, `labels`, `success`, `has_final`,
    /// `final_features`, `final_automata`, `final_labels`, `final_success`).
    fn buffers<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let a = &self.arrays;
        let d = PyDict::new(py);
        d.set_item("features", a.features.bind(py))?;
        d.set_item("automata", a.automata.bind(py))?;
        d.set_item("rewards", a.rewards.bind(py))?;
        d.set_item("terminated", a.terminated.bind(py))?;
        d.set_item("truncated", a.truncated.bind(py))?;
        d.set_item("labels", a.labels.bind(py))?;
        d.set_item("success", a.success.bind(py))?;
        d.set_item("has_final", a.has_final.bind(py))?;
        d.set_item("final_features", a.final_features.bind(py))?;
        d.set_item("final_automata", a.final_automata.bind(py))?;
        d.set_item("final_labels", a.final_labels.bind(py))?;
        d.set_item("final_success", a.final_success.bind(py))?;
        Ok(d)
    }

    /// Resets the environments (those where `mask` is true, all without it), environment
    /// `i` with `seeds[i]`.
    #[pyo3(signature = (seeds=None, mask=None))]
    fn reset(
        &self,
        py: Python<'_>,
        seeds: Option<Vec<Option<u64>>>,
        mask: Option<PyReadonlyArray1<'_, bool>>,
    ) -> PyResult<()> {
        let mut views = Views::new(py, &self.arrays)?;
        let mask_vec: Option<Vec<bool>> = mask.map(|m| m.as_array().to_vec());
        let mut venv = self
            .venv
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let slots = views.slots()?;
        let venv = &mut *venv;
        py.detach(|| {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                venv.reset(seeds.as_deref(), mask_vec.as_deref(), slots)
            }))
        })
        .map_err(|p| errors::panic(p.as_ref()))?
        .map_err(|e| vector_error(&e))
    }

    /// Steps the batch with `actions` (int64 `(n,)` for discrete spaces, float32 `(n, dim)`
    /// for boxes), the GIL released; results land in `buffers()`.
    fn step(&self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut views = Views::new(py, &self.arrays)?;
        let mut venv = self
            .venv
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let venv = &mut *venv;
        if self.discrete {
            let a: PyReadonlyArray1<'_, i64> = actions.extract().map_err(|_| {
                errors::InputError::new_err("actions: expected an int64 array of shape (num_envs,)")
            })?;
            let a = a.as_slice()?;
            let slots = views.slots()?;
            py.detach(|| {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    venv.step(Actions::Discrete(a), slots)
                }))
            })
        } else {
            let a: numpy::PyReadonlyArray2<'_, f32> = actions.extract().map_err(|_| {
                errors::InputError::new_err(format!(
                    "actions: expected a float32 array of shape (num_envs, {})",
                    self.action_dim
                ))
            })?;
            let a = a.as_slice()?;
            let slots = views.slots()?;
            py.detach(|| {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    venv.step(Actions::Continuous(a), slots)
                }))
            })
        }
        .map_err(|p| errors::panic(p.as_ref()))?
        .map_err(|e| vector_error(&e))
    }
}
