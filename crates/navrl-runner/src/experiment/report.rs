//! The experiment's report: `results.md` and `results.csv` (mean ± standard deviation over
//! seeds, in percent), `success.png` (grouped bars with the spread as whiskers, like the
//! poster's Figure 11), `curves.png` (moving-average success and collision rates and return
//! per training episode, one line per seed), and `trajectories/` (the same start and target
//! driven by DB, DB-V and planner + DB-V, like Figures 12–14). Every file is written
//! atomically; text uses the bundled DejaVu Sans.

use super::eval::{EvalMaps, MapResult, Outcome, run_pair};
use super::{CurveRow, ExperimentConfig, Reward, Trained};
use crate::plots::{draw_legend, line_legend};
use navrl_env::render::{FONT_FAMILY, register_fonts, write_atomically};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// One number read from a result or a curve row.
type Metric<T> = fn(&T) -> f64;

type DrawResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// The three rows of the table, in order, with display names and colours.
pub const AGENTS: [(&str, &str, (u8, u8, u8)); 3] = [
    ("db", "DB", (214, 96, 77)),
    ("db_v", "DB-V", (67, 147, 195)),
    ("planner_db_v", "planner + DB-V", (90, 174, 97)),
];

/// Writes the learning curve as CSV.
pub fn write_curve_csv(path: &Path, rows: &[CurveRow]) -> anyhow::Result<()> {
    let mut s = String::from("episode,global_step,return,length,success,collision,q_mean\n");
    for r in rows {
        writeln!(
            s,
            "{},{},{:.4},{},{},{},{:.4}",
            r.episode,
            r.steps,
            r.ret,
            r.length,
            u8::from(r.success),
            u8::from(r.collision),
            r.q_mean
        )?;
    }
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    navrl_agents::checkpoint::write_atomic(path, s.as_bytes())?;
    Ok(())
}

/// Reads [`write_curve_csv`]'s file back; the error names the line.
pub fn read_curve_csv(path: &Path) -> anyhow::Result<Vec<CurveRow>> {
    let text = std::fs::read_to_string(path)?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let bad = || anyhow::anyhow!("{}:{}: not a curve row", path.display(), i + 1);
        if f.len() != 7 {
            return Err(bad());
        }
        rows.push(CurveRow {
            episode: f[0].parse().map_err(|_| bad())?,
            steps: f[1].parse().map_err(|_| bad())?,
            ret: f[2].parse().map_err(|_| bad())?,
            length: f[3].parse().map_err(|_| bad())?,
            success: f[4] == "1",
            collision: f[5] == "1",
            q_mean: f[6].parse().map_err(|_| bad())?,
        });
    }
    Ok(rows)
}

/// A training-steps tick label in thousands: `"250k"`, and one decimal below 10k where the
/// tick is not a whole thousand (`"2.5k"`), so the ticks of short runs stay distinct.
pub fn steps_label(x: f64) -> String {
    let k = x / 1000.0;
    if x.abs() >= 10_000.0 || k.fract() == 0.0 {
        format!("{k:.0}k")
    } else {
        format!("{k:.1}k")
    }
}

/// Mean and (sample) standard deviation.
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64
    } else {
        0.0
    };
    (m, var.sqrt())
}

/// One rate of every seed of `agent` on map `k`.
fn rates(
    results: &[(String, u64, Vec<MapResult>)],
    agent: &str,
    k: usize,
    f: fn(&MapResult) -> f64,
) -> Vec<f64> {
    results
        .iter()
        .filter(|(a, _, _)| a == agent)
        .map(|(_, _, r)| f(&r[k]))
        .collect()
}

