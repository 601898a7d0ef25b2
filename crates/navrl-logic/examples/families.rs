//! Compiles the benchmark families of the reference data (n = 1..10) once each and prints the
//! minimal state counts and construction times: a quick look; `cargo bench` measures properly.
//!
//! Run: `cargo run --release -p navrl-logic --example families [max_n]`

use navrl_logic::Config;
use std::time::Instant;

#[path = "../benches/common/families.rs"]
mod families;

fn main() {
    let max_n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    for (name, logic, make) in families::ALL {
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
