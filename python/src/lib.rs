//! `talus._talus`: the compiled half of the Python package. Every number comes from the talus
//! library itself; this file only converts between Python and Rust and releases the GIL while
//! the library computes. The Python half (`talus/__init__.py`) builds the DataFrames.
//!
//! Summaries and reports cross as JSON text, not through pythonize: the dict Python builds is then
//! exactly `json.load` of the file the CLI writes (NaN as null included), and parsing the paper's
//! 8.7 kB summary.json takes 86 µs in CPython 3.12, 0.2 % of the 40 ms run that made it.

use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyString, PyTuple};

use talus::calibration::fitted::FittedModel;
use talus::calibration::tensile::{fit_law as fit_law_rs, TensileData};
use talus::calibration::{calibrate, Calibration as RsCalibration, CalibrationSettings};
use talus::equilibrium::decimal_steps;
use talus::error::{Action, Error};
use talus::experiment::Experiment;
use talus::formats::tables;
use talus::geometry::atlas::Atlas as RsAtlas;
use talus::geometry::parameter::ParameterPath;
use talus::geometry::pattern::all_parameters;
use talus::io::job::Reuse;
use talus::io::progress::{Cancel, Progress};
use talus::io::table::{Table, Values};
use talus::jobs::{self, Folder};
use talus::model::law::Law;
use talus::report::text;
use talus::solver::driver::{MultiStart, SolverKind, SolverSettings};
use talus::statics::equilibrium::EquilibriumSolver;
use talus::statics::model::PlanarModel;
use talus::statics::sweep::{sweep_loads, SweepSpec};
use talus::studies::{Overrides, Shard, Study};
use talus::targets::Targets;

/// A library error as the Python exception of its kind (`talus.InvalidValueError`…), carrying
/// the message with its causes and, where the error has them, `path`, `entry`, `field`,
/// `value` and `reason` as attributes.
fn py_err(e: Error) -> PyErr {
    Python::attach(|py| build_exception(py, &e).unwrap_or_else(|failed| failed))
}

fn build_exception(py: Python<'_>, e: &Error) -> PyResult<PyErr> {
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
fn in_python_words(actions: &[Action]) -> String {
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
fn invalid(function: &str, field: &str, value: String, reason: &str) -> PyErr {
    py_err(Error::invalid(format!("talus.{function}"), "argument", field, value, reason))
}

/// A library error about a value that a Python keyword gave, named by that keyword: the
/// library names a value given in memory by its column or field (`sigma_n[2]`, `to_nm`).
/// `names` pairs the library's name with the keyword; other errors pass through.
fn by_keyword<'a>(function: &'a str, names: &'a [(&str, &str)]) -> impl Fn(Error) -> PyErr + 'a {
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
fn parse_name<T: serde::de::DeserializeOwned>(function: &str, field: &str, name: &str, choices: &str) -> PyResult<T> {
    serde_json::from_value(serde_json::Value::String(name.to_string()))
        .map_err(|_| invalid(function, field, format!("{name:?}"), &format!("must be one of {choices}")))
}

/// The solver settings of a fit from the Python keywords.
fn solver_settings(
    function: &str,
    solver: &str,
    multistart: u32,
    seed: u64,
    projection: bool,
) -> PyResult<SolverSettings> {
    let kind: SolverKind = parse_name(function, "solver", solver, "lm, gauss-newton, trust-region, nelder-mead")?;
    use talus::error::rule;
    if !rule::starts(multistart as usize) {
        return Err(invalid(function, "multistart", multistart.to_string(), rule::STARTS));
    }
    Ok(SolverSettings {
        kind,
        multistart: (multistart > 1).then_some(MultiStart { starts: multistart as usize, seed }),
        separable: projection,
        ..SolverSettings::default()
    })
}

/// A table as `(names, rows, blocks)`, the block structure of a pandas DataFrame, built
/// without copies on the Python side: each block is `(kind, data, positions, mask)` with kind
/// `"float"`, `"int"`, `"bool"` or `"object"` (data a 2D array, one row per column, at the
/// column positions given) or `"Int64"` / `"boolean"` (one column with absent values: data and
/// the mask of the absent ones).
fn table_to_py<'py>(py: Python<'py>, table: Table) -> PyResult<Bound<'py, PyTuple>> {
    let rows = table.rows();
    let names: Vec<String> = table.columns.iter().map(|(n, _)| n.clone()).collect();
    let float_columns =
        table.columns.iter().filter(|(_, v)| matches!(v, Values::Float(_) | Values::OptFloat(_))).count();
    let mut floats: (Vec<f64>, Vec<i64>) = (Vec::with_capacity(float_columns * rows), Vec::new());
    let mut ints: (Vec<i64>, Vec<i64>) = (Vec::new(), Vec::new());
    let mut bools: (Vec<bool>, Vec<i64>) = (Vec::new(), Vec::new());
    let mut texts: (Vec<Py<PyAny>>, Vec<i64>) = (Vec::new(), Vec::new());
    let blocks = PyList::empty(py);
    let none = || py.None().into_bound(py);
    let mut strings = Strings::default();
    for (position, (_, values)) in table.columns.into_iter().enumerate() {
        let at = position as i64;
        match values {
            Values::Float(v) => {
                floats.0.extend(v);
                floats.1.push(at);
            }
            Values::OptFloat(v) => {
                floats.0.extend(v.into_iter().map(|x| x.unwrap_or(f64::NAN)));
                floats.1.push(at);
            }
            Values::Count(v) if v.iter().all(Option::is_some) => {
                ints.0.extend(v.into_iter().map(|x| x.map_or(0, |x| x as i64)));
                ints.1.push(at);
            }
            Values::Bool(v) if v.iter().all(Option::is_some) => {
                bools.0.extend(v.into_iter().map(|x| x.unwrap_or_default()));
                bools.1.push(at);
            }
            Values::Count(v) => blocks.append(nullable(py, "Int64", v, |x| x as i64, at)?)?,
            Values::Bool(v) => blocks.append(nullable(py, "boolean", v, |x| x, at)?)?,
            Values::Text(v) => {
                for t in v {
                    texts.0.push(strings.get(py, t));
                }
                texts.1.push(at);
            }
        }
    }
    fn block<'py, T: numpy::Element>(
        py: Python<'py>,
        kind: &str,
        (data, positions): (Vec<T>, Vec<i64>),
        rows: usize,
        mask: Bound<'py, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyTuple>>> {
        if positions.is_empty() {
            return Ok(None);
        }
        let array = PyArray1::from_vec(py, data).reshape([positions.len(), rows])?;
        let positions = PyArray1::from_vec(py, positions);
        Ok(Some(PyTuple::new(py, [kind.into_pyobject(py)?.into_any(), array.into_any(), positions.into_any(), mask])?))
    }
    for b in [
        block(py, "float", floats, rows, none())?,
        block(py, "int", ints, rows, none())?,
        block(py, "bool", bools, rows, none())?,
        block(py, "object", texts, rows, none())?,
    ]
    .into_iter()
    .flatten()
    {
        blocks.append(b)?;
    }
    PyTuple::new(py, [PyTuple::new(py, names)?.into_any(), rows.into_pyobject(py)?.into_any(), blocks.into_any()])
}

