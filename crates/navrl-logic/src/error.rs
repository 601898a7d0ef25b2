//! The crate's error type: a public struct around a private kind, so new kinds can be added
//! without breaking callers. Messages are lowercase; parse errors carry the formula, the column
//! and a caret line under the fault.

use std::fmt;

/// Everything that can go wrong in this crate: a malformed formula, trace, label or JSON file,
/// a formula nested too deep, or a construction that would pass its state budget.
///
/// `Display` prints the message; for errors about a text (formula, trace, guard) it adds the
/// text, a caret line under the fault and what was expected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error {
    kind: ErrorKind,
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum ErrorKind {
    /// A fault at a place in a text.
    Syntax {
        what: &'static str,
        message: String,
        text: String,
        /// 1-based column, in characters.
        column: usize,
        expected: String,
    },
    /// The construction explored more states than allowed.
    Budget { limit: usize, what: &'static str },
    /// An atom name the DFA does not know.
    UnknownAtom { name: String, atoms: Vec<String> },
    /// A bad argument or file content that is not about a place in a text.
    Invalid { message: String },
}

impl Error {
    pub(crate) fn syntax(
        what: &'static str,
        text: &str,
        column: usize,
        message: impl Into<String>,
        expected: impl Into<String>,
    ) -> Self {
        Self {
            kind: ErrorKind::Syntax {
                what,
                message: message.into(),
                text: text.to_string(),
                column,
                expected: expected.into(),
            },
        }
    }

    pub(crate) fn budget(limit: usize, what: &'static str) -> Self {
        Self {
            kind: ErrorKind::Budget { limit, what },
        }
    }

    pub(crate) fn unknown_atom(name: &str, atoms: &[String]) -> Self {
        Self {
            kind: ErrorKind::UnknownAtom {
                name: name.to_string(),
                atoms: atoms.to_vec(),
            },
        }
    }

    pub(crate) fn invalid(message: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Invalid {
                message: message.into(),
            },
        }
    }

    /// The 1-based column (in characters) of the fault, for errors about a place in a text.
    pub fn column(&self) -> Option<usize> {
        match &self.kind {
            ErrorKind::Syntax { column, .. } => Some(*column),
            _ => None,
        }
    }

    /// Whether the error is a malformed text (formula, trace, guard), as opposed to a budget.
    pub fn is_syntax(&self) -> bool {
        matches!(self.kind, ErrorKind::Syntax { .. })
    }

    /// Whether the construction stopped because it would pass its state or node budget.
    pub fn is_budget(&self) -> bool {
        matches!(self.kind, ErrorKind::Budget { .. })
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            ErrorKind::Syntax {
                what,
                message,
                text,
                column,
                expected,
            } => {
                writeln!(f, "malformed {what} at column {column}: {message}")?;
                // Show the text on one line; replace tabs and newlines so the caret lines up.
                let shown: String = text
                    .chars()
                    .map(|c| if c.is_whitespace() { ' ' } else { c })
                    .collect();
                let caret_at = column.saturating_sub(1);
                // Long texts: show a window around the fault.
                let (start, prefix) = if caret_at > 60 {
                    (caret_at - 40, "...")
                } else {
                    (0, "")
                };
                let window: String = shown.chars().skip(start).take(100).collect();
                let suffix = if shown.chars().count() > start + 100 {
                    "..."
                } else {
                    ""
                };
                writeln!(f, "  {prefix}{window}{suffix}")?;
                writeln!(
                    f,
                    "  {}^",
                    " ".repeat(prefix.len() + caret_at.saturating_sub(start))
                )?;
                write!(f, "expected {expected}")
            }
            ErrorKind::Budget { limit, what } => write!(
                f,
                "the automaton would pass the budget of {limit} {what}; raise the budget \
                 (Config::max_states, --max-states) or simplify the formula"
            ),
            ErrorKind::UnknownAtom { name, atoms } => {
                write!(f, "unknown atom {name:?}; the automaton's atoms are [")?;
                for (i, a) in atoms.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "{a}")?;
                }
                write!(f, "]")
            }
            ErrorKind::Invalid { message } => write!(f, "{message}"),
        }
    }
}

impl std::error::Error for Error {}