/// The timeouts that came within `near` metres of the target, of all timeouts,
/// summed over seeds per agent and map, in `md`; their rate per episode (mean and sd over
/// seeds) in `csv` as metric `near_miss`.
fn near_miss_table(
    md: &mut String,
    csv: &mut String,
    names: &[String],
    results: &[(String, u64, Vec<MapResult>)],
    near: f64,
) -> anyhow::Result<()> {
    writeln!(
        md,
        "## timeouts near the target\n\nTimed-out episodes in which the robot's centre came within {near:.2} m of the target (it found the target but did not settle on it), of all timeouts, summed over seeds; the other timeouts stalled farther off.\n"
    )?;
    write!(md, "| agent |")?;
    for n in names {
        write!(md, " {n} |")?;
    }
    writeln!(md)?;
    writeln!(md, "|---|{}", "---:|".repeat(names.len()))?;
    for (agent, label, _) in AGENTS {
        write!(md, "| {label} |")?;
        for (k, n) in names.iter().enumerate() {
            let mine = || {
                results
                    .iter()
                    .filter(|(a, _, _)| a == agent)
                    .map(|r| &r.2[k])
            };
            let near: usize = mine().map(|m| m.near_misses).sum();
            let timeouts: usize = mine()
                .map(|m| {
                    m.outcomes
                        .iter()
                        .filter(|o| **o == Outcome::Timeout)
                        .count()
                })
                .sum();
            write!(md, " {near} of {timeouts} |")?;
            let v = rates(results, agent, k, |m| {
                m.near_misses as f64 / m.episodes.max(1) as f64
            });
            let (m, sd) = mean_std(&v);
            writeln!(csv, "{agent},near_miss,{n},{m:.4},{sd:.4},{}", v.len()).ok();
        }
        writeln!(md)?;
    }
    writeln!(md)?;
    Ok(())
}

/// The upper edges of [`detour_table`]'s retreat bins, metres (the last bin has none).
const RETREAT_EDGES: [f64; 3] = [0.5, 2.0, 4.0];

/// Success by what each pair's route asks of a mapless agent ([`super::eval::Detour`]), on
/// the static maps: the pairs whose target is in sight from the start, then the others by how
/// far the shortest route must lead away from the target. A table of DB-V's success per bin
/// in `md`; every agent's per-bin success (mean and sd over seeds) in `csv` as metrics
/// `success_in_sight` and `success_retreat_LO_HI` (hidden targets; `HI` is `inf` for the
/// last bin).
fn detour_table(
    md: &mut String,
    csv: &mut String,
    cfg: &ExperimentConfig,
    maps: &EvalMaps,
    results: &[(String, u64, Vec<MapResult>)],
) -> anyhow::Result<()> {
    let n_bins = RETREAT_EDGES.len() + 2;
    let bin_of = |d: &super::eval::Detour| {
        if d.in_sight {
            0
        } else {
            1 + RETREAT_EDGES
                .iter()
                .take_while(|&&e| d.retreat >= e)
                .count()
        }
    };
    // (markdown header, csv metric) per bin.
    let labels: Vec<(String, String)> = (0..n_bins)
        .map(|b| {
            if b == 0 {
                return ("target in sight".into(), "success_in_sight".into());
            }
            let lo = if b == 1 { 0.0 } else { RETREAT_EDGES[b - 2] };
            match RETREAT_EDGES.get(b - 1) {
                Some(hi) if b == 1 => (
                    format!("hidden, retreat < {hi} m"),
                    format!("success_retreat_{lo}_{hi}"),
                ),
                Some(hi) => (
                    format!("hidden, retreat {lo}–{hi} m"),
                    format!("success_retreat_{lo}_{hi}"),
                ),
                None => (
                    format!("hidden, retreat ≥ {lo} m"),
                    format!("success_retreat_{lo}_inf"),
                ),
            }
        })
        .collect();
    let detours = maps.detours(cfg);
    writeln!(
        md,
        "## DB-V's success by what the route asks of a mapless agent\n\n\
         A mapless agent sees the laser and the target's distance and bearing. Pairs whose target is in sight from the start (the straight segment clear of obstacles) need no search; where it is hidden, the shortest route (Theta* on the least inflated layer) may first have to lead away from the target (the greatest rise of the straight-line distance above its lowest value so far), out of a local minimum of that distance, without the agent seeing which way round leads on. Static maps; cells: DB-V's success rate, mean ± sd over seeds, in the pairs of that bin (their number in brackets); `results.csv` has every agent's (`success_in_sight`, `success_retreat_LO_HI`).\n"
    )?;
    write!(md, "| map |")?;
    for (head, _) in &labels {
        write!(md, " {head} |")?;
    }
    writeln!(md)?;
    writeln!(md, "|---|{}", "---:|".repeat(n_bins))?;
    for (k, per_pair) in detours.iter().enumerate() {
        let name = &maps.maps[k].0;
        write!(md, "| {name} |")?;
        for (b, (_, metric)) in labels.iter().enumerate() {
            let pairs: Vec<usize> = (0..per_pair.len())
                .filter(|&i| per_pair[i].as_ref().is_some_and(|d| bin_of(d) == b))
                .collect();
            for (agent, _, _) in AGENTS {
                let v: Vec<f64> = results
                    .iter()
                    .filter(|(a, _, _)| a == agent)
                    .map(|(_, _, r)| {
                        let o = &r[k].outcomes;
                        let won = pairs
                            .iter()
                            .filter(|&&i| o.get(i) == Some(&Outcome::Success))
                            .count();
                        won as f64 / pairs.len().max(1) as f64
                    })
                    .collect();
                if pairs.is_empty() || v.is_empty() {
                    if agent == "db_v" {
                        write!(md, " – |")?;
                    }
                    continue;
                }
                let (m, sd) = mean_std(&v);
                writeln!(csv, "{agent},{metric},{name},{m:.4},{sd:.4},{}", v.len()).ok();
                if agent == "db_v" {
                    write!(
                        md,
                        " {:.1} ± {:.1} ({}) |",
                        100.0 * m,
                        100.0 * sd,
                        pairs.len()
                    )?;
                }
            }
        }
        writeln!(md)?;
    }
    writeln!(md)?;
    Ok(())
}

