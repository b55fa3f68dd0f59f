//! One run of an experiment on a perturbed atlas, read at named outputs: the inner loop of
//! studies and identification.

use std::path::Path;

use super::output::{Context, Output};
use super::{run_on, Cases, Censuses, Experiment, ExperimentResult};
use crate::error::{Error, Result};
use crate::geometry::atlas::Atlas;
use crate::geometry::parameter::ParameterPath;
use crate::statics::equilibrium::EquilibriumSolver;

/// The outputs of one evaluation: NaN where a value is not available, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluated {
    /// One value per output, NaN where unavailable.
    pub values: Vec<f64>,
    /// The load steps not accepted and the outputs unavailable; None when every step was
    /// accepted and every output has its value.
    pub incomplete: Option<String>,
}

impl Evaluated {
    /// Every value from a run whose every step was accepted, or why not.
    pub fn complete(self) -> Result<Vec<f64>> {
        match self.incomplete {
            None => Ok(self.values),
            Some(why) => Err(Error::numerical("the run is not complete", why)),
        }
    }
}

/// The spatial cases the outputs read (a sample runs only those).
pub(crate) fn cases_read(outputs: &[Output]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for name in outputs.iter().filter_map(|o| o.spatial_case()) {
        if !names.iter().any(|n| n == name) {
            names.push(name.to_string());
        }
    }
    names
}

/// The name a perturbed atlas's validation errors carry: a study tells them (samples outside the
/// atlas format's rules, "refused") from failures of the solvers.
pub(crate) const PERTURBED_ATLAS: &str = "perturbed atlas";

/// Whether `e` is the refusal of a perturbed atlas by the atlas format's rules.
pub(crate) fn is_refused_atlas(e: &crate::error::Error) -> bool {
    matches!(e.root(), crate::error::Error::Invalid { path, .. } if path == Path::new(PERTURBED_ATLAS))
}

/// The whole pipeline of `experiment` with `deltas` added to `parameters`, read at `outputs`
/// (the spatial sweeps they read among its sweeps). Err carries why nothing could be evaluated
/// (an invalid atlas, an unusable fit); load steps not accepted leave the outputs that do not
/// depend on them (see [`Output::value`]).
pub fn perturbed_outputs(
    experiment: &Experiment,
    parameters: &[ParameterPath],
    deltas: &[f64],
    outputs: &[Output],
    solver: &EquilibriumSolver,
) -> Result<Evaluated> {
    let cases = cases_read(outputs);
    let (atlas, result) = shifted_run(experiment, parameters, deltas, solver, false, &cases)?;
    Ok(read_outputs(&atlas, &result, outputs))
}

/// The experiment with `deltas` added to `parameters`, and its run (of the spatial cases
/// `cases` among its sweeps); with `reject_bound_fits`, a run where any ligament's fit ends on a
/// bound (a ligament whose stiffness collapses to A = 0, say) fails.
pub fn perturbed_run(
    experiment: &Experiment,
    parameters: &[ParameterPath],
    deltas: &[f64],
    solver: &EquilibriumSolver,
    reject_bound_fits: bool,
    cases: &[String],
) -> Result<(Experiment, ExperimentResult)> {
    let (atlas, result) = shifted_run(experiment, parameters, deltas, solver, reject_bound_fits, cases)?;
    let mut file = experiment.file.clone();
    for sim in &mut file.simulations {
        sim.census_deg = None;
    }
    let perturbed =
        Experiment { path: experiment.path.clone(), file, atlas_path: experiment.atlas_path.clone(), atlas };
    Ok((perturbed, result))
}

/// The perturbed atlas and its run without censuses (see [`perturbed_run`]): the experiment
/// itself is read, never copied, since a study runs it once per sample.
fn shifted_run(
    experiment: &Experiment,
    parameters: &[ParameterPath],
    deltas: &[f64],
    solver: &EquilibriumSolver,
    reject_bound_fits: bool,
    cases: &[String],
) -> Result<(Atlas, ExperimentResult)> {
    let mut atlas = experiment.atlas.clone();
    for (p, d) in parameters.iter().zip(deltas) {
        p.shift(&mut atlas, *d, &experiment.path)?;
    }
    atlas.validate(Path::new(PERTURBED_ATLAS))?;
    let result = run_on(experiment, &atlas, Censuses::Skipped, Cases::Only(cases), solver)?;
    if reject_bound_fits {
        if let Some(f) =
            result.calibrations.iter().flat_map(|c| &c.calibration.fits).find(|f| !f.active_bounds.is_empty())
        {
            return Err(Error::UnusableFit {
                ligament: f.name.clone(),
                a: f.a,
                b: f.b,
                reason: format!("ends on the bound {}", f.active_bounds.join(", ")),
            });
        }
    }
    Ok((atlas, result))
}

/// The outputs of a run on `atlas`, NaN where unavailable, and why.
pub(crate) fn read_outputs(atlas: &Atlas, result: &ExperimentResult, outputs: &[Output]) -> Evaluated {
    let context = Context::new(result, atlas);
    let values: Vec<std::result::Result<f64, String>> = outputs
        .iter()
        .map(|o| match o.value(&context) {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(v) => Err(format!("{o} ({v})")),
            Err(why) => Err(format!("{o} ({why})")),
        })
        .collect();
    let missing: Vec<&str> = values.iter().filter_map(|v| v.as_ref().err().map(String::as_str)).collect();
    let failures: Vec<String> = result.failures().iter().map(|f| f.to_string()).collect();
    let mut why = Vec::new();
    if !failures.is_empty() {
        why.push(format!("load steps not accepted: {}", failures.join("; ")));
    }
    if !missing.is_empty() {
        why.push(format!("outputs not available: {}", missing.join(", ")));
    }
    let incomplete = (!why.is_empty()).then(|| why.join("; "));
    Evaluated { values: values.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect(), incomplete }
}
