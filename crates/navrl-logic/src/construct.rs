//! From a parsed formula to a complete DFA with symbolic transitions, before minimisation.
//!
//! # Algorithm: symbolic derivatives over a BDD of obligations
//!
//! Both logics are compiled through one core: LDLf with tests, the empty trace included
//! (De Giacomo & Vardi, "Linear temporal logic and linear dynamic logic on finite traces",
//! IJCAI 2013). LTLf is first translated to it (`φ U ψ` becomes `<(φ?; true)*>(ψ ∧ ¬end)`,
//! `X[!] φ` becomes `<true>(φ ∧ ¬end)`, …), which also fixes the empty-trace behaviour to
//! Lydia's. Core formulas are hash-consed, so equal subformulas share one id.
//!
//! A DFA state is a Boolean function over *obligation variables*, one per diamond subformula
//! `<ρ>ψ` of the Fischer–Ladner closure, stored as a node of a reduced ordered BDD. Canonicity of
//! the BDD makes two propositionally equivalent residuals the same state, which keeps the
//! explored automaton close to the minimal one. One step of the construction is the Brzozowski
//! derivative of the state by a symbolic letter: every obligation variable `v` is replaced by
//! its *unfolding* `unfold(v)`, a BDD whose upper variables are the letter's atoms and whose
//! lower variables are the obligations of the next step:
//!
//! ```text
//! unfold(<P>ψ)     = P(letter) ∧ next(ψ)
//! unfold(<φ?>ψ)    = unfold(φ) ∧ unfold(ψ)
//! unfold(<ρ+σ>ψ)   = unfold(<ρ>ψ) ∨ unfold(<σ>ψ)
//! unfold(<ρ;σ>ψ)   = unfold(<ρ><σ>ψ)
//! unfold(<ρ*>ψ)    = unfold(ψ) ∨ unfold(<ρ>F(<ρ*>ψ))       unfold(F(χ)) = false
//! ```
//!
//! `F(χ)` is De Giacomo and Vardi's marker for a star iteration that has not yet consumed a
//! letter: reaching it through tests alone contributes nothing (the least fixpoint), which is
//! the standard fix for `*` over test-only loops; `next` drops the markers once a letter is read.
//! Negation and boxes (`[ρ]ψ = ¬<ρ>¬ψ`) are plain BDD negation. The substitution of unfoldings
//! into a state is a memoised BDD composition shared by all states, and every unfolding is
//! computed once per compilation.
//!
//! Because letter variables come first in the order, the composed BDD *is* the symbolic
//! transition function: its letter part is a decision diagram over atoms and each node where it
//! first tests an obligation variable is a successor state. A state accepts when it holds on the
//! empty remaining trace, a fixed assignment of the obligation variables (`eps` below).
//!
//! Cost: one composition per reachable state; the number of states explored is at most the
//! number of distinct Boolean functions over the closure (doubly exponential in the worst case,
//! as it must be for LTLf), and in practice close to the minimal DFA's size. Memory is bounded
//! by the state budget and a BDD node budget.

use crate::bdd::{Bdd, FALSE, NodeId, TRUE};
use crate::error::Error;
use crate::hash::{FxHashMap, FxHashSet};
use crate::syntax::{Ast, Regex};
use crate::{Logic, Semantics};

/// A core formula id.
pub(crate) type F = u32;
/// A core regex id.
type Re = u32;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum FNode {
    Tt,
    Ff,
    Not(F),
    And(F, F),
    Or(F, F),
    Diamond(Re, F),
    /// De Giacomo–Vardi's `F_ψ`: ψ, but only after a letter has been consumed.
    Marked(F),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum RNode {
    /// One step whose letter satisfies the propositional BDD (over letter variables).
    Prop(NodeId),
    Test(F),
    Seq(Re, Re),
    Alt(Re, Re),
    Star(Re),
}

/// A symbolic edge: a decision node index, or a leaf state (high bit set).
pub(crate) type Edge = u32;
/// The tag bit of a leaf edge.
pub(crate) const LEAF: u32 = 1 << 31;

/// A decision node over letter atoms: test atom `var`, go to `hi` if it is true, else `lo`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) struct DNode {
    pub(crate) var: u32,
    pub(crate) lo: Edge,
    pub(crate) hi: Edge,
}

