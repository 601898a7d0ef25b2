//! A quick steps-per-second probe (the real measurement is `cargo bench -p navrl-env
//! --bench diffdrive`):
//!
//! ```text
//! cargo run --release -p navrl-env --example diffdrive_speed -- [BEAMS] [STEPS]
//! ```
//!
//! Runs uniformly random wheel speeds on every built-in map, one thread, and prints steps/s
//! by the wall clock and by the thread's own CPU time (from `/proc/thread-self/schedstat`,
//! Linux), which stays meaningful on a machine shared with other jobs.

use navrl_env::diffdrive::{BUILTIN_MAPS, DiffDrive, DiffDriveConfig};
use navrl_env::{Action, Env};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let beams: usize = args.first().map_or(Ok(24), |s| s.parse())?;
    let steps: usize = args.get(1).map_or(Ok(200_000), |s| s.parse())?;
    for map in BUILTIN_MAPS {
        let mut cfg = DiffDriveConfig {
            map: (*map).to_string(),
            ..DiffDriveConfig::default()
        };
        cfg.laser.beams = beams;
        let mut env = DiffDrive::new(cfg)?.with_time_limit();
        env.reset(Some(0));
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let actions: Vec<Action> = (0..4096)
            .map(|_| {
                Action::Continuous(vec![
                    rng.random_range(-6.39..6.39),
                    rng.random_range(-6.39..6.39),
                ])
            })
            .collect();
        let (mut episodes, mut sum) = (0usize, 0.0);
        let cpu0 = thread_cpu_ns();
        let t = Instant::now();
        for i in 0..steps {
            let s = env.step(&actions[i & 4095]);
            sum += s.reward;
            if s.done() {
                episodes += 1;
                env.reset(None);
            }
        }
        let secs = t.elapsed().as_secs_f64();
        let cpu = match (cpu0, thread_cpu_ns()) {
            (Some(a), Some(b)) => format!("{:>9.0}", steps as f64 / ((b - a) as f64 * 1e-9)),
            _ => "n/a".to_string(),
        };
        println!(
            "{map:>10} {beams:>3} beams: {:>9.0} steps/s wall, {cpu} steps/s CPU \
             ({episodes} episodes, return sum {sum:.1})",
            steps as f64 / secs
        );
    }
    Ok(())
}

/// Nanoseconds this thread has spent on a CPU, if the kernel says.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}