/// The Python strings of a table's text cells, each distinct text made once: a sweep's method
/// and reason columns repeat a few names over every row.
#[derive(Default)]
struct Strings(Vec<(Cow<'static, str>, Py<PyAny>)>);

impl Strings {
    /// Texts beyond this many distinct ones are made per cell, not looked up.
    const CAPACITY: usize = 16;

    fn get(&mut self, py: Python<'_>, text: Cow<'static, str>) -> Py<PyAny> {
        if let Some((_, s)) = self.0.iter().find(|(t, _)| *t == text) {
            return s.clone_ref(py);
        }
        let s = PyString::new(py, &text).into_any().unbind();
        if self.0.len() < Self::CAPACITY {
            self.0.push((text, s.clone_ref(py)));
        }
        s
    }
}

/// One column with absent values: `(kind, values, positions, mask)`.
fn nullable<'py, T: Copy, E: numpy::Element + Default>(
    py: Python<'py>,
    kind: &str,
    values: Vec<Option<T>>,
    convert: impl Fn(T) -> E,
    position: i64,
) -> PyResult<Bound<'py, PyTuple>> {
    let data: Vec<E> = values.iter().map(|v| v.map(&convert).unwrap_or_default()).collect();
    let mask: Vec<bool> = values.iter().map(Option::is_none).collect();
    PyTuple::new(
        py,
        [
            kind.into_pyobject(py)?.into_any(),
            PyArray1::from_vec(py, data).into_any(),
            PyArray1::from_vec(py, vec![position]).into_any(),
            PyArray1::from_vec(py, mask).into_any(),
        ],
    )
}

/// An atlas: 3D attachments, literature stiffness and contact spheres (immutable; edits return
/// a new atlas).
#[pyclass(frozen, module = "talus._talus", name = "Atlas")]
#[derive(Clone)]
struct PyAtlas {
    atlas: RsAtlas,
    /// Where it came from, for error messages.
    source: PathBuf,
}

#[pymethods]
impl PyAtlas {
    /// Reads an atlas TOML file.
    #[staticmethod]
    fn from_toml(py: Python<'_>, path: PathBuf) -> PyResult<PyAtlas> {
        let atlas = py.detach(|| RsAtlas::from_file(&path)).map_err(py_err)?;
        Ok(PyAtlas { atlas, source: path })
    }

    /// An atlas from the JSON text of a dict with the TOML file's keys; `source` names it in errors.
    #[staticmethod]
    fn from_json(text: &str, source: &str) -> PyResult<PyAtlas> {
        let path = PathBuf::from(source);
        let atlas: RsAtlas = serde_json::from_str(text)
            .map_err(|e| py_err(Error::Parse { path: path.clone(), format: "atlas", message: e.to_string() }))?;
        atlas.validate(&path).map_err(py_err)?;
        Ok(PyAtlas { atlas, source: path })
    }

    /// The atlas as JSON (the TOML file's keys).
    fn to_json(&self) -> String {
        serde_json::to_string(&self.atlas).expect("an atlas serialises")
    }

    /// The atlas as TOML, as `talus identify` writes one.
    fn to_toml(&self) -> String {
        self.atlas.to_toml_string()
    }

    /// The atlas's name (`[meta] name`).
    #[getter]
    fn name(&self) -> String {
        self.atlas.meta.name.clone()
    }

    /// Where the atlas came from.
    #[getter]
    fn source(&self) -> String {
        self.source.display().to_string()
    }

