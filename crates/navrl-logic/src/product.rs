//! Conjunctions of independent parts: compile each part alone, then take the product.
//!
//! A top-level conjunction whose conjuncts fall into groups with pairwise disjoint atoms
//! (`G(a1 -> F b1) & G(a2 -> F b2) & ...`, `F p1 & F p2 & ...`) is compiled group by group
//! into minimal DFAs, which are then combined by the classic product construction (Rabin &
//! Scott 1959) restricted to the reachable tuples. Groups equal up to a renaming of atoms
//! (`F p1`, `F p2`, …) are compiled once ([`canonical`]). Because the groups share no atom, a
//! tuple's decision diagram is the first part's diagram with each leaf replaced by the second
//! part's diagram, and so on: the variable order is "group by group", fixed for all states, so
//! the diagrams stay reduced and canonical. Each (part index, tuple) diagram is built once and
//! shared. A tuple with a part in its sink state (empty language) is the one product sink.
//!
//! # When the product is already minimal
//! Let `A_1 … A_m` be minimal complete DFAs over pairwise disjoint atom sets, letters being all
//! combinations of the parts' letters (the default alphabet), and `L(q)` the language accepted
//! from state `q`. Suppose every part satisfies
//!
//! - **(P1)** every accepting state has an accepting successor, so that if `q` accepts some word
//!   of length `ℓ` it accepts one of length `ℓ + 1`: the lengths `q` accepts are all `ℓ ≥ d(q)`
//!   (`d` the distance to acceptance), or none for the sink;
//! - **(P2)** any two distinct states `q ≠ q'` differ on infinitely many words
//!   (`L(q) △ L(q')` is infinite).
//!
//! Then two reachable sink-free tuples `t ≠ t'` are inequivalent. The shortest word accepted
//! from `t` has length `D = max_i d(t_i)` (P1), so if `D ≠ D'` they differ. Otherwise some
//! `t_i ≠ t'_i`, and by P2 there is a word `u` of some length `ℓ ≥ D` accepted from one, say
//! `t_i`, and not from `t'_i`. Every other `t_j` accepts some `v_j` of length `ℓ` (P1, `ℓ ≥
//! d(t_j)`), and the letters of `u` and the `v_j` combine into one word `w` (disjoint atoms),
//! accepted from `t` and rejected from `t'` because its `i`-th projection is `u`. Sink tuples
//! accept nothing and sink-free ones accept something, so with the sinks merged the reachable
//! product is minimal and needs no minimisation pass. The property check ([`exact`]) is
//! explicit over the part's letters and state pairs and is only tried on small parts; when a
//! part fails it or is too big, the caller minimises the product (both conditions are needed:
//! `last` breaks P1, and "`a` first or length ≥ 2" has two states differing only on the one-
//! letter words, which a conjunct `F b` makes equivalent in the product).
//!
//! Cost: O(reachable tuples × sum of the parts' diagram sizes) hash-table operations, against
//! the derivative construction's cost of pushing every part's next-state constraint through
//! the other parts' letter tests. Used only with the default alphabet, where a conjunction's
//! language is exactly the intersection of its parts' and letters combine freely.

use crate::construct::{DNode, Edge, LEAF, Raw};
use crate::dfa::Dfa;
use crate::error::Error;
use crate::hash::FxHashMap;
use crate::letter::Letter;
use crate::syntax::{Ast, Regex};
use std::collections::BTreeSet;

