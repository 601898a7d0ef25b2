//! Lexer and parser for LTLf and LDLf, in Lydia's syntax (the default) or LTLf2DFA/flloat's.
//!
//! The parser is a Pratt (precedence-climbing) parser: binary operators of one level are folded
//! in a loop, so a long chain `a & a & ... & a` costs no recursion, and the recursion that is
//! left (prefix operators, right-associative operators, parentheses, regexes) is guarded by a
//! nesting limit of [`MAX_DEPTH`]. The syntax tree's depth is bounded by the same limit, so later
//! recursive passes (translation, evaluation, printing) cannot overflow the stack.
//!
//! The precedence tables, from loosest to tightest, are in the crate docs.

use crate::error::Error;
use crate::{Dialect, Logic};
use std::fmt;

/// The deepest nesting of operators (and of parentheses) a formula may have.
pub const MAX_DEPTH: usize = 1000;

/// A parsed formula (surface syntax, before translation to the core logic).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) enum Ast {
    /// Propositional `true`: in LTLf and as an LDLf formula, "a step exists" (`<true>tt`).
    True,
    /// Propositional `false`.
    False,
    /// LDLf `tt` (holds on every trace, the empty one included).
    Tt,
    /// LDLf `ff`.
    Ff,
    /// `end`: the trace has ended (holds only on the empty suffix).
    End,
    /// `last`: the current step is the last one.
    Last,
    /// An atomic proposition: `<a>tt` in LDLf.
    Atom(String),
    Not(Box<Ast>),
    And(Box<Ast>, Box<Ast>),
    Or(Box<Ast>, Box<Ast>),
    Implies(Box<Ast>, Box<Ast>),
    Equiv(Box<Ast>, Box<Ast>),
    /// Strong next.
    Next(Box<Ast>),
    /// Weak next.
    WeakNext(Box<Ast>),
    Until(Box<Ast>, Box<Ast>),
    Release(Box<Ast>, Box<Ast>),
    WeakUntil(Box<Ast>, Box<Ast>),
    StrongRelease(Box<Ast>, Box<Ast>),
    Eventually(Box<Ast>),
    Always(Box<Ast>),
    Diamond(Box<Regex>, Box<Ast>),
    Boxed(Box<Regex>, Box<Ast>),
}

/// An LDLf regular expression over steps.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) enum Regex {
    /// One step whose letter satisfies a propositional formula.
    Prop(Box<Ast>),
    /// A test `phi?`: consumes nothing.
    Test(Box<Ast>),
    Seq(Box<Regex>, Box<Regex>),
    Alt(Box<Regex>, Box<Regex>),
    Star(Box<Regex>),
}

impl Ast {
    /// Whether the formula is propositional (atoms, `true`, `false` and connectives).
    pub(crate) fn is_propositional(&self) -> bool {
        match self {
            Ast::True | Ast::False | Ast::Atom(_) => true,
            Ast::Not(a) => a.is_propositional(),
            Ast::And(a, b) | Ast::Or(a, b) | Ast::Implies(a, b) | Ast::Equiv(a, b) => {
                a.is_propositional() && b.is_propositional()
            }
            _ => false,
        }
    }

