//! Exact sensitivities of a run's named outputs to atlas parameters: dual numbers seeded on the
//! parameters flow through the 3D targets (Section 2.3), through each ligament's fit by the
//! implicit function theorem on its optimality condition (Eq. 10), through each accepted
//! equilibrium by the same theorem (∂q/∂p = −J⁻¹ ∂R/∂p, Eq. 19), and through the outputs' own
//! formulas; [`WIDTH`] parameters per pass, the passes in parallel. No finite differences.

use nalgebra::DMatrix;
use rayon::prelude::*;

use super::output::{AtQuantity, Output};
use super::{Experiment, ExperimentResult};
use crate::calibration::sensitivity::fit_tangent;
use crate::error::{Error, Result};
use crate::geometry::parameter::ParameterPath;
use crate::model::tangent::AtlasOf;
use crate::solver::dual::{Dual, Real, MAX_PARAMS};
use crate::statics::sensitivity::{ModelStateOf, PlanarModelOf};
use crate::statics::sweep::Control;
use crate::targets::target_point_of;

/// Parameters carried per pass.
pub const WIDTH: usize = MAX_PARAMS;

type D = Dual<WIDTH>;

/// One calibrated atlas as dual numbers: its targets' peak 3D forces and its fitted (A, B).
struct CalibrationOf {
    atlas: AtlasOf<D>,
    /// Per ligament, the peak over the displacements of its 3D force.
    peak_force_3d: Vec<D>,
    /// Per ligament, the fitted planar [A, B].
    fits: Vec<[D; 2]>,
}

/// One accepted step of a sweep as dual numbers.
struct StepOf {
    m_ext_nm: f64,
    theta: D,
    state: ModelStateOf<D>,
}

/// The derivatives of `outputs` (rows) by `parameters` (columns) of the run `result` of
/// `experiment`, exactly: the derivative of a peak is that of its step, of a range that of its
/// end. Err for what the method does not cover (angle control, `moment_nm_at`, tied fits), for
/// an output whose value the run lacks (a step not accepted), and where a Jacobian is singular.
pub fn output_jacobian(
    experiment: &Experiment,
    result: &ExperimentResult,
    parameters: &[ParameterPath],
    outputs: &[Output],
) -> Result<DMatrix<f64>> {
    let chunks: Vec<&[ParameterPath]> = parameters.chunks(WIDTH).collect();
    let columns =
        chunks.par_iter().map(|chunk| pass(experiment, result, chunk, outputs)).collect::<Result<Vec<_>>>()?;
    let mut jac = DMatrix::zeros(outputs.len(), parameters.len());
    for (c, (chunk, values)) in chunks.iter().zip(columns).enumerate() {
        for (i, v) in values.iter().enumerate() {
            for k in 0..chunk.len() {
                jac[(i, c * WIDTH + k)] = v.d[k];
            }
        }
    }
    Ok(jac)
}

