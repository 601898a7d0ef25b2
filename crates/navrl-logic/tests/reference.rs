//! The 256 reference cases of `tests/data/cases.jsonl` (copied from the shared reference data):
//! formulas from the test suites of Lydia, flloat and LTLf2DFA plus corner cases, with traces
//! every tool accepts or rejects, the empty-trace answers and the minimal DFA sizes.

use navrl_logic::{Config, Dfa, Dialect, Letter, Logic, Semantics};
use serde_json::Value;

fn cases() -> Vec<Value> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/cases.jsonl");
    let text = std::fs::read_to_string(path).expect("reference cases present");
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).expect("valid JSON line"))
        .collect()
}

fn trace(dfa: &Dfa, steps: &Value) -> Vec<Letter> {
    steps
        .as_array()
        .expect("trace is a list")
        .iter()
        .map(|step| {
            let names: Vec<&str> = step
                .as_array()
                .expect("step is a list")
                .iter()
                .map(|a| a.as_str().expect("atom name"))
                .collect();
            dfa.letter(&names).expect("trace atoms are the formula's")
        })
        .collect()
}

fn logic(c: &Value) -> Logic {
    match c["logic"].as_str() {
        Some("ltlf") => Logic::Ltlf,
        Some("ldlf") => Logic::Ldlf,
        other => panic!("unknown logic {other:?}"),
    }
}

/// Checks one automaton against a case's traces; returns the failures.
fn check_traces(id: &str, what: &str, dfa: &Dfa, c: &Value, empty: Option<bool>) -> Vec<String> {
    let mut fails = Vec::new();
    for (field, want) in [("traces_accept", true), ("traces_reject", false)] {
        for t in c[field].as_array().expect("trace list") {
            let tr = trace(dfa, t);
            if dfa.accepts(&tr) != want {
                fails.push(format!("{id} {what}: trace {t} should be {field}"));
            }
        }
    }
    if let Some(e) = empty {
        if dfa.accepts(&[]) != e {
            fails.push(format!("{id} {what}: empty trace should be accepted={e}"));
        }
    }
    fails
}

#[test]
fn every_reference_case_passes() {
    let cases = cases();
    assert_eq!(cases.len(), 256);
    let mut fails = Vec::new();
    for c in &cases {
        let id = c["id"].as_str().unwrap();
        let logic = logic(c);
        let lydia_text = c["formula_by_tool"]["lydia"].as_str().unwrap();
        let lydia_empty = c["empty_trace_accepted"]["lydia"].as_bool();
        // Lydia syntax, Lydia semantics: traces, empty trace, minimal size.
        match Config::new(logic).compile(lydia_text) {
            Err(e) => fails.push(format!("{id}: {lydia_text}: {e}")),
            Ok(dfa) => {
                fails.extend(check_traces(id, "lydia", &dfa, c, lydia_empty));
                let want = c["min_dfa_states_by_tool"]["lydia"]
                    .as_u64()
                    .or_else(|| c["min_dfa_states"].as_u64())
                    .unwrap();
                if dfa.num_states() as u64 != want {
                    fails.push(format!(
                        "{id}: {lydia_text}: {} states, Lydia's minimal DFA has {want}",
                        dfa.num_states()
                    ));
                }
            }
        }
        // Non-empty semantics: size and traces.
        match Config::new(logic)
            .semantics(Semantics::Nonempty)
            .compile(lydia_text)
        {
            Err(e) => fails.push(format!("{id} nonempty: {e}")),
            Ok(dfa) => {
                fails.extend(check_traces(id, "nonempty", &dfa, c, Some(false)));
                let want = c["min_dfa_states_nonempty_semantics"].as_u64().unwrap();
                if dfa.num_states() as u64 != want {
                    fails.push(format!(
                        "{id}: {lydia_text}: nonempty semantics gives {} states, want {want}",
                        dfa.num_states()
                    ));
                }
            }
        }
        // The formula as its source wrote it, in its own dialect.
        let dialect = match c["input_dialect"].as_str() {
            Some("lydia") => Dialect::Lydia,
            _ => Dialect::Ltlf2dfa,
        };
        let original = c["formula"].as_str().unwrap();
        match Config::new(logic).dialect(dialect).compile(original) {
            Err(e) => fails.push(format!("{id}: source form {original}: {e}")),
            Ok(dfa) => fails.extend(check_traces(id, "source form", &dfa, c, None)),
        }
        // The direct evaluator agrees on the same traces.
        let f = Config::new(logic).parse(lydia_text).unwrap();
        for (field, want) in [("traces_accept", true), ("traces_reject", false)] {
            for t in c[field].as_array().unwrap() {
                let tr: Vec<Letter> = t
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|s| {
                        let idx: Vec<usize> = s
                            .as_array()
                            .unwrap()
                            .iter()
                            .map(|a| {
                                let a = a.as_str().unwrap();
                                f.atoms().iter().position(|x| x == a).unwrap()
                            })
                            .collect();
                        Letter::from_indices(&idx)
                    })
                    .collect();
                if f.holds(&tr) != want {
                    fails.push(format!("{id}: evaluator on {t} should give {want}"));
                }
            }
        }
        if let Some(e) = lydia_empty {
            if f.holds(&[]) != e {
                fails.push(format!(
                    "{id}: evaluator on the empty trace should give {e}"
                ));
            }
        }
    }
    assert!(
        fails.is_empty(),
        "{} failures:\n{}",
        fails.len(),
        fails.join("\n")
    );
}