    /// One row per ligament: attachments [mm], literature A [N] and B, reference strain, the
    /// 3D length at neutral [mm].
    fn ligament_columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let l = &self.atlas.ligaments;
        let float = |f: &dyn Fn(&talus::geometry::atlas::LigamentSpec) -> f64| Values::Float(l.iter().map(f).collect());
        let mut t = Table::default();
        t.push("ligament", Values::Text(l.iter().map(|s| s.name.clone().into()).collect()));
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            t.push(format!("tfs_{axis}_mm"), float(&|s| s.tfs[k]));
        }
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            t.push(format!("tcs_{axis}_mm"), float(&|s| s.tcs[k]));
        }
        t.push("A_n", float(&|s| s.a));
        t.push("B", float(&|s| s.b));
        t.push("reference_strain", float(&|s| s.reference_strain));
        t.push("length_3d_mm", float(&|s| s.neutral_length_3d()));
        t.push("source", Values::Text(l.iter().map(|s| s.source.clone().into()).collect()));
        table_to_py(py, t)
    }

    /// One row per contact pair: sphere centres [mm] and radii [mm], E [MPa], ν, the
    /// penetration at neutral [mm].
    fn contact_columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let c = &self.atlas.contacts;
        let float = |f: &dyn Fn(&talus::geometry::atlas::ContactSpec) -> f64| Values::Float(c.iter().map(f).collect());
        let mut t = Table::default();
        t.push("contact", Values::Text(c.iter().map(|s| s.name.clone().into()).collect()));
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            t.push(format!("tfs_center_{axis}_mm"), float(&|s| s.tfs_center[k]));
        }
        t.push("tfs_radius_mm", float(&|s| s.tfs_radius));
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            t.push(format!("tcs_center_{axis}_mm"), float(&|s| s.tcs_center[k]));
        }
        t.push("tcs_radius_mm", float(&|s| s.tcs_radius));
        t.push("E_mpa", float(&|s| s.e));
        t.push("nu", float(&|s| s.nu));
        t.push("penetration_mm", float(&|s| s.neutral_penetration()));
        t.push("source", Values::Text(c.iter().map(|s| s.source.clone().into()).collect()));
        table_to_py(py, t)
    }

    /// Every parameter path of the atlas (`PTT.tfs.y`, `medial.tcs_radius`, `ATT.A`…).
    fn parameters(&self) -> Vec<String> {
        all_parameters(&self.atlas)
    }

    /// The value of one parameter path.
    fn get(&self, path: &str) -> PyResult<f64> {
        parameter(path, "Atlas.get", "path")?.get(&self.atlas, &self.source).map_err(py_err)
    }

    /// A new atlas with the given parameters set to (or, with `shift`, moved by) the values.
    fn edited(&self, values: Vec<(String, f64)>, shift: bool) -> PyResult<PyAtlas> {
        let mut atlas = self.atlas.clone();
        let (function, keyword) = if shift { ("Atlas.shifted", "deltas") } else { ("Atlas.with_values", "values") };
        for (path, value) in values {
            let p = parameter(&path, function, keyword)?;
            if !value.is_finite() {
                return Err(invalid(function, &path, format!("{value:?}"), "must be finite"));
            }
            match shift {
                true => p.shift(&mut atlas, value, &self.source),
                false => p.set(&mut atlas, value, &self.source),
            }
            .map_err(py_err)?;
        }
        atlas.validate(&self.source).map_err(py_err)?;
        Ok(PyAtlas { atlas, source: self.source.clone() })
    }

    /// Calibrates the atlas (3D targets, then one planar fit per ligament, Eq. 10).
    #[pyo3(signature = (law, displacements, solver, multistart, seed, projection))]
    #[allow(clippy::too_many_arguments)]
    fn calibrate(
        &self,
        py: Python<'_>,
        law: &str,
        displacements: Option<Vec<[f64; 3]>>,
        solver: &str,
        multistart: u32,
        seed: u64,
        projection: bool,
    ) -> PyResult<PyCalibration> {
        let law: Law = parse_name("Atlas.calibrate", "law", law, "funk, literal, blankevoort")?;
        let mut settings = CalibrationSettings {
            law,
            solver: solver_settings("Atlas.calibrate", solver, multistart, seed, projection)?,
            ..CalibrationSettings::default()
        };
        if let Some(d) = displacements {
            settings.displacements_mm = d;
        }
        settings.validate(&self.atlas, Path::new("talus.Atlas.calibrate")).map_err(py_err)?;
        let atlas = self.atlas.clone();
        let calibration = py.detach(|| calibrate(&atlas, &settings)).map_err(py_err)?;
        Ok(PyCalibration::new(atlas, self.source.clone(), settings, calibration))
    }
}

/// One parameter path, or the error naming it.
fn parameter(path: &str, function: &str, keyword: &str) -> PyResult<ParameterPath> {
    path.parse::<ParameterPath>().map_err(|reason| invalid(function, keyword, format!("{path:?}"), &reason))
}

/// A calibrated atlas: its 3D targets, its fits and, when every fit can be used, the planar model.
#[pyclass(frozen, module = "talus._talus", name = "Calibration")]
struct PyCalibration {
    atlas: RsAtlas,
    source: PathBuf,
    settings: CalibrationSettings,
    calibration: RsCalibration,
    /// The fitted model and its planar statics, or why a fit cannot be used.
    model: Result<(FittedModel, PlanarModel), String>,
}

impl PyCalibration {
    fn new(
        atlas: RsAtlas,
        source: PathBuf,
        settings: CalibrationSettings,
        calibration: RsCalibration,
    ) -> PyCalibration {
        let model = FittedModel::new(&atlas, &settings, &calibration)
            .and_then(|f| PlanarModel::from_fitted(&f).map(|m| (f, m)))
            .map_err(|e| e.chain());
        PyCalibration { atlas, source, settings, calibration, model }
    }

    fn planar(&self) -> PyResult<&PlanarModel> {
        match &self.model {
            Ok((_, m)) => Ok(m),
            Err(why) => Err(py_err(Error::numerical("this calibration has no planar model", why.clone()))),
        }
    }
}

#[pymethods]
impl PyCalibration {
    /// A fitted model written by `talus calibrate` or `talus run` (fitted.json).
    #[staticmethod]
    fn from_json(py: Python<'_>, path: PathBuf) -> PyResult<PyCalibration> {
        let fitted = py.detach(|| FittedModel::from_file(&path)).map_err(py_err)?;
        let settings = fitted.settings().clone();
        let targets = Targets::compute(fitted.atlas(), settings.law, &settings.displacements_mm);
        let calibration = RsCalibration { targets, fits: fitted.fits().to_vec() };
        let model = PlanarModel::from_fitted(&fitted).map_err(py_err)?;
        Ok(PyCalibration {
            atlas: fitted.atlas().clone(),
            source: path,
            settings,
            calibration,
            model: Ok((fitted, model)),
        })
    }

    /// The fits, one row per ligament (the columns of fitted.csv).
    fn fit_columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        table_to_py(py, tables::fitted_table(&self.calibration.fits))
    }

    /// The 3D targets, one row per ligament and displacement (the columns of targets.csv).
    fn target_columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        table_to_py(py, tables::targets_table(&self.calibration.targets))
    }

    /// Whether every fit can be used in statics.
    #[getter]
    fn usable(&self) -> bool {
        self.model.is_ok()
    }

    /// Why a fit cannot be used, or None.
    #[getter]
    fn unusable_reason(&self) -> Option<String> {
        self.model.as_ref().err().cloned()
    }

    /// The law fitted.
    #[getter]
    fn law(&self) -> String {
        self.settings.law.name().to_string()
    }

    /// The atlas calibrated.
    #[getter]
    fn atlas(&self) -> PyAtlas {
        PyAtlas { atlas: self.atlas.clone(), source: self.source.clone() }
    }

    /// fitted.json's text (Err if a fit cannot be used).
    fn fitted_json(&self) -> PyResult<String> {
        self.planar()?;
        Ok(self.model.as_ref().map(|(f, _)| f.to_json()).expect("checked"))
    }

    /// Writes what `talus calibrate --out PATH` writes: PATH, and beside it the two tables.
    fn write(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let files = jobs::calibrate::calibration_files(&path).map_err(py_err)?;
        let outputs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
        jobs::refuse_input_as_output(&outputs, &[&self.source]).map_err(py_err)?;
        py.detach(|| jobs::calibrate::write_calibration(&path, &self.atlas, &self.settings, &self.calibration))
            .map_err(py_err)?;
        Ok(())
    }
}

