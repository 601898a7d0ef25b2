//! The scalable benchmark families of the reference data (`shared/reference/ltlf/README.md`),
//! shared by `benches/compile.rs` and `examples/families.rs` (included with `#[path]`).

use navrl_logic::Logic;

/// `<(!c1)*; c1; ...; (!cn)*; cn>end`
pub fn seq_ldlf(n: usize) -> String {
    let items: Vec<String> = (1..=n).map(|i| format!("(!c{i})*; c{i}")).collect();
    format!("<{}>end", items.join("; "))
}

/// `!c1 U (c1 & X[!](!c2 U (c2 & ... (cn & last))))`, the exact LTLf form of `seq_ldlf`.
pub fn seq_ltlf(n: usize) -> String {
    let mut f = format!("(c{n} & last)");
    for i in (1..n).rev() {
        f = format!("(c{i} & X[!](!c{} U {f}))", i + 1);
    }
    format!("!c1 U {f}")
}

/// `F(p1) & ... & F(pn)`
pub fn conj_f(n: usize) -> String {
    (1..=n)
        .map(|i| format!("F(p{i})"))
        .collect::<Vec<_>>()
        .join(" & ")
}

/// `G(a1 -> F(b1)) & ... & G(an -> F(bn))`
pub fn response(n: usize) -> String {
    (1..=n)
        .map(|i| format!("G(a{i} -> F(b{i}))"))
        .collect::<Vec<_>>()
        .join(" & ")
}

/// The single-counter family from whitemech's finite-synthesis datasets (`tests/data`).
pub fn counter(n: usize) -> String {
    let path = format!(
        "{}/tests/data/counter_{n:02}.ltlf",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(path).expect("counter file")
}

/// A family: name, logic, formula generator.
pub type Family = (&'static str, Logic, fn(usize) -> String);

/// All five families, in the order of the reference README.
pub const ALL: [Family; 5] = [
    ("seq_ldlf", Logic::Ldlf, seq_ldlf),
    ("seq_ltlf", Logic::Ltlf, seq_ltlf),
    ("conj_f", Logic::Ltlf, conj_f),
    ("response", Logic::Ltlf, response),
    ("counter", Logic::Ltlf, counter),
];
