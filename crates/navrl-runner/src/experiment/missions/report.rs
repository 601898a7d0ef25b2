//! The missions experiment's report: `results.csv` (`mission,agent,metric,map,mean,std,seeds`,
//! rates as fractions, mean and sample standard deviation over seeds), `results.md` (per
//! mission a table of success / violation / collision / timeout in percent, and the training
//! episodes to 90 % success, and with `[validation]` the episodes until a greedy validation
//! first reached 90 %), `curves.png` (training success, moving 50 episodes, against steps;
//! one panel per mission, one line per agent and seed, the validations as dots) and `trajectories/` (the first
//! evaluation episode of the first seed per mission, map and agent: the places, and the path
//! coloured by automaton state; the title gives that seed's success rate on the map, which
//! one episode does not show). Every file is written atomically.

use super::{MissionsConfig, PLANNER, RunResult};
use crate::experiment::report::mean_std;
use crate::plots::{draw_legend, line_legend};
use navrl_env::diffdrive::Map;
use navrl_env::render::{FONT_FAMILY, register_fonts, write_atomically};
use navrl_env::replay::EpisodeReplay;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

type DrawResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// The rates of the table, in order.
pub const METRICS: [&str; 4] = ["success", "violation", "collision", "timeout"];

/// Line colours of the agents, in table order (the planner last).
const COLORS: [(u8, u8, u8); 6] = [
    (67, 147, 195),
    (214, 96, 77),
    (150, 90, 200),
    (230, 160, 30),
    (30, 160, 160),
    (90, 174, 97),
];

/// The rows of the table: `(name, label)`, the learning agents then the planner.
fn agents(cfg: &MissionsConfig) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = cfg
        .agents
        .iter()
        .map(|a| {
            (
                a.name.clone(),
                a.label.clone().unwrap_or_else(|| a.name.clone()),
            )
        })
        .collect();
    if cfg.task_planner {
        out.push((PLANNER.into(), "planner + learned control".into()));
    }
    out
}

/// The values of `f` over the seeds of (mission, agent) on map `k`.
fn values(
    results: &[RunResult],
    mission: &str,
    agent: &str,
    k: usize,
    f: impl Fn(&super::MapRates) -> f64,
) -> Vec<f64> {
    results
        .iter()
        .filter(|r| r.mission == mission && r.agent == agent)
        .filter_map(|r| r.maps.get(k).map(&f))
        .collect()
}

