//! CPU time of the calling thread, for benchmarks on a shared machine: time the scheduler
//! gave to other jobs does not count.

/// Seconds of CPU the calling thread has run so far (Linux: `/proc/thread-self/schedstat`,
/// nanoseconds on a CPU); `None` where that file does not exist.
pub fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}
