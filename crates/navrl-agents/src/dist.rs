//! Action distributions for policy gradients, with their gradients written out.
//!
//! - **Categorical** over logits `z`: `log p = log_softmax(z)`, entropy `H = −Σ p log p`;
//!   `∂ log p_a/∂z = onehot(a) − p`, `∂H/∂z_j = −p_j (log p_j + H)`, and for
//!   `KL(old‖new) = Σ p_old (log p_old − log p_new)`, `∂KL/∂z_new = p_new − p_old`.
//! - **Diagonal Gaussian** with mean `μ` and state-independent `log σ` (SB3's
//!   `DiagGaussianDistribution`): `log p = Σ −(a−μ)²/(2σ²) − log σ − ½ log 2π`,
//!   `∂/∂μ = (a−μ)/σ²`, `∂/∂log σ = (a−μ)²/σ² − 1`; entropy `Σ ½ + ½ log 2π + log σ`;
//!   `KL(old‖new) = Σ log σ_n − log σ_o + (σ_o² + (μ_o−μ_n)²)/(2σ_n²) − ½`.
//!
//! All functions work on one sample (a slice), in `f64` for the scalar results.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

const HALF_LOG_2PI: f64 = 0.918_938_533_204_672_7;

/// Writes `log_softmax(logits)` into `logp`.
pub fn log_softmax(logits: &[f32], logp: &mut [f32]) {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let sum: f64 = logits.iter().map(|z| f64::from(z - max).exp()).sum();
    let lse = max + sum.ln() as f32;
    for (o, z) in logp.iter_mut().zip(logits) {
        *o = z - lse;
    }
}

/// Samples an index from log-probabilities.
pub fn sample_categorical<R: Rng + ?Sized>(logp: &[f32], rng: &mut R) -> usize {
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for (i, l) in logp.iter().enumerate() {
        acc += f64::from(*l).exp();
        if u < acc {
            return i;
        }
    }
    logp.len() - 1
}

/// The index of the largest value (the first on ties).
pub fn argmax(x: &[f32]) -> usize {
    let mut best = 0;
    for (i, v) in x.iter().enumerate() {
        if *v > x[best] {
            best = i;
        }
    }
    best
}

/// Entropy of a categorical from its log-probabilities.
pub fn categorical_entropy(logp: &[f32]) -> f64 {
    -logp
        .iter()
        .map(|l| f64::from(*l).exp() * f64::from(*l))
        .sum::<f64>()
}

/// Samples `μ + σ·ε` into `out`.
pub fn sample_gaussian<R: Rng + ?Sized>(
    mean: &[f32],
    log_std: &[f32],
    rng: &mut R,
    out: &mut [f32],
) {
    for ((o, m), s) in out.iter_mut().zip(mean).zip(log_std) {
        let e: f64 = StandardNormal.sample(rng);
        *o = m + s.exp() * e as f32;
    }
}

/// Log-density of `a` under the diagonal Gaussian.
pub fn gaussian_log_prob(a: &[f32], mean: &[f32], log_std: &[f32]) -> f64 {
    a.iter()
        .zip(mean)
        .zip(log_std)
        .map(|((a, m), s)| {
            let (a, m, s) = (f64::from(*a), f64::from(*m), f64::from(*s));
            let z = (a - m) / s.exp();
            -0.5 * z * z - s - HALF_LOG_2PI
        })
        .sum()
}

/// Entropy of the diagonal Gaussian.
pub fn gaussian_entropy(log_std: &[f32]) -> f64 {
    log_std
        .iter()
        .map(|s| 0.5 + HALF_LOG_2PI + f64::from(*s))
        .sum()
}

/// `KL(old ‖ new)` between diagonal Gaussians.
pub fn gaussian_kl(
    mean_old: &[f32],
    log_std_old: &[f32],
    mean_new: &[f32],
    log_std_new: &[f32],
) -> f64 {
    (0..mean_old.len())
        .map(|d| {
            let (so, sn) = (f64::from(log_std_old[d]), f64::from(log_std_new[d]));
            let dm = f64::from(mean_old[d]) - f64::from(mean_new[d]);
            sn - so + ((2.0 * so).exp() + dm * dm) / (2.0 * (2.0 * sn).exp()) - 0.5
        })
        .sum()
}

