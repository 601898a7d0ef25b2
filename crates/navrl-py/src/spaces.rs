//! Spaces as plain Python values, from which `navrl/_spaces.py` builds Gymnasium spaces.

use navrl_env::{ObsSpace, Space};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `{"features_low", "features_high", "automata", "action"}`: the feature bounds as float32
/// arrays, the automata's state counts, and the action space as `{"kind": "discrete", "n"}`
/// or `{"kind": "box", "low", "high"}`.
pub fn describe<'py>(
    py: Python<'py>,
    obs: &ObsSpace,
    action: &Space,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("features_low", PyArray1::from_slice(py, &obs.features.low))?;
    d.set_item(
        "features_high",
        PyArray1::from_slice(py, &obs.features.high),
    )?;
    d.set_item("automata", obs.automata.clone())?;
    let a = PyDict::new(py);
    match action {
        Space::Discrete { n } => {
            a.set_item("kind", "discrete")?;
            a.set_item("n", *n)?;
        }
        Space::Box(b) => {
            a.set_item("kind", "box")?;
            a.set_item("low", PyArray1::from_slice(py, &b.low))?;
            a.set_item("high", PyArray1::from_slice(py, &b.high))?;
        }
    }
    d.set_item("action", a)?;
    Ok(d)
}
