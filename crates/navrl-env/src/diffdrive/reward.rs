//! Rewards: the distance-based DB reward and the poster's DB-V reward (de Villiers & Brink,
//! "Learning fine-grained control for mapless navigation", Stellenbosch University).
//!
//! ```text
//! DB:   r_found                 at the target
//!       r_crash                 on collision
//!       β1 (d_t − d_{t+1}) + r_step            otherwise
//!
//! DB-V: r_crash                 on collision
//!       r_found_v               at the target (the poster gives no value: configurable)
//!       r_unsafe                when the minimum laser range < d_safe
//!       β1 max(0, d_t − d_{t+1}) + β2 v_t + r_step   otherwise
//!       (with `progress = "signed"`: β1 (d_t − d_{t+1}) + β2 v_t + r_step;
//!        with `progress = "record"`: β1 max(0, min_{k≤t} d_k − d_{t+1}) + β2 v_t + r_step)
//! ```
//!
//! `d` is the robot's distance to the target and `v_t` its mean forward speed over the step
//! (negative when reversing, so DB-V pays for driving forward and charges for backing up).
//! A collision outranks reaching the target (the robot stops where it touched).
//!
//! ## Defaults and why
//! The poster gives no constants, so these follow common practice in the mapless-navigation
//! literature (Tai et al. 2017; the ROBOTIS TurtleBot3 machine-learning examples), checked
//! against what the agents actually did (`bench-notes/ddpg.md`):
//! - `r_found = 100`, `r_crash = −100`: terminal rewards that dominate any one step.
//! - `β1 = 10` per metre: the Burger covers at most `0.211 m/s × 0.1 s ≈ 0.021 m` per step,
//!   so the best step earns ≈ 0.21 and a typical 5 m trip ≈ 50 in progress, half `r_found`.
//! - `β2 = 1` per (m/s): `β2 · v_max = β1 · v_max · dt` at the default 0.1 s period, so full
//!   speed pays as much as the best progress step. This lets circling pay: a loop at full
//!   speed earns `β2·v_max ≈ 0.21` plus, because DB-V never charges for moving away,
//!   `β1·v_max·dt/π ≈ 0.067` of one-sided progress per step, forever (a time limit
//!   bootstraps), ≈ 28 at γ = 0.99 against ≈ 50–75 for driving to a target 1.5–5 m away; the
//!   trained agents do circle (`bench-notes/ddpg.md`). It stays the default because the
//!   alternatives learned worse on the budgets tried (one seed each, training success over
//!   the last 50 episodes): at `β2 = 0.1` (a loop then earns ≈ 0.09 per step) DB-V agents
//!   had 8 % after 27k steps and 0 % after 38k (timing out in 90 % of their episodes), where
//!   `β2 = 1` agents had 5–30 % by 38k.
//! - `r_step = 0`: a per-step cost of `−(β2 + β1·dt/π)·v_max ≈ −0.28` makes every closed loop
//!   a loss, but it slowed learning: DB's training success at 22–29k steps was 30 % without,
//!   22 % at `r_step = −0.1` and 4 % at −0.28; DB-V's 2 % (β2 = 0.1, −0.1) and 6 % (β2 = 1,
//!   −0.28). So it is available but off.
//! - `r_unsafe = −1` per step inside `d_safe`: ≈ 5 best steps of reward, enough to push the
//!   robot away from walls, small next to a crash.
//! - `r_found_v = 100`, as DB's, so success rates compare; set 0 for the poster's literal
//!   formula.

use super::InvalidField;
use serde::{Deserialize, Serialize};

/// Which reward function to pay.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardKind {
    /// Distance-based: progress toward the target, terminal bonuses.
    Db,
    /// Distance-based with a velocity term and an unsafe-distance penalty (the poster's).
    DbV,
}

