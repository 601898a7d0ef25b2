//! Property tests: two independent implementations cross-checked on random formulas.
//!
//! - The compiled DFA (symbolic derivatives + symbolic minimisation) against the direct
//!   evaluator of the trace semantics (no automata), on every trace up to length 5 over the
//!   letters of two atoms, under both semantics and with the at-most-one alphabet.
//! - Minimality: the minimised automaton's size equals that of an explicit Moore minimisation of
//!   the unminimised automaton, and an explicit minimisation of the minimised one merges nothing.
//! - JSON round trips and printing/parsing round trips.

use navrl_logic::{Alphabet, Config, Dfa, Letter, Logic, Semantics};
use proptest::prelude::*;
use std::collections::HashMap;

fn ltlf() -> impl Strategy<Value = String> {
    ltlf_over("a", "b")
}

/// Random LTLf formulas over the atoms `x` and `y`.
fn ltlf_over(x: &'static str, y: &'static str) -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        Just(x),
        Just(y),
        Just(x),
        Just(y),
        Just("true"),
        Just("false"),
        Just("last"),
        Just("end"),
    ]
    .prop_map(String::from);
    leaf.prop_recursive(4, 20, 2, |inner| {
        let un = |op: &'static str| inner.clone().prop_map(move |x| format!("{op}({x})"));
        let bin = |op: &'static str| {
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| format!("({x} {op} {y})"))
        };
        prop_oneof![
            un("!"),
            un("X[!]"),
            un("X"),
            un("F"),
            un("G"),
            bin("&"),
            bin("|"),
            bin("->"),
            bin("<->"),
            bin("U"),
            bin("R"),
            bin("W"),
            bin("M"),
        ]
    })
}

fn ldlf() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        Just("tt"),
        Just("ff"),
        Just("<a>tt"),
        Just("<b>tt"),
        Just("end"),
        Just("last"),
        Just("a"),
        Just("true"),
    ]
    .prop_map(String::from);
    leaf.prop_recursive(4, 20, 2, |inner| {
        let re_leaf = prop_oneof![
            Just("a".to_string()),
            Just("!a".to_string()),
            Just("b".to_string()),
            Just("true".to_string()),
            Just("(a & !b)".to_string()),
            Just("false".to_string()),
            inner.clone().prop_map(|f| format!("({f})?")),
        ];
        let re = re_leaf.prop_recursive(3, 8, 2, |r| {
            prop_oneof![
                (r.clone(), r.clone()).prop_map(|(x, y)| format!("({x} ; {y})")),
                (r.clone(), r.clone()).prop_map(|(x, y)| format!("({x} + {y})")),
                r.prop_map(|x| format!("({x})*")),
            ]
        });
        let bin = |op: &'static str| {
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| format!("({x} {op} {y})"))
        };
        prop_oneof![
            inner.clone().prop_map(|x| format!("!({x})")),
            bin("&"),
            bin("|"),
            bin("->"),
            bin("<->"),
            (re.clone(), inner.clone()).prop_map(|(r, x)| format!("<{r}>({x})")),
            (re, inner).prop_map(|(r, x)| format!("[{r}]({x})")),
        ]
    })
}

/// Every trace of length at most `max_len` over the letters of `k` atoms.
fn all_traces(k: usize, max_len: usize) -> Vec<Vec<u64>> {
    let mut out = vec![vec![]];
    let mut frontier = vec![vec![]];
    for _ in 0..max_len {
        let mut next = Vec::new();
        for t in &frontier {
            for l in 0..(1u64 << k) {
                let mut t2: Vec<u64> = t.clone();
                t2.push(l);
                next.push(t2);
            }
        }
        out.extend(next.iter().cloned());
        frontier = next;
    }
    out
}

/// Letters over the global atoms {a, b} (bit 0 = a, bit 1 = b), renamed to `atoms`' indices.
fn letter_for(atoms: &[String], bits: u64) -> Letter {
    let mut l = Letter::empty();
    for (g, name) in ["a", "b"].iter().enumerate() {
        if bits >> g & 1 == 1 {
            if let Some(i) = atoms.iter().position(|x| x == name) {
                l.insert(i);
            }
        }
    }
    l
}

