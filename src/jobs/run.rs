//! `talus run`: an experiment's calibrations and sweeps, with every output written into its folder.

use std::path::Path;
use std::time::{Duration, Instant};

use super::Folder;
use crate::error::Result;
use crate::experiment::reduction::parent_sweeps;
use crate::experiment::summary::Summary;
use crate::experiment::{run_experiment, Experiment, ExperimentResult};
use crate::formats::write_experiment;
use crate::statics::equilibrium::EquilibriumSolver;

/// What a run computed and wrote.
#[derive(Debug)]
pub struct RunOutcome {
    /// The calibrations and sweeps; [`ExperimentResult::failures`] lists the load steps not accepted.
    pub result: ExperimentResult,
    /// summary.json.
    pub summary: Summary,
    /// Time spent computing (calibrations and sweeps, before any file is written).
    pub compute: Duration,
    /// What was left out and why (a parent model that could not be built or swept).
    pub warnings: Vec<String>,
}

impl RunOutcome {
    /// The summary table, then where the run wrote and how long it took (`total`: the caller's
    /// whole time, reading the experiment included).
    pub fn report(&self, out: &Path, total: Duration) -> String {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let mut text = crate::report::text::table(&self.summary, &self.result);
        text.push_str(&format!(
            "wrote {} ({:.1} ms computing, {:.1} ms in all)\n",
            out.display(),
            ms(self.compute),
            ms(total)
        ));
        text
    }

    /// The load steps not accepted, as one sentence; None when every step was.
    pub fn failure(&self) -> Option<String> {
        let failures = self.result.failures();
        let list: Vec<String> = failures.iter().map(|f| f.to_string()).collect();
        (!list.is_empty())
            .then(|| format!("{} load step(s) not accepted (|Fx|+|Fy|+|M| >= 1e-10): {}", list.len(), list.join("; ")))
    }
}

/// Runs `experiment` (read from `main`) into `folder`, with the figures and report.md when
/// `figures`. Load steps not accepted are in the outcome, not an error.
pub fn run(experiment: &Experiment, main: &Path, folder: &Folder, figures: bool) -> Result<RunOutcome> {
    let start = Instant::now();
    let job = folder.open("run", main, experiment.inputs())?;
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
    let summary = write_experiment(experiment, &result, &parents, &folder.out, &sources)?;
    if figures {
        crate::report::plot(&folder.out, None)?;
    }
    job.finish()?;
    Ok(RunOutcome { result, summary, compute, warnings })
}
