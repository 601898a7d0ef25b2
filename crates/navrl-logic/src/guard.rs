//! Readable transition guards, simplified under the automaton's alphabet.
//!
//! A state's decision diagram gives, for each target `t`, the set `G_t` of letters leading to
//! it. Its guard is written as a sum of products (a disjunction of conjunctions of literals)
//! computed by Minato–Morreale's irredundant sum-of-products algorithm (ISOP; Minato, "Fast
//! generation of prime-irredundant covers from binary decision diagrams", 1993) on BDDs, with
//! the letters outside the declared alphabet as don't-cares: the cover `f` only has to satisfy
//! `G_t ∧ C ≤ f ≤ G_t ∨ ¬C`, `C` being the alphabet. Under "at most one atom" the guard of
//! "the empty letter or `yellow`" is then `!blue & !red` instead of a conjunction over every
//! atom, and a target that only impossible letters reach (the sink they are sent to) has no
//! guard at all. The cover of the complement is also computed and the shorter text wins
//! (`!(a | b)` style). Over the full alphabet the guards stay exact, disjoint and covering.
//!
//! Cost: per state and target, one BDD of the target's letter set (linear in the diagram) and
//! one ISOP (memoised on the pair of bounds); the cover can still be exponential in the atoms
//! for unlucky functions, but it is irredundant (no cube can be dropped) and usually much
//! shorter than the diagram's one-conjunction-per-path expansion.

use crate::Alphabet;
use crate::bdd::{Bdd, FALSE, NodeId, TRUE};
use crate::construct::{DNode, Edge, LEAF};
use crate::hash::FxHashMap;

/// A conjunction of literals: (atom index, value), by increasing atom index.
pub(crate) type Cube = Vec<(u32, bool)>;

/// A guard: a sum of products, possibly negated as a whole (`!(…)`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Guard {
    pub(crate) cubes: Vec<Cube>,
    pub(crate) negated: bool,
}

impl Guard {
    /// The guard over atom names (`red & !blue`, `true`, `!(a | b)`).
    pub(crate) fn text(&self, name: &dyn Fn(u32) -> String) -> String {
        let inner = sop(&self.cubes, " & ", " | ", "true", &|v, b| {
            if b { name(v) } else { format!("!{}", name(v)) }
        });
        if self.negated {
            format!("!({inner})")
        } else {
            inner
        }
    }

    /// The guard in HOA's label syntax over `AP` indices (`0&!1 | 2`, `t`).
    pub(crate) fn hoa(&self) -> String {
        let inner = sop(&self.cubes, "&", " | ", "t", &|v, b| {
            if b { format!("{v}") } else { format!("!{v}") }
        });
        if self.negated {
            format!("!({inner})")
        } else {
            inner
        }
    }
}

fn sop(
    cubes: &[Cube],
    and: &str,
    or: &str,
    truth: &str,
    lit: &dyn Fn(u32, bool) -> String,
) -> String {
    if cubes.iter().any(Vec::is_empty) {
        return truth.into();
    }
    let parts: Vec<String> = cubes
        .iter()
        .map(|c| {
            c.iter()
                .map(|&(v, b)| lit(v, b))
                .collect::<Vec<_>>()
                .join(and)
        })
        .collect();
    if parts.len() == 1 {
        return parts.into_iter().next().expect("one part");
    }
    parts
        .iter()
        .map(|p| {
            if p.contains(and.trim()) {
                format!("({p})")
            } else {
                p.clone()
            }
        })
        .collect::<Vec<_>>()
        .join(or)
}

/// The BDD of the declared alphabet over atoms `0..n`; BDD variable `v` stands for atom
/// `atom_at[v]` (the identity when `atom_at` is empty).
pub(crate) fn care_set(
    bdd: &mut Bdd,
    alphabet: &Alphabet,
    atoms: &[String],
    atom_at: &[u32],
) -> NodeId {
    let n = atoms.len() as u32;
    let atom = |v: u32| {
        if atom_at.is_empty() {
            v
        } else {
            atom_at[v as usize]
        }
    };
    match alphabet {
        Alphabet::All => TRUE,
        Alphabet::AtMostOne => {
            let (mut zero, mut one) = (TRUE, TRUE);
            for v in (0..n).rev() {
                let z = bdd.mk(v, zero, one);
                let o = bdd.mk(v, one, FALSE);
                zero = z;
                one = o;
            }
            zero
        }
        Alphabet::Explicit(labels) => {
            let mut any = FALSE;
            for l in labels {
                let mut cube = TRUE;
                for v in (0..n).rev() {
                    let on = l.iter().any(|a| *a == atoms[atom(v) as usize]);
                    cube = if on {
                        bdd.mk(v, FALSE, cube)
                    } else {
                        bdd.mk(v, cube, FALSE)
                    };
                }
                any = bdd.or(any, cube);
            }
            any
        }
    }
}