/// A complete DFA with symbolic transitions, as explored (not yet minimal).
#[derive(Debug, Clone)]
pub(crate) struct Raw {
    pub(crate) initial: u32,
    pub(crate) accepting: Vec<bool>,
    /// Per state, the root of its decision diagram over letters.
    pub(crate) roots: Vec<Edge>,
    /// Shared decision nodes (hash-consed).
    pub(crate) nodes: Vec<DNode>,
}

/// Hash-consed store of decision nodes (open addressing, linear probing, at most half full).
#[derive(Debug, Default)]
pub(crate) struct DStore {
    pub(crate) nodes: Vec<DNode>,
    /// Slots hold `id + 1` (0 = empty).
    slots: Vec<u32>,
}

impl DStore {
    #[inline]
    fn slot_of(n: &DNode, mask: usize) -> usize {
        crate::bdd::mix(n.var, n.lo, n.hi, 0) & mask
    }

    pub(crate) fn mk(&mut self, var: u32, lo: Edge, hi: Edge) -> Edge {
        if lo == hi {
            return lo;
        }
        if self.slots.is_empty() {
            self.slots = vec![0; 1 << 10];
        }
        let n = DNode { var, lo, hi };
        let mask = self.slots.len() - 1;
        let mut i = Self::slot_of(&n, mask);
        loop {
            let s = self.slots[i];
            if s == 0 {
                break;
            }
            if self.nodes[(s - 1) as usize] == n {
                return s - 1;
            }
            i = (i + 1) & mask;
        }
        let id = self.nodes.len() as u32;
        self.nodes.push(n);
        self.slots[i] = id + 1;
        if self.nodes.len() * 2 > self.slots.len() {
            let cap = self.slots.len() * 2;
            let mut slots = vec![0; cap];
            for (j, m) in self.nodes.iter().enumerate() {
                let mut k = Self::slot_of(m, cap - 1);
                while slots[k] != 0 {
                    k = (k + 1) & (cap - 1);
                }
                slots[k] = j as u32 + 1;
            }
            self.slots = slots;
        }
        id
    }
}

/// The compiler's working state for one formula.
pub(crate) struct Builder {
    pub(crate) bdd: Bdd,
    n_atoms: u32,
    fnodes: Vec<FNode>,
    fmap: FxHashMap<FNode, F>,
    rnodes: Vec<RNode>,
    rmap: FxHashMap<RNode, Re>,
    /// Obligation variable of each (marker-free) diamond formula; its BDD variable is
    /// `n_atoms + index`.
    var_of: FxHashMap<F, u32>,
    /// The diamond formula of each obligation variable.
    vars: Vec<F>,
    /// Memo: unfolding of a formula (a BDD over letter and next-step obligation variables).
    unfold_memo: FxHashMap<F, NodeId>,
    /// Memo: whether a formula holds on the empty trace.
    eps_memo: FxHashMap<F, bool>,
    /// Memo: the formula with markers removed.
    strip_memo: FxHashMap<F, F>,
    /// Memo: the BDD over obligation variables of a (stripped) formula.
    skel_memo: FxHashMap<F, NodeId>,
    /// Per obligation variable, its unfolding (filled lazily).
    var_unfold: Vec<Option<NodeId>>,
    /// Per obligation variable, its value on the empty trace (filled lazily).
    var_eps: Vec<Option<bool>>,
    /// Memo of the composition `state -> state[v := unfold(v)]`, shared across states,
    /// indexed by BDD node (`u32::MAX` = not computed).
    compose_memo: Vec<NodeId>,
    true_prop: NodeId,
}