/// A numpy array's numbers: a contiguous array read in place, another copied once.
fn in_place<'a>(array: &'a PyReadonlyArray1<'_, f64>) -> Cow<'a, [f64]> {
    match array.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(array.as_array().to_vec()),
    }
}

/// An optional load direction's parts from keywords: a named axis (checked against the list),
/// or a direction with its kind.
fn load_keywords(
    f: &str,
    axis: Option<&str>,
    load: Option<&str>,
) -> PyResult<(Option<talus::experiment::load::Axis>, Option<talus::experiment::load::LoadKind>)> {
    let names = talus::experiment::load::AXES.map(|a| a.name()).join(", ");
    let axis = axis.map(|a| parse_name(f, "axis", a, &names)).transpose()?;
    let load = load.map(|l| parse_name(f, "load", l, "moment, force")).transpose()?;
    Ok((axis, load))
}

/// Solves the planar statics at each load (moments [N·m] about plantarflexion by default, or
/// forces [N] along a force `axis` or `direction`), or with `angle` at each prescribed angle
/// [deg]; returns the sweep table's columns. `keyword` names `values` in errors (`loads`,
/// `moments` or `angles`: the keyword the caller gave them by).
#[pyfunction]
#[pyo3(signature = (calibration, values, keyword, angle, axis, direction, load, point_mm, axial_n))]
#[allow(clippy::too_many_arguments)]
fn sweep<'py>(
    py: Python<'py>,
    calibration: &PyCalibration,
    values: PyReadonlyArray1<'py, f64>,
    keyword: &str,
    angle: bool,
    axis: Option<&str>,
    direction: Option<[f64; 3]>,
    load: Option<&str>,
    point_mm: Option<[f64; 3]>,
    axial_n: f64,
) -> PyResult<Bound<'py, PyTuple>> {
    let f = "sweep";
    let (axis, load) = load_keywords(f, axis, load)?;
    let options = talus::experiment::load::LoadOptions { axis, direction, load, point_mm, axial_n };
    let model = calibration.planar()?;
    let atlas = &calibration.atlas;
    let solver = EquilibriumSolver::new();
    let loads = in_place(&values);
    // The sweep and its table with the GIL released: only the arrays are made holding it.
    let table = py
        .detach(|| {
            let result = talus::experiment::sweep_model(atlas, model, (&options, angle), &loads, &solver);
            result.map(|r| tables::sweep_table(model, &r))
        })
        .map_err(by_keyword(
            f,
            &[
                ("moments", keyword),
                ("forces", keyword),
                ("angles", keyword),
                ("axial_n", "axial_n"),
                ("point_mm", "point_mm"),
                ("direction", "direction"),
                ("load", "load"),
                ("axis", "axis"),
            ],
        ))?;
    table_to_py(py, table)
}

/// Solves the spatial statics of an atlas's 3D model in six degrees of freedom at each load
/// (moments [N·m] or forces [N] along `axis` or `direction`, positive in its sense); returns the
/// spatial table's columns (spatial/NAME.csv). `keyword` names `values` in errors.
#[pyfunction]
#[pyo3(signature = (atlas, values, keyword, axis, direction, load, point_mm, plantarflexion_deg, axial_n, cut, dof, law))]
#[allow(clippy::too_many_arguments)]
fn spatial_sweep<'py>(
    py: Python<'py>,
    atlas: &PyAtlas,
    values: PyReadonlyArray1<'py, f64>,
    keyword: &str,
    axis: Option<&str>,
    direction: Option<[f64; 3]>,
    load: Option<&str>,
    point_mm: Option<[f64; 3]>,
    plantarflexion_deg: Option<f64>,
    axial_n: f64,
    cut: Vec<String>,
    dof: &str,
    law: &str,
) -> PyResult<Bound<'py, PyTuple>> {
    let f = "spatial_sweep";
    let (axis, load) = load_keywords(f, axis, load)?;
    let options = talus::experiment::spatial::SpatialOptions {
        load: talus::experiment::load::LoadOptions { axis, direction, load, point_mm, axial_n },
        plantarflexion_deg,
        cut,
        dof: parse_name(f, "dof", dof, "six, planar")?,
    };
    let law: Law = parse_name(f, "law", law, "funk, literal, blankevoort")?;
    let values = in_place(&values);
    let solver = talus::spatial::equilibrium::SpatialSolver::new();
    let table = py
        .detach(|| {
            let case = talus::experiment::spatial::sweep_atlas(&atlas.atlas, law, &options, &values, &solver);
            case.map(|c| talus::formats::spatial::spatial_table(&c))
        })
        .map_err(by_keyword(
            f,
            &[
                ("plantarflexion_deg", "plantarflexion_deg"),
                ("axial_n", "axial_n"),
                ("cut", "cut"),
                ("values", keyword),
                ("axis", "axis"),
                ("direction", "direction"),
                ("load", "load"),
                ("point_mm", "point_mm"),
            ],
        ))?;
    table_to_py(py, table)
}

/// The families of outputs a study or an identification reads: (grammar, sweeps, meaning).
#[pyfunction]
fn output_families() -> Vec<(&'static str, &'static str, &'static str)> {
    talus::experiment::output::FAMILIES.iter().map(|f| (f.grammar, f.models.name(), f.meaning)).collect()
}

