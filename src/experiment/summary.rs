//! What Section 3 of the paper reports, per simulation, computed from a run's sweeps: ranges,
//! peaks, failures and stability (summary.json).

use std::cell::OnceCell;

use serde::{Deserialize, Serialize};

use super::view::{Quantity, SweepView};
use super::{Experiment, ExperimentResult, SimulationResult};
use crate::equilibrium::unstable;
use crate::io::stamp::{Layout, Stamp};
use crate::statics::equilibrium::FailureReason;
use crate::statics::model::paper_angle_deg;
use crate::statics::sweep::{Control, SnapThrough, Sweep, SweepPoint};

/// Peaks of one ligament over the accepted steps of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LigamentSummary {
    /// The ligament.
    pub name: String,
    /// Peak force over the sweep \[N\].
    pub peak_force_n: f64,
    /// Load at which the peak force occurs [N·m].
    pub peak_force_at_nm: f64,
    /// Peak force over the dorsiflexion loads (M < 0) \[N\].
    pub peak_force_dorsi_n: f64,
    /// Peak force over the plantarflexion loads (M > 0) \[N\].
    pub peak_force_plantar_n: f64,
    /// Peak strain over the sweep (a fraction).
    pub peak_strain: f64,
    /// Mean of |ε| over the accepted steps (the paper's "mean strain after modulus").
    pub mean_abs_strain: f64,
}

/// A load step not accepted: where, and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FailedStep {
    /// The prescribed load [N·m] (moment control) or angle \[deg\] (angle control).
    pub at: f64,
    /// Why it was not accepted.
    pub reason: FailureReason,
}

/// What one simulation produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SimulationSummary {
    /// The simulation.
    pub name: String,
    /// Its description.
    pub description: String,
    /// What the sweep prescribed: moments or angles.
    pub control: Control,
    /// The external moments at the first and last step [N·m]: prescribed under moment
    /// control, the reactions under angle control (None where that step failed).
    pub from_nm: Option<f64>,
    /// The external moment at the last step \[N·m\], as `from_nm`.
    pub to_nm: Option<f64>,
    /// The forces at the first and last step \[N\] under force control (a drawer sweep).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_n: Option<f64>,
    /// The force at the last step \[N\], as `from_n`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_n: Option<f64>,
    /// The angles at the first and last step \[deg\]: results under load control, prescribed
    /// under angle control.
    pub from_deg: Option<f64>,
    /// The angle at the last step \[deg\], as `from_deg`.
    pub to_deg: Option<f64>,
    /// Steps prescribed.
    pub steps: usize,
    /// Steps whose equilibrium was accepted.
    pub accepted_steps: usize,
    /// Steps whose equilibrium was not accepted, with the reason; their rows carry
    /// accepted = false.
    pub failures: Vec<FailedStep>,
    /// Loads [N·m] whose accepted equilibrium is unstable under a constant moment (the
    /// tangent stiffness has a negative eigenvalue): only angle control can hold these.
    pub unstable_nm: Vec<f64>,
    /// Jumps of the followed equilibrium (moment control), in the order met from neutral.
    pub snap_throughs: Vec<SnapThrough>,
    /// Loads [N·m] at which the census (`census_deg`) found other equilibria besides the
    /// followed one.
    #[serde(default)]
    pub several_equilibria_nm: Vec<f64>,
    /// Dorsiflexion range \[deg\] at the most negative load, as a positive number.
    pub dorsiflexion_deg: Option<f64>,
    /// Plantarflexion range \[deg\] at the most positive load.
    pub plantarflexion_deg: Option<f64>,
    /// Dorsiflexion plus plantarflexion range \[deg\].
    pub total_range_deg: Option<f64>,
    /// Peak contact force over the sweep \[N\].
    pub peak_contact_force_n: f64,
    /// Load at which it occurs \[N·m\].
    pub peak_contact_force_at_nm: f64,
    /// Peak contact force over the dorsiflexion loads \[N\].
    pub peak_contact_force_dorsi_n: f64,
    /// Peak contact force over the plantarflexion loads \[N\].
    pub peak_contact_force_plantar_n: f64,
    /// Per ligament, in atlas order.
    pub ligaments: Vec<LigamentSummary>,
    /// Label of the calibration used (`base` or this simulation's own).
    pub calibration: String,
    /// Mean peak 3D force under the calibration's displacements \[N\] (the paper's 374.92 N).
    pub mean_peak_force_3d_n: f64,
    /// Mean Newton iterations per load, sub-steps included.
    pub mean_iterations_per_load: f64,
}

/// The layout of summary.json.
pub const LAYOUT: Layout = Layout { name: "summary", version: 1 };