/// Writes every report file into `out`.
pub fn write_all(
    out: &Path,
    cfg: &ExperimentConfig,
    maps: &mut EvalMaps,
    trained: &[Trained],
    results: &[(String, u64, Vec<MapResult>)],
) -> anyhow::Result<()> {
    register_fonts();
    // Reported by label (a file by its stem), never by the path given.
    let names: Vec<String> = maps.maps.iter().map(|m| m.0.clone()).collect();
    // Tables.
    let metrics: [(&str, Metric<MapResult>); 5] = [
        ("success", |r| r.success_rate),
        ("collision", |r| r.collision_rate),
        ("timeout", |r| r.timeout_rate),
        ("path_length_m", |r| r.mean_path_length),
        ("time_s", |r| r.mean_time),
    ];
    let mut csv = String::from("agent,metric,map,mean,std,seeds\n");
    let mut md = String::new();
    writeln!(
        md,
        "# Mapless navigation: DB vs DB-V vs planner + DB-V\n\n{} seeds per agent, {} training steps each, {} evaluation episodes per map (stored pairs, greedy, laser noise off). Cells: mean ± standard deviation over seeds.\n",
        cfg.seeds, cfg.steps, cfg.episodes
    )?;
    for (metric, f) in metrics {
        let pct = !metric.contains('_');
        writeln!(
            md,
            "## {}{}\n",
            metric.replace('_', " "),
            if pct { " rate (%)" } else { "" }
        )?;
        write!(md, "| agent |")?;
        for (k, n) in names.iter().enumerate() {
            write!(md, " {n}{} |", if k == 0 { first_note(cfg) } else { "" })?;
        }
        writeln!(md)?;
        writeln!(md, "|---|{}", "---:|".repeat(names.len()))?;
        for (agent, label, _) in AGENTS {
            write!(md, "| {label} |")?;
            for (k, n) in names.iter().enumerate() {
                let v = rates(results, agent, k, f);
                let (m, s) = mean_std(&v);
                writeln!(csv, "{agent},{metric},{n},{m:.4},{s:.4},{}", v.len()).ok();
                if pct {
                    // The worst seed: the least successful, the most colliding or timing out.
                    let worst = if metric == "success" {
                        v.iter().copied().fold(f64::INFINITY, f64::min)
                    } else {
                        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                    };
                    if v.len() > 1 {
                        write!(
                            md,
                            " {:.1} ± {:.1} (worst {:.1}) |",
                            100.0 * m,
                            100.0 * s,
                            100.0 * worst
                        )?;
                    } else {
                        write!(md, " {:.1} ± {:.1} |", 100.0 * m, 100.0 * s)?;
                    }
                } else {
                    write!(md, " {m:.2} ± {s:.2} |")?;
                }
            }
            writeln!(md)?;
        }
        writeln!(md)?;
    }
    near_miss_table(
        &mut md,
        &mut csv,
        &names,
        results,
        super::eval::near_miss_distance(cfg),
    )?;
    let failures: usize = results
        .iter()
        .filter(|(a, _, _)| a == "planner_db_v")
        .flat_map(|(_, _, r)| r.iter().map(|m| m.plan_failures))
        .sum();
    let recoveries: usize = results
        .iter()
        .filter(|(a, _, _)| a == "planner_db_v")
        .flat_map(|(_, _, r)| r.iter().map(|m| m.recoveries))
        .sum();
    writeln!(
        md,
        "Planner failures (no path after inflation), all seeds and maps: {failures}. Recoveries (back out and re-plan after {} steps without progress): {recoveries}.\n",
        cfg.planner.replan_steps
    )?;
    if cfg.planner.shield {
        let (shielded, commands) = results
            .iter()
            .filter(|(a, _, _)| a == "planner_db_v")
            .flat_map(|(_, _, r)| r.iter().map(|m| (m.shielded, m.commands)))
            .fold((0, 0), |(s, c), (a, b)| (s + a, c + b));
        writeln!(
            md,
            "Collision shield (`planner.shield`, {} m berth): replaced {shielded} of {commands} planner + DB-V commands ({:.2} %).\n",
            cfg.planner.shield_margin,
            100.0 * shielded as f64 / commands.max(1) as f64
        )?;
    }
    if cfg.planner.tracker_after > 0 {
        // Per map, over every seed: how much of planner + DB-V the tracker drove.
        let mut per_map: Vec<(String, usize, usize)> = Vec::new();
        for m in results
            .iter()
            .filter(|(a, _, _)| a == "planner_db_v")
            .flat_map(|(_, _, r)| r)
        {
            match per_map.iter_mut().find(|(n, _, _)| *n == m.map) {
                Some(e) => (e.1, e.2) = (e.1 + m.tracked, e.2 + m.commands),
                None => per_map.push((m.map.clone(), m.tracked, m.commands)),
            }
        }
        let share = |t: usize, c: usize| 100.0 * t as f64 / c.max(1) as f64;
        let (t, c) = per_map
            .iter()
            .fold((0, 0), |(t, c), (_, a, b)| (t + a, c + b));
        let maps: Vec<String> = per_map
            .iter()
            .map(|(n, t, c)| format!("{n} {:.2} %", share(*t, *c)))
            .collect();
        writeln!(
            md,
            "Path tracker (`planner.tracker_after` = {}: from that recovery of an episode on, pure pursuit drives the first {} m of each re-planned route, {} m more per further recovery, and every stretch within {} m of an obstacle): gave {t} of {c} planner + DB-V commands ({:.2} %; {}).\n",
            cfg.planner.tracker_after,
            cfg.planner.tracker_distance,
            cfg.planner.tracker_distance,
            cfg.planner.tracker_clearance,
            share(t, c),
            maps.join(", ")
        )?;
    }
    let limit = cfg.eval_steps();
    writeln!(
        md,
        "Planned routes (Theta*, the planner's inflation) of the evaluated pairs, and the share that cannot be driven within the evaluation limit of {limit} steps ({:.0} s) even at the robot's top speed of {:.2} m/s (a bound on every agent's success):\n",
        limit as f64 * cfg.environment.robot.control_period,
        cfg.environment.robot.max_linear_speed()
    )?;
    writeln!(md, "| map | mean route (m) | longest (m) | too long (%) |")?;
    writeln!(md, "|---|---:|---:|---:|")?;
    for r in maps.routes(cfg) {
        writeln!(
            md,
            "| {} | {:.2} | {:.2} | {:.1} |",
            r.map,
            r.mean_length,
            r.max_length,
            100.0 * r.too_long
        )?;
    }
    writeln!(md)?;
    detour_table(&mut md, &mut csv, cfg, maps, results)?;
    let per_10k: Vec<f64> = trained
        .iter()
        .filter(|t| t.agent.steps() > 0)
        .map(|t| 1e4 * t.seconds / t.agent.steps() as f64)
        .collect();
    if !per_10k.is_empty() {
        let (m, _) = mean_std(&per_10k);
        let lo = per_10k.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = per_10k.iter().copied().fold(0.0, f64::max);
        writeln!(
            md,
            "Wall time per 10k training steps: {m:.1} s on average ({lo:.1}–{hi:.1} s); training {} steps per agent takes about {:.0} min.\n",
            cfg.steps,
            m * cfg.steps as f64 / 1e4 / 60.0
        )?;
    }
    writeln!(md, "Training time per agent (s):")?;
    for t in trained {
        writeln!(
            md,
            "- {} seed {}: {:.0} s for {} steps ({:.0} steps/s)",
            t.reward.name(),
            t.seed,
            t.seconds,
            t.agent.steps(),
            t.agent.steps() as f64 / t.seconds
        )?;
    }
    navrl_agents::checkpoint::write_atomic(&out.join("results.md"), md.as_bytes())?;
    navrl_agents::checkpoint::write_atomic(&out.join("results.csv"), csv.as_bytes())?;
    bar_chart(&out.join("success.png"), &names, first_note(cfg), results)
        .map_err(|e| anyhow::anyhow!("success.png: {e}"))?;
    curves(&out.join("curves.png"), trained).map_err(|e| anyhow::anyhow!("curves.png: {e}"))?;
    trajectories(&out.join("trajectories"), cfg, maps, trained, results)?;
    Ok(())
}

