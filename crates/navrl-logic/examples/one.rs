//! Compiles one formula (from the command line or a file) and prints its size and the time
//! taken: `cargo run --release -p navrl-logic --example one -- [--ldlf] [--repeat N] FORMULA|@FILE`.

use navrl_logic::{Config, Logic};
use std::time::Instant;

fn main() {
    let mut logic = Logic::Ltlf;
    let mut repeat = 1;
    let mut formula = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--ldlf" => logic = Logic::Ldlf,
            "--repeat" => repeat = args.next().and_then(|s| s.parse().ok()).unwrap_or(1),
            _ => formula = Some(a),
        }
    }
    let formula = formula.expect("a formula or @file");
    let text = match formula.strip_prefix('@') {
        Some(path) => std::fs::read_to_string(path).expect("readable file"),
        None => formula,
    };
    let t = Instant::now();
    let mut states = 0;
    for _ in 0..repeat {
        let dfa = Config::new(logic)
            .compile(&text)
            .unwrap_or_else(|e| panic!("{e}"));
        states = dfa.num_states();
    }
    let dt = t.elapsed().as_secs_f64() / f64::from(repeat);
    println!("{states} states, {:.3} ms", dt * 1e3);
}
