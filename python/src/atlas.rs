//! `talus.Atlas` and `talus.Calibration`: an atlas, its edits and its calibration (Eq. 10).

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::{errors::*, frames::*};
use talus::calibration::fitted::FittedModel;
use talus::calibration::{calibrate, Calibration as RsCalibration, CalibrationSettings};
use talus::error::Error;
use talus::formats::tables;
use talus::geometry::atlas::Atlas as RsAtlas;
use talus::geometry::parameter::ParameterPath;
use talus::geometry::pattern::all_parameters;
use talus::io::table::{Table, Values};
use talus::jobs::{self};
use talus::model::law::Law;
use talus::solver::driver::{MultiStart, SolverKind, SolverSettings};
use talus::statics::model::PlanarModel;
use talus::targets::Targets;

/// The solver settings of a fit from the Python keywords.
pub(crate) fn solver_settings(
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

/// An atlas: 3D attachments, literature stiffness and contact spheres (immutable; edits return
/// a new atlas).
#[pyclass(frozen, module = "talus._talus", name = "Atlas")]
#[derive(Clone)]
pub(crate) struct PyAtlas {
    pub(crate) atlas: RsAtlas,
    /// Where it came from, for error messages.
    pub(crate) source: PathBuf,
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
pub(crate) fn parameter(path: &str, function: &str, keyword: &str) -> PyResult<ParameterPath> {
    path.parse::<ParameterPath>().map_err(|reason| invalid(function, keyword, format!("{path:?}"), &reason))
}

/// A calibrated atlas: its 3D targets, its fits and, when every fit can be used, the planar model.
#[pyclass(frozen, module = "talus._talus", name = "Calibration")]
pub(crate) struct PyCalibration {
    pub(crate) atlas: RsAtlas,
    pub(crate) source: PathBuf,
    settings: CalibrationSettings,
    pub(crate) calibration: RsCalibration,
    /// The fitted model and its planar statics, or why a fit cannot be used.
    pub(crate) model: Result<(FittedModel, PlanarModel), String>,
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

    pub(crate) fn planar(&self) -> PyResult<&PlanarModel> {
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