/// How the first evaluation map's column is headed: the training map, a generated world of
/// the kind trained on (a distribution of worlds), or nothing (any other map).
fn first_note(cfg: &ExperimentConfig) -> &'static str {
    let env = &cfg.environment;
    let first = cfg.maps.first().map_or("", String::as_str);
    if first == env.map {
        " (training map)"
    } else if (env.map.starts_with("generated:") || !env.maps.is_empty())
        && first.starts_with("generated:")
    {
        " (unseen, training kind)"
    } else {
        ""
    }
}

fn bar_chart(
    path: &Path,
    maps: &[String],
    first: &str,
    results: &[(String, u64, Vec<MapResult>)],
) -> DrawResult {
    write_atomically(path, |tmp| -> DrawResult {
        let width = (150 * maps.len() as u32).max(1000);
        let root = BitMapBackend::new(tmp, (width, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let n = maps.len() as f64;
        // The first column's note goes in the caption: under the bar it overran the next label.
        let caption = if first.is_empty() {
            "Success rate on the stored start/target pairs".to_string()
        } else {
            format!(
                "Success rate on the stored start/target pairs (* {}: {})",
                maps.first().map_or("", String::as_str),
                first.trim().trim_start_matches('(').trim_end_matches(')')
            )
        };
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, (FONT_FAMILY, 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..n, 0.0..125.0)?;
        let labels: Vec<String> = maps
            .iter()
            .enumerate()
            .map(|(k, m)| {
                if k == 0 && !first.is_empty() {
                    format!("{m} *")
                } else {
                    m.clone()
                }
            })
            .collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(maps.len() * 2 + 1)
            .x_label_formatter(&|x| {
                let k = x.floor() as usize;
                if (x - x.floor() - 0.5).abs() < 1e-6 && k < labels.len() {
                    labels[k].clone()
                } else {
                    String::new()
                }
            })
            .y_desc("success (%)")
            .y_label_formatter(&|y| {
                if *y <= 100.0 {
                    format!("{y:.0}")
                } else {
                    String::new()
                }
            })
            .label_style((FONT_FAMILY, 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let width = 0.8 / AGENTS.len() as f64;
        for (a, (agent, label, c)) in AGENTS.iter().enumerate() {
            let color = RGBColor(c.0, c.1, c.2);
            let mut bars = Vec::new();
            let mut whiskers = Vec::new();
            for k in 0..maps.len() {
                let v = rates(results, agent, k, |r| r.success_rate);
                if v.is_empty() {
                    continue;
                }
                let (m, s) = mean_std(&v);
                let x0 = k as f64 + 0.1 + a as f64 * width;
                bars.push(Rectangle::new(
                    [(x0, 0.0), (x0 + width * 0.95, 100.0 * m)],
                    color.filled(),
                ));
                let xc = x0 + width * 0.475;
                let (lo, hi) = ((100.0 * (m - s)).max(0.0), (100.0 * (m + s)).min(100.0));
                whiskers.push(PathElement::new(
                    vec![(xc, lo), (xc, hi)],
                    BLACK.stroke_width(2),
                ));
            }
            chart
                .draw_series(bars)?
                .label(*label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 14, y + 6)], color.filled())
                });
            chart.draw_series(whiskers)?;
        }
        draw_legend(&mut chart, 14, 0.9, SeriesLabelPosition::UpperRight)?;
        root.present()?;
        Ok(())
    })
}

