//! Writes a report for run folders: `cargo run -p navrl-report --example report -- RUN_DIR
//! [RUN_DIR ...] [-o report.html]` (the same as `navrl report`, without the CLI).

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut dirs = Vec::new();
    let mut out = PathBuf::from("report.html");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "-o" || a == "--out" {
            let Some(o) = args.next() else {
                eprintln!("-o needs a path");
                return ExitCode::from(2);
            };
            out = PathBuf::from(o);
        } else {
            dirs.push(PathBuf::from(a));
        }
    }
    let start = std::time::Instant::now();
    match navrl_report::write_report(&dirs, &out) {
        Ok(s) => {
            for n in &s.notes {
                eprintln!("note: {n}");
            }
            println!(
                "{} ({} bytes, built in {:.0} ms)",
                s.path.display(),
                s.bytes,
                start.elapsed().as_secs_f64() * 1e3
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
        }
    }
}
