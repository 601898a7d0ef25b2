//! # navrl-logic: LTLf and LDLf formulas to minimal DFAs
//!
//! This crate compiles temporal formulas over finite traces — LTLf and LDLf (De Giacomo &
//! Vardi, IJCAI 2013) — into **minimal, complete deterministic finite automata with symbolic
//! transitions**, exactly, natively in Rust. It knows nothing of reinforcement learning; navrl's
//! temporal-goal wrapper steps the automaton with the atoms an environment reports.
//!
//! ## Contents
//! - [Quick start](#quick-start)
//! - [Should I use this?](#should-i-use-this)
//! - [Syntax](#syntax) and [precedence](#precedence)
//! - [Semantics and the empty trace](#semantics-and-the-empty-trace)
//! - [Alphabets](#alphabets)
//! - [How it works](#how-it-works), [cost and worst cases](#cost-and-worst-cases)
//! - [Formats](#formats)
//!
//! ## Quick start
//! ```
//! use navrl_logic::{Alphabet, Config, Logic};
//! let dfa = Config::new(Logic::Ldlf)
//!     .alphabet(Alphabet::AtMostOne)
//!     .compile("<!red*; red; !yellow*; yellow; !blue*; blue>end")?;
//! let (red, yellow, blue) = (dfa.letter(&["red"])?, dfa.letter(&["yellow"])?, dfa.letter(&["blue"])?);
//! let none = navrl_logic::Letter::empty();
//! assert!(dfa.accepts(&[red.clone(), none.clone(), yellow.clone(), blue.clone()]));
//! assert!(!dfa.accepts(&[red.clone(), blue.clone()]));
//! // The hot path of a learner: one step per environment step, no allocation.
//! let q = dfa.step(dfa.initial(), &red);
//! assert_eq!(dfa.distance_to_accept(q), Some(2));
//! # Ok::<(), navrl_logic::Error>(())
//! ```
//! [`compile`] is the shortcut with every default: `navrl_logic::compile("G(a -> F b)",
//! Logic::Ltlf)`.
//!
//! ## Should I use this?
//! Use it to turn LTLf/LDLf goals into automata to step at run time (reward machines,
//! non-Markovian rewards, runtime monitors), or to check traces. The automata are minimal, so
//! they can be compared by size with Lydia's or MONA's, and their transitions are decision
//! diagrams over atoms, so formulas over dozens of atoms never enumerate `2^n` letters. It does
//! not do synthesis, ω-words (LTL on infinite traces) or past operators.
//!
//! ## Syntax
//! Lydia's syntax is the default ([`Dialect::Lydia`]); [`Dialect::Ltlf2dfa`] reads formulas
//! written for LTLf2DFA and flloat.
//!
//! | | Lydia (default) | LTLf2DFA / flloat |
//! |---|---|---|
//! | atoms | `[a-zA-Z_][a-zA-Z0-9_]*`, not a keyword | same |
//! | constants | `true false` (also `1 0`), `tt ff`, `end last` | same |
//! | connectives | `! ~`, `& &&`, `\| \|\|`, `-> =>`, `<-> <=>` | same |
//! | strong next | `X[!]` | `X`, `X[!]` |
//! | weak next | `X`, `N`, `WX` | `WX`, `N` |
//! | binary temporal | `U`, `R`, `W` (weak until), `M` (strong release) | same |
//! | unary temporal | `F`, `G` | same |
//! | LDLf | `<ρ>φ`, `[ρ]φ`; in `ρ`: a propositional formula (one step), a test `φ?`, `ρ;ρ`, `ρ+ρ`, `ρ*` | same, and the prefix test `?φ` |
//!
//! In LDLf a bare atom `a` at formula level is read as `<a>tt` and `true` as `<true>tt` (Lydia
//! rejects them); `tt`/`ff` are the constants that hold on every trace / none. In LTLf, `tt` and
//! `ff` are read as `true` and `false`, as Lydia does. Operator names (`X F G U R W M N WX`) are
//! keywords only in LTLf; in LDLf they are atoms.
//!
//! ## Precedence
//! From loosest to tightest; prefix operators (`!`, `X`, `F`, `G`, `<ρ>`, `[ρ]`, …) bind
//! tightest of all, so `F a & b` is `(F a) & b` and `!a U b` is `(!a) U b`.
//!
//! | dialect, logic | levels (loosest first); associativity |
//! |---|---|
//! | Lydia, LTLf | `<->` (left), `->` (right), `U W` (left), `R M` (left), `\|` (left), `&` (left) |
//! | LTLf2DFA, LTLf | `<->` (left), `->` (left), `\|`, `&`, `U W` (right), `R M` (right) |
//! | LDLf (Lydia; `->` left in LTLf2DFA) | `<->`, `->` (right), `\|`, `&`, then prefix |
//! | regexes | `+` (left), `;` (left), postfix `*`, postfix `?`; a step's propositional formula binds tightest |
//!
//! So in Lydia `a & b U c` is `(a & b) U c` and `a U b U c` is `(a U b) U c`; in LTLf2DFA
//! `a & b U c` is `a & (b U c)`. `<!red*; red>end` is `<((!red)*) ; red>end`.
//! Formulas nest at most [`MAX_DEPTH`] levels (operators and parentheses); deeper input is an
//! error with its column, never a stack overflow.
//!
//! ## Semantics and the empty trace
//! A trace is a finite sequence of letters (sets of true atoms). On non-empty traces the
//! semantics is the textbook one: `X[!]φ` needs a next step, `Xφ` holds at the last step,
//! `last` holds at the last step, `end` never holds at a step. The tools disagree on the *empty*
//! trace; [`Semantics::Lydia`] (the default) gives Lydia v0.1.3's answers, derived from its
//! translation of LTLf into LDLf (an atom is `<a>tt`, `true` is `<true>tt`, `φ U ψ` is
//! `<(φ?;true)*>(ψ ∧ ¬end)`, …):
//!
//! - false on the empty trace: atoms, `true`, `false`, `X[!]φ`, `φ U ψ`, `F φ`, `φ M ψ`,
//!   `last`, `<ρ>φ` unless `ρ` can match by tests alone, `ff`;
//! - true on the empty trace: `Xφ` (weak), `φ R ψ`, `G φ`, `φ W ψ`, `end`, `tt`, `[ρ]φ` unless a
//!   test-only match of `ρ` reaches `¬φ`;
//! - `!`, `&`, `|`, `->`, `<->` are classical, so `!a`, `!true` and `a -> b` accept it.
//!
//! [`Semantics::Nonempty`] follows flloat: traces have at least one step, so the automaton
//! rejects the empty trace and is otherwise the same (it may need one more state, a copy of the
//! initial one).
//!
//! ## Alphabets
//! [`Alphabet::All`] (the default) allows every set of atoms at a step. [`Alphabet::AtMostOne`]
//! allows at most one atom per step (Sapientino beeps one colour at a time) and
//! [`Alphabet::Explicit`] lists the possible letters. The automaton is then minimal for the
//! language "traces over the declared letters that satisfy the formula": **a letter outside the
//! declared alphabet (e.g. two atoms at once under `AtMostOne`) leads to the rejecting sink**,
//! which is added if the formula itself has none. Automata over a restricted alphabet are often
//! smaller, which is what learners that condition on the automaton state want.
//!
//! ## How it works
//! 1. `syntax`: a Pratt parser builds the syntax tree (nesting bounded by [`MAX_DEPTH`]).
//! 2. `construct`: LTLf is translated into LDLf; formulas are hash-consed; the reachable states
//!    are explored as *symbolic Brzozowski derivatives*: a state is a BDD (`bdd`, our own small
//!    ROBDD package) over one obligation variable per diamond subformula, and a step substitutes
//!    each variable by its unfolding (with De Giacomo–Vardi markers for stars over test-only
//!    loops). The letter part of the resulting BDD is the state's transition function, a
//!    decision diagram over atoms. Obligation variables are numbered depth-first over the
//!    closure and atoms by first occurrence, which keeps related variables adjacent.
//! 3. `product`: a top-level conjunction of parts with pairwise disjoint atoms (`F p1 & F p2`,
//!    `G(a1 -> F b1) & G(a2 -> F b2)`) is compiled part by part (parts equal up to renaming of
//!    atoms once) and combined by the product construction, whose decision diagrams are the
//!    parts' diagrams chained. When every part passes two explicit checks (each accepting
//!    state has an accepting successor; distinct states differ on infinitely many words) the
//!    product is provably minimal once its sink tuples are merged, and is not minimised again
//!    (the proof is in the `product` module's source docs); otherwise it is minimised.
//! 4. `minimize`: Moore/Sigref partition refinement where a state's signature is its decision
//!    diagram relabelled by target classes (hash-consed), recomputed only for states whose
//!    successors changed class. Exact and symbolic.
//! 5. [`Dfa`]: decision diagrams for stepping, plus a dense table for small alphabets (built
//!    by the first step).
//!
//! Every formula is checked in the tests against a direct evaluator of the semantics (no
//! automata, [`Formula::holds`]) on every trace up to length 5, minimality against an explicit
//! Moore minimisation, and all 256 reference cases gathered from Lydia's, flloat's and
//! LTLf2DFA's test suites (state counts equal to Lydia's, with the empty trace and without).
//!
//! ## Cost and worst cases
//! Minimal DFAs for LTLf/LDLf can be doubly exponential in the formula: `F(a & X^n b)`-like
//! counting formulas need `2^n` states, and the binary counter of the benchmarks has `6·2^n+3`
//! states at size `n`. The construction explores the states of the derivative automaton (each
//! a canonical BDD), costs one memoised BDD composition per state, and stops with an error at
//! [`Config::max_states`] explored states or [`MAX_BDD_NODES`] BDD nodes instead of running out
//! of memory. Minimisation costs O(decision nodes + reverse edges) per round for the states it
//! revisits, rounds being at most one more than the length of the longest shortest word that
//! tells two states apart (1,025 rounds for the counter at n = 10); the worst case is quadratic.
//! Stepping costs one table load for at most [`TABLE_MAX_ATOMS`] atoms (and at most
//! [`TABLE_MAX_ENTRIES`] table entries), else at most one bit test per atom.
//!
//! Known limits: conjunctions whose parts share atoms pay for pushing every part's next-step
//! constraints through the other parts' letter tests (the BDD has all letters above all
//! obligations); the variable orders are fixed heuristics, with no dynamic reordering; long
//! flat chains (`a & a & … & a` with more than [`MAX_DEPTH`] operands) are rejected as too deep.
//! Measured numbers are in `bench-notes/logic.md` (`cargo bench -p navrl-logic`).
//!
//! ## Formats
//! [`Dfa::to_json`] / [`Dfa::from_json`] (also `serde`), [`Dfa::to_dot`], [`Dfa::to_hoa`].
//! Guards are written as irredundant sums of products (Minato–Morreale ISOP on BDDs), or the
//! negation of one when that is shorter. Under a restricted alphabet the undeclared letters
//! are don't-cares, so `AtMostOne` guards read like `red`, `!red` or `!blue & !red`, and the
//! edges that only undeclared letters take (into the sink) are left out; the JSON then names
//! its `alphabet`, and [`Dfa::from_json`] sends undeclared letters back to the sink. HOA output
//! under a restricted alphabet is not `complete` (undeclared letters have no edge) and carries
//! a `navrl-alphabet` header.
#![deny(missing_docs)]