/// The seconds each of `repeats` moment sweeps takes inside the library alone (no Python
/// objects), with `table` its table too (the same call as `talus.sweep` from Rust): the
/// baselines that `bench/python_overhead.py` measures `talus.sweep` against.
#[pyfunction]
fn sweep_seconds(
    py: Python<'_>,
    calibration: &PyCalibration,
    moments: Vec<f64>,
    repeats: usize,
    table: bool,
) -> PyResult<Vec<f64>> {
    let model = calibration.planar()?;
    let solver = EquilibriumSolver::new();
    py.detach(|| {
        (0..repeats)
            .map(|_| {
                let start = std::time::Instant::now();
                let result = sweep_loads(model, &moments, &solver)?;
                if table {
                    std::hint::black_box(tables::sweep_table(model, &result));
                }
                std::hint::black_box(result);
                Ok(start.elapsed().as_secs_f64())
            })
            .collect::<talus::Result<Vec<f64>>>()
    })
    .map_err(py_err)
}

/// `steps` loads from `start` to `stop`, ends included, as the CLI's `--from --to --steps`
/// makes them (decimal steps come out as the nearest doubles).
#[pyfunction]
fn steps<'py>(py: Python<'py>, start: f64, stop: f64, num: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
    SweepSpec { from_nm: start, to_nm: stop, steps: num }
        .validate("talus.steps")
        .map_err(by_keyword("steps", &[("from_nm", "start"), ("to_nm", "stop"), ("steps", "num")]))?;
    Ok(PyArray1::from_vec(py, decimal_steps(start, stop, num)))
}

/// The folder of a job called from Python: `out`, as `resume` and `force` ask; the manifest
/// records the call.
fn folder(function: &'static str, out: &Path, main: &Path, resume: bool, force: bool) -> PyResult<Folder> {
    let reuse = Reuse::asked(function, resume, force).map_err(py_err)?;
    let command = vec![format!("(python) talus.{function}"), main.display().to_string()];
    Ok(Folder::new(out).with_reuse(reuse).with_command(command))
}

/// Runs an experiment file (with `atlas`, on that atlas instead of the file's); with `out`,
/// writes the folder `talus run` writes. Returns the summary's JSON, per simulation its
/// table's columns, per calibration its fits' and targets' columns, the load steps not
/// accepted (planar and spatial), the warnings, per spatial sweep its table's columns, and
/// the spatial summary's JSON (None without spatial sweeps).
#[pyfunction]
#[pyo3(signature = (path, out, figures, force, atlas=None))]
#[allow(clippy::type_complexity)]
fn run_experiment<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: Option<PathBuf>,
    figures: bool,
    force: bool,
    atlas: Option<&PyAtlas>,
) -> PyResult<(
    String,
    Bound<'py, PyList>,
    Bound<'py, PyList>,
    Vec<String>,
    Vec<String>,
    Bound<'py, PyList>,
    Option<String>,
)> {
    let mut experiment = py.detach(|| Experiment::from_file(&path)).map_err(py_err)?;
    if let Some(a) = atlas {
        if out.is_some() {
            return Err(invalid(
                "run_experiment",
                "atlas",
                a.atlas.meta.name.clone(),
                "an atlas in memory runs without out= (a folder's manifest names the files it read): \
                 write it with Atlas.to_toml and name it in the experiment to keep a folder",
            ));
        }
        experiment.calibration_settings().validate(&a.atlas, &a.source).map_err(py_err)?;
        experiment = Experiment { atlas: a.atlas.clone(), atlas_path: a.source.clone(), ..experiment };
    }
    let folder = out.as_deref().map(|o| folder("run_experiment", o, &path, false, force)).transpose()?;
    // The run and every table with the GIL released: only the arrays are made holding it.
    let (run, sim_tables, calibration_tables, spatial_tables) = py
        .detach(|| {
            let run = match &folder {
                Some(folder) => jobs::run::run(&experiment, &path, folder, figures),
                None => jobs::run::compute(&experiment).map(|(run, _)| run),
            }?;
            let result = &run.result;
            let sims: Vec<_> = result
                .simulations
                .iter()
                .map(|s| (s.spec.name.clone(), tables::sweep_table(&s.model, &s.sweep)))
                .collect();
            let calibrations: Vec<_> = result
                .calibrations
                .iter()
                .map(|c| {
                    let fits = tables::fitted_table(&c.calibration.fits);
                    (c.label.clone(), fits, tables::targets_table(&c.calibration.targets))
                })
                .collect();
            let spatial: Vec<_> = run
                .result
                .spatial
                .iter()
                .map(|c| (c.name.clone(), talus::formats::spatial::spatial_table(c)))
                .collect();
            Ok::<_, Error>((run, sims, calibrations, spatial))
        })
        .map_err(py_err)?;
    let (summary, warnings) = (&run.summary, run.warnings.clone());
    let sims = PyList::empty(py);
    for (name, table) in sim_tables {
        sims.append((name, table_to_py(py, table)?))?;
    }
    let calibrations = PyList::empty(py);
    for (label, fits, targets) in calibration_tables {
        calibrations.append((label, table_to_py(py, fits)?, table_to_py(py, targets)?))?;
    }
    let spatial = PyList::empty(py);
    for (name, table) in spatial_tables {
        spatial.append((name, table_to_py(py, table)?))?;
    }
    let json = serde_json::to_string(summary).expect("a summary serialises");
    let spatial_json = run.spatial_summary.as_ref().map(|s| serde_json::to_string(s).expect("a summary serialises"));
    Ok((json, sims, calibrations, run.failures(), warnings, spatial, spatial_json))
}

/// A study's progress as two counters, which the waiting Python thread reads and hands to its
/// callback: the study's own thread never takes the GIL.
#[derive(Default)]
struct Counter {
    total: std::sync::atomic::AtomicUsize,
    done: std::sync::atomic::AtomicUsize,
}

impl Progress for Counter {
    fn start(&self, total: usize, done: usize) {
        self.total.store(total, Ordering::Relaxed);
        self.done.store(done, Ordering::Relaxed);
    }

    fn advance(&self, items: usize) {
        self.done.fetch_add(items, Ordering::Relaxed);
    }
}

