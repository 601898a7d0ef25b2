//! `navrl.logic`: LTLf/LDLf formulas to minimal DFAs (navrl-logic), with the options of
//! `navrl dfa` / `navrl check`.

use crate::errors;
use navrl_logic::{Alphabet, Config, Dfa, Dialect, Letter, Logic, Semantics};
use pyo3::prelude::*;
use pyo3::types::PyFrozenSet;

/// A minimal complete DFA compiled from a formula. States are `0..num_states`; a letter is
/// the set of proposition names true at a step (names not among `propositions` are an error,
/// as in `navrl check`).
#[pyclass(module = "navrl.logic", name = "Dfa", frozen)]
#[derive(Debug)]
pub struct PyDfa {
    dfa: Dfa,
}

impl PyDfa {
    fn state(&self, state: i64) -> PyResult<u32> {
        u32::try_from(state)
            .ok()
            .filter(|q| (*q as usize) < self.dfa.num_states())
            .ok_or_else(|| {
                errors::InputError::new_err(format!(
                    "state {state} is not a state of this automaton (0..{})",
                    self.dfa.num_states()
                ))
            })
    }

    fn letter(&self, py: Python<'_>, labels: &Bound<'_, PyAny>) -> PyResult<Letter> {
        if labels.is_instance_of::<pyo3::types::PyString>() {
            return Err(errors::InputError::new_err(
                "labels must be a set of proposition names, not a string",
            ));
        }
        let mut names = Vec::new();
        for item in labels.try_iter()? {
            names.push(item?.extract::<String>()?);
        }
        self.dfa.letter(&names).map_err(|e| errors::logic(py, &e))
    }
}

#[pymethods]
impl PyDfa {
    /// How many states (the rejecting sink, if any, included).
    #[getter]
    fn num_states(&self) -> usize {
        self.dfa.num_states()
    }

    /// The initial state.
    #[getter]
    fn initial(&self) -> u32 {
        self.dfa.initial()
    }

    /// The accepting states, as a frozenset.
    #[getter]
    fn accepting<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyFrozenSet>> {
        let acc: Vec<u32> = (0..self.dfa.num_states() as u32)
            .filter(|&q| self.dfa.is_accepting(q))
            .collect();
        PyFrozenSet::new(py, &acc)
    }

    /// The proposition (atom) names, sorted.
    #[getter]
    fn propositions(&self) -> Vec<String> {
        self.dfa.atoms().to_vec()
    }

    /// The formula this automaton was compiled from.
    #[getter]
    fn formula(&self) -> Option<String> {
        self.dfa.formula().map(str::to_string)
    }

    /// The successor of `state` when the propositions `labels` (a set of names) are true.
    fn step(&self, py: Python<'_>, state: i64, labels: &Bound<'_, PyAny>) -> PyResult<u32> {
        let q = self.state(state)?;
        let l = self.letter(py, labels)?;
        Ok(self.dfa.step(q, &l))
    }

    /// The state reached from the initial state by reading `trace` (a list of sets of names).
    fn run(&self, py: Python<'_>, trace: &Bound<'_, PyAny>) -> PyResult<u32> {
        let mut q = self.dfa.initial();
        for step in trace.try_iter()? {
            let l = self.letter(py, &step?)?;
            q = self.dfa.step(q, &l);
        }
        Ok(q)
    }

    /// Whether the automaton accepts `trace` (a list of sets of proposition names).
    fn accepts(&self, py: Python<'_>, trace: &Bound<'_, PyAny>) -> PyResult<bool> {
        let q = self.run(py, trace)?;
        Ok(self.dfa.is_accepting(q))
    }

    /// Whether `state` is accepting.
    fn is_accepting(&self, state: i64) -> PyResult<bool> {
        Ok(self.dfa.is_accepting(self.state(state)?))
    }

    /// Whether no accepting state can be reached from `state`.
    fn is_sink(&self, state: i64) -> PyResult<bool> {
        Ok(self.dfa.is_sink(self.state(state)?))
    }

    /// The fewest steps from `state` to an accepting state (0 if it accepts), `None` for a sink.
    fn distance(&self, state: i64) -> PyResult<Option<u32>> {
        Ok(self.dfa.distance_to_accept(self.state(state)?))
    }

    /// The outgoing transitions of `state`: a list of `(guard, target)`, the guard a readable
    /// propositional formula over the propositions.
    fn transitions(&self, state: i64) -> PyResult<Vec<(String, u32)>> {
        Ok(self.dfa.transitions(self.state(state)?).collect())
    }

    /// JSON, as `navrl dfa --json` prints it.
    fn to_json(&self, py: Python<'_>) -> String {
        py.detach(|| self.dfa.to_json())
    }

    /// Graphviz DOT, as `navrl dfa --dot` prints it.
    fn to_dot(&self, py: Python<'_>) -> String {
        py.detach(|| self.dfa.to_dot())
    }

    /// HOA v1, as `navrl dfa --hoa` prints it.
    fn to_hoa(&self, py: Python<'_>) -> String {
        py.detach(|| self.dfa.to_hoa())
    }

