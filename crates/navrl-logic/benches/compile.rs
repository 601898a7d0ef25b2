//! Construction time of minimal DFAs for the benchmark families of the reference data
//! (`seq_ldlf`, `seq_ltlf`, `conj_f`, `response`, `counter`), n = 1..10, plus the report's
//! three-colour formula and the per-step cost of a compiled automaton.
//!
//! Run: `cargo bench -p navrl-logic --bench compile` (filter with e.g. `-- counter`).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use navrl_logic::{Alphabet, Config, Letter, Logic};
use std::hint::black_box;
use std::time::Duration;

#[path = "common/families.rs"]
mod families;

fn families(c: &mut Criterion) {
    for (name, logic, make) in families::ALL {
        let mut g = c.benchmark_group(name);
        g.sample_size(10);
        g.warm_up_time(Duration::from_millis(200));
        g.measurement_time(Duration::from_secs(1));
        for n in 1..=10 {
            let f = make(n);
            let config = Config::new(logic);
            g.bench_with_input(BenchmarkId::from_parameter(n), &f, |b, f| {
                b.iter(|| config.compile(black_box(f)).expect("compiles"));
            });
        }
        g.finish();
    }
}

fn report(c: &mut Criterion) {
    let f = "<!red*; red; !yellow*; yellow; !blue*; blue>end";
    c.bench_function("three_colour_ldlf", |b| {
        b.iter(|| navrl_logic::compile(black_box(f), Logic::Ldlf).expect("compiles"));
    });
    let cfg = Config::new(Logic::Ldlf).alphabet(Alphabet::AtMostOne);
    c.bench_function("three_colour_ldlf_at_most_one", |b| {
        b.iter(|| cfg.compile(black_box(f)).expect("compiles"));
    });
    let dfa = navrl_logic::compile(f, Logic::Ldlf).expect("compiles");
    let letters: Vec<Letter> = (0..8u64).map(Letter::from_bits).collect();
    c.bench_function("step_table_1000", |b| {
        b.iter(|| {
            let mut q = dfa.initial();
            for i in 0..1000 {
                q = dfa.step(q, &letters[i & 7]);
            }
            black_box(q)
        });
    });
    let big = navrl_logic::compile(&families::counter(6), Logic::Ltlf).expect("compiles");
    assert!(
        big.atoms().len() > navrl_logic::TABLE_MAX_ATOMS,
        "no table: diagram walk"
    );
    let k = big.atoms().len();
    let letters: Vec<Letter> = (0..64u64)
        .map(|i| Letter::from_bits(i.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - k)))
        .collect();
    c.bench_function("step_diagram_1000", |b| {
        b.iter(|| {
            let mut q = big.initial();
            for i in 0..1000 {
                q = big.step(q, &letters[i & 63]);
            }
            black_box(q)
        });
    });
}

criterion_group!(benches, report, families);
criterion_main!(benches);