impl Builder {
    pub(crate) fn new(n_atoms: usize) -> Self {
        let mut b = Self {
            bdd: Bdd::new(),
            n_atoms: n_atoms as u32,
            fnodes: Vec::new(),
            fmap: FxHashMap::default(),
            rnodes: Vec::new(),
            rmap: FxHashMap::default(),
            var_of: FxHashMap::default(),
            vars: Vec::new(),
            unfold_memo: FxHashMap::default(),
            eps_memo: FxHashMap::default(),
            strip_memo: FxHashMap::default(),
            skel_memo: FxHashMap::default(),
            var_unfold: Vec::new(),
            var_eps: Vec::new(),
            compose_memo: Vec::new(),
            true_prop: TRUE,
        };
        b.f(FNode::Tt);
        b.f(FNode::Ff);
        b
    }

    // ----- hash-consed core formulas, with light simplification -----

    fn f(&mut self, n: FNode) -> F {
        if let Some(&id) = self.fmap.get(&n) {
            return id;
        }
        let id = self.fnodes.len() as F;
        self.fnodes.push(n);
        self.fmap.insert(n, id);
        id
    }

    fn tt(&mut self) -> F {
        self.f(FNode::Tt)
    }
    fn ff(&mut self) -> F {
        self.f(FNode::Ff)
    }

    fn not(&mut self, a: F) -> F {
        match self.fnodes[a as usize] {
            FNode::Tt => self.ff(),
            FNode::Ff => self.tt(),
            FNode::Not(x) => x,
            _ => self.f(FNode::Not(a)),
        }
    }

    fn and(&mut self, a: F, b: F) -> F {
        match (self.fnodes[a as usize], self.fnodes[b as usize]) {
            (FNode::Ff, _) | (_, FNode::Ff) => self.ff(),
            (FNode::Tt, _) => b,
            (_, FNode::Tt) => a,
            _ if a == b => a,
            _ => self.f(FNode::And(a.min(b), a.max(b))),
        }
    }

    fn or(&mut self, a: F, b: F) -> F {
        match (self.fnodes[a as usize], self.fnodes[b as usize]) {
            (FNode::Tt, _) | (_, FNode::Tt) => self.tt(),
            (FNode::Ff, _) => b,
            (_, FNode::Ff) => a,
            _ if a == b => a,
            _ => self.f(FNode::Or(a.min(b), a.max(b))),
        }
    }

    fn diamond(&mut self, r: Re, a: F) -> F {
        if matches!(self.fnodes[a as usize], FNode::Ff) {
            return self.ff();
        }
        if let RNode::Prop(FALSE) = self.rnodes[r as usize] {
            return self.ff();
        }
        self.f(FNode::Diamond(r, a))
    }

    fn r(&mut self, n: RNode) -> Re {
        if let Some(&id) = self.rmap.get(&n) {
            return id;
        }
        let id = self.rnodes.len() as Re;
        self.rnodes.push(n);
        self.rmap.insert(n, id);
        id
    }

    fn step_true(&mut self) -> Re {
        let t = self.true_prop;
        self.r(RNode::Prop(t))
    }

    /// `<true>tt`: a step exists (= `!end`).
    fn not_end(&mut self) -> F {
        let s = self.step_true();
        let tt = self.tt();
        self.diamond(s, tt)
    }

    // ----- translation from the surface syntax -----

