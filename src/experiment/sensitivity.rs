//! Exact sensitivities of a run's named outputs to atlas parameters: dual numbers seeded on the
//! parameters flow through the 3D targets (Section 2.3), through each ligament's fit by the
//! implicit function theorem on its optimality condition (Eq. 10), through each accepted
//! equilibrium by the same theorem (∂q/∂p = −J⁻¹ ∂R/∂p, Eq. 19), and through the outputs' own
//! formulas; [`WIDTH`] parameters per pass, the passes in parallel. No finite differences.

use std::cell::OnceCell;

use nalgebra::{DMatrix, RowDVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::output::{AtQuantity, Output};
use super::{Experiment, ExperimentResult};
use crate::calibration::sensitivity::fit_tangent;
use crate::error::{Error, Result};
use crate::geometry::parameter::ParameterPath;
use crate::model::tangent::{AtlasOf, LigamentOf};
use crate::solver::dual::{Dual, Real, MAX_PARAMS};
use crate::statics::model::ModelState;
use crate::statics::sensitivity::{step_tangent, NumberTangents, StepTangent, Tangent, NUMBERS};
use crate::statics::sweep::Control;
use crate::targets::target_point_of;

/// How the derivatives of outputs by parameters are computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum DerivativeMethod {
    /// [`output_jacobian`]: exact, one run and one pass per [`WIDTH`] parameters.
    #[default]
    Exact,
    /// Forward differences of whole runs, one run per parameter.
    FiniteDifferences,
}

/// Parameters carried per pass.
pub const WIDTH: usize = MAX_PARAMS;

type D = Dual<WIDTH>;

/// One calibrated atlas's derivatives by every parameter: of each element's numbers (the
/// [`NUMBERS`] × parameters matrices [`step_tangent`] takes), of each ligament's peak 3D force
/// and of its fitted (A, B).
struct CalibrationTangents {
    cables: Vec<NumberTangents>,
    contacts: Vec<NumberTangents>,
    peak_force_3d: Vec<Tangent>,
    fits: Vec<[Tangent; 2]>,
    /// Per ligament, its attachments' six coordinates (TFS x, y, z, then TCS).
    attachments: Vec<[Tangent; 6]>,
}

/// One pass's share of [`CalibrationTangents`] (its chunk of parameters), and of the frontal
/// angles of the experiment's atlas.
struct Pass {
    cables: Vec<Vec<[D; NUMBERS]>>,
    contacts: Vec<Vec<[D; NUMBERS]>>,
    peak_force_3d: Vec<Vec<D>>,
    fits: Vec<Vec<[D; 2]>>,
    attachments: Vec<Vec<[D; 6]>>,
    frontal: Vec<D>,
    length_3d: Vec<D>,
}

/// Degrees per radian.
const DEG: f64 = 180.0 / std::f64::consts::PI;