/// Runs `job` on a thread of its own while this one waits without the GIL, hands `progress`
/// (done, total) to `callback` when it moves, and looks for Ctrl-C ten times a second (Python's
/// signal handlers run only on the main thread, with the GIL): Ctrl-C raises `cancel` and waits
/// for the job to stop after the work in flight.
fn run_watched<T: Send + 'static>(
    py: Python<'_>,
    cancel: &Cancel,
    progress: &Counter,
    callback: Option<&Bound<'_, PyAny>>,
    job: impl FnOnce() -> talus::Result<T> + Send + 'static,
) -> PyResult<T> {
    let (sender, receiver) = std::sync::mpsc::channel();
    // A Mutex makes the receiver shareable with the GIL-free closures below.
    let receiver = std::sync::Mutex::new(receiver);
    let wait = |timeout: Duration| receiver.lock().expect("only this thread locks it").recv_timeout(timeout);
    let worker = std::thread::spawn(move || {
        let _ = sender.send(job());
    });
    let mut shown = (usize::MAX, usize::MAX);
    let outcome = loop {
        let now = (progress.done.load(Ordering::Relaxed), progress.total.load(Ordering::Relaxed));
        if let Some(f) = callback.filter(|_| now != shown && now.1 > 0) {
            f.call1(now)?;
            shown = now;
        }
        match py.detach(|| wait(Duration::from_millis(100))) {
            Ok(outcome) => break outcome,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                if let Err(interrupt) = py.check_signals() {
                    cancel.raise();
                    let finished = py.detach(|| wait(Duration::MAX));
                    let _ = worker.join();
                    return Err(match finished {
                        Ok(Err(e @ Error::Interrupted { .. })) => PyKeyboardInterrupt::new_err(e.chain()),
                        _ => interrupt,
                    });
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                return Err(py_err(Error::numerical("talus", "the job's thread ended without a result")))
            }
        }
    };
    let _ = worker.join();
    if let Some(f) = callback {
        let now = (progress.done.load(Ordering::Relaxed), progress.total.load(Ordering::Relaxed));
        if now != shown && now.1 > 0 {
            f.call1(now)?;
        }
    }
    outcome.map_err(py_err)
}

/// The file kinds Python builds as objects (`talus.Study`, `talus.Experiment`), each read by
/// the library's serde schema of its file.
#[derive(Clone, Copy)]
enum FileKind {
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
fn file_toml(kind: &str, json: &str, source: PathBuf) -> PyResult<String> {
    let kind = FileKind::named(kind)?;
    let parse = |message: String| py_err(Error::Parse { path: source.clone(), format: kind.format(), message });
    let value: toml::Value = serde_json::from_str(json).map_err(|e| parse(e.to_string()))?;
    let text = toml::to_string(&value).map_err(|e| parse(e.to_string()))?;
    Ok(kind.read(&text, &source)?.0)
}

/// A file's TOML text as the JSON of its fields, defaults filled in (what `from_toml` holds).
#[pyfunction]
fn file_json(kind: &str, text: &str, source: PathBuf) -> PyResult<String> {
    Ok(FileKind::named(kind)?.read(text, &source)?.1)
}

/// Checks a file's TOML text as `talus study` or `talus run` reads a file at `path` (what it
/// names relative to `path`'s folder): a study's patterns, outputs and sizes; an experiment's
/// atlas, calibration and sweeps.
#[pyfunction]
fn check_file(py: Python<'_>, kind: &str, text: &str, path: PathBuf) -> PyResult<()> {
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

/// Runs (or resumes) a study file into `out`, as `talus study` does, whole or as shard
/// `shard` = (k, n); returns `("whole", summary JSON)` or `("shard", the shard's JSON)`.
/// Ctrl-C stops it after the samples being evaluated (they are kept: resume continues).
#[pyfunction]
#[pyo3(signature = (path, out, samples, seed, threads, resume, force, shard, samples_from, export_salib, figures, progress))]
#[allow(clippy::too_many_arguments)]
fn study<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: PathBuf,
    samples: Option<usize>,
    seed: Option<u64>,
    threads: Option<usize>,
    resume: bool,
    force: bool,
    shard: Option<(usize, usize)>,
    samples_from: Option<PathBuf>,
    export_salib: bool,
    figures: bool,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<StudyReturn<'py>> {
    let shard = shard
        .map(|(index, count)| {
            Shard::new(index, count).map_err(|reason| invalid("study", "shard", format!("({index}, {count})"), &reason))
        })
        .transpose()?;
    let folder = folder("study", &out, &path, resume, force)?;
    let samples = talus::studies::Samples::asked("study", samples, samples_from).map_err(py_err)?;
    let study = py.detach(|| Study::from_file(&path, &Overrides { samples, seed })).map_err(py_err)?;
    let counter = Arc::new(Counter::default());
    let cancel = Cancel::new();
    let options = jobs::study::StudyOptions {
        threads,
        shard,
        export_salib,
        figures,
        progress: Some(counter.clone()),
        cancel: Some(cancel.clone()),
    };
    let (header, design) = (study.header(), study.design.clone());
    let outcome = run_watched(py, &cancel, &counter, progress.as_ref(), move || {
        jobs::study::study(&study, &path, &folder, &options)
    })?;
    Ok(match outcome {
        jobs::study::StudyOutcome::Whole(run) => (
            "whole".into(),
            serde_json::to_string(&run.summary).expect("a summary serialises"),
            sample_columns(py, header, &design, &run.rows),
            method_tables(&run.summary.analysis),
        ),
        jobs::study::StudyOutcome::Shard(run) => (
            "shard".into(),
            serde_json::to_string(&run.summary).expect("a summary serialises"),
            sample_columns(py, header, &design, &run.rows),
            Vec::new(),
        ),
    })
}

/// What `study` returns: whole or shard, the summary's JSON, the rows by column, and the
/// method's tables (none for a shard).
type StudyReturn<'py> = (String, String, SampleColumns<'py>, Vec<MethodTable>);

/// One of a study method's tables: file name, header, rows of text cells.
type MethodTable = (String, Vec<String>, Vec<Vec<String>>);

/// A study's rows as samples.csv holds them, by column: the column names, then index, status,
/// message, and the perturbations and outputs as one row-major array (a row per sample).
type SampleColumns<'py> = (Vec<String>, Vec<usize>, Vec<String>, Vec<String>, Bound<'py, PyArray1<f64>>);