/// Every output as a dual number seeded on one chunk of parameters.
fn pass(
    experiment: &Experiment,
    result: &ExperimentResult,
    chunk: &[ParameterPath],
    outputs: &[Output],
) -> Result<Vec<D>> {
    let settings = experiment.calibration_settings();
    let law = settings.law;
    let calibrations = result
        .calibrations
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let sim = result.simulations.iter().find(|s| s.calibration == i).map(|s| &s.spec).ok_or_else(|| {
                Error::numerical("sensitivities", format!("no simulation uses calibration {}", c.label))
            })?;
            let atlas = experiment.modified_atlas(sim)?;
            let held: Vec<ParameterPath> =
                sim.modify.iter().filter(|m| m.value.is_some()).map(|m| m.parameter.clone()).collect();
            let numbers = AtlasOf::<D>::seeded(&atlas, chunk, &held)?;
            let mut peak_force_3d = Vec::new();
            let mut fits = Vec::new();
            for ((l, spec), fit) in numbers.ligaments.iter().zip(&atlas.ligaments).zip(&c.calibration.fits) {
                let points: Vec<_> = settings.displacements_mm.iter().map(|d| target_point_of(l, law, d)).collect();
                peak_force_3d
                    .push(points.iter().map(|p| p.force_3d).fold(D::c(0.0), |m, f| if f.v > m.v { f } else { m }));
                let mut fixed = [None; 2];
                for f in settings.fixed.iter().filter(|f| f.ligament == spec.name) {
                    let k = f.parameter.index();
                    fixed[k] = Some(f.value.map_or([l.a, l.b][k], D::c));
                }
                let strain: Vec<D> = points.iter().map(|p| p.strain_2d).collect();
                let target: Vec<D> = points.iter().map(|p| p.force_3d_sag).collect();
                fits.push(fit_tangent(law, fit, &strain, &target, &vec![1.0; strain.len()], fixed)?);
            }
            Ok(CalibrationOf { atlas: numbers, peak_force_3d, fits })
        })
        .collect::<Result<Vec<_>>>()?;
    let sweeps = result
        .simulations
        .iter()
        .map(|s| {
            let needed = outputs.iter().any(|o| o.simulation() == Some(s.spec.name.as_str()));
            if !needed {
                return Ok(Vec::new());
            }
            if s.sweep.control == Control::Angle {
                return Err(Error::numerical(
                    format!("the sensitivities of simulation {}", s.spec.name),
                    "exact sensitivities cover moment control only",
                ));
            }
            let c = &calibrations[s.calibration];
            let model = PlanarModelOf {
                cables: c.atlas.ligaments.iter().zip(&c.fits).map(|(l, p)| l.cable(law, *p)).collect(),
                contacts: c.atlas.contacts.iter().map(|k| k.contact()).collect(),
            };
            s.sweep
                .points
                .iter()
                .map(|p| {
                    if !p.accepted {
                        return Ok(None);
                    }
                    let q = model
                        .pose_tangent(&s.model, &p.q, p.m_ext_nm)
                        .map_err(|e| e.within(format!("simulation {}", s.spec.name)))?;
                    Ok(Some(StepOf { m_ext_nm: p.m_ext_nm, theta: q[0], state: model.state(q) }))
                })
                .collect::<Result<Vec<_>>>()
        })
        .collect::<Result<Vec<_>>>()?;
    let base = result.calibrations.iter().position(|c| c.label == "base");
    let run = Run { experiment, result, sweeps: &sweeps, calibrations: &calibrations, base };
    outputs
        .iter()
        .map(|o| match run.value(o) {
            Some(v) => v,
            None => Err(Error::numerical(format!("the sensitivity of {o}"), "the run has no value for it")),
        })
        .collect()
}

/// The first largest of `values` by value, or `floor` when none exceeds it.
fn peak(values: impl Iterator<Item = D>, floor: Option<f64>) -> Option<D> {
    let mut best: Option<D> = floor.map(D::c);
    for v in values {
        if best.is_none_or(|b| v.v > b.v) {
            best = Some(v);
        }
    }
    best
}

/// Degrees per radian.
const DEG: f64 = 180.0 / std::f64::consts::PI;

/// A run with its calibrations and accepted steps as dual numbers.
struct Run<'a> {
    experiment: &'a Experiment,
    result: &'a ExperimentResult,
    sweeps: &'a [Vec<Option<StepOf>>],
    calibrations: &'a [CalibrationOf],
    base: Option<usize>,
}