/// Reward constants (see the module doc for the formulas and why these defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// `"db"` or `"db_v"`. Default `"db_v"`.
    pub kind: RewardKind,
    /// DB: reward on reaching the target. Default 100.
    pub r_found: f64,
    /// DB-V: reward on reaching the target. Default 100 (0 is the poster's literal formula).
    pub r_found_v: f64,
    /// Both: reward on collision. Default −100.
    pub r_crash: f64,
    /// DB-V: reward for a step ending with the minimum range below `task.d_safe`.
    /// Default −1.
    pub r_unsafe: f64,
    /// Both: progress weight, per metre of distance gained. Default 10.
    pub beta1: f64,
    /// DB-V: forward-speed weight, per m/s. Default 1.
    pub beta2: f64,
    /// Both: reward added to every non-terminal step (a time cost when negative; DB-V adds
    /// it to the shaped reward, not to `r_unsafe`). Default 0.
    #[serde(default)]
    pub r_step: f64,
    /// DB-V: how the progress term counts a step away from the target. Default `"gain"`
    /// (the poster's `max(0, d_t − d_{t+1})`: moving away costs nothing). Not written out
    /// when it is the default, so configs written before it existed read back unchanged.
    #[serde(default, skip_serializing_if = "Progress::is_gain")]
    pub progress: Progress,
    /// Missions only: the discount γ_s of the progress term toward the automaton's next
    /// region, `β1 · (d_t − γ_s · d_{t+1})` in potential form. Unset (the default): the
    /// learner's γ, potential-based shaping in the sense of Ng et al. (1999), which leaves
    /// optimal policies unchanged but pays `β1 (1 − γ) d` per step for standing still;
    /// `1`: DB's difference `β1 (d_t − d_{t+1})`, which pays nothing for standing still.
    /// Not written out when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub progress_discount: Option<f64>,
    /// Missions only: how the progress term measures the distance to the next region.
    /// Default `"euclidean"` (the straight line, as DB's distance to the target); not
    /// written out when it is the default.
    #[serde(default, skip_serializing_if = "ProgressMetric::is_euclidean")]
    pub progress_metric: ProgressMetric,
}

/// How a mission's progress term measures the distance to a region.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProgressMetric {
    /// The straight line from the robot's centre to the region (through walls).
    #[default]
    Euclidean,
    /// The shortest drive around the obstacles, on a 5 cm grid inflated by the robot's
    /// radius (see [`super::geodesic`]): no local minimum behind a wall.
    Geodesic,
}

impl ProgressMetric {
    /// Whether this is the default, [`ProgressMetric::Euclidean`].
    pub fn is_euclidean(&self) -> bool {
        *self == Self::Euclidean
    }
}

/// How DB-V's progress term counts a step away from the target.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Progress {
    /// `β1 · max(0, d_t − d_{t+1})`, the poster's: backing off from a narrow passage and
    /// coming back again is free.
    #[default]
    Gain,
    /// `β1 · (d_t − d_{t+1})`, as DB's: moving away costs what coming back pays, so
    /// hesitating in front of a passage earns nothing.
    Signed,
    /// `β1 · max(0, d_min − d_{t+1})` with `d_min` the least distance to the target so far in
    /// the episode: only new ground pays. Moving away is free as in `Gain`, but coming back
    /// to where the robot has already been pays nothing, so looping in front of a wall earns
    /// the speed term alone and the way round, once it closes in, pays in full.
    Record,
}

impl Progress {
    /// Whether this is the default, [`Progress::Gain`].
    pub fn is_gain(&self) -> bool {
        *self == Self::Gain
    }
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            kind: RewardKind::DbV,
            r_found: 100.0,
            r_found_v: 100.0,
            r_crash: -100.0,
            r_unsafe: -1.0,
            beta1: 10.0,
            beta2: 1.0,
            r_step: 0.0,
            progress: Progress::Gain,
            progress_discount: None,
            progress_metric: ProgressMetric::Euclidean,
        }
    }
}

