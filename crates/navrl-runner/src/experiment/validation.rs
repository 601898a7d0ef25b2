//! Model selection during training, on held-out worlds (as Stable-Baselines3's
//! `EvalCallback` keeps `best_model`): every `validation.every` steps the agent drives the
//! first `validation.episodes` stored pairs of each `validation.maps` world greedily, alone
//! (no planner), noise off, at the evaluation step limit (`eval_max_steps`: generated worlds
//! are up to 15 m across, and their long routes do not fit the training limit); after training the agent with the
//! highest validation success rate is the one kept (the later one on a tie, the last one when
//! validation is off).
//!
//! Why: DDPG/TD3 on a distribution of worlds does not improve monotonically; in the one-seed
//! study of session 6 the training success of one agent rose to 80 % at 80k steps and fell to
//! 20 % by 120k (`bench-notes/ddpg.md`), and the agent evaluated was the last. The validation
//! worlds are generated worlds of their own seeds, never the test maps
//! ([`check_validation_maps`]), so selecting on them does not peek at the test.

use super::eval::{Outcome, run_pair};
use super::{ExperimentConfig, TEST_MAPS};
use navrl_agents::ddpg::{Ddpg, DdpgNetworks};
use navrl_env::diffdrive::DiffDrive;
use navrl_env::diffdrive::Map;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The `[validation]` section of an experiment config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ValidationConfig {
    /// Validate every this many training steps (0: never; keep the last agent). Default 0.
    pub every: u64,
    /// The held-out worlds (map names as in `maps`; generated worlds of seeds of their own).
    /// Default three generated worlds, one per kind, seeds 2000001–2000003.
    pub maps: Vec<String>,
    /// Stored pairs driven per world (at most the stored 300). Default 30.
    pub episodes: usize,
}

impl Default for ValidationConfig {
    fn default() -> Self {
        Self {
            every: 0,
            maps: [
                "generated:rooms:2000001",
                "generated:corridors:2000002",
                "generated:clutter:2000003",
            ]
            .map(String::from)
            .to_vec(),
            episodes: 30,
        }
    }
}

/// One validation of a training run (a row of `validation.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ValidationRow {
    /// Training steps at the validation.
    pub steps: u64,
    /// Success rate over every validation episode.
    pub success: f64,
    /// Collision rate.
    pub collision: f64,
    /// Timeout rate.
    pub timeout: f64,
}

/// The validation worlds of one training run and the best agent seen.
pub struct Validator {
    worlds: Vec<DiffDrive>,
    cfg: ExperimentConfig,
    next: u64,
    /// Every validation so far.
    pub rows: Vec<ValidationRow>,
    best: Option<(ValidationRow, DdpgNetworks)>,
}

impl std::fmt::Debug for Validator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Validator")
            .field("worlds", &self.worlds.len())
            .field("rows", &self.rows)
            .finish_non_exhaustive()
    }
}

/// Checks that no validation world is a shipped test map or one of the evaluation maps.
pub fn check_validation_maps(cfg: &ExperimentConfig) -> Result<(), String> {
    let v = &cfg.validation;
    if v.every == 0 {
        return Ok(());
    }
    if v.maps.is_empty() || v.episodes == 0 {
        return Err("validation: maps and episodes must not be empty when every > 0".into());
    }
    for m in &v.maps {
        if TEST_MAPS.contains(&m.as_str()) {
            return Err(format!(
                "validation.maps: `{m}` is a shipped test map: selecting the agent on it would peek at the test"
            ));
        }
        if let Some(e) = cfg.maps.iter().chain(&cfg.moving_maps).find(|e| *e == m) {
            return Err(format!(
                "validation.maps: `{m}` is also an evaluation map (`{e}`): validation worlds must be held out"
            ));
        }
    }
    Ok(())
}

impl Validator {
    /// The validator of `cfg`, or `None` when `validation.every` is 0.
    pub fn new(cfg: &ExperimentConfig) -> anyhow::Result<Option<Self>> {
        let v = &cfg.validation;
        if v.every == 0 {
            return Ok(None);
        }
        check_validation_maps(cfg).map_err(|e| anyhow::anyhow!(e))?;
        let mut worlds = Vec::with_capacity(v.maps.len());
        for name in &v.maps {
            let map =
                Map::resolve(name).map_err(|e| anyhow::anyhow!("validation.maps: {name}: {e}"))?;
            let mut env_cfg = cfg.environment.clone();
            env_cfg.map.clone_from(name);
            let mut env = DiffDrive::from_map(Arc::new(map), env_cfg)
                .map_err(|e| anyhow::anyhow!("validation.maps: {name}: {e}"))?;
            env.set_noise(false);
            worlds.push(env);
        }
        Ok(Some(Self {
            worlds,
            cfg: cfg.clone(),
            next: v.every,
            rows: Vec::new(),
            best: None,
        }))
    }

