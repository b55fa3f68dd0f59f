//! Library errors as Python exceptions (`talus.InvalidValueError`…) with their data, named by
//! the keyword that gave the value.

use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;

use talus::error::{Action, Error};

/// A library error as the Python exception of its kind (`talus.InvalidValueError`…), carrying
/// the message with its causes and, where the error has them, `path`, `entry`, `field`,
/// `value` and `reason` as attributes.
pub(crate) fn py_err(e: Error) -> PyErr {
    Python::attach(|py| build_exception(py, &e).unwrap_or_else(|failed| failed))
}

pub(crate) fn build_exception(py: Python<'_>, e: &Error) -> PyResult<PyErr> {
    let mut inner = e;
    while let Error::Within { source, .. } = inner {
        inner = source;
    }
    let mut hint = String::new();
    let (class, fields): (&str, [Option<String>; 5]) = match inner {
        Error::Argument { job, option, index, value, reason } => (
            "InvalidValueError",
            [
                Some(format!("talus.{}", job.replace('-', "_"))),
                Some("argument".into()),
                Some(format!("{option}{}", index.map_or(String::new(), |i| format!("[{i}]")))),
                Some(value.clone()),
                Some(reason.clone()),
            ],
        ),
        Error::Folder { path, reason, actions } => {
            hint = in_python_words(actions);
            ("FileError", [Some(path.display().to_string()), None, None, None, Some(reason.clone())])
        }
        Error::Invalid { path, entry, field, value, reason } => (
            "InvalidValueError",
            [
                Some(path.display().to_string()),
                Some(entry.clone()),
                Some(field.clone()),
                Some(value.clone()),
                Some(reason.clone()),
            ],
        ),
        Error::Config { setting, value, reason } => (
            "InvalidValueError",
            [None, None, Some(setting.to_string()), Some(value.clone()), Some(reason.to_string())],
        ),
        Error::Parse { path, message, .. } => {
            ("ParseError", [Some(path.display().to_string()), None, None, None, Some(message.clone())])
        }
        Error::Io { path, action, os } => {
            ("FileError", [Some(path.display().to_string()), None, None, None, Some(format!("{action}: {os}"))])
        }
        Error::File { path, reason } => {
            ("FileError", [Some(path.display().to_string()), None, None, None, Some(reason.clone())])
        }
        Error::UnusableFit { ligament, reason, .. } => {
            ("UnusableFitError", [None, Some(ligament.clone()), None, None, Some(reason.clone())])
        }
        Error::Interrupted { .. } => return Ok(PyKeyboardInterrupt::new_err(e.chain())),
        _ => ("SolverError", [None, None, None, None, None]),
    };
    let errors = py.import("talus._errors")?;
    let exception = errors.getattr(class)?.call1((format!("{}{hint}", e.chain()),))?;
    for (name, value) in ["path", "entry", "field", "value", "reason"].into_iter().zip(fields) {
        exception.setattr(name, value)?;
    }
    Ok(PyErr::from_value(exception))
}

/// What to do about a refused folder, in a Python caller's words (the keywords of the call).
pub(crate) fn in_python_words(actions: &[Action]) -> String {
    let words: Vec<&str> = actions
        .iter()
        .map(|a| match a {
            Action::Elsewhere => "choose another out=",
            Action::Force => "pass force=True to replace them",
            Action::Resume => "pass resume=True to complete it",
            Action::Restart => "pass resume=False to start anew",
            Action::Move => "move them out of the folder",
            Action::Wait => "wait for that job",
            Action::OtherTarget => "choose another to=",
        })
        .collect();
    if words.is_empty() {
        String::new()
    } else {
        format!(" ({})", words.join(", or "))
    }
}

/// A value given to a Python function that the library cannot take.
pub(crate) fn invalid(function: &str, field: &str, value: String, reason: &str) -> PyErr {
    py_err(Error::invalid(format!("talus.{function}"), "argument", field, value, reason))
}

/// A library error about a value that a Python keyword gave, named by that keyword: the
/// library names a value given in memory by its column or field (`sigma_n[2]`, `to_nm`).
/// `names` pairs the library's name with the keyword; other errors pass through.
pub(crate) fn by_keyword<'a>(function: &'a str, names: &'a [(&str, &str)]) -> impl Fn(Error) -> PyErr + 'a {
    move |e| {
        let (field, value, reason) = match &e {
            Error::Invalid { field, value, reason, .. } => (field.clone(), value, reason),
            Error::Argument { option, index, value, reason, .. } => {
                (format!("{option}{}", index.map_or(String::new(), |i| format!("[{i}]"))), value, reason)
            }
            _ => return py_err(e),
        };
        for (name, keyword) in names {
            if let Some(rest) = field.strip_prefix(name).filter(|r| r.is_empty() || r.starts_with('[')) {
                return invalid(function, &format!("{keyword}{rest}"), value.clone(), reason);
            }
        }
        py_err(e)
    }
}

/// A name of a serde enum (`"funk"`, `"gauss-newton"`) as the enum, or the error that lists the choices.
pub(crate) fn parse_name<T: serde::de::DeserializeOwned>(
    function: &str,
    field: &str,
    name: &str,
    choices: &str,
) -> PyResult<T> {
    serde_json::from_value(serde_json::Value::String(name.to_string()))
        .map_err(|_| invalid(function, field, format!("{name:?}"), &format!("must be one of {choices}")))
}
