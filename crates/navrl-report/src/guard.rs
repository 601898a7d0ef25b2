//! Guards made readable for an alphabet where at most one atom holds at a step.
//!
//! navrl-logic writes a transition's guard as a Boolean formula over all the atoms, e.g.
//! `(!blue & !red) | (blue & !red & !yellow)`, which is exact for any label set. Sapientino
//! beeps one colour at a time, so only the empty letter and the single-atom letters occur;
//! over those the guard above is just `!red`. [`simplify_at_most_one`] evaluates a guard on
//! those `n + 1` letters and writes the set back in the shortest of three forms: `true`,
//! `a | b` (these atoms), or `!a & !b` (anything but these). A guard no such letter satisfies
//! is `None`: the edge cannot be taken and the page does not draw it. The formula grammar is
//! navrl-logic's guard syntax: `!`/`~`, `&`/`&&`, `|`/`||`, parentheses, `true`/`false`.
//! Cost: O(guard length × (atoms + 1)).

/// A parsed guard.
#[derive(Debug, Clone, PartialEq)]
enum Expr {
    Const(bool),
    Atom(String),
    Not(Box<Expr>),
    And(Vec<Expr>),
    Or(Vec<Expr>),
}

impl Expr {
    fn eval(&self, letter: Option<&str>) -> bool {
        match self {
            Expr::Const(b) => *b,
            Expr::Atom(a) => letter == Some(a.as_str()),
            Expr::Not(e) => !e.eval(letter),
            Expr::And(v) => v.iter().all(|e| e.eval(letter)),
            Expr::Or(v) => v.iter().any(|e| e.eval(letter)),
        }
    }

    fn atoms<'a>(&'a self, out: &mut Vec<&'a str>) {
        match self {
            Expr::Const(_) => {}
            Expr::Atom(a) => {
                if !out.contains(&a.as_str()) {
                    out.push(a);
                }
            }
            Expr::Not(e) => e.atoms(out),
            Expr::And(v) | Expr::Or(v) => v.iter().for_each(|e| e.atoms(out)),
        }
    }
}

struct Parser<'a> {
    toks: Vec<&'a str>,
    pos: usize,
}

fn tokens(s: &str) -> Option<Vec<&str>> {
    let mut out = Vec::new();
    let b = s.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c.is_ascii_whitespace() {
            i += 1;
        } else if c == b'&' || c == b'|' {
            let len = if b.get(i + 1) == Some(&c) { 2 } else { 1 };
            out.push(&s[i..=i]);
            i += len;
        } else if matches!(c, b'!' | b'~' | b'(' | b')') {
            out.push(&s[i..=i]);
            i += 1;
        } else if c.is_ascii_alphanumeric() || c == b'_' {
            let start = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            out.push(&s[start..i]);
        } else {
            return None;
        }
    }
    Some(out)
}

impl<'a> Parser<'a> {
    fn peek(&self) -> Option<&'a str> {
        self.toks.get(self.pos).copied()
    }
    fn or(&mut self) -> Option<Expr> {
        let mut v = vec![self.and()?];
        while self.peek() == Some("|") {
            self.pos += 1;
            v.push(self.and()?);
        }
        Some(if v.len() == 1 {
            v.remove(0)
        } else {
            Expr::Or(v)
        })
    }
    fn and(&mut self) -> Option<Expr> {
        let mut v = vec![self.not()?];
        while self.peek() == Some("&") {
            self.pos += 1;
            v.push(self.not()?);
        }
        Some(if v.len() == 1 {
            v.remove(0)
        } else {
            Expr::And(v)
        })
    }
    fn not(&mut self) -> Option<Expr> {
        let t = self.peek()?;
        self.pos += 1;
        match t {
            "!" | "~" => Some(Expr::Not(Box::new(self.not()?))),
            "(" => {
                let e = self.or()?;
                (self.peek() == Some(")")).then(|| self.pos += 1)?;
                Some(e)
            }
            "true" | "tt" | "1" => Some(Expr::Const(true)),
            "false" | "ff" | "0" => Some(Expr::Const(false)),
            "&" | "|" | ")" => None,
            a => Some(Expr::Atom(a.to_string())),
        }
    }
}

fn parse(s: &str) -> Option<Expr> {
    let mut p = Parser {
        toks: tokens(s)?,
        pos: 0,
    };
    let e = p.or()?;
    (p.pos == p.toks.len()).then_some(e)
}

/// ```
/// use navrl_report::guard::simplify_at_most_one;
/// let atoms = ["blue", "red", "yellow"].map(String::from);
/// let g = simplify_at_most_one(&["(!blue & !red) | (blue & !red & !yellow)"], &atoms);
/// assert_eq!(g.as_deref(), Some("!red"));
/// assert_eq!(simplify_at_most_one(&["blue & red"], &atoms), None);
/// ```
///
/// The guards' readable form over letters with at most one atom true (see the module doc):
/// `Some(text)`, or `None` when no such letter satisfies them. `atoms` are the automaton's
/// atoms (those named in the guards are added). Guards that do not parse are returned as
/// they are, joined by ` | `.
pub fn simplify_at_most_one(guards: &[&str], atoms: &[String]) -> Option<String> {
    let Some(exprs) = guards.iter().map(|g| parse(g)).collect::<Option<Vec<_>>>() else {
        return Some(guards.join(" | "));
    };
    let mut all: Vec<&str> = atoms.iter().map(String::as_str).collect();
    for e in &exprs {
        e.atoms(&mut all);
    }
    let holds = |l: Option<&str>| exprs.iter().any(|e| e.eval(l));
    let empty = holds(None);
    let yes: Vec<&str> = all.iter().copied().filter(|a| holds(Some(a))).collect();
    let no: Vec<&str> = all.iter().copied().filter(|a| !holds(Some(a))).collect();
    Some(match (empty, yes.is_empty(), no.is_empty()) {
        (false, true, _) => return None,
        (true, _, true) => "true".to_string(),
        (true, _, false) => no
            .iter()
            .map(|a| format!("!{a}"))
            .collect::<Vec<_>>()
            .join(" & "),
        (false, false, _) => yes.join(" | "),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(g: &[&str]) -> Option<String> {
        let atoms = ["blue", "red", "yellow"].map(String::from);
        simplify_at_most_one(g, &atoms)
    }

    #[test]
    fn navrl_logic_guards_read_as_beeps() {
        assert_eq!(
            s(&["(!blue & !red) | (blue & !red & !yellow)"]).as_deref(),
            Some("!red")
        );
        assert_eq!(s(&["!blue & red & !yellow"]).as_deref(), Some("red"));
        assert_eq!(
            s(&["(!blue & red & yellow) | (blue & !red & yellow) | (blue & red)"]),
            None
        );
        assert_eq!(s(&["true"]).as_deref(), Some("true"));
        assert_eq!(s(&["red", "blue"]).as_deref(), Some("blue | red"));
        assert_eq!(s(&["!red && !blue"]).as_deref(), Some("!blue & !red"));
        // Not a guard we can read: left alone.
        assert_eq!(s(&["red -> blue"]).as_deref(), Some("red -> blue"));
        assert_eq!(s(&["(red"]).as_deref(), Some("(red"));
    }
}