fn check_against_evaluator(formula: &str, logic: Logic) -> Result<(), TestCaseError> {
    let traces = all_traces(2, 5);
    for semantics in [Semantics::Lydia, Semantics::Nonempty] {
        let cfg = Config::new(logic).semantics(semantics);
        let f = cfg.parse(formula).expect("generated formulas parse");
        let dfa = cfg.compile(formula).expect("compiles");
        let raw = cfg
            .clone()
            .minimize(false)
            .compile(formula)
            .expect("compiles");
        let amo = cfg
            .clone()
            .alphabet(Alphabet::AtMostOne)
            .compile(formula)
            .expect("compiles");
        for t in &traces {
            let eval_trace: Vec<Letter> = t.iter().map(|&b| letter_for(f.atoms(), b)).collect();
            let want = f.holds(&eval_trace);
            let dt: Vec<Letter> = t.iter().map(|&b| letter_for(dfa.atoms(), b)).collect();
            prop_assert_eq!(
                dfa.accepts(&dt),
                want,
                "{} on {:?} ({:?})",
                formula,
                t,
                semantics
            );
            prop_assert_eq!(raw.accepts(&dt), want, "unminimised {} on {:?}", formula, t);
            let legal = dt.iter().all(|l| l.len() <= 1);
            prop_assert_eq!(
                amo.accepts(&dt),
                want && legal,
                "at-most-one {} on {:?}",
                formula,
                t
            );
        }
        check_minimal(&dfa, &raw)?;
        check_minimal(&amo, &amo)?;
        // JSON round trip keeps the behaviour.
        let back = Dfa::from_json(&dfa.to_json()).expect("own JSON loads");
        prop_assert!(same_behaviour(&dfa, &back));
        // Also with the at-most-one alphabet, whose guards are simplified under it.
        let back = Dfa::from_json(&amo.to_json()).expect("own JSON loads");
        prop_assert!(same_behaviour(&amo, &back), "{}", amo.to_json());
        // Printing and parsing again gives the same formula.
        let again = cfg.parse(&f.to_string()).expect("printed form parses");
        prop_assert_eq!(again.to_string(), f.to_string());
    }
    Ok(())
}

/// Explicit Moore minimisation: the number of Myhill–Nerode classes of `dfa`'s reachable states.
fn explicit_classes(dfa: &Dfa) -> usize {
    let k = dfa.atoms().len();
    let letters: Vec<Letter> = (0..(1u64 << k)).map(Letter::from_bits).collect();
    // Reachable states.
    let mut seen = vec![false; dfa.num_states()];
    let mut order = vec![dfa.initial()];
    seen[dfa.initial() as usize] = true;
    let mut i = 0;
    while i < order.len() {
        for l in &letters {
            let t = dfa.step(order[i], l);
            if !seen[t as usize] {
                seen[t as usize] = true;
                order.push(t);
            }
        }
        i += 1;
    }
    let mut class: HashMap<u32, usize> = order
        .iter()
        .map(|&q| (q, usize::from(dfa.is_accepting(q))))
        .collect();
    let mut count = class
        .values()
        .collect::<std::collections::HashSet<_>>()
        .len();
    loop {
        let mut sigs: HashMap<(usize, Vec<usize>), usize> = HashMap::new();
        let mut next = HashMap::new();
        for &q in &order {
            let sig: Vec<usize> = letters.iter().map(|l| class[&dfa.step(q, l)]).collect();
            let n = sigs.len();
            let id = *sigs.entry((class[&q], sig)).or_insert(n);
            next.insert(q, id);
        }
        let new_count = sigs.len();
        class = next;
        if new_count == count {
            return count;
        }
        count = new_count;
    }
}

