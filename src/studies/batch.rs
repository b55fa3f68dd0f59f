//! Batch calibration: every atlas file of a folder or glob, calibrated (and swept, per an
//! experiment) in parallel; one row per subject in a deterministic order, a failing subject
//! reported in its row and never stopping the batch.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::calibration::fitted::FittedModel;
use crate::calibration::{calibrate, CalibrationSettings};
use crate::error::{Error, Result};
use crate::experiment::output::{Context, Output};
use crate::experiment::summary::{summarize, SimulationSummary};
use crate::experiment::{run_experiment, Experiment, ExperimentResult};
use crate::geometry::atlas::Atlas;
use crate::io::progress::{Cancel, Progress};
use crate::statics::equilibrium::EquilibriumSolver;

/// The atlas files a folder or a glob (`*` and `?` in the file name) names, sorted.
pub fn atlas_files(spec: &Path) -> Result<Vec<PathBuf>> {
    let (dir, pattern) = if spec.is_dir() {
        (spec.to_path_buf(), "*.toml".to_string())
    } else {
        let dir = spec.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf();
        (dir, spec.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default())
    };
    let entries = std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, "cannot list atlas folder", e))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.file_name().is_some_and(|n| glob_match(&pattern, &n.to_string_lossy())))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::Invalid {
            path: spec.to_path_buf(),
            entry: "batch".into(),
            field: "atlases".into(),
            value: pattern,
            reason: "matches no file".into(),
        });
    }
    Ok(files)
}

fn glob_match(pattern: &str, name: &str) -> bool {
    fn go(p: &[char], n: &[char]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some('*'), _) => go(&p[1..], n) || (!n.is_empty() && go(p, &n[1..])),
            (Some('?'), Some(_)) => go(&p[1..], &n[1..]),
            (Some(a), Some(b)) if a == b => go(&p[1..], &n[1..]),
            _ => false,
        }
    }
    go(&pattern.chars().collect::<Vec<_>>(), &name.chars().collect::<Vec<_>>())
}

/// One subject's outcome.
#[derive(Debug)]
pub struct SubjectResult {
    /// The atlas file's stem.
    pub subject: String,
    /// The atlas file.
    pub file: PathBuf,
    /// What it produced, or why it failed.
    pub outcome: Result<SubjectRun>,
}

/// What one subject produced. Load steps that were not accepted leave the values that do not
/// depend on them (see [`Output::value`]).
#[derive(Clone, Debug)]
pub struct SubjectRun {
    /// The calibrated model.
    pub fitted: FittedModel,
    /// The experiment's results, when the batch runs one.
    pub result: Option<ExperimentResult>,
    /// Per simulation, its summary.
    pub summaries: Vec<SimulationSummary>,
}

impl SubjectRun {
    /// The load steps not accepted, one text each.
    pub fn failures(&self) -> Vec<String> {
        self.result.iter().flat_map(|r| r.failures()).map(|f| f.to_string()).collect()
    }

    /// Whether any load step was not accepted (without writing out which).
    pub fn has_failures(&self) -> bool {
        self.result.iter().flat_map(|r| &r.simulations).any(|s| s.sweep.points.iter().any(|p| !p.accepted))
    }
}

/// Calibrates (and sweeps) one atlas.
fn subject(file: &Path, experiment: Option<&Experiment>) -> Result<SubjectRun> {
    let atlas = Atlas::from_file(file)?;
    match experiment {
        None => {
            let settings = CalibrationSettings::default();
            let c = calibrate(&atlas, &settings)?;
            Ok(SubjectRun { fitted: FittedModel::new(&atlas, &settings, &c)?, result: None, summaries: Vec::new() })
        }
        Some(exp) => {
            exp.calibration_settings().validate(&atlas, file)?;
            let exp = Experiment { atlas, atlas_path: file.to_path_buf(), ..exp.clone() };
            let result = run_experiment(&exp, &EquilibriumSolver::new())?;
            let summaries = result.simulations.iter().map(|s| summarize(s, &result)).collect();
            // The subject's own atlas as calibrated (a simulation that modifies it has its own).
            let fitted = result.base().unwrap_or(&result.calibrations[0]).fitted.clone();
            Ok(SubjectRun { fitted, result: Some(result), summaries })
        }
    }
}

