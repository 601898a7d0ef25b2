//! Assembling the page: one HTML file with the styles, the scripts and the data inlined.
//!
//! The data travels as one JSON document in a `<script type="application/json">` element
//! (parsed once with `JSON.parse`, which is faster than evaluating a JS literal of the same
//! size). Every `<` in it is written `\u003c`, so no string in a run folder can close the
//! element; the page sets text with `textContent` only, never `innerHTML` with data.

use crate::ReportOptions;
use crate::curves::{self, RunCurves};
use crate::episodes;
use crate::run::Run;
use serde_json::{Value, json};

const TEMPLATE: &str = include_str!("../assets/template.html");
const CSS: &str = include_str!("../assets/report.css");
/// The scripts, in load order: helpers, charts, automaton graph, replay player, page wiring.
const SCRIPTS: [&str; 5] = [
    include_str!("../assets/util.js"),
    include_str!("../assets/charts.js"),
    include_str!("../assets/automaton.js"),
    include_str!("../assets/replay.js"),
    include_str!("../assets/main.js"),
];

fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The page's data document.
pub(crate) fn data(runs: &[Run], options: &ReportOptions, notes: &mut Vec<String>) -> Value {
    let curves = curves_of(
        runs.iter()
            .filter_map(|r| r.metrics.as_ref().map(|m| (r, m))),
        options,
    );
    let eval_curves = curves_of(
        runs.iter().filter_map(|r| r.evals.as_ref().map(|m| (r, m))),
        options,
    );
    let mut eps = Vec::new();
    for (r, run) in runs.iter().enumerate() {
        if let Some(list) = &run.episodes {
            if list.len() > options.max_episodes {
                notes.push(format!(
                    "{}: {} episodes recorded, the first {} are shown",
                    run.name,
                    list.len(),
                    options.max_episodes
                ));
            }
            for (i, ep) in list.iter().take(options.max_episodes).enumerate() {
                eps.push(episodes::pack(ep, r, i));
            }
        }
    }
    let run_info: Vec<Value> = runs
        .iter()
        .map(|r| {
            json!({
                "name": r.name,
                "dir": r.dir.display().to_string(),
                "config": r.config,
                "eval": r.eval,
                "automata": r.automata,
                "rows": r.metrics.as_ref().map(|m| m.rows),
                "episodes": r.episodes.as_ref().map(Vec::len),
                "notes": r.notes,
            })
        })
        .collect();
    json!({
        "title": options.title.clone().unwrap_or_else(|| default_title(runs)),
        "generator": concat!("navrl-report ", env!("CARGO_PKG_VERSION")),
        "runs": run_info,
        "curves": curves,
        "evalCurves": eval_curves,
        "episodes": eps,
        "notes": notes,
    })
}

/// The curves of one kind of table (`metrics.csv` or `evals.csv`) over the runs that have it.
fn curves_of<'a>(
    tables: impl Iterator<Item = (&'a Run, &'a crate::csv::Table)>,
    options: &ReportOptions,
) -> Value {
    let with_rows: Vec<RunCurves<'_>> = tables
        .map(|(r, t)| RunCurves::new(&r.name, t))
        .filter(|c| c.rows > 0)
        .collect();
    if with_rows.is_empty() {
        return Value::Null;
    }
    let mut axes: Vec<&str> = Vec::new();
    for c in &with_rows {
        for (a, _) in &c.axes {
            if !axes.contains(a) {
                axes.push(a);
            }
        }
    }
    let series: Vec<Value> = with_rows
        .iter()
        .map(|c| curves::run_series(c, options.max_points))
        .collect();
    let aggregate = if with_rows.len() > 1 {
        curves::aggregate(&with_rows, options.max_points.min(2000))
    } else {
        Value::Null
    };
    json!({ "axes": axes, "runs": series, "aggregate": aggregate })
}

fn default_title(runs: &[Run]) -> String {
    match runs {
        [one] => format!("navrl report: {}", one.name),
        _ => format!("navrl report: {} runs", runs.len()),
    }
}

/// The whole page.
pub(crate) fn html(data: &Value) -> String {
    let json = data.to_string().replace('<', "\\u003c");
    let title = escape_html(data["title"].as_str().unwrap_or("navrl report"));
    let mut scripts = String::new();
    for s in SCRIPTS {
        scripts.push_str(s);
        scripts.push('\n');
    }
    // Assets are ours, but make sure none can end its own element early.
    debug_assert!(!scripts.contains("</script"));
    debug_assert!(!CSS.contains("</style"));
    fill(
        TEMPLATE,
        &[
            ("TITLE", &title),
            ("CSS", CSS),
            ("DATA", &json),
            ("SCRIPTS", &scripts),
        ],
    )
}

/// Replaces `{{KEY}}` in the template in one pass, so a value that happens to contain a
/// placeholder is never substituted again.
fn fill(template: &str, values: &[(&str, &str)]) -> String {
    let extra: usize = values.iter().map(|(_, v)| v.len()).sum();
    let mut out = String::with_capacity(template.len() + extra);
    let mut rest = template;
    while let Some(i) = rest.find("{{") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 2..];
        let hit = after.find("}}").and_then(|j| {
            values
                .iter()
                .find(|(k, _)| *k == &after[..j])
                .map(|(_, v)| (j, v))
        });
        if let Some((j, v)) = hit {
            out.push_str(v);
            rest = &after[j + 2..];
        } else {
            out.push_str("{{");
            rest = after;
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fill_is_one_pass() {
        assert_eq!(
            fill("a{{X}}b{{Y}}c{{Z}}", &[("X", "{{Y}}"), ("Y", "1")]),
            "a{{Y}}b1c{{Z}}"
        );
    }
}
