//! The run config behind a Python environment: a TOML file or dict, with keyword overrides,
//! read by the runner's own parser so that every key means what it means in `navrl train`.

use crate::run::json_to_toml;
use navrl_runner::CliError;
use navrl_runner::config::{DEFAULT_CONFIG, DEFAULT_CONFIG_NAME};
use navrl_runner::setup::{self, Source};
use std::path::PathBuf;

/// Deep-merges `over` into `base`: tables merge key by key, anything else is replaced.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// The config of an environment of `kind` (`"sapientino"` or `"diffdrive"`): the file
/// `path`, or the dict `json`, or the default (for Sapientino the embedded three-colour task,
/// for diffdrive every default), with the `overrides` document (JSON) merged over it.
pub fn env_source(
    kind: &str,
    path: Option<PathBuf>,
    json: Option<&str>,
    overrides: &str,
) -> Result<Source, CliError> {
    let (text, file) = match (path, json) {
        (Some(p), _) => (
            std::fs::read_to_string(&p).map_err(|e| {
                CliError::input(anyhow::anyhow!(
                    "{}: cannot read the config: {e}",
                    p.display()
                ))
            })?,
            p,
        ),
        (None, Some(j)) => (json_to_toml(j, "config")?, PathBuf::from("<config dict>")),
        (None, None) if kind == "sapientino" => (
            DEFAULT_CONFIG.to_string(),
            PathBuf::from(DEFAULT_CONFIG_NAME),
        ),
        (None, None) => (String::new(), PathBuf::from("<defaults>")),
    };
    let mut doc: toml::Table = toml::from_str(&text)
        .map_err(|e| CliError::input(anyhow::anyhow!("{}: malformed TOML: {e}", file.display())))?;
    let over: toml::Table = toml::from_str(&json_to_toml(overrides, "keyword arguments")?)
        .map_err(|e| CliError::input(anyhow::anyhow!("keyword arguments: {e}")))?;
    let changed = !over.is_empty();
    merge(&mut doc, over);
    let env = doc
        .entry("environment")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let toml::Value::Table(env) = env else {
        return Err(CliError::input(anyhow::anyhow!(
            "{}: `environment` must be a table",
            file.display()
        )));
    };
    let had_kind = env.contains_key("kind");
    match env.get("kind").and_then(toml::Value::as_str) {
        None if had_kind => {
            return Err(CliError::input(anyhow::anyhow!(
                "{}: field `environment.kind` must be a string",
                file.display()
            )));
        }
        None => {
            env.insert("kind".into(), toml::Value::String(kind.into()));
        }
        Some(k) if k != kind => {
            return Err(CliError::input(anyhow::anyhow!(
                "{}: field `environment.kind` is {k:?}, but this environment is {kind:?} \
                 (navrl/Sapientino-v0 is \"sapientino\", navrl/TurtleBot3-v0 \"diffdrive\")",
                file.display()
            )));
        }
        Some(_) => {}
    }
    // Without overrides or an added kind the original text is parsed, so errors point at
    // its lines.
    let text = if changed || !had_kind {
        toml::to_string(&doc).map_err(|e| CliError::input(anyhow::anyhow!("{e}")))?
    } else {
        text
    };
    setup::parse_source(text, file, |_| {})
}
