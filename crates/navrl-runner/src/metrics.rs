//! Per-episode metrics (`metrics.csv`), periodic evaluations (`evals.csv`) and evaluation
//! results (`eval.json`), with atomic writes.
//!
//! `metrics.csv` has one row per training episode:
//!
//! | column | meaning |
//! |---|---|
//! | `episode` | 1-based training episode |
//! | `global_step` | training steps taken up to the end of this episode |
//! | `return` | sum of (shaped) rewards |
//! | `length` | steps in the episode |
//! | `success` | 1 when the goals were achieved, 0 otherwise (empty if the env cannot tell) |
//! | `terminated` | 1 when the episode ended by termination, 0 by the time limit |
//! | `automata` | automaton states at the end, joined by `-` (one per goal) |
//! | *schedules* | the agent's schedules during the episode, e.g. `epsilon` |
//! | `wall_time_s` | seconds of training so far (always the **last** column) |
//!
//! Every column but the last is a function of the config and seed alone: two runs with the
//! same config give byte-identical files once the last column is cut off. Numbers are written
//! with Rust's shortest round-trip formatting.

use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// One training episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRow {
    /// 1-based training episode.
    pub episode: u64,
    /// Training steps up to the end of this episode.
    pub global_step: u64,
    /// Sum of rewards.
    pub ret: f64,
    /// Steps in the episode.
    pub length: usize,
    /// Whether the goals were achieved (`None`: the environment cannot tell).
    pub success: Option<bool>,
    /// Ended by termination rather than truncation.
    pub terminated: bool,
    /// Automaton states at the end.
    pub automata: Vec<u32>,
    /// Schedule values during the episode, in the header's order.
    pub schedules: Vec<f64>,
    /// Seconds of training so far.
    pub wall_time_s: f64,
}

/// The `metrics.csv` header for these schedule names.
pub fn header(schedule_names: &[String]) -> String {
    let mut h = String::from("episode,global_step,return,length,success,terminated,automata");
    for n in schedule_names {
        h.push(',');
        h.push_str(n);
    }
    h.push_str(",wall_time_s");
    h
}

fn bool01(b: bool) -> &'static str {
    if b { "1" } else { "0" }
}

impl EpisodeRow {
    /// The CSV line (no newline).
    pub fn to_csv(&self) -> String {
        let mut s = format!(
            "{},{},{},{},{},{},",
            self.episode,
            self.global_step,
            self.ret,
            self.length,
            self.success.map_or("", bool01),
            bool01(self.terminated)
        );
        let automata: Vec<String> = self.automata.iter().map(u32::to_string).collect();
        s.push_str(&automata.join("-"));
        for v in &self.schedules {
            let _ = write!(s, ",{v}");
        }
        let _ = write!(s, ",{:.3}", self.wall_time_s);
        s
    }

    /// Parses a CSV line written by [`EpisodeRow::to_csv`] with `n_schedules` schedule
    /// columns.
    pub fn from_csv(line: &str, n_schedules: usize) -> Result<Self, String> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 8 + n_schedules {
            return Err(format!(
                "expected {} columns, found {}",
                8 + n_schedules,
                f.len()
            ));
        }
        let num = |i: usize| -> Result<f64, String> {
            f[i].parse::<f64>()
                .map_err(|_| format!("column {}: {:?} is not a number", i + 1, f[i]))
        };
        let int = |i: usize| -> Result<u64, String> {
            f[i].parse::<u64>()
                .map_err(|_| format!("column {}: {:?} is not an integer", i + 1, f[i]))
        };
        let flag = |i: usize| -> Result<Option<bool>, String> {
            match f[i] {
                "" => Ok(None),
                "0" => Ok(Some(false)),
                "1" => Ok(Some(true)),
                other => Err(format!("column {}: {other:?} is not 0 or 1", i + 1)),
            }
        };
        let automata = if f[6].is_empty() {
            Vec::new()
        } else {
            f[6].split('-')
                .map(|q| q.parse::<u32>().map_err(|_| format!("automata {:?}", f[6])))
                .collect::<Result<_, _>>()?
        };
        Ok(Self {
            episode: int(0)?,
            global_step: int(1)?,
            ret: num(2)?,
            length: int(3)? as usize,
            success: flag(4)?,
            terminated: flag(5)?.unwrap_or(false),
            automata,
            schedules: (0..n_schedules)
                .map(|k| num(7 + k))
                .collect::<Result<_, _>>()?,
            wall_time_s: num(7 + n_schedules)?,
        })
    }
}