    /// The atom names in order of first occurrence (left to right).
    pub(crate) fn atoms_in_order(&self) -> Vec<String> {
        // Iterative pre-order walk: formulas and regexes on one stack.
        enum Item<'a> {
            F(&'a Ast),
            R(&'a Regex),
        }
        let mut out: Vec<String> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut stack = vec![Item::F(self)];
        while let Some(it) = stack.pop() {
            match it {
                Item::F(f) => match f {
                    Ast::Atom(a) => {
                        if seen.insert(a.as_str()) {
                            out.push(a.clone());
                        }
                    }
                    Ast::True | Ast::False | Ast::Tt | Ast::Ff | Ast::End | Ast::Last => {}
                    Ast::Not(a)
                    | Ast::Next(a)
                    | Ast::WeakNext(a)
                    | Ast::Eventually(a)
                    | Ast::Always(a) => stack.push(Item::F(a)),
                    Ast::And(a, b)
                    | Ast::Or(a, b)
                    | Ast::Implies(a, b)
                    | Ast::Equiv(a, b)
                    | Ast::Until(a, b)
                    | Ast::Release(a, b)
                    | Ast::WeakUntil(a, b)
                    | Ast::StrongRelease(a, b) => {
                        stack.push(Item::F(b));
                        stack.push(Item::F(a));
                    }
                    Ast::Diamond(r, a) | Ast::Boxed(r, a) => {
                        stack.push(Item::F(a));
                        stack.push(Item::R(r));
                    }
                },
                Item::R(r) => match r {
                    Regex::Prop(a) | Regex::Test(a) => stack.push(Item::F(a)),
                    Regex::Seq(a, b) | Regex::Alt(a, b) => {
                        stack.push(Item::R(b));
                        stack.push(Item::R(a));
                    }
                    Regex::Star(a) => stack.push(Item::R(a)),
                },
            }
        }
        out
    }

    /// Collects the atom names into `out`.
    pub(crate) fn atoms_into(&self, out: &mut std::collections::BTreeSet<String>) {
        match self {
            Ast::Atom(a) => {
                out.insert(a.clone());
            }
            Ast::True | Ast::False | Ast::Tt | Ast::Ff | Ast::End | Ast::Last => {}
            Ast::Not(a) | Ast::Next(a) | Ast::WeakNext(a) | Ast::Eventually(a) | Ast::Always(a) => {
                a.atoms_into(out);
            }
            Ast::And(a, b)
            | Ast::Or(a, b)
            | Ast::Implies(a, b)
            | Ast::Equiv(a, b)
            | Ast::Until(a, b)
            | Ast::Release(a, b)
            | Ast::WeakUntil(a, b)
            | Ast::StrongRelease(a, b) => {
                a.atoms_into(out);
                b.atoms_into(out);
            }
            Ast::Diamond(r, a) | Ast::Boxed(r, a) => {
                r.atoms_into(out);
                a.atoms_into(out);
            }
        }
    }
}

impl Regex {
    fn atoms_into(&self, out: &mut std::collections::BTreeSet<String>) {
        match self {
            Regex::Prop(a) | Regex::Test(a) => a.atoms_into(out),
            Regex::Seq(a, b) | Regex::Alt(a, b) => {
                a.atoms_into(out);
                b.atoms_into(out);
            }
            Regex::Star(a) => a.atoms_into(out),
        }
    }
}

/// Fully parenthesised, in Lydia's syntax (`X[!]` strong next, `X` weak next).
impl fmt::Display for Ast {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Ast::True => write!(f, "true"),
            Ast::False => write!(f, "false"),
            Ast::Tt => write!(f, "tt"),
            Ast::Ff => write!(f, "ff"),
            Ast::End => write!(f, "end"),
            Ast::Last => write!(f, "last"),
            Ast::Atom(a) => write!(f, "{a}"),
            Ast::Not(a) => write!(f, "!({a})"),
            Ast::And(a, b) => write!(f, "({a} & {b})"),
            Ast::Or(a, b) => write!(f, "({a} | {b})"),
            Ast::Implies(a, b) => write!(f, "({a} -> {b})"),
            Ast::Equiv(a, b) => write!(f, "({a} <-> {b})"),
            Ast::Next(a) => write!(f, "X[!]({a})"),
            Ast::WeakNext(a) => write!(f, "X({a})"),
            Ast::Until(a, b) => write!(f, "({a} U {b})"),
            Ast::Release(a, b) => write!(f, "({a} R {b})"),
            Ast::WeakUntil(a, b) => write!(f, "({a} W {b})"),
            Ast::StrongRelease(a, b) => write!(f, "({a} M {b})"),
            Ast::Eventually(a) => write!(f, "F({a})"),
            Ast::Always(a) => write!(f, "G({a})"),
            Ast::Diamond(r, a) => write!(f, "<{r}>({a})"),
            Ast::Boxed(r, a) => write!(f, "[{r}]({a})"),
        }
    }
}