    /// Translates a parsed formula; `atom_index` maps atom names to letter variables.
    pub(crate) fn translate(
        &mut self,
        ast: &Ast,
        logic: Logic,
        atom_index: &dyn Fn(&str) -> u32,
    ) -> F {
        match ast {
            Ast::Tt => self.tt(),
            Ast::Ff | Ast::False => self.ff(),
            Ast::True => self.not_end(),
            Ast::Atom(a) => {
                let v = self.bdd.var_node(atom_index(a));
                let r = self.r(RNode::Prop(v));
                let tt = self.tt();
                self.diamond(r, tt)
            }
            Ast::End => {
                let ne = self.not_end();
                self.not(ne)
            }
            Ast::Last => {
                let ne = self.not_end();
                let end = self.not(ne);
                let s = self.step_true();
                self.diamond(s, end)
            }
            Ast::Not(a) => {
                let x = self.translate(a, logic, atom_index);
                self.not(x)
            }
            Ast::And(a, b) => {
                let (x, y) = self.pair(a, b, logic, atom_index);
                self.and(x, y)
            }
            Ast::Or(a, b) => {
                let (x, y) = self.pair(a, b, logic, atom_index);
                self.or(x, y)
            }
            Ast::Implies(a, b) => {
                let (x, y) = self.pair(a, b, logic, atom_index);
                let nx = self.not(x);
                self.or(nx, y)
            }
            Ast::Equiv(a, b) => {
                let (x, y) = self.pair(a, b, logic, atom_index);
                let both = self.and(x, y);
                let (nx, ny) = (self.not(x), self.not(y));
                let neither = self.and(nx, ny);
                self.or(both, neither)
            }
            Ast::Next(a) => {
                let x = self.translate(a, logic, atom_index);
                self.strong_next(x)
            }
            Ast::WeakNext(a) => {
                let x = self.translate(a, logic, atom_index);
                let nx = self.not(x);
                let sn = self.strong_next(nx);
                self.not(sn)
            }
            Ast::Until(a, b) => {
                let (x, y) = self.pair(a, b, logic, atom_index);
                self.until(x, y)
            }
            Ast::Release(a, b) => {
                let (x, y) = self.pair(a, b, logic, atom_index);
                let (nx, ny) = (self.not(x), self.not(y));
                let u = self.until(nx, ny);
                self.not(u)
            }
            Ast::WeakUntil(a, b) => {
                let (x, y) = self.pair(a, b, logic, atom_index);
                let u = self.until(x, y);
                let g = self.always(x);
                self.or(u, g)
            }
            Ast::StrongRelease(a, b) => {
                let (x, y) = self.pair(a, b, logic, atom_index);
                let both = self.and(x, y);
                self.until(y, both)
            }
            Ast::Eventually(a) => {
                let x = self.translate(a, logic, atom_index);
                self.eventually(x)
            }
            Ast::Always(a) => {
                let x = self.translate(a, logic, atom_index);
                self.always(x)
            }
            Ast::Diamond(r, a) => {
                let re = self.translate_re(r, logic, atom_index);
                let x = self.translate(a, logic, atom_index);
                self.diamond(re, x)
            }
            Ast::Boxed(r, a) => {
                let re = self.translate_re(r, logic, atom_index);
                let x = self.translate(a, logic, atom_index);
                let nx = self.not(x);
                let d = self.diamond(re, nx);
                self.not(d)
            }
        }
    }

    fn pair(&mut self, a: &Ast, b: &Ast, logic: Logic, atom_index: &dyn Fn(&str) -> u32) -> (F, F) {
        let x = self.translate(a, logic, atom_index);
        let y = self.translate(b, logic, atom_index);
        (x, y)
    }

    /// `X[!] φ = <true>(φ ∧ ¬end)`.
    fn strong_next(&mut self, x: F) -> F {
        let ne = self.not_end();
        let body = self.and(x, ne);
        let s = self.step_true();
        self.diamond(s, body)
    }

    /// `φ U ψ = <(φ?; true)*>(ψ ∧ ¬end)`.
    fn until(&mut self, x: F, y: F) -> F {
        let test = self.r(RNode::Test(x));
        let s = self.step_true();
        let seq = self.r(RNode::Seq(test, s));
        let star = self.r(RNode::Star(seq));
        let ne = self.not_end();
        let body = self.and(y, ne);
        self.diamond(star, body)
    }

    /// `F φ = <true*>(φ ∧ ¬end)`.
    fn eventually(&mut self, x: F) -> F {
        let s = self.step_true();
        let star = self.r(RNode::Star(s));
        let ne = self.not_end();
        let body = self.and(x, ne);
        self.diamond(star, body)
    }

    /// `G φ = ¬F¬φ`.
    fn always(&mut self, x: F) -> F {
        let nx = self.not(x);
        let ev = self.eventually(nx);
        self.not(ev)
    }

