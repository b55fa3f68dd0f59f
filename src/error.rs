//! The library's error type: every failure names the file, entry, field and value it concerns.

use std::path::PathBuf;

/// Everything that can go wrong in talus, with enough context to fix the input. The message
/// of a variant is its own; its cause, if any, is its [`source`](std::error::Error::source)
/// (print the chain, or use [`Error::chain`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written. The operating system's reason is part of the
    /// message (a leaf of the chain, not a separate cause): "nope.toml: cannot read: No such
    /// file or directory (os error 2)".
    #[error("{path}: {action}: {os}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being attempted ("cannot read", "cannot create folder"…).
        action: &'static str,
        /// The operating system's error (its `kind()` says which).
        os: std::io::Error,
    },
    /// A file is not valid TOML/JSON/CSV, or lacks a required key.
    #[error("{path}: malformed {format}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What it should have been ("atlas", "experiment", "fitted-model JSON"…).
        format: &'static str,
        /// The parser's message: line, column and key.
        message: String,
    },
    /// A value in an input file (or an argument) is out of its admissible range.
    #[error("{path}: {entry}: `{field}` = {value}: {reason}")]
    Invalid {
        /// The file, or the in-memory value (`talus.Atlas.calibrate`, `sweep options`) that held it.
        path: PathBuf,
        /// The entry of the file (a ligament, a simulation…).
        entry: String,
        /// The field within the entry.
        field: String,
        /// The value as given.
        value: String,
        /// What an admissible value is.
        reason: String,
    },
    /// A file or folder that cannot be used as asked: an output folder in use or holding another
    /// job's files, a FIFO where a file is read, a symlink where one is written.
    #[error("{path}: {reason}")]
    File {
        /// The file or folder.
        path: PathBuf,
        /// Why, and what to do instead.
        reason: String,
    },
    /// An output folder (or file) that a job cannot take as asked. `actions` are what the caller
    /// may do about it; each door (the CLI, Python) says them in its own words.
    #[error("{path}: {reason}")]
    Folder {
        /// The folder, or the file in it that is in the way.
        path: PathBuf,
        /// What it holds, or why it cannot be used.
        reason: String,
        /// The choices that would let a job proceed, in the order to offer them.
        actions: &'static [Action],
    },
    /// An option of a job (a keyword of the call, a command-line option) is out of its range.
    #[error("{job}: `{option}{}` = {value}: {reason}", index.map_or(String::new(), |i| format!("[{i}]")))]
    Argument {
        /// The job (`study`, `fit-law`, `plot`…).
        job: &'static str,
        /// The option, by its name in the library's option struct (`threads`, `samples_from`).
        option: &'static str,
        /// Which element of a list the value is (`moments[3]`), if the option is a list.
        index: Option<usize>,
        /// The value given.
        value: String,
        /// What an admissible value is.
        reason: String,
    },
    /// A solver was configured with an inadmissible setting.
    #[error("solver setting `{setting}` = {value}: {reason}")]
    Config {
        /// The setting (a `with_*` builder's name).
        setting: &'static str,
        /// The value given.
        value: String,
        /// What an admissible value is.
        reason: &'static str,
    },
    /// A ligament's fit cannot be used for statics: not converged, non-physical, or (where a
    /// caller refuses that) ended on a bound.
    #[error("ligament {ligament}: A = {a}, B = {b}: {reason}")]
    UnusableFit {
        /// The ligament.
        ligament: String,
        /// Its fitted A \[N\].
        a: f64,
        /// Its fitted B.
        b: f64,
        /// Why it cannot be used, with the solver's termination.
        reason: String,
    },
    /// A solver (argmin, a thread pool, a drawing backend) failed to run.
    #[error("{context}")]
    Solver {
        /// What was being solved or drawn.
        context: String,
        /// The failure reported by the solver.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A numerical evaluation produced a non-finite value, or a result that cannot be used.
    #[error("{context}: {message}")]
    Numerical {
        /// What was being evaluated.
        context: String,
        /// What went wrong.
        message: String,
    },
    /// A run stopped at its caller's request: a study keeps what it finished in its folder, a
    /// batch writes nothing.
    #[error("{path}: interrupted after {done} of {total} {}", if *resumable {
        "samples; they are kept, and a resumed run computes the rest"
    } else {
        "items; nothing was written"
    })]
    Interrupted {
        /// The run's output folder.
        path: PathBuf,
        /// Items finished (and, for a study, written).
        done: usize,
        /// Items in the run.
        total: usize,
        /// Whether the folder keeps what was done, for a resumed run.
        resumable: bool,
    },
    /// An error within a larger task: the task is this message, the error its source.
    #[error("{context}")]
    Within {
        /// The task ("calibrating the atlas of simulation sim3"…).
        context: String,
        /// What went wrong in it.
        #[source]
        source: Box<Error>,
    },
}

