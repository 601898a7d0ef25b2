//! `automata.json`: the temporal goals' automata, normalised for drawing.
//!
//! The file is a JSON array with one entry per temporal goal, in the order of
//! [`ReplayStep::automata`](navrl_env::replay::ReplayStep::automata):
//! `{ "name": "...", "formula": "...", "dfa": DFA }`, where `DFA` is navrl-logic's JSON export.
//! The reader takes what that export needs to say and is lenient about how it says it:
//!
//! | field | accepted forms |
//! |---|---|
//! | `states` | a count, or an array (its length; objects in it may carry `"accepting": true`) |
//! | `initial` | a state index (also `init`, `initial_state`; default 0) |
//! | `accepting` | an array of state indices (also `final`, `accepting_states`) |
//! | `sinks` (optional) | an array of state indices, drawn dashed |
//! | `formula` (optional) | used when the entry has none |
//! | `transitions` | an array of `{ "from", "to", "guard" }` (also `src`/`source`, `dst`/`target`, `label`/`condition`), or of `[from, guard, to]` triples, or one array (or object keyed by state) per source state of `{ "to", "guard" }` |
//!
//! A guard is shown as written (a string, or strings joined by ` | `); several transitions
//! between the same two states are merged into one edge whose guards are joined by ` | `.
//! An entry may say `"alphabet": "AtMostOne"` (navrl-env's `LabelAlphabet` of the
//! environment, as Sapientino's beeps are): guards are then rewritten for one-atom letters
//! (`!red` rather than `(!blue & !red) | (blue & !red & !yellow)`) and edges no such letter
//! can take are left out; see [`guard`](crate::guard).
//! Any state index out of range is an error naming the entry and field.

use crate::ReportError;
use serde::Serialize;
use serde_json::Value;
use std::path::Path;

/// One drawable edge: all the guards from `from` to `to`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Edge {
    /// Source state.
    pub from: u32,
    /// Target state.
    pub to: u32,
    /// Readable guard(s), joined by ` | ` (simplified when the goal's alphabet is
    /// `AtMostOne`).
    pub guard: String,
    /// The guard(s) as the file wrote them, joined by ` | `.
    pub raw: String,
}

/// One temporal goal's automaton, as the page draws it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Automaton {
    /// The goal's name.
    pub name: String,
    /// Its formula, as written.
    pub formula: String,
    /// Number of states (indices `0..states`).
    pub states: u32,
    /// The initial state.
    pub initial: u32,
    /// The accepting states, ascending.
    pub accepting: Vec<u32>,
    /// The sink states (non-accepting, no way out), if the export lists them (navrl-logic's
    /// `sinks`); the page otherwise takes states whose only edges are self-loops.
    pub sinks: Vec<u32>,
    /// The edges, sorted by `(from, to)`.
    pub edges: Vec<Edge>,
}

fn get<'a>(o: &'a serde_json::Map<String, Value>, keys: &[&str]) -> Option<&'a Value> {
    keys.iter().find_map(|k| o.get(*k))
}

fn guard_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Array(a) => a.iter().map(guard_text).collect::<Vec<_>>().join(" | "),
        Value::Null => "true".into(),
        other => other.to_string(),
    }
}

const FROM: [&str; 3] = ["from", "src", "source"];
const TO: [&str; 3] = ["to", "dst", "target"];
const GUARD: [&str; 5] = ["guard", "label", "condition", "symbol", "guards"];

