//! End-to-end tests of `navrl sweep` (local backend; the Ray backend's test is
//! `python/tests/test_sweep_ray.py`, which needs a Ray installation).

mod common;
use common::*;
use std::path::{Path, PathBuf};

/// A small sweep over the embedded Q-learning task: 2 learning rates x 2 seeds, 120 episodes.
fn small_sweep(dir: &Path) -> PathBuf {
    let base = navrl_base();
    std::fs::write(dir.join("base.toml"), base).unwrap();
    let s = dir.join("lr.toml");
    std::fs::write(
        &s,
        "config = \"base.toml\"\nseeds = [1, 2]\n[set]\n\"training.episodes\" = 120\n\
         \"training.eval_every\" = 40\n\"training.checkpoint_every\" = 20\n\
         [grid]\n\"agent.qlearning.learning_rate\" = [0.1, 0.5]\n\
         [labels]\n\"agent.qlearning.learning_rate\" = \"lr\"\n",
    )
    .unwrap();
    s
}

fn navrl_base() -> String {
    std::fs::read_to_string(repo().join("configs/default.toml")).unwrap()
}

const NAMES: [&str; 4] = [
    "lr=0.1,seed=1",
    "lr=0.1,seed=2",
    "lr=0.5,seed=1",
    "lr=0.5,seed=2",
];

