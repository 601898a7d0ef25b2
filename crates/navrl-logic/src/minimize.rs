//! Exact minimisation of a complete DFA with symbolic transitions.
//!
//! # Algorithm: partition refinement with symbolic signatures and a dirty worklist
//!
//! Moore (1956), "Gedanken-experiments on sequential machines", in the signature form used for
//! BDD-represented systems (Wimmer et al., "Sigref", TACAS 2006). Start from the partition
//! {accepting, rejecting}. A state's *signature* is its decision diagram over letters with each
//! leaf (a target state) replaced by the target's current class, re-reduced and hash-consed: two
//! states have the same signature id exactly when every letter takes them to the same class.
//! Each round regroups classes by signature; when nothing splits, the partition is the coarsest
//! congruence refining acceptance — the Myhill–Nerode equivalence — and its quotient is the
//! minimal DFA.
//!
//! Only a state with a successor that changed class can change signature, so each round
//! recomputes just those states (found through reverse edges) and regroups just their classes;
//! a class that splits keeps its id for its largest part, so the states that must be revisited
//! are those of the smaller parts, as in Hopcroft's "process the smaller half" rule. Shared
//! decision nodes are relabelled once per round (a stamped memo), and signatures live in one
//! hash-consed store for the whole run, so old and new signatures compare by id.
//!
//! Cost: a round costs O(decision nodes under the recomputed states + their reverse edges); the
//! number of rounds is at most the number of states (it is one more than the length of the
//! longest shortest word that tells two states apart). The worst case stays quadratic; on the
//! benchmark counters (thousands of rounds) the dirty sets are small.

use crate::construct::{DNode, DStore, Edge, LEAF, Raw};

/// The minimal automaton: per state, its root edge (leaves are state ids), and acceptance,
/// with states numbered in breadth-first order from the initial one (which is 0).
#[derive(Debug)]
pub(crate) struct Minimal {
    pub(crate) initial: u32,
    pub(crate) accepting: Vec<bool>,
    pub(crate) roots: Vec<Edge>,
    pub(crate) nodes: Vec<DNode>,
}

/// Relabels the leaves of the decision graph under `e` by `class`, into `out`. `memo` and
/// `stamp` (indexed by source node id) cache results for the current `round`.
fn relabel(
    e: Edge,
    nodes: &[DNode],
    class: &[u32],
    memo: &mut [(u32, Edge)],
    round: u32,
    out: &mut DStore,
    stack: &mut Vec<Edge>,
) -> Edge {
    let done = |x: Edge, memo: &[(u32, Edge)]| -> Option<Edge> {
        if x & LEAF != 0 {
            Some(LEAF | class[(x & !LEAF) as usize])
        } else if memo[x as usize].0 == round {
            Some(memo[x as usize].1)
        } else {
            None
        }
    };
    if let Some(r) = done(e, memo) {
        return r;
    }
    // Iterative post-order, off the call stack.
    stack.clear();
    stack.push(e);
    while let Some(&n) = stack.last() {
        if done(n, memo).is_some() {
            stack.pop();
            continue;
        }
        let node = nodes[n as usize];
        match (done(node.lo, memo), done(node.hi, memo)) {
            (Some(lo), Some(hi)) => {
                memo[n as usize] = (round, out.mk(node.var, lo, hi));
                stack.pop();
            }
            (lo, hi) => {
                if hi.is_none() {
                    stack.push(node.hi);
                }
                if lo.is_none() {
                    stack.push(node.lo);
                }
            }
        }
    }
    memo[e as usize].1
}

/// Reverse edges of a shared decision graph: for every node and every leaf ("point"), the
/// decision nodes that point to it and the states whose root it is. Walking up from a leaf
/// finds every state that can reach it in one letter, visiting each shared node once, so the
/// cost is O(nodes) rather than O(sum of per-state diagram sizes).
pub(crate) struct Reverse {
    num_nodes: usize,
    /// CSR offsets per point (nodes first, then leaves).
    start: Vec<u32>,
    /// Parent node ids, or `LEAF | state` for a state whose root is the point.
    items: Vec<u32>,
    seen: Vec<u32>,
    stamp: u32,
    stack: Vec<u32>,
}

impl Reverse {
    pub(crate) fn new(roots: &[Edge], nodes: &[DNode]) -> Self {
        let num_nodes = nodes.len();
        let point = |e: Edge| {
            if e & LEAF != 0 {
                num_nodes + (e & !LEAF) as usize
            } else {
                e as usize
            }
        };
        let points = num_nodes + roots.len();
        let mut count = vec![0u32; points + 1];
        for n in nodes {
            count[point(n.lo)] += 1;
            count[point(n.hi)] += 1;
        }
        for &r in roots {
            count[point(r)] += 1;
        }
        let mut start = vec![0u32; points + 1];
        for i in 0..points {
            start[i + 1] = start[i] + count[i];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; start[points] as usize];
        for (i, n) in nodes.iter().enumerate() {
            for e in [n.lo, n.hi] {
                let p = point(e);
                items[fill[p] as usize] = i as u32;
                fill[p] += 1;
            }
        }
        for (q, &r) in roots.iter().enumerate() {
            let p = point(r);
            items[fill[p] as usize] = LEAF | q as u32;
            fill[p] += 1;
        }
        Self {
            num_nodes,
            start,
            items,
            seen: vec![0; points],
            stamp: 0,
            stack: Vec::new(),
        }
    }

