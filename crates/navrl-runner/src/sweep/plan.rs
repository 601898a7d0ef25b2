//! The sweep file and its expansion into trials.
//!
//! ```toml
//! config = "../sapientino/three-colours-dqn.toml"   # the base run config, relative to this file
//! seeds = [1, 2, 3]                                 # default: the base config's seed
//!
//! [set]                                             # overrides applied to every trial
//! "training.episodes" = 400
//!
//! [grid]                                            # dotted config keys -> lists of values
//! "agent.dqn.learning_rate.initial" = [3e-4, 1e-3, 3e-3]
//!
//! [labels]                                          # optional short names in trial names
//! "agent.dqn.learning_rate.initial" = "lr"
//! ```
//!
//! The trials are the product of the grid's lists (keys in sorted order, the first varying
//! slowest) and the seeds (varying fastest). A key is a dotted path into the config's tables;
//! a number in it indexes an array of tables (`"goals.0.reward"`). A trial's config is the
//! base config's TOML with `[set]` and the trial's grid values written in and its seed as
//! `training.seed`, checked by the same parser and builders as `navrl train`: a misspelt key
//! or a bad value fails before any trial runs, naming the key and the sweep file.
//!
//! A trial's name is `label=value` for each grid key, then `seed=S`, joined by commas
//! (`lr=0.001,seed=2`): the label is the `[labels]` entry, else the key's last segment (the
//! whole key where two last segments collide). Characters other than letters, digits and
//! `.+-_` in values become `_`. The name is also the trial's run folder under the sweep's
//! output folder.

use crate::config::Config;
use crate::error::CliError;
use crate::setup::{self, Purpose, Source};
use crate::toml_error;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A parsed sweep file.
#[derive(Debug, Clone)]
pub struct SweepFile {
    /// The sweep file itself.
    pub path: PathBuf,
    /// The base run config (relative paths already joined to the sweep file's folder).
    pub config: PathBuf,
    /// The seeds (empty: the base config's own seed).
    pub seeds: Vec<u64>,
    /// Overrides for every trial, in sorted key order.
    pub set: Vec<(String, toml::Value)>,
    /// The grid: each key with its values, in sorted key order.
    pub grid: Vec<(String, Vec<toml::Value>)>,
    /// The label of each grid key in trial names (same order as `grid`).
    pub labels: Vec<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    config: String,
    #[serde(default)]
    seeds: Option<Vec<u64>>,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    grid: toml::Table,
    #[serde(default)]
    labels: toml::Table,
}

/// One trial: a grid point and a seed, with its checked config.
#[derive(Debug, Clone)]
pub struct Trial {
    /// The trial's name (also its run folder's name).
    pub name: String,
    /// The grid point without the seed (`lr=0.001`; empty without a grid): trials that
    /// differ only in their seed share it.
    pub point: String,
    /// The grid values of this trial, one per grid key.
    pub values: Vec<toml::Value>,
    /// The training seed.
    pub seed: u64,
    /// The resolved config.
    pub config: Config,
    /// The resolved config as TOML (what `navrl train` on it reproduces).
    pub toml: String,
}

fn bad(file: &Path, message: impl std::fmt::Display) -> CliError {
    CliError::input(anyhow::anyhow!("{}: {message}", file.display()))
}

