//! The [`Dfa`] type: a minimal complete DFA whose transitions are decision diagrams over atoms.
//!
//! Each state owns a root edge into one shared, hash-consed graph of decision nodes; a node tests
//! one atom and an edge either points to another node or is a leaf naming the target state.
//! Along any path each atom is tested at most once, in an order fixed for the automaton, so a
//! step costs at most one test per atom, and the guards of a state are disjoint and cover every
//! letter. When the alphabet is small (at most [`TABLE_MAX_ATOMS`] atoms and a table of at most
//! [`TABLE_MAX_ENTRIES`] entries), [`Dfa::step`] instead reads a dense `states × 2^atoms` table:
//! one indexed load. The table is built by the first `step` (one write per entry, at most 1 MB),
//! not by the compiler, so automata that are only exported or checked never pay for it.
//!
//! Formats: [`Dfa::to_json`] / [`Dfa::from_json`] (readable guards, loadable back; the `serde`
//! impls use the same shape), [`Dfa::to_dot`] (Graphviz) and [`Dfa::to_hoa`] (the Hanoi Omega
//! Automata format v1; see its doc for how finite-word acceptance is written).

use crate::bdd::{Bdd, FALSE, NodeId, TRUE};
use crate::construct::{DNode, DStore, Edge, LEAF, prop_bdd};
use crate::error::Error;
use crate::guard::{Guards, care_set};
use crate::letter::Letter;
use crate::minimize::Reverse;
use crate::{Alphabet, Dialect, Logic};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::sync::OnceLock;

/// A state of a [`Dfa`]: `0..dfa.num_states()`.
pub type StateId = u32;

/// The most atoms for which [`Dfa::step`] uses a dense table.
pub const TABLE_MAX_ATOMS: usize = 12;
/// The most entries (states × 2^atoms) of the dense step table.
pub const TABLE_MAX_ENTRIES: usize = 1 << 18;

/// A complete deterministic finite automaton over letters (sets of atoms), with symbolic
/// transitions. Built by [`crate::Config::compile`] (then minimal) or loaded with
/// [`Dfa::from_json`].
///
/// Letters are [`Letter`]s over [`Dfa::atoms`]: bit `i` is `atoms()[i]`; bits at or past
/// `atoms().len()` are ignored.
///
/// ```
/// let dfa = navrl_logic::compile("F(a & X[!] b)", navrl_logic::Logic::Ltlf).unwrap();
/// let a = dfa.letter(&["a"]).unwrap();
/// let b = dfa.letter(&["b"]).unwrap();
/// assert!(dfa.accepts(&[a.clone(), b.clone()]));
/// assert!(!dfa.accepts(&[b, a]));
/// assert_eq!(dfa.distance_to_accept(dfa.initial()), Some(2));
/// ```
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "DfaJson", into = "DfaJson")]
pub struct Dfa {
    atoms: Vec<String>,
    initial: StateId,
    accepting: Vec<bool>,
    roots: Vec<Edge>,
    nodes: Vec<DNode>,
    /// Derived: no accepting state is reachable.
    sink: Vec<bool>,
    /// Derived: fewest letters to an accepting state.
    distance: Vec<Option<u32>>,
    /// Derived: whether [`Dfa::step`] uses a dense table.
    has_table: bool,
    /// Derived, on the first [`Dfa::step`]: the dense successor table
    /// (`state << atoms | letter bits`).
    table: OnceLock<Vec<StateId>>,
    /// The formula this was compiled from, if any (kept in JSON and HOA output).
    formula: Option<String>,
    /// The declared alphabet (guards in exports are simplified for it).
    alphabet: Alphabet,
}

/// Equal automata have the same atoms, states, acceptance, diagrams and formula (derived data
/// such as the step table is not compared).
impl PartialEq for Dfa {
    fn eq(&self, other: &Self) -> bool {
        self.atoms == other.atoms
            && self.initial == other.initial
            && self.accepting == other.accepting
            && self.roots == other.roots
            && self.nodes == other.nodes
            && self.formula == other.formula
            && self.alphabet == other.alphabet
    }
}

impl Eq for Dfa {}