/// What a caller can do about an output folder that a job refused ([`Error::Folder`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Write into another folder.
    Elsewhere,
    /// Run again with [`Reuse::Force`](crate::io::job::Reuse::Force).
    Force,
    /// Run again with [`Reuse::Resume`](crate::io::job::Reuse::Resume), to complete the run.
    Resume,
    /// Run again without resuming, to start anew.
    Restart,
    /// Move the file named out of the folder.
    Move,
    /// Wait for the job that holds the folder.
    Wait,
    /// Write the file elsewhere (promote's target).
    OtherTarget,
}

/// Shorthand used throughout the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Wraps an I/O failure with the path and what was being attempted.
    pub fn io(path: impl Into<PathBuf>, action: &'static str, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), action, os: source }
    }

    /// An inadmissible value in a file: which file, entry, field and value, and why.
    pub fn invalid(path: impl Into<PathBuf>, entry: &str, field: &str, value: String, reason: &str) -> Self {
        Error::Invalid { path: path.into(), entry: entry.into(), field: field.into(), value, reason: reason.into() }
    }

    /// An option of `job` out of its range.
    pub fn argument(job: &'static str, option: &'static str, value: impl ToString, reason: impl Into<String>) -> Self {
        Error::Argument { job, option, index: None, value: value.to_string(), reason: reason.into() }
    }

    /// The innermost error of a chain of [`Error::Within`]: the one that says what was wrong.
    pub fn root(&self) -> &Error {
        match self {
            Error::Within { source, .. } => source.root(),
            e => e,
        }
    }

    /// A numerical failure in a named context.
    pub fn numerical(context: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Numerical { context: context.into(), message: message.into() }
    }

    /// A solver that failed to run, keeping its error as the source.
    pub fn solver(context: impl Into<String>, source: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        Error::Solver { context: context.into(), source: source.into() }
    }

    /// This error as the cause of a failure of `context`.
    pub fn within(self, context: impl Into<String>) -> Self {
        Error::Within { context: context.into(), source: Box::new(self) }
    }

    /// The message and every cause, joined by ": " (for one-line reports: a CSV cell, a log).
    pub fn chain(&self) -> String {
        let mut text = self.to_string();
        let mut cause = std::error::Error::source(self);
        while let Some(c) = cause {
            text.push_str(": ");
            text.push_str(&c.to_string());
            cause = c.source();
        }
        text
    }
}

/// The rules of admissible values, each with one test and one wording, so that every check of
/// the library (a file's value, an option, a solver setting) says the same rule the same way.
pub mod rule {
    /// What a value that must be finite and positive is told.
    pub const POSITIVE: &str = "must be finite and > 0";

    /// Whether `v` is finite and > 0 ([`POSITIVE`]).
    pub fn positive(v: f64) -> bool {
        v.is_finite() && v > 0.0
    }

    /// The most starts of a multi-start fit (a seeded Latin hypercube), by every door.
    pub const MAX_STARTS: usize = 100_000;

    /// What a count of starts outside 1 ..= [`MAX_STARTS`] is told.
    pub const STARTS: &str = "must be between 1 and 100000";

    /// Whether `n` starts are admissible ([`STARTS`]).
    pub fn starts(n: usize) -> bool {
        (1..=MAX_STARTS).contains(&n)
    }

    #[cfg(test)]
    mod tests {
        #[test]
        fn the_wording_of_the_starts_names_the_limit() {
            assert!(super::STARTS.ends_with(&super::MAX_STARTS.to_string()));
            assert!(super::starts(1) && super::starts(super::MAX_STARTS));
            assert!(!super::starts(0) && !super::starts(super::MAX_STARTS + 1));
        }
    }
}

/// A solver setting that must be finite and > 0.
pub(crate) fn positive_setting(setting: &'static str, value: f64) -> Result<f64> {
    if rule::positive(value) {
        Ok(value)
    } else {
        Err(Error::Config { setting, value: value.to_string(), reason: rule::POSITIVE })
    }
}

/// A solver budget that must be at least one.
pub(crate) fn count_setting<T: Into<u64> + Copy>(setting: &'static str, value: T) -> Result<T> {
    if value.into() >= 1 {
        Ok(value)
    } else {
        Err(Error::Config { setting, value: value.into().to_string(), reason: "must be >= 1" })
    }
}

/// Parses TOML text into `T`; `path` names the source in errors.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, path: &std::path::Path, what: &'static str) -> Result<T> {
    toml::from_str(text).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        format: what,
        message: e.to_string().trim_end().to_string(),
    })
}