mod bdd;
mod construct;
mod dfa;
mod error;
mod eval;
mod guard;
mod hash;
mod letter;
mod minimize;
mod product;
mod syntax;

pub use dfa::{Dfa, StateId, TABLE_MAX_ATOMS, TABLE_MAX_ENTRIES};
pub use error::Error;
pub use letter::Letter;
pub use syntax::MAX_DEPTH;

use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::fmt;

/// The most BDD nodes one compilation may create (about 12 bytes each, plus tables).
pub const MAX_BDD_NODES: usize = 1 << 23;

/// Which logic a formula is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Logic {
    /// Linear temporal logic on finite traces.
    Ltlf,
    /// Linear dynamic logic on finite traces.
    Ldlf,
}

impl Logic {
    /// The logic a formula is most likely written in: LDLf when it uses LDLf's modal brackets
    /// `<...>` or `[...]` (outside `<->`, `<=>` and `X[!]`), else LTLf. What `navrl dfa` and
    /// the Python package assume when no logic is given.
    ///
    /// ```
    /// use navrl_logic::Logic;
    /// assert_eq!(Logic::guess("<!red*; red>end"), Logic::Ldlf);
    /// assert_eq!(Logic::guess("a <-> X[!] b"), Logic::Ltlf);
    /// ```
    pub fn guess(formula: &str) -> Logic {
        let s = formula
            .replace("<->", "")
            .replace("<=>", "")
            .replace("[!]", "");
        if s.contains('<') || s.contains('[') {
            Logic::Ldlf
        } else {
            Logic::Ltlf
        }
    }
}

