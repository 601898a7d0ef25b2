//! Reports built from the fixture run folders and from damaged copies of them.

use navrl_report::{ReportError, ReportOptions, render_report, write_report};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
}

/// A fresh folder under the system temp dir, removed on drop.
struct TempDir(PathBuf);
impl TempDir {
    fn new() -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let p = std::env::temp_dir().join(format!(
            "navrl-report-test-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    /// A copy of a fixture run folder, with `files` left out.
    fn copy_of(name: &str, files_left_out: &[&str]) -> Self {
        let t = TempDir::new();
        for e in std::fs::read_dir(fixture(name)).unwrap() {
            let e = e.unwrap();
            let file = e.file_name().to_string_lossy().into_owned();
            if !files_left_out.contains(&file.as_str()) {
                std::fs::copy(e.path(), t.0.join(file)).unwrap();
            }
        }
        t
    }
    fn write(&self, file: &str, text: &str) {
        std::fs::write(self.0.join(file), text).unwrap();
    }
}
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The page's embedded data document.
fn data(html: &str) -> serde_json::Value {
    let start = html.find("id=\"navrl-data\">").unwrap() + "id=\"navrl-data\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

#[test]
fn two_seeds_give_per_run_curves_and_an_aggregate() {
    let r = render_report(
        &[
            fixture("sapientino-3colors-seed1"),
            fixture("sapientino-3colors-seed2"),
        ],
        &ReportOptions::default(),
    )
    .unwrap();
    assert!(r.notes.is_empty(), "{:?}", r.notes);
    let d = data(&r.html);
    assert_eq!(
        d["curves"]["axes"],
        serde_json::json!(["episode", "global_step"])
    );
    let runs = d["curves"]["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    assert_eq!(runs[0]["rows"], 1500);
    assert_eq!(runs[0]["columns"][0], "return");
    let agg = &d["curves"]["aggregate"]["episode"]["y"]["success"];
    let mean = agg["mean"].as_array().unwrap();
    // Late in training both seeds succeed nearly always; early, never.
    assert!(mean[5].as_f64().unwrap() < 0.1);
    assert!(mean[mean.len() - 5].as_f64().unwrap() > 0.9);
    assert_eq!(d["episodes"].as_array().unwrap().len(), 4);
    assert_eq!(d["runs"][0]["automata"][0]["states"], 5);
    assert!(d["runs"][0]["name"].as_str().unwrap().ends_with("seed1"));
}

#[test]
fn downsampling_caps_the_points_per_curve() {
    let opts = ReportOptions {
        max_points: 100,
        ..ReportOptions::default()
    };
    let r = render_report(&[fixture("diffdrive-nav")], &opts).unwrap();
    let d = data(&r.html);
    let run = &d["curves"]["runs"][0];
    assert_eq!(run["rows"], 800);
    assert_eq!(run["buckets"], 100);
    assert_eq!(run["y"]["return"]["lo"].as_array().unwrap().len(), 100);
    // Rows before learning starts have no loss: those buckets are null, later ones are not.
    let loss = run["y"]["critic_loss"]["mean"].as_array().unwrap();
    assert!(loss[0].is_null() && loss[99].is_number());
}

#[test]
fn missing_optional_files_omit_their_section_with_a_note() {
    let t = TempDir::copy_of(
        "sapientino-3colors-seed1",
        &["automata.json", "eval.json", "config.toml"],
    );
    let r = render_report(&[&t.0], &ReportOptions::default()).unwrap();
    let notes = r.notes.join("\n");
    assert!(notes.contains("no eval.json"), "{notes}");
    assert!(notes.contains("no config.toml"), "{notes}");
    assert!(notes.contains("no automata.json"), "{notes}");
    let d = data(&r.html);
    assert!(d["runs"][0]["eval"].is_null() && d["runs"][0]["automata"].is_null());
    assert_eq!(d["notes"].as_array().unwrap().len(), 3);

    let only_metrics = TempDir::new();
    only_metrics.write("metrics.csv", "episode,return\n1,0.5\n2,0.75\n");
    let r = render_report(&[&only_metrics.0], &ReportOptions::default()).unwrap();
    assert!(r.notes.iter().any(|n| n.contains("no episodes.json")));
    assert!(data(&r.html)["episodes"].as_array().unwrap().is_empty());
}

#[test]
fn malformed_files_are_errors_naming_the_file() {
    let cases: [(&str, &str, &str); 6] = [
        (
            "config.toml",
            "seed = = 1\n",
            "config.toml:1:8: malformed TOML",
        ),
        (
            "metrics.csv",
            "episode,return\n1,2\n2,oops\n",
            "metrics.csv:3: column `return`: `oops` is not a number",
        ),
        (
            "eval.json",
            "[1, 2]",
            "eval.json: field ``: expected a JSON object",
        ),
        (
            "eval.json",
            "{\"episodes\": 5,\n \"success_rate\": }",
            "eval.json:2:18: malformed JSON",
        ),
        ("episodes.json", "[{\"scene\": {}}]", "episodes.json:1:"),
        (
            "automata.json",
            "[{\"name\": \"g\", \"dfa\": {\"states\": 2, \"initial\": 7}}]",
            "automata.json: field `[0].dfa.initial`: state 7 out of range",
        ),
    ];
    for (file, text, want) in cases {
        let t = TempDir::copy_of("sapientino-3colors-seed1", &[]);
        t.write(file, text);
        let e = render_report(&[&t.0], &ReportOptions::default()).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(want), "{file}: got `{msg}`, want `{want}`");
        assert!(e.is_bad_input());
    }
    // A state beyond the automaton's, in an otherwise valid episode.
    let t = TempDir::copy_of("sapientino-3colors-seed1", &[]);
    t.write(
        "automata.json",
        r#"[{"name": "g", "dfa": {"states": 2, "initial": 0, "accepting": [1], "transitions": []}}]"#,
    );
    let stored: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(fixture("sapientino-3colors-seed1").join("episodes.json"))
            .unwrap(),
    )
    .unwrap();
    let (t_bad, q_bad) = stored[0]["steps"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(t, s)| (t, s["automata"][0].as_u64().unwrap()))
        .find(|&(_, q)| q >= 2)
        .unwrap();
    let msg = render_report(&[&t.0], &ReportOptions::default())
        .unwrap_err()
        .to_string();
    let want = format!(
        "episodes.json: field `[0].steps[{t_bad}].automata[0]`: state {q_bad}, but goal `g` has 2 states"
    );
    assert!(msg.contains(&want), "{msg}");
}

#[test]
fn no_runs_and_missing_folders_are_errors() {
    let none: [&Path; 0] = [];
    assert!(matches!(
        render_report(&none, &ReportOptions::default()),
        Err(ReportError::NoRuns)
    ));
    let e = render_report(&[Path::new("/no/such/run")], &ReportOptions::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "/no/such/run: not a run folder (no such directory)"
    );
}

#[test]
fn file_contents_cannot_break_out_of_the_page() {
    let t = TempDir::copy_of("diffdrive-nav", &[]);
    t.write(
        "config.toml",
        "title = \"</script><script>alert(1)</script>{{SCRIPTS}}\"\n",
    );
    let r = render_report(&[&t.0], &ReportOptions::default()).unwrap();
    assert!(!r.html.contains("<script>alert(1)"));
    assert_eq!(
        r.html.matches("</script>").count(),
        2,
        "only the page's own script elements"
    );
    let d = data(&r.html);
    assert!(
        d["runs"][0]["config"]
            .as_str()
            .unwrap()
            .contains("</script><script>alert(1)")
    );
}

#[test]
fn write_report_is_atomic_and_reports_its_size() {
    let t = TempDir::new();
    let out = t.0.join("report.html");
    let s = write_report(&[fixture("diffdrive-nav")], &out).unwrap();
    assert_eq!(s.bytes as u64, std::fs::metadata(&out).unwrap().len());
    let leftovers: Vec<_> = std::fs::read_dir(&t.0)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "no temporary file left: {leftovers:?}");
    let e = write_report(&[fixture("diffdrive-nav")], &t.0.join("no/such/dir/r.html")).unwrap_err();
    assert!(!e.is_bad_input());
}

/// The stored episodes agree with the stored automaton: every state change is an edge of the
/// graph, and the (simplified, one-atom) guard admits the step's label.
#[test]
fn fixture_episodes_follow_their_automaton() {
    let r = render_report(
        &[
            fixture("sapientino-3colors-seed1"),
            fixture("sapientino-3colors-seed2"),
        ],
        &ReportOptions::default(),
    )
    .unwrap();
    let d = data(&r.html);
    for ep in d["episodes"].as_array().unwrap() {
        let auto = &d["runs"][ep["run"].as_u64().unwrap() as usize]["automata"][0];
        let edges = auto["edges"].as_array().unwrap();
        let props: Vec<&str> = ep["propositions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p.as_str().unwrap())
            .collect();
        let states: Vec<u64> = ep["automata"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s[0].as_u64().unwrap())
            .collect();
        assert_eq!(states[0], auto["initial"].as_u64().unwrap());
        for t in 1..states.len() {
            let label: Vec<&str> = ep["labels"][t]
                .as_array()
                .unwrap()
                .iter()
                .map(|k| props[k.as_u64().unwrap() as usize])
                .collect();
            let edge = edges
                .iter()
                .find(|e| e["from"] == states[t - 1] && e["to"] == states[t])
                .unwrap_or_else(|| panic!("step {t}: no edge {} -> {}", states[t - 1], states[t]));
            let guard = edge["guard"].as_str().unwrap();
            let admits = match label.first() {
                _ if guard == "true" => true,
                None => guard.starts_with('!'),
                Some(l) if guard.starts_with('!') => {
                    !guard.split(" & ").any(|g| g == format!("!{l}"))
                }
                Some(l) => guard.split(" | ").any(|g| g == *l),
            };
            assert!(admits, "step {t}: guard `{guard}` does not admit {label:?}");
        }
        assert!(
            auto["accepting"]
                .as_array()
                .unwrap()
                .contains(&serde_json::json!(states[states.len() - 1]))
        );
    }
}

#[test]
fn mission_scenes_carry_their_places_and_the_state_palette() {
    let r = render_report(&[fixture("diffdrive-mission")], &ReportOptions::default()).unwrap();
    assert!(r.notes.is_empty(), "{:?}", r.notes);
    let d = data(&r.html);
    let eps = d["episodes"].as_array().unwrap();
    assert_eq!(eps.len(), 2);
    let regions = eps[0]["scene"]["regions"].as_array().unwrap();
    let names: Vec<&str> = regions
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["kitchen", "charger", "hazard"]);
    // A polygon, then discs, in the colours of `navrl render` (the hazard red).
    assert_eq!(regions[0]["points"].as_array().unwrap().len(), 4);
    assert_eq!(regions[1]["circle"], serde_json::json!([4.3, 3.3, 0.3]));
    assert_eq!(regions[0]["color"], "#3caa5a");
    assert_eq!(regions[2]["color"], "#e13c32");
    assert_eq!(eps[0]["state_colors"][0], "#1e64dc");
    assert_eq!(eps[0]["success"], true);
    assert_eq!(eps[1]["success"], false);
    // Runs without places or automata (older files) get neither.
    let r = render_report(&[fixture("diffdrive-nav")], &ReportOptions::default()).unwrap();
    let d = data(&r.html);
    let ep = &d["episodes"][0];
    assert!(ep["scene"].get("regions").is_none() && ep.get("state_colors").is_none());
}