    /// Starts a new walk: points seen in earlier walks count as unseen again.
    pub(crate) fn reset(&mut self) {
        self.stamp += 1;
    }

    /// Calls `found` for every state with a one-letter transition into state `s`, skipping
    /// points already seen since the last [`Reverse::reset`].
    pub(crate) fn predecessors(&mut self, s: u32, mut found: impl FnMut(u32)) {
        let stamp = self.stamp;
        let leaf_point = self.num_nodes + s as usize;
        if self.seen[leaf_point] == stamp {
            return;
        }
        self.seen[leaf_point] = stamp;
        self.stack.clear();
        self.stack.push(leaf_point as u32);
        while let Some(p) = self.stack.pop() {
            let (a, b) = (self.start[p as usize], self.start[p as usize + 1]);
            for k in a..b {
                let it = self.items[k as usize];
                if it & LEAF != 0 {
                    found(it & !LEAF);
                } else if self.seen[it as usize] != stamp {
                    self.seen[it as usize] = stamp;
                    self.stack.push(it);
                }
            }
        }
    }
}

/// Minimises `raw` exactly.
pub(crate) fn minimize(raw: &Raw) -> Minimal {
    let n = raw.accepting.len();
    let mut reverse = Reverse::new(&raw.roots, &raw.nodes);

    // Initial partition: accepting / rejecting.
    let mut class: Vec<u32> = vec![0; n];
    let mut members: Vec<Vec<u32>> = vec![Vec::new()];
    let first = raw.accepting[0];
    for q in 0..n {
        if raw.accepting[q] != first {
            if members.len() == 1 {
                members.push(Vec::new());
            }
            class[q] = 1;
        }
        members[class[q] as usize].push(q as u32);
    }

    let mut store = DStore::default();
    let mut sig: Vec<Edge> = vec![0; n];
    let mut memo: Vec<(u32, Edge)> = vec![(0, 0); raw.nodes.len()];
    let mut stack = Vec::new();
    let mut dirty: Vec<u32> = (0..n as u32).collect();
    let mut is_dirty = vec![false; n];
    let mut class_touched = vec![0u32; n + 1];
    let mut round = 0u32;
    let mut moved: Vec<u32> = Vec::new();
    let mut touched: Vec<u32> = Vec::new();
    // The refinement loop proper.
    while !dirty.is_empty() {
        round += 1;
        for &q in &dirty {
            sig[q as usize] = relabel(
                raw.roots[q as usize],
                &raw.nodes,
                &class,
                &mut memo,
                round,
                &mut store,
                &mut stack,
            );
        }
        touched.clear();
        for &q in &dirty {
            let c = class[q as usize];
            if class_touched[c as usize] != round {
                class_touched[c as usize] = round;
                touched.push(c);
            }
        }
        moved.clear();
        for &c in &touched {
            let group = &mut members[c as usize];
            let s0 = sig[group[0] as usize];
            if group.iter().all(|&q| sig[q as usize] == s0) {
                continue;
            }
            let mut g = std::mem::take(group);
            g.sort_unstable_by_key(|&q| (sig[q as usize], q));
            // Runs of equal signature; the largest keeps the class id.
            let mut runs: Vec<(usize, usize)> = Vec::new();
            let mut start = 0;
            for i in 1..=g.len() {
                if i == g.len() || sig[g[i] as usize] != sig[g[start] as usize] {
                    runs.push((start, i));
                    start = i;
                }
            }
            let keep = runs
                .iter()
                .enumerate()
                .max_by_key(|(i, (a, b))| (b - a, usize::MAX - i))
                .map(|(i, _)| i)
                .expect("at least two runs");
            for (i, &(a, b)) in runs.iter().enumerate() {
                let part: Vec<u32> = g[a..b].to_vec();
                if i == keep {
                    members[c as usize] = part;
                } else {
                    let id = members.len() as u32;
                    for &q in &part {
                        class[q as usize] = id;
                        moved.push(q);
                    }
                    members.push(part);
                }
            }
        }
        dirty.clear();
        reverse.reset();
        for &s in &moved {
            reverse.predecessors(s, |p| {
                if !is_dirty[p as usize] {
                    is_dirty[p as usize] = true;
                    dirty.push(p);
                }
            });
        }
        for &p in &dirty {
            is_dirty[p as usize] = false;
        }
    }

    // Quotient: the representative of a class is its first raw state; the raw states are in
    // breadth-first discovery order, so numbering classes by representative keeps the initial
    // state first and the order breadth-first-like, in O(states).
    let num_classes = members.len();
    let mut rep: Vec<u32> = members
        .iter()
        .map(|m| *m.iter().min().expect("classes are non-empty"))
        .collect();
    let init_class = class[raw.initial as usize];
    let mut order: Vec<u32> = (0..num_classes as u32).collect(); // new id -> class
    order.sort_unstable_by_key(|&c| (c != init_class, rep[c as usize]));
    let mut new_id = vec![0u32; num_classes];
    for (i, &c) in order.iter().enumerate() {
        new_id[c as usize] = i as u32;
    }
    rep.shrink_to_fit();
    // Final signatures of the representatives, leaves renumbered, in a fresh store.
    let renumbered: Vec<u32> = class.iter().map(|&c| new_id[c as usize]).collect();
    round += 1;
    let mut out = DStore::default();
    let roots: Vec<Edge> = order
        .iter()
        .map(|&c| {
            relabel(
                raw.roots[rep[c as usize] as usize],
                &raw.nodes,
                &renumbered,
                &mut memo,
                round,
                &mut out,
                &mut stack,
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