/// A file with the `wall_time_s` column (the last of `metrics.csv` and `sweep.csv`) cut.
fn without_wall_time(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = text.lines().next().unwrap_or_default();
    let col = header.split(',').position(|c| c == "wall_time_s");
    text.lines()
        .map(|l| match col {
            Some(c) => {
                let mut f: Vec<&str> = l.split(',').collect();
                if f.len() > c {
                    f.remove(c);
                }
                f.join(",")
            }
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The files of a trial that must not depend on how it was run.
fn trial_files(out: &Path, name: &str) -> Vec<String> {
    let d = out.join(name);
    vec![
        without_wall_time(&d.join("metrics.csv")),
        std::fs::read_to_string(d.join("evals.csv")).unwrap(),
        std::fs::read_to_string(d.join("eval.json")).unwrap(),
    ]
}

/// `sweep.csv` without wall times, with the trial names' quoting kept.
fn sweep_table(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    text.lines()
        .map(|l| {
            let (name, rest) = if let Some(r) = l.strip_prefix('"') {
                let (n, r) = r.split_once("\",").unwrap();
                (n.to_string(), r)
            } else {
                let (n, r) = l.split_once(',').unwrap();
                (n.to_string(), r)
            };
            let mut f: Vec<&str> = rest.split(',').collect();
            f.pop();
            format!("{name}|{}", f.join(","))
        })
        .collect()
}

#[test]
fn dry_run_lists_the_trials_in_order() {
    let d = tmp("sweep-dry");
    let s = small_sweep(&d);
    let out = d.join("out");
    let o = run(&["sweep", p(&s), "--out", p(&out), "--dry-run"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    let listed: Vec<&str> = stdout
        .lines()
        .take(4)
        .filter_map(|l| l.rsplit('/').next())
        .collect();
    assert_eq!(listed, NAMES, "{t}");
    assert!(t.contains("4 trials (2 grid points x 2 seeds)"), "{t}");
    assert!(!out.exists(), "a dry run writes nothing");
}

#[test]
fn sweep_runs_resumes_and_jobs_do_not_change_results() {
    let d = tmp("sweep-run");
    let s = small_sweep(&d);
    // --jobs 1, run whole.
    let one = d.join("one");
    let o = run(&["sweep", p(&s), "--out", p(&one), "--jobs", "1"]);
    assert!(o.status.success(), "{}", text(&o));
    for n in NAMES {
        let dir = one.join(n);
        assert!(
            dir.join("eval.json").is_file() && dir.join("checkpoint").is_dir(),
            "{n}"
        );
    }
    for f in ["sweep.csv", "summary.md", "report.html"] {
        assert!(one.join(f).is_file(), "{f}");
    }
    let table = sweep_table(&one);
    assert_eq!(table.len(), 5);
    assert!(table[0].starts_with("trial|agent.qlearning.learning_rate,seed,status,episodes"));
    assert!(
        table[1].starts_with("lr=0.1,seed=1|0.1,1,finished,120,"),
        "{}",
        table[1]
    );
    let summary = std::fs::read_to_string(one.join("summary.md")).unwrap();
    assert!(
        summary.contains("| 1 | 0.") && summary.contains("2/2"),
        "{summary}"
    );

    // A trial is an ordinary run folder: `navrl eval` loads it.
    let o = run(&[
        "eval",
        p(&one.join(NAMES[0])),
        "--episodes",
        "3",
        "--out",
        p(&d.join("e.json")),
    ]);
    assert!(o.status.success(), "{}", text(&o));

    // --jobs 2 gives the same trials.
    let two = d.join("two");
    let o = run(&["sweep", p(&s), "--out", p(&two), "--jobs", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(sweep_table(&two), table);
    for n in NAMES {
        assert_eq!(trial_files(&two, n), trial_files(&one, n), "{n}");
    }

    // Interrupted after 50 episodes in every trial, then rerun: resumed to the same results.
    let cut = d.join("cut");
    let o = run(&[
        "sweep",
        p(&s),
        "--out",
        p(&cut),
        "--jobs",
        "2",
        "--stop-after",
        "50",
    ]);
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    let csv = std::fs::read_to_string(cut.join("sweep.csv")).unwrap();
    assert_eq!(csv.matches(",interrupted,").count(), 4, "{csv}");
    let o = run(&["sweep", p(&s), "--out", p(&cut), "--jobs", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(sweep_table(&cut), table);
    for n in NAMES {
        assert_eq!(trial_files(&cut, n), trial_files(&one, n), "{n}");
    }

    // Rerunning a finished sweep skips every trial and leaves the folders alone.
    let before = std::fs::read(one.join(NAMES[0]).join("metrics.csv")).unwrap();
    let o = run(&["sweep", p(&s), "--out", p(&one)]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("0 to run (4 already done)"), "{t}");
    assert_eq!(
        std::fs::read(one.join(NAMES[0]).join("metrics.csv")).unwrap(),
        before
    );

    // A changed sweep does not silently mix with the old folders.
    let changed = std::fs::read_to_string(&s)
        .unwrap()
        .replace("= 120", "= 130");
    std::fs::write(&s, changed).unwrap();
    bad_input(
        &["sweep", p(&s), "--out", p(&one)],
        &["holds a run of another config", NAMES[0]],
    );
}

#[test]
fn bad_sweeps_fail_before_any_trial_naming_the_key() {
    let d = tmp("sweep-bad");
    std::fs::write(d.join("base.toml"), navrl_base()).unwrap();
    let out = d.join("out");
    let cases: &[(&str, &[&str])] = &[
        (
            "[grid]\n\"agent.qlearning.learnin_rate\" = [0.1, 0.2]\n",
            &["bad.toml", "agent.qlearning.learnin_rate", "unknown field"],
        ),
        (
            "[grid]\n\"agent.qlearning.learning_rate\" = [0.1, \"x\"]\n",
            &["bad.toml", "\"agent.qlearning.learning_rate\" = \"x\""],
        ),
        (
            "[grid]\n\"environment.map\" = [\"nowhere.txt\"]\n",
            &["bad.toml", "nowhere.txt"],
        ),
        ("sedes = [1]\n", &["bad.toml", "sedes"]),
    ];
    for (body, needles) in cases {
        let s = d.join("bad.toml");
        std::fs::write(&s, format!("config = \"base.toml\"\n{body}")).unwrap();
        bad_input(&["sweep", p(&s), "--out", p(&out)], needles);
        assert!(
            !out.exists(),
            "{body}: nothing may run before the checks pass"
        );
    }
    let s = d.join("ok.toml");
    std::fs::write(&s, "config = \"base.toml\"\n").unwrap();
    bad_input(
        &["sweep", p(&s), "--out", p(&out), "--scheduler", "asha"],
        &["--scheduler asha needs --backend ray"],
    );
    bad_input(
        &["sweep", p(&d.join("missing.toml"))],
        &["missing.toml", "cannot read"],
    );
}

#[test]
fn ray_backend_without_python_packages_says_what_to_install() {
    let d = tmp("sweep-nopy");
    std::fs::write(d.join("base.toml"), navrl_base()).unwrap();
    let s = d.join("s.toml");
    std::fs::write(&s, "config = \"base.toml\"\n").unwrap();
    // A Python that has neither navrl nor ray: isolated mode (-I) ignores user site-packages,
    // and an empty PYTHONPATH-free interpreter wrapper keeps any venv out.
    let wrapper = d.join("py");
    std::fs::write(&wrapper, "#!/bin/sh\nexec python3 -I -S \"$@\"\n").unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&wrapper, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let o = std::process::Command::new(BIN)
        .args([
            "sweep",
            p(&s),
            "--out",
            p(&d.join("out")),
            "--backend",
            "ray",
        ])
        .env("NAVRL_PYTHON", &wrapper)
        .output()
        .unwrap();
    let t = text(&o);
    if t.contains("cannot be started") {
        // No python3 on this machine: the message says so, which is the other half.
        assert_eq!(o.status.code(), Some(2), "{t}");
        return;
    }
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("pip install") && t.contains("navrl") && t.contains("ray"),
        "{t}"
    );
    let default_out = std::path::Path::new("runs/sweeps/s");
    let existed = default_out.exists();
    let o = std::process::Command::new(BIN)
        .args(["sweep", p(&s), "--backend", "ray"])
        .env("NAVRL_PYTHON", d.join("no-such-python"))
        .output()
        .unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("cannot be started") && t.contains("NAVRL_PYTHON"),
        "{t}"
    );
    // Nothing was written: not even the default output folder.
    assert_eq!(default_out.exists(), existed, "{}", default_out.display());
}
