//! Planner + learned control on one map, pair by pair: for probing the planner's settings on
//! trained agents without running a whole `navrl experiment mapless`.
//!
//! ```text
//! cargo run --release -p navrl-runner --example planner_probe -- \
//!     CONFIG MAP AGENT_DIR SEED PAIRS [planner.KEY=VALUE ...] [--each] [--pictures DIR]
//! ```
//!
//! - `CONFIG`: an experiment config (`configs/mapless/experiment.toml`, or an output folder's
//!   `config.toml`); its `[environment]` and `[agent]` must be the ones `AGENT_DIR` was
//!   trained with.
//! - `MAP`: a map as in `maps = [...]` (`corridors`, `generated:corridors:3000001`, a file).
//! - `AGENT_DIR`: a DB-V agent folder of that experiment (`OUT/db_v/seedS`), trained with seed
//!   `SEED`.
//! - `PAIRS`: stored pairs, `A..B` (B excluded) or `I,J,K`.
//! - `planner.KEY=VALUE`: planner settings to override (TOML values: `planner.last_margin=0.1`,
//!   `planner.tracker_after=0`).
//! - `--each`: one line per pair (its outcome, steps, recoveries, commands the tracker gave).
//! - `--pictures DIR`: a picture of each pair's drive (`DIR/pairI.png`: the path, the last
//!   route's waypoints, the target).
//!
//! Prints the success count and the share of commands the path tracker gave.

use navrl_runner::experiment::eval::{EvalMaps, Outcome, run_pair};
use navrl_runner::experiment::{Reward, load_trained, parse_config};

fn main() -> anyhow::Result<()> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let each = args.iter().any(|a| a == "--each");
    args.retain(|a| a != "--each");
    let pictures = match args.iter().position(|a| a == "--pictures") {
        Some(k) if k + 1 < args.len() => {
            let dir = std::path::PathBuf::from(args.remove(k + 1));
            args.remove(k);
            std::fs::create_dir_all(&dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
            Some(dir)
        }
        Some(_) => anyhow::bail!("--pictures needs a folder"),
        None => None,
    };
    let (overrides, args): (Vec<String>, Vec<String>) =
        args.into_iter().partition(|a| a.starts_with("planner."));
    let [config, map, agent_dir, seed, pairs] = args.as_slice() else {
        anyhow::bail!(
            "usage: planner_probe CONFIG MAP AGENT_DIR SEED PAIRS [planner.KEY=VALUE ...] [--each] [--pictures DIR]"
        );
    };
    let text = std::fs::read_to_string(config).map_err(|e| anyhow::anyhow!("{config}: {e}"))?;
    let mut value: toml::Table =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{config}: {e}"))?;
    for o in &overrides {
        let (key, v) = o
            .strip_prefix("planner.")
            .and_then(|kv| kv.split_once('='))
            .ok_or_else(|| anyhow::anyhow!("{o}: expected planner.KEY=VALUE"))?;
        let v: toml::Value = toml::from_str::<toml::Table>(&format!("v = {v}"))
            .map_err(|e| anyhow::anyhow!("{o}: {e}"))?
            .remove("v")
            .expect("parsed");
        value
            .entry("planner")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| anyhow::anyhow!("{config}: planner is not a table"))?
            .insert(key.to_string(), v);
    }
    let mut cfg =
        parse_config(&toml::to_string(&value)?, config).map_err(|e| anyhow::anyhow!("{e}"))?;
    cfg.planner.validate().map_err(|e| anyhow::anyhow!(e))?;
    cfg.maps = vec![map.clone()];
    cfg.moving_maps = Vec::new();
    let seed: u64 = seed
        .parse()
        .map_err(|e| anyhow::anyhow!("SEED {seed}: {e}"))?;
    let pairs: Vec<usize> = match pairs.split_once("..") {
        Some((a, b)) => (a.parse()?..b.parse()?).collect(),
        None => pairs.split(',').map(str::parse).collect::<Result<_, _>>()?,
    };
    let mut trained = load_trained(&cfg, Reward::DbV, seed, std::path::Path::new(agent_dir))
        .ok_or_else(|| {
            anyhow::anyhow!(
                "{agent_dir}: no DB-V agent trained with {config}'s settings and seed {seed}"
            )
        })?;
    let mut maps = EvalMaps::load(&cfg)?;
    let (_, env, planner) = &mut maps.maps[0];
    let planner = planner.clone();
    let n = env.evaluation_pairs().len();
    let (mut ok, mut tracked, mut commands) = (0, 0, 0);
    for &i in &pairs {
        anyhow::ensure!(i < n, "pair {i}: {map} has {n} stored pairs");
        let (t, _) = run_pair(env, Some(&planner), &mut trained.agent, i, &cfg, false);
        ok += usize::from(t.outcome == Outcome::Success);
        tracked += t.tracked;
        commands += t.steps;
        if let Some(dir) = &pictures {
            let title = format!("{map}, pair {i}: {:?} after {} steps", t.outcome, t.steps);
            let pic = t.picture(env.world(), title, &cfg, (30, 90, 200));
            pic.write(&dir.join(format!("pair{i}.png")))
                .map_err(|e| anyhow::anyhow!("picture of pair {i}: {e}"))?;
        }
        if each {
            println!(
                "pair {i}: {:?} after {} steps, {} recoveries, {} tracked",
                t.outcome, t.steps, t.recoveries, t.tracked
            );
        }
    }
    println!(
        "{map}, seed {seed}: success {ok}/{} ({:.1} %), the tracker gave {tracked} of {commands} commands ({:.1} %)",
        pairs.len(),
        100.0 * ok as f64 / pairs.len().max(1) as f64,
        100.0 * tracked as f64 / commands.max(1) as f64
    );
    Ok(())
}
