//! `talus plot`: the figures and report.md of a run's folder redrawn from its files, with a
//! user's measurements beside the model.

use std::path::Path;

use crate::error::Result;
use crate::formats::layouts;
use crate::io::job::Job;
use crate::report::markdown::FigureFile;
use crate::report::measured::{ligament_names, Measured, MEASURED_CSV};

/// Redraws the figures and report.md of the run folder `results`, after checking its files
/// against its manifest. With `measured` (a CSV of measured loads), the measurements are
/// validated, kept in the folder as measured.csv and drawn against `simulation` (default: the
/// one whose load range holds the most of them).
pub fn plot(results: &Path, measured: Option<&Path>, simulation: Option<&str>) -> Result<Vec<FigureFile>> {
    let job = Job::reopen(results, "run", &["figures/", "report.md", MEASURED_CSV], layouts::layout)?;
    if let Some(file) = measured {
        // Validated before it replaces the folder's copy.
        let summary = crate::formats::read_summary(results)?;
        Measured::from_csv(file, &ligament_names(&summary))?.simulation(&summary, simulation)?;
        let bytes = crate::io::read_bytes(file, "measurement CSV")?;
        crate::io::write_atomic(&results.join(MEASURED_CSV), &bytes)?;
    }
    let figures = crate::report::plot(results, simulation)?;
    job.finish()?;
    Ok(figures)
}

/// What `talus plot` prints: each figure of `results` with its caption, then report.md.
pub fn report(results: &Path, figures: &[FigureFile]) -> String {
    let mut text: String = figures
        .iter()
        .map(|f| format!("{}/figures/{}.{{svg,png}}: {}\n", results.display(), f.stem, f.caption))
        .collect();
    text.push_str(&format!("wrote {}\n", results.join("report.md").display()));
    text
}