/// Parses the text of an `automata.json`.
pub fn parse(text: &str, path: &Path) -> Result<Vec<Automaton>, ReportError> {
    let root: Value = serde_json::from_str(text).map_err(|e| ReportError::json(path, &e))?;
    let fe = |field: String, msg: &str| ReportError::field(path, field, msg);
    let Value::Array(entries) = root else {
        return Err(fe(
            String::new(),
            "expected an array with one entry per temporal goal",
        ));
    };
    let mut out = Vec::with_capacity(entries.len());
    for (i, entry) in entries.iter().enumerate() {
        let Some(o) = entry.as_object() else {
            return Err(fe(
                format!("[{i}]"),
                "expected an object { name, formula, dfa }",
            ));
        };
        let name = o
            .get("name")
            .and_then(Value::as_str)
            .map_or_else(|| format!("goal {i}"), str::to_string);
        // navrl-logic's export carries the formula too; the entry's own wins.
        let formula = o
            .get("formula")
            .or_else(|| o.get("dfa").and_then(|d| d.get("formula")))
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        let Some(dfa) = o.get("dfa").and_then(Value::as_object) else {
            return Err(fe(format!("[{i}].dfa"), "missing, or not an object"));
        };
        let at = |f: &str| format!("[{i}].dfa.{f}");
        let index = |v: &Value, field: String| -> Result<u32, ReportError> {
            v.as_u64()
                .and_then(|x| u32::try_from(x).ok())
                .ok_or_else(|| fe(field, "expected a state index (a non-negative integer)"))
        };
        let mut accepting = Vec::new();
        let states = match o_states(dfa) {
            Some(Value::Array(a)) => {
                for (k, s) in a.iter().enumerate() {
                    if s.get("accepting").and_then(Value::as_bool) == Some(true) {
                        accepting.push(k as u32);
                    }
                }
                a.len() as u32
            }
            Some(v) => index(v, at("states"))?,
            None => return Err(fe(at("states"), "missing")),
        };
        if states == 0 {
            return Err(fe(at("states"), "an automaton needs at least one state"));
        }
        let check = |s: u32, field: String| -> Result<u32, ReportError> {
            if s < states {
                Ok(s)
            } else {
                Err(fe(
                    field,
                    &format!("state {s} out of range (the automaton has {states} states)"),
                ))
            }
        };
        let initial = match get(dfa, &["initial", "init", "initial_state"]) {
            Some(v) => check(index(v, at("initial"))?, at("initial"))?,
            None => 0,
        };
        if let Some(v) = get(dfa, &["accepting", "final", "accepting_states"]) {
            let Some(a) = v.as_array() else {
                return Err(fe(at("accepting"), "expected an array of state indices"));
            };
            for (k, s) in a.iter().enumerate() {
                let f = format!("{}[{k}]", at("accepting"));
                accepting.push(check(index(s, f.clone())?, f)?);
            }
        }
        accepting.sort_unstable();
        accepting.dedup();
        let mut sinks = Vec::new();
        if let Some(v) = dfa.get("sinks") {
            let Some(a) = v.as_array() else {
                return Err(fe(at("sinks"), "expected an array of state indices"));
            };
            for (k, s) in a.iter().enumerate() {
                let f = format!("{}[{k}]", at("sinks"));
                sinks.push(check(index(s, f.clone())?, f)?);
            }
        }
        let mut raw: Vec<(u32, u32, String)> = Vec::new();
        let tr = get(dfa, &["transitions", "edges", "delta"]);
        let tf = |k: String| format!("{}{k}", at("transitions"));
        let mut per_state = |from: u32, list: &Value, base: String| -> Result<(), ReportError> {
            let Some(a) = list.as_array() else {
                return Err(fe(base, "expected an array of { to, guard }"));
            };
            for (k, t) in a.iter().enumerate() {
                let f = format!("{base}[{k}]");
                let to = t
                    .as_object()
                    .and_then(|t| get(t, &TO))
                    .ok_or_else(|| fe(f.clone(), "missing `to`"))?;
                let to = check(index(to, format!("{f}.to"))?, format!("{f}.to"))?;
                let guard = t
                    .as_object()
                    .and_then(|t| get(t, &GUARD))
                    .map_or_else(|| "true".into(), guard_text);
                raw.push((from, to, guard));
            }
            Ok(())
        };
        match tr {
            None => {}
            Some(Value::Object(m)) => {
                for (k, list) in m {
                    let f = tf(format!(".{k}"));
                    let from = k
                        .parse::<u32>()
                        .map_err(|_| fe(f.clone(), "keys must be state indices"))?;
                    per_state(check(from, f.clone())?, list, f)?;
                }
            }
            Some(Value::Array(a))
                if a.iter()
                    .all(|x| x.as_array().is_some_and(|y| y.iter().all(Value::is_object)))
                    && !a.is_empty() =>
            {
                for (from, list) in a.iter().enumerate() {
                    let f = tf(format!("[{from}]"));
                    per_state(check(from as u32, f.clone())?, list, f)?;
                }
            }
            Some(Value::Array(a)) => {
                for (k, t) in a.iter().enumerate() {
                    let f = tf(format!("[{k}]"));
                    let (from, to, guard) = match t {
                        Value::Object(t) => {
                            let from =
                                get(t, &FROM).ok_or_else(|| fe(f.clone(), "missing `from`"))?;
                            let to = get(t, &TO).ok_or_else(|| fe(f.clone(), "missing `to`"))?;
                            let g = get(t, &GUARD).map_or_else(|| "true".into(), guard_text);
                            (
                                index(from, format!("{f}.from"))?,
                                index(to, format!("{f}.to"))?,
                                g,
                            )
                        }
                        Value::Array(t) if t.len() == 3 => {
                            // [from, guard, to] or [from, to, guard]
                            if t[1].is_u64() {
                                (
                                    index(&t[0], f.clone())?,
                                    index(&t[1], f.clone())?,
                                    guard_text(&t[2]),
                                )
                            } else {
                                (
                                    index(&t[0], f.clone())?,
                                    index(&t[2], f.clone())?,
                                    guard_text(&t[1]),
                                )
                            }
                        }
                        _ => {
                            return Err(fe(f, "expected { from, to, guard } or [from, guard, to]"));
                        }
                    };
                    raw.push((check(from, f.clone())?, check(to, f)?, guard));
                }
            }
            Some(_) => return Err(fe(at("transitions"), "expected an array or an object")),
        }
        let at_most_one = match o.get("alphabet") {
            // `None`, `null`, or navrl-env's `LabelAlphabet::Explicit([...])`: drawn as written.
            None
            | Some(
                Value::Null
                | Value::Array(_)
                | Value::Object(_)
                | Value::Bool(_)
                | Value::Number(_),
            ) => false,
            Some(Value::String(s)) => {
                let s = s.to_ascii_lowercase().replace(['_', '-', ' '], "");
                match s.as_str() {
                    "atmostone" => true,
                    "any" | "all" => false,
                    _ => {
                        return Err(fe(
                            format!("[{i}].alphabet"),
                            "expected \"AtMostOne\" or \"Any\"",
                        ));
                    }
                }
            }
        };
        let atoms: Vec<String> = dfa
            .get("atoms")
            .and_then(Value::as_array)
            .map(|a| {
                a.iter()
                    .filter_map(Value::as_str)
                    .map(str::to_string)
                    .collect()
            })
            .unwrap_or_default();
        // Merge parallel transitions into one edge per (from, to).
        raw.sort_by_key(|a| (a.0, a.1));
        let mut edges: Vec<Edge> = Vec::new();
        let mut k = 0;
        while k < raw.len() {
            let (from, to) = (raw[k].0, raw[k].1);
            let mut guards: Vec<&str> = Vec::new();
            while k < raw.len() && (raw[k].0, raw[k].1) == (from, to) {
                if !guards.contains(&raw[k].2.as_str()) {
                    guards.push(&raw[k].2);
                }
                k += 1;
            }
            let joined = guards.join(" | ");
            let guard = if at_most_one {
                // An edge no one-atom letter can take is not drawn.
                match crate::guard::simplify_at_most_one(&guards, &atoms) {
                    Some(g) => g,
                    None => continue,
                }
            } else {
                joined.clone()
            };
            edges.push(Edge {
                from,
                to,
                guard,
                raw: joined,
            });
        }
        out.push(Automaton {
            name,
            formula,
            states,
            initial,
            accepting,
            sinks,
            edges,
        });
    }
    Ok(out)
}

