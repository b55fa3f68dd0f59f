//! Export: CSV tables, JSON summaries and the printed report, written atomically.

pub mod batch;
#[cfg(feature = "plots")]
pub mod figures;
#[cfg(feature = "plots")]
pub mod glyphs;
pub mod layouts;
pub mod measured;
pub mod osim;
pub mod reduction;
pub mod report;
pub mod study;
pub mod tables;
pub mod text;

use std::path::{Path, PathBuf};

use crate::calibration::fitted::FittedModel;
use crate::error::{Error, Result};
use crate::experiment::reduction::ParentSweep;
use crate::experiment::summary::{self, Summary};
use crate::experiment::{Experiment, ExperimentResult};
use crate::io::job::FileHash;
use crate::io::write_atomic;

/// Writes every output of an experiment under `out`: per calibration fitted.json, fitted.csv
/// and targets.csv (prefixed with the simulation name for a modified atlas), per simulation
/// its CSV, summary.json, then (with `figures`) the figures and report.md drawn from those
/// files, and per calibration its OpenSim models fitted.osim (planar) and fitted_3d.osim, whose
/// provenance names `sources`. Each of `parents` (the simulations run on the 3D-cable parent
/// model) is written as `{simulation}_parent.csv`, before the figures that compare them.
/// Returns the summary.
pub fn write_experiment(
    experiment: &Experiment,
    result: &ExperimentResult,
    parents: &[ParentSweep],
    out: &Path,
    figures: bool,
    sources: &[FileHash],
) -> Result<Summary> {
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
    let summary = summary::summary(experiment, result);
    crate::io::write_json(&out.join("summary.json"), &summary)?;
    if figures {
        plot(out, None)?;
    }
    Ok(summary)
}

/// Writes the planar OpenSim model to `planar` and the 3D one beside it (`X.osim`: `X_3d.osim`);
/// returns the 3D model's path.
pub fn write_osim(fitted: &FittedModel, planar: &Path, sources: &[FileHash]) -> Result<PathBuf> {
    let stem = planar.file_stem().map_or("model".into(), |s| s.to_string_lossy().into_owned());
    let spatial = planar.with_file_name(format!("{stem}_3d.osim"));
    write_atomic(planar, osim::osim_model(fitted, osim::OsimModel::Planar, sources).as_bytes())?;
    write_atomic(&spatial, osim::osim_model(fitted, osim::OsimModel::Spatial, sources).as_bytes())?;
    Ok(spatial)
}

/// The summary.json of a results folder.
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

/// Draws the figures and writes report.md of a results folder from its files, with its
/// measurements (`measured.csv`, if any) against `simulation` (default: the first that spans
/// them).
#[cfg(feature = "plots")]
pub fn plot(dir: &Path, simulation: Option<&str>) -> Result<Vec<report::FigureFile>> {
    let summary = read_summary(dir)?;
    let overlay = measured::Overlay::load(dir, &summary, simulation)?;
    let figures = figures::draw_all(dir, &summary, overlay.as_ref())?;
    report::write_report(dir, &summary, &figures, overlay.as_ref())?;
    Ok(figures)
}

/// Without the `plots` feature there are no figures to draw: an error that says so.
#[cfg(not(feature = "plots"))]
pub fn plot(dir: &Path, _simulation: Option<&str>) -> Result<Vec<report::FigureFile>> {
    Err(Error::invalid(
        dir,
        "figures",
        "features",
        "no `plots`".into(),
        "figures need talus built with the `plots` feature (on by default); run without figures",
    ))
}