/// Whose concrete syntax to read (see the crate docs' tables).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dialect {
    /// Lydia and pylogics: `X[!]` strong next, `X` weak next. The default.
    #[default]
    Lydia,
    /// LTLf2DFA and flloat: `X` strong next, `WX` weak next, other precedences.
    Ltlf2dfa,
}

/// What the empty trace means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Semantics {
    /// Lydia v0.1.3's answers, the empty trace included. The default.
    #[default]
    Lydia,
    /// Traces have at least one step (flloat): the empty trace is rejected.
    Nonempty,
}

/// Which letters can occur at a step.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Alphabet {
    /// Every set of atoms. The default.
    #[default]
    All,
    /// At most one atom true per step.
    AtMostOne,
    /// Exactly these letters, each the list of atoms true at the step (atoms not in the formula
    /// are added to the automaton's atoms).
    Explicit(Vec<Vec<String>>),
}

/// How to compile: the logic, dialect, semantics, alphabet and budget. Build it with
/// [`Config::new`] and the setters, then [`Config::compile`].
///
/// ```
/// use navrl_logic::{Config, Logic, Semantics};
/// let dfa = Config::new(Logic::Ltlf).semantics(Semantics::Nonempty).compile("G a")?;
/// assert_eq!(dfa.num_states(), 3); // with the empty trace allowed it is 2
/// # Ok::<(), navrl_logic::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Config {
    /// The logic. No default: LTLf and LDLf read some formulas differently.
    pub logic: Logic,
    /// The concrete syntax; default [`Dialect::Lydia`].
    pub dialect: Dialect,
    /// The empty-trace semantics; default [`Semantics::Lydia`].
    pub semantics: Semantics,
    /// The possible letters; default [`Alphabet::All`].
    pub alphabet: Alphabet,
    /// The most states the construction may explore before minimisation; default
    /// [`Config::DEFAULT_MAX_STATES`].
    pub max_states: usize,
    /// Whether to minimise; default true. Unminimised automata are for testing and study.
    pub minimize: bool,
}

