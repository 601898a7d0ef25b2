//! Learning curves: the numeric columns of each run's `metrics.csv`, downsampled for drawing,
//! and their mean ± standard deviation across runs.
//!
//! **Downsampling** is per-bucket min/mean/max (the "M4"/envelope family rather than LTTB:
//! LTTB keeps one real point per bucket and hides the spread of noisy RL returns, which the
//! envelope shows). A run of `n` rows is cut into `b = min(n, max_points)` buckets of
//! consecutive rows; each bucket gives the mean of every x axis and the min, mean and max of
//! every y column over its finite values. With `n <= max_points` every row is its own bucket,
//! so zooming in the page shows full resolution; beyond, the page re-buckets what it was
//! given. Cost O(rows × columns), one pass.
//!
//! **Across runs** (several folders), each x axis gets a common grid of `b` buckets over the
//! union of the runs' ranges. Each run is averaged per bucket, gaps inside the run's own range
//! are filled by linear interpolation (a step grid finer than the episodes leaves some empty),
//! and the runs present at a bucket give the mean and the sample standard deviation. Outside a
//! run's range it is simply absent (the count of runs per bucket is kept). Limits: runs whose
//! x ranges do not overlap give bands of one run; a column missing from a run is averaged over
//! the runs that have it.

use crate::csv::{Column, Table};
use crate::json::num;
use serde_json::{Map, Value, json};

/// The columns that can serve as the x axis, in preference order. `episode` is synthesised
/// (1, 2, ...) when the file lacks it.
pub const AXES: [&str; 2] = ["episode", "global_step"];

/// The y columns in the order the page shows them: well-known ones first, the rest in file
/// order.
const PREFERRED: [&str; 13] = [
    "return",
    "length",
    "success",
    "success_rate",
    "mean_return",
    "mean_length",
    "loss",
    "epsilon",
    "lr",
    "automata",
    "automaton_state",
    "wall_time",
    "wall_time_s",
];

/// One run's metrics, ready to bucket.
pub(crate) struct RunCurves<'a> {
    pub name: &'a str,
    pub axes: Vec<(&'static str, Vec<f64>)>,
    pub ys: Vec<(&'a str, &'a [f64])>,
    pub rows: usize,
}

impl<'a> RunCurves<'a> {
    pub fn new(name: &'a str, table: &'a Table) -> Self {
        let mut axes = Vec::new();
        for a in AXES {
            if let Some(v) = table.numeric(a) {
                axes.push((a, v.to_vec()));
            } else if a == "episode" {
                axes.push((a, (1..=table.rows).map(|i| i as f64).collect()));
            }
        }
        let mut ys: Vec<(&str, &[f64])> = table
            .names
            .iter()
            .zip(&table.columns)
            .filter(|(n, _)| !AXES.contains(&n.as_str()))
            .filter_map(|(n, c)| match c {
                // A column without a single number (the automaton state of a run without
                // goals) would be an empty chart.
                Column::Numeric(v) if v.iter().any(|x| x.is_finite()) => {
                    Some((n.as_str(), v.as_slice()))
                }
                Column::Numeric(_) | Column::Text(_) => None,
            })
            .collect();
        ys.sort_by_key(|(n, _)| {
            PREFERRED
                .iter()
                .position(|p| p == n)
                .unwrap_or(PREFERRED.len())
        });
        RunCurves {
            name,
            axes,
            ys,
            rows: table.rows,
        }
    }
}

/// Min, mean and max of the finite values of a slice.
fn stats(v: &[f64]) -> Option<(f64, f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut sum = 0.0;
    let mut n = 0usize;
    for &x in v {
        if x.is_finite() {
            lo = lo.min(x);
            hi = hi.max(x);
            sum += x;
            n += 1;
        }
    }
    (n > 0).then(|| (lo, sum / n as f64, hi))
}

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, num)
}

/// Bucket boundaries: `b` buckets of consecutive rows over `n` rows.
fn bounds(n: usize, b: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..b).map(move |k| (k * n / b, (k + 1) * n / b))
}

