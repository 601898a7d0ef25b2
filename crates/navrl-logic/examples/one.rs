//! Compiles one formula (from the command line or a file) and prints its size and the time
//! taken: `cargo run --release -p navrl-logic --example one -- [--ldlf] [--repeat N] FORMULA|@FILE`;
//! prints the median and the fastest of the N runs, and the time of each export
//! (`to_json`, `to_dot`, `to_hoa`, `all_transitions`: what `navrl dfa` prints) beside it.

use navrl_logic::{Config, Logic};
use std::time::Instant;

fn main() {
    let mut logic = Logic::Ltlf;
    let mut repeat: usize = 1;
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
    let mut times = Vec::with_capacity(repeat);
    let mut last = None;
    for _ in 0..repeat {
        let t = Instant::now();
        let dfa = Config::new(logic)
            .compile(&text)
            .unwrap_or_else(|e| panic!("{e}"));
        times.push(t.elapsed().as_secs_f64());
        last = Some(dfa);
    }
    let dfa = last.expect("at least one run");
    let states = dfa.num_states();
    times.sort_by(f64::total_cmp);
    let (min, median) = (times[0], times[times.len() / 2]);
    println!(
        "{states} states, {:.3} ms median, {:.3} ms min ({repeat} runs)",
        median * 1e3,
        min * 1e3
    );
    let time = |f: &dyn Fn() -> usize| {
        let t = Instant::now();
        let bytes = f();
        (t.elapsed().as_secs_f64() * 1e3, bytes)
    };
    for (name, ms) in [
        ("json", time(&|| dfa.to_json().len())),
        ("dot", time(&|| dfa.to_dot().len())),
        ("hoa", time(&|| dfa.to_hoa().len())),
        ("text", time(&|| dfa.all_transitions().len())),
    ] {
        println!("export {name}: {:.3} ms ({} bytes/items)", ms.0, ms.1);
    }
}