/// Guard computation for one automaton: a BDD manager, the alphabet and ISOP's memo.
pub(crate) struct Guards<'a> {
    nodes: &'a [DNode],
    /// BDD variable of each atom: its rank in an order every diagram path follows, so the
    /// diagram's nodes map to BDD nodes one to one (`mk`, no `ite`).
    rank: Vec<u32>,
    /// Atom of each BDD variable.
    atom_at: Vec<u32>,
    /// Whether `rank` is an order of every path (else diagrams are converted with `ite`).
    ordered: bool,
    bdd: Bdd,
    care: NodeId,
    not_care: NodeId,
    isop_memo: FxHashMap<(NodeId, NodeId), (NodeId, Vec<Cube>)>,
    /// Memo of [`Guards::letters_to`], dense by diagram node: `letters_val[e]` is valid for the
    /// current (root, target) pair when `letters_stamp[e] == stamp` (no clearing between pairs).
    letters_val: Vec<NodeId>,
    letters_stamp: Vec<u32>,
    stamp: u32,
}

impl<'a> Guards<'a> {
    pub(crate) fn new(nodes: &'a [DNode], alphabet: &Alphabet, atoms: &[String]) -> Self {
        let order = path_order(nodes, atoms.len());
        let ordered = order.is_some();
        let atom_at = order.unwrap_or_else(|| (0..atoms.len() as u32).collect());
        let mut rank = vec![0; atoms.len()];
        for (r, &a) in atom_at.iter().enumerate() {
            rank[a as usize] = r as u32;
        }
        let mut bdd = Bdd::new();
        let care = care_set(&mut bdd, alphabet, atoms, &atom_at);
        let not_care = bdd.not(care);
        Self {
            nodes,
            rank,
            atom_at,
            ordered,
            bdd,
            care,
            not_care,
            isop_memo: FxHashMap::default(),
            letters_val: vec![FALSE; nodes.len()],
            letters_stamp: vec![0; nodes.len()],
            stamp: 0,
        }
    }

    /// The guards of the diagram at `root`: one per target some declared letter reaches, in
    /// first-met order (depth first, `lo` before `hi`).
    pub(crate) fn of(&mut self, root: Edge) -> Vec<(Guard, u32)> {
        let mut targets = Vec::new();
        let mut seen = crate::hash::FxHashSet::default();
        let mut stack = vec![root];
        while let Some(e) = stack.pop() {
            if !seen.insert(e) {
                continue;
            }
            if e & LEAF != 0 {
                targets.push(e & !LEAF);
            } else {
                let n = self.nodes[e as usize];
                stack.push(n.hi);
                stack.push(n.lo);
            }
        }
        let mut out = Vec::with_capacity(targets.len());
        for t in targets {
            let g = self.letters_to(root, t);
            let lower = self.bdd.and(g, self.care);
            if lower == FALSE {
                continue;
            }
            let upper = self.bdd.or(g, self.not_care);
            let (_, direct) = self.isop(lower, upper);
            let (nl, nu) = (self.bdd.not(upper), self.bdd.not(lower));
            let (_, complement) = self.isop(nl, nu);
            let direct = Guard {
                cubes: direct,
                negated: false,
            };
            let complement = Guard {
                cubes: complement,
                negated: true,
            };
            let size = |g: &Guard| g.cubes.iter().map(|c| c.len() + 1).sum::<usize>();
            // Prefer the direct form on ties, and `true` over `!(false)`.
            let mut best = if !complement.cubes.is_empty() && size(&complement) + 2 < size(&direct)
            {
                complement
            } else {
                direct
            };
            for cube in &mut best.cubes {
                for lit in cube.iter_mut() {
                    lit.0 = self.atom_at[lit.0 as usize];
                }
                cube.sort_unstable();
            }
            out.push((best, t));
        }
        out
    }