impl fmt::Display for Regex {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Regex::Prop(a) => write!(f, "({a})"),
            Regex::Test(a) => write!(f, "({a})?"),
            Regex::Seq(a, b) => write!(f, "({a} ; {b})"),
            Regex::Alt(a, b) => write!(f, "({a} + {b})"),
            Regex::Star(a) => write!(f, "({a})*"),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum Tok {
    LParen,
    RParen,
    LBracket,
    RBracket,
    Lt,
    Gt,
    Not,
    And,
    Or,
    Implies,
    Equiv,
    Semi,
    Plus,
    Star,
    Question,
    /// `X[!]`
    StrongNext,
    True,
    False,
    Tt,
    Ff,
    End,
    Last,
    Ident(String),
    Eof,
}

#[derive(Debug, Clone)]
struct Token {
    tok: Tok,
    /// 1-based column of the first character.
    col: usize,
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::LParen => "'('".into(),
        Tok::RParen => "')'".into(),
        Tok::LBracket => "'['".into(),
        Tok::RBracket => "']'".into(),
        Tok::Lt => "'<'".into(),
        Tok::Gt => "'>'".into(),
        Tok::Not => "'!'".into(),
        Tok::And => "'&'".into(),
        Tok::Or => "'|'".into(),
        Tok::Implies => "'->'".into(),
        Tok::Equiv => "'<->'".into(),
        Tok::Semi => "';'".into(),
        Tok::Plus => "'+'".into(),
        Tok::Star => "'*'".into(),
        Tok::Question => "'?'".into(),
        Tok::StrongNext => "'X[!]'".into(),
        Tok::True => "'true'".into(),
        Tok::False => "'false'".into(),
        Tok::Tt => "'tt'".into(),
        Tok::Ff => "'ff'".into(),
        Tok::End => "'end'".into(),
        Tok::Last => "'last'".into(),
        Tok::Ident(s) => format!("'{s}'"),
        Tok::Eof => "end of the formula".into(),
    }
}

fn lex(text: &str, what: &'static str) -> Result<Vec<Token>, Error> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    let at = |j: usize| chars.get(j).copied();
    while i < chars.len() {
        let c = chars[i];
        let col = i + 1;
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        let (tok, len) = match c {
            '(' => (Tok::LParen, 1),
            ')' => (Tok::RParen, 1),
            '[' => (Tok::LBracket, 1),
            ']' => (Tok::RBracket, 1),
            ';' => (Tok::Semi, 1),
            '+' => (Tok::Plus, 1),
            '*' => (Tok::Star, 1),
            '?' => (Tok::Question, 1),
            '!' | '~' => (Tok::Not, 1),
            '&' => (Tok::And, if at(i + 1) == Some('&') { 2 } else { 1 }),
            '|' => (Tok::Or, if at(i + 1) == Some('|') { 2 } else { 1 }),
            '<' if (at(i + 1) == Some('-') || at(i + 1) == Some('=')) && at(i + 2) == Some('>') => {
                (Tok::Equiv, 3)
            }
            '<' => (Tok::Lt, 1),
            '>' => (Tok::Gt, 1),
            '-' | '=' if at(i + 1) == Some('>') => (Tok::Implies, 2),
            '0' => (Tok::False, 1),
            '1' => (Tok::True, 1),
            c if c.is_ascii_alphabetic() || c == '_' => {
                let mut j = i;
                while j < chars.len() && (chars[j].is_ascii_alphanumeric() || chars[j] == '_') {
                    j += 1;
                }
                let word: String = chars[i..j].iter().collect();
                let tok = match word.as_str() {
                    "true" | "True" | "TRUE" => Tok::True,
                    "false" | "False" | "FALSE" => Tok::False,
                    "tt" | "TT" => Tok::Tt,
                    "ff" | "FF" => Tok::Ff,
                    "end" | "End" | "END" => Tok::End,
                    "last" | "Last" | "LAST" => Tok::Last,
                    "X" if at(j) == Some('[')
                        && at(j + 1) == Some('!')
                        && at(j + 2) == Some(']') =>
                    {
                        out.push(Token {
                            tok: Tok::StrongNext,
                            col,
                        });
                        i = j + 3;
                        continue;
                    }
                    _ => Tok::Ident(word),
                };
                (tok, j - i)
            }
            other => {
                return Err(Error::syntax(
                    what,
                    text,
                    col,
                    format!("unexpected character {other:?}"),
                    "an atom, a constant, an operator or a parenthesis",
                ));
            }
        };
        out.push(Token { tok, col });
        i += len;
    }
    out.push(Token {
        tok: Tok::Eof,
        col: chars.len() + 1,
    });
    Ok(out)
}

