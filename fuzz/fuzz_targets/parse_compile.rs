//! Fuzz target: parse and compile arbitrary text as LTLf and LDLf, in both dialects, with a
//! small state budget, then check the automaton against the direct evaluator on a few traces
//! and round-trip it through JSON; the same with the at-most-one alphabet. Any panic, hang or
//! disagreement is a bug.

#![no_main]

use libfuzzer_sys::fuzz_target;
use navrl_logic::{Alphabet, Config, Dfa, Dialect, Letter, Logic};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if text.len() > 512 {
        return;
    }
    for logic in [Logic::Ltlf, Logic::Ldlf] {
        for dialect in [Dialect::Lydia, Dialect::Ltlf2dfa] {
            let cfg = Config::new(logic).dialect(dialect).max_states(2_000);
            let Ok(formula) = cfg.parse(text) else {
                // Errors must render without panicking.
                let _ = cfg.compile(text).map_err(|e| e.to_string());
                continue;
            };
            let Ok(dfa) = cfg.compile(text) else {
                continue;
            };
            let k = dfa.atoms().len().min(16);
            // A few traces derived from the input bytes.
            for start in 0..data.len().min(8) {
                let trace: Vec<Letter> = data[start..]
                    .iter()
                    .take(6)
                    .map(|&b| Letter::from_bits(u64::from(b) & ((1u64 << k) - 1)))
                    .collect();
                if dfa.atoms().len() <= 16 {
                    assert_eq!(
                        dfa.accepts(&trace),
                        formula.holds(&trace),
                        "{text:?} on {trace:?}"
                    );
                }
            }
            let back = Dfa::from_json(&dfa.to_json()).expect("own JSON loads");
            assert_eq!(back.num_states(), dfa.num_states());
            let _ = dfa.to_dot();
            let _ = dfa.to_hoa();
            // The at-most-one alphabet: its guards are simplified with don't-cares, and its
            // JSON must load back with the same behaviour on every letter tried.
            let Ok(amo) = cfg.clone().alphabet(Alphabet::AtMostOne).compile(text) else {
                continue;
            };
            let back = Dfa::from_json(&amo.to_json()).expect("own at-most-one JSON loads");
            assert_eq!(back.num_states(), amo.num_states());
            for (i, &b) in data.iter().enumerate().take(64) {
                let l = Letter::from_bits(u64::from(b) & ((1u64 << k) - 1));
                let q = (i % amo.num_states()) as u32;
                assert_eq!(amo.step(q, &l), back.step(q, &l), "{text:?} state {q} letter {b}");
                if amo.atoms().len() <= 16 {
                    let legal = l.len() <= 1;
                    let trace = vec![l.clone(); 1 + i % 3];
                    assert_eq!(amo.accepts(&trace), legal && formula.holds(&trace), "{text:?}");
                }
            }
            let _ = amo.to_hoa();
        }
    }
});