impl Config {
    /// The default state budget.
    pub const DEFAULT_MAX_STATES: usize = 200_000;

    /// The defaults for `logic`.
    pub fn new(logic: Logic) -> Self {
        Self {
            logic,
            dialect: Dialect::Lydia,
            semantics: Semantics::Lydia,
            alphabet: Alphabet::All,
            max_states: Self::DEFAULT_MAX_STATES,
            minimize: true,
        }
    }

    /// Sets the concrete syntax.
    pub fn dialect(mut self, dialect: Dialect) -> Self {
        self.dialect = dialect;
        self
    }

    /// Sets the empty-trace semantics.
    pub fn semantics(mut self, semantics: Semantics) -> Self {
        self.semantics = semantics;
        self
    }

    /// Sets the possible letters.
    pub fn alphabet(mut self, alphabet: Alphabet) -> Self {
        self.alphabet = alphabet;
        self
    }

    /// Sets the state budget (at least 1).
    pub fn max_states(mut self, max_states: usize) -> Self {
        self.max_states = max_states.max(1);
        self
    }

    /// Sets whether to minimise.
    pub fn minimize(mut self, minimize: bool) -> Self {
        self.minimize = minimize;
        self
    }

    /// Parses a formula without compiling it.
    pub fn parse(&self, formula: &str) -> Result<Formula, Error> {
        let ast = syntax::parse(formula, self.logic, self.dialect)?;
        let mut atoms = BTreeSet::new();
        ast.atoms_into(&mut atoms);
        Ok(Formula {
            ast,
            logic: self.logic,
            semantics: self.semantics,
            atoms: atoms.into_iter().collect(),
        })
    }