impl SweepFile {
    /// Reads and checks a sweep file (not yet the trials' configs: see [`expand`]).
    pub fn read(path: &Path) -> Result<Self, CliError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| bad(path, format_args!("cannot read the sweep file: {e}")))?;
        Self::parse(&text, path)
    }

    /// Parses sweep file text read from `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Self, CliError> {
        let raw: RawSweep = toml_error::parse(text, path).map_err(CliError::input)?;
        let base = path.parent().unwrap_or_else(|| Path::new(""));
        let config = base.join(&raw.config);
        let at = |section: &str, key: &str| {
            toml_error::locate(text, section, key).map_or_else(
                || path.display().to_string(),
                |(l, c)| format!("{}:{l}:{c}", path.display()),
            )
        };
        let seeds = raw.seeds.unwrap_or_default();
        for (i, s) in seeds.iter().enumerate() {
            if seeds[..i].contains(s) {
                return Err(CliError::input(anyhow::anyhow!(
                    "{}: field `seeds`: seed {s} is listed twice",
                    at("", "seeds")
                )));
            }
        }
        let check_key = |section: &str, key: &str| -> Result<(), CliError> {
            if key.split('.').any(str::is_empty) {
                return Err(CliError::input(anyhow::anyhow!(
                    "{}: [{section}] key {key:?}: not a dotted config key such as \"agent.dqn.gamma\"",
                    at(section, key)
                )));
            }
            if key == "training.seed" && !seeds.is_empty() {
                return Err(CliError::input(anyhow::anyhow!(
                    "{}: [{section}] key \"training.seed\": the seeds come from `seeds = [...]`",
                    at(section, key)
                )));
            }
            Ok(())
        };
        let mut set = Vec::new();
        for (k, v) in raw.set {
            check_key("set", &k)?;
            set.push((k, v));
        }
        let mut grid = Vec::new();
        for (k, v) in raw.grid {
            check_key("grid", &k)?;
            if set.iter().any(|(s, _)| *s == k) {
                return Err(CliError::input(anyhow::anyhow!(
                    "{}: [grid] key {k:?} is also in [set]",
                    at("grid", &k)
                )));
            }
            let values = match v {
                toml::Value::Array(a) if !a.is_empty() => a,
                other => {
                    return Err(CliError::input(anyhow::anyhow!(
                        "{}: [grid] key {k:?}: expected a non-empty list of values, found {}",
                        at("grid", &k),
                        if other.is_array() {
                            "an empty list"
                        } else {
                            other.type_str()
                        }
                    )));
                }
            };
            grid.push((k, values));
        }
        let mut labels: Vec<String> = grid
            .iter()
            .map(|(k, _)| {
                let last = k.rsplit('.').next().unwrap_or(k);
                let clash = grid
                    .iter()
                    .filter(|(o, _)| o.rsplit('.').next() == Some(last))
                    .count()
                    > 1;
                if clash { k.clone() } else { last.to_string() }
            })
            .collect();
        for (k, v) in raw.labels {
            let Some(i) = grid.iter().position(|(g, _)| *g == k) else {
                return Err(CliError::input(anyhow::anyhow!(
                    "{}: [labels] key {k:?} is not a [grid] key",
                    at("labels", &k)
                )));
            };
            match v.as_str() {
                Some(s) if !s.is_empty() && sanitize(s) == s => labels[i] = s.to_string(),
                _ => {
                    return Err(CliError::input(anyhow::anyhow!(
                        "{}: [labels] key {k:?}: expected a short name of letters, digits and .+-_",
                        at("labels", &k)
                    )));
                }
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            config,
            seeds,
            set,
            grid,
            labels,
        })
    }

    /// The number of grid points (1 without a grid).
    pub fn points(&self) -> usize {
        self.grid.iter().map(|(_, v)| v.len()).product()
    }
}

/// Letters, digits and `.+-_` kept, anything else `_`.
fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '+' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A value as it appears in a trial name.
pub fn value_label(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => {
            // A map file: its stem says enough.
            let p = Path::new(s);
            let short = if s.contains('/') {
                p.file_stem()
                    .map_or(s.as_str(), |f| f.to_str().unwrap_or(s))
            } else {
                s.as_str()
            };
            sanitize(short)
        }
        other => sanitize(&other.to_string()),
    }
}

