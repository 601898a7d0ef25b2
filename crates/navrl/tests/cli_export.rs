//! End-to-end tests of `navrl export`: tiny runs of every exportable agent (PPO discrete on
//! Sapientino, Double DQN with one and two goals, PPO continuous and TD3 with and without a goal on
//! the navigation world), each network variant at least once, exported with `--samples`; and the bad
//! inputs. The numbers are checked against onnxruntime in `python/tests/test_onnx.py` and
//! against a reference evaluator in navrl-runner's unit tests.

mod common;

use common::{bad_input, json, p, run, text, tmp, write_config};
use std::path::Path;

const SAPIENTINO: &str = r#"
[environment]
map = "report-map1"
commands = "grid"

[[goals]]
formula = "<!red*; red>end"
reward = 1.0
"#;

const TWO_GOALS: &str = r#"
[[goals]]
formula = "<!yellow*; yellow>end"
reward = 1.0
"#;

const NAVIGATION: &str = r#"
[environment]
kind = "diffdrive"
map = "train"
max_steps = 40
"#;

const TRAINING: &str = "
[training]
seed = 1
episodes = 6
max_steps = 40
eval_every = 3
eval_episodes = 1

[evaluation]
episodes = 3
noise = false
";

/// The agent section for `algorithm` with `extra` keys and network `kind`.
fn agent(algorithm: &str, extra: &str) -> String {
    format!("\n[agent]\nalgorithm = \"{algorithm}\"\n\n[agent.{algorithm}]\n{extra}\n")
}

/// Trains `body` into `dir/name`, exports it with 16 samples; returns the samples JSON and
/// the export's printed text.
fn train_and_export(dir: &Path, name: &str, body: &str) -> (serde_json::Value, String) {
    let cfg = write_config(dir, &format!("{name}.toml"), body);
    let run_dir = dir.join(name);
    let o = run(&["train", p(&cfg), "--out", p(&run_dir)]);
    assert!(o.status.success(), "{name}: {}", text(&o));
    let model = dir.join(format!("{name}.onnx"));
    let o = run(&[
        "export",
        p(&run_dir),
        "--onnx",
        p(&model),
        "--samples",
        "16",
    ]);
    assert!(o.status.success(), "{name}: {}", text(&o));
    let bytes = std::fs::read(&model).unwrap();
    assert!(bytes.len() > 100, "{name}: {} bytes", bytes.len());
    // Deterministic: a second export writes the same bytes.
    let again = dir.join(format!("{name}-again.onnx"));
    let o = run(&["export", p(&run_dir), "--onnx", p(&again)]);
    assert!(o.status.success(), "{name}: {}", text(&o));
    assert_eq!(std::fs::read(&again).unwrap(), bytes, "{name}");
    assert!(!dir.join(format!("{name}-again.onnx.samples.json")).exists());
    let samples = json(&dir.join(format!("{name}.onnx.samples.json")));
    assert_eq!(samples["count"], 16, "{name}");
    (samples, text(&o))
}

fn rows(v: &serde_json::Value) -> usize {
    v.as_array().unwrap().len()
}