    /// Compiles a formula into a complete DFA, minimal unless [`Config::minimize`] is off.
    pub fn compile(&self, formula: &str) -> Result<Dfa, Error> {
        let parsed = self.parse(formula)?;
        let mut atoms: BTreeSet<String> = parsed.atoms.iter().cloned().collect();
        if let Alphabet::Explicit(labels) = &self.alphabet {
            for l in labels {
                for a in l {
                    if !is_atom_name(a) {
                        return Err(Error::invalid(format!(
                            "alphabet label atom {a:?} is not an atom name ([a-zA-Z_][a-zA-Z0-9_]*)"
                        )));
                    }
                    atoms.insert(a.clone());
                }
            }
        }
        let atoms: Vec<String> = atoms.into_iter().collect();
        // Deeply nested formulas recurse deeply in the construction: give them a big stack.
        let mut dfa = if depth(&parsed.ast) > 64 {
            let this = self.clone();
            let text = formula.to_string();
            std::thread::Builder::new()
                .stack_size(1 << 28)
                .spawn(move || this.build(&parsed, atoms, &text))
                .map_err(|e| Error::invalid(format!("cannot start the compiler thread: {e}")))?
                .join()
                .map_err(|_| Error::invalid("the compiler thread panicked"))??
        } else {
            self.build(&parsed, atoms, formula)?
        };
        dfa.set_alphabet(self.alphabet.clone());
        Ok(dfa)
    }

    fn build(&self, parsed: &Formula, atoms: Vec<String>, text: &str) -> Result<Dfa, Error> {
        // Independent conjuncts: compile apart, then take the product (see `product`).
        if self.minimize && self.alphabet == Alphabet::All {
            if let Some(dfa) = self.build_product(parsed, &atoms, text)? {
                return Ok(dfa);
            }
        }
        let index = |a: &str| {
            atoms
                .binary_search_by(|x| x.as_str().cmp(a))
                .expect("every atom is collected")
        };
        // BDD variable order of the atoms: first occurrence in the formula (which keeps
        // related atoms such as `a1`, `b1` of `G(a1 -> F b1)` adjacent), then alphabet-only
        // atoms. Letter bits stay in sorted order; decision nodes record the atom index.
        let mut atom_of_level: Vec<u32> = parsed
            .ast
            .atoms_in_order()
            .iter()
            .map(|a| index(a) as u32)
            .collect();
        let mut level_of_atom = vec![u32::MAX; atoms.len()];
        for (l, &a) in atom_of_level.iter().enumerate() {
            level_of_atom[a as usize] = l as u32;
        }
        for (a, l) in level_of_atom.iter_mut().enumerate() {
            if *l == u32::MAX {
                *l = atom_of_level.len() as u32;
                atom_of_level.push(a as u32);
            }
        }
        let level = |a: &str| level_of_atom[index(a)];
        let mut b = construct::Builder::new(atoms.len());
        let f = b.translate(&parsed.ast, self.logic, &level);
        let alphabet = alphabet_bdd(&mut b.bdd, &self.alphabet, atoms.len(), &level);
        let raw = b.explore(
            f,
            alphabet,
            self.semantics,
            self.max_states,
            MAX_BDD_NODES,
            &atom_of_level,
        )?;
        drop(b);
        let formula = Some(text.to_string());
        if self.minimize {
            let m = minimize::minimize(&raw);
            Ok(Dfa::from_parts(
                atoms,
                m.initial,
                m.accepting,
                m.roots,
                m.nodes,
                formula,
            ))
        } else {
            Ok(Dfa::from_parts(
                atoms,
                raw.initial,
                raw.accepting,
                raw.roots,
                raw.nodes,
                formula,
            ))
        }
    }
}

