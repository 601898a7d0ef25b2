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

/// A unique-table slot.
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    var: u32,
    lo: NodeId,
    hi: NodeId,
    id: NodeId,
}

/// Operation tags of the computed table.
const OP_AND: u32 = 1;
const OP_OR: u32 = 2;
const OP_NOT: u32 = 3;
const OP_ITE: u32 = 4;

/// One entry of the computed table: (tag, f, g, h) -> result. Tag 0 = empty.
#[derive(Debug, Clone, Copy, Default)]
struct CacheEntry {
    tag: u32,
    f: NodeId,
    g: NodeId,
    h: NodeId,
    res: NodeId,
}

/// Hashes four ids (multiply-add, then a 64-bit finaliser so every input bit reaches the low
/// bits that index the tables).
#[inline]
pub(crate) fn mix(a: u32, b: u32, c: u32, d: u32) -> usize {
    let mut x = u64::from(a)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(u64::from(b).wrapping_mul(0xC2B2_AE3D_27D4_EB4F))
        .wrapping_add(u64::from(c).wrapping_mul(0x1656_67B1_9E37_79F9))
        .wrapping_add(u64::from(d).wrapping_mul(0x27D4_EB2F_1656_67C5));
    x ^= x >> 32;
    x = x.wrapping_mul(0xD6E8_FEB8_6659_FD93);
    x ^= x >> 29;
    x as usize
}

/// The arena, the unique table and the computed table.
///
/// The unique table is open addressing over node ids (linear probing, at most half full);
/// the computed table is a direct-mapped, lossy cache (as in CUDD): a collision overwrites,
/// which costs recomputation, never a wrong answer. It grows with the arena.
#[derive(Debug)]
pub(crate) struct Bdd {
    nodes: Vec<Node>,
    /// Hash-consing: slots hold the node and its id (id 0 = empty slot), so every function has
    /// one node and a probe never leaves the table.
    unique: Vec<Slot>,
    cache: Vec<CacheEntry>,
    /// Insertions since the computed table last grew: a busy table doubles (up to
    /// `MAX_CACHE`), so heavy compilations keep their memo and small ones stay cheap.
    cache_puts: usize,
}

/// The largest computed table (entries of 20 bytes).
const MAX_CACHE: usize = 1 << 21;

impl Bdd {
    /// An empty manager holding just the two terminals.
    pub(crate) fn new() -> Self {
        let term = Node {
            var: TERMINAL_VAR,
            lo: 0,
            hi: 0,
        };
        Self {
            nodes: vec![term, term],
            unique: vec![Slot::default(); 1 << 12],
            cache: vec![CacheEntry::default(); 1 << 12],
            cache_puts: 0,
        }
    }

    #[inline]
    fn cache_get(&self, tag: u32, f: NodeId, g: NodeId, h: NodeId) -> Option<NodeId> {
        let e = &self.cache[mix(tag, f, g, h) & (self.cache.len() - 1)];
        (e.tag == tag && e.f == f && e.g == g && e.h == h).then_some(e.res)
    }

    #[inline]
    fn cache_put(&mut self, tag: u32, f: NodeId, g: NodeId, h: NodeId, res: NodeId) {
        self.cache_puts += 1;
        if self.cache_puts > self.cache.len() && self.cache.len() < MAX_CACHE {
            self.resize_cache(self.cache.len() * 4);
        }
        let i = mix(tag, f, g, h) & (self.cache.len() - 1);
        self.cache[i] = CacheEntry { tag, f, g, h, res };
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
        let mask = self.unique.len() - 1;
        let mut i = mix(var, lo, hi, 0) & mask;
        loop {
            let slot = self.unique[i];
            if slot.id == 0 {
                break;
            }
            if slot.var == var && slot.lo == lo && slot.hi == hi {
                return slot.id;
            }
            i = (i + 1) & mask;
        }
        let id = self.nodes.len() as NodeId;
        self.nodes.push(Node { var, lo, hi });
        self.unique[i] = Slot { var, lo, hi, id };
        if self.nodes.len() * 2 > self.unique.len() {
            self.grow();
        }
        id
    }

    /// Doubles the unique table (rehashing) and lets the computed table grow with it.
    fn grow(&mut self) {
        let cap = self.unique.len() * 2;
        let mut unique = vec![Slot::default(); cap];
        for slot in &self.unique {
            if slot.id != 0 {
                let mut i = mix(slot.var, slot.lo, slot.hi, 0) & (cap - 1);
                while unique[i].id != 0 {
                    i = (i + 1) & (cap - 1);
                }
                unique[i] = *slot;
            }
        }
        self.unique = unique;
        if self.cache.len() < cap && cap <= MAX_CACHE {
            self.resize_cache(cap);
        }
    }

    /// Resizes the computed table, keeping the entries that still fit.
    fn resize_cache(&mut self, cap: usize) {
        let old = std::mem::replace(&mut self.cache, vec![CacheEntry::default(); cap]);
        for e in old {
            if e.tag != 0 {
                let i = mix(e.tag, e.f, e.g, e.h) & (cap - 1);
                self.cache[i] = e;
            }
        }
        self.cache_puts = 0;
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
        if let Some(r) = self.cache_get(OP_NOT, f, 0, 0) {
            return r;
        }
        let Node { var, lo, hi } = self.nodes[f as usize];
        let l = self.not(lo);
        let h = self.not(hi);
        let r = self.mk(var, l, h);
        self.cache_put(OP_NOT, f, 0, 0, r);
        self.cache_put(OP_NOT, r, 0, 0, f);
        r
    }

    /// Conjunction.
    pub(crate) fn and(&mut self, f: NodeId, g: NodeId) -> NodeId {
        self.apply(OP_AND, f, g)
    }

    /// Disjunction.
    pub(crate) fn or(&mut self, f: NodeId, g: NodeId) -> NodeId {
        self.apply(OP_OR, f, g)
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

    fn apply(&mut self, op: u32, f: NodeId, g: NodeId) -> NodeId {
        // Terminal cases.
        if op == OP_AND {
            if f == FALSE || g == FALSE {
                return FALSE;
            }
            if f == TRUE || f == g {
                return g;
            }
            if g == TRUE {
                return f;
            }
        } else {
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
        let (f, g) = if f <= g { (f, g) } else { (g, f) };
        if let Some(r) = self.cache_get(op, f, g, 0) {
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
        self.cache_put(op, f, g, 0, r);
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
        if g == FALSE {
            let nf = self.not(f);
            return self.and(nf, h);
        }
        if h == TRUE {
            let nf = self.not(f);
            return self.or(nf, g);
        }
        if let Some(r) = self.cache_get(OP_ITE, f, g, h) {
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
        self.cache_put(OP_ITE, f, g, h, r);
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