#[test]
fn every_agent_and_network_variant_exports_with_samples() {
    let d = tmp("export");
    // PPO, discrete actions, the masked network (the default), one goal.
    let body = format!(
        "{SAPIENTINO}{}{TRAINING}",
        agent("ppo", "n_steps = 64\nbatch_size = 16\nhidden = [8, 8]")
    );
    let (s, t) = train_and_export(&d, "ppo-mask", &body);
    assert!(
        t.contains("ppo (mask network")
            && t.contains("inputs: features, automata; outputs: logits, action"),
        "{t}"
    );
    assert_eq!(s["algorithm"], "ppo");
    assert_eq!(s["network"], "mask");
    for k in ["features", "automata"] {
        assert_eq!(rows(&s["inputs"][k]), 16, "{k}");
    }
    assert_eq!(s["inputs"]["automata"][0].as_array().unwrap().len(), 1);
    assert_eq!(
        s["outputs"]["logits"][0].as_array().unwrap().len(),
        6,
        "{s}"
    );
    assert!(s["outputs"]["action"][0].is_u64());
    // Double DQN with two goals: the one-hot network, then per-state networks.
    for (name, network) in [("dqn-onehot", "onehot"), ("dqn-separate", "separate")] {
        let extra =
            format!("network = \"{network}\"\nhidden = [8]\nlearning_starts = 20\nbatch_size = 8");
        let body = format!("{SAPIENTINO}{TWO_GOALS}{}{TRAINING}", agent("dqn", &extra));
        let (s, t) = train_and_export(&d, name, &body);
        assert!(t.contains("outputs: q_values, action"), "{t}");
        assert_eq!(s["network"], network);
        assert_eq!(s["inputs"]["automata"][0].as_array().unwrap().len(), 2);
        assert_eq!(rows(&s["outputs"]["q_values"]), 16);
    }
    // PPO, box actions, on the navigation world with a goal and no automaton in its network.
    let goal = "\n[[goals]]\nformula = \"F at_target\"\nlogic = \"ltlf\"\nreward = 1.0\n";
    let extra = "network = \"none\"\nn_steps = 64\nbatch_size = 16\nhidden = [8]";
    let body = format!("{NAVIGATION}{goal}{}{TRAINING}", agent("ppo", extra));
    let (s, t) = train_and_export(&d, "ppo-nav", &body);
    assert!(
        t.contains("inputs: features, automata; outputs: action"),
        "{t}"
    );
    assert_eq!(s["inputs"]["features"][0].as_array().unwrap().len(), 29);
    assert_eq!(s["outputs"]["action"][0].as_array().unwrap().len(), 2);
    assert!(s["outputs"].get("logits").is_none());
    // TD3 on the navigation world: features only.
    let extra = "actor_hidden = [8, 8]\ncritic_hidden = [8, 8]\nbatch_size = 8\nlearning_starts = 20\n\
                 twin_critics = true\npolicy_delay = 2\ntarget_noise = 0.2";
    let body = format!("{NAVIGATION}{}{TRAINING}", agent("ddpg", extra));
    let (s, t) = train_and_export(&d, "td3", &body);
    assert!(
        t.contains("td3 (none network") && t.contains("inputs: features; outputs: action"),
        "{t}"
    );
    assert!(s["inputs"].get("automata").is_none());
    let max = 6.39;
    for a in s["outputs"]["action"].as_array().unwrap() {
        for x in a.as_array().unwrap() {
            assert!(x.as_f64().unwrap().abs() <= max + 1e-6, "{a}");
        }
    }
    // TD3 with a goal, the masked networks and counterfactual experience.
    let extra = format!("network = \"mask\"\ncrm = true\n{extra}");
    let body = format!("{NAVIGATION}{goal}{}{TRAINING}", agent("ddpg", &extra));
    let (s, t) = train_and_export(&d, "td3-mask", &body);
    assert!(
        t.contains("td3 (mask network")
            && t.contains("inputs: features, automata; outputs: action"),
        "{t}"
    );
    assert_eq!(s["network"], "mask");
    assert_eq!(s["inputs"]["automata"][0].as_array().unwrap().len(), 1);
    assert_eq!(rows(&s["outputs"]["action"]), 16);
    assert!(s["outputs"].get("logits").is_none());
    // `navrl eval` of that run (automaton states in the greedy policy), reproducibly.
    let evals: Vec<serde_json::Value> = (0..2)
        .map(|i| {
            let out = d.join(format!("td3-mask-eval{i}.json"));
            let o = run(&[
                "eval",
                p(&d.join("td3-mask")),
                "--episodes",
                "2",
                "--out",
                p(&out),
            ]);
            assert!(o.status.success(), "{}", text(&o));
            json(&out)
        })
        .collect();
    assert_eq!(evals[0]["per_episode"], evals[1]["per_episode"]);
    assert_eq!(rows(&evals[0]["per_episode"]), 2, "{}", evals[0]);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_exports_exit_2_with_a_clear_message() {
    let d = tmp("export-bad");
    let model = d.join("m.onnx");
    bad_input(
        &["export", p(&d), "--onnx", p(&model)],
        &["not a run folder", "config.toml"],
    );
    let body = format!("{SAPIENTINO}\n[agent]\nalgorithm = \"qlearning\"\n{TRAINING}");
    let cfg = write_config(&d, "q.toml", &body);
    let q = d.join("q");
    let o = run(&["train", p(&cfg), "--out", p(&q)]);
    assert!(o.status.success(), "{}", text(&o));
    bad_input(
        &["export", p(&q), "--onnx", p(&model)],
        &["qlearning agent is a table", "PPO, DQN and DDPG/TD3"],
    );
    assert!(!model.exists());
    let body = format!(
        "{SAPIENTINO}{}{TRAINING}",
        agent("dqn", "hidden = [4]\nlearning_starts = 10")
    );
    let cfg = write_config(&d, "dqn.toml", &body);
    let dqn = d.join("dqn");
    let o = run(&["train", p(&cfg), "--out", p(&dqn)]);
    assert!(o.status.success(), "{}", text(&o));
    let nowhere = d.join("no-such-folder").join("m.onnx");
    bad_input(
        &["export", p(&dqn), "--onnx", p(&nowhere)],
        &["no-such-folder", "cannot write the model"],
    );
    bad_input(
        &["export", p(&dqn), "--onnx", p(&model), "--samples", "0"],
        &["--samples must be at least 1"],
    );
    std::fs::remove_dir_all(dqn.join("checkpoint")).unwrap();
    bad_input(
        &["export", p(&dqn), "--onnx", p(&model)],
        &["no checkpoint"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}
