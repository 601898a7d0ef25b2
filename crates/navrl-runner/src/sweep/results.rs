//! A sweep's results from its trials' run folders: `sweep.csv` (one row per trial),
//! `summary.md` (mean ± sd over seeds per grid point, best first) and one `report.html` over
//! the finished trials.
//!
//! Everything here reads the run folders, whichever backend wrote them, so the local and the
//! Ray backends give the same tables. `sweep.csv` puts `wall_time_s` (training seconds, from
//! the checkpoint) last: it is the one column that differs between two runs of a sweep.

use super::plan::{SweepFile, Trial, value_label};
use crate::checkpoint::RunnerState;
use crate::error::CliError;
use crate::experiment::report::mean_std;
use crate::metrics::{self, EvalReport, EvalRow};
use anyhow::Context as _;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The metric a sweep ranks its trials by (and Ray's schedulers stop them by).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Metric {
    /// Fraction of successful evaluation episodes (higher is better).
    SuccessRate,
    /// Mean evaluation return (higher is better).
    MeanReturn,
    /// Mean evaluation episode length (lower is better).
    MeanLength,
}

impl Metric {
    /// The column name (as in `eval.json` and `evals.csv`).
    pub fn name(self) -> &'static str {
        match self {
            Metric::SuccessRate => "success_rate",
            Metric::MeanReturn => "mean_return",
            Metric::MeanLength => "mean_length",
        }
    }

    /// `"max"` or `"min"`: which way is better.
    pub fn mode(self) -> &'static str {
        match self {
            Metric::MeanLength => "min",
            _ => "max",
        }
    }

    /// The metric of a final evaluation.
    pub fn of_report(self, r: &EvalReport) -> f64 {
        match self {
            Metric::SuccessRate => r.success_rate,
            Metric::MeanReturn => r.mean_return,
            Metric::MeanLength => r.mean_length,
        }
    }

    /// The metric of a periodic evaluation.
    pub fn of_row(self, r: &EvalRow) -> f64 {
        match self {
            Metric::SuccessRate => r.success_rate,
            Metric::MeanReturn => r.mean_return,
            Metric::MeanLength => r.mean_length,
        }
    }

    /// Whether `a` is better than `b` (a NaN never is).
    pub fn better(self, a: f64, b: f64) -> bool {
        match self.mode() {
            "min" => a < b,
            _ => a > b,
        }
    }
}

/// Where a trial stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Not started (no checkpoint).
    Pending,
    /// Started and not finished: rerunning the sweep resumes it from its checkpoint.
    Interrupted,
    /// Trained and evaluated (`eval.json`).
    Finished,
    /// Stopped early by the scheduler (`stopped.json`); rerunning leaves it.
    Stopped,
    /// Failed in this run of the sweep (rerunning retries it).
    Failed,
}

impl Status {
    /// The word in `sweep.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Status::Pending => "pending",
            Status::Interrupted => "interrupted",
            Status::Finished => "finished",
            Status::Stopped => "stopped",
            Status::Failed => "failed",
        }
    }

    /// Whether the trial needs no more work.
    pub fn is_done(self) -> bool {
        matches!(self, Status::Finished | Status::Stopped)
    }
}

/// The marker a stopped trial's folder holds.
pub const STOPPED_FILE: &str = "stopped.json";

/// The runner counters of a run folder's checkpoint, if it has a readable one.
pub fn read_state(dir: &Path) -> Option<RunnerState> {
    let cp = crate::checkpoint::find(dir)?;
    serde_json::from_str(&std::fs::read_to_string(cp.join("runner.json")).ok()?).ok()
}

/// A trial's status from its run folder alone.
pub fn status_on_disk(dir: &Path) -> Status {
    if dir.join(STOPPED_FILE).is_file() {
        return Status::Stopped;
    }
    match read_state(dir) {
        Some(s) if s.finished && dir.join("eval.json").is_file() => Status::Finished,
        Some(_) => Status::Interrupted,
        None => Status::Pending,
    }
}

