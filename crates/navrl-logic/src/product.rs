//! Conjunctions of independent parts: compile each part alone, then take the product.
//!
//! A top-level conjunction whose conjuncts fall into groups with pairwise disjoint atoms
//! (`G(a1 -> F b1) & G(a2 -> F b2) & ...`, `F p1 & F p2 & ...`) is compiled group by group
//! into minimal DFAs, which are then combined by the classic product construction (Rabin &
//! Scott 1959) restricted to the reachable tuples, and minimised once more (a product of
//! minimal automata need not be minimal, e.g. when one part is empty). Because the groups
//! share no atom, a tuple's decision diagram is the first part's diagram with each leaf
//! replaced by the second part's diagram, and so on: the variable order is "group by group",
//! fixed for all states, so the diagrams stay reduced and canonical. Each (group index, tuple)
//! diagram is built once and shared.
//!
//! Cost: O(reachable tuples × sum of the parts' diagram sizes), against the derivative
//! construction's cost of pushing every part's next-state constraint through the other parts'
//! letter tests. Used only with the default alphabet and semantics, where a conjunction's
//! language is exactly the intersection of its parts'.

use crate::construct::{DStore, Edge, LEAF, Raw};
use crate::dfa::Dfa;
use crate::error::Error;
use crate::hash::FxHashMap;
use crate::syntax::Ast;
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
    for (i, c) in conjuncts.iter().enumerate() {
        let r = find(&mut parent, i);
        match groups.iter_mut().find(|(root, _)| *root == r) {
            Some((_, g)) => g.push(c),
            None => groups.push((r, vec![c])),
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

/// Interned tuples (of part states, or of targets then part states): id <-> slice.
struct Tuples {
    m: usize,
    flat: Vec<u32>,
    ids: FxHashMap<Box<[u32]>, u32>,
}

impl Tuples {
    fn intern(&mut self, t: &[u32]) -> u32 {
        if let Some(&id) = self.ids.get(t) {
            return id;
        }
        let id = (self.flat.len() / self.m) as u32;
        self.flat.extend_from_slice(t);
        self.ids.insert(t.into(), id);
        id
    }

    fn get(&self, id: u32) -> &[u32] {
        let i = id as usize * self.m;
        &self.flat[i..i + self.m]
    }
}

/// The product's working state.
struct Product<'a> {
    parts: &'a [Dfa],
    /// Part-local atom index -> global atom index.
    global: Vec<Vec<u32>>,
    tuples: Tuples,
    /// Tuple id -> product state id (for the tuples that are states).
    state_of: FxHashMap<u32, u32>,
    /// Product states, as tuple ids, in discovery order.
    states: Vec<u32>,
    store: DStore,
    /// (part index, tuple id) -> diagram of that tuple from that part on.
    memo: FxHashMap<(u32, u32), Edge>,
    scratch: Vec<u32>,
}

impl Product<'_> {
    fn state(&mut self, t: u32) -> u32 {
        if let Some(&s) = self.state_of.get(&t) {
            return s;
        }
        let s = self.states.len() as u32;
        self.states.push(t);
        self.state_of.insert(t, s);
        s
    }

    /// The diagram of tuple `t` from part `k` on: part `k`'s diagram at `t[k]`, each leaf
    /// replaced by the diagram of the tuple with that target from part `k + 1` on.
    fn build(&mut self, k: usize, t: u32) -> Edge {
        if k == self.parts.len() {
            return LEAF | self.state(t);
        }
        if let Some(&e) = self.memo.get(&(k as u32, t)) {
            return e;
        }
        let root = self.parts[k].root(self.tuples.get(t)[k]);
        let e = self.walk(k, t, root);
        self.memo.insert((k as u32, t), e);
        e
    }

    fn walk(&mut self, k: usize, t: u32, e: Edge) -> Edge {
        if e & LEAF != 0 {
            self.scratch.clear();
            self.scratch.extend_from_slice(self.tuples.get(t));
            self.scratch[k] = e & !LEAF;
            let scratch = std::mem::take(&mut self.scratch);
            let t2 = self.tuples.intern(&scratch);
            self.scratch = scratch;
            return self.build(k + 1, t2);
        }
        let n = self.parts[k].node(e);
        let lo = self.walk(k, t, n.lo);
        let hi = self.walk(k, t, n.hi);
        self.store.mk(self.global[k][n.var as usize], lo, hi)
    }
}

/// The reachable product of `parts` (each over a subset of `atoms`), as a raw automaton.
pub(crate) fn product(parts: &[Dfa], atoms: &[String], max_states: usize) -> Result<Raw, Error> {
    let global = parts
        .iter()
        .map(|p| {
            p.atoms()
                .iter()
                .map(|a| {
                    atoms
                        .binary_search(a)
                        .expect("part atoms are among the atoms") as u32
                })
                .collect()
        })
        .collect();
    let mut p = Product {
        parts,
        global,
        tuples: Tuples {
            m: parts.len(),
            flat: Vec::new(),
            ids: FxHashMap::default(),
        },
        state_of: FxHashMap::default(),
        states: Vec::new(),
        store: DStore::default(),
        memo: FxHashMap::default(),
        scratch: Vec::new(),
    };
    let init: Vec<u32> = parts.iter().map(Dfa::initial).collect();
    let t0 = p.tuples.intern(&init);
    p.state(t0);
    let mut roots = Vec::new();
    let mut next = 0;
    // Breadth-first over reachable tuples: the product construction proper.
    while next < p.states.len() {
        let t = p.states[next];
        let root = p.build(0, t);
        roots.push(root);
        if p.states.len() > max_states {
            return Err(Error::budget(max_states, "states"));
        }
        next += 1;
    }
    let accepting = p
        .states
        .iter()
        .map(|&t| {
            p.tuples
                .get(t)
                .iter()
                .zip(parts)
                .all(|(&q, d)| d.is_accepting(q))
        })
        .collect();
    Ok(Raw {
        initial: 0,
        accepting,
        roots,
        nodes: p.store.nodes,
    })
}
