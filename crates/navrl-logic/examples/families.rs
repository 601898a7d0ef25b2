//! Compiles the benchmark families of the reference data (n = 1..10) once each and prints the
//! minimal state counts and construction times: a quick look; `cargo bench` measures properly.
//!
//! Run: `cargo run --release -p navrl-logic --example families [max_n]`

use navrl_logic::{Config, Logic};
use std::time::Instant;

fn seq_ldlf(n: usize) -> String {
    let items: Vec<String> = (1..=n).map(|i| format!("(!c{i})*; c{i}")).collect();
    format!("<{}>end", items.join("; "))
}

fn seq_ltlf(n: usize) -> String {
    let mut f = format!("(c{n} & last)");
    for i in (1..n).rev() {
        f = format!("(c{i} & X[!](!c{} U {f}))", i + 1);
    }
    format!("!c1 U {f}")
}

fn conj_f(n: usize) -> String {
    (1..=n)
        .map(|i| format!("F(p{i})"))
        .collect::<Vec<_>>()
        .join(" & ")
}

fn response(n: usize) -> String {
    (1..=n)
        .map(|i| format!("G(a{i} -> F(b{i}))"))
        .collect::<Vec<_>>()
        .join(" & ")
}

fn counter(n: usize) -> String {
    let path = format!(
        "{}/tests/data/counter_{n:02}.ltlf",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(path).expect("counter file")
}

/// A family: name, logic, formula generator.
type Family = (&'static str, Logic, fn(usize) -> String);

fn main() {
    let max_n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let families: [Family; 5] = [
        ("seq_ldlf", Logic::Ldlf, seq_ldlf),
        ("seq_ltlf", Logic::Ltlf, seq_ltlf),
        ("conj_f", Logic::Ltlf, conj_f),
        ("response", Logic::Ltlf, response),
        ("counter", Logic::Ltlf, counter),
    ];
    for (name, logic, make) in families {
        for n in 1..=max_n {
            let f = make(n);
            let raw = Config::new(logic)
                .minimize(false)
                .compile(&f)
                .expect("compiles");
            let t = Instant::now();
            let dfa = Config::new(logic).compile(&f).expect("compiles");
            let dt = t.elapsed();
            println!(
                "{name:9} n={n:2}  states {:6}  (explored {:6})  {:10.3} ms",
                dfa.num_states(),
                raw.num_states(),
                dt.as_secs_f64() * 1e3
            );
        }
    }
}