/// Splits a top-level conjunction into groups of conjuncts with pairwise disjoint atoms;
/// `None` when there are fewer than two groups.
pub(crate) fn split(ast: &Ast) -> Option<Vec<Ast>> {
    // Flatten the conjunction tree (iteratively).
    let mut conjuncts = Vec::new();
    let mut stack = vec![ast];
    while let Some(f) = stack.pop() {
        match f {
            Ast::And(a, b) => {
                stack.push(b);
                stack.push(a);
            }
            other => conjuncts.push(other),
        }
    }
    if conjuncts.len() < 2 {
        return None;
    }
    // Union-find over conjuncts, joined through shared atoms.
    let mut parent: Vec<usize> = (0..conjuncts.len()).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut owner: FxHashMap<String, usize> = FxHashMap::default();
    for (i, c) in conjuncts.iter().enumerate() {
        let mut atoms = BTreeSet::new();
        c.atoms_into(&mut atoms);
        for a in atoms {
            match owner.get(&a) {
                Some(&j) => {
                    let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                    parent[ri] = rj;
                }
                None => {
                    owner.insert(a, i);
                }
            }
        }
    }
    let mut groups: Vec<(usize, Vec<&Ast>)> = Vec::new();
    let mut group_of_root: FxHashMap<usize, usize> = FxHashMap::default();
    for (i, c) in conjuncts.iter().enumerate() {
        let r = find(&mut parent, i);
        if let Some(&g) = group_of_root.get(&r) {
            groups[g].1.push(c);
        } else {
            group_of_root.insert(r, groups.len());
            groups.push((r, vec![c]));
        }
    }
    if groups.len() < 2 {
        return None;
    }
    Some(
        groups
            .into_iter()
            .map(|(_, g)| {
                let mut it = g.into_iter();
                let first = it.next().expect("groups are non-empty").clone();
                it.fold(first, |acc, c| Ast::And(Box::new(acc), Box::new(c.clone())))
            })
            .collect(),
    )
}

/// The canonical name of the `i`-th atom (by first occurrence) of a renamed part.
pub(crate) fn canonical_atom(i: usize) -> String {
    format!("x{i}")
}

/// `ast` with its atoms renamed `x0, x1, …` in order of first occurrence (`order`, from
/// [`Ast::atoms_in_order`]): parts equal up to renaming get the same canonical form, and the
/// automaton of one is the other's with the atoms renamed.
pub(crate) fn canonical(ast: &Ast, order: &[String]) -> Ast {
    let index: FxHashMap<&str, usize> = order
        .iter()
        .enumerate()
        .map(|(i, a)| (a.as_str(), i))
        .collect();
    rename(ast, &|a| canonical_atom(index[a]))
}

fn rename(ast: &Ast, to: &dyn Fn(&str) -> String) -> Ast {
    let b = |x: &Ast| Box::new(rename(x, to));
    match ast {
        Ast::True => Ast::True,
        Ast::False => Ast::False,
        Ast::Tt => Ast::Tt,
        Ast::Ff => Ast::Ff,
        Ast::End => Ast::End,
        Ast::Last => Ast::Last,
        Ast::Atom(a) => Ast::Atom(to(a)),
        Ast::Not(x) => Ast::Not(b(x)),
        Ast::And(x, y) => Ast::And(b(x), b(y)),
        Ast::Or(x, y) => Ast::Or(b(x), b(y)),
        Ast::Implies(x, y) => Ast::Implies(b(x), b(y)),
        Ast::Equiv(x, y) => Ast::Equiv(b(x), b(y)),
        Ast::Next(x) => Ast::Next(b(x)),
        Ast::WeakNext(x) => Ast::WeakNext(b(x)),
        Ast::Until(x, y) => Ast::Until(b(x), b(y)),
        Ast::Release(x, y) => Ast::Release(b(x), b(y)),
        Ast::WeakUntil(x, y) => Ast::WeakUntil(b(x), b(y)),
        Ast::StrongRelease(x, y) => Ast::StrongRelease(b(x), b(y)),
        Ast::Eventually(x) => Ast::Eventually(b(x)),
        Ast::Always(x) => Ast::Always(b(x)),
        Ast::Diamond(r, x) => Ast::Diamond(Box::new(rename_re(r, to)), b(x)),
        Ast::Boxed(r, x) => Ast::Boxed(Box::new(rename_re(r, to)), b(x)),
    }
}

fn rename_re(r: &Regex, to: &dyn Fn(&str) -> String) -> Regex {
    let b = |x: &Regex| Box::new(rename_re(x, to));
    match r {
        Regex::Prop(a) => Regex::Prop(Box::new(rename(a, to))),
        Regex::Test(a) => Regex::Test(Box::new(rename(a, to))),
        Regex::Seq(x, y) => Regex::Seq(b(x), b(y)),
        Regex::Alt(x, y) => Regex::Alt(b(x), b(y)),
        Regex::Star(x) => Regex::Star(b(x)),
    }
}

/// The largest explicit work (state pairs × letters) [`exact`] spends on one part.
const EXACT_MAX_WORK: usize = 1 << 16;