impl Dfa {
    /// Assembles a DFA from its parts and computes the derived data.
    pub(crate) fn from_parts(
        atoms: Vec<String>,
        initial: StateId,
        accepting: Vec<bool>,
        roots: Vec<Edge>,
        nodes: Vec<DNode>,
        formula: Option<String>,
    ) -> Self {
        let n = accepting.len();
        // Breadth-first from the accepting states over reverse edges: distances and sinks.
        let mut reverse = Reverse::new(&roots, &nodes);
        reverse.reset();
        let mut distance = vec![None; n];
        let mut frontier: Vec<u32> = (0..n as u32).filter(|&q| accepting[q as usize]).collect();
        for &q in &frontier {
            distance[q as usize] = Some(0);
        }
        let mut d = 0;
        while !frontier.is_empty() {
            d += 1;
            let mut next = Vec::new();
            for &q in &frontier {
                reverse.predecessors(q, |p| {
                    if distance[p as usize].is_none() {
                        distance[p as usize] = Some(d);
                        next.push(p);
                    }
                });
            }
            frontier = next;
        }
        Self::with_distances(atoms, initial, accepting, roots, nodes, formula, distance)
    }

    /// Assembles a DFA from its parts and its states' distances to acceptance (which must be
    /// right: [`Dfa::from_parts`] computes them).
    pub(crate) fn with_distances(
        atoms: Vec<String>,
        initial: StateId,
        accepting: Vec<bool>,
        roots: Vec<Edge>,
        nodes: Vec<DNode>,
        formula: Option<String>,
        distance: Vec<Option<u32>>,
    ) -> Self {
        let n = accepting.len();
        let sink = distance.iter().map(Option::is_none).collect();
        let k = atoms.len();
        Self {
            atoms,
            initial,
            accepting,
            roots,
            nodes,
            sink,
            distance,
            has_table: k <= TABLE_MAX_ATOMS && (n << k) <= TABLE_MAX_ENTRIES,
            table: OnceLock::new(),
            formula,
            alphabet: Alphabet::All,
        }
    }

    /// The dense step table, built on first use, if the alphabet is small enough.
    #[inline]
    fn table(&self) -> Option<&[StateId]> {
        if !self.has_table {
            return None;
        }
        let table = self.table.get_or_init(|| {
            let (n, k) = (self.num_states(), self.atoms.len());
            let mut table = vec![0; n << k];
            for q in 0..n {
                let row = &mut table[q << k..(q + 1) << k];
                fill_row(&self.nodes, self.roots[q], 0, 0, k as u32, row);
            }
            table
        });
        Some(table)
    }

    /// The root edge of `q`'s decision diagram.
    pub(crate) fn root(&self, q: StateId) -> Edge {
        self.roots[q as usize]
    }

    /// A decision node.
    pub(crate) fn node(&self, e: Edge) -> DNode {
        self.nodes[e as usize]
    }

    /// The atom names, sorted; bit `i` of a [`Letter`] stands for `atoms()[i]`.
    pub fn atoms(&self) -> &[String] {
        &self.atoms
    }

    /// How many states (the rejecting sink, if any, included).
    pub fn num_states(&self) -> usize {
        self.accepting.len()
    }

    /// The initial state.
    pub fn initial(&self) -> StateId {
        self.initial
    }

    /// The formula this automaton was compiled from, if known.
    pub fn formula(&self) -> Option<&str> {
        self.formula.as_deref()
    }

    /// Whether `q` is accepting. Panics if `q` is not a state.
    #[inline]
    pub fn is_accepting(&self, q: StateId) -> bool {
        self.accepting[q as usize]
    }

    /// Whether no accepting state is reachable from `q` (every continuation is rejected).
    #[inline]
    pub fn is_sink(&self, q: StateId) -> bool {
        self.sink[q as usize]
    }

    /// The fewest letters that lead from `q` to an accepting state (`Some(0)` if `q` accepts),
    /// `None` for a sink.
    #[inline]
    pub fn distance_to_accept(&self, q: StateId) -> Option<u32> {
        self.distance[q as usize]
    }

