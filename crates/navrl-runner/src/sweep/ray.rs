//! `--backend ray`: the same trials as Ray Tune trials on a Ray cluster.
//!
//! The trials are expanded and checked here, exactly as for the local backend; then a plan
//! (`OUT/ray-plan.json`: each trial's name, run folder and resolved config TOML, the metric,
//! the scheduler) goes to the Python driver `python -m navrl.sweep_ray OUT/ray-plan.json`,
//! run by `$NAVRL_PYTHON` or the `python3` on PATH, which must import `navrl` (the Python
//! package) and `ray[tune]`; without them the sweep fails at once saying what to install.
//!
//! **Why the Python package, not the CLI as a subprocess:** each Tune trial calls
//! `navrl.train(...)` in its Ray worker, which runs the same Rust training code as
//! `navrl train` (so the local and the Ray backends write bit-identical run folders) and
//! calls back into Python after each periodic evaluation, where the trial `tune.report()`s
//! it: ASHA sees every evaluation as it happens and can stop the trial, with no process
//! per trial and no log parsing.
//!
//! **Where results go:** every trial writes its run folder straight to `OUT/<trial>/`, an
//! absolute path, and Tune's own state to `OUT/ray/`. On one machine that is all. On a
//! cluster `OUT` must be on a filesystem every node mounts at the same path (NFS, a
//! cluster's shared home): a trial on a node that cannot see `OUT` fails at once saying so.
//! Ray's `storage_path` has the same requirement since Ray 2.7 (it no longer syncs trial
//! folders to the head node), so a shared folder is not an extra demand.
//!
//! The driver reports to this process through stdout, one `@navrl {json}` line per event
//! (`start`, `eval`, `end` of a trial); everything else it and Ray print goes to
//! `OUT/ray-driver.log`. The sweep's progress bar is the local backend's.

use super::SweepArgs;
use super::plan::{SweepFile, Trial};
use super::progress::{Outcome, Progress};
use super::results::{self, Status};
use crate::error::CliError;
use crate::metrics::{self, EvalRow};
use anyhow::Context as _;
use std::io::BufRead as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The environment variable naming the Python interpreter of the Ray backend.
pub const PYTHON_ENV: &str = "NAVRL_PYTHON";

/// What to install when the Python side is missing.
pub const INSTALL_HINT: &str = "pip install ./python -r python/requirements-ray.txt (from \
     navrl's repository root: the navrl package and ray[tune])";

/// The Python interpreter the Ray backend runs.
pub fn python() -> PathBuf {
    std::env::var_os(PYTHON_ENV).map_or_else(|| PathBuf::from("python3"), PathBuf::from)
}

const CHECK: &str = r#"
import importlib, json, sys
missing, versions = [], {}
for m in ("navrl", "ray", "ray.tune"):
    try:
        versions[m] = getattr(importlib.import_module(m), "__version__", "?")
    except Exception as e:
        missing.append(f"{m} ({type(e).__name__}: {e})")
print(json.dumps({"missing": missing, "versions": versions, "python": sys.executable}))
"#;

