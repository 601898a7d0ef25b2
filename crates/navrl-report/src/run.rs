//! Loading one run folder: each file read, parsed and checked, missing optional files noted.

use crate::automata::{self, Automaton};
use crate::csv::{self, Table};
use crate::{ReportError, episodes};
use navrl_env::replay::EpisodeReplay;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Everything a report uses from one run folder.
#[derive(Debug)]
pub(crate) struct Run {
    pub dir: PathBuf,
    pub name: String,
    pub config: Option<String>,
    pub metrics: Option<Table>,
    /// `evals.csv`: the periodic greedy evaluations during training (optional).
    pub evals: Option<Table>,
    /// The text of `eval.json` (checked to be an object): the page parses it itself, so the
    /// fields keep their order in the file.
    pub eval: Option<String>,
    pub episodes: Option<Vec<EpisodeReplay>>,
    pub automata: Option<Vec<Automaton>>,
    pub notes: Vec<String>,
}

/// Reads a file as text; `None` when it does not exist.
fn read_optional(path: &Path) -> Result<Option<String>, ReportError> {
    match std::fs::read(path) {
        Ok(bytes) => String::from_utf8(bytes)
            .map(Some)
            .map_err(|_| ReportError::NotUtf8 {
                path: path.to_path_buf(),
            }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(ReportError::io(path, e)),
    }
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

pub(crate) fn load(dir: &Path) -> Result<Run, ReportError> {
    if !dir.is_dir() {
        return Err(ReportError::NotADir {
            path: dir.to_path_buf(),
        });
    }
    let mut notes = Vec::new();
    let mut missing = |file: &str, what: &str| notes.push(format!("no {file}: {what}"));

    let config_path = dir.join("config.toml");
    let config = read_optional(&config_path)?;
    if let Some(text) = &config {
        if let Err(e) = toml::from_str::<toml::Table>(text) {
            let (line, column) = e.span().map_or((1, 1), |s| line_col(text, s.start));
            return Err(ReportError::Toml {
                path: config_path,
                line,
                column,
                message: e.message().to_string(),
            });
        }
    } else {
        missing("config.toml", "the configuration is not shown");
    }

    let metrics_path = dir.join("metrics.csv");
    let metrics = if let Some(text) = read_optional(&metrics_path)? {
        Some(csv::parse(&text, &metrics_path)?)
    } else {
        missing("metrics.csv", "no learning curves");
        None
    };

    let evals_path = dir.join("evals.csv");
    let evals = match read_optional(&evals_path)? {
        Some(text) => Some(csv::parse(&text, &evals_path)?),
        None => None,
    };

    let eval_path = dir.join("eval.json");
    let eval = if let Some(text) = read_optional(&eval_path)? {
        let v: Value =
            serde_json::from_str(&text).map_err(|e| ReportError::json(&eval_path, &e))?;
        if !v.is_object() {
            return Err(ReportError::field(&eval_path, "", "expected a JSON object"));
        }
        Some(crate::json::quote_big_integers(&text))
    } else {
        missing("eval.json", "no evaluation table");
        None
    };

    let automata_path = dir.join("automata.json");
    let automata = match read_optional(&automata_path)? {
        Some(text) => Some(automata::parse(&text, &automata_path)?),
        None => None,
    };

    let episodes_path = dir.join("episodes.json");
    let episodes = if let Some(text) = read_optional(&episodes_path)? {
        Some(episodes::parse(&text, &episodes_path, automata.as_deref())?)
    } else {
        missing("episodes.json", "no episode replay");
        None
    };
    if automata.is_none()
        && episodes
            .as_ref()
            .is_some_and(|e| e.iter().any(|e| !e.steps[0].automata.is_empty()))
    {
        missing(
            "automata.json",
            "automaton states are shown as numbers, without their graph",
        );
    }
    for t in [&metrics, &evals].into_iter().flatten() {
        notes.extend(t.notes.iter().cloned());
    }

    Ok(Run {
        dir: dir.to_path_buf(),
        name: String::new(),
        config,
        metrics,
        evals,
        eval,
        episodes,
        automata,
        notes,
    })
}

/// Short unique names: the folder names, with parents prepended where two collide.
pub(crate) fn name_runs(runs: &mut [Run]) {
    let parts: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            let canon = r.dir.canonicalize().unwrap_or_else(|_| r.dir.clone());
            canon
                .components()
                .rev()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .filter(|s| !s.is_empty() && s != "/")
                .collect()
        })
        .collect();
    for depth in 1..=parts.iter().map(Vec::len).max().unwrap_or(1).max(1) {
        let names: Vec<String> = parts
            .iter()
            .map(|p| {
                let mut v: Vec<&str> = p.iter().take(depth).map(String::as_str).collect();
                v.reverse();
                v.join("/")
            })
            .collect();
        let unique = names
            .iter()
            .enumerate()
            .all(|(i, n)| !names[..i].contains(n));
        if unique || depth == parts.iter().map(Vec::len).max().unwrap_or(1) {
            let mut seen: Vec<String> = Vec::new();
            for (r, n) in runs.iter_mut().zip(names) {
                let base = if n.is_empty() { "run".to_string() } else { n };
                let mut name = base.clone();
                let mut k = 2;
                while seen.contains(&name) {
                    name = format!("{base} ({k})");
                    k += 1;
                }
                seen.push(name.clone());
                r.name = name;
            }
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_from_one() {
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
        assert_eq!(line_col("ab", 0), (1, 1));
    }
}
