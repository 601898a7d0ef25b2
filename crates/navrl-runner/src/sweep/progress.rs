//! The sweep-level progress bar: trials done / running / failed and the best metric so far,
//! shared by the backends (the trials themselves draw nothing). Each trial's end is printed
//! as one line with its wall time from start to end as this process saw it (with Ray:
//! from Tune's start of the trial, so actor start-up and result reporting included).

use super::results::Metric;
use crate::metrics::EvalRow;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::Mutex;

/// How a trial ended in this run of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Trained and evaluated.
    Finished,
    /// Stopped early by the scheduler.
    Stopped,
    /// Interrupted (Ctrl-C): resumable.
    Interrupted,
    /// Failed, with the error.
    Failed(String),
}

#[derive(Debug, Default)]
struct Counts {
    done: usize,
    running: usize,
    failed: usize,
    stopped: usize,
    best: Option<(f64, String)>,
    /// When each running trial started (for the seconds shown when it ends).
    started: Vec<(String, std::time::Instant)>,
}

/// The sweep's progress bar (thread-safe).
#[derive(Debug)]
pub struct Progress {
    bar: ProgressBar,
    metric: Metric,
    total: usize,
    counts: Mutex<Counts>,
}

impl Progress {
    /// A bar over `total` trials of which `done` are already done (skipped).
    pub fn new(total: usize, done: usize, metric: Metric) -> Self {
        use std::io::IsTerminal;
        let target = if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(total as u64), target);
        if let Ok(style) =
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} trials {msg}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_position(done as u64);
        let p = Self {
            bar,
            metric,
            total,
            counts: Mutex::new(Counts {
                done,
                ..Counts::default()
            }),
        };
        p.redraw(&p.lock());
        p
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Counts> {
        self.counts
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn redraw(&self, c: &Counts) {
        let best = c.best.as_ref().map_or_else(String::new, |(v, n)| {
            format!(", best {} {v:.3} ({n})", self.metric.name())
        });
        let stopped = if c.stopped > 0 {
            format!(", {} stopped", c.stopped)
        } else {
            String::new()
        };
        self.bar.set_message(format!(
            "({} running, {} failed{stopped}){best}",
            c.running, c.failed
        ));
        self.bar
            .set_position((c.done + c.failed + c.stopped) as u64);
    }

    fn offer(&self, c: &mut Counts, value: f64, trial: &str) {
        if c.best
            .as_ref()
            .is_none_or(|(b, _)| self.metric.better(value, *b))
        {
            c.best = Some((value, trial.to_string()));
        }
    }

    /// The metric it shows.
    pub fn metric(&self) -> Metric {
        self.metric
    }

    /// Prints a line above the bar.
    pub fn println(&self, line: &str) {
        if self.bar.is_hidden() {
            eprintln!("{line}");
        } else {
            self.bar.println(line);
        }
    }

    /// A trial started.
    pub fn started(&self, trial: &str) {
        let mut c = self.lock();
        c.running += 1;
        c.started
            .push((trial.to_string(), std::time::Instant::now()));
        self.redraw(&c);
    }

    /// A trial ran a periodic evaluation.
    pub fn evaluated(&self, trial: &str, row: &EvalRow) {
        let mut c = self.lock();
        self.offer(&mut c, self.metric.of_row(row), trial);
        self.redraw(&c);
    }

    /// A trial ended; `value` is its final evaluation's metric, when it has one.
    pub fn ended(&self, trial: &str, outcome: &Outcome, value: Option<f64>) {
        let mut c = self.lock();
        c.running = c.running.saturating_sub(1);
        let secs = c
            .started
            .iter()
            .position(|(n, _)| n == trial)
            .map_or_else(String::new, |i| {
                format!(
                    " ({:.2} s)",
                    c.started.swap_remove(i).1.elapsed().as_secs_f64()
                )
            });
        let line = match outcome {
            Outcome::Finished => {
                c.done += 1;
                if let Some(v) = value {
                    self.offer(&mut c, v, trial);
                }
                format!(
                    "finished {trial}: {} {}",
                    self.metric.name(),
                    value.map_or_else(|| "?".into(), |v| format!("{v:.3}"))
                )
            }
            Outcome::Stopped => {
                c.stopped += 1;
                format!("stopped early {trial}")
            }
            Outcome::Interrupted => format!("interrupted {trial} (rerun the sweep to resume it)"),
            Outcome::Failed(e) => {
                c.failed += 1;
                format!("FAILED {trial}: {e}")
            }
        };
        let n = c.done + c.failed + c.stopped;
        self.redraw(&c);
        drop(c);
        self.println(&format!("[{n}/{}] {line}{secs}", self.total));
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