/// Checks that `python` imports `navrl` and `ray.tune`; returns their versions.
pub fn check_python(python: &Path) -> Result<serde_json::Value, CliError> {
    let out = Command::new(python)
        .args(["-c", CHECK])
        .stdin(Stdio::null())
        .output()
        .map_err(|e| {
            CliError::input(anyhow::anyhow!(
                "--backend ray runs Python, but {} cannot be started ({e}): install Python 3 \
                 or name the interpreter in ${PYTHON_ENV}; then {INSTALL_HINT}",
                python.display()
            ))
        })?;
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = text
        .lines()
        .last()
        .and_then(|l| serde_json::from_str(l).ok())
        .ok_or_else(|| {
            CliError::input(anyhow::anyhow!(
                "{} did not run the import check: {}",
                python.display(),
                String::from_utf8_lossy(&out.stderr).trim()
            ))
        })?;
    let missing: Vec<String> = v["missing"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|m| m.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    if !missing.is_empty() {
        return Err(CliError::input(anyhow::anyhow!(
            "--backend ray needs the Python packages navrl and ray[tune] in {} ({}), which \
             cannot import: {}. Install them into that Python: {INSTALL_HINT}; or name \
             another interpreter in ${PYTHON_ENV}",
            python.display(),
            v["python"].as_str().unwrap_or("?"),
            missing.join("; ")
        )));
    }
    Ok(v["versions"].clone())
}

/// The plan the Python driver runs (`OUT/ray-plan.json`).
pub fn plan_json(
    args: &SweepArgs,
    sweep: &SweepFile,
    todo: &[(&Trial, Status)],
    out: &Path,
) -> Result<serde_json::Value, CliError> {
    let abs = |p: &Path| {
        std::path::absolute(p)
            .with_context(|| format!("making {} absolute", p.display()))
            .map_err(CliError::from)
    };
    let out = abs(out)?;
    let max_t = todo
        .iter()
        .map(|(t, _)| t.config.training.episodes)
        .max()
        .unwrap_or(1);
    let evals = todo.iter().all(|(t, _)| t.config.training.eval_every > 0);
    if args.scheduler == super::Scheduler::Asha && !evals {
        return Err(CliError::input(anyhow::anyhow!(
            "{}: --scheduler asha stops trials at their periodic evaluations, but \
             `training.eval_every` is 0 (never) in some trials: set it in the base config or [set]",
            sweep.path.display()
        )));
    }
    let trials: Vec<serde_json::Value> = todo
        .iter()
        .map(|(t, s)| {
            serde_json::json!({
                "name": t.name,
                "dir": out.join(&t.name),
                "config_toml": t.toml,
                "resume": *s == Status::Interrupted,
                "seed": t.seed,
                "point": t.point,
            })
        })
        .collect();
    Ok(serde_json::json!({
        "format": 1,
        "sweep": abs(&sweep.path)?,
        "out": out,
        "storage_path": out.join("ray"),
        "address": args.address,
        "metric": args.metric.name(),
        "mode": args.metric.mode(),
        "scheduler": args.scheduler.name(),
        "max_concurrent": args.jobs.unwrap_or(0),
        "cpus_per_trial": args.cpus_per_trial,
        "asha": {
            "time_attr": "episode",
            "max_t": max_t,
            "grace_period": args.grace_period.unwrap_or((max_t / 4).max(1)),
            "reduction_factor": 2,
        },
        "trials": trials,
    }))
}

/// Runs the trials through the Python driver and returns each one's outcome, in the order of
/// `todo`.
pub fn run(
    args: &SweepArgs,
    sweep: &SweepFile,
    todo: &[(&Trial, Status)],
    out: &Path,
    progress: &Progress,
) -> Result<Vec<Outcome>, CliError> {
    let py = python();
    let versions = check_python(&py)?;
    let plan = plan_json(args, sweep, todo, out)?;
    let plan_path = out.join("ray-plan.json");
    let text = serde_json::to_string_pretty(&plan).map_err(anyhow::Error::from)?;
    metrics::write_atomic(&plan_path, text.as_bytes())
        .with_context(|| format!("writing {}", plan_path.display()))?;
    let log_path = out.join("ray-driver.log");
    let log = std::fs::File::create(&log_path)
        .with_context(|| format!("creating {}", log_path.display()))?;
    progress.println(&format!(
        "ray backend: {} (ray {}, navrl {}) on {}; driver log {}",
        py.display(),
        versions["ray"].as_str().unwrap_or("?"),
        versions["navrl"].as_str().unwrap_or("?"),
        args.address
            .as_deref()
            .unwrap_or("a new local Ray instance"),
        log_path.display()
    ));
    let mut child = Command::new(&py)
        .args(["-m", "navrl.sweep_ray"])
        .arg(&plan_path)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::from(log))
        .spawn()
        .with_context(|| format!("starting {} -m navrl.sweep_ray", py.display()))?;
    let t0 = std::time::Instant::now();
    let index = |name: &str| todo.iter().position(|(t, _)| t.name == name);
    let mut outcomes: Vec<Option<Outcome>> = vec![None; todo.len()];
    let mut first_start = true;
    if let Some(stdout) = child.stdout.take() {
        for line in std::io::BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            let Some(json) = line.strip_prefix("@navrl ") else {
                continue;
            };
            let Ok(ev) = serde_json::from_str::<serde_json::Value>(json) else {
                continue;
            };
            let name = ev["trial"].as_str().unwrap_or_default();
            match ev["event"].as_str() {
                Some("ready") => progress.println(&format!(
                    "connected to Ray: {} CPUs on {} node(s) after {:.1} s",
                    ev["cpus"],
                    ev["nodes"],
                    t0.elapsed().as_secs_f64()
                )),
                Some("done") => progress.println(&format!(
                    "Ray Tune finished {} trials after {:.1} s",
                    ev["trials"],
                    t0.elapsed().as_secs_f64()
                )),
                Some("start") => {
                    if first_start {
                        first_start = false;
                        progress.println(&format!(
                            "first trial started after {:.1} s",
                            t0.elapsed().as_secs_f64()
                        ));
                    }
                    progress.started(name);
                }
                Some("eval") => {
                    if let Ok(row) = serde_json::from_value::<EvalRow>(ev["row"].clone()) {
                        progress.evaluated(name, &row);
                    }
                }
                Some("end") => {
                    let Some(i) = index(name) else { continue };
                    let dir = out.join(name);
                    let outcome = match ev["status"].as_str() {
                        Some("error") => Outcome::Failed(
                            ev["error"]
                                .as_str()
                                .unwrap_or("unknown error")
                                .trim()
                                .to_string(),
                        ),
                        _ => match results::status_on_disk(&dir) {
                            Status::Finished => Outcome::Finished,
                            _ if args.scheduler == super::Scheduler::Asha => {
                                results::mark_stopped(&dir, args.scheduler.name())?;
                                Outcome::Stopped
                            }
                            _ => Outcome::Interrupted,
                        },
                    };
                    let value = (outcome == Outcome::Finished)
                        .then(|| {
                            std::fs::read_to_string(dir.join("eval.json"))
                                .ok()
                                .and_then(|t| serde_json::from_str(&t).ok())
                                .map(|r| args.metric.of_report(&r))
                        })
                        .flatten();
                    progress.ended(name, &outcome, value);
                    outcomes[i] = Some(outcome);
                }
                _ => {}
            }
        }
    }
    let status = child.wait().context("waiting for the Ray driver")?;
    if !status.success() && outcomes.iter().all(Option::is_none) {
        let log = std::fs::read_to_string(&log_path).unwrap_or_default();
        let tail: Vec<&str> = log.lines().rev().take(15).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        return Err(CliError::from(anyhow::anyhow!(
            "the Ray driver failed ({status}); the end of {}:\n{}",
            log_path.display(),
            tail.join("\n")
        )));
    }
    Ok(outcomes
        .into_iter()
        .map(|o| o.unwrap_or(Outcome::Interrupted))
        .collect())
}
