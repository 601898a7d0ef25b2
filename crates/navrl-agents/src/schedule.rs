//! Linear schedules, for exploration rates and learning rates.

use serde::{Deserialize, Serialize};

/// A value that moves linearly from `initial` to `final_value` over `duration` units (steps or
/// episodes, as the owner counts) and then stays at `final_value`.
///
/// ```
/// use navrl_agents::schedule::Linear;
/// let eps = Linear { initial: 1.0, final_value: 0.1, duration: 10 };
/// assert_eq!(eps.value(0), 1.0);
/// assert!((eps.value(5) - 0.55).abs() < 1e-12);
/// assert_eq!(eps.value(100), 0.1);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Linear {
    /// Value at time 0.
    pub initial: f64,
    /// Value from `duration` on.
    pub final_value: f64,
    /// Length of the ramp; 0 means `final_value` from the start.
    pub duration: u64,
}

impl Linear {
    /// A constant schedule.
    pub fn constant(v: f64) -> Self {
        Self {
            initial: v,
            final_value: v,
            duration: 0,
        }
    }

    /// The value at time `t`.
    pub fn value(&self, t: u64) -> f64 {
        if t >= self.duration {
            return self.final_value;
        }
        let frac = t as f64 / self.duration as f64;
        self.initial + frac * (self.final_value - self.initial)
    }
}
