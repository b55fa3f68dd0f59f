//! Batch calibration: every atlas file of a folder or glob, calibrated (and swept, per an
//! experiment) in parallel; one row per subject in a deterministic order, a failing subject
//! reported in its row and never stopping the batch.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::calibration::fitted::FittedModel;
use crate::calibration::{calibrate, CalibrationSettings};
use crate::error::{Error, Result};
use crate::experiment::load::Response;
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
    check_subject_names(&files)?;
    Ok(files)
}

/// Names of the batch folder's own files, which no subject's folder may take.
const OWN_FILES: [&str; 3] = ["batch.csv", crate::io::job::MANIFEST, crate::io::job::JOURNAL];

/// Refuses two atlases whose subject names (file stems) are one name where case is ignored
/// (a.toml and a.TOML, A.toml and a.toml: one row each, one folder for both), and a stem that is
/// one of the batch folder's own files (manifest.json.toml).
fn check_subject_names(files: &[PathBuf]) -> Result<()> {
    let mut seen: std::collections::BTreeMap<String, &Path> = std::collections::BTreeMap::new();
    for file in files {
        let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let bad = |reason: String| Error::Invalid {
            path: file.clone(),
            entry: "batch".into(),
            field: "subject".into(),
            value: format!("{stem:?}"),
            reason,
        };
        if let Some(own) = OWN_FILES.iter().find(|o| o.eq_ignore_ascii_case(&stem)) {
            return Err(bad(format!("is the name of the batch folder's own {own}: rename the atlas")));
        }
        if let Some(first) = seen.insert(stem.to_lowercase(), file) {
            return Err(bad(format!(
                "is also the subject of {} where case is ignored: one folder would hold both; rename one",
                first.display()
            )));
        }
    }
    Ok(())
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
    /// The subject's atlas.
    pub atlas: Atlas,
    /// The calibrated model, unless the batch's experiment has only spatial sweeps (no
    /// calibration).
    pub fitted: Option<FittedModel>,
    /// The experiment's results, when the batch runs one.
    pub result: Option<ExperimentResult>,
    /// Per planar simulation, its summary.
    pub summaries: Vec<SimulationSummary>,
}

impl SubjectRun {
    /// The load steps not accepted, planar and spatial, one text each.
    pub fn failures(&self) -> Vec<String> {
        self.result.iter().flat_map(|r| r.failures()).map(|f| f.to_string()).collect()
    }

    /// Whether any load step was not accepted (without writing out which).
    pub(crate) fn has_failures(&self) -> bool {
        self.result.iter().flat_map(|r| r.sweeps()).any(|s| !s.whole())
    }

    fn ligaments(&self) -> Vec<String> {
        self.atlas.ligaments.iter().map(|l| l.name.clone()).collect()
    }
}

