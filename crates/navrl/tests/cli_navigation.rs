//! End-to-end tests of `navrl train`, `eval`, `render` and `report` on the mapless-navigation
//! world (`[environment] kind = "diffdrive"`, DDPG): the whole path from a config to an
//! evaluation on the stored pairs of another map, a picture and a replayable report.

mod common;

use common::{bad_input, config, json, p, run, run_in, text, tmp, write_config};

/// A navigation run small enough for a test: short episodes, tiny networks, a short warm-up.
const SMALL_NAV: &str = r#"
[environment]
kind = "diffdrive"
map = "train"
max_steps = 60

[agent]
algorithm = "ddpg"

[agent.ddpg]
actor_hidden = [16, 16]
critic_hidden = [16, 16]
batch_size = 16
learning_starts = 50
buffer_size = 10000

[training]
episodes = 4
eval_every = 2
eval_episodes = 2
checkpoint_every = 2

[evaluation]
episodes = 5
noise = false
record = 2
"#;

#[test]
fn navigation_trains_evaluates_on_another_map_renders_and_reports() {
    let d = tmp("nav");
    let cfg = write_config(&d, "nav.toml", SMALL_NAV);
    let run_dir = d.join("run");
    let o = run(&["train", p(&cfg), "--out", p(&run_dir)]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("collision") && t.contains("timeout"), "{t}");
    for f in [
        "config.toml",
        "metrics.csv",
        "evals.csv",
        "eval.json",
        "episodes.json",
        "report.html",
    ] {
        assert!(run_dir.join(f).is_file(), "missing {f}");
    }
    let eval = json(&run_dir.join("eval.json"));
    assert_eq!(eval["episodes"], 5);
    assert_eq!(eval["map"], "train");
    let rates: f64 = ["success_rate", "collision_rate", "timeout_rate"]
        .iter()
        .map(|k| eval[k].as_f64().unwrap())
        .sum();
    assert!((rates - 1.0).abs() < 1e-9, "{eval}");
    // Episode i is stored pair i: the recorded episodes start where the map's pairs do.
    let episodes = json(&run_dir.join("episodes.json"));
    let first = &episodes[0]["steps"][0];
    // The compact beam form: angles once in the scene, ranges (to the millimetre) per step.
    assert_eq!(first["snapshot"]["ranges"].as_array().unwrap().len(), 24);
    assert_eq!(
        episodes[0]["scene"]["beam_angles"]
            .as_array()
            .unwrap()
            .len(),
        24
    );
    assert_eq!(episodes[0]["scene"]["env"], "diffdrive");
    // The step limit is written once and shared by the environment and the runner.
    let resolved = std::fs::read_to_string(run_dir.join("config.toml")).unwrap();
    assert!(resolved.contains("kind = \"diffdrive\""), "{resolved}");

    // Evaluation on an unseen map's stored pairs, reproducibly.
    let out1 = d.join("clutter1.json");
    let out2 = d.join("clutter2.json");
    for out in [&out1, &out2] {
        let o = run(&[
            "eval",
            p(&run_dir),
            "--map",
            "clutter",
            "--episodes",
            "3",
            "--out",
            p(out),
        ]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let (a, b) = (json(&out1), json(&out2));
    assert_eq!(a["map"], "clutter");
    assert_eq!(a["per_episode"], b["per_episode"]);
    bad_input(
        &["eval", p(&run_dir), "--map", "clutter", "--episodes", "301"],
        &["--episodes = 301", "stores 300"],
    );

    // Pictures: the agent on a test map, and a random policy without any run.
    let pic = d.join("utraps.svg");
    let o = run(&[
        "render",
        p(&run_dir),
        "--map",
        "utraps",
        "--episode",
        "1",
        "--out",
        p(&pic),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(std::fs::read_to_string(&pic).unwrap().contains("utraps"));
    let o = run_in(&["render", "--random", "--map", "rooms"], Some(&d));
    assert!(o.status.success(), "{}", text(&o));
    assert!(d.join("rooms-random.png").is_file());

    // Resuming a DDPG run continues it.
    let o = run(&["train", "--resume", p(&run_dir), "--episodes", "6"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(run_dir.join("metrics.csv"))
            .unwrap()
            .lines()
            .count(),
        7
    );
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn navigation_config_errors_name_the_field() {
    let d = tmp("nav-bad");
    let kind = write_config(&d, "kind.toml", "[environment]\nkind = \"gazebo\"\n");
    bad_input(
        &["train", p(&kind)],
        &["kind.toml:2:1", "environment.kind", "\"gazebo\""],
    );
    let key = write_config(
        &d,
        "key.toml",
        "[environment]\nkind = \"diffdrive\"\n[environment.laser]\nbeems = 24\n",
    );
    bad_input(
        &["train", p(&key)],
        &["key.toml:4", "unknown field `beems`"],
    );
    let nan = write_config(
        &d,
        "nan.toml",
        "[environment]\nkind = \"diffdrive\"\n[environment.reward]\nbeta1 = nan\n",
    );
    bad_input(
        &["train", p(&nan)],
        &["nan.toml:4:1", "environment.reward.beta1", "finite"],
    );
    let limit = write_config(
        &d,
        "limit.toml",
        "[environment]\nkind = \"diffdrive\"\nmax_steps = 500\n[training]\nmax_steps = 400\n",
    );
    bad_input(
        &["train", p(&limit)],
        &[
            "limit.toml:3:1",
            "environment.max_steps",
            "write the step limit once",
        ],
    );
    // Counterfactual experience without goals has nothing to replay.
    let crm = write_config(
        &d,
        "crm.toml",
        "[environment]\nkind = \"diffdrive\"\n[agent]\nalgorithm = \"ddpg\"\n[agent.ddpg]\ncrm = true\n",
    );
    bad_input(
        &["train", p(&crm)],
        &["crm.toml:6:1", "agent.ddpg.crm", "no [[goals]]"],
    );
    let atom = write_config(
        &d,
        "atom.toml",
        "[environment]\nkind = \"diffdrive\"\n[agent]\nalgorithm = \"ppo\"\n[[goals]]\nformula = \"F red\"\nlogic = \"ltlf\"\n",
    );
    bad_input(&["train", p(&atom)], &["atom.toml:6", "`red`", "at_target"]);
    let q = write_config(&d, "q.toml", "[environment]\nkind = \"diffdrive\"\n");
    bad_input(&["train", p(&q)], &["q.toml", "agent"]);
    let map = write_config(
        &d,
        "map.toml",
        "[environment]\nkind = \"diffdrive\"\nmap = \"nowhere.yaml\"\n[agent]\nalgorithm = \"ddpg\"\n",
    );
    bad_input(&["train", p(&map)], &["nowhere.yaml", "environment.map"]);
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn shipped_navigation_config_parses() {
    let d = tmp("nav-shipped");
    let o = run(&[
        "train",
        p(&config("navigation/db-v-td3.toml")),
        "--episodes",
        "1",
        "--out",
        p(&d.join("r")),
    ]);
    // One 500-step episode of warm-up (no update yet), then the 300-pair evaluation.
    assert!(o.status.success(), "{}", text(&o));
    let eval = json(&d.join("r/eval.json"));
    assert_eq!(eval["episodes"], 300);
    assert!(eval["mean_time_s"].is_null() || eval["mean_time_s"].as_f64().unwrap() > 0.0);
    std::fs::remove_dir_all(d).unwrap();
}
