//! [`Adam`] (Kingma & Ba, 2015) exactly as `torch.optim.Adam` computes it, and global
//! gradient-norm clipping as `torch.nn.utils.clip_grad_norm_`.
//!
//! Per parameter, at step `t`: `m ← β₁m + (1−β₁)g`, `v ← β₂v + (1−β₂)g²`,
//! `p ← p − (lr / (1−β₁ᵗ)) · m / (√v / √(1−β₂ᵗ) + ε)`. Cost: a few flops per parameter.
//!
//! ```
//! use navrl_agents::nn::{Adam, AdamConfig};
//! let mut p = vec![1.0f32, -2.0];
//! let mut adam = Adam::new(AdamConfig::default(), p.len());
//! adam.step(&mut p, &[0.5, -0.5], 0.1);
//! // The first Adam step moves each parameter by about lr against its gradient's sign.
//! assert!((p[0] - 0.9).abs() < 1e-5 && (p[1] + 1.9).abs() < 1e-5);
//! ```

use serde::{Deserialize, Serialize};

/// Adam's hyperparameters other than the learning rate. Defaults are PyTorch's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdamConfig {
    /// Decay of the first moment. Default 0.9.
    pub beta1: f64,
    /// Decay of the second moment. Default 0.999.
    pub beta2: f64,
    /// Added to the denominator. Default 1e-8 (SB3's PPO uses 1e-5).
    pub eps: f64,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Adam's state for one flat parameter vector.
#[derive(Debug, Clone)]
pub struct Adam {
    /// The hyperparameters.
    pub config: AdamConfig,
    m: Vec<f32>,
    v: Vec<f32>,
    t: u64,
}

impl Adam {
    /// Fresh state for `n` parameters.
    pub fn new(config: AdamConfig, n: usize) -> Self {
        Self {
            config,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// One update of `params` from `grads` with learning rate `lr`.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32], lr: f64) {
        let n = params.len();
        self.step_ranges(params, grads, lr, std::slice::from_ref(&(0..n)));
    }

    /// [`Adam::step`] on the parameters in `ranges` only (one step of the counter): the
    /// same update as [`Adam::step`] wherever the gradients outside `ranges` have always
    /// been 0, since Adam leaves such a parameter and its moments where they are.
    pub fn step_ranges(
        &mut self,
        params: &mut [f32],
        grads: &[f32],
        lr: f64,
        ranges: &[std::ops::Range<usize>],
    ) {
        assert_eq!(params.len(), self.m.len(), "parameter count");
        assert_eq!(grads.len(), self.m.len(), "gradient count");
        self.t += 1;
        let AdamConfig { beta1, beta2, eps } = self.config;
        let bc1 = 1.0 - beta1.powi(self.t.min(i32::MAX as u64) as i32);
        let bc2 = 1.0 - beta2.powi(self.t.min(i32::MAX as u64) as i32);
        let step_size = (lr / bc1) as f32;
        let inv_bc2_sqrt = (1.0 / bc2.sqrt()) as f32;
        let (b1, b2, eps) = (beta1 as f32, beta2 as f32, eps as f32);
        for r in ranges {
            // Equal-length slices so that the loop compiles without bounds checks and
            // vectorises.
            let n = r.len();
            let (p, g) = (&mut params[r.clone()][..n], &grads[r.clone()][..n]);
            let (m, v) = (&mut self.m[r.clone()][..n], &mut self.v[r.clone()][..n]);
            for i in 0..n {
                let gi = g[i];
                m[i] = b1 * m[i] + (1.0 - b1) * gi;
                v[i] = b2 * v[i] + (1.0 - b2) * gi * gi;
                p[i] -= step_size * m[i] / (v[i].sqrt() * inv_bc2_sqrt + eps);
            }
        }
    }

    /// Number of steps taken.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// The moments `(m, v)` (for checkpoints).
    pub fn moments(&self) -> (&[f32], &[f32]) {
        (&self.m, &self.v)
    }

    /// Restores the state written from [`Adam::moments`] and [`Adam::steps`].
    pub fn restore(&mut self, m: &[f32], v: &[f32], t: u64) {
        self.m.copy_from_slice(m);
        self.v.copy_from_slice(v);
        self.t = t;
    }
}

/// Scales all gradients together so that their global L2 norm is at most `max_norm`, as
/// `clip_grad_norm_` (factor `max_norm / (norm + 1e-6)` when below 1). Returns the norm
/// before clipping. A non-finite norm is returned without touching the gradients.
pub fn clip_grad_norm(grads: &mut [&mut [f32]], max_norm: f64) -> f64 {
    let norm = grads
        .iter()
        .flat_map(|g| g.iter())
        .map(|g| f64::from(*g) * f64::from(*g))
        .sum::<f64>()
        .sqrt();
    if !norm.is_finite() {
        return norm;
    }
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        let c = coef as f32;
        for g in grads.iter_mut() {
            for x in g.iter_mut() {
                *x *= c;
            }
        }
    }
    norm
}
