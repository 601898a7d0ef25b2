//! `navrl dfa` and `navrl check`: compile an LTLf/LDLf formula to its minimal DFA and print it,
//! or check one finite trace against a formula. Both are thin shells over `navrl_logic`.
//!
//! Exit codes: 2 for a malformed formula or trace (the message shows the column and a caret),
//! 1 when the automaton would pass the state budget (`--max-states`).

use clap::{Args, ValueEnum};
use navrl_logic::{Alphabet, Config, Dfa, Dialect, Error, Logic, Semantics};
use navrl_runner::CliError;
use std::fmt::Write as _;

/// The concrete syntax.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DialectArg {
    /// Lydia / pylogics: `X[!]` strong next, `X` weak next.
    Lydia,
    /// LTLf2DFA / flloat: `X` strong next, `WX` weak next.
    Ltlf2dfa,
}

/// What the empty trace means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SemanticsArg {
    /// Lydia v0.1.3's answers, the empty trace included.
    Lydia,
    /// Traces have at least one step (flloat).
    Nonempty,
}

/// Which letters can occur at a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AlphabetArg {
    /// Every set of atoms.
    All,
    /// At most one atom true per step (other letters lead to the rejecting sink).
    AtMostOne,
}

/// Options shared by `dfa` and `check`.
#[derive(Debug, Args)]
pub struct CompileOpts {
    /// Read the formula as LTLf (the default unless it contains `<...>` or `[...]`).
    #[arg(long, conflicts_with = "ldlf")]
    pub ltlf: bool,
    /// Read the formula as LDLf.
    #[arg(long)]
    pub ldlf: bool,
    /// The concrete syntax.
    #[arg(long, value_enum, default_value = "lydia")]
    pub dialect: DialectArg,
    /// What the empty trace means.
    #[arg(long, value_enum, default_value = "lydia")]
    pub semantics: SemanticsArg,
    /// Which letters can occur at a step.
    #[arg(long, value_enum, default_value = "all")]
    pub alphabet: AlphabetArg,
    /// The most states the construction may explore.
    #[arg(long, default_value_t = Config::DEFAULT_MAX_STATES)]
    pub max_states: usize,
}

/// Arguments of `navrl dfa`.
#[derive(Debug, Args)]
pub struct DfaArgs {
    /// The formula, e.g. "G(a -> F b)" or "<!red*; red>end".
    pub formula: String,
    #[command(flatten)]
    pub opts: CompileOpts,
    /// Print Graphviz DOT.
    #[arg(long, group = "format")]
    pub dot: bool,
    /// Print JSON: `states` (how many), `initial`, `accepting`, `transitions`, ...
    #[arg(long, group = "format")]
    pub json: bool,
    /// Print HOA v1 (accepting states in acceptance set 0).
    #[arg(long, group = "format")]
    pub hoa: bool,
}

/// Arguments of `navrl check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The formula.
    pub formula: String,
    /// The trace, e.g. "{red}; {}; {yellow,blue}" (`""` is the empty trace).
    pub trace: String,
    #[command(flatten)]
    pub opts: CompileOpts,
}

/// Whether a formula uses LDLf's modal brackets (outside `<->`, `<=>` and `X[!]`).
fn looks_ldlf(formula: &str) -> bool {
    let s = formula
        .replace("<->", "")
        .replace("<=>", "")
        .replace("[!]", "");
    s.contains('<') || s.contains('[')
}

fn config(formula: &str, o: &CompileOpts) -> Config {
    let logic = if o.ldlf || (!o.ltlf && looks_ldlf(formula)) {
        Logic::Ldlf
    } else {
        Logic::Ltlf
    };
    Config::new(logic)
        .dialect(match o.dialect {
            DialectArg::Lydia => Dialect::Lydia,
            DialectArg::Ltlf2dfa => Dialect::Ltlf2dfa,
        })
        .semantics(match o.semantics {
            SemanticsArg::Lydia => Semantics::Lydia,
            SemanticsArg::Nonempty => Semantics::Nonempty,
        })
        .alphabet(match o.alphabet {
            AlphabetArg::All => Alphabet::All,
            AlphabetArg::AtMostOne => Alphabet::AtMostOne,
        })
        .max_states(o.max_states)
}

/// Budget errors are a failed run (1); everything else is bad input (2).
fn compile_error(e: Error) -> CliError {
    if e.is_budget() {
        CliError::from(anyhow::Error::new(e))
    } else {
        CliError::input(anyhow::Error::new(e))
    }
}

fn compile(formula: &str, o: &CompileOpts) -> Result<Dfa, CliError> {
    config(formula, o).compile(formula).map_err(compile_error)
}

/// A plain-text listing of the automaton.
fn text(dfa: &Dfa) -> String {
    let mut s = String::new();
    let n = dfa.num_states() as u32;
    let _ = writeln!(s, "atoms: {}", dfa.atoms().join(", "));
    let _ = writeln!(s, "states: {n}");
    let _ = writeln!(s, "initial: {}", dfa.initial());
    let acc: Vec<String> = (0..n)
        .filter(|&q| dfa.is_accepting(q))
        .map(|q| q.to_string())
        .collect();
    let _ = writeln!(s, "accepting: {}", acc.join(", "));
    let _ = writeln!(s, "transitions:");
    for (q, ts) in (0..n).zip(dfa.all_transitions()) {
        let mark = if dfa.is_accepting(q) {
            " (accepting)"
        } else if dfa.is_sink(q) {
            " (sink)"
        } else {
            ""
        };
        let _ = writeln!(s, "  state {q}{mark}:");
        for (guard, t) in ts {
            let _ = writeln!(s, "    {guard} -> {t}");
        }
    }
    s
}

/// Runs `navrl dfa`.
pub fn dfa(args: &DfaArgs) -> Result<(), CliError> {
    let dfa = compile(&args.formula, &args.opts)?;
    let out = if args.dot {
        dfa.to_dot()
    } else if args.json {
        let mut j = dfa.to_json();
        j.push('\n');
        j
    } else if args.hoa {
        dfa.to_hoa()
    } else {
        text(&dfa)
    };
    print!("{out}");
    Ok(())
}

/// Runs `navrl check`.
pub fn check(args: &CheckArgs) -> Result<(), CliError> {
    let dfa = compile(&args.formula, &args.opts)?;
    let trace = dfa
        .parse_trace(&args.trace)
        .map_err(|e| CliError::input(anyhow::Error::new(e)))?;
    println!(
        "{}",
        if dfa.accepts(&trace) {
            "accepted"
        } else {
            "rejected"
        }
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::looks_ldlf;

    #[test]
    fn ldlf_is_recognised_by_its_brackets() {
        assert!(looks_ldlf("<a>tt"));
        assert!(looks_ldlf("[true*]<b>tt"));
        assert!(!looks_ldlf("a <-> X[!] b"));
        assert!(!looks_ldlf("G(a -> F b)"));
    }
}