/// Writes every report file into `out`.
pub fn write_all(
    out: &Path,
    cfg: &MissionsConfig,
    maps: &[(String, Arc<Map>)],
    results: &[RunResult],
    replays: &[(String, String, Vec<EpisodeReplay>)],
) -> anyhow::Result<()> {
    register_fonts();
    let rows = agents(cfg);
    let mut csv = String::from("mission,agent,metric,map,mean,std,seeds\n");
    let mut md = String::new();
    let controllers = match &cfg.controller.from {
        _ if !cfg.task_planner => " (no task planner: `task_planner = false`)".to_string(),
        Some(from) => format!(" (the point-to-point controllers trained before, from `{from}`)"),
        None => format!(
            " ({} steps per point-to-point controller)",
            cfg.controller.steps.unwrap_or(cfg.steps)
        ),
    };
    let agents = if cfg.agents.is_empty() {
        "no learning agent".to_string()
    } else {
        format!("{} training steps per learning agent", cfg.steps)
    };
    let title = if cfg.task_planner {
        "learned agents vs the automaton planner + learned control"
    } else {
        "learned agents"
    };
    writeln!(
        md,
        "# Temporal missions: {title}\n\n\
         {} seeds, {agents}{controllers}, \
         {} evaluation episodes per map (stored starts, greedy, laser noise off), at most {} \
         steps each. Cells: success / violation / collision / timeout in percent, mean ± \
         standard deviation over seeds. The first map is the training map.\n",
        cfg.seeds,
        cfg.episodes,
        cfg.eval_steps()
    )?;
    if cfg.validation.every > 0 && !cfg.agents.is_empty() {
        writeln!(
            md,
            "Each learning agent evaluated is the one of its training that scored best on \
             validation (every {} steps, {} greedy episodes from held-out random starts on \
             the training map; the later one on a tie), not the last.\n",
            cfg.validation.every, cfg.validation.episodes
        )?;
    }
    for (mi, mission) in cfg.missions.iter().enumerate() {
        let name = cfg.mission_name(mi);
        writeln!(md, "## {name}: `{}`\n", mission.formula)?;
        write!(md, "| agent |")?;
        for (label, _) in maps {
            write!(md, " {label} |")?;
        }
        writeln!(md)?;
        writeln!(md, "|---|{}", "---:|".repeat(maps.len()))?;
        for (agent, label) in &rows {
            write!(md, "| {label} |")?;
            for (k, (map, _)) in maps.iter().enumerate() {
                let mut cells = Vec::new();
                for metric in METRICS {
                    let v = values(results, name, agent, k, |r| r.rate(metric));
                    let (m, s) = mean_std(&v);
                    writeln!(
                        csv,
                        "{name},{agent},{metric},{map},{m:.4},{s:.4},{}",
                        v.len()
                    )?;
                    cells.push(if v.len() > 1 {
                        format!("{:.1} ± {:.1}", 100.0 * m, 100.0 * s)
                    } else {
                        format!("{:.1}", 100.0 * m)
                    });
                }
                let v = values(results, name, agent, k, |r| r.success_steps);
                let (m, s) = mean_std(&v);
                writeln!(
                    csv,
                    "{name},{agent},success_steps,{map},{m:.4},{s:.4},{}",
                    v.len()
                )?;
                write!(md, " {} |", cells.join(" / "))?;
            }
            writeln!(md)?;
        }
        writeln!(md)?;
        // Episodes to 90 %: training success over the last 50 episodes.
        if !cfg.agents.is_empty() {
            writeln!(
                md,
                "Training episodes (and steps) until the success rate over the last 50 \
                 training episodes first reached 90 %, over the seeds that reached it:\n"
            )?;
        }
        for (agent, label) in rows.iter().filter(|(a, _)| a != PLANNER) {
            let runs: Vec<&RunResult> = results
                .iter()
                .filter(|r| r.mission == name && r.agent == *agent)
                .collect();
            let hit: Vec<(usize, u64)> =
                runs.iter().filter_map(|r| r.first_reaching(0.9)).collect();
            let eps: Vec<f64> = hit.iter().map(|h| h.0 as f64).collect();
            let steps: Vec<f64> = hit.iter().map(|h| h.1 as f64).collect();
            let (me, se) = mean_std(&eps);
            let (ms, _) = mean_std(&steps);
            writeln!(
                csv,
                "{name},{agent},episodes_to_90,{},{me:.4},{se:.4},{}",
                maps[0].0,
                hit.len()
            )?;
            let selected = runs
                .iter()
                .filter_map(|r| r.selected)
                .map(|v| format!("{} ({:.0} %)", v.steps, 100.0 * v.success))
                .collect::<Vec<_>>();
            let selected = if selected.is_empty() {
                String::new()
            } else {
                format!(
                    "; evaluated the agents of steps {} (their validation success)",
                    selected.join(", ")
                )
            };
            if hit.is_empty() {
                writeln!(
                    md,
                    "- {label}: not reached by any of {} seeds{selected}",
                    runs.len()
                )?;
            } else {
                writeln!(
                    md,
                    "- {label}: {me:.0} ± {se:.0} episodes ({ms:.0} steps), {} of {} \
                     seeds{selected}",
                    hit.len(),
                    runs.len()
                )?;
            }
        }
        validation_speed(&mut md, &mut csv, cfg, &rows, results, name, &maps[0].0)?;
        if !cfg.task_planner {
            continue;
        }
        let planner: Vec<&RunResult> = results
            .iter()
            .filter(|r| r.mission == name && r.agent == PLANNER)
            .collect();
        let failures: usize = planner
            .iter()
            .flat_map(|r| r.maps.iter().map(|m| m.plan_failures))
            .sum();
        let unexpected: usize = planner
            .iter()
            .flat_map(|r| r.maps.iter().map(|m| m.unexpected))
            .sum();
        let (replaced, driven) = planner
            .iter()
            .flat_map(|r| r.maps.iter().map(|m| m.shielded))
            .fold((0, 0), |(a, b), (c, d)| (a + c, b + d));
        let shield = if cfg.shield.enabled {
            format!(
                ", {replaced} of {driven} commands ({:.1} %) replaced by the shield",
                100.0 * replaced as f64 / driven.max(1) as f64
            )
        } else {
            ", no shield".into()
        };
        let tracked: usize = planner
            .iter()
            .flat_map(|r| r.maps.iter().map(|m| m.tracked))
            .sum();
        let shield = if cfg.planner.tracker_after > 0 {
            format!(
                "{shield}, {tracked} of {driven} commands ({:.1} %) given by the path tracker",
                100.0 * tracked as f64 / driven.max(1) as f64
            )
        } else {
            shield
        };
        writeln!(
            md,
            "- planner + learned control: {failures} episodes without a plan, {unexpected} \
             unforeseen automaton moves (each re-planned){shield}, all seeds and maps\n"
        )?;
        route_bounds(&mut md, cfg, &planner)?;
    }
    navrl_agents::checkpoint::write_atomic(&out.join("results.md"), md.as_bytes())?;
    navrl_agents::checkpoint::write_atomic(&out.join("results.csv"), csv.as_bytes())?;
    curves(&out.join("curves.png"), cfg, &rows, results)
        .map_err(|e| anyhow::anyhow!("curves.png: {e}"))?;
    trajectories(
        &out.join("trajectories"),
        cfg,
        maps,
        &rows,
        results,
        replays,
    )?;
    Ok(())
}

