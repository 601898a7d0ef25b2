//! `navrl experiment missions` end to end with tiny settings: every output file, and the
//! columns and rows of `results.csv`.

mod common;
use common::*;

/// A tiny experiment: two missions, one learning agent (PPO, masked network), the planner
/// with a barely trained controller, the training map and one test map.
const TINY: &str = r#"
seeds = 1
steps = 300
episodes = 2
maps = ["train", "corridors"]
eval_max_steps = 40

[environment]
max_steps = 40

[[missions]]
name = "choice"
logic = "ltlf"
formula = "F (kitchen | office) & F charger"
reward = 10.0

[[missions]]
name = "hazard"
logic = "ltlf"
formula = "F (kitchen & F charger) & G !hazard"
reward = 10.0

[[agents]]
name = "ppo_mask"
label = "PPO + mask"
[agents.agent]
algorithm = "ppo"
[agents.agent.ppo]
network = "mask"
n_steps = 64
batch_size = 32
n_epochs = 2
hidden = [16]

[controller]
max_steps = 40
[controller.agent]
actor_hidden = [8]
critic_hidden = [8]
learning_starts = 50
batch_size = 8
"#;

#[test]
fn tiny_missions_experiment_writes_every_file_and_column() {
    let dir = tmp("missions");
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let out = dir.join("out");
    let o = run(&[
        "experiment",
        "missions",
        "--config",
        p(&cfg),
        "--seeds",
        "1",
        "--steps",
        "300",
        "--episodes",
        "2",
        "--jobs",
        "2",
        "--out",
        p(&out),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("mission,agent,metric,map,mean,std,seeds")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.iter().all(|r| r.len() == 7), "{csv}");
    for mission in ["choice", "hazard"] {
        for agent in ["ppo_mask", "planner"] {
            for metric in ["success", "violation", "collision", "timeout"] {
                let mut total = 0.0;
                for map in ["train", "corridors"] {
                    let row = rows
                        .iter()
                        .find(|r| r[..4] == [mission, agent, metric, map])
                        .unwrap_or_else(|| panic!("{mission} {agent} {metric} {map}: {csv}"));
                    let mean: f64 = row[4].parse().unwrap();
                    assert!((0.0..=1.0).contains(&mean), "{row:?}");
                    assert_eq!(row[6], "1", "one seed: {row:?}");
                    total += mean;
                }
                assert!(total.is_finite());
            }
            // The four outcomes partition the episodes.
            for map in ["train", "corridors"] {
                let sum: f64 = ["success", "violation", "collision", "timeout"]
                    .iter()
                    .map(|m| {
                        rows.iter()
                            .find(|r| r[..4] == [mission, agent, *m, map])
                            .unwrap()[4]
                            .parse::<f64>()
                            .unwrap()
                    })
                    .sum();
                assert!((sum - 1.0).abs() < 1e-3, "{mission} {agent} {map}: {sum}");
            }
        }
    }
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    for needle in [
        "## choice",
        "## hazard",
        "PPO + mask",
        "planner + learned control",
    ] {
        assert!(md.contains(needle), "{needle}: {md}");
    }
    assert!(std::fs::metadata(out.join("curves.png")).unwrap().len() > 1000);
    for f in [
        "choice_train_ppo_mask.png",
        "choice_corridors_planner.png",
        "hazard_train_planner.png",
    ] {
        assert!(out.join("trajectories").join(f).is_file(), "{f}");
    }
    // Every learning agent's folder is a run folder; the planner's holds its results.
    let run_dir = out.join("choice/ppo_mask/seed0");
    for f in [
        "config.toml",
        "metrics.csv",
        "automata.json",
        "result.json",
        "episodes.json",
    ] {
        assert!(run_dir.join(f).is_file(), "{f}");
    }
    assert!(out.join("hazard/planner/seed0/result.json").is_file());
    assert!(out.join("controller/seed0/checkpoint").is_dir());
    let o = run(&["eval", p(&run_dir), "--episodes", "2", "--map", "corridors"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("violation"), "{}", text(&o));
    // A second run reuses every finished folder and writes the same table.
    let o = run(&[
        "experiment",
        "missions",
        "--config",
        p(&cfg),
        "--out",
        p(&out),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("reusing"), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("results.csv")).unwrap(),
        csv
    );
    // Another evaluation re-evaluates the trained agents from their checkpoints.
    let o = run(&[
        "experiment",
        "missions",
        "--config",
        p(&cfg),
        "--episodes",
        "1",
        "--out",
        p(&out),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("continuing"), "{}", text(&o));
    assert!(!text(&o).contains("training ppo_mask"), "{}", text(&o));
    // Planner + learned control alone, driving with the controllers trained above
    // (`controller.from`, as with the DB-V agents of `experiment mapless`).
    let head = &TINY[..TINY.find("[[agents]]").unwrap()];
    let from = |dir: &std::path::Path| {
        format!(
            "agents = []\n{head}[controller]\nfrom = \"{}\"\n",
            dir.display()
        )
    };
    let planner_cfg = dir.join("planner.toml");
    std::fs::write(&planner_cfg, from(&out.join("controller"))).unwrap();
    let out2 = dir.join("out2");
    let o = run(&[
        "experiment",
        "missions",
        "--config",
        p(&planner_cfg),
        "--out",
        p(&out2),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("the controller of seed 0:"),
        "{}",
        text(&o)
    );
    let csv2 = std::fs::read_to_string(out2.join("results.csv")).unwrap();
    assert!(csv2.contains("choice,planner,success,train"), "{csv2}");
    assert!(!csv2.contains("ppo_mask"), "{csv2}");
    assert!(!out2.join("controller").exists(), "nothing is trained");
    // The planner rows match the first run's: the same controller, starts and seeds.
    let planner_rows = |csv: &str| -> Vec<String> {
        csv.lines()
            .filter(|l| l.contains(",planner,"))
            .map(String::from)
            .collect()
    };
    assert_eq!(planner_rows(&csv2), planner_rows(&csv));
    let missing = dir.join("missing.toml");
    std::fs::write(&missing, from(&dir.join("no-such-folder"))).unwrap();
    bad_input(
        &[
            "experiment",
            "missions",
            "--config",
            p(&missing),
            "--out",
            p(&dir.join("out3")),
        ],
        &["controller.from", "no-such-folder"],
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_missions_configs_are_input_errors() {
    let dir = tmp("missions-bad");
    let cfg = dir.join("bad.toml");
    std::fs::write(
        &cfg,
        TINY.replace(
            "formula = \"F (kitchen | office) & F charger\"",
            "formula = \"F (kitchen | ofice)\"",
        ),
    )
    .unwrap();
    bad_input(
        &[
            "experiment",
            "missions",
            "--config",
            p(&cfg),
            "--out",
            p(&dir.join("o")),
        ],
        &["goals[0].formula", "ofice"],
    );
    std::fs::write(
        &cfg,
        TINY.replace("episodes = 2\n", "episodes = 2\nbogus = 1\n"),
    )
    .unwrap();
    bad_input(
        &[
            "experiment",
            "missions",
            "--config",
            p(&cfg),
            "--out",
            p(&dir.join("o")),
        ],
        &["bad.toml:5", "bogus"],
    );
    std::fs::remove_dir_all(&dir).ok();
}
