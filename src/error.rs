//! The library's error type: every failure names the file, entry, field and value it concerns.

use std::path::PathBuf;

/// Everything that can go wrong in talus, with enough context to fix the input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// A file is not valid TOML/JSON/CSV, or lacks a required key.
    #[error("{path}: malformed {format}: {message}")]
    Parse { path: PathBuf, format: &'static str, message: String },
    /// A value in an input file is out of its admissible range.
    #[error("{path}: {entry}: `{field}` = {value}: {reason}")]
    Invalid { path: PathBuf, entry: String, field: String, value: String, reason: String },
    /// A solver was configured with an inadmissible setting.
    #[error("solver setting `{setting}` = {value}: {reason}")]
    Config { setting: &'static str, value: String, reason: &'static str },
    /// A numerical evaluation produced a non-finite value or a solver failed to run.
    #[error("{context}: {message}")]
    Numerical { context: String, message: String },
}

/// Shorthand used throughout the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Wraps an I/O failure with the path and what was being attempted.
    pub fn io(path: impl Into<PathBuf>, action: &'static str, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), action, source }
    }

    /// An inadmissible value in a file: which file, entry, field and value, and why.
    pub fn invalid(path: impl Into<PathBuf>, entry: &str, field: &str, value: String, reason: &str) -> Self {
        Error::Invalid { path: path.into(), entry: entry.into(), field: field.into(), value, reason: reason.into() }
    }

    /// A numerical failure in a named context.
    pub fn numerical(context: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Numerical { context: context.into(), message: message.into() }
    }
}

/// A solver setting that must be finite and > 0.
pub fn positive_setting(setting: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::Config { setting, value: value.to_string(), reason: "must be finite and > 0" })
    }
}

/// A solver budget that must be at least one.
pub fn count_setting<T: Into<u64> + Copy>(setting: &'static str, value: T) -> Result<T> {
    if value.into() >= 1 {
        Ok(value)
    } else {
        Err(Error::Config { setting, value: value.into().to_string(), reason: "must be >= 1" })
    }
}

/// Reads a TOML file into `T`; errors name the file and, for `what` ("atlas", "experiment"…),
/// the line and key that the parser could not take.
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &std::path::Path, what: &'static str) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, what, e))?;
    parse_toml(&text, path, what)
}

/// Parses TOML text into `T`; `path` names the source in errors.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, path: &std::path::Path, what: &'static str) -> Result<T> {
    toml::from_str(text).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        format: what,
        message: e.to_string().trim_end().to_string(),
    })
}