/// The whole `metrics.csv` text.
pub fn metrics_csv(schedule_names: &[String], rows: &[EpisodeRow]) -> String {
    let mut s = header(schedule_names);
    s.push('\n');
    for r in rows {
        s.push_str(&r.to_csv());
        s.push('\n');
    }
    s
}

/// Reads `metrics.csv`: the schedule names from its header and its rows (only the first
/// `limit` rows when given: what follows them, perhaps half a row after a crash, is ignored).
pub fn read_metrics(
    path: &Path,
    limit: Option<usize>,
) -> Result<(Vec<String>, Vec<EpisodeRow>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let head = lines
        .next()
        .ok_or_else(|| format!("{}: empty file", path.display()))?;
    let cols: Vec<&str> = head.split(',').collect();
    let fixed = [
        "episode",
        "global_step",
        "return",
        "length",
        "success",
        "terminated",
        "automata",
    ];
    if cols.len() < 8 || cols[..7] != fixed || cols[cols.len() - 1] != "wall_time_s" {
        return Err(format!("{}:1: not a navrl metrics header", path.display()));
    }
    let names: Vec<String> = cols[7..cols.len() - 1]
        .iter()
        .map(|s| (*s).to_string())
        .collect();
    let rows = lines
        .take(limit.unwrap_or(usize::MAX))
        .enumerate()
        .map(|(i, l)| {
            EpisodeRow::from_csv(l, names.len())
                .map_err(|e| format!("{}:{}: {e}", path.display(), i + 2))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((names, rows))
}

/// One periodic greedy evaluation during training (a row of `evals.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    /// Training episodes done when it ran.
    pub episode: u64,
    /// Training steps done when it ran.
    pub global_step: u64,
    /// Fraction of successful episodes.
    pub success_rate: f64,
    /// Mean return.
    pub mean_return: f64,
    /// Mean length.
    pub mean_length: f64,
}

const EVALS_HEADER: &str = "episode,global_step,success_rate,mean_return,mean_length";

/// The whole `evals.csv` text.
pub fn evals_csv(rows: &[EvalRow]) -> String {
    let mut s = String::from(EVALS_HEADER);
    s.push('\n');
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            r.episode, r.global_step, r.success_rate, r.mean_return, r.mean_length
        );
    }
    s
}

/// Reads `evals.csv`.
pub fn read_evals(path: &Path) -> Result<Vec<EvalRow>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    if lines.next() != Some(EVALS_HEADER) {
        return Err(format!("{}:1: not a navrl evals header", path.display()));
    }
    lines
        .enumerate()
        .map(|(i, l)| {
            let bad = || format!("{}:{}: malformed row", path.display(), i + 2);
            let f: Vec<&str> = l.split(',').collect();
            if f.len() != 5 {
                return Err(bad());
            }
            Ok(EvalRow {
                episode: f[0].parse().map_err(|_| bad())?,
                global_step: f[1].parse().map_err(|_| bad())?,
                success_rate: f[2].parse().map_err(|_| bad())?,
                mean_return: f[3].parse().map_err(|_| bad())?,
                mean_length: f[4].parse().map_err(|_| bad())?,
            })
        })
        .collect()
}

/// One evaluation episode in `eval.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalEpisode {
    /// The reset seed.
    pub seed: u64,
    /// Sum of rewards.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Steps.
    pub length: usize,
    /// Whether the goals were achieved.
    pub success: bool,
    /// Whether the episode ended in a terminal state (success, a collision, a failed goal)
    /// rather than at the step limit.
    #[serde(default)]
    pub terminated: bool,
    /// Whether the last step carried the environment's `collision` label.
    #[serde(default)]
    pub collision: bool,
    /// Whether a temporal goal was violated: the episode ended in a terminal state that is
    /// neither success nor a collision, i.e. a goal's DFA entered a state from which
    /// acceptance is unreachable (a forbidden region entered). False without goals.
    #[serde(default)]
    pub violation: bool,
    /// Distance travelled, summed over the steps' poses (metres in navigation, cells in
    /// Sapientino).
    #[serde(default)]
    pub path_length: f64,
    /// Automaton states at the end.
    pub automata: Vec<u32>,
}

