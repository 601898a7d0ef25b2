//! A small reduced ordered binary decision diagram (ROBDD) package, the data structure of
//! Bryant (1986), "Graph-based algorithms for Boolean function manipulation".
//!
//! Nodes live in one arena and are hash-consed by a unique table, so two BDDs denote the same
//! Boolean function exactly when they are the same node id: equality of residual formulas during
//! the DFA construction is an integer comparison. Node `0` is false and node `1` is true; a
//! variable with a smaller index sits nearer the root. There are no complement edges (negation
//! costs one cached pass over the operand) and no garbage collection: a `Bdd` lives for one
//! compilation and is then dropped whole.
//!
//! Cost: `and`/`or` are the classic memoised apply, O(|f|·|g|) in the worst case; `ite` is
//! O(|f|·|g|·|h|). Recursion depth is at most the number of variables.

use crate::hash::FxHashMap;

/// A node id: `FALSE`, `TRUE`, or an internal node.
pub(crate) type NodeId = u32;

/// The constant false.
pub(crate) const FALSE: NodeId = 0;
/// The constant true.
pub(crate) const TRUE: NodeId = 1;

/// The variable index stored in the two terminal nodes (below every real variable).
const TERMINAL_VAR: u32 = u32::MAX;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct Node {
    var: u32,
    lo: NodeId,
    hi: NodeId,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Op {
    And,
    Or,
}

/// The arena, the unique table and the operation caches.
#[derive(Debug)]
pub(crate) struct Bdd {
    nodes: Vec<Node>,
    /// Hash-consing: (var, lo, hi) -> node id, so every function has one node.
    unique: FxHashMap<Node, NodeId>,
    /// Memo of `and`/`or` over ordered operand pairs.
    apply_cache: FxHashMap<(Op, NodeId, NodeId), NodeId>,
    /// Memo of `not`.
    not_cache: FxHashMap<NodeId, NodeId>,
    /// Memo of `ite`.
    ite_cache: FxHashMap<(NodeId, NodeId, NodeId), NodeId>,
}

impl Bdd {
    /// An empty manager holding just the two terminals.
    pub(crate) fn new() -> Self {
        let term = |_| Node {
            var: TERMINAL_VAR,
            lo: 0,
            hi: 0,
        };
        Self {
            nodes: vec![term(0), term(1)],
            unique: FxHashMap::default(),
            apply_cache: FxHashMap::default(),
            not_cache: FxHashMap::default(),
            ite_cache: FxHashMap::default(),
        }
    }

    /// How many nodes the arena holds (a memory measure for budgets).
    pub(crate) fn len(&self) -> usize {
        self.nodes.len()
    }

    /// The variable tested at `f`, `None` for a terminal.
    #[inline]
    pub(crate) fn var(&self, f: NodeId) -> Option<u32> {
        let v = self.nodes[f as usize].var;
        (v != TERMINAL_VAR).then_some(v)
    }

    /// The low (variable false) child of an internal node.
    #[inline]
    pub(crate) fn lo(&self, f: NodeId) -> NodeId {
        self.nodes[f as usize].lo
    }

    /// The high (variable true) child of an internal node.
    #[inline]
    pub(crate) fn hi(&self, f: NodeId) -> NodeId {
        self.nodes[f as usize].hi
    }

    #[inline]
    fn level(&self, f: NodeId) -> u32 {
        self.nodes[f as usize].var
    }

    /// The node `if var then hi else lo`, reduced and hash-consed.
    pub(crate) fn mk(&mut self, var: u32, lo: NodeId, hi: NodeId) -> NodeId {
        if lo == hi {
            return lo;
        }
        let node = Node { var, lo, hi };
        if let Some(&id) = self.unique.get(&node) {
            return id;
        }
        let id = self.nodes.len() as NodeId;
        self.nodes.push(node);
        self.unique.insert(node, id);
        id
    }

    /// The function of one variable.
    pub(crate) fn var_node(&mut self, var: u32) -> NodeId {
        self.mk(var, FALSE, TRUE)
    }

    /// Negation.
    pub(crate) fn not(&mut self, f: NodeId) -> NodeId {
        match f {
            FALSE => return TRUE,
            TRUE => return FALSE,
            _ => {}
        }
        if let Some(&r) = self.not_cache.get(&f) {
            return r;
        }
        let Node { var, lo, hi } = self.nodes[f as usize];
        let l = self.not(lo);
        let h = self.not(hi);
        let r = self.mk(var, l, h);
        self.not_cache.insert(f, r);
        self.not_cache.insert(r, f);
        r
    }

    /// Conjunction.
    pub(crate) fn and(&mut self, f: NodeId, g: NodeId) -> NodeId {
        self.apply(Op::And, f, g)
    }

    /// Disjunction.
    pub(crate) fn or(&mut self, f: NodeId, g: NodeId) -> NodeId {
        self.apply(Op::Or, f, g)
    }

    /// Equivalence `f <-> g`.
    pub(crate) fn iff(&mut self, f: NodeId, g: NodeId) -> NodeId {
        let ng = self.not(g);
        self.ite(f, g, ng)
    }

    /// Implication `f -> g`.
    pub(crate) fn implies(&mut self, f: NodeId, g: NodeId) -> NodeId {
        let nf = self.not(f);
        self.or(nf, g)
    }

    fn apply(&mut self, op: Op, f: NodeId, g: NodeId) -> NodeId {
        // Terminal cases.
        match op {
            Op::And => {
                if f == FALSE || g == FALSE {
                    return FALSE;
                }
                if f == TRUE || f == g {
                    return g;
                }
                if g == TRUE {
                    return f;
                }
            }
            Op::Or => {
                if f == TRUE || g == TRUE {
                    return TRUE;
                }
                if f == FALSE || f == g {
                    return g;
                }
                if g == FALSE {
                    return f;
                }
            }
        }
        let (f, g) = if f <= g { (f, g) } else { (g, f) };
        if let Some(&r) = self.apply_cache.get(&(op, f, g)) {
            return r;
        }
        let (vf, vg) = (self.level(f), self.level(g));
        let var = vf.min(vg);
        let (f0, f1) = if vf == var {
            (self.lo(f), self.hi(f))
        } else {
            (f, f)
        };
        let (g0, g1) = if vg == var {
            (self.lo(g), self.hi(g))
        } else {
            (g, g)
        };
        let lo = self.apply(op, f0, g0);
        let hi = self.apply(op, f1, g1);
        let r = self.mk(var, lo, hi);
        self.apply_cache.insert((op, f, g), r);
        r
    }

    /// If-then-else: `(f & g) | (!f & h)`.
    pub(crate) fn ite(&mut self, f: NodeId, g: NodeId, h: NodeId) -> NodeId {
        if f == TRUE {
            return g;
        }
        if f == FALSE {
            return h;
        }
        if g == h {
            return g;
        }
        if g == TRUE && h == FALSE {
            return f;
        }
        if g == FALSE && h == TRUE {
            return self.not(f);
        }
        if g == TRUE {
            return self.or(f, h);
        }
        if h == FALSE {
            return self.and(f, g);
        }
        if let Some(&r) = self.ite_cache.get(&(f, g, h)) {
            return r;
        }
        let var = self.level(f).min(self.level(g)).min(self.level(h));
        let split = |bdd: &Self, x: NodeId| {
            if bdd.level(x) == var {
                (bdd.lo(x), bdd.hi(x))
            } else {
                (x, x)
            }
        };
        let (f0, f1) = split(self, f);
        let (g0, g1) = split(self, g);
        let (h0, h1) = split(self, h);
        let lo = self.ite(f0, g0, h0);
        let hi = self.ite(f1, g1, h1);
        let r = self.mk(var, lo, hi);
        self.ite_cache.insert((f, g, h), r);
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_forms_coincide() {
        let mut b = Bdd::new();
        let x = b.var_node(0);
        let y = b.var_node(1);
        let xy = b.and(x, y);
        let nx = b.not(x);
        let ny = b.not(y);
        let nxny = b.or(nx, ny);
        let demorgan = b.not(nxny);
        assert_eq!(xy, demorgan);
        let e1 = b.iff(x, y);
        let t = b.ite(x, y, ny);
        assert_eq!(e1, t);
        let imp = b.implies(x, x);
        assert_eq!(imp, TRUE);
    }
}
