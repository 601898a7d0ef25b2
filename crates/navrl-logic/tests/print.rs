//! The whole-automaton listing (`Dfa::all_transitions`, shared by the exports and `navrl dfa`)
//! equals the per-state one, under every alphabet.

use navrl_logic::{Alphabet, Config, Logic};

#[test]
fn all_transitions_equal_the_per_state_transitions() {
    let cases = [
        (
            "<!red*; red; !yellow*; yellow; !blue*; blue>end",
            Logic::Ldlf,
        ),
        (
            "G(a1 -> F(b1)) & G(a2 -> F(b2)) & G(a3 -> F(b3))",
            Logic::Ltlf,
        ),
        ("F(a & X[!] b) | (c U d)", Logic::Ltlf),
        ("true", Logic::Ltlf),
    ];
    for (formula, logic) in cases {
        for alphabet in [Alphabet::All, Alphabet::AtMostOne] {
            let dfa = Config::new(logic)
                .alphabet(alphabet.clone())
                .compile(formula)
                .unwrap();
            let all = dfa.all_transitions();
            assert_eq!(all.len(), dfa.num_states());
            for (q, ts) in all.iter().enumerate() {
                let one: Vec<_> = dfa.transitions(q as u32).collect();
                assert_eq!(&one, ts, "{formula} ({alphabet:?}), state {q}");
            }
            // The JSON export lists exactly these transitions.
            let json: serde_json::Value = serde_json::from_str(&dfa.to_json()).unwrap();
            let listed = json["transitions"].as_array().unwrap().len();
            assert_eq!(listed, all.iter().map(Vec::len).sum::<usize>(), "{formula}");
        }
    }
}
