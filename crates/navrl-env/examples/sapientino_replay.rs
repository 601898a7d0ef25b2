//! Replays action sequences in Sapientino and prints every state, for the parity harness
//! `bench/sapientino_parity.py` (which replays the same sequences in gym-sapientino).
//!
//! ```text
//! cargo run --release -p navrl-env --example sapientino_replay < requests.jsonl
//! ```
//!
//! Each input line is one JSON object `{"config": {...}, "actions": [a0, a1, ...]}`, where
//! `config` is a [`SapientinoConfig`] (the runner's `[environment]` keys; missing keys take
//! their defaults). Each output line is one JSON object of arrays, index 0 the state after
//! `reset` and index t the state after action t − 1: `x`, `y`, `heading` (degrees), `v`,
//! `reward` (0 at reset), `label` (the colour a beep marked, or null). Floats are printed
//! with the shortest text that reads back to the same `f64`. A malformed line or config is
//! reported with its line number on stderr and the exit code is 2.

use navrl_env::sapientino::{Sapientino, SapientinoConfig};
use navrl_env::{Action, Env};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, Write};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Request {
    config: SapientinoConfig,
    actions: Vec<usize>,
}

#[derive(Serialize, Default)]
struct Trace {
    x: Vec<f64>,
    y: Vec<f64>,
    heading: Vec<f64>,
    v: Vec<f64>,
    reward: Vec<f64>,
    label: Vec<Option<String>>,
}

impl Trace {
    fn push(&mut self, env: &Sapientino, reward: f64, label: Option<String>) {
        let p = env.pose();
        self.x.push(p.x);
        self.y.push(p.y);
        self.heading.push(env.heading_degrees());
        self.v.push(env.velocity());
        self.reward.push(reward);
        self.label.push(label);
    }
}

fn replay(line: &str) -> Result<Trace, String> {
    let req: Request = serde_json::from_str(line).map_err(|e| e.to_string())?;
    let mut env = Sapientino::new(&req.config).map_err(|e| e.to_string())?;
    let props = env.propositions();
    let mut trace = Trace::default();
    env.reset(None);
    trace.push(&env, 0.0, None);
    for (t, &a) in req.actions.iter().enumerate() {
        if a >= 6 {
            return Err(format!("action {t} is {a}; Sapientino takes 0..=5"));
        }
        let s = env.step(&Action::Discrete(a));
        let label = s
            .info
            .labels
            .names(&props)
            .first()
            .map(|n| (*n).to_string());
        trace.push(&env, s.reward, label);
    }
    Ok(trace)
}

fn main() {
    let stdin = std::io::stdin();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for (i, line) in stdin.lock().lines().enumerate() {
        let line = line.unwrap_or_else(|e| {
            eprintln!("stdin: {e}");
            std::process::exit(2)
        });
        if line.trim().is_empty() {
            continue;
        }
        match replay(&line).and_then(|t| serde_json::to_string(&t).map_err(|e| e.to_string())) {
            Ok(json) => {
                if writeln!(out, "{json}").is_err() {
                    std::process::exit(1);
                }
            }
            Err(e) => {
                eprintln!("stdin line {}: {e}", i + 1);
                std::process::exit(2);
            }
        }
    }
    if out.flush().is_err() {
        std::process::exit(1);
    }
}