/// One run downsampled to at most `max_points` buckets, as the page's JSON.
pub(crate) fn run_series(run: &RunCurves<'_>, max_points: usize) -> Value {
    let n = run.rows;
    let b = n.min(max_points.max(1));
    let mut x = Map::new();
    for (a, v) in &run.axes {
        let xs: Vec<Value> = bounds(n, b)
            .map(|(s, e)| opt(stats(&v[s..e]).map(|t| t.1)))
            .collect();
        x.insert((*a).to_string(), Value::Array(xs));
    }
    let mut y = Map::new();
    for (name, v) in &run.ys {
        let mut lo = Vec::with_capacity(b);
        let mut mean = Vec::with_capacity(b);
        let mut hi = Vec::with_capacity(b);
        for (s, e) in bounds(n, b) {
            let st = stats(&v[s..e]);
            lo.push(opt(st.map(|t| t.0)));
            mean.push(opt(st.map(|t| t.1)));
            hi.push(opt(st.map(|t| t.2)));
        }
        // With one row per bucket the envelope is the line itself: send it once.
        let entry = if b == n {
            json!({ "mean": mean })
        } else {
            json!({ "lo": lo, "mean": mean, "hi": hi })
        };
        y.insert((*name).to_string(), entry);
    }
    let columns: Vec<&str> = run.ys.iter().map(|(n, _)| *n).collect();
    json!({ "name": run.name, "rows": n, "buckets": b, "columns": columns, "x": x, "y": y })
}

/// Per-bucket means of `ys` over a grid of `b` buckets on `[x0, x1]`, gaps inside the run's
/// range filled by linear interpolation, `None` outside it.
fn gridded(xs: &[f64], ys: &[f64], x0: f64, x1: f64, b: usize) -> Vec<Option<f64>> {
    let mut sum = vec![0.0; b];
    let mut cnt = vec![0usize; b];
    let width = (x1 - x0).max(f64::MIN_POSITIVE);
    for (&x, &y) in xs.iter().zip(ys) {
        if x.is_finite() && y.is_finite() {
            let k = (((x - x0) / width) * b as f64)
                .floor()
                .clamp(0.0, (b - 1) as f64) as usize;
            sum[k] += y;
            cnt[k] += 1;
        }
    }
    let mut out: Vec<Option<f64>> = (0..b)
        .map(|k| (cnt[k] > 0).then(|| sum[k] / cnt[k] as f64))
        .collect();
    // The loop proper of gap filling: linear interpolation between known neighbours.
    let known: Vec<usize> = (0..b).filter(|&k| out[k].is_some()).collect();
    for w in known.windows(2) {
        let (i, j) = (w[0], w[1]);
        if j > i + 1 {
            let (a, c) = (out[i].unwrap_or(0.0), out[j].unwrap_or(0.0));
            for (k, slot) in out.iter_mut().enumerate().take(j).skip(i + 1) {
                let t = (k - i) as f64 / (j - i) as f64;
                *slot = Some(a + (c - a) * t);
            }
        }
    }
    out
}

