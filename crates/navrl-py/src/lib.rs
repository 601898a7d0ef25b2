//! # navrl-py: the Python package `navrl`
//!
//! The extension module `navrl._navrl`, built with PyO3 (stable ABI, CPython ≥ 3.9) by
//! maturin from `python/pyproject.toml`; the Python half of the package is `python/navrl/`.
//! `pip install ./python` builds and installs both.
//!
//! | module | what it binds |
//! |---|---|
//! | [`logic`] | `navrl.logic`: `compile`, `check`, `Dfa` (navrl-logic) |
//! | [`env`] | one environment as `navrl train` builds it (`navrl_runner::setup`) |
//! | [`vector`] | a batch stepped in Rust (`navrl_env::vector`) into preallocated NumPy arrays |
//! | [`run`] | `navrl.train`, `navrl.evaluate`, `navrl.load` (`navrl_runner`) |
//! | [`config`] | a config file or dict with keyword overrides, for the environments |
//! | [`spaces`] | spaces as plain values for Gymnasium |
//! | [`errors`] | Python exceptions for Rust errors |
//!
//! This crate holds no logic another front end would need: configs, environments, batches,
//! training and evaluation live in the library crates; what is here converts values and
//! errors, releases the GIL and catches panics.
//!
//! Linking: the crate is a `cdylib` without Rust tests, so `cargo clippy`/`cargo test` of the
//! workspace never embed libpython; maturin (≥ 1.9.4) sets `PYO3_BUILD_EXTENSION_MODULE` so
//! that the wheel does not link libpython either (PyO3 ≥ 0.27 has no `extension-module`
//! feature to turn on).

pub mod config;
pub mod env;
pub mod errors;
pub mod logic;
pub mod run;
pub mod spaces;
pub mod vector;

use pyo3::prelude::*;

/// The extension module `navrl._navrl`.
#[pymodule]
fn _navrl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    logic::register(m)?;
    m.add_class::<env::PyEnv>()?;
    m.add_class::<vector::PyVectorEnv>()?;
    m.add_class::<run::Policy>()?;
    m.add("_train", wrap_pyfunction!(run::train, m)?)?;
    m.add("_evaluate", wrap_pyfunction!(run::evaluate, m)?)?;
    m.add("_load", wrap_pyfunction!(run::load, m)?)?;
    m.add("_export", wrap_pyfunction!(run::export, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