    /// Validates `agent` when its step count has reached the next validation point (or
    /// always, with `force`), and keeps its networks if it is the best so far. Returns the row
    /// when it validated.
    pub fn maybe_validate(&mut self, agent: &mut Ddpg, force: bool) -> Option<ValidationRow> {
        let steps = agent.steps();
        if !force && steps < self.next {
            return None;
        }
        if force && self.rows.last().is_some_and(|r| r.steps == steps) {
            return None;
        }
        while self.next <= steps {
            self.next += self.cfg.validation.every;
        }
        let (mut n, mut succ, mut coll) = (0usize, 0usize, 0usize);
        for env in &mut self.worlds {
            let k = self
                .cfg
                .validation
                .episodes
                .min(env.evaluation_pairs().len());
            for i in 0..k {
                let (t, _) = run_pair(env, None, agent, i, &self.cfg, false);
                n += 1;
                match t.outcome {
                    Outcome::Success => succ += 1,
                    Outcome::Collision => coll += 1,
                    Outcome::Timeout => {}
                }
            }
        }
        let n = n.max(1) as f64;
        let row = ValidationRow {
            steps,
            success: succ as f64 / n,
            collision: coll as f64 / n,
            timeout: 1.0 - (succ + coll) as f64 / n,
        };
        self.rows.push(row);
        if self
            .best
            .as_ref()
            .is_none_or(|(b, _)| row.success >= b.success)
        {
            self.best = Some((row, agent.networks()));
        }
        Some(row)
    }

    /// Puts the best networks seen back into `agent` (after one last validation of the final
    /// agent) and returns the row they were selected on.
    pub fn select_best(&mut self, agent: &mut Ddpg) -> Option<ValidationRow> {
        self.maybe_validate(agent, true);
        let (row, nets) = self.best.take()?;
        agent.restore_networks(nets);
        Some(row)
    }
}

/// Writes `validation.csv` (`steps,success,collision,timeout`) atomically.
pub fn write_csv(path: &std::path::Path, rows: &[ValidationRow]) -> anyhow::Result<()> {
    use std::fmt::Write as _;
    let mut s = String::from("steps,success,collision,timeout\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:.4},{:.4},{:.4}",
            r.steps, r.success, r.collision, r.timeout
        );
    }
    crate::metrics::write_atomic(path, s.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_worlds_must_be_held_out() {
        let mut cfg = ExperimentConfig::default();
        check_validation_maps(&cfg).unwrap();
        cfg.validation.every = 100;
        check_validation_maps(&cfg).unwrap();
        cfg.validation.maps.push("utraps".into());
        let e = check_validation_maps(&cfg).unwrap_err();
        assert!(e.contains("utraps") && e.contains("test map"), "{e}");
        cfg.validation.maps = vec![cfg.maps[0].clone()];
        let e = check_validation_maps(&cfg).unwrap_err();
        assert!(e.contains("evaluation map"), "{e}");
        cfg.validation.maps.clear();
        assert!(check_validation_maps(&cfg).unwrap_err().contains("empty"));
    }

    #[test]
    fn the_best_validated_agent_is_kept_and_its_score_reproduces() {
        let mut cfg = ExperimentConfig {
            steps: 450,
            episodes: 2,
            maps: vec!["train".into()],
            ..ExperimentConfig::default()
        };
        cfg.agent.actor_hidden = vec![16];
        cfg.agent.critic_hidden = vec![16];
        cfg.agent.learning_starts = 50;
        cfg.agent.batch_size = 8;
        cfg.environment.max_steps = 40;
        cfg.validation = ValidationConfig {
            every: 100,
            maps: vec!["generated:clutter:77".into()],
            episodes: 6,
        };
        let dir = std::env::temp_dir().join(format!("navrl-val-{}", std::process::id()));
        let mut t = super::super::train(&cfg, super::super::Reward::DbV, 1, &dir).unwrap();
        let csv = std::fs::read_to_string(dir.join("validation.csv")).unwrap();
        let rows: Vec<&str> = csv.lines().skip(1).collect();
        // Every 100 steps, and the final agent.
        assert!(rows.len() >= 4, "{csv}");
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("training.json")).unwrap())
                .unwrap();
        let best = meta["selected_validation_success"].as_f64().unwrap();
        let max = rows
            .iter()
            .map(|r| r.split(',').nth(1).unwrap().parse::<f64>().unwrap())
            .fold(0.0, f64::max);
        assert!((best - max).abs() < 1e-4, "{best} vs {csv}");
        // The kept agent scores what it was selected on.
        let mut v = Validator::new(&cfg).unwrap().unwrap();
        let again = v.maybe_validate(&mut t.agent, true).unwrap();
        assert!((again.success - best).abs() < 1e-9, "{again:?} vs {best}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