fn sample_columns<'py>(
    py: Python<'py>,
    header: Vec<String>,
    design: &talus::studies::design::Design,
    rows: &[talus::studies::analysis::SampleRow],
) -> SampleColumns<'py> {
    let mut values = Vec::with_capacity(rows.len() * header.len().saturating_sub(3));
    for r in rows {
        values.extend(design.point(r.index));
        values.extend(&r.outputs);
    }
    (
        header,
        rows.iter().map(|r| r.index).collect(),
        rows.iter().map(|r| r.status.name().to_string()).collect(),
        rows.iter().map(|r| r.message.clone()).collect(),
        PyArray1::from_vec(py, values),
    )
}

/// The method's tables (oat.csv, monte_carlo.csv…) as the study writes them: name, header, rows.
fn method_tables(analysis: &talus::studies::analysis::Analysis) -> Vec<MethodTable> {
    talus::formats::study::tables(analysis)
        .into_iter()
        .map(|(name, header, rows)| (name.to_string(), header.into_iter().map(String::from).collect(), rows))
        .collect()
}

/// Merges the folders of every shard of one study into `out`, as `talus study merge` does;
/// returns the whole study's summary JSON.
#[pyfunction]
#[pyo3(signature = (shards, out, threads, force, figures))]
fn merge_shards<'py>(
    py: Python<'py>,
    shards: Vec<PathBuf>,
    out: PathBuf,
    threads: Option<usize>,
    force: bool,
    figures: bool,
) -> PyResult<(String, SampleColumns<'py>, Vec<MethodTable>)> {
    let main = shards.first().cloned().unwrap_or_default();
    let folder = folder("merge_shards", &out, &main, false, force)?;
    let (study, merged) = py.detach(|| jobs::study::merge(&shards, &folder, threads, figures)).map_err(py_err)?;
    Ok((
        serde_json::to_string(&merged.summary).expect("a summary serialises"),
        sample_columns(py, study.header(), &study.design, &merged.rows),
        method_tables(&merged.summary.analysis),
    ))
}

/// What an identification hands Python: identify.json's text, the report as printed, the atlas
/// at the last point, where it was written (None from a fit that did not converge) and copied.
type Identified = (String, String, PyAtlas, Option<PathBuf>, Option<PathBuf>);

/// Identifies attachment geometry as `talus identify` does, into `out` (see [`Identified`]).
#[pyfunction]
#[pyo3(signature = (path, out, force))]
fn identify(py: Python<'_>, path: PathBuf, out: PathBuf, force: bool) -> PyResult<Identified> {
    let folder = folder("identify", &out, &path, false, force)?;
    let outcome = py
        .detach(|| {
            let id = talus::identify::Identification::from_file(&path)?;
            jobs::identify::identify(&id, &path, &folder)
        })
        .map_err(py_err)?;
    let json = serde_json::to_string(&outcome.report).expect("a report serialises");
    let text = outcome.report();
    let source = outcome.atlas_path.clone().unwrap_or_else(|| outcome.record.clone());
    Ok((json, text, PyAtlas { atlas: outcome.atlas, source }, outcome.atlas_path, outcome.copy))
}

/// Promotes an identification's atlas from `folder` to `to`, as `talus promote` does.
#[pyfunction]
#[pyo3(signature = (folder, to, force))]
fn promote(py: Python<'_>, folder: PathBuf, to: PathBuf, force: bool) -> PyResult<PathBuf> {
    py.detach(|| jobs::promote::promote(&folder, &to, force)).map(|p| p.to).map_err(py_err)
}

/// The trade-off of an identification's anatomy weights into `out`, as `talus tradeoff` does;
/// returns tradeoff.json's text, the chosen point's index and each weight's atlas file.
#[pyfunction]
#[pyo3(signature = (path, weights, references, out, figures, force))]
fn tradeoff(
    py: Python<'_>,
    path: PathBuf,
    weights: Vec<f64>,
    references: Vec<PathBuf>,
    out: PathBuf,
    figures: bool,
    force: bool,
) -> PyResult<(String, Option<usize>, Vec<PathBuf>)> {
    let folder = folder("tradeoff", &out, &path, false, force)?;
    let outcome = py
        .detach(|| {
            let id = talus::identify::Identification::from_file(&path)?;
            jobs::tradeoff::tradeoff(&id, &path, &weights, &references, &folder, figures)
        })
        .map_err(py_err)?;
    let json = serde_json::to_string(&outcome.points).expect("trade-off points serialise");
    Ok((json, outcome.chosen, outcome.atlases))
}