    /// The successor of `q` on `letter`. No allocation; one table load for small alphabets
    /// (the first call builds the table), else at most one bit test per atom. Panics if `q` is
    /// not a state.
    #[inline]
    pub fn step(&self, q: StateId, letter: &Letter) -> StateId {
        if let Some(table) = self.table() {
            let k = self.atoms.len();
            let mask = (1u64 << k) - 1;
            return table[((q as usize) << k) | (letter.low & mask) as usize];
        }
        self.walk(q, letter)
    }

    #[inline]
    fn walk(&self, q: StateId, letter: &Letter) -> StateId {
        let mut e = self.roots[q as usize];
        while e & LEAF == 0 {
            let n = &self.nodes[e as usize];
            e = if letter.contains(n.var as usize) {
                n.hi
            } else {
                n.lo
            };
        }
        e & !LEAF
    }

    /// The state reached from the initial state by reading `trace`.
    pub fn run(&self, trace: &[Letter]) -> StateId {
        trace.iter().fold(self.initial, |q, l| self.step(q, l))
    }

    /// Whether the automaton accepts `trace`.
    pub fn accepts(&self, trace: &[Letter]) -> bool {
        self.is_accepting(self.run(trace))
    }

    /// The letter with exactly the named atoms true; an unknown name is an error.
    pub fn letter<S: AsRef<str>>(&self, names: &[S]) -> Result<Letter, Error> {
        let mut l = Letter::empty();
        for name in names {
            let name = name.as_ref();
            match self.atoms.binary_search_by(|a| a.as_str().cmp(name)) {
                Ok(i) => l.insert(i),
                Err(_) => return Err(Error::unknown_atom(name, &self.atoms)),
            }
        }
        Ok(l)
    }

    /// Parses a trace written as steps separated by `;`, each the set of atoms true at it:
    /// `"{red}; {}; {yellow,blue}"`. Braces are optional when a step names at least one atom
    /// (`"red; yellow, blue"`); `{}` is a step with no atom true and the empty text is the empty
    /// trace. A name that is not one of [`Dfa::atoms`] is an error with its column.
    ///
    /// ```
    /// let dfa = navrl_logic::compile("F(a & X[!] b)", navrl_logic::Logic::Ltlf)?;
    /// let t = dfa.parse_trace("{a}; {}; {a, b}")?;
    /// assert_eq!(t.len(), 3);
    /// assert!(dfa.parse_trace("{a}; {c}").is_err());
    /// # Ok::<(), navrl_logic::Error>(())
    /// ```
    pub fn parse_trace(&self, text: &str) -> Result<Vec<Letter>, Error> {
        parse_trace(text, &self.atoms)
    }