/// summary.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Summary {
    /// Its layout ([`LAYOUT`]) and the talus that wrote it.
    #[serde(flatten)]
    pub stamp: Stamp,
    /// The experiment's name.
    pub experiment: String,
    /// The ligament law.
    pub law: String,
    /// The atlas file.
    pub atlas: String,
    /// One per simulation.
    pub simulations: Vec<SimulationSummary>,
    /// The atlas against the bundled anatomical priors.
    #[serde(default)]
    pub plausibility: Option<super::plausibility::Plausibility>,
}

impl SimulationSummary {
    /// The first and last prescribed value, in the prescribed unit (N·m or deg).
    pub fn prescribed_range(&self) -> (Control, f64, f64) {
        let (a, b) = match self.control {
            Control::Moment => (self.from_nm, self.to_nm),
            Control::Force => (self.from_n, self.to_n),
            Control::Angle => (self.from_deg, self.to_deg),
        };
        (self.control, a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN))
    }
}

/// The peaks of the summed contact force over the accepted steps of a sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ContactPeaks {
    /// Over the sweep \[N\].
    pub peak_n: f64,
    /// Load at which it occurs \[N·m\].
    pub at_nm: f64,
    /// Over the dorsiflexion loads (M < 0) \[N\].
    pub dorsi_n: f64,
    /// Over the plantarflexion loads (M > 0) \[N\].
    pub plantar_n: f64,
}

/// The accepted steps of a sweep, read through its view: what its peaks and means are read
/// from, one element at a time, and once however many of them a summary reads. A step's key
/// is the load it stands at: its prescribed value, or under angle control the moment that
/// holds it.
pub(crate) struct AcceptedSteps<'a> {
    view: &'a dyn SweepView,
    steps: Vec<(usize, f64)>,
    ligaments: Vec<OnceCell<LigamentSummary>>,
    contact: OnceCell<ContactPeaks>,
}

