//! One run of an experiment on a perturbed atlas, read at named outputs: the inner loop of
//! studies and identification.

use std::path::Path;

use super::output::{Context, Output};
use super::{run_experiment, Experiment, ExperimentResult};
use crate::error::{Error, Result};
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
    perturbed_outputs_checked(experiment, parameters, deltas, outputs, solver, false)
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
    let mut experiment = experiment.clone();
    for (p, d) in parameters.iter().zip(deltas) {
        p.shift(&mut experiment.atlas, *d, &experiment.path)?;
    }
    // No output reads a census (it only names loads with other equilibria), and it costs more
    // than the sweeps it accompanies.
    for sim in &mut experiment.file.simulations {
        sim.census_deg = None;
    }
    experiment.atlas.validate(Path::new("perturbed atlas"))?;
    let result = run_experiment(&experiment, solver)?;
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
    Ok((experiment, result))
}

/// As [`perturbed_outputs`], with [`perturbed_run`]'s `reject_bound_fits`.
fn perturbed_outputs_checked(
    experiment: &Experiment,
    parameters: &[ParameterPath],
    deltas: &[f64],
    outputs: &[Output],
    solver: &EquilibriumSolver,
    reject_bound_fits: bool,
) -> Result<Evaluated> {
    let (experiment, result) = perturbed_run(experiment, parameters, deltas, solver, reject_bound_fits)?;
    Ok(read_outputs(&experiment, &result, outputs))
}

/// The outputs of a run, NaN where unavailable, and why.
pub fn read_outputs(experiment: &Experiment, result: &ExperimentResult, outputs: &[Output]) -> Evaluated {
    let context = Context::new(result, &experiment.atlas);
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
