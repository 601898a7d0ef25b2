//! `navrl dfa` and `navrl check` (being written).

use crate::error::CliError;
use clap::Args;

/// Arguments of `navrl dfa`.
#[derive(Debug, Args)]
pub struct DfaArgs {
    /// The formula.
    pub formula: String,
}

/// Arguments of `navrl check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The formula.
    pub formula: String,
    /// The trace, e.g. "{red}; {}; {yellow,blue}".
    pub trace: String,
}

/// Runs `navrl dfa`.
pub fn dfa(_args: &DfaArgs) -> Result<(), CliError> {
    Err(CliError::from(anyhow::anyhow!(
        "navrl dfa is not built yet"
    )))
}

/// Runs `navrl check`.
pub fn check(_args: &CheckArgs) -> Result<(), CliError> {
    Err(CliError::from(anyhow::anyhow!(
        "navrl check is not built yet"
    )))
}
