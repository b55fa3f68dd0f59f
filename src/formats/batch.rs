//! A batch's files: batch.csv and, per subject, fitted.json, its OpenSim models and each
//! simulation's CSV.

use std::path::Path;

use super::tables::sweep_csv;
use super::write_osim;
use crate::error::Result;
use crate::experiment::Experiment;
use crate::io::job::FileHash;
use crate::io::{csv_bytes, write_atomic};
use crate::studies::batch::{table, SubjectResult};

/// Writes `out/<subject>/fitted.json`, `fitted.osim`, `fitted_3d.osim` (where the subject was
/// calibrated), `<sim>.csv` and `spatial/<case>.csv` for every subject that ran, then
/// `out/batch.csv`, the batch's [`table`] (header and rows); returns it.
pub fn write_batch(
    out: &Path,
    results: &[SubjectResult],
    experiment: Option<&Experiment>,
) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    for r in results {
        let Ok(run) = &r.outcome else { continue };
        let dir = out.join(&r.subject);
        for sim in run.result.iter().flat_map(|result| &result.simulations) {
            write_atomic(&dir.join(format!("{}.csv", sim.spec.name)), &sweep_csv(&sim.model, &sim.sweep))?;
        }
        for case in run.result.iter().flat_map(|result| &result.spatial) {
            let csv = super::spatial::spatial_table(case).to_csv();
            write_atomic(&dir.join(crate::experiment::spatial::FOLDER).join(format!("{}.csv", case.name)), &csv)?;
        }
        let Some(fitted) = &run.fitted else { continue };
        write_atomic(&dir.join("fitted.json"), fitted.to_json().as_bytes())?;
        // The subject's atlas, hashed for the models' provenance as it is now (the batch's
        // manifest has the hash it started from); one that has gone is left out.
        let source = FileHash::of(&r.file, &dir).ok();
        write_osim(fitted, &dir.join("fitted.osim"), source.as_slice())?;
    }
    let (header, rows) = table(results, experiment);
    write_atomic(&out.join("batch.csv"), &csv_bytes(&header, rows.iter().cloned()))?;
    Ok((header, rows))
}