    /// The BDD of the letters that lead from `root` to target `t`.
    fn letters_to(&mut self, root: Edge, t: u32) -> NodeId {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.letters_stamp.fill(0);
            self.stamp = 1;
        }
        self.letters_rec(root, t)
    }

    fn letters_rec(&mut self, e: Edge, t: u32) -> NodeId {
        if e & LEAF != 0 {
            return if e & !LEAF == t { TRUE } else { FALSE };
        }
        let i = e as usize;
        if self.letters_stamp[i] == self.stamp {
            return self.letters_val[i];
        }
        let n = self.nodes[i];
        let lo = self.letters_rec(n.lo, t);
        let hi = self.letters_rec(n.hi, t);
        let v = self.rank[n.var as usize];
        let r = if self.ordered {
            self.bdd.mk(v, lo, hi)
        } else {
            let x = self.bdd.var_node(v);
            self.bdd.ite(x, hi, lo)
        };
        self.letters_stamp[i] = self.stamp;
        self.letters_val[i] = r;
        r
    }

    /// Minato–Morreale ISOP: an irredundant cover `f` (BDD and cubes) with `l ≤ f ≤ u`.
    fn isop(&mut self, l: NodeId, u: NodeId) -> (NodeId, Vec<Cube>) {
        if l == FALSE {
            return (FALSE, Vec::new());
        }
        if u == TRUE {
            return (TRUE, vec![Vec::new()]);
        }
        if let Some(r) = self.isop_memo.get(&(l, u)) {
            return r.clone();
        }
        let x = match (self.bdd.var(l), self.bdd.var(u)) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => unreachable!("l is not false and u is not true, so l ≤ u fails"),
        };
        let cof = |bdd: &Bdd, f: NodeId| {
            if bdd.var(f) == Some(x) {
                (bdd.lo(f), bdd.hi(f))
            } else {
                (f, f)
            }
        };
        let (l0, l1) = cof(&self.bdd, l);
        let (u0, u1) = cof(&self.bdd, u);
        let nu1 = self.bdd.not(u1);
        let a0 = self.bdd.and(l0, nu1);
        let (f0, c0) = self.isop(a0, u0);
        let nu0 = self.bdd.not(u0);
        let a1 = self.bdd.and(l1, nu0);
        let (f1, c1) = self.isop(a1, u1);
        let nf0 = self.bdd.not(f0);
        let nf1 = self.bdd.not(f1);
        let r0 = self.bdd.and(l0, nf0);
        let r1 = self.bdd.and(l1, nf1);
        let rest = self.bdd.or(r0, r1);
        let both = self.bdd.and(u0, u1);
        let (fs, cs) = self.isop(rest, both);
        let xv = self.bdd.var_node(x);
        let with_x = self.bdd.ite(xv, f1, f0);
        let f = self.bdd.or(with_x, fs);
        let mut cubes = Vec::with_capacity(c0.len() + c1.len() + cs.len());
        for (c, val) in [(c0, false), (c1, true)] {
            for mut cube in c {
                cube.insert(0, (x, val));
                cubes.push(cube);
            }
        }
        cubes.extend(cs);
        self.isop_memo.insert((l, u), (f, cubes.clone()));
        (f, cubes)
    }
}

/// An order of the atoms that every path of the diagrams follows (a topological order of
/// "tested just above"), atoms never tested last; `None` if there is none (compiled and loaded
/// automata always test atoms in one fixed order).
fn path_order(nodes: &[DNode], k: usize) -> Option<Vec<u32>> {
    let mut succ: Vec<Vec<u32>> = vec![Vec::new(); k];
    let mut indeg = vec![0usize; k];
    let mut tested = vec![false; k];
    for n in nodes {
        tested[n.var as usize] = true;
        for c in [n.lo, n.hi] {
            if c & LEAF == 0 {
                let w = nodes[c as usize].var;
                if !succ[n.var as usize].contains(&w) {
                    succ[n.var as usize].push(w);
                    indeg[w as usize] += 1;
                }
            }
        }
    }
    let mut order = Vec::with_capacity(k);
    let mut ready: Vec<u32> = (0..k as u32)
        .rev()
        .filter(|&v| tested[v as usize] && indeg[v as usize] == 0)
        .collect();
    while let Some(v) = ready.pop() {
        order.push(v);
        for &w in &succ[v as usize] {
            indeg[w as usize] -= 1;
            if indeg[w as usize] == 0 {
                ready.push(w);
            }
        }
    }
    if order.len() != tested.iter().filter(|&&t| t).count() {
        return None;
    }
    order.extend((0..k as u32).filter(|&v| !tested[v as usize]));
    Some(order)
}