/// Calibrates (and sweeps, per `experiment`) every atlas of a folder or glob into `out`, as
/// `talus batch` does; returns batch.csv's header and rows (text, as the CSV has them), the
/// failed subjects and the partial ones.
#[pyfunction]
#[pyo3(signature = (atlases, experiment, out, force, progress))]
#[allow(clippy::type_complexity)]
fn batch(
    py: Python<'_>,
    atlases: PathBuf,
    experiment: Option<PathBuf>,
    out: PathBuf,
    force: bool,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<(Vec<String>, Vec<Vec<String>>, Vec<String>, Vec<String>)> {
    let folder = folder("batch", &out, &atlases, false, force)?;
    let experiment = py.detach(|| experiment.as_deref().map(Experiment::from_file).transpose()).map_err(py_err)?;
    let counter = Arc::new(Counter::default());
    let cancel = Cancel::new();
    let options = jobs::batch::BatchOptions { progress: Some(counter.clone()), cancel: Some(cancel.clone()) };
    let outcome = run_watched(py, &cancel, &counter, progress.as_ref(), move || {
        jobs::batch::batch(&atlases, experiment.as_ref(), &folder, &options)
    })?;
    let (failed, partial) = (outcome.failed(), outcome.partial());
    let (header, rows) = outcome.table;
    Ok((header, rows, failed, partial))
}

/// Exports a fitted.json (or every fitted model of a run's folder) as OpenSim models, as
/// `talus export-osim` does; returns (source, planar model, 3D model) per export.
#[pyfunction]
#[pyo3(signature = (source, out))]
fn export_osim(py: Python<'_>, source: PathBuf, out: Option<PathBuf>) -> PyResult<Vec<(PathBuf, PathBuf, PathBuf)>> {
    let exported = py.detach(|| jobs::osim::export_osim(&source, out.as_deref())).map_err(py_err)?;
    Ok(exported.into_iter().map(|e| (e.source, e.planar, e.spatial)).collect())
}

/// Reads an atlas from an OpenSim model and writes it to `out`, as `talus import-osim` does;
/// returns the atlas, the law its elements carry (if one) and the reader's notes.
#[pyfunction]
#[pyo3(signature = (model, out, ligaments, tfs_bodies, tcs_bodies, stiffness, side))]
#[allow(clippy::too_many_arguments)]
fn import_osim(
    py: Python<'_>,
    model: PathBuf,
    out: PathBuf,
    ligaments: Option<Vec<String>>,
    tfs_bodies: Vec<String>,
    tcs_bodies: Vec<String>,
    stiffness: Option<[f64; 2]>,
    side: String,
) -> PyResult<(PyAtlas, Option<String>, Vec<String>)> {
    let options = talus::geometry::osim::ImportOptions { ligaments, tfs_bodies, tcs_bodies, stiffness, side };
    let imported = py.detach(|| jobs::osim::import_osim(&model, &out, &options)).map_err(py_err)?;
    Ok((PyAtlas { atlas: imported.atlas, source: out }, imported.law.map(String::from), imported.notes))
}

/// Redraws the figures and report.md of a run's folder, with `measured` beside the model, as
/// `talus plot` does; returns (path without extension, paper figure, caption) per figure.
#[pyfunction]
#[pyo3(signature = (results, measured, simulation))]
fn plot(
    py: Python<'_>,
    results: PathBuf,
    measured: Option<PathBuf>,
    simulation: Option<String>,
) -> PyResult<Vec<(String, String, String)>> {
    let figures =
        py.detach(|| jobs::plot::plot(&results, measured.as_deref(), simulation.as_deref())).map_err(py_err)?;
    Ok(figures.into_iter().map(|f| (f.path.display().to_string(), f.figure.paper, f.figure.caption)).collect())
}

/// Certifies the least-squares solver (`nist` or `mgh`), as `talus selftest` does; returns what it
/// prints (the table) and the runs that missed their thresholds.
#[pyfunction]
#[pyo3(signature = (suite, dir))]
fn selftest(py: Python<'_>, suite: &str, dir: Option<PathBuf>) -> PyResult<(String, Vec<String>)> {
    match suite {
        "nist" => {
            let outcome = py.detach(|| jobs::selftest::nist(dir.as_deref())).map_err(py_err)?;
            Ok((outcome.report(), outcome.failed()))
        }
        "mgh" => {
            let outcome = py.detach(jobs::selftest::mgh).map_err(py_err)?;
            Ok((outcome.report(), outcome.failed()))
        }
        other => Err(invalid("selftest", "suite", format!("{other:?}"), "must be one of nist, mgh")),
    }
}

/// Fits a ligament law to tensile-test points; returns the report's JSON (as `talus fit-law
/// --out` writes it) and its text (as `talus fit-law` prints it).
#[pyfunction]
#[pyo3(signature = (strain, force, sigma, law, start, absolute_sigma, solver, multistart, seed, projection, name))]
#[allow(clippy::too_many_arguments)]
fn fit_law(
    py: Python<'_>,
    strain: PyReadonlyArray1<'_, f64>,
    force: PyReadonlyArray1<'_, f64>,
    sigma: Option<PyReadonlyArray1<'_, f64>>,
    law: &str,
    start: Option<[f64; 2]>,
    absolute_sigma: bool,
    solver: &str,
    multistart: u32,
    seed: u64,
    projection: bool,
    name: &str,
) -> PyResult<(String, String)> {
    let law: Law = parse_name("fit_law", "law", law, "funk, literal, blankevoort")?;
    let settings = solver_settings("fit_law", solver, multistart, seed, projection)?;
    let data = TensileData {
        name: name.to_string(),
        strain: strain.as_array().to_vec(),
        force: force.as_array().to_vec(),
        sigma: sigma.map(|s| s.as_array().to_vec()),
    };
    if data.strain.len() < 2 {
        return Err(invalid(
            "fit_law",
            "strain",
            format!("{} values", data.strain.len()),
            "a two-parameter law needs at least 2 points",
        ));
    }
    let report = py
        .detach(|| fit_law_rs(&data, law, start, &settings, absolute_sigma))
        .map_err(by_keyword("fit_law", &[("force_n", "force"), ("sigma_n", "sigma")]))?;
    let text = text::law_fit_report(name, &report, data.sigma.is_some(), absolute_sigma);
    Ok((serde_json::to_string(&report).expect("a report serialises"), text))
}

/// The force [N] of a ligament law with parameters (a, b) at each strain (a fraction).
#[pyfunction]
fn law_force<'py>(
    py: Python<'py>,
    law: &str,
    a: f64,
    b: f64,
    strain: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let law: Law = parse_name("law_force", "law", law, "funk, literal, blankevoort")?;
    Ok(PyArray1::from_vec(py, strain.as_array().iter().map(|&e| law.force([a, b], e)).collect()))
}

/// The compiled half of the talus package.
#[pymodule]
fn _talus(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", talus::io::stamp::TALUS_VERSION)?;
    m.add_class::<PyAtlas>()?;
    m.add_class::<PyCalibration>()?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(spatial_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(output_families, m)?)?;
    m.add_function(wrap_pyfunction!(steps, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(run_experiment, m)?)?;
    m.add_function(wrap_pyfunction!(study, m)?)?;
    m.add_function(wrap_pyfunction!(file_toml, m)?)?;
    m.add_function(wrap_pyfunction!(file_json, m)?)?;
    m.add_function(wrap_pyfunction!(check_file, m)?)?;
    m.add_function(wrap_pyfunction!(merge_shards, m)?)?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add_function(wrap_pyfunction!(promote, m)?)?;
    m.add_function(wrap_pyfunction!(tradeoff, m)?)?;
    m.add_function(wrap_pyfunction!(batch, m)?)?;
    m.add_function(wrap_pyfunction!(export_osim, m)?)?;
    m.add_function(wrap_pyfunction!(import_osim, m)?)?;
    m.add_function(wrap_pyfunction!(plot, m)?)?;
    m.add_function(wrap_pyfunction!(selftest, m)?)?;
    m.add_function(wrap_pyfunction!(fit_law, m)?)?;
    m.add_function(wrap_pyfunction!(law_force, m)?)?;
    Ok(())
}
