//! The jobs that write a folder, as the CLI and the Python package both run them: the folder's
//! lock and manifest ([`crate::io::job`]), the computation, every output, and the closing
//! record of what was written.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::{layouts, study, tables, write_experiment};
use crate::calibration::fitted::FittedModel;
use crate::calibration::{Calibration, CalibrationSettings};
use crate::error::{Error, Result};
use crate::experiment::reduction::parent_sweeps;
use crate::experiment::summary::Summary;
use crate::experiment::{run_experiment, Experiment, ExperimentResult};
use crate::geometry::atlas::Atlas;
use crate::io::job::{Job, JobSpec, Reuse};
use crate::io::stamp::Sidecar;
use crate::io::write_atomic;
use crate::statics::equilibrium::EquilibriumSolver;
use crate::studies::{run_study, samples, RunOptions, Study, StudySummary};

/// Takes the output folder of a job of `kind` (`run`, `study`…) reading `main` and `inputs`;
/// `command` is recorded in the manifest (the arguments after the program's name).
pub fn open_job(
    out: &Path,
    kind: &'static str,
    main: &Path,
    inputs: Vec<PathBuf>,
    reuse: Reuse,
    command: Vec<String>,
) -> Result<Job> {
    let spec = JobSpec {
        kind,
        main: main.to_path_buf(),
        inputs,
        command,
        resumable: kind == "study",
        layout: layouts::layout,
    };
    Job::open(out, &spec, reuse)
}

/// What `talus run` computed and wrote.
#[derive(Debug)]
pub struct RunOutcome {
    /// The calibrations and sweeps.
    pub result: ExperimentResult,
    /// summary.json.
    pub summary: Summary,
    /// Time spent computing (calibrations and sweeps, before any file is written).
    pub compute: Duration,
    /// What was left out and why (a parent model that could not be built or swept).
    pub warnings: Vec<String>,
}

/// `talus run`: the experiment read from `path`, with every output written into `out` (the
/// figures and report.md with `figures`). Load steps not accepted are in the result, not an error.
pub fn run_into(
    experiment: &Experiment,
    path: &Path,
    out: &Path,
    figures: bool,
    reuse: Reuse,
    command: Vec<String>,
) -> Result<RunOutcome> {
    let start = Instant::now();
    let job = open_job(out, "run", path, experiment.inputs(), reuse, command)?;
    let solver = EquilibriumSolver::new();
    let result = run_experiment(experiment, &solver)?;
    let compute = start.elapsed();
    // The planar reduction's check is an extra: a parent model that cannot be built or swept
    // costs the report its comparison, not the run its results.
    let mut warnings = Vec::new();
    let parents = parent_sweeps(experiment, &result, &solver).unwrap_or_else(|e| {
        warnings.push(format!("no comparison with the 3D-cable parent model: {e}"));
        Vec::new()
    });
    let sources = job.manifest().inputs.clone();
    let summary = write_experiment(experiment, &result, &parents, out, figures, &sources)?;
    job.finish()?;
    Ok(RunOutcome { result, summary, compute, warnings })
}

/// `talus study` unsharded: the study read from `path` run (or resumed) into `options.out`,
/// then its analysis, table and figures, and with `export_salib` SALib's files.
pub fn study_into(
    study: &Study,
    path: &Path,
    options: &RunOptions,
    reuse: Reuse,
    command: Vec<String>,
    export_salib: bool,
) -> Result<StudySummary> {
    options.validate()?;
    let job = open_job(&options.out, "study", path, study.inputs(), reuse, command)?;
    let summary = run_study(study, options)?;
    study::write_study(&options.out, &summary)?;
    if export_salib {
        let rows = samples(study, &options.out)?;
        study::write_salib(&options.out, study, &rows)?;
    }
    job.finish()?;
    Ok(summary)
}

/// The files `talus calibrate --out FILE` writes: FILE (fitted.json), then, named after it, the
/// fits (FILE's stem .csv), the targets (stem_targets.csv) and the two tables' sidecars.
pub fn calibration_files(out: &Path) -> Result<[PathBuf; 5]> {
    if out.extension().is_none_or(|e| e != "json") {
        return Err(Error::invalid(
            out,
            "calibration",
            "out",
            format!("{:?}", out.display().to_string()),
            "the fitted model is a .json file",
        ));
    }
    let fits = out.with_extension("csv");
    let stem = out.file_stem().map_or("fitted".into(), |s| s.to_string_lossy().into_owned());
    let targets = out.with_file_name(format!("{stem}_targets.csv"));
    let sidecars = [Sidecar::path_of(&fits), Sidecar::path_of(&targets)];
    let [fits_sidecar, targets_sidecar] = sidecars;
    Ok([out.to_path_buf(), fits, targets, fits_sidecar, targets_sidecar])
}

/// Writes a calibration as `talus calibrate` does (see [`calibration_files`]): the two tables
/// always, so that a fit that cannot be used is explained, and fitted.json when every fit can
/// be used (else the error says why and where the tables are). Returns the fitted model.
pub fn write_calibration(
    out: &Path,
    atlas: &Atlas,
    settings: &CalibrationSettings,
    calibration: &Calibration,
) -> Result<FittedModel> {
    let [json, fits, targets, ..] = calibration_files(out)?;
    Sidecar::write(&fits, &tables::fitted_csv(&calibration.fits), layouts::FITS)?;
    Sidecar::write(&targets, &tables::targets_csv(&calibration.targets), layouts::TARGETS)?;
    let fitted = FittedModel::new(atlas, settings, calibration)
        .map_err(|e| e.within(format!("no {} written; see {}", json.display(), fits.display())))?;
    write_atomic(&json, fitted.to_json().as_bytes())?;
    Ok(fitted)
}
