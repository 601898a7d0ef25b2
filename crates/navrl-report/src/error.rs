//! The one error type of the crate: every variant names the file, and where it can, the line,
//! column or field that was wrong.

use std::path::PathBuf;

/// Why a report could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// No run folder was given.
    #[error("no run folder given")]
    NoRuns,
    /// A run folder does not exist or is not a folder.
    #[error("{path}: not a run folder (no such directory)")]
    NotADir {
        /// The path given.
        path: PathBuf,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// A file is not valid UTF-8 text.
    #[error("{path}: not UTF-8 text")]
    NotUtf8 {
        /// The file.
        path: PathBuf,
    },
    /// A JSON file does not parse.
    #[error("{path}:{line}:{column}: malformed JSON: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What serde_json said.
        message: String,
    },
    /// `config.toml` does not parse.
    #[error("{path}:{line}:{column}: malformed TOML: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the TOML parser said.
        message: String,
    },
    /// `metrics.csv` is malformed (ragged row, bad number, duplicate column...).
    #[error("{path}:{line}: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong, naming the column.
        message: String,
    },
    /// A JSON file parses but a field has the wrong shape or an impossible value.
    #[error("{path}: field `{field}`: {message}")]
    Field {
        /// The file.
        path: PathBuf,
        /// The field, as a path like `[2].steps[17].automata[0]`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
}

impl ReportError {
    /// Whether the error is the user's input (a missing folder, a malformed file) rather than
    /// a failure to write the report; a command line maps the first to "bad input".
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, ReportError::Io { .. })
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ReportError::Io {
            path: path.into(),
            source,
        }
    }

    pub(crate) fn field(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        ReportError::Field {
            path: path.into(),
            field: field.into(),
            message: message.into(),
        }
    }

    pub(crate) fn json(path: impl Into<PathBuf>, e: &serde_json::Error) -> Self {
        // serde_json's Display appends " at line L column C"; keep only the message.
        let text = e.to_string();
        let message = match text.rfind(" at line ") {
            Some(i) => text[..i].to_string(),
            None => text,
        };
        ReportError::Json {
            path: path.into(),
            line: e.line(),
            column: e.column(),
            message,
        }
    }
}
