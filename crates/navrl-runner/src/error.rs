//! The binary's error type: an [`anyhow::Error`] plus the exit code it maps to.

use std::fmt;

/// An error that ends a command, with its exit code: 2 for bad input, 1 for a failed run,
/// 130 for a run stopped by Ctrl-C.
#[derive(Debug)]
pub struct CliError {
    code: u8,
    error: anyhow::Error,
    quiet: bool,
    run_dir: Option<std::path::PathBuf>,
}

impl CliError {
    /// Bad input from the user (malformed file, formula, trace; missing file): exit code 2.
    pub fn input(error: impl Into<anyhow::Error>) -> Self {
        Self {
            code: 2,
            error: error.into(),
            quiet: false,
            run_dir: None,
        }
    }

    /// A run stopped by Ctrl-C, after its own message was printed: exit code 130, nothing
    /// more printed.
    pub fn interrupted() -> Self {
        Self {
            code: 130,
            error: anyhow::anyhow!("interrupted"),
            quiet: true,
            run_dir: None,
        }
    }

    /// [`CliError::interrupted`] for a training run whose folder (with its checkpoint) is
    /// `dir`, so that library callers can find it.
    pub fn interrupted_in(dir: std::path::PathBuf) -> Self {
        Self {
            run_dir: Some(dir),
            ..Self::interrupted()
        }
    }

    /// The run folder of an interrupted training run ([`CliError::interrupted_in`]).
    pub fn run_dir(&self) -> Option<&std::path::Path> {
        self.run_dir.as_deref()
    }

    /// Whether `main` should print nothing for this error.
    pub fn is_quiet(&self) -> bool {
        self.quiet
    }

    /// The process exit code.
    pub fn code(&self) -> u8 {
        self.code
    }
}

impl<E: Into<anyhow::Error>> From<E> for CliError {
    fn from(e: E) -> Self {
        Self {
            code: 1,
            error: e.into(),
            quiet: false,
            run_dir: None,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "error: {:#}", self.error)
    }
}