/// The calibrations' stage of one chunk of parameters, in dual numbers: the 3D targets, the
/// fits by the implicit function theorem, the element numbers they make.
fn pass(experiment: &Experiment, result: &ExperimentResult, chunk: &[ParameterPath]) -> Result<Pass> {
    let settings = experiment.calibration_settings();
    let law = settings.law;
    let mut out = Pass {
        cables: vec![],
        contacts: vec![],
        peak_force_3d: vec![],
        fits: vec![],
        attachments: vec![],
        frontal: vec![],
        length_3d: vec![],
    };
    for (i, c) in result.calibrations.iter().enumerate() {
        let sim =
            result.simulations.iter().find(|s| s.calibration == i).map(|s| &s.spec).ok_or_else(|| {
                Error::numerical("sensitivities", format!("no simulation uses calibration {}", c.label))
            })?;
        let atlas = experiment.modified_atlas(sim)?;
        let held: Vec<ParameterPath> =
            sim.modify.iter().filter(|m| m.value.is_some()).map(|m| m.parameter.clone()).collect();
        let numbers = AtlasOf::<D>::seeded(&atlas, chunk, &held)?;
        let (mut cables, mut peaks, mut fits) = (vec![], vec![], vec![]);
        for ((l, spec), fit) in numbers.ligaments.iter().zip(&atlas.ligaments).zip(&c.calibration.fits) {
            let points: Vec<_> = settings.displacements_mm.iter().map(|d| target_point_of(l, law, d)).collect();
            peaks.push(points.iter().map(|p| p.force_3d).fold(D::c(0.0), |m, f| if f.v > m.v { f } else { m }));
            let mut fixed = [None; 2];
            for f in settings.fixed.iter().filter(|f| f.ligament == spec.name) {
                let k = f.parameter.index();
                fixed[k] = Some(f.value.map_or([l.a, l.b][k], D::c));
            }
            let strain: Vec<D> = points.iter().map(|p| p.strain_2d).collect();
            let target: Vec<D> = points.iter().map(|p| p.force_3d_sag).collect();
            let [a, b] = fit_tangent(law, fit, &strain, &target, &vec![1.0; strain.len()], fixed)?;
            let cable = l.cable(law, [a, b]);
            cables.push([cable.tfs[0], cable.tfs[1], cable.tcs[0], cable.tcs[1], cable.slack_length, a, b]);
            fits.push([a, b]);
        }
        let contacts = numbers
            .contacts
            .iter()
            .map(|k| {
                let c = k.contact();
                [c.tfs_center[0], c.tfs_center[1], c.tcs_center[0], c.tcs_center[1], c.r_a, c.r_b, c.stiffness]
            })
            .collect();
        out.cables.push(cables);
        out.contacts.push(contacts);
        out.peak_force_3d.push(peaks);
        out.fits.push(fits);
        out.attachments.push(
            numbers.ligaments.iter().map(|l| [l.tfs[0], l.tfs[1], l.tfs[2], l.tcs[0], l.tcs[1], l.tcs[2]]).collect(),
        );
    }
    let atlas = AtlasOf::<D>::seeded(&experiment.atlas, chunk, &[])?;
    out.frontal =
        atlas.ligaments.iter().map(|l| (l.tcs[1] - l.tfs[1]).abs().atan2((l.tcs[2] - l.tfs[2]).abs()) * DEG).collect();
    out.length_3d = atlas.ligaments.iter().map(|l| l.neutral_length_3d()).collect();
    Ok(out)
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
    let n = parameters.len();
    let chunks: Vec<&[ParameterPath]> = parameters.chunks(WIDTH).collect();
    let passes = chunks.par_iter().map(|chunk| pass(experiment, result, chunk)).collect::<Result<Vec<_>>>()?;
    // Gather the passes' columns into one derivative per parameter.
    let tangent = |v: f64, d: &dyn Fn(&Pass) -> D| -> Tangent {
        let mut row = RowDVector::zeros(n);
        for (c, (chunk, p)) in chunks.iter().zip(&passes).enumerate() {
            let x = d(p);
            for k in 0..chunk.len() {
                row[c * WIDTH + k] = x.d[k];
            }
        }
        Tangent { v, d: row }
    };
    let numbers = |rows: &dyn Fn(&Pass) -> [D; NUMBERS]| -> NumberTangents {
        let mut m = NumberTangents { d: vec![0.0; NUMBERS * n], n };
        for (c, (chunk, p)) in chunks.iter().zip(&passes).enumerate() {
            let x = rows(p);
            for (j, xj) in x.iter().enumerate() {
                for k in 0..chunk.len() {
                    m.d[j * n + c * WIDTH + k] = xj.d[k];
                }
            }
        }
        m
    };
    let first = passes.first();
    let calibrations: Vec<CalibrationTangents> = (0..result.calibrations.len())
        .map(|i| {
            let lig = first.map_or(0, |p| p.cables[i].len());
            let con = first.map_or(0, |p| p.contacts[i].len());
            CalibrationTangents {
                cables: (0..lig).map(|l| numbers(&|p| p.cables[i][l])).collect(),
                contacts: (0..con).map(|k| numbers(&|p| p.contacts[i][k])).collect(),
                peak_force_3d: (0..lig)
                    .map(|l| tangent(first.map_or(0.0, |p| p.peak_force_3d[i][l].v), &|p| p.peak_force_3d[i][l]))
                    .collect(),
                fits: (0..lig)
                    .map(|l| {
                        std::array::from_fn(|k| tangent(first.map_or(0.0, |p| p.fits[i][l][k].v), &|p| p.fits[i][l][k]))
                    })
                    .collect(),
                attachments: (0..lig)
                    .map(|l| {
                        std::array::from_fn(|k| {
                            tangent(first.map_or(0.0, |p| p.attachments[i][l][k].v), &|p| p.attachments[i][l][k])
                        })
                    })
                    .collect(),
            }
        })
        .collect();
    let frontal: Vec<Tangent> = (0..experiment.atlas.ligaments.len())
        .map(|l| tangent(first.map_or(0.0, |p| p.frontal[l].v), &|p| p.frontal[l]))
        .collect();
    let length_3d: Vec<Tangent> = (0..experiment.atlas.ligaments.len())
        .map(|l| tangent(first.map_or(0.0, |p| p.length_3d[l].v), &|p| p.length_3d[l]))
        .collect();
    let run = Run {
        experiment,
        result,
        calibrations: &calibrations,
        frontal: &frontal,
        length_3d: &length_3d,
        base: result.calibrations.iter().position(|c| c.label == "base"),
        steps: result.simulations.iter().map(|s| s.sweep.points.iter().map(|_| OnceCell::new()).collect()).collect(),
        states: result.simulations.iter().map(|_| OnceCell::new()).collect(),
        n,
    };
    let mut jac = DMatrix::zeros(outputs.len(), n);
    for (i, o) in outputs.iter().enumerate() {
        let t = run.value(o).unwrap_or_else(|| {
            Err(Error::numerical(format!("the sensitivity of {o}"), "the run has no value for it"))
        })?;
        jac.set_row(i, &t.d);
    }
    Ok(jac)
}