    fn translate_re(&mut self, r: &Regex, logic: Logic, atom_index: &dyn Fn(&str) -> u32) -> Re {
        match r {
            Regex::Prop(p) => {
                let b = self.prop_bdd(p, atom_index);
                self.r(RNode::Prop(b))
            }
            Regex::Test(a) => {
                let x = self.translate(a, logic, atom_index);
                self.r(RNode::Test(x))
            }
            Regex::Seq(a, b) => {
                let x = self.translate_re(a, logic, atom_index);
                let y = self.translate_re(b, logic, atom_index);
                self.r(RNode::Seq(x, y))
            }
            Regex::Alt(a, b) => {
                let x = self.translate_re(a, logic, atom_index);
                let y = self.translate_re(b, logic, atom_index);
                self.r(RNode::Alt(x, y))
            }
            Regex::Star(a) => {
                let x = self.translate_re(a, logic, atom_index);
                self.r(RNode::Star(x))
            }
        }
    }

    /// The BDD (over letter variables) of a propositional formula.
    pub(crate) fn prop_bdd(&mut self, p: &Ast, atom_index: &dyn Fn(&str) -> u32) -> NodeId {
        prop_bdd(&mut self.bdd, p, atom_index)
    }

    // ----- the derivative machinery -----

    fn strip(&mut self, a: F) -> F {
        if let Some(&s) = self.strip_memo.get(&a) {
            return s;
        }
        let s = match self.fnodes[a as usize] {
            FNode::Tt | FNode::Ff => a,
            FNode::Marked(x) => self.strip(x),
            FNode::Not(x) => {
                let y = self.strip(x);
                self.not(y)
            }
            FNode::And(x, y) => {
                let (x, y) = (self.strip(x), self.strip(y));
                self.and(x, y)
            }
            FNode::Or(x, y) => {
                let (x, y) = (self.strip(x), self.strip(y));
                self.or(x, y)
            }
            FNode::Diamond(r, x) => {
                let y = self.strip(x);
                self.diamond(r, y)
            }
        };
        self.strip_memo.insert(a, s);
        s
    }

    /// The obligation variable of a marker-free diamond formula.
    fn var(&mut self, d: F) -> u32 {
        if let Some(&v) = self.var_of.get(&d) {
            return v;
        }
        let v = self.vars.len() as u32;
        self.vars.push(d);
        self.var_of.insert(d, v);
        self.var_unfold.push(None);
        self.var_eps.push(None);
        v
    }

    /// Numbers the obligation variables in depth-first order of the closure, before any is
    /// created lazily: the variables of one subformula (e.g. one conjunct `G(a1 -> F b1)`)
    /// become adjacent in the BDD order, so a state's suffix below them depends only on the
    /// other conjuncts and the composition memo is shared between states. Creating them in the
    /// order the BFS first meets them instead puts every conjunct's first variable above every
    /// second one, which makes each conjunction cost the size of the whole transition diagram.
    fn order_vars(&mut self, root: F) {
        let mut seen: FxHashSet<F> = FxHashSet::default();
        let mut stack = vec![root];
        while let Some(f) = stack.pop() {
            if !seen.insert(f) {
                continue;
            }
            match self.fnodes[f as usize] {
                FNode::Tt | FNode::Ff => {}
                FNode::Not(x) | FNode::Marked(x) => stack.push(x),
                FNode::And(x, y) | FNode::Or(x, y) => {
                    stack.push(y);
                    stack.push(x);
                }
                FNode::Diamond(r, c) => {
                    let d = self.strip(f);
                    self.var(d);
                    // The formulas `unfold` will meet from here, in the order it meets them.
                    let mut children = Vec::new();
                    match self.rnodes[r as usize] {
                        RNode::Prop(_) => children.push(c),
                        RNode::Test(t) => {
                            children.push(t);
                            children.push(c);
                        }
                        RNode::Alt(r1, r2) => {
                            children.push(self.diamond(r1, c));
                            children.push(self.diamond(r2, c));
                        }
                        RNode::Seq(r1, r2) => {
                            let inner = self.diamond(r2, c);
                            children.push(self.diamond(r1, inner));
                        }
                        RNode::Star(body) => {
                            children.push(c);
                            let marked = self.f(FNode::Marked(f));
                            children.push(self.diamond(body, marked));
                        }
                    }
                    stack.extend(children.into_iter().rev());
                }
            }
        }
    }

