//! A batch's files: batch.csv and, per subject, fitted.json and each simulation's CSV.

use std::path::Path;

use super::tables::sweep_csv;
use crate::error::Result;
use crate::experiment::Experiment;
use crate::io::{csv_bytes, write_atomic};
use crate::studies::batch::{table, SubjectResult};

/// Writes `out/<subject>/fitted.json` and `out/<subject>/<sim>.csv` for every subject that ran,
/// then `out/batch.csv` (see [`table`]).
pub fn write_batch(out: &Path, results: &[SubjectResult], experiment: Option<&Experiment>) -> Result<()> {
    for r in results {
        let Ok(run) = &r.outcome else { continue };
        for sim in run.result.iter().flat_map(|result| &result.simulations) {
            let csv = sweep_csv(&sim.model, &sim.sweep);
            write_atomic(&out.join(&r.subject).join(format!("{}.csv", sim.spec.name)), &csv)?;
        }
        write_atomic(&out.join(&r.subject).join("fitted.json"), run.fitted.to_json().as_bytes())?;
    }
    let (header, rows) = table(results, experiment);
    write_atomic(&out.join("batch.csv"), &csv_bytes(&header, rows))
}