fn curves(path: &Path, trained: &[Trained]) -> DrawResult {
    write_atomically(path, |tmp| -> DrawResult {
        let root = BitMapBackend::new(tmp, (1200, 400)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((1, 3));
        let max_steps = trained
            .iter()
            .map(|t| t.agent.steps())
            .max()
            .unwrap_or(1)
            .max(1) as f64;
        let series: [(&str, Metric<CurveRow>); 3] = [
            ("success rate (moving 50 episodes)", |r| {
                f64::from(u8::from(r.success))
            }),
            ("collision rate (moving 50 episodes)", |r| {
                f64::from(u8::from(r.collision))
            }),
            ("return (moving 50 episodes)", |r| r.ret),
        ];
        for (panel, (title, f)) in panels.iter().zip(series) {
            let all: Vec<Vec<f64>> = trained
                .iter()
                .map(|t| {
                    crate::plots::moving_average(&t.curve.iter().map(f).collect::<Vec<_>>(), 50)
                })
                .collect();
            let lo = all.iter().flatten().copied().fold(f64::INFINITY, f64::min);
            let hi = all
                .iter()
                .flatten()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            let (lo, hi) = if lo.is_finite() && hi > lo {
                (lo, hi)
            } else {
                (0.0, 1.0)
            };
            let mut chart = ChartBuilder::on(panel)
                .caption(title, (FONT_FAMILY, 16))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..max_steps, lo..hi)?;
            chart
                .configure_mesh()
                .x_desc("training steps")
                .x_label_formatter(&|x| steps_label(*x))
                .label_style((FONT_FAMILY, 12))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()?;
            for (t, ys) in trained.iter().zip(&all) {
                let c = if t.reward == Reward::Db {
                    AGENTS[0].2
                } else {
                    AGENTS[1].2
                };
                let color = RGBColor(c.0, c.1, c.2);
                let name = format!(
                    "{} seed {}",
                    if t.reward == Reward::Db { "DB" } else { "DB-V" },
                    t.seed
                );
                chart
                    .draw_series(LineSeries::new(
                        t.curve.iter().zip(ys).map(|(r, y)| (r.steps as f64, *y)),
                        color.stroke_width(1),
                    ))?
                    .label(name)
                    .legend(line_legend(color));
            }
            draw_legend(&mut chart, 11, 0.8, SeriesLabelPosition::UpperLeft)?;
        }
        root.present()?;
        Ok(())
    })
}