/// Whether a minimal part satisfies P1 and P2 of the module docs (so that products of such
/// parts are minimal once sinks are merged). `false` when it does not, or when the part is
/// too big to check explicitly (then the caller minimises).
pub(crate) fn exact(d: &Dfa) -> bool {
    let s = d.num_states();
    let k = d.atoms().len();
    if k > 16 || s > 256 {
        return false;
    }
    let letters = 1usize << k;
    let pairs = s * (s - 1) / 2;
    if (pairs.max(s)).saturating_mul(letters) > EXACT_MAX_WORK {
        return false;
    }
    // Successors, explicit.
    let succ: Vec<u32> = (0..s as u32)
        .flat_map(|q| (0..letters as u64).map(move |l| d.step(q, &Letter::from_bits(l))))
        .collect();
    let next = |q: u32, l: usize| succ[q as usize * letters + l];
    // P1: every accepting state has an accepting successor.
    for q in 0..s as u32 {
        if d.is_accepting(q) && !(0..letters).any(|l| d.is_accepting(next(q, l))) {
            return false;
        }
    }
    if pairs == 0 {
        return true;
    }
    // P2 on the graph of unordered pairs of distinct states (diagonal successors dropped: a
    // pair that merges never differs again). `L(p) △ L(q)` is infinite iff the pair reaches a
    // pair that lies on a cycle of pairs from which a differing pair (exactly one accepting) is
    // reachable.
    let id = |p: u32, q: u32| -> usize {
        let (p, q) = if p < q { (p, q) } else { (q, p) };
        p as usize * s + q as usize
    };
    let n = s * s;
    let mut fwd: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut back: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut nodes = Vec::with_capacity(pairs);
    for p in 0..s as u32 {
        for q in p + 1..s as u32 {
            let x = id(p, q);
            nodes.push(x);
            for l in 0..letters {
                let (a, b) = (next(p, l), next(q, l));
                if a != b {
                    let y = id(a, b);
                    if !fwd[x].contains(&y) {
                        fwd[x].push(y);
                        back[y].push(x);
                    }
                }
            }
        }
    }
    let closure_back = |seeds: Vec<usize>| -> Vec<bool> {
        let mut mark = vec![false; n];
        let mut stack = seeds;
        for &x in &stack {
            mark[x] = true;
        }
        while let Some(y) = stack.pop() {
            for &x in &back[y] {
                if !mark[x] {
                    mark[x] = true;
                    stack.push(x);
                }
            }
        }
        mark
    };
    // B: the pairs that can reach a differing pair.
    let differing: Vec<usize> = nodes
        .iter()
        .copied()
        .filter(|&x| d.is_accepting((x / s) as u32) != d.is_accepting((x % s) as u32))
        .collect();
    let in_b = closure_back(differing);
    // Peel the pairs of B without a successor left in B: what remains has an infinite path
    // inside B, i.e. reaches a cycle of B.
    let mut out_deg = vec![0usize; n];
    let mut queue = Vec::new();
    for &x in &nodes {
        if in_b[x] {
            out_deg[x] = fwd[x].iter().filter(|&&y| in_b[y]).count();
            if out_deg[x] == 0 {
                queue.push(x);
            }
        }
    }
    let mut core = in_b.clone();
    while let Some(y) = queue.pop() {
        core[y] = false;
        for &x in &back[y] {
            if in_b[x] && core[x] {
                out_deg[x] -= 1;
                if out_deg[x] == 0 {
                    queue.push(x);
                }
            }
        }
    }
    let good = closure_back(nodes.iter().copied().filter(|&x| core[x]).collect());
    nodes.iter().all(|&x| good[x])
}

/// A map from tuple keys to ids: a zeroed array (lazily mapped pages) when the key space is
/// small, else a hash table.
enum Table {
    Dense(Vec<u32>),
    Hash(FxHashMap<u128, u32>),
}

/// The largest key space kept in a dense [`Table`].
const DENSE_MAX: u128 = 1 << 22;

impl Table {
    fn new(space: u128) -> Self {
        if space <= DENSE_MAX {
            Table::Dense(vec![0; space as usize])
        } else {
            Table::Hash(FxHashMap::default())
        }
    }

    #[inline]
    fn get(&self, key: u128) -> Option<u32> {
        match self {
            Table::Dense(v) => v[key as usize].checked_sub(1),
            Table::Hash(m) => m.get(&key).copied(),
        }
    }