/// A run with its calibrations' derivatives, and its steps' derivatives as outputs ask for them.
struct Run<'a> {
    experiment: &'a Experiment,
    result: &'a ExperimentResult,
    calibrations: &'a [CalibrationTangents],
    frontal: &'a [Tangent],
    length_3d: &'a [Tangent],
    base: Option<usize>,
    /// Per simulation and step, its derivatives once computed (or why they cannot be).
    steps: Vec<Vec<OnceCell<std::result::Result<StepTangent, String>>>>,
    /// Per simulation, every step's state in f64, once computed (the peaks choose their step
    /// from them).
    states: Vec<OnceCell<Vec<ModelState>>>,
    n: usize,
}

/// What a peak is taken of.
#[derive(Clone, Copy)]
enum Quantity {
    /// The summed contact force.
    Contact,
    /// Cable l's force.
    Force(usize),
    /// Cable l's strain.
    Strain(usize),
}

impl Quantity {
    /// Its value in f64, to choose a peak's step before its derivatives are asked for.
    fn read(self, s: &ModelState) -> f64 {
        match self {
            Quantity::Contact => s.contact_force(),
            Quantity::Force(l) => s.cables[l].force,
            Quantity::Strain(l) => s.cables[l].strain,
        }
    }

    /// Its value with its derivatives at a step.
    fn pick(self, t: &StepTangent) -> Tangent {
        match self {
            Quantity::Contact => t.contact_force.clone(),
            Quantity::Force(l) => t.cables[l].0.clone(),
            Quantity::Strain(l) => t.cables[l].1.clone(),
        }
    }
}

