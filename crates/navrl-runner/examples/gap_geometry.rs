//! Why agents turn back at narrow gaps: the geometry of the planned routes, per map.
//!
//! ```text
//! cargo run --release -p navrl-runner --example gap_geometry [--fallback M] [MAP ...]
//! ```
//!
//! For the first 300 stored pairs of each map (default: the five built-ins and three
//! held-out generated worlds), with the shipped planner settings (`configs/mapless/
//! experiment.toml`), prints:
//! - which inflation layer routed the pair (main 0.355 m, fallback 0.205 m, last 0.125 m);
//! - the least obstacle clearance along the route, and the share of routes that must enter the
//!   unsafe band (clearance under `task.d_safe` = 0.25 m from the robot's centre) or come
//!   within 0.10 m of it;
//! - the share of waypoint switches where the new waypoint is hidden: the straight line from
//!   the point where the robot switches (`reach` before the old waypoint) to the new one passes
//!   closer than the robot's radius to an obstacle, so the agent is told to drive at a wall.

use navrl_env::diffdrive::Vec2;
use navrl_runner::experiment::eval::EvalMaps;
use navrl_runner::experiment::{DEFAULT_CONFIG, parse_config};
use navrl_runner::planner;

fn main() -> anyhow::Result<()> {
    let mut cfg =
        parse_config(DEFAULT_CONFIG, "experiment.toml").map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    // `--fallback M`: another `planner.fallback_margin`.
    if let Some(i) = args.iter().position(|a| a == "--fallback") {
        let m: f64 = args
            .get(i + 1)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| anyhow::anyhow!("--fallback needs a number of metres"))?;
        cfg.planner.fallback_margin = Some(m);
        args.drain(i..=i + 1);
    }
    cfg.maps = if args.is_empty() {
        let mut m: Vec<String> = navrl_env::diffdrive::BUILTIN_MAPS
            .iter()
            .map(|s| (*s).to_string())
            .collect();
        m.extend(
            cfg.maps
                .iter()
                .filter(|x| x.starts_with("generated:"))
                .cloned(),
        );
        m
    } else {
        args
    };
    cfg.moving_maps.clear();
    let maps = EvalMaps::load(&cfg)?;
    let d_safe = cfg.environment.task.d_safe;
    let radius = cfg.environment.robot.footprint.bounding_radius();
    let pc = &cfg.planner;
    println!(
        "| map | routed main / fallback / last / none | least clearance, median (m) | routes entering d_safe (%) | within 0.10 m of it (%) | hidden next waypoints (%) |"
    );
    println!("|---|---|---:|---:|---:|---:|");
    for (name, env, pl) in &maps.maps {
        let world = env.world();
        let mut layers = [0usize; 4];
        let mut least = Vec::new();
        let (mut switches, mut hidden) = (0usize, 0usize);
        for p in env.evaluation_pairs().iter().take(cfg.episodes) {
            let Ok((path, r)) = pl.plan([p.start.x, p.start.y], [p.target.x, p.target.y]) else {
                layers[3] += 1;
                continue;
            };
            let k = if (r - (radius + pc.margin)).abs() < 1e-9 {
                0
            } else if pc
                .fallback_margin
                .is_some_and(|m| (r - (radius + m)).abs() < 1e-9)
            {
                1
            } else {
                2
            };
            layers[k] += 1;
            // Least clearance along the route, sampled every 2 cm (start and goal excluded:
            // their clearance is the task's).
            let samples = planner::waypoints(&path, 0.02);
            let n = samples.len();
            let c = samples[..n.saturating_sub(1)]
                .iter()
                .skip(5)
                .map(|q| world.clearance(Vec2::new(q[0], q[1]), 1.0))
                .fold(1.0, f64::min);
            least.push(c);
            // Waypoint switches.
            let wps = planner::waypoints(&path, pc.spacing);
            for w in wps.windows(2) {
                let (a, b) = (Vec2::new(w[0][0], w[0][1]), Vec2::new(w[1][0], w[1][1]));
                // The switching point: `reach` before the old waypoint, along the route.
                let Some(i) = samples
                    .iter()
                    .position(|q| (Vec2::new(q[0], q[1]) - a).norm() < pc.reach)
                else {
                    continue;
                };
                let s = Vec2::new(samples[i][0], samples[i][1]);
                switches += 1;
                let steps = ((b - s).norm() / 0.02).ceil() as usize;
                let blocked = (0..=steps).any(|j| {
                    let q = s + (b - s) * (j as f64 / steps.max(1) as f64);
                    world.clearance(q, 1.0) < radius
                });
                hidden += usize::from(blocked);
            }
        }
        least.sort_by(f64::total_cmp);
        let med = least.get(least.len() / 2).copied().unwrap_or(f64::NAN);
        let frac = |f: &dyn Fn(f64) -> bool| {
            100.0 * least.iter().filter(|c| f(**c)).count() as f64 / least.len().max(1) as f64
        };
        println!(
            "| {name} | {} / {} / {} / {} | {med:.3} | {:.1} | {:.1} | {:.1} |",
            layers[0],
            layers[1],
            layers[2],
            layers[3],
            frac(&|c| c < d_safe),
            frac(&|c| c < d_safe + 0.1),
            100.0 * hidden as f64 / switches.max(1) as f64
        );
    }
    Ok(())
}