/// Marks a trial as stopped early by `scheduler`.
pub fn mark_stopped(dir: &Path, scheduler: &str) -> Result<(), CliError> {
    let state = read_state(dir);
    let json = serde_json::json!({
        "stopped_by": scheduler,
        "episodes_done": state.as_ref().map(|s| s.episodes_done),
        "global_step": state.as_ref().map(|s| s.global_step),
    });
    let path = dir.join(STOPPED_FILE);
    metrics::write_atomic(&path, json.to_string().as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// What a trial's run folder holds.
#[derive(Debug, Clone)]
pub struct TrialResult {
    /// The trial's name.
    pub name: String,
    /// Its status.
    pub status: Status,
    /// The runner counters of its checkpoint.
    pub state: Option<RunnerState>,
    /// The final evaluation (finished trials).
    pub eval: Option<EvalReport>,
    /// The last periodic evaluation.
    pub last_eval: Option<EvalRow>,
}

/// Reads a trial's results; `failed` overrides the status read from disk.
pub fn read_trial(out: &Path, trial: &Trial, failed: bool) -> TrialResult {
    let dir = out.join(&trial.name);
    let status = if failed {
        Status::Failed
    } else {
        status_on_disk(&dir)
    };
    let eval = if status == Status::Finished {
        std::fs::read_to_string(dir.join("eval.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
    } else {
        None
    };
    let last_eval = metrics::read_evals(&crate::runner::evals_path(&dir))
        .ok()
        .and_then(|mut v| v.pop());
    TrialResult {
        name: trial.name.clone(),
        status,
        state: read_state(&dir),
        eval,
        last_eval,
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn grid_value(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| x.to_string())
}

/// The text of `sweep.csv`.
pub fn sweep_csv(sweep: &SweepFile, trials: &[Trial], results: &[TrialResult]) -> String {
    let mut s = String::from("trial");
    for (k, _) in &sweep.grid {
        s.push(',');
        s.push_str(&csv_field(k));
    }
    s.push_str(
        ",seed,status,episodes,steps,success_rate,mean_return,std_return,mean_length,\
         mean_success_length,timeout_rate,collision_rate,mean_path_length,\
         last_eval_episode,last_eval_success_rate,last_eval_mean_return,wall_time_s\n",
    );
    for (t, r) in trials.iter().zip(results) {
        s.push_str(&csv_field(&t.name));
        for v in &t.values {
            s.push(',');
            s.push_str(&csv_field(&grid_value(v)));
        }
        let st = r.state.as_ref();
        let e = r.eval.as_ref();
        let l = r.last_eval.as_ref();
        let _ = writeln!(
            s,
            ",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            t.seed,
            r.status.name(),
            st.map_or_else(String::new, |s| s.episodes_done.to_string()),
            st.map_or_else(String::new, |s| s.global_step.to_string()),
            opt(e.map(|e| e.success_rate)),
            opt(e.map(|e| e.mean_return)),
            opt(e.map(|e| e.std_return)),
            opt(e.map(|e| e.mean_length)),
            opt(e.and_then(|e| e.mean_success_length)),
            opt(e.map(|e| e.timeout_rate)),
            opt(e.and_then(|e| e.collision_rate)),
            opt(e.and_then(|e| e.mean_path_length)),
            l.map_or_else(String::new, |l| l.episode.to_string()),
            opt(l.map(|l| l.success_rate)),
            opt(l.map(|l| l.mean_return)),
            opt(st.map(|s| s.wall_time_s)),
        );
    }
    s
}

/// The text of `summary.md`: one row per grid point with mean ± sd over its finished seeds,
/// best first by `metric`; then the trials that did not finish.
pub fn summary_md(
    sweep: &SweepFile,
    trials: &[Trial],
    results: &[TrialResult],
    metric: Metric,
) -> String {
    let name = sweep.path.file_name().map_or_else(
        || sweep.path.display().to_string(),
        |f| f.to_string_lossy().into_owned(),
    );
    let done = results
        .iter()
        .filter(|r| r.status == Status::Finished)
        .count();
    let mut s = format!(
        "# Sweep `{name}`\n\n{} trials ({} grid points x {} seeds) of `{}`; {done} finished. \
         Final greedy evaluations, mean ± sample standard deviation over the finished seeds, \
         best {} first ({} is better).\n\n",
        trials.len(),
        sweep.points(),
        trials.len() / sweep.points().max(1),
        sweep.config.display(),
        metric.name(),
        if metric.mode() == "max" {
            "higher"
        } else {
            "lower"
        },
    );
    // Grid points in trial order.
    let mut points: Vec<&str> = Vec::new();
    for t in trials {
        if !points.contains(&t.point.as_str()) {
            points.push(&t.point);
        }
    }
    struct Row<'a> {
        trial: &'a Trial,
        finished: Vec<&'a EvalReport>,
        total: usize,
    }
    let mut rows: Vec<Row> = points
        .iter()
        .map(|p| {
            let members: Vec<(&Trial, &TrialResult)> = trials
                .iter()
                .zip(results)
                .filter(|(t, _)| t.point == *p)
                .collect();
            Row {
                trial: members[0].0,
                finished: members
                    .iter()
                    .filter_map(|(_, r)| r.eval.as_ref())
                    .collect(),
                total: members.len(),
            }
        })
        .collect();
    let score = |r: &Row| {
        let xs: Vec<f64> = r.finished.iter().map(|e| metric.of_report(e)).collect();
        (!xs.is_empty()).then(|| mean_std(&xs).0)
    };
    // Best first; grid points with nothing finished last, in trial order (the sort is stable).
    rows.sort_by(|a, b| match (score(a), score(b)) {
        (Some(x), Some(y)) => {
            let o = x.partial_cmp(&y).unwrap_or(std::cmp::Ordering::Equal);
            if metric.mode() == "max" {
                o.reverse()
            } else {
                o
            }
        }
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    s.push_str("| rank |");
    for (k, _) in &sweep.grid {
        let _ = write!(s, " `{k}` |");
    }
    s.push_str(" seeds finished | success rate | mean return | mean length |\n|---:|");
    for _ in &sweep.grid {
        s.push_str("---|");
    }
    s.push_str("---:|---:|---:|---:|\n");
    for (i, r) in rows.iter().enumerate() {
        let _ = write!(s, "| {} |", i + 1);
        for v in &r.trial.values {
            let _ = write!(s, " {} |", value_label(v));
        }
        let cell = |f: &dyn Fn(&EvalReport) -> f64, digits: usize| {
            let xs: Vec<f64> = r.finished.iter().map(|e| f(e)).collect();
            if xs.is_empty() {
                "–".to_string()
            } else {
                let (m, sd) = mean_std(&xs);
                format!("{m:.digits$} ± {sd:.digits$}")
            }
        };
        let _ = writeln!(
            s,
            " {}/{} | {} | {} | {} |",
            r.finished.len(),
            r.total,
            cell(&|e| e.success_rate, 3),
            cell(&|e| e.mean_return, 3),
            cell(&|e| e.mean_length, 1)
        );
    }
    let unfinished: Vec<&TrialResult> = results
        .iter()
        .filter(|r| r.status != Status::Finished)
        .collect();
    if !unfinished.is_empty() {
        s.push_str("\nNot finished:\n\n");
        for r in unfinished {
            let at = r.state.as_ref().map_or_else(String::new, |st| {
                format!(" at episode {}", st.episodes_done)
            });
            let last = r.last_eval.as_ref().map_or_else(String::new, |l| {
                format!(
                    " (last evaluation: {} {:.3} at episode {})",
                    metric.name(),
                    metric.of_row(l),
                    l.episode
                )
            });
            let _ = writeln!(s, "- `{}`: {}{at}{last}", r.name, r.status.name());
        }
    }
    s
}

/// Writes `sweep.csv`, `summary.md` and `report.html` (over the finished trials) into `out`
/// and returns the results. A report that cannot be written is a warning.
pub fn collect(
    sweep: &SweepFile,
    trials: &[Trial],
    out: &Path,
    failed: &[String],
    metric: Metric,
) -> Result<Vec<TrialResult>, CliError> {
    let results: Vec<TrialResult> = trials
        .iter()
        .map(|t| read_trial(out, t, failed.contains(&t.name)))
        .collect();
    let write = |name: &str, text: &str| -> Result<(), CliError> {
        let p = out.join(name);
        metrics::write_atomic(&p, text.as_bytes())
            .with_context(|| format!("writing {}", p.display()))?;
        Ok(())
    };
    write("sweep.csv", &sweep_csv(sweep, trials, &results))?;
    write("summary.md", &summary_md(sweep, trials, &results, metric))?;
    let dirs: Vec<PathBuf> = results
        .iter()
        .filter(|r| r.status == Status::Finished)
        .map(|r| out.join(&r.name))
        .collect();
    if !dirs.is_empty() {
        let options = navrl_report::ReportOptions {
            title: Some(format!(
                "sweep {}",
                sweep
                    .path
                    .file_stem()
                    .map_or_else(String::new, |s| s.to_string_lossy().into_owned())
            )),
            max_episodes: 2,
            ..navrl_report::ReportOptions::default()
        };
        if let Err(e) = navrl_report::write_report_with(&dirs, &out.join("report.html"), &options) {
            eprintln!("warning: no report.html: {e}");
        }
    }
    Ok(results)
}