    /// The BDD over obligation variables of a formula (markers dropped): the state it denotes.
    pub(crate) fn skel(&mut self, a: F) -> NodeId {
        let a = self.strip(a);
        if let Some(&s) = self.skel_memo.get(&a) {
            return s;
        }
        let s = match self.fnodes[a as usize] {
            FNode::Tt => TRUE,
            FNode::Ff => FALSE,
            FNode::Not(x) => {
                let y = self.skel(x);
                self.bdd.not(y)
            }
            FNode::And(x, y) => {
                let (x, y) = (self.skel(x), self.skel(y));
                self.bdd.and(x, y)
            }
            FNode::Or(x, y) => {
                let (x, y) = (self.skel(x), self.skel(y));
                self.bdd.or(x, y)
            }
            FNode::Diamond(..) => {
                let v = self.var(a);
                self.bdd.var_node(self.n_atoms + v)
            }
            FNode::Marked(_) => unreachable!("markers are stripped"),
        };
        self.skel_memo.insert(a, s);
        s
    }

    fn unfold(&mut self, a: F) -> NodeId {
        if let Some(&u) = self.unfold_memo.get(&a) {
            return u;
        }
        let u = match self.fnodes[a as usize] {
            FNode::Tt => TRUE,
            FNode::Ff | FNode::Marked(_) => FALSE,
            FNode::Not(x) => {
                let y = self.unfold(x);
                self.bdd.not(y)
            }
            FNode::And(x, y) => {
                let x = self.unfold(x);
                if x == FALSE {
                    FALSE
                } else {
                    let y = self.unfold(y);
                    self.bdd.and(x, y)
                }
            }
            FNode::Or(x, y) => {
                let x = self.unfold(x);
                if x == TRUE {
                    TRUE
                } else {
                    let y = self.unfold(y);
                    self.bdd.or(x, y)
                }
            }
            FNode::Diamond(r, c) => match self.rnodes[r as usize] {
                RNode::Prop(p) => {
                    let next = self.skel(c);
                    self.bdd.and(p, next)
                }
                RNode::Test(t) => {
                    let x = self.unfold(t);
                    if x == FALSE {
                        FALSE
                    } else {
                        let y = self.unfold(c);
                        self.bdd.and(x, y)
                    }
                }
                RNode::Alt(r1, r2) => {
                    let d1 = self.diamond(r1, c);
                    let d2 = self.diamond(r2, c);
                    let (x, y) = (self.unfold(d1), self.unfold(d2));
                    self.bdd.or(x, y)
                }
                RNode::Seq(r1, r2) => {
                    let inner = self.diamond(r2, c);
                    let d = self.diamond(r1, inner);
                    self.unfold(d)
                }
                RNode::Star(body) => {
                    let x = self.unfold(c);
                    let marked = self.f(FNode::Marked(a));
                    let d = self.diamond(body, marked);
                    let y = self.unfold(d);
                    self.bdd.or(x, y)
                }
            },
        };
        self.unfold_memo.insert(a, u);
        u
    }

    fn eps(&mut self, a: F) -> bool {
        if let Some(&e) = self.eps_memo.get(&a) {
            return e;
        }
        let e = match self.fnodes[a as usize] {
            FNode::Tt => true,
            FNode::Ff | FNode::Marked(_) => false,
            FNode::Not(x) => !self.eps(x),
            FNode::And(x, y) => self.eps(x) && self.eps(y),
            FNode::Or(x, y) => self.eps(x) || self.eps(y),
            FNode::Diamond(r, c) => match self.rnodes[r as usize] {
                RNode::Prop(_) => false,
                RNode::Test(t) => self.eps(t) && self.eps(c),
                RNode::Alt(r1, r2) => {
                    let d1 = self.diamond(r1, c);
                    let d2 = self.diamond(r2, c);
                    self.eps(d1) || self.eps(d2)
                }
                RNode::Seq(r1, r2) => {
                    let inner = self.diamond(r2, c);
                    let d = self.diamond(r1, inner);
                    self.eps(d)
                }
                RNode::Star(body) => {
                    if self.eps(c) {
                        true
                    } else {
                        let marked = self.f(FNode::Marked(a));
                        let d = self.diamond(body, marked);
                        self.eps(d)
                    }
                }
            },
        };
        self.eps_memo.insert(a, e);
        e
    }