    fn __repr__(&self) -> String {
        format!(
            "Dfa(formula={:?}, num_states={}, propositions={:?})",
            self.dfa.formula().unwrap_or(""),
            self.dfa.num_states(),
            self.dfa.atoms()
        )
    }

    fn __len__(&self) -> usize {
        self.dfa.num_states()
    }
}

fn parse_logic(formula: &str, logic: Option<&str>) -> PyResult<Logic> {
    match logic {
        None => Ok(Logic::guess(formula)),
        Some("ltlf") => Ok(Logic::Ltlf),
        Some("ldlf") => Ok(Logic::Ldlf),
        Some(other) => Err(errors::InputError::new_err(format!(
            "logic = {other:?}: expected \"ltlf\" or \"ldlf\" (or None to guess from the brackets)"
        ))),
    }
}

fn parse_alphabet(alphabet: &Bound<'_, PyAny>) -> PyResult<Alphabet> {
    if let Ok(name) = alphabet.extract::<String>() {
        return match name.as_str() {
            "all" => Ok(Alphabet::All),
            "at_most_one" | "at-most-one" => Ok(Alphabet::AtMostOne),
            other => Err(errors::InputError::new_err(format!(
                "alphabet = {other:?}: expected \"all\", \"at_most_one\" or a list of letters \
                 (each a set of proposition names)"
            ))),
        };
    }
    let mut letters = Vec::new();
    for letter in alphabet.try_iter().map_err(|_| {
        errors::InputError::new_err(
            "alphabet: expected \"all\", \"at_most_one\" or a list of letters (sets of names)",
        )
    })? {
        let mut names = Vec::new();
        for name in letter?.try_iter()? {
            names.push(name?.extract::<String>()?);
        }
        names.sort();
        letters.push(names);
    }
    Ok(Alphabet::Explicit(letters))
}

/// The compile configuration of the Python options.
fn config(
    formula: &str,
    logic: Option<&str>,
    dialect: &str,
    semantics: &str,
    alphabet: &Bound<'_, PyAny>,
    max_states: usize,
) -> PyResult<Config> {
    let dialect = match dialect {
        "lydia" => Dialect::Lydia,
        "ltlf2dfa" | "flloat" => Dialect::Ltlf2dfa,
        other => {
            return Err(errors::InputError::new_err(format!(
                "dialect = {other:?}: expected \"lydia\" or \"ltlf2dfa\""
            )));
        }
    };
    let semantics = match semantics {
        "lydia" => Semantics::Lydia,
        "nonempty" => Semantics::Nonempty,
        other => {
            return Err(errors::InputError::new_err(format!(
                "semantics = {other:?}: expected \"lydia\" or \"nonempty\""
            )));
        }
    };
    if max_states == 0 {
        return Err(errors::InputError::new_err("max_states must be at least 1"));
    }
    Ok(Config::new(parse_logic(formula, logic)?)
        .dialect(dialect)
        .semantics(semantics)
        .alphabet(parse_alphabet(alphabet)?)
        .max_states(max_states))
}

/// compile(formula, logic=None, dialect="lydia", semantics="lydia", alphabet="all",
/// max_states=200000) -> Dfa
///
/// Compiles an LTLf or LDLf formula to its minimal complete DFA (see `navrl dfa`).
#[pyfunction]
#[pyo3(signature = (formula, logic=None, dialect="lydia", semantics="lydia", alphabet=None, max_states=Config::DEFAULT_MAX_STATES))]
pub fn compile(
    py: Python<'_>,
    formula: &str,
    logic: Option<&str>,
    dialect: &str,
    semantics: &str,
    alphabet: Option<&Bound<'_, PyAny>>,
    max_states: usize,
) -> PyResult<PyDfa> {
    let all = pyo3::types::PyString::new(py, "all");
    let alphabet = alphabet.unwrap_or(all.as_any());
    let cfg = config(formula, logic, dialect, semantics, alphabet, max_states)?;
    let dfa = py
        .detach(|| cfg.compile(formula))
        .map_err(|e| errors::logic(py, &e))?;
    Ok(PyDfa { dfa })
}

/// check(formula, trace, logic=None, dialect="lydia", semantics="lydia", alphabet="all",
/// max_states=200000) -> bool
///
/// Whether the finite trace (a list of sets of proposition names) satisfies the formula
/// (see `navrl check`).
#[pyfunction]
#[pyo3(signature = (formula, trace, logic=None, dialect="lydia", semantics="lydia", alphabet=None, max_states=Config::DEFAULT_MAX_STATES))]
pub fn check(
    py: Python<'_>,
    formula: &str,
    trace: &Bound<'_, PyAny>,
    logic: Option<&str>,
    dialect: &str,
    semantics: &str,
    alphabet: Option<&Bound<'_, PyAny>>,
    max_states: usize,
) -> PyResult<bool> {
    let dfa = compile(py, formula, logic, dialect, semantics, alphabet, max_states)?;
    dfa.accepts(py, trace)
}

/// Registers `Dfa`, `compile` and `check`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyDfa>()?;
    m.add_function(wrap_pyfunction!(compile, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    Ok(())
}