impl Run<'_> {
    /// Every step's state of simulation i in f64.
    fn states(&self, i: usize) -> &[ModelState] {
        let sim = &self.result.simulations[i];
        self.states[i].get_or_init(|| sim.sweep.points.iter().map(|p| sim.model.state(&p.q)).collect())
    }

    fn simulation(&self, name: &str) -> Option<usize> {
        self.result.simulations.iter().position(|s| s.spec.name == name)
    }

    /// The derivatives at step k of simulation i; None if that step was not accepted.
    fn step(&self, i: usize, k: usize) -> Option<Result<&StepTangent>> {
        let sim = &self.result.simulations[i];
        let p = sim.sweep.points.get(k).filter(|p| p.accepted)?;
        if sim.sweep.control == Control::Angle {
            return Some(Err(Error::numerical(
                format!("the sensitivities of simulation {}", sim.spec.name),
                "exact sensitivities cover moment control only",
            )));
        }
        let c = &self.calibrations[sim.calibration];
        let t = self.steps[i][k].get_or_init(|| {
            step_tangent(&sim.model, &p.q, p.m_ext_nm, &c.cables, &c.contacts).map_err(|e| e.to_string())
        });
        Some(t.as_ref().map_err(|e| Error::numerical(format!("simulation {}", sim.spec.name), e.clone())))
    }

    /// The indices of simulation i's steps, if every one was accepted (peaks and means need them
    /// all, as [`Output::value`] does), with the side a step is on (dorsiflexion: M < 0).
    fn whole(&self, i: usize) -> Option<Vec<usize>> {
        let points = &self.result.simulations[i].sweep.points;
        points.iter().all(|p| p.accepted).then(|| (0..points.len()).collect())
    }

    /// The largest of a quantity over `steps` of simulation i (the first if several) with its
    /// derivatives, or `floor` when none exceeds it.
    fn peak(&self, i: usize, steps: &[usize], floor: Option<f64>, quantity: Quantity) -> Option<Result<Tangent>> {
        let mut best: Option<(Option<usize>, f64)> = floor.map(|f| (None, f));
        for &k in steps {
            let v = quantity.read(&self.states(i)[k]);
            if best.is_none_or(|(_, b)| v > b) {
                best = Some((Some(k), v));
            }
        }
        Some(match best? {
            (None, f) => Ok(Tangent::constant(f, self.n)),
            (Some(k), _) => self.step(i, k)?.map(|t| quantity.pick(t)),
        })
    }

    /// One output's value with its derivatives; None where the run lacks it.
    fn value(&self, o: &Output) -> Option<Result<Tangent>> {
        let lig = |name: &str| self.experiment.atlas.ligament_index(name);
        let peak_of = |s: &str, steps: Option<Vec<usize>>, floor: Option<f64>, quantity: Quantity| {
            self.peak(self.simulation(s)?, &steps?, floor, quantity)
        };
        use Quantity::{Contact, Force, Strain};
        let whole = |s: &str| self.whole(self.simulation(s)?);
        let sides = |s: &str, plantar: bool| self.side(self.simulation(s)?, plantar);
        Some(match o {
            Output::Dorsiflexion(s) => self.end(s, false)?,
            Output::Plantarflexion(s) => self.end(s, true)?,
            Output::TotalRange(s) => match (self.end(s, false)?, self.end(s, true)?) {
                (Ok(d), Ok(p)) => Ok(d.add(&p)),
                (Err(e), _) | (_, Err(e)) => Err(e),
            },
            Output::PeakContact(s) => peak_of(s, whole(s), None, Contact)?,
            Output::PeakContactDorsi(s) => peak_of(s, sides(s, false), Some(0.0), Contact)?,
            Output::PeakContactPlantar(s) => peak_of(s, sides(s, true), Some(0.0), Contact)?,
            Output::PeakForce(s, l) => peak_of(s, whole(s), None, Force(lig(l)?))?,
            Output::PeakForceDorsi(s, l) => peak_of(s, sides(s, false), Some(0.0), Force(lig(l)?))?,
            Output::PeakForcePlantar(s, l) => peak_of(s, sides(s, true), Some(0.0), Force(lig(l)?))?,
            Output::PeakStrain(s, l) => peak_of(s, whole(s), None, Strain(lig(l)?))?,
            Output::PeakLigamentForce(s) => self.peak_ligament_force(s)?,
            Output::MeanAbsStrain(s, l) => self.mean_abs_strain(s, lig(l)?)?,
            Output::LengthChangeDorsi(s, l) => self.length_change(s, lig(l)?, false)?,
            Output::LengthChangePlantar(s, l) => self.length_change(s, lig(l)?, true)?,
            Output::MeanPeak3d(s) => {
                let i = self.simulation(s)?;
                let peaks = &self.calibrations[self.result.simulations[i].calibration].peak_force_3d;
                let sum = peaks.iter().fold(Tangent::constant(0.0, self.n), |acc, p| acc.add(p));
                Ok(sum.scale(1.0 / peaks.len() as f64))
            }
            Output::FrontalAngle(l) => Ok(self.frontal[lig(l)?].clone()),
            Output::Length3d(l) => Ok(self.length_3d[lig(l)?].clone()),
            Output::FitA(l) => Ok(self.calibrations[self.base?].fits[lig(l)?][0].clone()),
            Output::FitB(l) => Ok(self.calibrations[self.base?].fits[lig(l)?][1].clone()),
            Output::At(s, q, x) => self.at(o, s, q, *x)?,
        })
    }

    /// The steps of simulation `i` on one side of neutral (plantarflexion or dorsiflexion).
    fn side(&self, i: usize, plantar: bool) -> Option<Vec<usize>> {
        let points = &self.result.simulations[i].sweep.points;
        Some(
            self.whole(i)?
                .into_iter()
                .filter(|&k| (points[k].m_ext_nm > 0.0) == plantar && points[k].m_ext_nm != 0.0)
                .collect(),
        )
    }

    /// Dorsiflexion θ° at the first step, plantarflexion −θ° at the last, each on its side.
    fn end(&self, s: &str, last: bool) -> Option<Result<Tangent>> {
        let i = self.simulation(s)?;
        let points = &self.result.simulations[i].sweep.points;
        let k = if last { points.len().checked_sub(1)? } else { 0 };
        let on_its_side = if last { points[k].prescribed > 0.0 } else { points[k].prescribed < 0.0 };
        if !on_its_side {
            return None;
        }
        Some(self.step(i, k)?.map(|t| t.theta.scale(if last { -DEG } else { DEG })))
    }

    /// The peak force of the ligament whose peak is largest (the first if several).
    fn peak_ligament_force(&self, s: &str) -> Option<Result<Tangent>> {
        // The ligament whose peak is largest (the first if several), then its peak.
        let i = self.simulation(s)?;
        let steps = self.whole(i)?;
        let sim = &self.result.simulations[i];
        let states = self.states(i);
        let peak = |l: usize| steps.iter().map(|&k| states[k].cables[l].force).reduce(f64::max).unwrap_or(f64::NAN);
        let best = (0..sim.model.cables.len()).reduce(|a, b| if peak(b) > peak(a) { b } else { a })?;
        self.peak(i, &steps, None, Quantity::Force(best))
    }

    /// The mean of |strain| of ligament `l` over the simulation's steps.
    fn mean_abs_strain(&self, s: &str, l: usize) -> Option<Result<Tangent>> {
        let i = self.simulation(s)?;
        let steps = self.whole(i)?;
        let mut sum = Tangent::constant(0.0, self.n);
        for &k in &steps {
            match self.step(i, k)? {
                Ok(t) => sum = sum.add(&t.cables[l].1.abs()),
                Err(e) => return Some(Err(e)),
            }
        }
        Some(Ok(sum.scale(1.0 / steps.len().max(1) as f64)))
    }

    /// Ligament `l`'s 3D length at an end of simulation `s` over its neutral length, − 1: its
    /// partial derivatives by the six attachment coordinates and the pose (local dual numbers),
    /// chained with theirs by the parameters.
    fn length_change(&self, s: &str, l: usize, plantar: bool) -> Option<Result<Tangent>> {
        let i = self.simulation(s)?;
        let sim = &self.result.simulations[i];
        sim.sweep.end_step(plantar)?;
        let k = if plantar { sim.sweep.points.len() - 1 } else { 0 };
        let t = match self.step(i, k)? {
            Ok(t) => t,
            Err(e) => return Some(Err(e)),
        };
        let z = &self.calibrations[sim.calibration].attachments[l];
        let q = [&t.theta, &t.p[0], &t.p[1]];
        let var = |k: usize, v: f64| Dual::<9>::variable(v, k);
        let ligament = LigamentOf {
            tfs: std::array::from_fn(|j| var(j, z[j].v)),
            tcs: std::array::from_fn(|j| var(3 + j, z[3 + j].v)),
            a: Dual::c(0.0),
            b: Dual::c(0.0),
            reference_strain: Dual::c(0.0),
        };
        let change =
            ligament.length_3d_at(std::array::from_fn(|j| var(6 + j, q[j].v))) / ligament.neutral_length_3d() - 1.0;
        let mut d = RowDVector::zeros(self.n);
        for (j, x) in z.iter().chain(q).enumerate() {
            d += &x.d * change.d[j];
        }
        Some(Ok(Tangent { v: change.v, d }))
    }

    /// A quantity at the moment `x` [N·m] (output `o`), interpolated between the two steps that
    /// bracket it.
    fn at(&self, o: &Output, s: &str, q: &AtQuantity, x: f64) -> Option<Result<Tangent>> {
        if *q == AtQuantity::Moment {
            return Some(Err(Error::numerical(
                format!("the sensitivity of {o}"),
                "the moment at an angle is not covered by exact sensitivities",
            )));
        }
        let lig = |name: &str| self.experiment.atlas.ligament_index(name);
        let i = self.simulation(s)?;
        let points = &self.result.simulations[i].sweep.points;
        let k = points.windows(2).position(|w| {
            let (k0, k1) = (w[0].m_ext_nm, w[1].m_ext_nm);
            k0.min(k1) <= x && x <= k0.max(k1)
        })?;
        let read = |t: &StepTangent| -> Option<Tangent> {
            Some(match q {
                AtQuantity::Theta => t.theta.scale(-DEG),
                AtQuantity::Contact => t.contact_force.clone(),
                AtQuantity::Force(l) => t.cables[lig(l)?].0.clone(),
                AtQuantity::Strain(l) => t.cables[lig(l)?].1.clone(),
                AtQuantity::Moment => return None, // refused above
            })
        };
        let (t0, t1) = match (self.step(i, k)?, self.step(i, k + 1)?) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(e), _) | (_, Err(e)) => return Some(Err(e)),
        };
        let (k0, k1) = (points[k].m_ext_nm, points[k + 1].m_ext_nm);
        let (v0, v1) = (read(t0)?, read(t1)?);
        // v0 + (v1 − v0) w, the weight w fixed by the prescribed moments.
        Some(Ok(if k1 == k0 { v0 } else { v0.add(&v1.add(&v0.scale(-1.0)).scale((x - k0) / (k1 - k0))) }))
    }
}
