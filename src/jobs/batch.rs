//! `talus batch`: every atlas of a folder or glob calibrated (and swept, per an experiment) in
//! parallel, into one folder with a row per subject.

use std::path::Path;
use std::sync::Arc;

use super::Folder;
use crate::error::{Error, Result};
use crate::experiment::Experiment;
use crate::formats::batch::write_batch;
use crate::io::progress::{Cancel, Progress, Silent};
use crate::studies::batch::{atlas_files, run_batch, SubjectResult};

/// Every subject's result, in file-name order.
#[derive(Debug)]
pub struct BatchOutcome {
    /// One per atlas file; a failed subject holds its error.
    pub subjects: Vec<SubjectResult>,
    /// batch.csv as written: its header, and a row of text cells per subject.
    pub table: (Vec<String>, Vec<Vec<String>>),
}

impl BatchOutcome {
    /// The subjects that failed, each as `subject: error chain`.
    pub fn failed(&self) -> Vec<String> {
        let failed = self.subjects.iter().filter_map(|r| r.outcome.as_ref().err().map(|e| (r, e)));
        failed.map(|(r, e)| format!("{}: {}", r.subject, e.chain())).collect()
    }

    /// The counts, where batch.csv is, and a line per subject that failed or is partial.
    pub fn report(&self, out: &Path) -> String {
        let (failed, partial) = (self.failed(), self.partial());
        let table = out.join("batch.csv");
        let mut text = format!(
            "{} subjects, {} failed, {} partial; wrote {}\n",
            self.subjects.len(),
            failed.len(),
            partial.len(),
            table.display()
        );
        for f in failed.iter().chain(&partial) {
            text.push_str(&format!("  {f}\n"));
        }
        text
    }

    /// How many subjects failed or are partial, as one sentence; None when all ran whole.
    pub fn failure(&self) -> Option<String> {
        let failed = self.subjects.iter().filter(|r| r.outcome.is_err()).count();
        let partial = self.subjects.iter().filter(|r| r.outcome.as_ref().is_ok_and(|run| run.has_failures())).count();
        (failed + partial > 0).then(|| format!("{failed} subject(s) failed and {partial} partial (see batch.csv)"))
    }

    /// The subjects with load steps not accepted, each as `subject: load steps not accepted: …`.
    pub fn partial(&self) -> Vec<String> {
        let runs = self.subjects.iter().filter_map(|r| r.outcome.as_ref().ok().map(|run| (r, run.failures())));
        runs.filter(|(_, f)| !f.is_empty())
            .map(|(r, f)| format!("{}: load steps not accepted: {}", r.subject, f.join("; ")))
            .collect()
    }
}

/// What a batch reports to, and what stops it.
#[derive(Clone, Debug, Default)]
pub struct BatchOptions {
    /// Told of each subject as it ends.
    pub progress: Option<Arc<dyn Progress>>,
    /// Raised to stop the batch after the subjects in flight; nothing is written then.
    pub cancel: Option<Cancel>,
}

/// Calibrates every atlas that `atlases` names (a folder, or a glob such as
/// `atlases/subject*.toml`), running `experiment`'s settings and simulations on each, into
/// `folder` (batch.csv, and per subject its fitted.json and sweeps). A failing subject never
/// stops the others.
pub fn batch(
    atlases: &Path,
    experiment: Option<&Experiment>,
    folder: &Folder,
    options: &BatchOptions,
) -> Result<BatchOutcome> {
    let files = atlas_files(atlases)?;
    let mut inputs = files.clone();
    inputs.extend(experiment.iter().flat_map(|e| e.inputs()));
    let job = folder.open("batch", atlases, inputs)?;
    let progress = options.progress.clone().unwrap_or_else(|| Arc::new(Silent));
    let subjects = run_batch(&files, experiment, progress.as_ref(), options.cancel.as_ref())
        .map_err(|done| Error::Interrupted { path: folder.out.clone(), done, total: files.len(), resumable: false })?;
    let table = write_batch(&folder.out, &subjects, experiment)?;
    job.finish()?;
    Ok(BatchOutcome { subjects, table })
}
