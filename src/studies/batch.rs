//! Batch calibration: every atlas file of a folder or glob, calibrated (and swept, per an
//! experiment) in parallel; one row per subject in a deterministic order, a failing subject
//! reported in its row and never stopping the batch.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::calibration::fitted::FittedModel;
use crate::calibration::{calibrate, CalibrationSettings};
use crate::error::{Error, Result};
use crate::experiment::{run_experiment, Experiment};
use crate::export::summary::{summarize, SimulationSummary};
use crate::export::write_atomic;
use crate::geometry::atlas::Atlas;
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
#[derive(Clone, Debug)]
pub struct SubjectResult {
    pub subject: String,
    pub file: PathBuf,
    pub outcome: std::result::Result<(FittedModel, Vec<SimulationSummary>), String>,
}

/// Calibrates (and sweeps) one atlas.
fn subject(
    file: &Path,
    experiment: Option<&Experiment>,
) -> std::result::Result<(FittedModel, Vec<SimulationSummary>), String> {
    let atlas = Atlas::from_file(file).map_err(|e| e.to_string())?;
    match experiment {
        None => {
            let settings = CalibrationSettings::default();
            let c = calibrate(&atlas, &settings).map_err(|e| e.to_string())?;
            if let Some(bad) = c.fits.iter().find(|f| !f.status.usable()) {
                return Err(format!("ligament {}: {}", bad.name, bad.status.text()));
            }
            Ok((FittedModel::new(&atlas, &settings, &c), Vec::new()))
        }
        Some(exp) => {
            exp.calibration_settings().validate(&atlas, file).map_err(|e| e.to_string())?;
            let exp = Experiment { atlas, atlas_path: file.to_path_buf(), ..exp.clone() };
            let result = run_experiment(&exp, &EquilibriumSolver::new()).map_err(|e| e.to_string())?;
            let failures = result.failures();
            if !failures.is_empty() {
                let list: Vec<String> = failures.iter().map(|(s, m)| format!("{s} at {m} N*m")).collect();
                return Err(format!("load steps not accepted: {}", list.join(", ")));
            }
            let sims = result.simulations.iter().map(|s| summarize(s, &result)).collect();
            Ok((result.calibrations[0].fitted.clone(), sims))
        }
    }
}

/// Runs every subject in parallel; writes `out/<subject>/fitted.json` and `out/batch.csv`.
pub fn run_batch(files: &[PathBuf], experiment: Option<&Experiment>, out: &Path) -> Result<Vec<SubjectResult>> {
    let results: Vec<SubjectResult> = files
        .par_iter()
        .map(|f| SubjectResult {
            subject: f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
            file: f.clone(),
            outcome: subject(f, experiment),
        })
        .collect();
    let ligaments: Vec<String> = match results.iter().find_map(|r| r.outcome.as_ref().ok()) {
        Some((fitted, _)) => fitted.ligaments.iter().map(|l| l.name.clone()).collect(),
        None => Vec::new(),
    };
    let sims: Vec<String> =
        experiment.map(|e| e.file.simulations.iter().map(|s| s.name.clone()).collect()).unwrap_or_default();
    let mut header: Vec<String> = ["subject", "file", "status", "message"].map(String::from).into();
    for l in &ligaments {
        header.extend([format!("{l}.A"), format!("{l}.B"), format!("{l}.rms_n"), format!("{l}.status")]);
    }
    for s in &sims {
        header.extend([
            format!("{s}.dorsiflexion_deg"),
            format!("{s}.plantarflexion_deg"),
            format!("{s}.peak_contact_force_n"),
        ]);
        header.extend(ligaments.iter().map(|l| format!("{s}.peak_force_n.{l}")));
    }
    let mut rows = Vec::with_capacity(results.len());
    for r in &results {
        let mut row = vec![r.subject.clone(), r.file.display().to_string()];
        match &r.outcome {
            Ok((fitted, summaries)) => {
                row.extend(["ok".to_string(), String::new()]);
                for l in &ligaments {
                    match fitted.ligaments.iter().find(|f| &f.name == l) {
                        Some(f) => row.extend([
                            f.a.to_string(),
                            f.b.to_string(),
                            f.rms_residual_n.to_string(),
                            f.status.text().to_string(),
                        ]),
                        None => row.extend(std::iter::repeat_n(String::new(), 4)),
                    }
                }
                for s in &sims {
                    let Some(sum) = summaries.iter().find(|x| &x.name == s) else {
                        row.extend(std::iter::repeat_n(String::new(), 3 + ligaments.len()));
                        continue;
                    };
                    let opt = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
                    row.extend([
                        opt(sum.dorsiflexion_deg),
                        opt(sum.plantarflexion_deg),
                        sum.peak_contact_force_n.to_string(),
                    ]);
                    for l in &ligaments {
                        row.push(
                            sum.ligaments
                                .iter()
                                .find(|x| &x.name == l)
                                .map(|x| x.peak_force_n.to_string())
                                .unwrap_or_default(),
                        );
                    }
                }
                write_atomic(&out.join(&r.subject).join("fitted.json"), fitted.to_json().as_bytes())?;
            }
            Err(m) => {
                row.extend(["failed".to_string(), m.replace('\n', " ")]);
                row.extend(std::iter::repeat_n(String::new(), header.len() - 4));
            }
        }
        rows.push(row);
    }
    write_atomic(&out.join("batch.csv"), &crate::export::tables::csv_bytes(&header, rows))?;
    Ok(results)
}
