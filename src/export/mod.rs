//! Export: CSV tables, JSON summaries and the printed report, written atomically.

pub mod figures;
pub mod report;
pub mod summary;
pub mod tables;

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// Writes a file through a temporary sibling and a rename, so a reader never sees half of it.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create folder", e))?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let mut file = std::fs::File::create(&tmp).map_err(|e| Error::io(&tmp, "cannot create", e))?;
    file.write_all(contents).and_then(|_| file.sync_all()).map_err(|e| Error::io(&tmp, "cannot write", e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, "cannot move into place", e))
}

use crate::experiment::{Experiment, ExperimentResult};

/// Writes every output of an experiment under `out`: per calibration fitted.json, fitted.csv
/// and targets.csv (prefixed with the simulation name for a modified atlas), per simulation
/// its CSV, summary.json, then (with `figures`) the figures and report.md drawn from those
/// files. Returns the summary.
pub fn write_experiment(
    experiment: &Experiment,
    result: &ExperimentResult,
    out: &Path,
    figures: bool,
) -> Result<summary::Summary> {
    for c in &result.calibrations {
        let prefix = if c.label == "base" { String::new() } else { format!("{}_", c.label) };
        write_atomic(&out.join(format!("{prefix}fitted.json")), c.fitted.to_json().as_bytes())?;
        write_atomic(&out.join(format!("{prefix}fitted.csv")), &tables::fitted_csv(&c.calibration.fits))?;
        write_atomic(&out.join(format!("{prefix}targets.csv")), &tables::targets_csv(&c.calibration.targets))?;
    }
    for s in &result.simulations {
        write_atomic(&out.join(format!("{}.csv", s.spec.name)), &tables::sweep_csv(&s.model, &s.sweep))?;
    }
    let summary = summary::summary(experiment, result);
    let json = serde_json::to_string_pretty(&summary).expect("a summary always serialises");
    write_atomic(&out.join("summary.json"), json.as_bytes())?;
    if figures {
        plot(out)?;
    }
    Ok(summary)
}

/// Draws the figures and writes report.md of a results folder from its files.
pub fn plot(dir: &Path) -> Result<Vec<figures::FigureFile>> {
    let figures = figures::draw_all(dir)?;
    report::write_report(dir, &figures::read_summary(dir)?, &figures)?;
    Ok(figures)
}