    fn var_unfold(&mut self, v: u32) -> NodeId {
        if let Some(u) = self.var_unfold[v as usize] {
            return u;
        }
        let f = self.vars[v as usize];
        let u = self.unfold(f);
        self.var_unfold[v as usize] = Some(u);
        u
    }

    fn var_eps(&mut self, v: u32) -> bool {
        if let Some(e) = self.var_eps[v as usize] {
            return e;
        }
        let f = self.vars[v as usize];
        let e = self.eps(f);
        self.var_eps[v as usize] = Some(e);
        e
    }

    /// The symbolic successor function of a state: `state[v := unfold(v)]`.
    fn compose(&mut self, s: NodeId) -> NodeId {
        if s == TRUE || s == FALSE {
            return s;
        }
        if let Some(&r) = self.compose_memo.get(s as usize) {
            if r != u32::MAX {
                return r;
            }
        }
        let var = self.bdd.var(s).expect("internal node");
        let (lo, hi) = (self.bdd.lo(s), self.bdd.hi(s));
        let e = self.var_unfold(var - self.n_atoms);
        let h = self.compose(hi);
        let l = self.compose(lo);
        let r = self.bdd.ite(e, h, l);
        if self.compose_memo.len() <= s as usize {
            self.compose_memo
                .resize(self.bdd.len().max(s as usize + 1), u32::MAX);
        }
        self.compose_memo[s as usize] = r;
        r
    }

    /// Whether a state holds on the empty remaining trace.
    fn accepts_empty(&mut self, s: NodeId) -> bool {
        let mut f = s;
        loop {
            match f {
                FALSE => return false,
                TRUE => return true,
                _ => {
                    let var = self.bdd.var(f).expect("internal node");
                    f = if self.var_eps(var - self.n_atoms) {
                        self.bdd.hi(f)
                    } else {
                        self.bdd.lo(f)
                    };
                }
            }
        }
    }

