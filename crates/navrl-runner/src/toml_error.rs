//! Locating problems in TOML text: from a byte offset (which the `toml` crate reports) or a
//! `section.key` path to a line, a column and the dotted field name, so that every config error
//! reads `FILE:LINE:COLUMN: field `agent.learning_rate`: ...`.

use std::fmt;
use std::path::{Path, PathBuf};

/// A problem in a config file, with where it is.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The file (or a description such as `<embedded default>`).
    pub file: PathBuf,
    /// 1-based line and column, when known.
    pub position: Option<(usize, usize)>,
    /// The dotted field, e.g. `training.episodes`, when known.
    pub field: Option<String>,
    /// What is wrong, lowercase.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.position {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": ")?;
        if let Some(field) = &self.field {
            write!(f, "field `{field}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for ConfigError {}

/// 1-based (line, column) of byte `offset` in `text` (column counted in characters).
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

/// The table header (`a.b` for `[a.b]` or `[[a.b]]`) in force at line `line` (1-based).
fn section_at(text: &str, line: usize) -> Option<String> {
    text.lines()
        .take(line)
        .filter_map(|l| {
            let t = l.trim();
            let t = t
                .strip_prefix("[[")
                .and_then(|t| t.split("]]").next())
                .or_else(|| {
                    t.strip_prefix('[')
                        .and_then(|t| t.split(']').next())
                        .filter(|_| !t.starts_with("[["))
                })?;
            Some(t.trim().to_string())
        })
        .last()
}

/// The key of the `key = value` line at `line` (1-based), if the line is one.
fn key_at(text: &str, line: usize) -> Option<String> {
    let l = text.lines().nth(line.checked_sub(1)?)?;
    let (key, _) = l.split_once('=')?;
    let key = key.trim().trim_matches('"');
    (!key.is_empty() && !key.starts_with('[') && !key.starts_with('#')).then(|| key.to_string())
}

/// The dotted field of the `key = value` line at `line`, with its section.
pub fn field_at(text: &str, line: usize) -> Option<String> {
    let key = key_at(text, line)?;
    Some(match section_at(text, line) {
        Some(s) if !s.is_empty() => format!("{s}.{key}"),
        _ => key,
    })
}

/// Where `section.key` (`key` alone for the root table) is written in `text`: its 1-based
/// line and column, or the section header's when the key is absent. The first occurrence
/// wins (for arrays of tables, the first table).
pub fn locate(text: &str, section: &str, key: &str) -> Option<(usize, usize)> {
    let mut current = String::new();
    let mut header = None;
    for (i, l) in text.lines().enumerate() {
        let t = l.trim();
        if t.starts_with('[') {
            current = t
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
                .to_string();
            if current == section && header.is_none() {
                header = Some((i + 1, 1));
            }
            continue;
        }
        let is_key = t
            .split_once('=')
            .is_some_and(|(k, _)| k.trim().trim_matches('"') == key);
        if current == section && is_key {
            let col = l.len() - l.trim_start().len() + 1;
            return Some((i + 1, col));
        }
    }
    header
}

/// Parses `text` (read from `file`) as TOML into `T`, turning the `toml` crate's error into a
/// [`ConfigError`] with line, column and field.
pub fn parse<T: serde::de::DeserializeOwned>(text: &str, file: &Path) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| {
        let mut position = e.span().map(|s| line_col(text, s.start));
        let mut field = position.and_then(|(l, _)| field_at(text, l));
        // An unknown key found by a deserialiser that sees the table rather than the key
        // (the environment table, whose `kind` decides its type) is reported at the table:
        // point at the key instead.
        if let (Some(name), Some((line, _))) = (unknown_field(e.message()), position) {
            if field
                .as_deref()
                .is_none_or(|f| f.rsplit('.').next() != Some(name))
            {
                if let Some(section) = section_at(text, line) {
                    if let Some(p) = locate(text, &section, name) {
                        position = Some(p);
                        field = Some(format!("{section}.{name}"));
                    }
                }
            }
        }
        ConfigError {
            file: file.to_path_buf(),
            position,
            field,
            message: e.message().trim().to_string(),
        }
    })
}

/// The key of an "unknown field `x`, expected ..." message.
fn unknown_field(message: &str) -> Option<&str> {
    message
        .trim()
        .strip_prefix("unknown field `")?
        .split('`')
        .next()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_fields_and_locations() {
        let text = "name = 1\n[agent]\nlr = 0.1\n\n[[goals]]\nformula = \"x\"\n";
        assert_eq!(line_col(text, 0), (1, 1));
        assert_eq!(line_col(text, text.find("lr").unwrap() + 5), (3, 6));
        assert_eq!(field_at(text, 3).as_deref(), Some("agent.lr"));
        assert_eq!(field_at(text, 6).as_deref(), Some("goals.formula"));
        assert_eq!(field_at(text, 1).as_deref(), Some("name"));
        assert_eq!(field_at(text, 2), None);
        assert_eq!(locate(text, "agent", "lr"), Some((3, 1)));
        assert_eq!(locate(text, "agent", "missing"), Some((2, 1)));
        assert_eq!(locate(text, "goals", "formula"), Some((6, 1)));
        assert_eq!(locate(text, "nope", "x"), None);
    }
}