    #[inline]
    fn insert(&mut self, key: u128, value: u32) {
        match self {
            Table::Dense(v) => v[key as usize] = value + 1,
            Table::Hash(m) => {
                m.insert(key, value);
            }
        }
    }
}

/// One part of a product: a minimal automaton and where its atoms go.
pub(crate) struct Part<'a> {
    /// The part's minimal automaton.
    pub(crate) dfa: &'a Dfa,
    /// Part-local atom index -> global atom index.
    pub(crate) global: Vec<u32>,
}

/// The product's working state. A tuple is kept as its components (`cur`) and as a
/// mixed-radix key over the parts' sink-free states (`rank`, `stride`).
struct Product<'a> {
    parts: &'a [Part<'a>],
    /// Per part, state -> rank among its sink-free states (`u32::MAX` for the sink).
    rank: Vec<Vec<u32>>,
    stride: Vec<u128>,
    /// Tuple key -> product state.
    state_of: Table,
    /// Per product state, its tuple (flat, `parts.len()` per state; the sink's is unused).
    tuples: Vec<u32>,
    /// The product's sink state, once met.
    sink: Option<u32>,
    /// The product's decision nodes. Not hash-consed: the memo already builds each (part,
    /// tuple) diagram once, and relabelling a reduced part diagram's leaves injectively (the
    /// part's sink to the product sink, every other target to a distinct tuple) keeps it
    /// reduced, so only diagrams of states whose transitions coincide could be shared.
    nodes: Vec<DNode>,
    /// `key * parts + part index` -> diagram of that tuple from that part on.
    memo: Table,
    /// The tuple being walked: targets before the current part, sources from it on.
    cur: Vec<u32>,
}

impl Product<'_> {
    fn state(&mut self, key: u128) -> u32 {
        if let Some(s) = self.state_of.get(key) {
            return s;
        }
        let s = (self.tuples.len() / self.parts.len()) as u32;
        self.tuples.extend_from_slice(&self.cur);
        self.state_of.insert(key, s);
        s
    }

    fn sink(&mut self) -> u32 {
        if let Some(s) = self.sink {
            return s;
        }
        let s = (self.tuples.len() / self.parts.len()) as u32;
        self.tuples.extend_from_slice(&self.cur);
        self.sink = Some(s);
        s
    }

    /// The diagram of the current tuple (`key`) from part `k` on: part `k`'s diagram at
    /// `cur[k]`, each leaf replaced by the diagram of the tuple with that target from part
    /// `k + 1` on (or by the sink when the target is the part's sink).
    fn build(&mut self, k: usize, key: u128) -> Edge {
        if k == self.parts.len() {
            return LEAF | self.state(key);
        }
        let slot = key * self.parts.len() as u128 + k as u128;
        if let Some(e) = self.memo.get(slot) {
            return e;
        }
        let root = self.parts[k].dfa.root(self.cur[k]);
        let e = self.walk(k, key, root);
        self.memo.insert(slot, e);
        e
    }

    fn walk(&mut self, k: usize, key: u128, e: Edge) -> Edge {
        if e & LEAF != 0 {
            let target = e & !LEAF;
            let r = self.rank[k][target as usize];
            if r == u32::MAX {
                return LEAF | self.sink();
            }
            let old = self.cur[k];
            let r0 = self.rank[k][old as usize];
            self.cur[k] = target;
            let key2 = key - u128::from(r0) * self.stride[k] + u128::from(r) * self.stride[k];
            let out = self.build(k + 1, key2);
            self.cur[k] = old;
            return out;
        }
        let n = self.parts[k].dfa.node(e);
        let lo = self.walk(k, key, n.lo);
        let hi = self.walk(k, key, n.hi);
        if lo == hi {
            return lo;
        }
        self.nodes.push(DNode {
            var: self.parts[k].global[n.var as usize],
            lo,
            hi,
        });
        (self.nodes.len() - 1) as Edge
    }
}

/// A product automaton and its states' distances to acceptance.
pub(crate) type Built = (Raw, Vec<Option<u32>>);