/// Writes `value` at the dotted `key` of `table`, creating missing tables; a numeric
/// segment indexes an array (of tables).
fn set_key(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let (first, rest) = parts.split_first().expect("split yields at least one part");
    if rest.is_empty() {
        table.insert((*first).to_string(), value);
        return Ok(());
    }
    let slot = table
        .entry((*first).to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    set_in(slot, rest, first, value)
}

fn set_in(
    cur: &mut toml::Value,
    parts: &[&str],
    here: &str,
    value: toml::Value,
) -> Result<(), String> {
    let (part, rest) = parts.split_first().expect("called with a non-empty path");
    let slot = match cur {
        toml::Value::Table(t) => {
            if rest.is_empty() {
                t.insert((*part).to_string(), value);
                return Ok(());
            }
            t.entry((*part).to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        }
        toml::Value::Array(a) => {
            let idx: usize = part.parse().map_err(|_| {
                format!("`{here}` is an array: the next segment must be an index, not {part:?}")
            })?;
            let len = a.len();
            let slot = a
                .get_mut(idx)
                .ok_or_else(|| format!("`{here}` has {len} entries: no index {idx}"))?;
            if rest.is_empty() {
                *slot = value;
                return Ok(());
            }
            slot
        }
        other => {
            return Err(format!(
                "`{here}` is {} in the config, not a table",
                other.type_str()
            ));
        }
    };
    set_in(slot, rest, &format!("{here}.{part}"), value)
}

/// Expands a sweep into its trials, checking every trial's config as `navrl train` would
/// (parsing, environment, goals, agent) before anything runs.
pub fn expand(sweep: &SweepFile) -> Result<Vec<Trial>, CliError> {
    let base_text = std::fs::read_to_string(&sweep.config).map_err(|e| {
        bad(
            &sweep.path,
            format_args!(
                "field `config`: cannot read {}: {e}",
                sweep.config.display()
            ),
        )
    })?;
    // The base config on its own first, so its errors point into its own file.
    let base = Config::parse_unresolved(&base_text, &sweep.config).map_err(CliError::input)?;
    let mut table: toml::Table =
        toml::from_str(&base_text).map_err(|e| bad(&sweep.config, e.message()))?;
    for (k, v) in &sweep.set {
        set_key(&mut table, k, v.clone())
            .map_err(|m| bad(&sweep.path, format_args!("[set] key {k:?}: {m}")))?;
    }
    let seeds = if sweep.seeds.is_empty() {
        vec![base.training.seed]
    } else {
        sweep.seeds.clone()
    };
    let mut trials: Vec<Trial> = Vec::new();
    for p in 0..sweep.points() {
        // The grid point's value indices, the first key varying slowest.
        let mut rest = p;
        let mut idx = vec![0; sweep.grid.len()];
        for (i, (_, vals)) in sweep.grid.iter().enumerate().rev() {
            idx[i] = rest % vals.len();
            rest /= vals.len();
        }
        let values: Vec<toml::Value> = sweep
            .grid
            .iter()
            .zip(&idx)
            .map(|((_, v), &i)| v[i].clone())
            .collect();
        let mut t = table.clone();
        for ((k, _), v) in sweep.grid.iter().zip(&values) {
            set_key(&mut t, k, v.clone())
                .map_err(|m| bad(&sweep.path, format_args!("[grid] key {k:?} = {v}: {m}")))?;
        }
        let point: Vec<String> = sweep
            .labels
            .iter()
            .zip(&values)
            .map(|(l, v)| format!("{l}={}", value_label(v)))
            .collect();
        let text = toml::to_string(&t).map_err(|e| bad(&sweep.path, e))?;
        for &seed in &seeds {
            let src = setup::parse_source(text.clone(), sweep.config.clone(), |c| {
                c.training.seed = seed;
            })
            .map_err(|e| blame(sweep, &values, &e))?;
            check_trial(&src).map_err(|e| blame(sweep, &values, &e))?;
            let mut name = point.clone();
            name.push(format!("seed={seed}"));
            let name = name.join(",");
            if trials.iter().any(|o| o.name == name) {
                return Err(bad(
                    &sweep.path,
                    format_args!("two trials are named {name:?}: a [grid] list repeats a value"),
                ));
            }
            trials.push(Trial {
                name,
                point: point.join(","),
                values: values.clone(),
                seed,
                toml: src.config.to_toml(),
                config: src.config,
            });
        }
    }
    Ok(trials)
}

/// Everything `navrl train` checks before it creates a run folder.
fn check_trial(src: &Source) -> Result<(), CliError> {
    if src.config.training.episodes == 0 {
        return Err(CliError::input(anyhow::anyhow!(
            "field `training.episodes`: must be at least 1"
        )));
    }
    let env = setup::build_env(src, Purpose::Train)?;
    let eval_env = setup::build_env(src, Purpose::Eval)?;
    setup::build_agent(src, &env.observation_space(), &env.action_space())?;
    setup::automata_json(src, env.as_ref())?;
    crate::evaluate::check_stored(
        eval_env.as_ref(),
        src.config.evaluation.episodes,
        "evaluation.episodes",
    )
}

/// An error in a trial's config, said in terms of the sweep file: which grid or set key (the
/// one the error's field names, when it does) and its value.
fn blame(sweep: &SweepFile, values: &[toml::Value], e: &CliError) -> CliError {
    let msg = e.to_string();
    let msg = msg.strip_prefix("error: ").unwrap_or(&msg);
    // Drop the base file's name and the position in the generated text: they mislead.
    let detail = msg
        .split_once(": field ")
        .map_or(msg.to_string(), |(_, rest)| format!("field {rest}"));
    let field = detail
        .strip_prefix("field `")
        .and_then(|r| r.split('`').next())
        .map(str::to_string);
    let related = |k: &str| {
        field.as_deref().is_some_and(|f| {
            let (f, k) = (normalise(f), normalise(k));
            f == k || f.starts_with(&format!("{k}.")) || k.starts_with(&format!("{f}."))
        })
    };
    let grid = sweep
        .grid
        .iter()
        .zip(values)
        .map(|((k, _), v)| ("grid", k, v));
    let set = sweep.set.iter().map(|(k, v)| ("set", k, v));
    let hits: Vec<String> = grid
        .chain(set)
        .filter(|(_, k, _)| related(k))
        .map(|(s, k, v)| format!("[{s}] key {k:?} = {v}"))
        .collect();
    let what = if hits.is_empty() {
        let all: Vec<String> = sweep
            .grid
            .iter()
            .zip(values)
            .map(|((k, _), v)| format!("{k:?} = {v}"))
            .collect();
        if all.is_empty() {
            format!("the config {}", sweep.config.display())
        } else {
            format!("the trial with {}", all.join(", "))
        }
    } else {
        hits.join(", ")
    };
    CliError::input(anyhow::anyhow!(
        "{}: {what}: {detail}",
        sweep.path.display()
    ))
}

/// A field as the config errors spell it (`goals[0].reward`) in dotted form (`goals.0.reward`).
fn normalise(f: &str) -> String {
    f.replace('[', ".").replace(']', "")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        std::fs::create_dir_all(dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn tmp(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("navrl-sweep-plan-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn base(dir: &Path) -> PathBuf {
        write(
            dir,
            "base.toml",
            &crate::config::DEFAULT_CONFIG.replace("episodes = 1000", "episodes = 30"),
        )
    }

    #[test]
    fn grid_times_seeds_in_order_with_names() {
        let d = tmp("expand");
        base(&d);
        let s = write(
            &d,
            "s.toml",
            "config = \"base.toml\"\nseeds = [3, 1]\n[grid]\n\"agent.qlearning.learning_rate\" = [0.1, 0.5]\n\"agent.qlearning.discount\" = [0.9, 0.99, 1.0]\n",
        );
        let sweep = SweepFile::read(&s).unwrap();
        let trials = expand(&sweep).unwrap();
        assert_eq!(trials.len(), 12);
        let names: Vec<&str> = trials.iter().map(|t| t.name.as_str()).collect();
        // Keys sorted (discount before learning_rate), the first slowest, seeds fastest.
        assert_eq!(names[0], "discount=0.9,learning_rate=0.1,seed=3");
        assert_eq!(names[1], "discount=0.9,learning_rate=0.1,seed=1");
        assert_eq!(names[2], "discount=0.9,learning_rate=0.5,seed=3");
        assert_eq!(names[11], "discount=1.0,learning_rate=0.5,seed=1");
        let t = &trials[2];
        assert_eq!(t.seed, 3);
        assert_eq!(t.point, "discount=0.9,learning_rate=0.5");
        assert_eq!(t.config.agent.qlearning.learning_rate, 0.5);
        assert_eq!(t.config.training.seed, 3);
        // The seed moves the default evaluation seed, as `navrl train --seed` does.
        assert_eq!(t.config.eval_seed(), 3 + 1_000_003);
        // The resolved text reproduces the config.
        assert_eq!(Config::parse(&t.toml, &d.join("x.toml")).unwrap(), t.config);
        // Expansion is deterministic.
        let again = expand(&sweep).unwrap();
        assert!(
            again
                .iter()
                .zip(&trials)
                .all(|(a, b)| a.name == b.name && a.toml == b.toml)
        );
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn set_labels_indices_and_default_seed() {
        let d = tmp("set");
        base(&d);
        let s = write(
            &d,
            "s.toml",
            "config = \"base.toml\"\n[set]\n\"training.episodes\" = 7\n[grid]\n\"goals.0.reward\" = [1.0, 2.5]\n[labels]\n\"goals.0.reward\" = \"r\"\n",
        );
        let trials = expand(&SweepFile::read(&s).unwrap()).unwrap();
        let names: Vec<&str> = trials.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["r=1.0,seed=1", "r=2.5,seed=1"]);
        assert_eq!(trials[1].config.goals[0].reward, 2.5);
        assert!(trials.iter().all(|t| t.config.training.episodes == 7));
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn bad_keys_and_values_name_the_key_and_the_sweep_file() {
        let d = tmp("bad");
        base(&d);
        let cases: &[(&str, &[&str])] = &[
            (
                "[grid]\n\"agent.qlearning.learnin_rate\" = [0.1]\n",
                &["s.toml", "agent.qlearning.learnin_rate", "unknown field"],
            ),
            (
                "[grid]\n\"agent.qlearning.learning_rate\" = [\"fast\"]\n",
                &[
                    "s.toml",
                    "[grid] key \"agent.qlearning.learning_rate\" = \"fast\"",
                ],
            ),
            (
                "[grid]\n\"training.episodes\" = [0]\n",
                &["s.toml", "\"training.episodes\" = 0"],
            ),
            (
                "[grid]\n\"goals.0.formula\" = [\"<purple>end\"]\n",
                &["s.toml", "goals.0.formula", "purple"],
            ),
            ("[grid]\n\"agent.gamma\" = []\n", &["s.toml", "empty list"]),
            (
                "[grid]\n\"agent.gamma\" = 0.9\n",
                &["s.toml", "non-empty list"],
            ),
            (
                "[grid]\n\"goals.3.reward\" = [1.0]\n",
                &["goals.3.reward", "no index 3"],
            ),
            (
                "[grid]\n\"training.seed\" = [1]\n",
                &["training.seed", "seeds"],
            ),
            ("[labels]\n\"x\" = \"y\"\n", &["[labels] key \"x\""]),
            ("[grdi]\nx = 1\n", &["s.toml", "grdi"]),
        ];
        for (i, (body, needles)) in cases.iter().enumerate() {
            let seeds = if body.contains("training.seed") {
                "seeds = [1]\n"
            } else {
                ""
            };
            let s = write(
                &d,
                "s.toml",
                &format!("config = \"base.toml\"\n{seeds}{body}"),
            );
            let err = SweepFile::read(&s)
                .and_then(|sw| expand(&sw))
                .expect_err(&format!("case {i} should fail"));
            assert_eq!(err.code(), 2, "case {i}");
            let msg = err.to_string();
            for n in *needles {
                assert!(msg.contains(n), "case {i}: {n:?} not in {msg}");
            }
        }
        let s = write(&d, "s.toml", "config = \"missing.toml\"\n");
        let msg = expand(&SweepFile::read(&s).unwrap())
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("s.toml") && msg.contains("missing.toml"),
            "{msg}"
        );
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn shipped_sweeps_expand() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/sweeps");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let trials = expand(&SweepFile::read(&path).unwrap())
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert!(trials.len() >= 12, "{}", path.display());
            n += 1;
        }
        assert!(n >= 2);
    }

    #[test]
    fn value_labels_are_folder_safe() {
        assert_eq!(value_label(&toml::Value::Float(0.0003)), "0.0003");
        assert_eq!(
            value_label(&toml::Value::String("maps/room a.toml".into())),
            "room_a"
        );
        assert_eq!(value_label(&toml::Value::String("db_v".into())), "db_v");
        assert_eq!(value_label(&toml::Value::Boolean(true)), "true");
    }
}