/// What a step did, as the reward sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// The robot touched an obstacle.
    pub collision: bool,
    /// The robot's centre is within the target radius.
    pub at_target: bool,
    /// The minimum laser range is below `d_safe`.
    pub unsafe_: bool,
    /// Distance to the target before the step.
    pub d_before: f64,
    /// Distance to the target after the step.
    pub d_after: f64,
    /// The least distance to the target before the step, since the episode began or the
    /// target last moved (at most `d_before`; [`Progress::Record`] pays progress beyond it).
    pub d_closest: f64,
    /// Mean forward speed over the step, m/s.
    pub v: f64,
}

impl RewardConfig {
    /// Checks the constants are finite; the error names the field.
    pub fn validate(&self) -> Result<(), InvalidField> {
        for (name, v) in [
            ("r_found", self.r_found),
            ("r_found_v", self.r_found_v),
            ("r_crash", self.r_crash),
            ("r_unsafe", self.r_unsafe),
            ("beta1", self.beta1),
            ("beta2", self.beta2),
            ("r_step", self.r_step),
        ] {
            if !v.is_finite() {
                return Err(InvalidField::new(
                    format!("reward.{name}"),
                    format!("must be a finite number, got {v}"),
                ));
            }
        }
        if let Some(g) = self.progress_discount
            && !(0.0..=1.0).contains(&g)
        {
            return Err(InvalidField::new(
                "reward.progress_discount",
                format!("{g} is not in [0, 1]"),
            ));
        }
        Ok(())
    }

