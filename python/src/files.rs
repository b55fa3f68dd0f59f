//! Study and experiment files as Python objects build them: the fields read by the library's
//! serde schema of the file.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;

use crate::errors::*;
use talus::error::Error;
use talus::experiment::Experiment;
use talus::studies::{Overrides, Study};

/// The file kinds Python builds as objects (`talus.Study`, `talus.Experiment`), each read by
/// the library's serde schema of its file.
#[derive(Clone, Copy)]
pub(crate) enum FileKind {
    Study,
    Experiment,
}

impl FileKind {
    fn named(kind: &str) -> PyResult<FileKind> {
        match kind {
            "study" => Ok(FileKind::Study),
            "experiment" => Ok(FileKind::Experiment),
            other => Err(pyo3::exceptions::PyValueError::new_err(format!("no file kind {other:?}"))),
        }
    }

    fn format(self) -> &'static str {
        match self {
            FileKind::Study => "study TOML",
            FileKind::Experiment => "experiment TOML",
        }
    }

    /// The file's TOML text read by its schema, written back (defaults filled in) and as JSON.
    fn read(self, text: &str, source: &Path) -> PyResult<(String, String)> {
        fn both<F: serde::Serialize + serde::de::DeserializeOwned>(
            text: &str,
            source: &Path,
            format: &'static str,
            toml: fn(&F) -> String,
        ) -> PyResult<(String, String)> {
            let file: F = talus::error::parse_toml(text, source, format).map_err(py_err)?;
            Ok((toml(&file), serde_json::to_string(&file).expect("a file's fields serialise")))
        }
        match self {
            FileKind::Study => both(text, source, self.format(), talus::studies::StudyFile::to_toml_string),
            FileKind::Experiment => {
                both(text, source, self.format(), talus::experiment::ExperimentFile::to_toml_string)
            }
        }
    }
}

/// A file's fields (JSON, as `talus.Study` or `talus.Experiment` holds them) as the TOML text
/// of the file; fields unknown or of the wrong type are refused as in a file (through that
/// text, so that the refusal shows the field's line), naming `source`.
#[pyfunction]
pub(crate) fn file_toml(kind: &str, json: &str, source: PathBuf) -> PyResult<String> {
    let kind = FileKind::named(kind)?;
    let parse = |message: String| py_err(Error::Parse { path: source.clone(), format: kind.format(), message });
    let value: toml::Value = serde_json::from_str(json).map_err(|e| parse(e.to_string()))?;
    let text = toml::to_string(&value).map_err(|e| parse(e.to_string()))?;
    Ok(kind.read(&text, &source)?.0)
}

/// A file's TOML text as the JSON of its fields, defaults filled in (what `from_toml` holds).
#[pyfunction]
pub(crate) fn file_json(kind: &str, text: &str, source: PathBuf) -> PyResult<String> {
    Ok(FileKind::named(kind)?.read(text, &source)?.1)
}

/// Checks a file's TOML text as `talus study` or `talus run` reads a file at `path` (what it
/// names relative to `path`'s folder): a study's patterns, outputs and sizes; an experiment's
/// atlas, calibration and sweeps.
#[pyfunction]
pub(crate) fn check_file(py: Python<'_>, kind: &str, text: &str, path: PathBuf) -> PyResult<()> {
    let kind = FileKind::named(kind)?;
    let checked = match kind {
        FileKind::Study => {
            let file = talus::error::parse_toml(text, &path, kind.format()).map_err(py_err)?;
            py.detach(|| Study::from_study_file(file, &path, &Overrides::default()).map(|_| ()))
        }
        FileKind::Experiment => {
            let file = talus::error::parse_toml(text, &path, kind.format()).map_err(py_err)?;
            py.detach(|| Experiment::from_experiment_file(file, &path).map(|_| ()))
        }
    };
    checked.map_err(py_err)
}