/// With `[validation]`: how soon each learning agent's greedy policy first scored 90 % on a
/// validation (training episodes finished by then, and steps), which the training curve's
/// exploring episodes do not show; `validation_episodes_to_90` and
/// `validation_steps_to_90` in `results.csv`, over the seeds that reached it.
fn validation_speed(
    md: &mut String,
    csv: &mut String,
    cfg: &MissionsConfig,
    rows: &[(String, String)],
    results: &[RunResult],
    mission: &str,
    train_map: &str,
) -> std::fmt::Result {
    if cfg.validation.every == 0 || cfg.agents.is_empty() {
        return Ok(());
    }
    writeln!(
        md,
        "\nTraining episodes (and steps) until a greedy validation first reached 90 % success, \
         over the seeds that reached it:\n"
    )?;
    for (agent, label) in rows.iter().filter(|(a, _)| a != PLANNER) {
        let runs: Vec<&RunResult> = results
            .iter()
            .filter(|r| r.mission == mission && r.agent == *agent)
            .collect();
        let hit: Vec<(usize, u64)> = runs
            .iter()
            .filter_map(|r| r.first_validation_reaching(0.9))
            .collect();
        let eps: Vec<f64> = hit.iter().map(|h| h.0 as f64).collect();
        let steps: Vec<f64> = hit.iter().map(|h| h.1 as f64).collect();
        let (me, se) = mean_std(&eps);
        let (ms, ss) = mean_std(&steps);
        let n = hit.len();
        writeln!(
            csv,
            "{mission},{agent},validation_episodes_to_90,{train_map},{me:.4},{se:.4},{n}"
        )?;
        writeln!(
            csv,
            "{mission},{agent},validation_steps_to_90,{train_map},{ms:.4},{ss:.4},{n}"
        )?;
        if hit.is_empty() {
            writeln!(md, "- {label}: not reached by any of {} seeds", runs.len())?;
        } else {
            writeln!(
                md,
                "- {label}: {me:.0} ± {se:.0} episodes ({ms:.0} ± {ss:.0} steps), {n} of {} \
                 seeds",
                runs.len()
            )?;
        }
    }
    writeln!(md)
}

