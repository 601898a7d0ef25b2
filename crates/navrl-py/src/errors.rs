//! The Python exceptions and how Rust errors map to them.
//!
//! | exception | base | raised for |
//! |---|---|---|
//! | `navrl.InputError` | `ValueError` | bad input: a config file, key or value, a map, a run folder, a missing file (the CLI's exit code 2); the message names the file and field |
//! | `navrl.FormulaError` | `navrl.InputError` | a malformed formula; `.column` is the 1-based column, the message has the CLI's caret line |
//! | `navrl.StateBudgetError` | `RuntimeError` | a formula whose automaton would pass `max_states` |
//! | `navrl.RunError` | `RuntimeError` | a run that failed for another reason (the CLI's exit code 1) |
//!
//! A panic in Rust code never reaches Python as a panic: the bindings check their inputs
//! first, and the batch calls that run environment code catch a panic and raise `RunError`.

use navrl_runner::CliError;
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    navrl,
    InputError,
    PyValueError,
    "Bad input: a malformed config, key, value, map, trace or run folder, or a missing file."
);
create_exception!(
    navrl,
    FormulaError,
    InputError,
    "A malformed LTLf/LDLf formula; `column` is the 1-based column of the fault."
);
create_exception!(
    navrl,
    StateBudgetError,
    PyRuntimeError,
    "The automaton of a formula would pass its state budget (`max_states`)."
);
create_exception!(
    navrl,
    RunError,
    PyRuntimeError,
    "A run (training, evaluation, stepping) that failed for a reason other than bad input."
);

/// The message of a [`CliError`] without the CLI's `error: ` prefix.
pub fn message(e: &CliError) -> String {
    let text = e.to_string();
    text.strip_prefix("error: ").unwrap_or(&text).to_string()
}

/// A [`CliError`] as a Python exception: bad input is [`InputError`], an interruption
/// `KeyboardInterrupt`, anything else [`RunError`].
pub fn cli(e: &CliError) -> PyErr {
    match e.code() {
        2 => InputError::new_err(message(e)),
        130 => PyKeyboardInterrupt::new_err(message(e)),
        _ => RunError::new_err(message(e)),
    }
}

/// A navrl-logic error: [`FormulaError`] (with `column`) for a malformed text,
/// [`StateBudgetError`] for a budget overrun, [`InputError`] otherwise (an unknown atom).
pub fn logic(py: Python<'_>, e: &navrl_logic::Error) -> PyErr {
    if e.is_budget() {
        return StateBudgetError::new_err(e.to_string());
    }
    if e.is_syntax() {
        let err = FormulaError::new_err(e.to_string());
        let column = e.column();
        // Setting an attribute on a fresh exception object cannot fail in practice; if it
        // did, the message still carries the column.
        let _ = err.value(py).setattr("column", column);
        return err;
    }
    InputError::new_err(e.to_string())
}

/// A panic caught from environment or agent code, as [`RunError`].
pub fn panic(payload: &(dyn std::any::Any + Send)) -> PyErr {
    let what = payload
        .downcast_ref::<&str>()
        .map(ToString::to_string)
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    RunError::new_err(format!(
        "internal error in navrl (please report it): {what}"
    ))
}

/// Registers the exceptions in the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("FormulaError", py.get_type::<FormulaError>())?;
    m.add("StateBudgetError", py.get_type::<StateBudgetError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    Ok(())
}