    /// The outgoing transitions of `q`: one `(guard, target)` per target, the guard a readable
    /// propositional formula over the atoms: a disjunction of conjunctions of literals, e.g.
    /// `"red & !blue"`, `"true"`, or such a disjunction negated, `"!(a | b)"`, whichever is
    /// shorter (an irredundant cover, see the crate docs on formats). Over the full alphabet
    /// the guards are disjoint and cover every letter. Under a restricted [`Dfa::alphabet`]
    /// they are exact on the declared letters only (the others are don't-cares, so guards stay
    /// short, e.g. `"red"` rather than `"red & !yellow & !blue"`), and a target that only
    /// undeclared letters reach (the rejecting sink) is left out. To list every state, the
    /// exports ([`Dfa::to_json`], …) share one guard computation and are cheaper than calling
    /// this per state.
    pub fn transitions(&self, q: StateId) -> impl Iterator<Item = (String, StateId)> + '_ {
        let mut g = Guards::new(&self.nodes, &self.alphabet, &self.atoms);
        self.named_guards(&mut g, q).into_iter()
    }

    /// The transitions of every state, `all_transitions()[q]` as [`Dfa::transitions`]`(q)`
    /// gives them, computed with one shared guard computation (the way to list a whole
    /// automaton: per-state calls redo the shared sub-diagrams for each state).
    pub fn all_transitions(&self) -> Vec<Vec<(String, StateId)>> {
        let mut g = Guards::new(&self.nodes, &self.alphabet, &self.atoms);
        (0..self.num_states() as StateId)
            .map(|q| self.named_guards(&mut g, q))
            .collect()
    }

    /// The guards of `q` as text over atom names.
    fn named_guards(&self, g: &mut Guards<'_>, q: StateId) -> Vec<(String, StateId)> {
        g.of(self.roots[q as usize])
            .into_iter()
            .map(|(guard, t)| (guard.text(&|v| self.atoms[v as usize].clone()), t))
            .collect()
    }

    /// The declared alphabet the automaton was compiled for ([`Alphabet::All`] if loaded from
    /// JSON that names none). Letters outside it lead to the rejecting sink.
    pub fn alphabet(&self) -> &Alphabet {
        &self.alphabet
    }

    /// Sets the declared alphabet (by the compiler).
    pub(crate) fn set_alphabet(&mut self, alphabet: Alphabet) {
        self.alphabet = alphabet;
    }

    /// The automaton in Graphviz DOT: accepting states double circles, sinks grey.
    pub fn to_dot(&self) -> String {
        let mut s = String::from("digraph dfa {\n  rankdir=LR;\n  node [shape=circle];\n");
        if let Some(f) = &self.formula {
            let _ = writeln!(s, "  label={f:?};\n  labelloc=t;");
        }
        s.push_str("  __start [shape=point, label=\"\"];\n");
        let _ = writeln!(s, "  __start -> {};", self.initial);
        for q in 0..self.num_states() as StateId {
            let shape = if self.is_accepting(q) {
                "doublecircle"
            } else {
                "circle"
            };
            let style = if self.is_sink(q) {
                ", style=filled, fillcolor=lightgrey"
            } else {
                ""
            };
            let _ = writeln!(s, "  {q} [shape={shape}{style}];");
        }
        if self.alphabet != Alphabet::All {
            let _ = writeln!(
                s,
                "  // guards hold for the declared alphabet ({}); other letters lead to the sink",
                alphabet_name(&self.alphabet)
            );
        }
        for (q, ts) in self.all_transitions().into_iter().enumerate() {
            for (guard, t) in ts {
                let _ = writeln!(s, "  {q} -> {t} [label={guard:?}];");
            }
        }
        s.push_str("}\n");
        s
    }

    /// The automaton as JSON: `atoms`, `states` (how many), `initial`, `accepting` (state ids),
    /// `sinks`, `formula`, and `transitions` as `{"from", "guard", "to"}` objects with readable
    /// guards. [`Dfa::from_json`] reads it back.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&DfaJson::of(self)).expect("plain data serialises")
    }

    /// Loads an automaton written by [`Dfa::to_json`] (or by hand in the same shape). The guards
    /// of each state must be disjoint and cover every letter.
    pub fn from_json(text: &str) -> Result<Dfa, Error> {
        let j: DfaJson = serde_json::from_str(text).map_err(|e| {
            Error::invalid(format!(
                "malformed automaton JSON at line {}, column {}: {e}",
                e.line(),
                e.column()
            ))
        })?;
        Dfa::try_from(j)
    }

    /// The automaton in the Hanoi Omega-Automata format (HOA v1). HOA has no finite-word
    /// acceptance, so this follows the usual convention for automata over finite words: the
    /// states of acceptance set 0 (`Acceptance: 1 Inf(0)`, state-based) are the accepting
    /// states, and a finite word is accepted when its run ends in one. Guards use the `AP`
    /// indices (`[0&!1]`).
    pub fn to_hoa(&self) -> String {
        let mut s = String::from("HOA: v1\n");
        if let Some(f) = &self.formula {
            let _ = writeln!(s, "name: {f:?}");
        }
        let _ = writeln!(s, "States: {}", self.num_states());
        let _ = writeln!(s, "Start: {}", self.initial);
        let _ = write!(s, "AP: {}", self.atoms.len());
        for a in &self.atoms {
            let _ = write!(s, " {a:?}");
        }
        s.push('\n');
        s.push_str("acc-name: Buchi\nAcceptance: 1 Inf(0)\n");
        if self.alphabet == Alphabet::All {
            s.push_str(
                "properties: trans-labels explicit-labels state-acc deterministic complete\n",
            );
        } else {
            // Undeclared letters have no edge (the run dies, i.e. it is rejected), so the
            // automaton is not complete over all letters; the guards overlap only on them.
            s.push_str("properties: trans-labels explicit-labels state-acc\n");
            let tag = match self.alphabet {
                Alphabet::AtMostOne => "at_most_one",
                _ => "explicit",
            };
            let _ = writeln!(s, "navrl-alphabet: {tag:?}");
        }
        s.push_str("--BODY--\n");
        let mut g = Guards::new(&self.nodes, &self.alphabet, &self.atoms);
        for q in 0..self.num_states() as StateId {
            if self.is_accepting(q) {
                let _ = writeln!(s, "State: {q} {{0}}");
            } else {
                let _ = writeln!(s, "State: {q}");
            }
            for (guard, t) in g.of(self.roots[q as usize]) {
                let _ = writeln!(s, "[{}] {t}", guard.hoa());
            }
        }
        s.push_str("--END--\n");
        s
    }
}

