//! The planar reduction against the model it stands in for. The paper checks its planar cables
//! only under the ±4 mm translations they were fitted to; the parent model (the same planar
//! motion and contacts, each ligament its 3D cable at literature (A, B), pulling with the
//! sagittal projection of its force) runs the same simulations, so that the two can be compared
//! load by load.

use super::{Experiment, ExperimentResult};
use crate::error::Result;
use crate::statics::equilibrium::EquilibriumSolver;
use crate::statics::model::PlanarModel;
use crate::statics::sweep::Sweep;

/// One simulation of an experiment, run on the parent model of its calibration.
#[derive(Clone, Debug)]
pub struct ParentSweep {
    /// The simulation's name.
    pub simulation: String,
    /// The parent model swept.
    pub model: PlanarModel,
    /// Its points, at the simulation's loads (or angles).
    pub sweep: Sweep,
}

/// Runs every simulation of `result` again on the parent model of the atlas it was calibrated
/// on (modifications included).
pub(crate) fn parent_sweeps(
    experiment: &Experiment,
    result: &ExperimentResult,
    solver: &EquilibriumSolver,
) -> Result<Vec<ParentSweep>> {
    result
        .simulations
        .iter()
        .map(|s| {
            let fitted = &result.calibrations[s.calibration].fitted;
            let entry = format!("simulation {:?}", s.spec.name);
            let model = PlanarModel::parent(fitted.atlas(), fitted.law())
                .map_err(|e| e.within(format!("{}: the 3D-cable parent of {entry}", experiment.path.display())))?;
            let sweep = s.spec.loading(&experiment.path, &entry, fitted.atlas())?.run(&model, solver)?;
            Ok(ParentSweep { simulation: s.spec.name.clone(), model, sweep })
        })
        .collect()
}