/// Picks, per map, a pair where DB fails and DB-V succeeds (else one where the planner helps,
/// else pair 0) for the first seed, and draws it for each of the three agents; then draws how
/// the first seed fails: planner + DB-V's first failed pair, DB-V's first timeout and its
/// first collision.
fn trajectories(
    dir: &Path,
    cfg: &ExperimentConfig,
    maps: &mut EvalMaps,
    trained: &[Trained],
    results: &[(String, u64, Vec<MapResult>)],
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    let first = |agent: &str| {
        results
            .iter()
            .find(|(a, _, _)| a == agent)
            .map(|(_, _, r)| r)
    };
    let (Some(db), Some(dbv), Some(pl)) = (first("db"), first("db_v"), first("planner_db_v"))
    else {
        return Ok(());
    };
    let agent_of = |r: Reward| {
        trained
            .iter()
            .find(|t| t.reward == r)
            .map(|t| t.agent.clone())
    };
    let (Some(mut a_db), Some(mut a_dbv)) = (agent_of(Reward::Db), agent_of(Reward::DbV)) else {
        return Ok(());
    };
    for (k, (name, env, planner)) in maps.maps.iter_mut().enumerate() {
        let o = |r: &Vec<MapResult>, i: usize| r[k].outcomes.get(i).copied();
        let n = db[k].outcomes.len();
        let pick = (0..n)
            .find(|&i| o(db, i) != Some(Outcome::Success) && o(dbv, i) == Some(Outcome::Success))
            .or_else(|| {
                (0..n).find(|&i| {
                    o(dbv, i) != Some(Outcome::Success) && o(pl, i) == Some(Outcome::Success)
                })
            })
            .unwrap_or(0);
        let mut runs = vec![
            (
                "db",
                "",
                pick,
                run_pair(env, None, &mut a_db, pick, cfg, false).0,
            ),
            (
                "db_v",
                "",
                pick,
                run_pair(env, None, &mut a_dbv, pick, cfg, false).0,
            ),
            (
                "planner_db_v",
                "",
                pick,
                run_pair(env, Some(&*planner), &mut a_dbv, pick, cfg, false).0,
            ),
        ];
        // How the planner + DB-V agent fails, when it does (the first failed pair).
        if let Some(fail) = (0..n).find(|&i| o(pl, i).is_some_and(|x| x != Outcome::Success)) {
            let trace = run_pair(env, Some(&*planner), &mut a_dbv, fail, cfg, false).0;
            runs.push(("planner_db_v", "_failure", fail, trace));
        }
        // How DB-V alone fails, when it does: its first timeout and its first collision.
        for (kind, suffix) in [
            (Outcome::Timeout, "_timeout"),
            (Outcome::Collision, "_collision"),
        ] {
            if let Some(fail) = (0..n).find(|&i| o(dbv, i) == Some(kind)) {
                let trace = run_pair(env, None, &mut a_dbv, fail, cfg, false).0;
                runs.push(("db_v", suffix, fail, trace));
            }
        }
        // (agent, file name suffix, pair, trace)
        for (agent, suffix, pair, trace) in runs {
            let (_, label, c) = AGENTS
                .iter()
                .find(|x| x.0 == agent)
                .copied()
                .expect("known agent");
            let outcome = match trace.outcome {
                Outcome::Success => "success",
                Outcome::Collision => "collision",
                Outcome::Timeout => "timeout",
            };
            let title = format!(
                "{name}, pair {pair}: {label} ({outcome}, {} steps)",
                trace.steps
            );
            let pic = trace.picture(env.world(), title, cfg, c);
            pic.write(&dir.join(format!("{name}_pair{pair}_{agent}{suffix}.png")))
                .map_err(|e| anyhow::anyhow!("trajectory picture: {e}"))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::{DEFAULT_CONFIG, POSTER_CONFIG, parse_config};
    use super::{first_note, steps_label};

    #[test]
    fn step_ticks_of_short_runs_stay_distinct() {
        let ticks: Vec<String> = [0.0, 500.0, 1000.0, 2500.0, 250_000.0]
            .map(steps_label)
            .to_vec();
        assert_eq!(ticks, ["0k", "0.5k", "1k", "2.5k", "250k"]);
    }

    #[test]
    fn the_first_column_is_called_the_training_map_or_its_kind_only_when_it_is() {
        let generated = parse_config(DEFAULT_CONFIG, "experiment.toml").unwrap();
        assert_eq!(first_note(&generated), " (unseen, training kind)");
        let poster = parse_config(POSTER_CONFIG, "poster.toml").unwrap();
        assert_eq!(first_note(&poster), " (training map)");
        // A shipped test map first, after training on generated worlds: no note.
        let mut other = generated;
        other.maps = vec!["rooms".into(), "corridors".into()];
        assert_eq!(first_note(&other), "");
    }
}