/// Fills the dense row of the letters agreeing with `values` on the bits of `mask`, from edge
/// `e`. Each path of the diagram fixes some bits; its leaf fills every letter that agrees with
/// them, so the work is one write per row entry.
fn fill_row(nodes: &[DNode], e: Edge, mask: usize, values: usize, k: u32, row: &mut [StateId]) {
    if e & LEAF != 0 {
        let target = e & !LEAF;
        let free = ((1usize << k) - 1) & !mask;
        // Enumerate the subsets of `free` (Gosper-free trick: sub = (sub - free) & free).
        let mut sub = 0usize;
        loop {
            row[values | sub] = target;
            if sub == free {
                break;
            }
            sub = (sub.wrapping_sub(free)) & free;
        }
        return;
    }
    let node = nodes[e as usize];
    let bit = 1usize << node.var;
    fill_row(nodes, node.lo, mask | bit, values, k, row);
    fill_row(nodes, node.hi, mask | bit, values | bit, k, row);
}

/// A short name of a restricted alphabet for comments and headers.
fn alphabet_name(a: &Alphabet) -> String {
    match a {
        Alphabet::All => "all".into(),
        Alphabet::AtMostOne => "at most one atom per step".into(),
        Alphabet::Explicit(l) => format!("{} explicit letters", l.len()),
    }
}

/// The JSON (and serde) shape of a [`Dfa`].
#[derive(Debug, Clone, Serialize, Deserialize)]
struct DfaJson {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    formula: Option<String>,
    atoms: Vec<String>,
    states: usize,
    initial: StateId,
    accepting: Vec<StateId>,
    #[serde(default)]
    sinks: Vec<StateId>,
    /// The declared alphabet; absent means every letter.
    #[serde(default, skip_serializing_if = "is_all")]
    alphabet: Alphabet,
    transitions: Vec<TransitionJson>,
}

