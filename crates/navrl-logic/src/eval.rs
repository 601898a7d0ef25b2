//! A direct evaluator of the finite-trace semantics, with no automaton: the independent
//! reference that the compiled DFAs are tested against.
//!
//! Positions run over `0..=n` for a trace of `n` steps; position `n` is the empty suffix, where
//! the rules are Lydia's (atoms, `true`, strong next, `U`, `F`, `last` are false; weak next,
//! `R`, `G`, `end`, `tt` true; negation classical). Everywhere else the rules are the textbook
//! ones (De Giacomo & Vardi 2013). LDLf regexes are matched by computing the set of positions a
//! regex can reach (the star as a reachability fixpoint).
//!
//! Cost: each (subformula, position) pair is evaluated once (memoised), so O(|φ| · n²) for
//! LTLf and O(|φ| · n²) set operations for LDLf; meant for the short traces of tests.

use crate::Logic;
use crate::letter::Letter;
use crate::syntax::{Ast, Regex};
use std::cell::RefCell;
use std::collections::HashMap;

pub(crate) struct Eval<'a> {
    pub(crate) trace: &'a [Letter],
    pub(crate) index: &'a dyn Fn(&str) -> usize,
    pub(crate) logic: Logic,
    /// Memo of (subformula address, position) -> truth, so nested temporal operators cost
    /// O(|φ| · n²) instead of growing with the nesting depth.
    pub(crate) memo: RefCell<HashMap<(*const Ast, usize), bool>>,
}

impl Eval<'_> {
    fn n(&self) -> usize {
        self.trace.len()
    }

    fn has(&self, i: usize, a: &str) -> bool {
        i < self.n() && self.trace[i].contains((self.index)(a))
    }

    /// Whether the propositional formula `p` holds of the letter at position `i < n`.
    fn prop(&self, p: &Ast, i: usize) -> bool {
        match p {
            Ast::True | Ast::Tt => true,
            Ast::False | Ast::Ff => false,
            Ast::Atom(a) => self.has(i, a),
            Ast::Not(a) => !self.prop(a, i),
            Ast::And(a, b) => self.prop(a, i) && self.prop(b, i),
            Ast::Or(a, b) => self.prop(a, i) || self.prop(b, i),
            Ast::Implies(a, b) => !self.prop(a, i) || self.prop(b, i),
            Ast::Equiv(a, b) => self.prop(a, i) == self.prop(b, i),
            _ => unreachable!("steps are propositional"),
        }
    }

    /// Whether `f` holds at position `i` (`i == n` is the empty suffix).
    pub(crate) fn holds(&self, f: &Ast, i: usize) -> bool {
        let key = (std::ptr::from_ref(f), i);
        if let Some(&v) = self.memo.borrow().get(&key) {
            return v;
        }
        let v = self.holds_uncached(f, i);
        self.memo.borrow_mut().insert(key, v);
        v
    }

    fn holds_uncached(&self, f: &Ast, i: usize) -> bool {
        let n = self.n();
        match f {
            Ast::True => i < n,
            Ast::False | Ast::Ff => false,
            Ast::Tt => true,
            Ast::Atom(a) => self.has(i, a),
            Ast::End => i >= n,
            Ast::Last => n > 0 && i == n - 1,
            Ast::Not(a) => !self.holds(a, i),
            Ast::And(a, b) => self.holds(a, i) && self.holds(b, i),
            Ast::Or(a, b) => self.holds(a, i) || self.holds(b, i),
            Ast::Implies(a, b) => !self.holds(a, i) || self.holds(b, i),
            Ast::Equiv(a, b) => self.holds(a, i) == self.holds(b, i),
            Ast::Next(a) => i + 1 < n && self.holds(a, i + 1),
            Ast::WeakNext(a) => i + 1 >= n || self.holds(a, i + 1),
            Ast::Until(a, b) => {
                (i..n).any(|k| self.holds(b, k) && (i..k).all(|j| self.holds(a, j)))
            }
            Ast::Release(a, b) => {
                (i..n).all(|k| self.holds(b, k) || (i..k).any(|j| self.holds(a, j)))
            }
            Ast::WeakUntil(a, b) => {
                (i..n).any(|k| self.holds(b, k) && (i..k).all(|j| self.holds(a, j)))
                    || (i..n).all(|k| self.holds(a, k))
            }
            Ast::StrongRelease(a, b) => (i..n)
                .any(|k| self.holds(a, k) && self.holds(b, k) && (i..k).all(|j| self.holds(b, j))),
            Ast::Eventually(a) => (i..n).any(|k| self.holds(a, k)),
            Ast::Always(a) => (i..n).all(|k| self.holds(a, k)),
            Ast::Diamond(r, a) => self.reach(r, i).into_iter().any(|j| self.holds(a, j)),
            Ast::Boxed(r, a) => self.reach(r, i).into_iter().all(|j| self.holds(a, j)),
        }
    }

    /// The positions `j` such that the trace from `i` to `j` matches `r`.
    fn reach(&self, r: &Regex, i: usize) -> Vec<usize> {
        debug_assert_eq!(self.logic, Logic::Ldlf);
        let n = self.n();
        match r {
            Regex::Prop(p) => {
                if i < n && self.prop(p, i) {
                    vec![i + 1]
                } else {
                    vec![]
                }
            }
            Regex::Test(a) => {
                if self.holds(a, i) {
                    vec![i]
                } else {
                    vec![]
                }
            }
            Regex::Seq(a, b) => {
                let mut out = Vec::new();
                for j in self.reach(a, i) {
                    for k in self.reach(b, j) {
                        if !out.contains(&k) {
                            out.push(k);
                        }
                    }
                }
                out
            }
            Regex::Alt(a, b) => {
                let mut out = self.reach(a, i);
                for k in self.reach(b, i) {
                    if !out.contains(&k) {
                        out.push(k);
                    }
                }
                out
            }
            Regex::Star(a) => {
                let mut out = vec![i];
                let mut k = 0;
                while k < out.len() {
                    for j in self.reach(a, out[k]) {
                        if !out.contains(&j) {
                            out.push(j);
                        }
                    }
                    k += 1;
                }
                out
            }
        }
    }
}
