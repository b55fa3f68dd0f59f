//! `talus run`: an experiment's calibrations and sweeps, with every output written into its folder.

use std::path::Path;
use std::time::{Duration, Instant};

use super::Folder;
use crate::error::Result;
use crate::experiment::reduction::{parent_sweeps, ParentSweep};
use crate::experiment::spatial::{SpatialCase, FOLDER};
use crate::experiment::spatial_summary::{spatial_summary, SpatialSummary};
use crate::experiment::summary::Summary;
use crate::experiment::{run_experiment, Experiment, ExperimentResult};
use crate::formats::{tables, write_experiment};
use crate::io::table::Table;
use crate::io::write_atomic;
use crate::statics::equilibrium::EquilibriumSolver;

/// What a run computed and wrote.
#[derive(Debug)]
pub struct RunOutcome {
    /// The calibrations and sweeps; [`ExperimentResult::failures`] lists the load steps not accepted.
    pub result: ExperimentResult,
    /// summary.json (no simulations, and not written, when the experiment has only spatial sweeps).
    pub summary: Summary,
    /// spatial/summary.json, when the experiment has spatial sweeps.
    pub spatial_summary: Option<SpatialSummary>,
    /// Time spent computing (calibrations and sweeps, before any file is written).
    pub compute: Duration,
    /// What was left out and why (a parent model that could not be built or swept).
    pub warnings: Vec<String>,
}

/// A run's tables, as its CSV files hold them: per simulation its sweep (SIM.csv), per
/// calibration its fits and targets (fitted.csv, targets.csv), per spatial sweep its table
/// (spatial/NAME.csv); what Python's `talus.run_experiment` returns as DataFrames.
pub struct RunTables {
    /// (simulation, sweep table).
    pub simulations: Vec<(String, Table)>,
    /// (calibration label, fits, targets).
    pub calibrations: Vec<(String, Table, Table)>,
    /// (spatial sweep, table).
    pub spatial: Vec<(String, Table)>,
}

impl RunOutcome {
    /// Every table of the run ([`RunTables`]).
    pub fn tables(&self) -> RunTables {
        let result = &self.result;
        RunTables {
            simulations: result
                .simulations
                .iter()
                .map(|s| (s.spec.name.clone(), tables::sweep_table(&s.model, &s.sweep)))
                .collect(),
            calibrations: result
                .calibrations
                .iter()
                .map(|c| {
                    let fits = tables::fitted_table(&c.calibration.fits);
                    (c.label.clone(), fits, tables::targets_table(&c.calibration.targets))
                })
                .collect(),
            spatial: result
                .spatial
                .iter()
                .map(|c| (c.name.clone(), crate::formats::spatial::spatial_table(c)))
                .collect(),
        }
    }

    /// The summary table, then where the run wrote and how long it took (`total`: the caller's
    /// whole time, reading the experiment included).
    pub fn report(&self, out: &Path, total: Duration) -> String {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let mut text = if self.summary.simulations.is_empty() {
            String::new()
        } else {
            crate::report::text::table(&self.summary, &self.result)
        };
        if let Some(spatial) = &self.spatial_summary {
            text.push_str(&crate::report::spatial::markdown(spatial));
        }
        text.push_str(&format!(
            "wrote {} ({:.1} ms computing, {:.1} ms in all)\n",
            out.display(),
            ms(self.compute),
            ms(total)
        ));
        text
    }

    /// Every load step not accepted, planar and spatial, one sentence each.
    pub fn failures(&self) -> Vec<String> {
        self.result.failures().iter().map(|f| f.to_string()).collect()
    }

    /// The load steps not accepted, as one sentence; None when every step was.
    pub fn failure(&self) -> Option<String> {
        let list = self.failures();
        (!list.is_empty())
            .then(|| format!("{} load step(s) not accepted (|F|+|M| >= 1e-10): {}", list.len(), list.join("; ")))
    }
}

/// Runs `experiment` (read from `main`) into `folder`, with the figures and report.md when
/// `figures`. Load steps not accepted are in the outcome, not an error.
pub fn run(experiment: &Experiment, main: &Path, folder: &Folder, figures: bool) -> Result<RunOutcome> {
    let job = folder.open("run", main, experiment.inputs())?;
    let (outcome, parents) = compute(experiment)?;
    let sources = job.manifest().inputs.clone();
    if !experiment.file.simulations.is_empty() {
        write_experiment(&outcome.summary, &outcome.result, &parents, &folder.out, &sources)?;
    }
    // The spatial report first, so that report.md links it.
    if let Some(s) = &outcome.spatial_summary {
        write_spatial(&outcome.result.spatial, s, &folder.out, figures)?;
    }
    if figures && !experiment.file.simulations.is_empty() {
        crate::report::plot(&folder.out, None)?;
    }
    job.finish()?;
    Ok(outcome)
}

/// What [`run`] computes, without writing anything: the calibrations and sweeps, the parent
/// sweeps (the planar reduction's check), the spatial sweeps and their summary. What Python's
/// `run_experiment` without a folder returns.
pub fn compute(experiment: &Experiment) -> Result<(RunOutcome, Vec<ParentSweep>)> {
    let start = Instant::now();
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
    let summary = crate::experiment::summary::summary(experiment, &result);
    let spatial_summary =
        (!result.spatial.is_empty()).then(|| spatial_summary(experiment, &result.spatial, &result, &parents));
    Ok((RunOutcome { result, summary, spatial_summary, compute, warnings }, parents))
}

/// Writes spatial/NAME.csv per sweep, spatial/summary.json and spatial/report.md (and, with
/// `figures`, the spatial figures).
fn write_spatial(cases: &[SpatialCase], summary: &SpatialSummary, out: &Path, figures: bool) -> Result<()> {
    let dir = out.join(FOLDER);
    for c in cases {
        write_atomic(&dir.join(format!("{}.csv", c.name)), &crate::formats::spatial::spatial_table(c).to_csv())?;
    }
    crate::io::write_json(&dir.join("summary.json"), summary)?;
    #[cfg(feature = "plots")]
    let drawn = if figures { crate::report::figures::draw_spatial(&dir, summary)? } else { Vec::new() };
    #[cfg(not(feature = "plots"))]
    let drawn = {
        let _ = figures;
        Vec::new()
    };
    crate::report::spatial::write_report(&dir, summary, &drawn)
}
