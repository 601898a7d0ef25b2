//! End-to-end tests of `navrl dfa` and `navrl check`.

use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_navrl");

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn check_accepts_and_rejects() {
    let f = "<!red*; red; !yellow*; yellow; !blue*; blue>end";
    let o = run(&["check", f, "{red}; {}; {yellow}; {blue}"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o).trim(), "accepted");
    let o = run(&["check", f, "{red}; {blue}"]);
    assert_eq!(stdout(&o).trim(), "rejected");
    // Lydia's empty-trace answers.
    assert_eq!(
        stdout(&run(&["check", "tt", "", "--ltlf"])).trim(),
        "rejected"
    );
    assert_eq!(
        stdout(&run(&["check", "tt", "", "--ldlf"])).trim(),
        "accepted"
    );
    assert_eq!(stdout(&run(&["check", "!tt", ""])).trim(), "accepted");
    let o = run(&["check", "!tt", "", "--semantics", "nonempty"]);
    assert_eq!(stdout(&o).trim(), "rejected");
    // Braces optional.
    assert_eq!(
        stdout(&run(&["check", "F(a & b)", "a; a, b"])).trim(),
        "accepted"
    );
}

#[test]
fn dfa_prints_json_dot_hoa() {
    let o = run(&["dfa", "a U b", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("valid JSON");
    assert_eq!(j["states"], 3);
    assert_eq!(j["initial"], 0);
    assert!(j["accepting"].is_array());
    assert!(j["transitions"].as_array().unwrap().len() >= 3);
    let o = run(&["dfa", "a U b", "--dot"]);
    assert!(stdout(&o).starts_with("digraph"));
    let o = run(&["dfa", "a U b", "--hoa"]);
    assert!(stdout(&o).starts_with("HOA: v1"));
    assert!(stdout(&o).contains("States: 3"));
    let o = run(&["dfa", "G(a)"]);
    assert!(stdout(&o).contains("states: 2"), "{}", stdout(&o));
}

#[test]
fn malformed_input_exits_with_2_and_a_caret() {
    let o = run(&["dfa", "G(a & )"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("column 7"), "{e}");
    assert!(e.contains('^'), "{e}");
    let o = run(&["check", "F a", "{a}; {zz}"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown atom"), "{}", stderr(&o));
    // 100,000 levels (one argument may hold at most 128 KiB on Linux).
    let deep = format!("{}a", "!".repeat(100_000));
    let o = run(&["dfa", &deep]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nested deeper"));
}

#[test]
fn state_budget_is_a_clear_error() {
    let f = (1..=12)
        .map(|i| format!("F(p{i})"))
        .collect::<Vec<_>>()
        .join(" & ");
    let o = run(&["dfa", &f, "--max-states", "100"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("budget of 100 states"),
        "{}",
        stderr(&o)
    );
}