    /// The reward for one step.
    pub fn reward(&self, o: &StepOutcome) -> f64 {
        let progress = o.d_before - o.d_after;
        match self.kind {
            RewardKind::Db => {
                if o.collision {
                    self.r_crash
                } else if o.at_target {
                    self.r_found
                } else {
                    self.beta1 * progress + self.r_step
                }
            }
            RewardKind::DbV => {
                if o.collision {
                    self.r_crash
                } else if o.at_target {
                    self.r_found_v
                } else if o.unsafe_ {
                    self.r_unsafe
                } else {
                    let progress = match self.progress {
                        Progress::Gain => progress.max(0.0),
                        Progress::Signed => progress,
                        Progress::Record => (o.d_closest.min(o.d_before) - o.d_after).max(0.0),
                    };
                    self.beta1 * progress + self.beta2 * o.v + self.r_step
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(collision: bool, at_target: bool, unsafe_: bool, d0: f64, d1: f64, v: f64) -> f64 {
        let o = StepOutcome {
            collision,
            at_target,
            unsafe_,
            d_before: d0,
            d_after: d1,
            d_closest: d0,
            v,
        };
        RewardConfig::default().reward(&o)
    }

    #[test]
    fn db_v_cases() {
        assert_eq!(step(true, true, true, 1.0, 0.9, 0.2), -100.0);
        assert_eq!(step(false, true, true, 1.0, 0.1, 0.2), 100.0);
        assert_eq!(step(false, false, true, 1.0, 0.9, 0.2), -1.0);
        // Moving away pays no negative progress, only the speed term.
        assert!((step(false, false, false, 1.0, 1.02, 0.2) - 0.2).abs() < 1e-12);
        assert!((step(false, false, false, 1.0, 0.98, 0.2) - 0.4).abs() < 1e-12);
        // Signed progress charges the step away as DB does.
        let signed = RewardConfig {
            progress: Progress::Signed,
            ..RewardConfig::default()
        };
        let away = StepOutcome {
            collision: false,
            at_target: false,
            unsafe_: false,
            d_before: 1.0,
            d_after: 1.02,
            d_closest: 1.0,
            v: 0.2,
        };
        assert!((signed.reward(&away) - (-0.2 + 0.2)).abs() < 1e-12);
        // Record progress pays only beyond the closest the robot has been: coming back from
        // 1.5 m toward a best of 1.0 m pays the speed term alone, passing it pays the rest.
        let record = RewardConfig {
            progress: Progress::Record,
            ..RewardConfig::default()
        };
        assert!((record.reward(&away) - 0.2).abs() < 1e-12);
        let back = StepOutcome {
            d_before: 1.5,
            d_after: 1.48,
            d_closest: 1.0,
            ..away
        };
        assert!((record.reward(&back) - 0.2).abs() < 1e-12);
        assert!((RewardConfig::default().reward(&back) - 0.4).abs() < 1e-12);
        let beyond = StepOutcome {
            d_before: 1.01,
            d_after: 0.99,
            d_closest: 1.0,
            ..away
        };
        assert!((record.reward(&beyond) - (0.1 + 0.2)).abs() < 1e-9);
        let text = toml::to_string(&record).unwrap();
        assert!(text.contains("progress = \"record\""), "{text}");
        // The default is not written out (older configs and run caches read back the same);
        // the other value is, and round-trips.
        let text = toml::to_string(&RewardConfig::default()).unwrap();
        assert!(!text.contains("progress"), "{text}");
        let text = toml::to_string(&signed).unwrap();
        let back: RewardConfig = toml::from_str(&text).unwrap();
        assert_eq!(back.progress, Progress::Signed);
    }

    #[test]
    fn db_cases() {
        let cfg = RewardConfig {
            kind: RewardKind::Db,
            ..RewardConfig::default()
        };
        let mk = |d1: f64| StepOutcome {
            collision: false,
            at_target: false,
            unsafe_: true,
            d_before: 1.0,
            d_after: d1,
            d_closest: 1.0,
            v: 0.2,
        };
        assert!((cfg.reward(&mk(1.02)) + 0.2).abs() < 1e-12);
        assert!((cfg.reward(&mk(0.98)) - 0.2).abs() < 1e-12);
        // The per-step term is added to both shaped rewards, never to terminal ones.
        let timed = RewardConfig {
            r_step: -0.1,
            ..cfg.clone()
        };
        assert!((timed.reward(&mk(0.98)) - 0.1).abs() < 1e-12);
        let v = RewardConfig {
            kind: RewardKind::DbV,
            ..timed.clone()
        };
        let o = StepOutcome {
            unsafe_: false,
            ..mk(0.98)
        };
        assert!((v.reward(&o) - (0.2 + 0.2 - 0.1)).abs() < 1e-12);
        let hit = StepOutcome {
            collision: true,
            ..o
        };
        assert_eq!(v.reward(&hit), -100.0);
    }

    #[test]
    fn progress_discount_is_checked_and_written_only_when_set() {
        let text = toml::to_string(&RewardConfig::default()).unwrap();
        assert!(!text.contains("progress_discount"), "{text}");
        let set = RewardConfig {
            progress_discount: Some(1.0),
            ..RewardConfig::default()
        };
        assert!(set.validate().is_ok());
        let back: RewardConfig = toml::from_str(&toml::to_string(&set).unwrap()).unwrap();
        assert_eq!(back.progress_discount, Some(1.0));
        for bad in [1.5, -0.1, f64::NAN] {
            let e = RewardConfig {
                progress_discount: Some(bad),
                ..RewardConfig::default()
            }
            .validate()
            .unwrap_err();
            assert_eq!(e.field, "reward.progress_discount", "{bad}");
        }
    }

    #[test]
    fn progress_metric_reads_its_two_names_and_is_written_only_when_geodesic() {
        let text = toml::to_string(&RewardConfig::default()).unwrap();
        assert!(!text.contains("progress_metric"), "{text}");
        let geo: RewardConfig = toml::from_str("progress_metric = \"geodesic\"").unwrap();
        assert_eq!(geo.progress_metric, ProgressMetric::Geodesic);
        assert!(
            toml::to_string(&geo)
                .unwrap()
                .contains("progress_metric = \"geodesic\"")
        );
        let e = toml::from_str::<RewardConfig>("progress_metric = \"manhattan\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("euclidean") && e.contains("geodesic"), "{e}");
    }
}
