//! Exact minimisation of a complete DFA with symbolic transitions.
//!
//! # Algorithm: Moore's partition refinement with symbolic signatures
//!
//! Moore (1956), "Gedanken-experiments on sequential machines"; the symbolic form follows the
//! signature-based refinement used for BDD-represented systems (e.g. Wimmer et al., "Sigref",
//! 2006). Start from the partition {accepting, rejecting}. In each round, every state's
//! *signature* is its decision diagram over letters with each leaf (a target state) replaced by
//! the target's current class, re-reduced and hash-consed, so two states have the same
//! signature id exactly when, for every letter, their successors lie in the same class. States
//! are split by (class, signature); when a round splits nothing the partition is the coarsest
//! congruence, i.e. the Myhill–Nerode equivalence, and the quotient is the minimal DFA.
//!
//! The relabelling of shared decision nodes is memoised per round, so a round costs
//! O(states + decision nodes); the number of rounds is at most the number of states (it is the
//! length of the longest word needed to tell two states apart, plus one), so the worst case is
//! quadratic.

use crate::construct::{DNode, DStore, Edge, LEAF, Raw};
use crate::hash::{FxHashMap, FxHasher};
use std::collections::HashSet;
use std::hash::BuildHasherDefault;

/// The minimal automaton: per class, its root edge (leaves are class ids), and the classes'
/// acceptance, with states numbered in breadth-first order from the initial one.
#[derive(Debug)]
pub(crate) struct Minimal {
    pub(crate) initial: u32,
    pub(crate) accepting: Vec<bool>,
    pub(crate) roots: Vec<Edge>,
    pub(crate) nodes: Vec<DNode>,
}

/// Relabels the leaves of the decision graph under `e` by `class`, memoised in `memo`
/// (indexed by raw node id; `u32::MAX` = not yet done in this round).
fn relabel(
    e: Edge,
    raw_nodes: &[DNode],
    class: &[u32],
    memo: &mut [u32],
    out: &mut DStore,
) -> Edge {
    if e & LEAF != 0 {
        return LEAF | class[(e & !LEAF) as usize];
    }
    if memo[e as usize] != u32::MAX {
        return memo[e as usize];
    }
    // Iterative post-order to stay off the call stack.
    let mut stack = vec![(e, false)];
    while let Some((n, expanded)) = stack.pop() {
        if n & LEAF != 0 || memo[n as usize] != u32::MAX {
            continue;
        }
        let node = raw_nodes[n as usize];
        let get = |x: Edge, memo: &[u32]| {
            if x & LEAF != 0 {
                Some(LEAF | class[(x & !LEAF) as usize])
            } else if memo[x as usize] != u32::MAX {
                Some(memo[x as usize])
            } else {
                None
            }
        };
        if let (Some(lo), Some(hi)) = (get(node.lo, memo), get(node.hi, memo)) {
            memo[n as usize] = out.mk(node.var, lo, hi);
        } else {
            assert!(!expanded, "children done before parent");
            stack.push((n, true));
            stack.push((node.hi, false));
            stack.push((node.lo, false));
        }
    }
    memo[e as usize]
}

/// Minimises `raw` exactly.
pub(crate) fn minimize(raw: &Raw) -> Minimal {
    let n = raw.accepting.len();
    // Initial partition: accepting / rejecting (numbered by first occurrence).
    let mut class: Vec<u32> = Vec::with_capacity(n);
    let first_acc = raw.accepting.first().copied().unwrap_or(false);
    for &a in &raw.accepting {
        class.push(u32::from(a != first_acc));
    }
    let mut num_classes = if raw.accepting.iter().any(|&a| a != first_acc) {
        2
    } else {
        1
    };

    let mut sig: Vec<Edge> = vec![0; n];
    let mut memo = vec![u32::MAX; raw.nodes.len()];
    let mut final_store;
    // The refinement loop proper.
    loop {
        // Fresh signature store each round: ids of different rounds are not comparable.
        let mut store = DStore::default();
        memo.fill(u32::MAX);
        for (s, &root) in sig.iter_mut().zip(&raw.roots) {
            *s = relabel(root, &raw.nodes, &class, &mut memo, &mut store);
        }
        // Split every class by signature.
        let mut key_to_class: FxHashMap<(u32, Edge), u32> = FxHashMap::default();
        let mut new_class = vec![0u32; n];
        // Keep the old class id for the first signature met in each class, so unchanged
        // classes keep their ids.
        let mut first_sig: Vec<Option<Edge>> = vec![None; num_classes];
        let mut next_id = num_classes as u32;
        for q in 0..n {
            let c = class[q];
            let key = (c, sig[q]);
            let id = if let Some(&id) = key_to_class.get(&key) {
                id
            } else {
                let id = if first_sig[c as usize].is_none() {
                    first_sig[c as usize] = Some(sig[q]);
                    c
                } else {
                    next_id += 1;
                    next_id - 1
                };
                key_to_class.insert(key, id);
                id
            };
            new_class[q] = id;
        }
        let new_num = next_id as usize;
        final_store = store;
        if new_num == num_classes {
            break;
        }
        class = new_class;
        num_classes = new_num;
    }

    // Quotient: one representative per class, renumbered breadth-first from the initial class.
    let mut rep = vec![u32::MAX; num_classes];
    for q in 0..n {
        if rep[class[q] as usize] == u32::MAX {
            rep[class[q] as usize] = q as u32;
        }
    }
    let sig_nodes = final_store.nodes;
    let mut order: Vec<u32> = Vec::with_capacity(num_classes); // new id -> class
    let mut new_id = vec![u32::MAX; num_classes];
    let init_class = class[raw.initial as usize];
    new_id[init_class as usize] = 0;
    order.push(init_class);
    let mut i = 0;
    while i < order.len() {
        let c = order[i];
        for t in leaves(sig[rep[c as usize] as usize], &sig_nodes) {
            if new_id[t as usize] == u32::MAX {
                new_id[t as usize] = order.len() as u32;
                order.push(t);
            }
        }
        i += 1;
    }
    // Rebuild the decision graphs with renumbered leaves.
    let mut out = DStore::default();
    let mut memo2 = vec![u32::MAX; sig_nodes.len()];
    let roots: Vec<Edge> = order
        .iter()
        .map(|&c| {
            relabel(
                sig[rep[c as usize] as usize],
                &sig_nodes,
                &new_id,
                &mut memo2,
                &mut out,
            )
        })
        .collect();
    let accepting = order
        .iter()
        .map(|&c| raw.accepting[rep[c as usize] as usize])
        .collect();
    Minimal {
        initial: 0,
        accepting,
        roots,
        nodes: out.nodes,
    }
}

/// The distinct leaves under `e`, in depth-first (low before high) order.
pub(crate) fn leaves(e: Edge, nodes: &[DNode]) -> Vec<u32> {
    let mut out = Vec::new();
    let mut seen: HashSet<u32, BuildHasherDefault<FxHasher>> = HashSet::default();
    let mut stack = vec![e];
    while let Some(x) = stack.pop() {
        if !seen.insert(x) {
            continue;
        }
        if x & LEAF != 0 {
            out.push(x & !LEAF);
        } else {
            let n = nodes[x as usize];
            stack.push(n.hi);
            stack.push(n.lo);
        }
    }
    out
}