fn is_all(a: &Alphabet) -> bool {
    *a == Alphabet::All
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct TransitionJson {
    from: StateId,
    guard: String,
    to: StateId,
}

impl From<Dfa> for DfaJson {
    fn from(d: Dfa) -> Self {
        DfaJson::of(&d)
    }
}

impl DfaJson {
    fn of(d: &Dfa) -> Self {
        let n = d.num_states() as StateId;
        let transitions = d
            .all_transitions()
            .into_iter()
            .enumerate()
            .flat_map(|(q, ts)| {
                ts.into_iter().map(move |(guard, to)| TransitionJson {
                    from: q as StateId,
                    guard,
                    to,
                })
            })
            .collect();
        DfaJson {
            formula: d.formula.clone(),
            atoms: d.atoms.clone(),
            states: d.num_states(),
            initial: d.initial,
            accepting: (0..n).filter(|&q| d.is_accepting(q)).collect(),
            sinks: (0..n).filter(|&q| d.is_sink(q)).collect(),
            alphabet: d.alphabet.clone(),
            transitions,
        }
    }
}

impl TryFrom<DfaJson> for Dfa {
    type Error = Error;

    fn try_from(j: DfaJson) -> Result<Self, Error> {
        let n = j.states;
        if n == 0 {
            return Err(Error::invalid(
                "automaton JSON: \"states\" must be at least 1",
            ));
        }
        if n >= LEAF as usize {
            return Err(Error::invalid("automaton JSON: too many states"));
        }
        let mut atoms = j.atoms.clone();
        atoms.sort();
        atoms.dedup();
        if atoms != j.atoms {
            return Err(Error::invalid(
                "automaton JSON: \"atoms\" must be sorted and without duplicates",
            ));
        }
        let check = |q: StateId, field: &str| {
            if (q as usize) < n {
                Ok(())
            } else {
                Err(Error::invalid(format!(
                    "automaton JSON: {field} names state {q}, but there are only {n} states"
                )))
            }
        };
        check(j.initial, "\"initial\"")?;
        let mut accepting = vec![false; n];
        for &q in &j.accepting {
            check(q, "\"accepting\"")?;
            accepting[q as usize] = true;
        }
        let index = |a: &str| {
            atoms
                .binary_search_by(|x| x.as_str().cmp(a))
                .map(|i| i as u32)
        };
        let mut bdd = Bdd::new();
        let mut guards: Vec<Vec<(NodeId, StateId)>> = vec![Vec::new(); n];
        for (k, t) in j.transitions.iter().enumerate() {
            check(t.from, &format!("transition {k}'s \"from\""))?;
            check(t.to, &format!("transition {k}'s \"to\""))?;
            // Read guards with LDLf's lexicon: there, `U`, `X`, `F`, ... are atoms, so an LDLf
            // automaton over such atoms loads back (found by fuzzing).
            let ast = crate::syntax::parse_as(&t.guard, Logic::Ldlf, Dialect::Lydia, "guard")
                .map_err(|e| {
                    Error::invalid(format!("automaton JSON: transition {k}'s guard: {e}"))
                })?;
            if !ast.is_propositional() {
                return Err(Error::invalid(format!(
                    "automaton JSON: transition {k}'s guard {:?} is not propositional",
                    t.guard
                )));
            }
            let mut names = std::collections::BTreeSet::new();
            ast.atoms_into(&mut names);
            if let Some(bad) = names.iter().find(|a| index(a).is_err()) {
                return Err(Error::invalid(format!(
                    "automaton JSON: transition {k}'s guard names {bad:?}, which is not in \"atoms\""
                )));
            }
            let g = prop_bdd(&mut bdd, &ast, &|a| index(a).expect("checked above"));
            guards[t.from as usize].push((g, t.to));
        }
        // A restricted alphabet: guards need only hold on its letters, and the others go to
        // the rejecting sink (a non-accepting state whose declared letters all loop).
        if let Alphabet::Explicit(labels) = &j.alphabet {
            if let Some(bad) = labels.iter().flatten().find(|a| index(a).is_err()) {
                return Err(Error::invalid(format!(
                    "automaton JSON: the alphabet names {bad:?}, which is not in \"atoms\""
                )));
            }
        }
        let care = care_set(&mut bdd, &j.alphabet, &atoms, &[]);
        for gs in &mut guards {
            for (g, _) in gs.iter_mut() {
                *g = bdd.and(*g, care);
            }
        }
        let mut store = DStore::default();
        let mut roots = Vec::with_capacity(n);
        for (q, gs) in guards.iter().enumerate() {
            let mut union = FALSE;
            for (i, &(g, _)) in gs.iter().enumerate() {
                for &(h, _) in &gs[..i] {
                    if bdd.and(g, h) != FALSE {
                        return Err(Error::invalid(format!(
                            "automaton JSON: state {q} has overlapping guards"
                        )));
                    }
                }
                union = bdd.or(union, g);
            }
            if union != care {
                return Err(Error::invalid(format!(
                    "automaton JSON: the guards of state {q} do not cover every letter{}",
                    if care == TRUE { "" } else { " of the alphabet" }
                )));
            }
        }
        let sink = if care == TRUE {
            None
        } else {
            let s = (0..n).find(|&q| {
                !accepting[q]
                    && guards[q]
                        .iter()
                        .all(|&(g, t)| g == FALSE || t as usize == q)
            });
            match s {
                Some(s) => Some(s as StateId),
                None => {
                    return Err(Error::invalid(
                        "automaton JSON: a restricted alphabet needs a rejecting sink state \
                         (non-accepting, every transition to itself) for the other letters",
                    ));
                }
            }
        };
        for gs in &mut guards {
            if let Some(sink) = sink {
                let outside = bdd.not(care);
                gs.push((outside, sink));
            }
            roots.push(decision(&bdd, gs, &mut store));
        }
        let mut dfa = Dfa::from_parts(atoms, j.initial, accepting, roots, store.nodes, j.formula);
        dfa.alphabet = j.alphabet;
        Ok(dfa)
    }
}

/// Builds the decision graph of disjoint, covering guards (Shannon expansion on the topmost
/// variable among them).
fn decision(bdd: &Bdd, gs: &[(NodeId, StateId)], store: &mut DStore) -> Edge {
    let live: Vec<(NodeId, StateId)> = gs.iter().copied().filter(|&(g, _)| g != FALSE).collect();
    if live.iter().all(|&(_, t)| t == live[0].1) {
        return LEAF | live[0].1;
    }
    let var = live
        .iter()
        .filter_map(|&(g, _)| bdd.var(g))
        .min()
        .expect("two distinct targets need a test");
    let cof = |hi: bool| -> Vec<(NodeId, StateId)> {
        live.iter()
            .map(|&(g, t)| {
                if bdd.var(g) == Some(var) {
                    (if hi { bdd.hi(g) } else { bdd.lo(g) }, t)
                } else {
                    (g, t)
                }
            })
            .collect()
    };
    let lo = decision(bdd, &cof(false), store);
    let hi = decision(bdd, &cof(true), store);
    store.mk(var, lo, hi)
}

/// Parses a trace over `atoms` (see [`Dfa::parse_trace`]).
pub(crate) fn parse_trace(text: &str, atoms: &[String]) -> Result<Vec<Letter>, Error> {
    let chars: Vec<char> = text.chars().collect();
    let err = |col: usize, msg: String, expected: &str| {
        Error::syntax("trace", text, col + 1, msg, expected)
    };
    let mut out = Vec::new();
    if chars.iter().all(|c| c.is_whitespace()) {
        return Ok(out);
    }
    let mut i = 0;
    let skip_ws = |i: &mut usize| {
        while *i < chars.len() && chars[*i].is_whitespace() {
            *i += 1;
        }
    };
    loop {
        skip_ws(&mut i);
        let braced = i < chars.len() && chars[i] == '{';
        if braced {
            i += 1;
        }
        let mut letter = Letter::empty();
        let mut names = 0;
        loop {
            skip_ws(&mut i);
            if i >= chars.len() || chars[i] == ';' || (braced && chars[i] == '}') {
                break;
            }
            if chars[i].is_ascii_alphabetic() || chars[i] == '_' {
                let start = i;
                while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
                    i += 1;
                }
                let name: String = chars[start..i].iter().collect();
                match atoms.binary_search_by(|a| a.as_str().cmp(&name)) {
                    Ok(k) => letter.insert(k),
                    Err(_) => {
                        return Err(err(
                            start,
                            format!("unknown atom {name:?}"),
                            &format!("one of the automaton's atoms [{}]", atoms.join(", ")),
                        ));
                    }
                }
                names += 1;
                skip_ws(&mut i);
                if i < chars.len() && chars[i] == ',' {
                    i += 1;
                }
            } else {
                return Err(err(
                    i,
                    format!("unexpected {:?}", chars[i]),
                    "an atom name, ',', '}', or ';' between steps",
                ));
            }
        }
        if braced {
            if i >= chars.len() || chars[i] != '}' {
                return Err(err(i, "unclosed '{'".into(), "'}' to close the step"));
            }
            i += 1;
            skip_ws(&mut i);
        } else if names == 0 {
            return Err(err(
                i.min(chars.len()),
                "empty step".into(),
                "a step: '{}' for no atom true, or atom names",
            ));
        }
        out.push(letter);
        if i >= chars.len() {
            break;
        }
        if chars[i] == ';' {
            i += 1;
        } else {
            return Err(err(
                i,
                format!("unexpected {:?}", chars[i]),
                "';' between steps",
            ));
        }
    }
    Ok(out)
}
