//! One run of an experiment on a perturbed atlas, read at named outputs: the inner loop of
//! studies and identification.

use std::path::Path;

use super::output::{Context, Output};
use super::{run_on, Censuses, Experiment, ExperimentResult};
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

/// The whole pipeline of `experiment` with `deltas` added to `parameters`, read at `outputs`.
/// Err carries why nothing could be evaluated (an invalid atlas, an unusable fit); load steps
/// not accepted leave the outputs that do not depend on them (see [`Output::value`]).
pub fn perturbed_outputs(
    experiment: &Experiment,
    parameters: &[ParameterPath],
    deltas: &[f64],
    outputs: &[Output],
    solver: &EquilibriumSolver,
) -> Result<Evaluated> {
    let (atlas, result) = shifted_run(experiment, parameters, deltas, solver, false)?;
    Ok(read_outputs(&atlas, &result, outputs))
}

/// The experiment with `deltas` added to `parameters`, and its run; with `reject_bound_fits`,
/// a run where any ligament's fit ends on a bound (a ligament whose stiffness collapses to
/// A = 0, say) fails.
pub fn perturbed_run(
    experiment: &Experiment,
    parameters: &[ParameterPath],
    deltas: &[f64],
    solver: &EquilibriumSolver,
    reject_bound_fits: bool,
) -> Result<(Experiment, ExperimentResult)> {
    let (atlas, result) = shifted_run(experiment, parameters, deltas, solver, reject_bound_fits)?;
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
) -> Result<(Atlas, ExperimentResult)> {
    let mut atlas = experiment.atlas.clone();
    for (p, d) in parameters.iter().zip(deltas) {
        p.shift(&mut atlas, *d, &experiment.path)?;
    }
    atlas.validate(Path::new("perturbed atlas"))?;
    let result = run_on(experiment, &atlas, Censuses::Skipped, solver)?;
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
pub fn read_outputs(atlas: &Atlas, result: &ExperimentResult, outputs: &[Output]) -> Evaluated {
    let context = Context::new(result, atlas);
    let values: Vec<Option<f64>> = outputs.iter().map(|o| o.value(&context).filter(|v| v.is_finite())).collect();
    let missing: Vec<String> =
        outputs.iter().zip(&values).filter(|(_, v)| v.is_none()).map(|(o, _)| o.to_string()).collect();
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