fn check_minimal(dfa: &Dfa, raw: &Dfa) -> Result<(), TestCaseError> {
    prop_assert_eq!(explicit_classes(raw), dfa.num_states());
    prop_assert_eq!(explicit_classes(dfa), dfa.num_states());
    Ok(())
}

fn same_behaviour(x: &Dfa, y: &Dfa) -> bool {
    let k = x.atoms().len();
    x.atoms() == y.atoms()
        && x.num_states() == y.num_states()
        && x.initial() == y.initial()
        && (0..x.num_states() as u32).all(|q| {
            x.is_accepting(q) == y.is_accepting(q)
                && (0..(1u64 << k)).all(|b| {
                    let l = Letter::from_bits(b);
                    x.step(q, &l) == y.step(q, &l)
                })
        })
}

/// Whether `x` and `y` (over the same atoms) accept the same language: breadth-first over the
/// reachable pairs of states, every letter.
fn equivalent(x: &Dfa, y: &Dfa) -> bool {
    assert_eq!(x.atoms(), y.atoms());
    let letters: Vec<Letter> = (0..(1u64 << x.atoms().len()))
        .map(Letter::from_bits)
        .collect();
    let mut seen = std::collections::HashSet::new();
    let mut todo = vec![(x.initial(), y.initial())];
    seen.insert(todo[0]);
    while let Some((p, q)) = todo.pop() {
        if x.is_accepting(p) != y.is_accepting(q) {
            return false;
        }
        for l in &letters {
            let next = (x.step(p, l), y.step(q, l));
            if seen.insert(next) {
                todo.push(next);
            }
        }
    }
    true
}

/// A conjunction of parts over disjoint atoms goes through the product construction (and,
/// when every part passes the minimality conditions, skips minimisation): it must accept the
/// same language as the monolithic construction and have as many states as an explicit
/// minimisation of it.
fn check_product(parts: &[String]) -> Result<(), TestCaseError> {
    let formula = parts
        .iter()
        .map(|p| format!("({p})"))
        .collect::<Vec<_>>()
        .join(" & ");
    for semantics in [Semantics::Lydia, Semantics::Nonempty] {
        let cfg = Config::new(Logic::Ltlf).semantics(semantics);
        let dfa = cfg.compile(&formula).expect("compiles");
        let raw = cfg
            .clone()
            .minimize(false)
            .compile(&formula)
            .expect("compiles");
        prop_assert!(equivalent(&dfa, &raw), "{} ({:?})", formula, semantics);
        prop_assert_eq!(
            dfa.num_states(),
            explicit_classes(&raw),
            "{} ({:?})",
            formula,
            semantics
        );
        for q in 0..dfa.num_states() as u32 {
            prop_assert_eq!(
                dfa.distance_to_accept(q),
                explicit_distance(&dfa, q),
                "{}",
                formula
            );
            prop_assert_eq!(dfa.is_sink(q), dfa.distance_to_accept(q).is_none());
        }
    }
    Ok(())
}

/// The fewest letters from `q` to an accepting state, by breadth-first search forwards.
fn explicit_distance(dfa: &Dfa, q: u32) -> Option<u32> {
    let letters: Vec<Letter> = (0..(1u64 << dfa.atoms().len()))
        .map(Letter::from_bits)
        .collect();
    let mut seen = vec![false; dfa.num_states()];
    let mut frontier = vec![q];
    seen[q as usize] = true;
    let mut d = 0;
    while !frontier.is_empty() {
        if frontier.iter().any(|&p| dfa.is_accepting(p)) {
            return Some(d);
        }
        let mut next = Vec::new();
        for &p in &frontier {
            for l in &letters {
                let t = dfa.step(p, l);
                if !seen[t as usize] {
                    seen[t as usize] = true;
                    next.push(t);
                }
            }
        }
        frontier = next;
        d += 1;
    }
    None
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn products_of_independent_parts_are_minimal(
        f in ltlf_over("a", "b"),
        g in ltlf_over("c", "d"),
        h in prop_oneof![
            Just(None),
            ltlf_over("e", "e").prop_map(Some),
            Just(Some("F e".to_string())),
            Just(Some("G(e -> F c2)".to_string())),
        ],
    ) {
        let mut parts = vec![f, g];
        parts.extend(h);
        check_product(&parts)?;
    }

    #[test]
    fn ltlf_dfa_matches_the_semantics(f in ltlf()) {
        check_against_evaluator(&f, Logic::Ltlf)?;
    }

    #[test]
    fn ldlf_dfa_matches_the_semantics(f in ldlf()) {
        check_against_evaluator(&f, Logic::Ldlf)?;
    }
}