impl Run<'_> {
    fn sweep(&self, name: &str) -> Option<(usize, &[Option<StepOf>])> {
        let i = self.result.simulations.iter().position(|s| s.spec.name == name)?;
        Some((i, &self.sweeps[i]))
    }

    /// Every step of a sweep, if every one was accepted (peaks and means need them all, as
    /// [`Output::value`] does).
    fn whole(&self, name: &str) -> Option<Vec<&StepOf>> {
        self.sweep(name)?.1.iter().map(|p| p.as_ref()).collect()
    }

    /// One output's value as a dual number; None where the run lacks it.
    fn value(&self, o: &Output) -> Option<Result<D>> {
        let (result, calibrations, base) = (self.result, self.calibrations, self.base);
        let sweep = |s: &str| self.sweep(s);
        let whole = |s: &str| self.whole(s);
        let lig = |name: &str| self.experiment.atlas.ligament_index(name);
        let side = |steps: &[&StepOf], plantar: bool| -> Vec<usize> {
            (0..steps.len()).filter(|&i| (steps[i].m_ext_nm > 0.0) == plantar && steps[i].m_ext_nm != 0.0).collect()
        };
        let unsupported = |why: &str| Some(Err(Error::numerical(format!("the sensitivity of {o}"), why)));
        let end = |s: &str, last: bool| -> Option<D> {
            let (i, steps) = sweep(s)?;
            let points = &result.simulations[i].sweep.points;
            let (p, step) = if last { (points.last()?, steps.last()?) } else { (points.first()?, steps.first()?) };
            let on_its_side = if last { p.prescribed > 0.0 } else { p.prescribed < 0.0 };
            // Dorsiflexion θ° at the first step; plantarflexion −θ° at the last.
            step.as_ref().filter(|_| on_its_side).map(|t| if last { -t.theta * DEG } else { t.theta * DEG })
        };
        Some(Ok(match o {
            Output::Dorsiflexion(s) => end(s, false)?,
            Output::Plantarflexion(s) => end(s, true)?,
            Output::TotalRange(s) => end(s, false)? + end(s, true)?,
            Output::PeakContact(s) => peak(whole(s)?.iter().map(|t| t.state.contact_force()), None)?,
            Output::PeakContactDorsi(s) | Output::PeakContactPlantar(s) => {
                let steps = whole(s)?;
                let plantar = matches!(o, Output::PeakContactPlantar(_));
                peak(side(&steps, plantar).into_iter().map(|i| steps[i].state.contact_force()), Some(0.0))?
            }
            Output::PeakForce(s, l) => {
                let i = lig(l)?;
                peak(whole(s)?.iter().map(|t| t.state.cables[i].force), None)?
            }
            Output::PeakLigamentForce(s) => {
                let steps = whole(s)?;
                let n = steps.first()?.state.cables.len();
                peak((0..n).filter_map(|i| peak(steps.iter().map(|t| t.state.cables[i].force), None)), None)?
            }
            Output::PeakForceDorsi(s, l) | Output::PeakForcePlantar(s, l) => {
                let (i, steps) = (lig(l)?, whole(s)?);
                let plantar = matches!(o, Output::PeakForcePlantar(..));
                peak(side(&steps, plantar).into_iter().map(|k| steps[k].state.cables[i].force), Some(0.0))?
            }
            Output::PeakStrain(s, l) => {
                let i = lig(l)?;
                peak(whole(s)?.iter().map(|t| t.state.cables[i].strain), None)?
            }
            Output::MeanAbsStrain(s, l) => {
                let (i, steps) = (lig(l)?, whole(s)?);
                let sum = steps.iter().fold(D::c(0.0), |acc, t| acc + t.state.cables[i].strain.abs());
                sum / steps.len().max(1) as f64
            }
            Output::MeanPeak3d(s) => {
                let (i, _) = sweep(s)?;
                let peaks = &calibrations[result.simulations[i].calibration].peak_force_3d;
                peaks.iter().fold(D::c(0.0), |acc, p| acc + *p) / peaks.len() as f64
            }
            Output::FrontalAngle(l) => {
                let spec = &calibrations[base?].atlas.ligaments[lig(l)?];
                let (dy, dz) = (spec.tcs[1] - spec.tfs[1], spec.tcs[2] - spec.tfs[2]);
                dy.abs().atan2(dz.abs()) * DEG
            }
            Output::FitA(l) => calibrations[base?].fits[lig(l)?][0],
            Output::FitB(l) => calibrations[base?].fits[lig(l)?][1],
            Output::At(_, AtQuantity::Moment, _) => return unsupported("the moment at an angle is not covered"),
            Output::At(s, q, x) => {
                let (i, steps) = sweep(s)?;
                let points = &result.simulations[i].sweep.points;
                let k = points.windows(2).position(|w| {
                    let (k0, k1) = (w[0].m_ext_nm, w[1].m_ext_nm);
                    k0.min(k1) <= *x && *x <= k0.max(k1)
                })?;
                let read = |t: &StepOf| -> Option<D> {
                    Some(match q {
                        AtQuantity::Theta => -t.theta * DEG,
                        AtQuantity::Contact => t.state.contact_force(),
                        AtQuantity::Force(l) => t.state.cables[lig(l)?].force,
                        AtQuantity::Strain(l) => t.state.cables[lig(l)?].strain,
                        AtQuantity::Moment => unreachable!("handled above"),
                    })
                };
                let (t0, t1) = (steps[k].as_ref()?, steps[k + 1].as_ref()?);
                let (k0, k1) = (t0.m_ext_nm, t1.m_ext_nm);
                let (v0, v1) = (read(t0)?, read(t1)?);
                if k1 == k0 {
                    v0
                } else {
                    v0 + (v1 - v0) * ((x - k0) / (k1 - k0))
                }
            }
        }))
    }
}