/// The reachable product of `parts` as a raw automaton, its sink tuples merged into one
/// state, with each state's largest part distance to acceptance (its distance when every part
/// has property P1); `None` if the tuples do not fit the 128-bit key (then compile without
/// splitting).
pub(crate) fn product(parts: &[Part<'_>], max_states: usize) -> Result<Option<Built>, Error> {
    let mut rank = Vec::with_capacity(parts.len());
    let mut stride = Vec::with_capacity(parts.len());
    let mut space: u128 = 1;
    for p in parts {
        let mut next = 0;
        let r: Vec<u32> = (0..p.dfa.num_states() as u32)
            .map(|q| {
                if p.dfa.is_sink(q) {
                    u32::MAX
                } else {
                    next += 1;
                    next - 1
                }
            })
            .collect();
        rank.push(r);
        stride.push(space);
        match space.checked_mul(u128::from(next.max(1))) {
            Some(s) => space = s,
            None => return Ok(None),
        }
    }
    let Some(memo_space) = space.checked_mul(parts.len() as u128) else {
        return Ok(None);
    };
    let init: Vec<u32> = parts.iter().map(|p| p.dfa.initial()).collect();
    let mut p = Product {
        parts,
        rank,
        stride,
        state_of: Table::new(space),
        tuples: Vec::new(),
        sink: None,
        nodes: Vec::new(),
        memo: Table::new(memo_space),
        cur: init.clone(),
    };
    if parts.iter().any(|x| x.dfa.is_sink(x.dfa.initial())) {
        p.sink();
    } else {
        let key = init
            .iter()
            .enumerate()
            .map(|(k, &q)| u128::from(p.rank[k][q as usize]) * p.stride[k])
            .sum();
        p.state(key);
    }
    let m = parts.len();
    let mut roots = Vec::new();
    let mut next = 0;
    // Breadth-first over reachable tuples: the product construction proper.
    while next < p.tuples.len() / m {
        let s = next as u32;
        let root = if p.sink == Some(s) {
            LEAF | s
        } else {
            p.cur.copy_from_slice(&p.tuples[next * m..(next + 1) * m]);
            let key = p
                .cur
                .iter()
                .enumerate()
                .map(|(k, &q)| u128::from(p.rank[k][q as usize]) * p.stride[k])
                .sum();
            p.build(0, key)
        };
        roots.push(root);
        if p.tuples.len() / m > max_states {
            return Err(Error::budget(max_states, "states"));
        }
        next += 1;
    }
    let accepting = (0..roots.len())
        .map(|s| {
            p.sink != Some(s as u32)
                && p.tuples[s * m..(s + 1) * m]
                    .iter()
                    .zip(parts)
                    .all(|(&q, x)| x.dfa.is_accepting(q))
        })
        .collect();
    let distance = (0..roots.len())
        .map(|s| {
            if p.sink == Some(s as u32) {
                return None;
            }
            p.tuples[s * m..(s + 1) * m]
                .iter()
                .zip(parts)
                .map(|(&q, x)| x.dfa.distance_to_accept(q))
                .try_fold(0, |acc, d| d.map(|d| acc.max(d)))
        })
        .collect();
    let raw = Raw {
        initial: 0,
        accepting,
        roots,
        nodes: p.nodes,
    };
    Ok(Some((raw, distance)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Config, Logic};

    fn part(f: &str) -> Dfa {
        Config::new(Logic::Ltlf).compile(f).expect("compiles")
    }

    #[test]
    fn exactness_conditions() {
        // P1 and P2 hold.
        assert!(exact(&part("F a")));
        assert!(exact(&part("G(a -> F b)")));
        assert!(exact(&part("a U b")));
        assert!(exact(&part("G a")));
        // P1 fails: the accepting state of `last` only leads to the sink.
        assert!(!exact(&part("last")));
        // P2 fails: two states differ only on the empty word.
        assert!(!exact(&part("a | X[!] true")));
    }

    #[test]
    fn canonical_forms_identify_renamed_parts() {
        let p = |f: &str| crate::syntax::parse(f, Logic::Ltlf, crate::Dialect::Lydia).unwrap();
        let (x, y) = (p("G(a1 -> F b1)"), p("G(a2 -> F b2)"));
        let cx = canonical(&x, &x.atoms_in_order());
        let cy = canonical(&y, &y.atoms_in_order());
        assert_eq!(cx, cy);
        assert_eq!(cx.to_string(), "G((x0 -> F(x1)))");
        let z = p("G(b1 -> F a1)");
        assert_eq!(canonical(&z, &z.atoms_in_order()), cx);
    }
}