impl<'a> AcceptedSteps<'a> {
    /// The accepted steps of a sweep, in sweep order.
    pub fn of(view: &'a dyn SweepView) -> AcceptedSteps<'a> {
        let key = |k: usize| match view.control() {
            Control::Angle => view.read(k, Quantity::Moment).unwrap_or(f64::NAN),
            _ => view.prescribed(k),
        };
        let steps = (0..view.len()).filter(|&k| view.accepted(k)).map(|k| (k, key(k))).collect();
        let ligaments = view.ligaments().iter().map(|_| OnceCell::new()).collect();
        AcceptedSteps { view, steps, ligaments, contact: OnceCell::new() }
    }

    /// A quantity at every accepted step, with the step's key.
    fn column(&self, q: Quantity) -> Vec<(f64, f64)> {
        self.steps.iter().map(|&(k, at)| (self.view.read(k, q).unwrap_or(f64::NAN), at)).collect()
    }

    /// The largest value (the first of equals) and its key; (0, NaN) without a step.
    fn argmax(values: &[(f64, f64)]) -> (f64, f64) {
        values.iter().fold((0.0, f64::NAN), |best, &(v, at)| if v > best.0 || best.1.is_nan() { (v, at) } else { best })
    }

    /// The largest of `values` over the loads on one side of neutral (plantarflexion, or
    /// dorsiflexion), 0 without any.
    fn side_peak(values: &[(f64, f64)], plantar: bool) -> f64 {
        values.iter().filter(|(_, at)| (*at > 0.0) == plantar && *at != 0.0).map(|(v, _)| *v).fold(0.0, f64::max)
    }

    /// Ligament `i`'s peaks (force overall and on each side, strain) and mean |strain|.
    pub fn ligament(&self, i: usize) -> &LigamentSummary {
        self.ligaments[i].get_or_init(|| {
            let (forces, strains) = (self.column(Quantity::Force(i)), self.column(Quantity::Strain(i)));
            let (peak_force_n, peak_force_at_nm) = Self::argmax(&forces);
            LigamentSummary {
                name: self.view.ligaments()[i].to_string(),
                peak_force_n,
                peak_force_at_nm,
                peak_force_dorsi_n: Self::side_peak(&forces, false),
                peak_force_plantar_n: Self::side_peak(&forces, true),
                peak_strain: strains.iter().map(|s| s.0).fold(f64::NEG_INFINITY, f64::max),
                mean_abs_strain: strains.iter().map(|e| e.0.abs()).sum::<f64>() / strains.len().max(1) as f64,
            }
        })
    }

    /// The peaks of the summed contact force of all pairs.
    pub fn contact(&self) -> ContactPeaks {
        *self.contact.get_or_init(|| {
            let forces = self.column(Quantity::ContactTotal);
            let (peak_n, at_nm) = Self::argmax(&forces);
            ContactPeaks {
                peak_n,
                at_nm,
                dorsi_n: Self::side_peak(&forces, false),
                plantar_n: Self::side_peak(&forces, true),
            }
        })
    }
}

/// The ranges of a sweep \[deg\]: dorsiflexion at its most negative prescribed step (as a
/// positive number) and plantarflexion at its most positive one, each where that step was
/// accepted and lies on its side of neutral.
pub fn ranges(sweep: &Sweep) -> (Option<f64>, Option<f64>) {
    let angle = |plantar| sweep.end_step(plantar).map(|p| paper_angle_deg(p.q[0]));
    (angle(false).map(|t| -t), angle(true))
}

/// The steps of a sweep not accepted, with their reasons.
pub(crate) fn failed_steps(view: &dyn SweepView) -> Vec<FailedStep> {
    super::view::failures(view).into_iter().map(|f| FailedStep { at: f.prescribed, reason: f.reason }).collect()
}

/// The summary of one simulation, from its accepted steps only.
pub(crate) fn summarize(sim: &SimulationResult, result: &ExperimentResult) -> SimulationSummary {
    let sweep = &sim.sweep;
    let accepted: Vec<_> = sweep.points.iter().filter(|p| p.accepted).collect();
    let steps = AcceptedSteps::of(sim);
    let view: &dyn SweepView = sim;
    let (first, last) = (sweep.points.first(), sweep.points.last());
    // Prescribed values are known whether or not their step was accepted; results only if it was.
    let angle = |p: Option<&SweepPoint>| match sweep.control {
        Control::Angle => p.map(|p| p.prescribed),
        _ => p.filter(|p| p.accepted).map(|p| paper_angle_deg(p.q[0])),
    };
    let moment = |p: Option<&SweepPoint>| match sweep.control {
        Control::Moment | Control::Force => p.map(|p| p.m_ext_nm),
        Control::Angle => p.filter(|p| p.accepted).map(|p| p.m_ext_nm),
    };
    let (dorsiflexion_deg, plantarflexion_deg) = ranges(sweep);
    let ligaments = (0..sim.model.cables.len()).map(|i| steps.ligament(i).clone()).collect();
    let force = |p: Option<&SweepPoint>| match sweep.control {
        Control::Force => p.map(|p| p.prescribed),
        _ => None,
    };
    let contact = steps.contact();
    let calibration = &result.calibrations[sim.calibration];
    let points = sim.sweep.points.len().max(1) as f64;
    SimulationSummary {
        name: sim.spec.name.clone(),
        description: sim.spec.description.clone(),
        control: sweep.control,
        from_nm: moment(first),
        to_nm: moment(last),
        from_n: force(first),
        to_n: force(last),
        from_deg: angle(first),
        to_deg: angle(last),
        steps: sim.spec.steps,
        accepted_steps: accepted.len(),
        failures: failed_steps(view),
        // Unstable under a constant moment, whatever holds the joint (angle control holds these).
        unstable_nm: accepted
            .iter()
            .filter(|p| p.stiffness.zip(p.stability()).is_some_and(|(k, s)| unstable(s.min_eigenvalue, k.norm())))
            .map(|p| p.m_ext_nm)
            .collect(),
        snap_throughs: sweep.snaps.clone(),
        several_equilibria_nm: sweep
            .points
            .iter()
            .filter(|p| p.equilibria.is_some_and(|n| n > 1))
            .map(|p| p.prescribed)
            .collect(),
        dorsiflexion_deg,
        plantarflexion_deg,
        total_range_deg: dorsiflexion_deg.zip(plantarflexion_deg).map(|(d, p)| d + p),
        peak_contact_force_n: contact.peak_n,
        peak_contact_force_at_nm: contact.at_nm,
        peak_contact_force_dorsi_n: contact.dorsi_n,
        peak_contact_force_plantar_n: contact.plantar_n,
        ligaments,
        calibration: calibration.label.clone(),
        mean_peak_force_3d_n: calibration.calibration.targets.mean_peak_force_3d(),
        mean_iterations_per_load: sim.sweep.points.iter().map(|p| p.iterations as f64).sum::<f64>() / points,
    }
}

/// The summary of a whole experiment.
pub fn summary(experiment: &Experiment, result: &ExperimentResult) -> Summary {
    Summary {
        stamp: LAYOUT.stamp(),
        experiment: experiment.file.name.clone(),
        law: experiment.file.law.name().to_string(),
        atlas: experiment.atlas_path.display().to_string(),
        simulations: result.simulations.iter().map(|s| summarize(s, result)).collect(),
        plausibility: Some(super::plausibility::plausibility(
            crate::geometry::priors::Priors::bundled(),
            &experiment.atlas,
            result,
        )),
    }
}