    /// Explores the reachable states from `formula`: a complete DFA whose letters are restricted
    /// to `alphabet` (a BDD over letter variables; other letters lead to the rejecting sink).
    pub(crate) fn explore(
        &mut self,
        formula: F,
        alphabet: NodeId,
        semantics: Semantics,
        max_states: usize,
        max_nodes: usize,
        atom_of_level: &[u32],
    ) -> Result<Raw, Error> {
        self.order_vars(formula);
        let init = self.skel(formula);
        // Per BDD node: its state id, or its letter-part edge (u32::MAX = unknown).
        let mut state_of: Vec<u32> = Vec::new();
        let mut states: Vec<NodeId> = Vec::new();
        let mut store = DStore::default();
        let mut roots = Vec::new();
        let mut accepting = Vec::new();
        // Letter part of a composed BDD -> symbolic edge, memoised across states.
        let mut edge_memo: Vec<Edge> = Vec::new();

        let mut initial = 0;
        if semantics == Semantics::Nonempty {
            // A copy of the initial state that rejects the empty trace; its transitions are
            // filled in once the real initial state's are known.
            states.push(init);
            initial = 0;
        }
        state_of.resize(self.bdd.len(), u32::MAX);
        state_of[init as usize] = states.len() as u32;
        states.push(init);

        let n_atoms = self.n_atoms;
        let mut next = usize::from(semantics == Semantics::Nonempty);
        // Breadth-first exploration: the loop that is the construction proper.
        while next < states.len() {
            let s = states[next];
            let succ = self.compose(s);
            let succ = self.bdd.and(succ, alphabet);
            if edge_memo.len() < self.bdd.len() {
                edge_memo.resize(self.bdd.len(), u32::MAX);
                state_of.resize(self.bdd.len(), u32::MAX);
            }
            let root = {
                // Iterative post-order walk of the letter part.
                let mut stack = vec![(succ, false)];
                while let Some((n, expanded)) = stack.pop() {
                    if edge_memo[n as usize] != u32::MAX {
                        continue;
                    }
                    match self.bdd.var(n) {
                        Some(v) if v < n_atoms => {
                            let (lo, hi) = (self.bdd.lo(n), self.bdd.hi(n));
                            if expanded {
                                let e = store.mk(
                                    atom_of_level[v as usize],
                                    edge_memo[lo as usize],
                                    edge_memo[hi as usize],
                                );
                                edge_memo[n as usize] = e;
                            } else {
                                stack.push((n, true));
                                stack.push((hi, false));
                                stack.push((lo, false));
                            }
                        }
                        _ => {
                            let mut id = state_of[n as usize];
                            if id == u32::MAX {
                                id = states.len() as u32;
                                states.push(n);
                                state_of[n as usize] = id;
                            }
                            edge_memo[n as usize] = LEAF | id;
                        }
                    }
                }
                edge_memo[succ as usize]
            };
            roots.push(root);
            if states.len() > max_states {
                return Err(Error::budget(max_states, "states"));
            }
            if self.bdd.len() > max_nodes {
                return Err(Error::budget(max_nodes, "BDD nodes"));
            }
            next += 1;
        }
        for &s in &states {
            accepting.push(self.accepts_empty(s));
        }
        let mut nodes = store.nodes;
        if semantics == Semantics::Nonempty {
            accepting[0] = false;
            roots.insert(0, roots[0]);
            // The real initial state (1) stays only if some transition enters it.
            let enters = |e: Edge| e == (LEAF | 1);
            if !roots.iter().any(|&r| enters(r))
                && !nodes.iter().any(|n| enters(n.lo) || enters(n.hi))
            {
                let shift = |e: Edge| {
                    if e & LEAF != 0 && (e & !LEAF) > 1 {
                        e - 1
                    } else {
                        e
                    }
                };
                for n in &mut nodes {
                    n.lo = shift(n.lo);
                    n.hi = shift(n.hi);
                }
                roots.remove(1);
                accepting.remove(1);
                for r in &mut roots {
                    *r = shift(*r);
                }
            }
        }
        Ok(Raw {
            initial,
            accepting,
            roots,
            nodes,
        })
    }
}

/// The BDD (over letter variables) of a propositional formula.
pub(crate) fn prop_bdd(bdd: &mut Bdd, p: &Ast, atom_index: &dyn Fn(&str) -> u32) -> NodeId {
    match p {
        Ast::True | Ast::Tt => TRUE,
        Ast::False | Ast::Ff => FALSE,
        Ast::Atom(a) => bdd.var_node(atom_index(a)),
        Ast::Not(a) => {
            let x = prop_bdd(bdd, a, atom_index);
            bdd.not(x)
        }
        Ast::And(a, b) => {
            let x = prop_bdd(bdd, a, atom_index);
            let y = prop_bdd(bdd, b, atom_index);
            bdd.and(x, y)
        }
        Ast::Or(a, b) => {
            let x = prop_bdd(bdd, a, atom_index);
            let y = prop_bdd(bdd, b, atom_index);
            bdd.or(x, y)
        }
        Ast::Implies(a, b) => {
            let x = prop_bdd(bdd, a, atom_index);
            let y = prop_bdd(bdd, b, atom_index);
            bdd.implies(x, y)
        }
        Ast::Equiv(a, b) => {
            let x = prop_bdd(bdd, a, atom_index);
            let y = prop_bdd(bdd, b, atom_index);
            bdd.iff(x, y)
        }
        _ => unreachable!("the parser only puts propositional formulas in steps"),
    }
}
