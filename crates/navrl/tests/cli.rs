//! End-to-end tests of the `navrl` binary: training to success, reproducibility, resuming,
//! Ctrl-C, evaluation, rendering, INI import, and bad input (exit code 2, no panic).

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;

const SMALL: &str = r#"
[environment]
map = "report-map1"
commands = "grid"

[[goals]]
formula = "<!red*; red; !yellow*; yellow>end"

[agent.qlearning]
learning_rate = 0.2
discount = 0.95
epsilon_decay = 200
initial_value = 1.0

[training]
episodes = 300
max_steps = 200
eval_every = 50
eval_episodes = 5
checkpoint_every = 40

[evaluation]
episodes = 20
"#;

#[test]
fn one_colour_task_trains_to_full_success_in_seconds() {
    let d = tmp("one");
    let out = d.join("run");
    let o = run(&[
        "train",
        p(&config("one-colour-grid-qlearning.toml")),
        "--out",
        p(&out),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let eval = json(&out.join("eval.json"));
    assert_eq!(eval["episodes"], 100);
    assert_eq!(eval["success_rate"], 1.0);
    assert_eq!(eval["mean_length"], 3.0, "red is two moves and a beep away");
    assert!(eval["mean_return"].as_f64().unwrap() > 0.99);
    for f in [
        "config.toml",
        "automata.json",
        "metrics.csv",
        "evals.csv",
        "episodes.json",
        "checkpoint/runner.json",
        "checkpoint/qlearning.json",
        "plots/return.png",
        "plots/length.svg",
        "plots/success.png",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let automata = json(&out.join("automata.json"));
    assert_eq!(automata[0]["formula"], "<!red*; red>end");
    assert!(automata[0]["dfa"]["states"].as_u64().unwrap() >= 2);
    // The replay's automaton states are those of the same DFA: the last one accepts.
    let replays = json(&out.join("episodes.json"));
    let last = replays[0]["steps"].as_array().unwrap().last().unwrap()["automata"][0].clone();
    assert!(
        automata[0]["dfa"]["accepting"]
            .as_array()
            .unwrap()
            .contains(&last)
    );
    let header = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert!(header.starts_with(
        "episode,global_step,return,length,success,terminated,automata,epsilon,wall_time_s\n"
    ));

    // Evaluation again from the checkpoint, and a trajectory picture in both formats.
    let o = run(&["eval", p(&out), "--episodes", "7", "--seed", "3"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("success 100.0%"), "{}", text(&o));
    assert_eq!(json(&out.join("eval.json"))["episodes"], 7);
    for pic in ["t.png", "t.svg"] {
        let o = run(&["render", p(&out), "--out", p(&d.join(pic))]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("1 beeps"), "{}", text(&o));
        assert!(std::fs::metadata(d.join(pic)).unwrap().len() > 1000);
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn same_seed_gives_identical_metrics_and_another_seed_does_not() {
    let d = tmp("repro");
    let cfg = write_config(&d, "c.toml", SMALL);
    let dirs: Vec<PathBuf> = ["a", "b", "c"].iter().map(|n| d.join(n)).collect();
    for (dir, seed) in dirs.iter().zip(["4", "4", "5"]) {
        let o = run(&["train", p(&cfg), "--out", p(dir), "--seed", seed]);
        assert!(o.status.success(), "{}", text(&o));
    }
    assert_eq!(
        metrics_without_wall_time(&dirs[0]),
        metrics_without_wall_time(&dirs[1])
    );
    assert_ne!(
        metrics_without_wall_time(&dirs[0]),
        metrics_without_wall_time(&dirs[2])
    );
    let read = |p: PathBuf| std::fs::read_to_string(p).unwrap();
    assert_eq!(
        read(dirs[0].join("evals.csv")),
        read(dirs[1].join("evals.csv"))
    );
    assert_eq!(
        read(dirs[0].join("eval.json")),
        read(dirs[1].join("eval.json"))
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn resume_continues_the_step_count_and_matches_an_uninterrupted_run() {
    let d = tmp("resume");
    let cfg = write_config(&d, "c.toml", SMALL);
    let (full, cut) = (d.join("full"), d.join("cut"));
    assert!(run(&["train", p(&cfg), "--out", p(&full)]).status.success());
    let o = run(&["train", p(&cfg), "--out", p(&cut), "--stop-after", "123"]);
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    assert!(text(&o).contains("navrl train --resume"), "{}", text(&o));
    let state = json(&cut.join("checkpoint/runner.json"));
    assert_eq!(state["episodes_done"], 123);
    // An interrupted run is evaluable from its checkpoint.
    let o = run(&["eval", p(&cut), "--episodes", "3"]);
    assert!(o.status.success(), "{}", text(&o));
    // Training into the same folder again is refused.
    bad_input(&["train", p(&cfg), "--out", p(&cut)], &["--resume"]);
    let o = run(&["train", "--resume", p(&cut)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("at episode 123"), "{}", text(&o));
    assert_eq!(
        metrics_without_wall_time(&full),
        metrics_without_wall_time(&cut)
    );
    assert_eq!(
        json(&full.join("checkpoint/runner.json"))["global_step"],
        json(&cut.join("checkpoint/runner.json"))["global_step"]
    );
    // Resuming with more episodes trains past the configured count.
    let o = run(&["train", "--resume", p(&cut), "--episodes", "320"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(metrics_without_wall_time(&cut).len(), 321);
    std::fs::remove_dir_all(&d).unwrap();
}

#[cfg(unix)]
#[test]
fn ctrl_c_keeps_a_loadable_checkpoint_and_the_metrics() {
    let d = tmp("ctrlc");
    let cfg = write_config(
        &d,
        "c.toml",
        &SMALL.replace("episodes = 300", "episodes = 50000000"),
    );
    let out = d.join("run");
    let child = Command::new(BIN)
        .args(["train", p(&cfg), "--out", p(&out)])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until training is under way (the first checkpoint exists), then interrupt.
    let start = std::time::Instant::now();
    while !out.join("checkpoint/runner.json").exists() {
        assert!(
            start.elapsed().as_secs() < 60,
            "training never checkpointed"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    let done = json(&out.join("checkpoint/runner.json"))["episodes_done"]
        .as_u64()
        .unwrap();
    assert!(done > 0 && done < 50_000_000);
    assert_eq!(metrics_without_wall_time(&out).len() as u64, done + 1);
    let o = run(&["eval", p(&out), "--episodes", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn default_train_runs_the_embedded_three_colour_task() {
    let d = tmp("default");
    let o = run_in(&["train"], Some(&d));
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("success 100.0%"), "{}", text(&o));
    let runs: Vec<_> = std::fs::read_dir(d.join("runs")).unwrap().collect();
    assert_eq!(runs.len(), 1);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn import_cfg_converts_the_reports_listing() {
    let d = tmp("import");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../navrl-runner/tests/fixtures/report-listing1.cfg");
    let out = d.join("case4.toml");
    let o = run(&["import-cfg", p(&fixture), "-o", p(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    let t = std::fs::read_to_string(&out).unwrap();
    for needle in [
        "formula = \"<!red*; red; !yellow*; yellow; !blue*; blue>end\"",
        "reward = 500.0",
        "shaping = \"report\"",
        "algorithm = \"ppo\"",
        "episodes = 1500",
        "max_steps = 400",
        "commands = \"continuous\"",
    ] {
        assert!(t.contains(needle), "missing {needle:?} in\n{t}");
    }
    let bad = write_config(
        &d,
        "bad.cfg",
        "[ENVIRONMENT]\nreward_ldlf = <red>end\n\n[AGENT]\nspeed = 3\n",
    );
    bad_input(
        &["import-cfg", p(&bad)],
        &["bad.cfg:5", "unknown key `speed` in [AGENT]"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_input_is_a_clear_error_with_exit_code_2() {
    let d = tmp("bad");
    // Unknown key and wrong type: file, line, column and field.
    let f = write_config(
        &d,
        "unknown.toml",
        &SMALL.replace("discount = 0.95", "discont = 0.95"),
    );
    bad_input(
        &["train", p(&f), "--out", p(&d.join("x"))],
        &[
            "unknown.toml:11:1",
            "field `agent.qlearning.discont`",
            "unknown field",
        ],
    );
    let f = write_config(
        &d,
        "type.toml",
        &SMALL.replace("episodes = 300", "episodes = \"300\""),
    );
    bad_input(
        &["train", p(&f), "--out", p(&d.join("x"))],
        &["type.toml:16:", "field `training.episodes`"],
    );
    // A formula naming a colour the map lacks: the config line of the formula.
    let f = write_config(
        &d,
        "colour.toml",
        &SMALL.replace("!yellow*; yellow", "!green*; green"),
    );
    bad_input(
        &["train", p(&f), "--out", p(&d.join("x"))],
        &[
            "colour.toml:7:1",
            "goals[0].formula",
            "`green`",
            "red, yellow",
        ],
    );
    // A malformed map: the map file's line and column.
    std::fs::write(d.join("ragged.txt"), "|r   |\n|  y|\n").unwrap();
    let f = write_config(&d, "map.toml", &SMALL.replace("report-map1", "ragged.txt"));
    bad_input(
        &["train", p(&f), "--out", p(&d.join("x"))],
        &["ragged.txt:2", "row has 3 cells"],
    );
    std::fs::write(d.join("chars.txt"), "|r  x|\n").unwrap();
    let f = write_config(&d, "map2.toml", &SMALL.replace("report-map1", "chars.txt"));
    bad_input(
        &["train", p(&f), "--out", p(&d.join("x"))],
        &["chars.txt:1:5", "`x`"],
    );
    bad_input(
        &["train", p(&d.join("absent.toml"))],
        &["absent.toml", "cannot read"],
    );
    // Missing and corrupt checkpoints.
    bad_input(&["eval", p(&d)], &["not a run folder"]);
    let run_dir = d.join("run");
    let cfg = write_config(
        &d,
        "ok.toml",
        &SMALL.replace("episodes = 300", "episodes = 20"),
    );
    assert!(
        run(&["train", p(&cfg), "--out", p(&run_dir)])
            .status
            .success()
    );
    std::fs::write(
        run_dir.join("checkpoint/qlearning.json"),
        "{\"format\": 1, \"tab",
    )
    .unwrap();
    bad_input(
        &["eval", p(&run_dir)],
        &["corrupt checkpoint", "qlearning.json"],
    );
    bad_input(&["train", "--resume", p(&run_dir)], &["corrupt checkpoint"]);
    std::fs::remove_dir_all(run_dir.join("checkpoint")).unwrap();
    bad_input(&["eval", p(&run_dir)], &["no checkpoint"]);
    bad_input(
        &["render", p(&run_dir), "--out", p(&d.join("t.jpg"))],
        &["png or .svg"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn ppo_and_dqn_runs_resume_exactly() {
    let d = tmp("deep");
    for (name, cfg) in [
        ("ppo", config("one-colour-grid-ppo.toml")),
        ("dqn", config("one-colour-grid-dqn.toml")),
    ] {
        let (full, cut) = (
            d.join(format!("{name}-full")),
            d.join(format!("{name}-cut")),
        );
        let o = run(&["train", p(&cfg), "--episodes", "20", "--out", p(&full)]);
        assert!(o.status.success(), "{}", text(&o));
        let o = run(&[
            "train",
            p(&cfg),
            "--episodes",
            "20",
            "--out",
            p(&cut),
            "--stop-after",
            "9",
        ]);
        assert_eq!(o.status.code(), Some(130), "{}", text(&o));
        let o = run(&["train", "--resume", p(&cut)]);
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(
            metrics_without_wall_time(&full),
            metrics_without_wall_time(&cut),
            "{name}"
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}