fn o_states(dfa: &serde_json::Map<String, Value>) -> Option<&Value> {
    get(dfa, &["states", "num_states", "n_states"])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Result<Vec<Automaton>, ReportError> {
        parse(s, Path::new("automata.json"))
    }

    #[test]
    fn reads_edge_lists_and_merges_parallel_edges() {
        let a = p(
            r#"[{"name":"g","formula":"F a","dfa":{"states":2,"initial":0,"accepting":[1],
            "transitions":[{"from":0,"to":0,"guard":"!a"},{"from":0,"to":1,"guard":"a"},
                           {"from":1,"to":1,"guard":"a"},{"from":1,"to":1,"guard":"!a"}]}}]"#,
        )
        .unwrap();
        assert_eq!(a[0].states, 2);
        assert_eq!(a[0].accepting, [1]);
        assert_eq!(a[0].edges.len(), 3);
        assert_eq!(a[0].edges[2].guard, "a | !a");
    }

    #[test]
    fn reads_triples_and_per_state_lists() {
        let a = p(r#"[{"dfa":{"states":2,"transitions":[[0,"a",1],[1,"true",1]]}},
                      {"dfa":{"states":[{},{"accepting":true}],"transitions":[[{"to":1,"guard":["a","b"]}],[]]}}]"#)
        .unwrap();
        assert_eq!(a[0].name, "goal 0");
        assert_eq!(
            a[0].edges[0],
            Edge {
                from: 0,
                to: 1,
                guard: "a".into(),
                raw: "a".into(),
            }
        );
        assert_eq!(a[1].accepting, [1]);
        assert_eq!(a[1].edges[0].guard, "a | b");
    }

    #[test]
    fn errors_name_the_field() {
        let e = p(r#"[{"dfa":{"states":2,"transitions":[{"from":0,"to":5,"guard":"a"}]}}]"#)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "automata.json: field `[0].dfa.transitions[0]`: state 5 out of range (the automaton has 2 states)"
        );
        let e = p(r#"[{"name":"x"}]"#).unwrap_err();
        assert!(e.to_string().contains("`[0].dfa`"));
        let e = p("[{").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("automata.json:1:2: malformed JSON"),
            "{e}"
        );
    }
}
