//! The files talus writes and reads back, by format: the CSV tables and their layouts, the
//! JSON summaries, the OpenSim models, a batch's and a study's files, all written atomically.
//! The figures and the report drawn from them are [`crate::report`]'s.

pub mod batch;
pub mod layouts;
pub mod osim;
pub mod spatial;
pub mod study;
pub mod tables;

use std::path::{Path, PathBuf};

use crate::calibration::fitted::FittedModel;
use crate::error::{Error, Result};
use crate::experiment::reduction::ParentSweep;
use crate::experiment::summary::Summary;
use crate::experiment::ExperimentResult;
use crate::io::job::FileHash;
use crate::io::write_atomic;

/// Writes every file of an experiment's results under `out`: per calibration fitted.json,
/// fitted.csv and targets.csv (prefixed with the simulation name for a modified atlas) and its
/// OpenSim models fitted.osim (planar) and fitted_3d.osim, whose provenance names `sources`;
/// per simulation its CSV; each of `parents` (the simulations run on the 3D-cable parent
/// model) as `{simulation}_parent.csv`; then `summary` (the run's, computed once) as
/// summary.json. The figures and report.md are drawn from these files ([`crate::report::plot`]).
pub(crate) fn write_experiment(
    summary: &Summary,
    result: &ExperimentResult,
    parents: &[ParentSweep],
    out: &Path,
    sources: &[FileHash],
) -> Result<()> {
    for c in &result.calibrations {
        let prefix = if c.label == "base" { String::new() } else { format!("{}_", c.label) };
        write_atomic(&out.join(format!("{prefix}fitted.json")), c.fitted.to_json().as_bytes())?;
        write_osim(&c.fitted, &out.join(format!("{prefix}fitted.osim")), sources)?;
        write_atomic(&out.join(format!("{prefix}fitted.csv")), &tables::fitted_csv(&c.calibration.fits))?;
        write_atomic(&out.join(format!("{prefix}targets.csv")), &tables::targets_csv(&c.calibration.targets))?;
    }
    for s in &result.simulations {
        write_atomic(&out.join(format!("{}.csv", s.spec.name)), &tables::sweep_csv(&s.model, &s.sweep))?;
    }
    for p in parents {
        write_atomic(&out.join(format!("{}_parent.csv", p.simulation)), &tables::sweep_csv(&p.model, &p.sweep))?;
    }
    crate::io::write_json(&out.join("summary.json"), summary)
}

/// Writes the planar OpenSim model to `planar` and the 3D one beside it (`X.osim`: `X_3d.osim`);
/// returns the 3D model's path.
pub(crate) fn write_osim(fitted: &FittedModel, planar: &Path, sources: &[FileHash]) -> Result<PathBuf> {
    let stem = planar.file_stem().map_or("model".into(), |s| s.to_string_lossy().into_owned());
    let spatial = planar.with_file_name(format!("{stem}_3d.osim"));
    write_atomic(planar, osim::osim_model(fitted, osim::OsimModel::Planar, sources).as_bytes())?;
    write_atomic(&spatial, osim::osim_model(fitted, osim::OsimModel::Spatial, sources).as_bytes())?;
    Ok(spatial)
}

/// A run folder's spatial/summary.json, checked against its layout; None where the run has no
/// spatial sweeps.
pub fn read_spatial_summary(dir: &Path) -> Result<Option<crate::experiment::spatial_summary::SpatialSummary>> {
    let path = dir.join(crate::experiment::spatial::FOLDER).join("summary.json");
    if !path.is_file() {
        return Ok(None);
    }
    let text = crate::io::read_text(&path, "spatial summary JSON")?;
    let summary: crate::experiment::spatial_summary::SpatialSummary = serde_json::from_str(&text)
        .map_err(|e| Error::Parse { path: path.clone(), format: "spatial summary JSON", message: e.to_string() })?;
    summary.stamp.check(&path, "spatial-summary", crate::experiment::spatial::LAYOUT)?;
    Ok(Some(summary))
}

/// A run folder's summary.json, checked against its layout.
pub fn read_summary(dir: &Path) -> Result<Summary> {
    let path = dir.join("summary.json");
    let text = crate::io::read_text(&path, "summary JSON")?;
    let summary: Summary = serde_json::from_str(&text).map_err(|e| Error::Parse {
        path: path.clone(),
        format: "summary JSON",
        message: e.to_string(),
    })?;
    summary.stamp.check(&path, "summary", crate::experiment::summary::LAYOUT)?;
    Ok(summary)
}