/// The content of `eval.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// Episodes run.
    pub episodes: usize,
    /// Fraction of successful episodes.
    pub success_rate: f64,
    /// Mean return.
    pub mean_return: f64,
    /// Standard deviation of the return.
    pub std_return: f64,
    /// Mean episode length.
    pub mean_length: f64,
    /// Mean length of the successful episodes (`null` without any).
    pub mean_success_length: Option<f64>,
    /// Fraction of episodes cut by the step limit without success.
    #[serde(default)]
    pub timeout_rate: f64,
    /// Fraction of episodes ended by a collision (`null` where the environment has no
    /// `collision` label).
    #[serde(default)]
    pub collision_rate: Option<f64>,
    /// Fraction of episodes ended by a violated temporal goal (see
    /// [`EvalEpisode::violation`]; `null` without goals).
    #[serde(default)]
    pub violation_rate: Option<f64>,
    /// Mean distance travelled in the successful episodes (`null` without any).
    #[serde(default)]
    pub mean_path_length: Option<f64>,
    /// Mean duration of the successful episodes in seconds, where steps have a duration
    /// (navigation's control period; `null` otherwise).
    #[serde(default)]
    pub mean_time_s: Option<f64>,
    /// The map evaluated on.
    pub map: String,
    /// The goal formulas evaluated.
    pub formulas: Vec<String>,
    /// Seed of the first episode (episode `i` uses a seed derived from it and `i`).
    pub seed: u64,
    /// Training episodes of the evaluated checkpoint.
    pub trained_episodes: u64,
    /// Training steps of the evaluated checkpoint.
    pub trained_steps: u64,
    /// Every episode.
    pub per_episode: Vec<EvalEpisode>,
}

impl EvalReport {
    /// Summarises the episodes; `collisions` tells whether the environment labels
    /// collisions (so that `collision_rate` is a number rather than `null`). Call
    /// [`EvalReport::with_violations`] for runs with temporal goals.
    pub fn from_episodes(per_episode: Vec<EvalEpisode>, collisions: bool) -> Self {
        let n = per_episode.len().max(1) as f64;
        let mean_return = per_episode.iter().map(|e| e.ret).sum::<f64>() / n;
        let var = per_episode
            .iter()
            .map(|e| (e.ret - mean_return).powi(2))
            .sum::<f64>()
            / n;
        let succ: Vec<&EvalEpisode> = per_episode.iter().filter(|e| e.success).collect();
        Self {
            episodes: per_episode.len(),
            success_rate: succ.len() as f64 / n,
            mean_return,
            std_return: var.sqrt(),
            mean_length: per_episode.iter().map(|e| e.length as f64).sum::<f64>() / n,
            mean_success_length: (!succ.is_empty())
                .then(|| succ.iter().map(|e| e.length as f64).sum::<f64>() / succ.len() as f64),
            timeout_rate: per_episode
                .iter()
                .filter(|e| !e.success && !e.terminated)
                .count() as f64
                / n,
            collision_rate: collisions
                .then(|| per_episode.iter().filter(|e| e.collision).count() as f64 / n),
            violation_rate: None,
            mean_path_length: (!succ.is_empty())
                .then(|| succ.iter().map(|e| e.path_length).sum::<f64>() / succ.len() as f64),
            mean_time_s: None,
            map: String::new(),
            formulas: Vec::new(),
            seed: 0,
            trained_episodes: 0,
            trained_steps: 0,
            per_episode,
        }
    }

    /// The report with `violation_rate` filled from the episodes (runs with goals).
    pub fn with_violations(mut self) -> Self {
        let n = self.per_episode.len().max(1) as f64;
        self.violation_rate =
            Some(self.per_episode.iter().filter(|e| e.violation).count() as f64 / n);
        self
    }

