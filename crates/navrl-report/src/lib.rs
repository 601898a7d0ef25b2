//! # navrl-report: one offline HTML page per set of runs
//!
//! Turns one or more run folders into a single self-contained `report.html`: the scripts, the
//! styles and the data are inlined, so the page opens from disk with no network, can be mailed
//! or archived, and renders the same in ten years. It shows, per section:
//!
//! | section | from | when the file is missing |
//! |---|---|---|
//! | learning curves: every numeric column against episode (and `global_step`), smoothed, with a min/max envelope, or mean ± sd across runs | `metrics.csv` | omitted, with a note |
//! | greedy evaluations during training, same controls | `evals.csv` | omitted |
//! | evaluation table (scalars, nested objects flattened, arrays of objects as sub-tables) | `eval.json` | omitted, with a note |
//! | episode replay: map, robot, trail, beeps or laser beams, target, play/pause/step/scrub/speed | `episodes.json` | omitted, with a note |
//! | automaton graph per temporal goal, current state highlighted as the replay runs | `automata.json` | states shown as numbers |
//! | the resolved configuration, verbatim and collapsible | `config.toml` | omitted, with a note |
//!
//! A missing file never fails a report; a malformed one is a [`ReportError`] naming the file
//! and the line, column or field (`episodes.json: field [0].steps[17].automata[0]: ...`).
//!
//! ```
//! # let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sapientino-3colors-seed1");
//! # let out_dir = std::env::temp_dir().join(format!("navrl-report-doc-{}", std::process::id()));
//! # std::fs::create_dir_all(&out_dir).unwrap();
//! let out = out_dir.join("report.html");
//! let summary = navrl_report::write_report(&[&dir], &out)?;
//! assert!(summary.bytes > 10_000);
//! assert!(std::fs::read_to_string(&out)?.contains("<script type=\"application/json\" id=\"navrl-data\">"));
//! # std::fs::remove_dir_all(&out_dir).unwrap();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## The run folder formats
//! - **`config.toml`**: any TOML; checked to parse, shown verbatim.
//! - **`metrics.csv`**: a header line, then one row per training episode. Every column whose
//!   first non-empty cell is a number (or `true`/`false`) is plotted; empty cells are missing
//!   values (a `loss` before learning starts). `episode` and `global_step`, when present, are
//!   x axes (`episode` defaults to the row number); `return`, `length`, `success` (plotted as
//!   the success rate), `loss`, `epsilon`, `lr` come first, other columns after in file
//!   order. See [`csv`] for the exact rules.
//! - **`evals.csv`** (optional): the periodic greedy evaluations, read like `metrics.csv`
//!   (the runner writes `episode,global_step,success_rate,mean_return,mean_length`).
//!   Columns of dash-joined integers (the runner's `automata`, one state per goal: `0-2`)
//!   become one numeric column per goal, `automata[0]`, `automata[1]`.
//! - **`eval.json`**: a JSON object, rendered generically: scalar fields (e.g. `episodes`,
//!   `success_rate`, `mean_return`, `mean_length`) as rows, nested objects flattened to dotted
//!   names, arrays of objects (per-map results, per-episode outcomes) as their own tables, one
//!   column per run. Integers beyond 2^53 (64-bit seeds) are shown exactly.
//! - **`episodes.json`**: a JSON array of [`navrl_env::replay::EpisodeReplay`] (checks in
//!   [`episodes`]). Poses are drawn with the heading counter-clockwise *on
//!   screen* in both conventions: with `y_down` (Sapientino, `y -= v·sin θ`) heading π/2
//!   points up, as it does with y up. Laser beams are `(angle from the heading, range)`.
//! - **`automata.json`** (optional): a JSON array, one `{ "name", "formula", "dfa" }` per
//!   temporal goal in the order of `ReplayStep::automata`; `dfa` is navrl-logic's JSON export
//!   (forms accepted in [`automata`]).
//!
//! ## Large runs
//! Curves are downsampled in Rust to per-bucket min/mean/max ([`ReportOptions::max_points`]
//! buckets, full resolution below that); the page re-buckets to its pixel width and again on
//! zoom. A 1,000,000-step run (50,000 episodes) gives a page of about 1 MB that Chromium
//! loads in well under a second (`bench-notes/report.md`). Replays are capped at
//! [`ReportOptions::max_episodes`] per run.
//!
//! ## Limits
//! The automaton graph uses a layered layout (breadth-first depth from the initial state);
//! it stays readable up to a few dozen states. Beyond, the drawing still works but
//! edges cross.
#![deny(missing_docs)]