/// Runs every subject in parallel, in the order of `files`, telling `progress` of each one that
/// ends; a failing subject keeps its error and never stops the others. Once `cancel` is raised,
/// the subjects not started yet are skipped, and Err says how many had ended.
pub fn run_batch(
    files: &[PathBuf],
    experiment: Option<&Experiment>,
    progress: &dyn Progress,
    cancel: Option<&Cancel>,
) -> std::result::Result<Vec<SubjectResult>, usize> {
    progress.start(files.len(), 0);
    let results: Vec<Option<SubjectResult>> = files
        .par_iter()
        .map(|f| {
            if cancel.is_some_and(Cancel::raised) {
                return None;
            }
            let outcome = subject(f, experiment);
            progress.advance(1);
            Some(SubjectResult {
                subject: f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
                file: f.clone(),
                outcome,
            })
        })
        .collect();
    progress.finish();
    if cancel.is_some_and(Cancel::raised) {
        return Err(results.iter().flatten().count());
    }
    let mut results: Vec<SubjectResult> = results.into_iter().flatten().collect();
    // One table holds one ligament set: that of the first subject that ran.
    let names = |run: &SubjectRun| run.fitted.fits().iter().map(|l| l.name.clone()).collect::<Vec<String>>();
    let ligaments: Vec<String> = results.iter().find_map(|r| r.outcome.as_ref().ok()).map(names).unwrap_or_default();
    for r in &mut results {
        if let Ok(run) = &r.outcome {
            if names(run) != ligaments {
                r.outcome = Err(Error::invalid(
                    &r.file,
                    "atlas",
                    "ligament",
                    names(run).join(", "),
                    &format!(
                        "differs from the batch's ligaments ({}): batch subjects of one ligament set together",
                        ligaments.join(", ")
                    ),
                ));
            }
        }
    }
    Ok(results)
}

/// The batch table, one row per subject: status `ok`, `partial` (load steps not accepted: the
/// values that depend on them are empty, the message lists the steps) or `failed` (with the
/// error), then A, B, RMS residual and status per ligament and, with an experiment, per
/// simulation the ranges and peak forces ([`run_batch`] fails a subject whose ligaments differ
/// from the first successful one's).
pub fn table(results: &[SubjectResult], experiment: Option<&Experiment>) -> (Vec<String>, Vec<Vec<String>>) {
    let names = |run: &SubjectRun| run.fitted.fits().iter().map(|l| l.name.clone()).collect::<Vec<String>>();
    let ligaments: Vec<String> = results.iter().find_map(|r| r.outcome.as_ref().ok()).map(names).unwrap_or_default();
    let sims: Vec<String> =
        experiment.map(|e| e.file.simulations.iter().map(|s| s.name.clone()).collect()).unwrap_or_default();
    let mut header: Vec<String> = ["subject", "file", "status", "message"].map(String::from).into();
    for l in &ligaments {
        header.extend([format!("{l}.A"), format!("{l}.B"), format!("{l}.rms_n"), format!("{l}.status")]);
    }
    let mut columns: Vec<Output> = Vec::new();
    for s in &sims {
        columns.extend([
            Output::Dorsiflexion(s.clone()),
            Output::Plantarflexion(s.clone()),
            Output::PeakContact(s.clone()),
        ]);
        columns.extend(ligaments.iter().map(|l| Output::PeakForce(s.clone(), l.clone())));
    }
    header.extend(columns.iter().map(|c| c.to_string()));
    let mut rows = Vec::with_capacity(results.len());
    for r in results {
        let mut row = vec![r.subject.clone(), r.file.display().to_string()];
        let run = r.outcome.as_ref().map_err(|e| e.chain());
        match run {
            Ok(run) => {
                let failures = run.failures();
                match failures.is_empty() {
                    true => row.extend(["ok".to_string(), String::new()]),
                    false => {
                        row.extend(["partial".to_string(), format!("load steps not accepted: {}", failures.join("; "))])
                    }
                }
                for f in run.fitted.fits() {
                    row.extend([
                        f.a.to_string(),
                        f.b.to_string(),
                        f.rms_residual_n.to_string(),
                        f.status.text().to_string(),
                    ]);
                }
                if let Some(result) = &run.result {
                    let context = Context::new(result, run.fitted.atlas());
                    row.extend(columns.iter().map(|c| c.value(&context).map(|v| v.to_string()).unwrap_or_default()));
                }
            }
            Err(m) => {
                row.extend(["failed".to_string(), m.replace('\n', " ")]);
                row.extend(std::iter::repeat_n(String::new(), header.len() - 4));
            }
        }
        rows.push(row);
    }
    (header, rows)
}