    /// A one-line human summary.
    pub fn summary(&self) -> String {
        let violations = self
            .violation_rate
            .map_or_else(String::new, |v| format!(", violation {:.1}%", 100.0 * v));
        let collisions = self.collision_rate.map_or_else(String::new, |c| {
            format!(
                "{violations}, collision {:.1}%, timeout {:.1}%",
                100.0 * c,
                100.0 * self.timeout_rate
            )
        });
        let paths = match (self.mean_path_length, self.mean_time_s) {
            (Some(p), Some(t)) => format!(", successful paths {p:.2} m in {t:.1} s"),
            _ => String::new(),
        };
        format!(
            "{} episodes: success {:.1}%{collisions}, mean return {:.3} (± {:.3}), mean length {:.1}{paths}",
            self.episodes,
            100.0 * self.success_rate,
            self.mean_return,
            self.std_return,
            self.mean_length
        )
    }
}

/// Writes `bytes` to `path` atomically (a temporary file in the same folder, then a rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    navrl_env::render::write_atomically(path, |tmp| std::fs::write(tmp, bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip() {
        let r = EpisodeRow {
            episode: 3,
            global_step: 120,
            ret: 0.25,
            length: 40,
            success: Some(true),
            terminated: true,
            automata: vec![3, 1],
            schedules: vec![0.5],
            wall_time_s: 1.5,
        };
        let line = r.to_csv();
        assert_eq!(line, "3,120,0.25,40,1,1,3-1,0.5,1.500");
        assert_eq!(EpisodeRow::from_csv(&line, 1).unwrap(), r);
        assert!(EpisodeRow::from_csv("1,2,3", 1).is_err());
        let dir = std::env::temp_dir().join(format!("navrl-metrics-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("metrics.csv");
        write_atomic(
            &p,
            metrics_csv(&["epsilon".into()], std::slice::from_ref(&r)).as_bytes(),
        )
        .unwrap();
        let (names, rows) = read_metrics(&p, None).unwrap();
        assert_eq!((names, rows), (vec!["epsilon".to_string()], vec![r]));
        let e = EvalRow {
            episode: 10,
            global_step: 99,
            success_rate: 0.5,
            mean_return: 0.1,
            mean_length: 12.0,
        };
        let p = dir.join("evals.csv");
        write_atomic(&p, evals_csv(std::slice::from_ref(&e)).as_bytes()).unwrap();
        assert_eq!(read_evals(&p).unwrap(), vec![e]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn report_statistics() {
        let ep = |ret, length, success, terminated, collision| EvalEpisode {
            seed: 0,
            ret,
            length,
            success,
            terminated,
            collision,
            violation: terminated && !success && !collision,
            path_length: length as f64 / 10.0,
            automata: vec![],
        };
        let eps = vec![
            ep(1.0, 10, true, true, false),
            ep(0.0, 30, false, false, false),
            ep(-1.0, 5, false, true, true),
            ep(0.0, 30, false, false, false),
        ];
        let r = EvalReport::from_episodes(eps.clone(), true);
        assert_eq!(r.success_rate, 0.25);
        assert_eq!(r.mean_return, 0.0);
        assert_eq!(r.mean_length, 18.75);
        assert_eq!(r.mean_success_length, Some(10.0));
        assert_eq!(r.timeout_rate, 0.5);
        assert_eq!(r.collision_rate, Some(0.25));
        assert_eq!(r.mean_path_length, Some(1.0));
        assert_eq!(r.violation_rate, None);
        // A terminal failure without a collision is a violated goal.
        let mut with_violation = eps.clone();
        with_violation.push(ep(0.0, 7, false, true, false));
        let r = EvalReport::from_episodes(with_violation, true).with_violations();
        assert_eq!(r.violation_rate, Some(0.2));
        assert!(r.summary().contains("violation 20.0%"), "{}", r.summary());
        let r = EvalReport::from_episodes(eps[..2].to_vec(), false);
        assert_eq!(r.std_return, 0.5);
        assert_eq!(r.collision_rate, None);
    }
}