/// A parsed subtree with its depth, so the depth limit is checked as the tree is built.
struct P {
    ast: Ast,
    depth: usize,
}

struct R {
    re: Regex,
    depth: usize,
}

/// During regex parsing a parenthesised item may still be a formula (to become a test `phi?`
/// or a propositional step).
enum Item {
    Re(R),
    Fm(P, usize),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bin {
    And,
    Or,
    Implies,
    Equiv,
    Until,
    Release,
    WeakUntil,
    StrongRelease,
}

struct Parser<'a> {
    text: &'a str,
    toks: Vec<Token>,
    pos: usize,
    logic: Logic,
    dialect: Dialect,
    /// Current recursion depth of the parser itself.
    nesting: usize,
    what: &'static str,
}

const UNARY_BP: u8 = 20;

impl Parser<'_> {
    fn peek(&self) -> &Tok {
        &self.toks[self.pos].tok
    }
    fn col(&self) -> usize {
        self.toks[self.pos].col
    }
    fn bump(&mut self) -> Token {
        let t = self.toks[self.pos].clone();
        if self.pos + 1 < self.toks.len() {
            self.pos += 1;
        }
        t
    }

    fn err(&self, message: impl Into<String>, expected: &str) -> Error {
        Error::syntax(self.what, self.text, self.col(), message, expected)
    }

    fn unexpected(&self, expected: &str) -> Error {
        self.err(format!("unexpected {}", describe(self.peek())), expected)
    }

    fn enter(&mut self) -> Result<(), Error> {
        self.nesting += 1;
        if self.nesting > MAX_DEPTH {
            return Err(self.err(
                format!("the formula is nested deeper than {MAX_DEPTH} levels"),
                "a formula nested at most this deep",
            ));
        }
        Ok(())
    }

    fn node(&self, ast: Ast, depth: usize, col: usize) -> Result<P, Error> {
        if depth > MAX_DEPTH {
            return Err(Error::syntax(
                self.what,
                self.text,
                col,
                format!("the formula is nested deeper than {MAX_DEPTH} levels"),
                "a formula nested at most this deep",
            ));
        }
        Ok(P { ast, depth })
    }

    fn rnode(&self, re: Regex, depth: usize, col: usize) -> Result<R, Error> {
        if depth > MAX_DEPTH {
            return Err(Error::syntax(
                self.what,
                self.text,
                col,
                format!("the regular expression is nested deeper than {MAX_DEPTH} levels"),
                "a formula nested at most this deep",
            ));
        }
        Ok(R { re, depth })
    }

    /// (left binding power, right binding power) of a binary operator token.
    fn infix(&self, t: &Tok) -> Option<(u8, u8, Bin)> {
        let op = match t {
            Tok::And => Bin::And,
            Tok::Or => Bin::Or,
            Tok::Implies => Bin::Implies,
            Tok::Equiv => Bin::Equiv,
            Tok::Ident(s) if self.logic == Logic::Ltlf => match s.as_str() {
                "U" => Bin::Until,
                "R" => Bin::Release,
                "W" => Bin::WeakUntil,
                "M" => Bin::StrongRelease,
                _ => return None,
            },
            _ => return None,
        };
        // (level, right-associative)
        let (level, right) = match (self.logic, self.dialect, op) {
            (_, _, Bin::Equiv) => (1, false),
            (_, Dialect::Lydia, Bin::Implies) => (2, true),
            (_, Dialect::Ltlf2dfa, Bin::Implies) => (2, false),
            (Logic::Ltlf, Dialect::Lydia, _) => match op {
                Bin::Until | Bin::WeakUntil => (3, false),
                Bin::Release | Bin::StrongRelease => (4, false),
                Bin::Or => (5, false),
                _ => (6, false),
            },
            (_, _, Bin::Or) => (3, false),
            (_, _, Bin::And) => (4, false),
            (_, _, Bin::Until | Bin::WeakUntil) => (5, true),
            (_, _, Bin::Release | Bin::StrongRelease) => (6, true),
        };
        let lbp = level * 2;
        Some((lbp, if right { lbp } else { lbp + 1 }, op))
    }

    fn formula(&mut self, min_bp: u8) -> Result<P, Error> {
        self.enter()?;
        let lhs = self.prefix()?;
        let r = self.formula_rest(lhs, min_bp);
        self.nesting -= 1;
        r
    }

    fn formula_rest(&mut self, mut lhs: P, min_bp: u8) -> Result<P, Error> {
        while let Some((lbp, rbp, op)) = self.infix(self.peek()) {
            if lbp < min_bp {
                break;
            }
            let col = self.bump().col;
            let rhs = self.formula(rbp)?;
            let (a, b) = (Box::new(lhs.ast), Box::new(rhs.ast));
            let ast = match op {
                Bin::And => Ast::And(a, b),
                Bin::Or => Ast::Or(a, b),
                Bin::Implies => Ast::Implies(a, b),
                Bin::Equiv => Ast::Equiv(a, b),
                Bin::Until => Ast::Until(a, b),
                Bin::Release => Ast::Release(a, b),
                Bin::WeakUntil => Ast::WeakUntil(a, b),
                Bin::StrongRelease => Ast::StrongRelease(a, b),
            };
            lhs = self.node(ast, lhs.depth.max(rhs.depth) + 1, col)?;
        }
        Ok(lhs)
    }

    fn unary(&mut self, make: fn(Box<Ast>) -> Ast, col: usize) -> Result<P, Error> {
        let a = self.formula(UNARY_BP)?;
        self.node(make(Box::new(a.ast)), a.depth + 1, col)
    }

    fn expect(&mut self, t: &Tok, expected: &str) -> Result<(), Error> {
        if self.peek() == t {
            self.bump();
            Ok(())
        } else {
            Err(self.unexpected(expected))
        }
    }

    fn prefix(&mut self) -> Result<P, Error> {
        const EXPECTED: &str = "a formula: an atom, true, false, tt, ff, end, last, '!', '(', \
                                a temporal operator, or '<' / '[' in LDLf";
        let col = self.col();
        let ltl = self.logic == Logic::Ltlf;
        let t = self.peek().clone();
        match t {
            Tok::LParen => {
                self.bump();
                let inner = self.formula(0)?;
                self.expect(&Tok::RParen, "')' to close the '(' or a binary operator")?;
                Ok(inner)
            }
            Tok::Not => {
                self.bump();
                self.unary(Ast::Not, col)
            }
            Tok::True => {
                self.bump();
                Ok(P {
                    ast: Ast::True,
                    depth: 1,
                })
            }
            Tok::False => {
                self.bump();
                Ok(P {
                    ast: Ast::False,
                    depth: 1,
                })
            }
            Tok::Tt | Tok::Ff => {
                self.bump();
                // Lydia's LTLf reads tt/ff as true/false.
                let ast = match (ltl, t == Tok::Tt) {
                    (true, true) => Ast::True,
                    (true, false) => Ast::False,
                    (false, true) => Ast::Tt,
                    (false, false) => Ast::Ff,
                };
                Ok(P { ast, depth: 1 })
            }
            Tok::End => {
                self.bump();
                Ok(P {
                    ast: Ast::End,
                    depth: 1,
                })
            }
            Tok::Last => {
                self.bump();
                Ok(P {
                    ast: Ast::Last,
                    depth: 1,
                })
            }
            Tok::StrongNext if ltl => {
                self.bump();
                self.unary(Ast::Next, col)
            }
            Tok::Lt | Tok::LBracket if !ltl => {
                self.bump();
                let close = if t == Tok::Lt { Tok::Gt } else { Tok::RBracket };
                self.enter()?;
                let re = self.regex_resolved(0)?;
                self.nesting -= 1;
                self.expect(
                    &close,
                    if t == Tok::Lt {
                        "'>' to close the diamond, or a regex operator (';', '+', '*', '?')"
                    } else {
                        "']' to close the box, or a regex operator (';', '+', '*', '?')"
                    },
                )?;
                let body = self.formula(UNARY_BP)?;
                let depth = re.depth.max(body.depth) + 1;
                let ast = if t == Tok::Lt {
                    Ast::Diamond(Box::new(re.re), Box::new(body.ast))
                } else {
                    Ast::Boxed(Box::new(re.re), Box::new(body.ast))
                };
                self.node(ast, depth, col)
            }
            Tok::Ident(name) => {
                if ltl {
                    let strong_x = self.dialect == Dialect::Ltlf2dfa;
                    let op: Option<fn(Box<Ast>) -> Ast> = match name.as_str() {
                        "X" if strong_x => Some(Ast::Next),
                        "X" | "N" | "WX" => Some(Ast::WeakNext),
                        "F" => Some(Ast::Eventually),
                        "G" => Some(Ast::Always),
                        "U" | "R" | "W" | "M" => {
                            return Err(self.err(
                                format!("binary operator '{name}' has no left operand"),
                                EXPECTED,
                            ));
                        }
                        _ => None,
                    };
                    if let Some(op) = op {
                        self.bump();
                        return self.unary(op, col);
                    }
                }
                self.bump();
                Ok(P {
                    ast: Ast::Atom(name),
                    depth: 1,
                })
            }
            _ => Err(self.unexpected(EXPECTED)),
        }
    }

    /// A regular expression, every item resolved to a step or a test.
    fn regex_resolved(&mut self, min_bp: u8) -> Result<R, Error> {
        let item = self.regex(min_bp)?;
        self.resolve(item)
    }

    fn resolve(&self, item: Item) -> Result<R, Error> {
        match item {
            Item::Re(r) => Ok(r),
            Item::Fm(p, col) => {
                if p.ast.is_propositional() {
                    let depth = p.depth + 1;
                    self.rnode(Regex::Prop(Box::new(p.ast)), depth, col)
                } else {
                    Err(Error::syntax(
                        self.what,
                        self.text,
                        col,
                        "a formula that is not propositional stands where a step is expected",
                        "a propositional formula (a step), or a test written 'phi?'",
                    ))
                }
            }
        }
    }

    fn regex(&mut self, min_bp: u8) -> Result<Item, Error> {
        self.enter()?;
        let mut lhs = self.regex_atom()?;
        loop {
            let col = self.col();
            match self.peek() {
                Tok::Star => {
                    self.bump();
                    let r = self.resolve(lhs)?;
                    lhs = Item::Re(self.rnode(Regex::Star(Box::new(r.re)), r.depth + 1, col)?);
                }
                Tok::Question => {
                    self.bump();
                    match lhs {
                        Item::Fm(p, _) => {
                            lhs = Item::Re(self.rnode(
                                Regex::Test(Box::new(p.ast)),
                                p.depth + 1,
                                col,
                            )?);
                        }
                        Item::Re(_) => {
                            return Err(Error::syntax(
                                self.what,
                                self.text,
                                col,
                                "a test '?' follows a regular expression",
                                "a test to follow a formula, as in '(<a>tt)?'",
                            ));
                        }
                    }
                }
                Tok::Semi | Tok::Plus => {
                    let (lbp, rbp) = if *self.peek() == Tok::Plus {
                        (2, 3)
                    } else {
                        (4, 5)
                    };
                    if lbp < min_bp {
                        break;
                    }
                    let seq = *self.peek() == Tok::Semi;
                    self.bump();
                    let a = self.resolve(lhs)?;
                    let b = self.regex_resolved(rbp)?;
                    let depth = a.depth.max(b.depth) + 1;
                    let (a, b) = (Box::new(a.re), Box::new(b.re));
                    let re = if seq {
                        Regex::Seq(a, b)
                    } else {
                        Regex::Alt(a, b)
                    };
                    lhs = Item::Re(self.rnode(re, depth, col)?);
                }
                _ => break,
            }
        }
        self.nesting -= 1;
        Ok(lhs)
    }

    fn regex_atom(&mut self) -> Result<Item, Error> {
        let col = self.col();
        match self.peek() {
            Tok::LParen => {
                self.bump();
                let inner = self.regex(0)?;
                self.expect(&Tok::RParen, "')' to close the '(' or a regex operator")?;
                match inner {
                    // `(a) & b`: a parenthesised formula may go on with formula operators.
                    Item::Fm(p, c) => {
                        let p = self.formula_rest(p, 0)?;
                        Ok(Item::Fm(p, c))
                    }
                    re @ Item::Re(_) => Ok(re),
                }
            }
            Tok::Question => {
                // flloat's prefix test `?phi`.
                self.bump();
                let p = self.formula(UNARY_BP)?;
                let depth = p.depth + 1;
                Ok(Item::Re(self.rnode(
                    Regex::Test(Box::new(p.ast)),
                    depth,
                    col,
                )?))
            }
            _ => {
                let p = self.formula(0)?;
                Ok(Item::Fm(p, col))
            }
        }
    }
}