impl Config {
    /// A top-level conjunction of parts over disjoint atoms, compiled part by part (each shape
    /// up to renaming of atoms once) and combined by the product construction; `None` when the
    /// formula does not split.
    fn build_product(
        &self,
        parsed: &Formula,
        atoms: &[String],
        text: &str,
    ) -> Result<Option<Dfa>, Error> {
        let Some(groups) = product::split(&parsed.ast) else {
            return Ok(None);
        };
        // Canonical part -> (its minimal automaton, whether it passes `product::exact`).
        let mut cache: hash::FxHashMap<syntax::Ast, usize> = hash::FxHashMap::default();
        let mut compiled: Vec<(Dfa, bool)> = Vec::new();
        let mut placed: Vec<(usize, Vec<u32>)> = Vec::with_capacity(groups.len());
        for g in groups {
            let order = g.atoms_in_order();
            let canon = product::canonical(&g, &order);
            let slot = if let Some(&i) = cache.get(&canon) {
                i
            } else {
                let mut names: Vec<String> =
                    (0..order.len()).map(product::canonical_atom).collect();
                names.sort();
                let part = Formula {
                    ast: canon.clone(),
                    logic: self.logic,
                    semantics: self.semantics,
                    atoms: names.clone(),
                };
                let dfa = self.build(&part, names, text)?;
                let exact = product::exact(&dfa);
                compiled.push((dfa, exact));
                cache.insert(canon, compiled.len() - 1);
                compiled.len() - 1
            };
            // Canonical atom `x{j}` stands for `order[j]`.
            let global = compiled[slot]
                .0
                .atoms()
                .iter()
                .map(|c| {
                    let j: usize = c[1..].parse().expect("canonical atom names");
                    atoms
                        .binary_search(&order[j])
                        .expect("part atoms are among the atoms") as u32
                })
                .collect();
            placed.push((slot, global));
        }
        let parts: Vec<product::Part<'_>> = placed
            .into_iter()
            .map(|(slot, global)| product::Part {
                dfa: &compiled[slot].0,
                global,
            })
            .collect();
        let Some((raw, distance)) = product::product(&parts, self.max_states)? else {
            return Ok(None);
        };
        let formula = Some(text.to_string());
        let atoms = atoms.to_vec();
        // Every compiled shape is used by some part.
        if compiled.iter().all(|(_, exact)| *exact) {
            // Minimal already (see `product`): no minimisation pass, and (P1) the distance of
            // a tuple to acceptance is its parts' largest.
            return Ok(Some(Dfa::with_distances(
                atoms,
                raw.initial,
                raw.accepting,
                raw.roots,
                raw.nodes,
                formula,
                distance,
            )));
        }
        let m = minimize::minimize(&raw);
        Ok(Some(Dfa::from_parts(
            atoms,
            m.initial,
            m.accepting,
            m.roots,
            m.nodes,
            formula,
        )))
    }
}

/// Compiles `formula` with every default ([`Config::new`]).
///
/// ```
/// let dfa = navrl_logic::compile("a U b", navrl_logic::Logic::Ltlf)?;
/// assert_eq!(dfa.num_states(), 3);
/// # Ok::<(), navrl_logic::Error>(())
/// ```
pub fn compile(formula: &str, logic: Logic) -> Result<Dfa, Error> {
    Config::new(logic).compile(formula)
}

