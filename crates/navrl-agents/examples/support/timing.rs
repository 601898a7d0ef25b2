//! Timing shared by the micro-benchmark examples.

use std::time::Instant;

/// Seconds per call of `f`: `warmup` calls, then five rounds of 0.2 s; the best round's mean
/// (the machine is shared, so the fastest round is the least disturbed).
pub fn time_per_iter(warmup: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..warmup {
        f();
    }
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let mut n = 0u64;
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < 0.2 {
            f();
            n += 1;
        }
        best = best.min(t0.elapsed().as_secs_f64() / n as f64);
    }
    best
}