/// `KL(old ‖ new)` between categoricals given as log-probabilities.
pub fn categorical_kl(logp_old: &[f32], logp_new: &[f32]) -> f64 {
    logp_old
        .iter()
        .zip(logp_new)
        .map(|(o, n)| f64::from(*o).exp() * f64::from(o - n))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fd<F: Fn(&[f32]) -> f64>(f: F, x: &[f32], i: usize) -> f64 {
        let h = 1e-3;
        let mut a = x.to_vec();
        a[i] += h;
        let up = f(&a);
        a[i] -= 2.0 * h;
        (up - f(&a)) / (2.0 * f64::from(h))
    }

    #[test]
    fn categorical_gradients_match_finite_differences() {
        let z = [0.3f32, -1.2, 0.8, 0.1];
        let old = [-1.0f32, -2.0, -1.5, -1.1];
        let mut lo = [0.0; 4];
        log_softmax(&old, &mut lo);
        let mut lp = [0.0; 4];
        log_softmax(&z, &mut lp);
        let h = categorical_entropy(&lp);
        for j in 0..4 {
            let p = f64::from(lp[j]).exp();
            let dlogp2 = if j == 2 { 1.0 - p } else { -p };
            let num = fd(
                |z| {
                    let mut l = [0.0; 4];
                    log_softmax(z, &mut l);
                    f64::from(l[2])
                },
                &z,
                j,
            );
            assert!((num - dlogp2).abs() < 1e-3, "dlogp {j}: {num} vs {dlogp2}");
            let dh = -p * (f64::from(lp[j]) + h);
            let num = fd(
                |z| {
                    let mut l = [0.0; 4];
                    log_softmax(z, &mut l);
                    categorical_entropy(&l)
                },
                &z,
                j,
            );
            assert!((num - dh).abs() < 1e-3, "dH {j}: {num} vs {dh}");
            let dkl = p - f64::from(lo[j]).exp();
            let num = fd(
                |z| {
                    let mut l = [0.0; 4];
                    log_softmax(z, &mut l);
                    categorical_kl(&lo, &l)
                },
                &z,
                j,
            );
            assert!((num - dkl).abs() < 1e-3, "dKL {j}: {num} vs {dkl}");
        }
    }

    #[test]
    fn gaussian_gradients_match_finite_differences() {
        let a = [0.4f32, -0.7];
        let mu = [0.1f32, 0.2];
        let ls = [-0.3f32, 0.25];
        for d in 0..2 {
            let s2 = f64::from(ls[d]).exp().powi(2);
            let diff = f64::from(a[d] - mu[d]);
            let num = fd(|m| gaussian_log_prob(&a, m, &ls), &mu, d);
            assert!((num - diff / s2).abs() < 1e-3);
            let num = fd(|s| gaussian_log_prob(&a, &mu, s), &ls, d);
            assert!((num - (diff * diff / s2 - 1.0)).abs() < 1e-3);
            let (mo, so) = ([0.0f32, 0.5], [0.1f32, -0.2]);
            let num = fd(|m| gaussian_kl(&mo, &so, m, &ls), &mu, d);
            let want = f64::from(mu[d] - mo[d]) / s2;
            assert!((num - want).abs() < 1e-3);
            let num = fd(|s| gaussian_kl(&mo, &so, &mu, s), &ls, d);
            let want =
                1.0 - (f64::from(so[d]).exp().powi(2) + f64::from(mo[d] - mu[d]).powi(2)) / s2;
            assert!((num - want).abs() < 1e-3);
        }
        assert!(gaussian_kl(&mu, &ls, &mu, &ls).abs() < 1e-12);
        // Entropy of N(0,1) per dimension is ½ log(2πe).
        assert!((gaussian_entropy(&[0.0]) - 1.418_938_533).abs() < 1e-6);
    }

    #[test]
    fn sampling_follows_the_probabilities() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut lp = [0.0; 3];
        log_softmax(&[0.0, (3.0f32).ln(), 0.0], &mut lp);
        let mut counts = [0usize; 3];
        for _ in 0..10_000 {
            counts[sample_categorical(&lp, &mut rng)] += 1;
        }
        assert!(
            (counts[1] as f64 / 10_000.0 - 0.6).abs() < 0.02,
            "{counts:?}"
        );
        assert_eq!(argmax(&[1.0, 3.0, 3.0]), 1);
    }
}
