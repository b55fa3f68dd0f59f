//! `talus plot`: the figures and report.md of a run's folder redrawn from its files, with a
//! user's measurements beside the model.

use std::path::Path;

use crate::error::Result;
use crate::formats::layouts;
use crate::io::job::Job;
use crate::report::measured::{ligament_names, Measured, MEASURED_CSV};
use crate::report::Drawn;

/// Redraws the figures and report.md of the run folder `results`, after checking its files
/// against its manifest. With `measured` (a CSV of measured loads), the measurements are
/// validated, kept in the folder as measured.csv and drawn against `simulation` (default: the
/// one whose load range holds the most of them).
pub fn plot(results: &Path, measured: Option<&Path>, simulation: Option<&str>) -> Result<Vec<Drawn>> {
    let redrawn = ["figures/", "report.md", MEASURED_CSV, "spatial/figures/", "spatial/report.md"];
    let job = Job::reopen(results, "run", &redrawn, layouts::layout)?;
    if let Some(file) = measured {
        // Validated before it replaces the folder's copy; measurements are drawn beside a
        // planar simulation.
        if !results.join("summary.json").is_file() {
            return Err(crate::error::Error::invalid(
                file,
                "measurements",
                "simulation",
                "none".into(),
                &format!(
                    "{} has no planar simulation to draw them beside (its run has only spatial sweeps)",
                    results.display()
                ),
            ));
        }
        let summary = crate::formats::read_summary(results)?;
        Measured::from_csv(file, &ligament_names(&summary))?.simulation(&summary, simulation)?;
        let bytes = crate::io::read_bytes(file, "measurement CSV")?;
        crate::io::write_atomic(&results.join(MEASURED_CSV), &bytes)?;
    }
    let figures = crate::report::plot(results, simulation)?;
    job.finish()?;
    Ok(figures)
}

/// What `talus plot` prints: each figure of `results` with its caption (a spatial sweep's under
/// spatial/figures/), then the reports written.
pub fn report(results: &Path, figures: &[Drawn]) -> String {
    let mut text: String =
        figures.iter().map(|f| format!("{}.{{svg,png}}: {}\n", f.path.display(), f.figure.caption)).collect();
    for report in ["spatial/report.md", "report.md"] {
        if results.join(report).is_file() {
            text.push_str(&format!("wrote {}\n", results.join(report).display()));
        }
    }
    text
}