pub mod automata;
pub mod csv;
mod curves;
pub mod episodes;
mod error;
pub mod guard;
mod json;
mod page;
mod run;

pub use error::ReportError;

use std::io::Write;
use std::path::{Path, PathBuf};

/// What a report shows and how much data it embeds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReportOptions {
    /// The page title; `None` derives it from the run names.
    pub title: Option<String>,
    /// Buckets per curve and run (default 4000): runs with fewer episodes keep every row.
    pub max_points: usize,
    /// Episodes replayed per run (default 20); the rest are counted in a note.
    pub max_episodes: usize,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            title: None,
            max_points: 4000,
            max_episodes: 20,
        }
    }
}

/// A rendered page and what was left out of it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Report {
    /// The HTML document.
    pub html: String,
    /// Sections omitted or cut, one sentence each (also shown in the page).
    pub notes: Vec<String>,
}

/// What [`write_report`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReportSummary {
    /// The file written.
    pub path: PathBuf,
    /// Its size in bytes.
    pub bytes: usize,
    /// Sections omitted or cut, one sentence each.
    pub notes: Vec<String>,
}

/// Builds the page for `run_dirs` (one or more run folders) without writing it.
pub fn render_report<P: AsRef<Path>>(
    run_dirs: &[P],
    options: &ReportOptions,
) -> Result<Report, ReportError> {
    if run_dirs.is_empty() {
        return Err(ReportError::NoRuns);
    }
    let mut runs = run_dirs
        .iter()
        .map(|d| run::load(d.as_ref()))
        .collect::<Result<Vec<_>, _>>()?;
    run::name_runs(&mut runs);
    let mut notes: Vec<String> = Vec::new();
    for r in &runs {
        for n in &r.notes {
            notes.push(if runs.len() > 1 {
                format!("{}: {n}", r.name)
            } else {
                n.clone()
            });
        }
    }
    let data = page::data(&runs, options, &mut notes);
    Ok(Report {
        html: page::html(&data),
        notes,
    })
}

/// Writes `report.html` for `run_dirs` to `out` with default [`ReportOptions`], atomically
/// (a temporary file beside `out`, then a rename).
pub fn write_report<P: AsRef<Path>>(
    run_dirs: &[P],
    out: &Path,
) -> Result<ReportSummary, ReportError> {
    write_report_with(run_dirs, out, &ReportOptions::default())
}

/// [`write_report`] with explicit options.
pub fn write_report_with<P: AsRef<Path>>(
    run_dirs: &[P],
    out: &Path,
    options: &ReportOptions,
) -> Result<ReportSummary, ReportError> {
    let report = render_report(run_dirs, options)?;
    write_atomic(out, report.html.as_bytes())?;
    Ok(ReportSummary {
        path: out.to_path_buf(),
        bytes: report.html.len(),
        notes: report.notes,
    })
}

/// Writes `bytes` to a temporary file in `out`'s folder, then renames it onto `out`.
fn write_atomic(out: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let file = out.file_name().map_or_else(
        || "report.html".into(),
        |f| f.to_string_lossy().into_owned(),
    );
    let tmp = dir.join(format!(".{file}.tmp-{}", std::process::id()));
    let result = std::fs::File::create(&tmp)
        .and_then(|mut f| {
            f.write_all(bytes)?;
            f.sync_all()
        })
        .and_then(|()| std::fs::rename(&tmp, out));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(ReportError::io(out, e));
    }
    Ok(())
}
