//! Speed and size of `navrl export` and of the agent's own greedy `act`, for comparison
//! with onnxruntime (`bench/onnx_speed.py`).
//!
//! ```text
//! cargo run --release -p navrl-runner --example export_bench -- RUN_DIR [OUT.onnx]
//! ```
//!
//! Prints the time of a whole export (loading the run included, best of 5), of building and
//! encoding the model alone, the model's size, and the time per `act(obs, false)` at batch 1
//! over 64 observations recorded from the run's greedy evaluation episodes.

use navrl_runner::evaluate::load_run;
use navrl_runner::export::{model, record_observations, write_onnx};
use prost::Message;
use std::path::PathBuf;
use std::time::Instant;

#[path = "../../navrl-agents/examples/support/timing.rs"]
mod timing;

fn main() {
    let mut args = std::env::args().skip(1);
    let run_dir = PathBuf::from(args.next().expect("usage: export_bench RUN_DIR [OUT.onnx]"));
    let out = args.next().map_or_else(
        || std::env::temp_dir().join("navrl-export-bench.onnx"),
        PathBuf::from,
    );
    let mut best = f64::INFINITY;
    let mut summary = None;
    for _ in 0..5 {
        let t0 = Instant::now();
        summary = Some(write_onnx(&run_dir, &out).unwrap_or_else(|e| panic!("{e}")));
        best = best.min(t0.elapsed().as_secs_f64());
    }
    let summary = summary.expect("five exports");
    let mut run = load_run(&run_dir, None, None).unwrap_or_else(|e| panic!("{e}"));
    let build = timing::time_per_iter(3, || {
        let (m, _) = model(&run, &run_dir).unwrap_or_else(|e| panic!("{e}"));
        std::hint::black_box(m.encode_to_vec());
    });
    let obs = record_observations(&mut run, 64).unwrap_or_else(|e| panic!("{e}"));
    let mut i = 0;
    let act = timing::time_per_iter(100, || {
        std::hint::black_box(run.agent.act(&obs[i % obs.len()], false));
        i += 1;
    });
    println!(
        "{} ({} network, {} parameters): {} bytes -> {}",
        summary.algorithm,
        summary.network,
        summary.parameters,
        summary.bytes,
        out.display()
    );
    println!(
        "export, run loading included: {:.2} ms (best of 5)",
        best * 1e3
    );
    println!("model build + encode alone:   {:.3} ms", build * 1e3);
    println!(
        "agent act(obs, false), batch 1: {:.2} µs per call",
        act * 1e6
    );
}