/// Calibrates (and sweeps) one atlas.
fn subject(file: &Path, experiment: Option<&Experiment>) -> Result<SubjectRun> {
    let atlas = Atlas::from_file(file)?;
    match experiment {
        None => {
            let settings = CalibrationSettings::default();
            let c = calibrate(&atlas, &settings)?;
            let fitted = Some(FittedModel::new(&atlas, &settings, &c)?);
            Ok(SubjectRun { atlas, fitted, result: None, summaries: Vec::new() })
        }
        Some(exp) => {
            exp.calibration_settings().validate(&atlas, file)?;
            let exp = Experiment { atlas: atlas.clone(), atlas_path: file.to_path_buf(), ..exp.clone() };
            let result = run_experiment(&exp, &EquilibriumSolver::new())?;
            let summaries = result.simulations.iter().map(|s| summarize(s, &result)).collect();
            // The subject's own atlas as calibrated (a simulation that modifies it has its own);
            // an experiment of spatial sweeps alone calibrates nothing.
            let fitted = result.base().or(result.calibrations.first()).map(|c| c.fitted.clone());
            Ok(SubjectRun { atlas, fitted, result: Some(result), summaries })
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
    let ligaments: Vec<String> =
        results.iter().find_map(|r| r.outcome.as_ref().ok()).map(SubjectRun::ligaments).unwrap_or_default();
    for r in &mut results {
        if let Ok(run) = &r.outcome {
            if run.ligaments() != ligaments {
                r.outcome = Err(Error::invalid(
                    &r.file,
                    "atlas",
                    "ligament",
                    run.ligaments().join(", "),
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

/// The outputs a batch's row reads: per planar simulation its ranges, peak contact force and
/// each ligament's peak force; per spatial case what it moves at its last value (the angle or
/// translation of its load's response) and each ligament's force there.
pub fn columns(experiment: Option<&Experiment>, ligaments: &[String]) -> Vec<Output> {
    let Some(e) = experiment else { return Vec::new() };
    let mut names: Vec<String> = Vec::new();
    for s in &e.file.simulations {
        names.extend(
            ["dorsiflexion_deg", "plantarflexion_deg", "peak_contact_force_n"].map(|o| format!("{}.{o}", s.name)),
        );
        names.extend(ligaments.iter().map(|l| format!("{}.peak_force_n.{l}", s.name)));
    }
    for spec in &e.file.spatial {
        let Ok(load) = spec.resolved(&e.path, &spec.name, &e.atlas) else { continue };
        let last = load.values.last().copied().unwrap_or(0.0);
        let response = match load.direction.response() {
            Response::Angle(k) => format!("{}_deg_at.{last}", ["plantarflexion", "inversion", "internal_rotation"][k]),
            Response::Translation(k) => format!("translation_mm_at.{last}.{}", ["x", "y", "z"][k]),
        };
        for (case, _, cut) in spec.cases() {
            names.push(format!("spatial.{case}.{response}"));
            names.extend(
                ligaments.iter().filter(|l| !cut.contains(l)).map(|l| format!("spatial.{case}.force_n_at.{last}.{l}")),
            );
        }
    }
    // Every name above is a family's, by construction; one that is not is left out.
    names.iter().filter_map(|n| n.parse().ok()).collect()
}

/// The batch table, one row per subject: status `ok`, `partial` (load steps not accepted: the
/// values that depend on them are empty, the message lists the steps) or `failed` (with the
/// error), then A, B, RMS residual and status per ligament (where the batch calibrates) and,
/// with an experiment, the outputs of [`columns`] ([`run_batch`] fails a subject whose
/// ligaments differ from the first successful one's).
pub fn table(results: &[SubjectResult], experiment: Option<&Experiment>) -> (Vec<String>, Vec<Vec<String>>) {
    let ligaments: Vec<String> =
        results.iter().find_map(|r| r.outcome.as_ref().ok()).map(SubjectRun::ligaments).unwrap_or_default();
    let calibrates = experiment.is_none_or(|e| !e.file.simulations.is_empty());
    let mut header: Vec<String> = ["subject", "file", "status", "message"].map(String::from).into();
    if calibrates {
        for l in &ligaments {
            header.extend([format!("{l}.A"), format!("{l}.B"), format!("{l}.rms_n"), format!("{l}.status")]);
        }
    }
    let columns = columns(experiment, &ligaments);
    header.extend(columns.iter().map(|c| c.to_string()));
    let mut rows = Vec::with_capacity(results.len());
    for r in results {
        let mut row = vec![r.subject.clone(), r.file.display().to_string()];
        match r.outcome.as_ref().map_err(|e| e.chain()) {
            Ok(run) => {
                let failures = run.failures();
                match failures.is_empty() {
                    true => row.extend(["ok".to_string(), String::new()]),
                    false => {
                        row.extend(["partial".to_string(), format!("load steps not accepted: {}", failures.join("; "))])
                    }
                }
                for f in run.fitted.iter().flat_map(|f| f.fits()).filter(|_| calibrates) {
                    row.extend([
                        f.a.to_string(),
                        f.b.to_string(),
                        f.rms_residual_n.to_string(),
                        f.status.text().to_string(),
                    ]);
                }
                if let Some(result) = &run.result {
                    let context = Context::new(result, &run.atlas);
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