/// Mean ± sample standard deviation across runs on a common grid per axis (only for two or
/// more runs).
pub(crate) fn aggregate(runs: &[RunCurves<'_>], max_points: usize) -> Value {
    let mut out = Map::new();
    let max_rows = runs.iter().map(|r| r.rows).max().unwrap_or(0);
    let b = max_rows.min(max_points.max(1)).max(1);
    for axis in AXES {
        let with_axis: Vec<(&RunCurves<'_>, &[f64])> = runs
            .iter()
            .filter_map(|r| {
                r.axes
                    .iter()
                    .find(|(a, _)| *a == axis)
                    .map(|(_, v)| (r, v.as_slice()))
            })
            .collect();
        if with_axis.len() < 2 {
            continue;
        }
        let finite = with_axis
            .iter()
            .flat_map(|(_, v)| v.iter().copied())
            .filter(|x| x.is_finite());
        let (x0, x1) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), x| {
            (a.min(x), c.max(x))
        });
        if !x0.is_finite() {
            continue;
        }
        let width = (x1 - x0) / b as f64;
        let xs: Vec<Value> = (0..b).map(|k| num(x0 + width * (k as f64 + 0.5))).collect();
        // Every y column any run has, in the first run's order then the others'.
        let mut names: Vec<&str> = Vec::new();
        for (r, _) in &with_axis {
            for (n, _) in &r.ys {
                if !names.contains(n) {
                    names.push(n);
                }
            }
        }
        let mut cols = Map::new();
        for name in names {
            let grids: Vec<Vec<Option<f64>>> = with_axis
                .iter()
                .filter_map(|(r, xv)| {
                    r.ys.iter()
                        .find(|(n, _)| *n == name)
                        .map(|(_, yv)| gridded(xv, yv, x0, x1, b))
                })
                .collect();
            let (mut mean, mut lo, mut hi, mut count) = (vec![], vec![], vec![], vec![]);
            for k in 0..b {
                let vals: Vec<f64> = grids.iter().filter_map(|g| g[k]).collect();
                let n = vals.len();
                count.push(Value::from(n));
                if n == 0 {
                    mean.push(Value::Null);
                    lo.push(Value::Null);
                    hi.push(Value::Null);
                    continue;
                }
                let m = vals.iter().sum::<f64>() / n as f64;
                let sd = if n > 1 {
                    (vals.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1) as f64).sqrt()
                } else {
                    0.0
                };
                mean.push(num(m));
                lo.push(num(m - sd));
                hi.push(num(m + sd));
            }
            cols.insert(
                name.to_string(),
                json!({ "mean": mean, "lo": lo, "hi": hi, "runs": count }),
            );
        }
        out.insert(axis.to_string(), json!({ "x": xs, "y": cols }));
    }
    Value::Object(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::csv::parse;
    use std::path::Path;

    fn table(s: &str) -> Table {
        parse(s, Path::new("m.csv")).unwrap()
    }

    #[test]
    fn small_runs_keep_every_row() {
        let t = table("episode,return\n1,1\n2,5\n3,3\n");
        let r = RunCurves::new("a", &t);
        let v = run_series(&r, 100);
        assert_eq!(v["x"]["episode"], json!([1, 2, 3]));
        assert_eq!(v["y"]["return"]["mean"], json!([1, 5, 3]));
        assert!(v["y"]["return"].get("lo").is_none());
    }

    #[test]
    fn buckets_give_the_envelope() {
        let t = table("return,loss\n1,\n5,\n3,2\n7,4\n");
        let r = RunCurves::new("a", &t);
        let v = run_series(&r, 2);
        assert_eq!(v["x"]["episode"], json!([1.5, 3.5]));
        assert_eq!(
            v["y"]["return"],
            json!({"lo": [1, 3], "mean": [3, 5], "hi": [5, 7]})
        );
        assert_eq!(v["y"]["loss"]["mean"], json!([null, 3]));
    }

    #[test]
    fn well_known_columns_come_first() {
        let t = table("episode,zeta,success,return,automata\n1,0,1,2,\n2,0,1,2,\n");
        let r = RunCurves::new("a", &t);
        let names: Vec<&str> = r.ys.iter().map(|(n, _)| *n).collect();
        // An all-empty column (no goals, no automaton state) gets no chart.
        assert_eq!(names, ["return", "success", "zeta"]);
    }

    #[test]
    fn aggregate_is_mean_and_sample_sd_with_interpolated_gaps() {
        let a = table("global_step,return\n0,0\n10,10\n");
        let b = table("global_step,return\n0,2\n5,7\n10,12\n");
        let runs = [RunCurves::new("a", &a), RunCurves::new("b", &b)];
        let v = aggregate(&runs, 3);
        let s = &v["global_step"]["y"]["return"];
        // Grid of 3 over [0, 10]: run a = [0, 5 (interpolated), 10], run b = [2, 7, 12].
        assert_eq!(s["mean"], json!([1, 6, 11]));
        let sd = 2f64.sqrt();
        assert_eq!(s["lo"][0].as_f64().unwrap(), crate::json::round(1.0 - sd));
        assert_eq!(s["runs"], json!([2, 2, 2]));
    }
}