#[test]
fn products_where_parts_break_the_minimality_conditions() {
    // `a | X[!] true` has two states that differ only on the empty word, which `F b` merges
    // in the product; `last` has an accepting state without an accepting successor.
    for parts in [
        ["a | X[!] true", "F b"],
        ["last | a", "F b"],
        ["X[!] X[!] last", "G(b -> X[!] b)"],
        ["F a & G(a -> X b)", "c U d"],
    ] {
        check_product(&parts.map(String::from)).unwrap();
    }
}

#[test]
fn explicit_alphabet_restricts_letters() {
    let labels = vec![vec!["a".to_string()], vec!["b".to_string()], vec![]];
    let cfg = Config::new(Logic::Ltlf).alphabet(Alphabet::Explicit(labels));
    let f = cfg.parse("G(a -> F b)").unwrap();
    let dfa = cfg.compile("G(a -> F b)").unwrap();
    for t in all_traces(2, 5) {
        let tr: Vec<Letter> = t.iter().map(|&b| letter_for(dfa.atoms(), b)).collect();
        let legal = tr.iter().all(|l| l.len() <= 1);
        assert_eq!(dfa.accepts(&tr), legal && f.holds(&tr), "{t:?}");
    }
    assert_eq!(explicit_classes(&dfa), dfa.num_states());
    let back = Dfa::from_json(&dfa.to_json()).unwrap();
    assert!(same_behaviour(&dfa, &back));
}

#[test]
fn many_atoms_stay_symbolic() {
    // 40 atoms: 2^40 letters must never be enumerated.
    let f = (0..40)
        .map(|i| format!("F(p{i:02})"))
        .collect::<Vec<_>>()
        .join(" | ");
    let dfa = navrl_logic::compile(&f, Logic::Ltlf).unwrap();
    assert_eq!(dfa.num_states(), 2);
    let mut l = Letter::empty();
    l.insert(39);
    assert!(dfa.accepts(&[Letter::empty(), l]));
    assert!(!dfa.accepts(&[Letter::empty(), Letter::empty()]));
    assert_eq!(dfa.transitions(dfa.initial()).count(), 2);
}

#[test]
fn json_round_trip_with_operator_named_atoms() {
    // In LDLf, `U`, `X`, `F` are atom names; their guards must load back (found by fuzzing).
    let dfa = navrl_logic::compile("<U & !b>tt | [X]<F>tt", Logic::Ldlf).unwrap();
    let back = Dfa::from_json(&dfa.to_json()).unwrap();
    assert!(same_behaviour(&dfa, &back));
}

#[test]
fn at_most_one_exports_have_short_guards() {
    let f = "<!red*; red; !yellow*; yellow; !blue*; blue>end";
    let dfa = Config::new(Logic::Ldlf)
        .alphabet(Alphabet::AtMostOne)
        .compile(f)
        .unwrap();
    assert!(dfa.to_hoa().contains("[1] 2\n"), "{}", dfa.to_hoa());
    for q in 0..dfa.num_states() as u32 {
        for (guard, _) in dfa.transitions(q) {
            // At most one atom is true, so no guard needs a conjunction of positive literals.
            assert!(guard.len() <= "!blue & !red".len(), "{guard}");
        }
    }
    let back = Dfa::from_json(&dfa.to_json()).unwrap();
    assert_eq!(back.alphabet(), &Alphabet::AtMostOne);
    assert!(same_behaviour(&dfa, &back));
}