/// Parses a formula of `logic` in `dialect`.
pub(crate) fn parse(text: &str, logic: Logic, dialect: Dialect) -> Result<Ast, Error> {
    parse_as(text, logic, dialect, "formula")
}

/// Parses with a custom noun for error messages (e.g. "guard").
pub(crate) fn parse_as(
    text: &str,
    logic: Logic,
    dialect: Dialect,
    what: &'static str,
) -> Result<Ast, Error> {
    let toks = lex(text, what)?;
    let mut p = Parser {
        text,
        toks,
        pos: 0,
        logic,
        dialect,
        nesting: 0,
        what,
    };
    let f = p.formula(0)?;
    if *p.peek() != Tok::Eof {
        return Err(p.unexpected("a binary operator or the end of the formula"));
    }
    Ok(f.ast)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lydia(s: &str, logic: Logic) -> String {
        parse(s, logic, Dialect::Lydia).unwrap().to_string()
    }

    #[test]
    fn precedence_follows_lydia() {
        assert_eq!(lydia("a & b U c", Logic::Ltlf), "((a & b) U c)");
        assert_eq!(lydia("a U b U c", Logic::Ltlf), "((a U b) U c)");
        assert_eq!(lydia("a -> b -> c", Logic::Ltlf), "(a -> (b -> c))");
        assert_eq!(lydia("!a U b", Logic::Ltlf), "(!(a) U b)");
        assert_eq!(
            lydia("X[!] a & X b", Logic::Ltlf),
            "(X[!](a) & X(a))".replace("X(a)", "X(b)")
        );
        assert_eq!(
            lydia("<!red*; red; !yellow*; yellow>end", Logic::Ldlf),
            "<(((((!(red)))* ; (red)) ; ((!(yellow)))*) ; (yellow))>(end)"
        );
        assert_eq!(lydia("<(<a>tt)?>tt", Logic::Ldlf), "<(<(a)>(tt))?>(tt)");
        assert_eq!(
            lydia("<a>tt & <b>tt", Logic::Ldlf),
            "(<(a)>(tt) & <(b)>(tt))"
        );
        assert_eq!(lydia("<((a))*>tt", Logic::Ldlf), "<((a))*>(tt)");
        assert_eq!(
            lydia("<?(<a>tt); true>tt", Logic::Ldlf),
            "<((<(a)>(tt))? ; (true))>(tt)"
        );
    }

    #[test]
    fn precedence_follows_ltlf2dfa() {
        let p = |s| {
            parse(s, Logic::Ltlf, Dialect::Ltlf2dfa)
                .unwrap()
                .to_string()
        };
        assert_eq!(p("a & b U c"), "(a & (b U c))");
        assert_eq!(p("a U b U c"), "(a U (b U c))");
        assert_eq!(p("a -> b -> c"), "((a -> b) -> c)");
        assert_eq!(p("X a & WX b"), "(X[!](a) & X(b))");
    }

    #[test]
    fn errors_have_columns() {
        let e = parse("G(a & )", Logic::Ltlf, Dialect::Lydia).unwrap_err();
        assert_eq!(e.column(), Some(7));
        let shown = e.to_string();
        assert!(shown.contains("G(a & )"), "{shown}");
        assert!(shown.contains("      ^"), "{shown}");
        let e = parse("a $ b", Logic::Ltlf, Dialect::Lydia).unwrap_err();
        assert_eq!(e.column(), Some(3));
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let deep = format!("{}a{}", "(".repeat(100_000), ")".repeat(100_000));
        assert!(parse(&deep, Logic::Ltlf, Dialect::Lydia).is_err());
        let deep = format!("{}a", "!".repeat(100_000));
        assert!(parse(&deep, Logic::Ltlf, Dialect::Lydia).is_err());
        let long = vec!["a"; 100_000].join(" U ");
        let e = parse(&long, Logic::Ltlf, Dialect::Lydia).unwrap_err();
        assert!(e.to_string().contains("nested deeper"));
        let wide = vec!["<a>tt"; 500].join(" & ");
        assert!(parse(&wide, Logic::Ldlf, Dialect::Lydia).is_ok());
    }
}