fn is_atom_name(a: &str) -> bool {
    let mut cs = a.chars();
    cs.next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && cs.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn depth(a: &syntax::Ast) -> usize {
    use syntax::{Ast, Regex};
    fn re(r: &Regex) -> usize {
        match r {
            Regex::Prop(a) | Regex::Test(a) => 1 + depth(a),
            Regex::Seq(a, b) | Regex::Alt(a, b) => 1 + re(a).max(re(b)),
            Regex::Star(a) => 1 + re(a),
        }
    }
    match a {
        Ast::True | Ast::False | Ast::Tt | Ast::Ff | Ast::End | Ast::Last | Ast::Atom(_) => 1,
        Ast::Not(x) | Ast::Next(x) | Ast::WeakNext(x) | Ast::Eventually(x) | Ast::Always(x) => {
            1 + depth(x)
        }
        Ast::And(x, y)
        | Ast::Or(x, y)
        | Ast::Implies(x, y)
        | Ast::Equiv(x, y)
        | Ast::Until(x, y)
        | Ast::Release(x, y)
        | Ast::WeakUntil(x, y)
        | Ast::StrongRelease(x, y) => 1 + depth(x).max(depth(y)),
        Ast::Diamond(r, x) | Ast::Boxed(r, x) => 1 + re(r).max(depth(x)),
    }
}

fn alphabet_bdd(
    bdd: &mut bdd::Bdd,
    alphabet: &Alphabet,
    n: usize,
    index: &dyn Fn(&str) -> u32,
) -> bdd::NodeId {
    match alphabet {
        Alphabet::All => bdd::TRUE,
        Alphabet::AtMostOne => {
            // Bottom-up: `zero` = no atom seen yet at this level, `one` = one seen.
            let (mut zero, mut one) = (bdd::TRUE, bdd::TRUE);
            for v in (0..n as u32).rev() {
                let z = bdd.mk(v, zero, one);
                let o = bdd.mk(v, one, bdd::FALSE);
                zero = z;
                one = o;
            }
            zero
        }
        Alphabet::Explicit(labels) => {
            let mut any = bdd::FALSE;
            for l in labels {
                let mut bits = vec![false; n];
                for a in l {
                    bits[index(a) as usize] = true;
                }
                let mut cube = bdd::TRUE;
                for v in (0..n).rev() {
                    cube = if bits[v] {
                        bdd.mk(v as u32, bdd::FALSE, cube)
                    } else {
                        bdd.mk(v as u32, cube, bdd::FALSE)
                    };
                }
                any = bdd.or(any, cube);
            }
            any
        }
    }
}

/// A parsed formula, with a direct evaluator of its semantics (no automaton).
///
/// ```
/// use navrl_logic::{Config, Letter, Logic};
/// let f = Config::new(Logic::Ltlf).parse("a U b")?;
/// assert_eq!(f.atoms(), ["a", "b"]);
/// let (a, b) = (Letter::from_indices(&[0]), Letter::from_indices(&[1]));
/// assert!(f.holds(&[a.clone(), b]));
/// assert!(!f.holds(&[a]));
/// # Ok::<(), navrl_logic::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Formula {
    ast: syntax::Ast,
    logic: Logic,
    semantics: Semantics,
    atoms: Vec<String>,
}

impl Formula {
    /// The atoms, sorted; bit `i` of a [`Letter`] passed to [`Formula::holds`] is `atoms()[i]`.
    pub fn atoms(&self) -> &[String] {
        &self.atoms
    }

    /// The logic it was parsed as.
    pub fn logic(&self) -> Logic {
        self.logic
    }

    /// Whether `trace` satisfies the formula, by direct evaluation of the semantics. Cost grows
    /// with the square of the trace length: meant for checking, not for long traces.
    pub fn holds(&self, trace: &[Letter]) -> bool {
        if trace.is_empty() && self.semantics == Semantics::Nonempty {
            return false;
        }
        let atoms = &self.atoms;
        let index = |a: &str| {
            atoms
                .binary_search_by(|x| x.as_str().cmp(a))
                .expect("atom of this formula")
        };
        eval::Eval {
            trace,
            index: &index,
            logic: self.logic,
            memo: std::cell::RefCell::default(),
        }
        .holds(&self.ast, 0)
    }
}

/// Fully parenthesised, in Lydia's syntax.
impl fmt::Display for Formula {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.ast.fmt(f)
    }
}
