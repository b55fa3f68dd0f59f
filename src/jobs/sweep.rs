//! `talus sweep`: a moment or angle sweep of a fitted model read from its fitted.json.

use std::path::Path;

use super::refuse_input_as_output;
use crate::calibration::fitted::FittedModel;
use crate::error::Result;
use crate::experiment::Loading;
use crate::formats::{layouts, tables};
use crate::io::stamp::Sidecar;
use crate::statics::equilibrium::EquilibriumSolver;
use crate::statics::model::PlanarModel;
use crate::statics::sweep::Sweep;

/// A sweep and the model it ran on.
#[derive(Debug)]
pub struct SweepOutcome {
    /// The planar model of the fitted.json.
    pub model: PlanarModel,
    /// Its sweep; points not accepted say why.
    pub sweep: Sweep,
}

impl SweepOutcome {
    /// The sweep table as CSV (the bytes written to `out`).
    pub fn csv(&self) -> Vec<u8> {
        tables::sweep_csv(&self.model, &self.sweep)
    }
}

/// Sweeps the model of the fitted.json at `fitted` under `loading`; with `out`, writes the
/// table there with its sidecar (layout, SHA-256, talus version).
pub fn sweep_fitted(fitted: &Path, loading: &Loading, out: Option<&Path>) -> Result<SweepOutcome> {
    match loading {
        Loading::Moment(spec) => spec.validate("sweep options")?,
        Loading::Angle(spec) => spec.validate("sweep options")?,
    }
    if let Some(file) = out {
        refuse_input_as_output(&[file, &Sidecar::path_of(file)], &[fitted])?;
    }
    let model = PlanarModel::from_fitted(&FittedModel::from_file(fitted)?)?;
    let sweep = loading.run(&model, &EquilibriumSolver::new())?;
    let outcome = SweepOutcome { model, sweep };
    if let Some(file) = out {
        Sidecar::write(file, &outcome.csv(), layouts::SWEEP)?;
    }
    Ok(outcome)
}