fn curves(
    path: &Path,
    cfg: &MissionsConfig,
    rows: &[(String, String)],
    results: &[RunResult],
) -> DrawResult {
    write_atomically(path, |tmp| -> DrawResult {
        let n = cfg.missions.len().max(1);
        let root = BitMapBackend::new(tmp, (420 * n as u32, 380)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((1, n));
        let max_steps = results
            .iter()
            .filter_map(|r| r.curve.last().map(|c| c.0))
            .max()
            .unwrap_or(1)
            .max(1) as f64;
        for (mi, panel) in panels.iter().enumerate() {
            let name = cfg.mission_name(mi);
            let dots = results
                .iter()
                .any(|r| r.mission == name && !r.validations.is_empty());
            let caption = if dots {
                format!("{name}: training success (moving 50), dots: validations")
            } else {
                format!("{name}: training success (moving 50)")
            };
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, (FONT_FAMILY, 15))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(45)
                .build_cartesian_2d(0.0..max_steps, 0.0..1.0)?;
            chart
                .configure_mesh()
                .x_desc("training steps")
                .x_label_formatter(&|x| crate::experiment::report::steps_label(*x))
                .label_style((FONT_FAMILY, 11))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()?;
            for (ai, (agent, label)) in rows.iter().enumerate() {
                let (r, g, b) = COLORS[ai % COLORS.len()];
                let color = RGBColor(r, g, b);
                let mut first = true;
                for run in results
                    .iter()
                    .filter(|x| x.mission == name && x.agent == *agent && !x.curve.is_empty())
                {
                    let ys: Vec<f64> = run.curve.iter().map(|c| f64::from(u8::from(c.1))).collect();
                    let avg = crate::plots::moving_average(&ys, 50);
                    let s = chart.draw_series(LineSeries::new(
                        run.curve.iter().zip(&avg).map(|(c, y)| (c.0 as f64, *y)),
                        color.stroke_width(1),
                    ))?;
                    if first {
                        first = false;
                        s.label(label.clone()).legend(line_legend(color));
                    }
                    // The greedy validations, as dots on the same axes.
                    chart.draw_series(
                        run.validations
                            .iter()
                            .map(|v| Circle::new((v.steps as f64, v.success), 2, color.filled())),
                    )?;
                }
            }
            draw_legend(&mut chart, 11, 0.8, SeriesLabelPosition::UpperLeft)?;
        }
        root.present()?;
        Ok(())
    })
}

fn trajectories(
    dir: &Path,
    cfg: &MissionsConfig,
    maps: &[(String, Arc<Map>)],
    rows: &[(String, String)],
    results: &[RunResult],
    replays: &[(String, String, Vec<EpisodeReplay>)],
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    for (mi, _) in cfg.missions.iter().enumerate() {
        let name = cfg.mission_name(mi);
        for (agent, label) in rows {
            let Some((_, _, reps)) = replays.iter().find(|(m, a, _)| m == name && a == agent)
            else {
                continue;
            };
            let run = results
                .iter()
                .find(|r| r.mission == name && r.agent == *agent && r.seed == cfg.first_seed);
            for (k, ((map, m), replay)) in maps.iter().zip(reps).enumerate() {
                let steps = replay.steps.len().saturating_sub(1);
                let verdict = match replay.success {
                    Some(true) => "success",
                    _ if replay.ends_with("collision") => "collision",
                    _ if steps < cfg.eval_steps() => "violation",
                    _ => "timeout",
                };
                // One episode says little alone: the seed's rate on the map goes beside it.
                let rate = run.and_then(|r| r.maps.get(k)).map_or(String::new(), |r| {
                    format!(
                        "; seed {}: {:.0} % of {} episodes succeeded",
                        cfg.first_seed,
                        100.0 * r.success,
                        r.episodes
                    )
                });
                let title = format!("{name} on {map}: {label} ({verdict}, {steps} steps)");
                navrl_env::diffdrive::render::draw_replay_noted(
                    &m.world,
                    &m.regions,
                    replay,
                    &title,
                    &rate,
                    &dir.join(format!("{name}_{map}_{agent}.png")),
                )
                .map_err(|e| anyhow::anyhow!("trajectory picture: {e}"))?;
            }
        }
    }
    Ok(())
}

/// The task planner's first routes per map, and the share no controller could drive within
/// the evaluation limit even at the robot's top speed (a bound on every agent's success).
fn route_bounds(md: &mut String, cfg: &MissionsConfig, planner: &[&RunResult]) -> std::fmt::Result {
    let Some(first) = planner.first() else {
        return Ok(());
    };
    let rc = &cfg.environment.robot;
    let seconds = cfg.eval_steps() as f64 * rc.control_period;
    let reach = seconds * rc.max_wheel_speed * rc.wheel_radius;
    writeln!(
        md,
        "Planned routes (the task planner's first plan from each start), and the share longer than \
         the {reach:.1} m the robot covers in the evaluation limit ({seconds:.0} s) at its top speed:\n"
    )?;
    writeln!(md, "| map | mean route (m) | longest (m) | too long (%) |")?;
    writeln!(md, "|---|---:|---:|---:|")?;
    for (k, m) in first.maps.iter().enumerate() {
        let routes: Vec<f64> = planner
            .iter()
            .filter_map(|r| r.maps.get(k))
            .flat_map(|m| m.routes.iter().copied())
            .collect();
        if routes.is_empty() {
            writeln!(md, "| {} | | | |", m.map)?;
            continue;
        }
        let n = routes.len() as f64;
        let mean = routes.iter().sum::<f64>() / n;
        let longest = routes.iter().copied().fold(0.0, f64::max);
        let long = routes.iter().filter(|l| **l > reach).count() as f64;
        writeln!(
            md,
            "| {} | {mean:.1} | {longest:.1} | {:.1} |",
            m.map,
            100.0 * long / n
        )?;
    }
    writeln!(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_planner_row_is_left_out_without_the_task_planner() {
        let text = "task_planner = false\n[[missions]]\nname = \"m\"\nformula = \"F kitchen\"\n\
                    logic = \"ltlf\"\n\
                    [[agents]]\nname = \"a\"\n[agents.agent]\nalgorithm = \"ddpg\"\n";
        let mut cfg = super::super::parse_config(text, "x.toml").unwrap();
        cfg.validate().unwrap();
        assert_eq!(agents(&cfg), vec![("a".to_string(), "a".to_string())]);
        cfg.task_planner = true;
        assert_eq!(agents(&cfg).last().unwrap().0, PLANNER);
    }

    #[test]
    fn the_report_gives_the_episodes_to_a_90_percent_validation_over_the_seeds_reaching_it() {
        let text = "task_planner = false\nseeds = 2\n[validation]\nevery = 100\n\
                    [[missions]]\nname = \"m\"\nformula = \"F kitchen\"\nlogic = \"ltlf\"\n\
                    [[agents]]\nname = \"a\"\n[agents.agent]\nalgorithm = \"ddpg\"\n";
        let mut cfg = super::super::parse_config(text, "x.toml").unwrap();
        cfg.validate().unwrap();
        cfg.maps = vec!["train".into()];
        let row = |steps, success| super::super::validation::Row {
            steps,
            success,
            violation: 0.0,
            collision: 0.0,
            timeout: 1.0 - success,
        };
        let rates = super::super::MapRates {
            map: "train".into(),
            success: 0.9,
            timeout: 0.1,
            episodes: 10,
            ..Default::default()
        };
        let run = |seed, validations| RunResult {
            mission: "m".into(),
            agent: "a".into(),
            seed,
            steps: 300,
            train_seconds: 1.0,
            curve: (1..=30).map(|k| (10 * k, k > 10)).collect(),
            maps: vec![rates.clone()],
            config: String::new(),
            selected: Some(row(300, 0.9)),
            validations,
        };
        let results = [
            run(0, vec![row(100, 0.5), row(200, 0.9), row(300, 0.9)]),
            run(1, vec![row(100, 0.9), row(200, 0.2), row(300, 0.9)]),
        ];
        let out = std::env::temp_dir().join(format!("navrl-mreport-{}", std::process::id()));
        std::fs::create_dir_all(&out).unwrap();
        let train = Arc::new(Map::resolve("train").unwrap());
        write_all(&out, &cfg, &[("train".into(), train)], &results, &[]).unwrap();
        let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
        // Episodes finished by the first 90 % validation: 20 (at step 200) and 10 (at 100).
        assert!(
            csv.contains("m,a,validation_episodes_to_90,train,15.0000,7.0711,2\n"),
            "{csv}"
        );
        assert!(
            csv.contains("m,a,validation_steps_to_90,train,150.0000,70.7107,2\n"),
            "{csv}"
        );
        let md = std::fs::read_to_string(out.join("results.md")).unwrap();
        assert!(
            md.contains("- a: 15 ± 7 episodes (150 ± 71 steps), 2 of 2 seeds"),
            "{md}"
        );
        std::fs::remove_dir_all(&out).ok();
    }
}
