//! Exact sensitivities of a run's named outputs to atlas parameters: dual numbers seeded on the
//! parameters flow through the 3D targets (Section 2.3), through each ligament's fit by the
//! implicit function theorem on its optimality condition (Eq. 10), through each accepted
//! equilibrium by the same theorem (∂q/∂p = −J⁻¹ ∂R/∂p: Eq. 19 in the plane, the generalised
//! forces in six degrees of freedom), and through the outputs' own formulas (each family's one
//! definition, read through this module's [`Reader`]); [`WIDTH`] parameters per pass, the
//! passes in parallel. No finite differences.

use std::cell::OnceCell;

use nalgebra::{DMatrix, RowDVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::output::{Missing, Named, Output, Reader};
use super::spatial::SpatialCase;
use super::view::{Quantity, SweepName, SweepView};
use super::{Experiment, ExperimentResult, SimulationResult};
use crate::calibration::sensitivity::fit_tangent;
use crate::error::{Error, Result};
use crate::geometry::parameter::ParameterPath;
use crate::model::contact::hertz_stiffness;
use crate::model::tangent::{AtlasOf, LigamentOf};
use crate::solver::dual::{Dual, Real, MAX_PARAMS};
use crate::solver::tangent::{NumberTangents, Tangent};
use crate::spatial::sensitivity::{spatial_step_tangent, SpatialStepTangent, SpatialTangents};
use crate::statics::model::PlanarLoad;
use crate::statics::sensitivity::{step_tangent, ModelTangents, StepTangent};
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

/// Degrees per radian.
const DEG: f64 = 180.0 / std::f64::consts::PI;

/// One pass's numbers in dual numbers for its chunk of parameters: per calibrated atlas, its
/// elements' numbers (after the fits), peak 3D forces, fits, attachments and the contacts'
/// centroid; per spatial case, its elements' numbers and its force's point; and the frontal
/// angles and 3D lengths of the experiment's atlas.
#[derive(Default)]
struct Pass {
    cables: Vec<Vec<Vec<D>>>,
    contacts: Vec<Vec<Vec<D>>>,
    centroids: Vec<Vec<D>>,
    peak_force_3d: Vec<Vec<D>>,
    fits: Vec<Vec<[D; 2]>>,
    attachments: Vec<Vec<[D; 6]>>,
    spatial_cables: Vec<Vec<Vec<D>>>,
    spatial_contacts: Vec<Vec<Vec<D>>>,
    spatial_points: Vec<Vec<D>>,
    frontal: Vec<D>,
    length_3d: Vec<D>,
}

/// The centroid of the contact pairs' male sphere centres, in dual numbers (the default point
/// of an external force, which moves with them).
fn centroid(numbers: &AtlasOf<D>) -> [D; 3] {
    let n = numbers.contacts.len().max(1) as f64;
    std::array::from_fn(|i| numbers.contacts.iter().fold(D::c(0.0), |s, c| s + c.tcs_center[i] / n))
}

/// The calibrations' and spatial cases' stage of one chunk of parameters, in dual numbers: the
/// 3D targets, the fits by the implicit function theorem, the element numbers they make.
fn pass(experiment: &Experiment, result: &ExperimentResult, chunk: &[ParameterPath]) -> Result<Pass> {
    let settings = experiment.calibration_settings();
    let law = settings.law;
    let mut out = Pass::default();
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
            cables.push(vec![cable.tfs[0], cable.tfs[1], cable.tcs[0], cable.tcs[1], cable.slack_length, a, b]);
            fits.push([a, b]);
        }
        let contacts = numbers
            .contacts
            .iter()
            .map(|k| {
                let c = k.contact();
                vec![c.tfs_center[0], c.tfs_center[1], c.tcs_center[0], c.tcs_center[1], c.r_a, c.r_b, c.stiffness]
            })
            .collect();
        out.cables.push(cables);
        out.contacts.push(contacts);
        out.centroids.push(centroid(&numbers)[..2].to_vec());
        out.peak_force_3d.push(peaks);
        out.fits.push(fits);
        out.attachments.push(
            numbers.ligaments.iter().map(|l| [l.tfs[0], l.tfs[1], l.tfs[2], l.tcs[0], l.tcs[1], l.tcs[2]]).collect(),
        );
    }
    let atlas = AtlasOf::<D>::seeded(&experiment.atlas, chunk, &[])?;
    for case in &result.spatial {
        let ligaments =
            experiment.atlas.ligaments.iter().zip(&atlas.ligaments).filter(|(s, _)| !case.cut.contains(&s.name));
        out.spatial_cables.push(
            ligaments
                .map(|(_, l)| {
                    let mut z: Vec<D> = l.tfs.iter().chain(&l.tcs).copied().collect();
                    z.extend([l.slack_length_3d(), l.a, l.b]);
                    z
                })
                .collect(),
        );
        out.spatial_contacts.push(
            atlas
                .contacts
                .iter()
                .map(|k| {
                    let mut z: Vec<D> = k.tfs_center.iter().chain(&k.tcs_center).copied().collect();
                    z.extend([k.tcs_radius - k.tfs_radius, hertz_stiffness(k.e, k.nu, k.tfs_radius, k.tcs_radius)]);
                    z
                })
                .collect(),
        );
        let point = if case.load.point_at_contacts { centroid(&atlas) } else { case.load.point_mm.map(D::c) };
        out.spatial_points.push(point.to_vec());
    }
    out.frontal =
        atlas.ligaments.iter().map(|l| (l.tcs[1] - l.tfs[1]).abs().atan2((l.tcs[2] - l.tfs[2]).abs()) * DEG).collect();
    out.length_3d = atlas.ligaments.iter().map(|l| l.neutral_length_3d()).collect();
    Ok(out)
}

/// The passes' columns, gathered into one derivative per parameter.
struct Gathered<'a> {
    chunks: Vec<&'a [ParameterPath]>,
    passes: Vec<Pass>,
    n: usize,
}

impl Gathered<'_> {
    fn tangent(&self, d: impl Fn(&Pass) -> D) -> Tangent {
        let mut row = RowDVector::zeros(self.n);
        let mut v = 0.0;
        for (c, (chunk, p)) in self.chunks.iter().zip(&self.passes).enumerate() {
            let x = d(p);
            v = x.v;
            for k in 0..chunk.len() {
                row[c * WIDTH + k] = x.d[k];
            }
        }
        Tangent { v, d: row }
    }

    fn numbers(&self, rows: impl Fn(&Pass) -> &[D]) -> NumberTangents {
        let count = self.passes.first().map_or(0, |p| rows(p).len());
        let mut m = NumberTangents { d: vec![0.0; count * self.n], n: self.n };
        for (c, (chunk, p)) in self.chunks.iter().zip(&self.passes).enumerate() {
            for (j, xj) in rows(p).iter().enumerate() {
                for k in 0..chunk.len() {
                    m.d[j * self.n + c * WIDTH + k] = xj.d[k];
                }
            }
        }
        m
    }
}

/// One calibrated atlas's derivatives by every parameter.
struct CalibrationTangents {
    cables: Vec<NumberTangents>,
    contacts: Vec<NumberTangents>,
    centroid: NumberTangents,
    peak_force_3d: Vec<Tangent>,
    fits: Vec<[Tangent; 2]>,
    /// Per ligament, its attachments' six coordinates (TFS x, y, z, then TCS).
    attachments: Vec<[Tangent; 6]>,
}

/// One spatial case's element numbers' derivatives.
struct CaseTangents {
    cables: Vec<NumberTangents>,
    contacts: Vec<NumberTangents>,
    point: NumberTangents,
}

/// The derivatives of `outputs` (rows) by `parameters` (columns) of the run `result` of
/// `experiment`, exactly: the derivative of a peak is that of its step, of a range that of its
/// end. Err for what the method does not cover (angle control, `moment_nm_at`, tied fits), for
/// an output whose value the run lacks (a step not accepted or unstable), and where a Jacobian
/// is singular.
pub fn output_jacobian(
    experiment: &Experiment,
    result: &ExperimentResult,
    parameters: &[ParameterPath],
    outputs: &[Output],
) -> Result<DMatrix<f64>> {
    let n = parameters.len();
    let chunks: Vec<&[ParameterPath]> = parameters.chunks(WIDTH).collect();
    let passes = chunks.par_iter().map(|chunk| pass(experiment, result, chunk)).collect::<Result<Vec<_>>>()?;
    let g = Gathered { chunks, passes, n };
    let first = g.passes.first();
    let count = |f: &dyn Fn(&Pass) -> usize| first.map_or(0, f);
    let calibrations: Vec<CalibrationTangents> = (0..result.calibrations.len())
        .map(|i| CalibrationTangents {
            cables: (0..count(&|p| p.cables[i].len())).map(|l| g.numbers(|p| &p.cables[i][l])).collect(),
            contacts: (0..count(&|p| p.contacts[i].len())).map(|k| g.numbers(|p| &p.contacts[i][k])).collect(),
            centroid: g.numbers(|p| &p.centroids[i]),
            peak_force_3d: (0..count(&|p| p.peak_force_3d[i].len()))
                .map(|l| g.tangent(|p| p.peak_force_3d[i][l]))
                .collect(),
            fits: (0..count(&|p| p.fits[i].len()))
                .map(|l| std::array::from_fn(|k| g.tangent(|p| p.fits[i][l][k])))
                .collect(),
            attachments: (0..count(&|p| p.attachments[i].len()))
                .map(|l| std::array::from_fn(|k| g.tangent(|p| p.attachments[i][l][k])))
                .collect(),
        })
        .collect();
    let cases: Vec<CaseTangents> = (0..result.spatial.len())
        .map(|i| CaseTangents {
            cables: (0..count(&|p| p.spatial_cables[i].len()))
                .map(|l| g.numbers(|p| &p.spatial_cables[i][l]))
                .collect(),
            contacts: (0..count(&|p| p.spatial_contacts[i].len()))
                .map(|k| g.numbers(|p| &p.spatial_contacts[i][k]))
                .collect(),
            point: g.numbers(|p| &p.spatial_points[i]),
        })
        .collect();
    let ligaments = experiment.atlas.ligaments.len();
    let run = Run {
        experiment,
        result,
        calibrations,
        cases,
        frontal: (0..ligaments).map(|l| g.tangent(|p| p.frontal[l])).collect(),
        length_3d: (0..ligaments).map(|l| g.tangent(|p| p.length_3d[l])).collect(),
        planar_steps: result
            .simulations
            .iter()
            .map(|s| s.sweep.points.iter().map(|_| OnceCell::new()).collect())
            .collect(),
        spatial_steps: result
            .spatial
            .iter()
            .map(|c| c.sweep.points.iter().map(|_| OnceCell::new()).collect())
            .collect(),
        n,
    };
    let mut jac = DMatrix::zeros(outputs.len(), n);
    for (i, o) in outputs.iter().enumerate() {
        let t = o.tangent(&run).map_err(|why| Error::numerical(format!("the sensitivity of {o}"), why.to_string()))?;
        jac.set_row(i, &t.d);
    }
    Ok(jac)
}

/// A run with its calibrations' and spatial cases' derivatives, and its steps' derivatives as
/// outputs ask for them: the derivative [`Reader`].
struct Run<'a> {
    experiment: &'a Experiment,
    result: &'a ExperimentResult,
    calibrations: Vec<CalibrationTangents>,
    cases: Vec<CaseTangents>,
    frontal: Vec<Tangent>,
    length_3d: Vec<Tangent>,
    /// Per simulation and step, its derivatives once computed (or why they cannot be).
    planar_steps: Vec<Vec<OnceCell<std::result::Result<StepTangent, String>>>>,
    /// Per spatial case and step, likewise.
    spatial_steps: Vec<Vec<OnceCell<std::result::Result<SpatialStepTangent, String>>>>,
    n: usize,
}

impl Run<'_> {
    fn simulation(&self, name: &SweepName) -> Option<(usize, &SimulationResult)> {
        let SweepName::Planar(n) = name else { return None };
        self.result.simulations.iter().enumerate().find(|(_, s)| s.spec.name == *n)
    }

    fn case(&self, name: &SweepName) -> Option<(usize, &SpatialCase)> {
        let SweepName::Spatial(n) = name else { return None };
        self.result.spatial.iter().enumerate().find(|(_, c)| c.name == *n)
    }

    /// The derivatives at step k of simulation i.
    fn planar_step(&self, i: usize, sim: &SimulationResult, k: usize) -> Result<&StepTangent, Missing> {
        if sim.sweep.control == Control::Angle {
            return Err(Missing::Uncovered(format!("{}: exact sensitivities cover load control only", sim.spec.name)));
        }
        let p = sim.sweep.points.get(k).filter(|p| p.accepted).ok_or_else(|| not_accepted(&sim.spec.name, k))?;
        let c = &self.calibrations[sim.calibration];
        let constant = NumberTangents { d: vec![0.0; 2 * self.n], n: self.n };
        let point = if sim.load.point_at_contacts { &c.centroid } else { &constant };
        let external =
            PlanarLoad { moment_nm: p.m_ext_nm, force_n: p.force_n, point_mm: sim.load.planar().base.point_mm };
        let t = self.planar_steps[i][k].get_or_init(|| {
            let numbers = ModelTangents { cables: &c.cables, contacts: &c.contacts, point };
            step_tangent(&sim.model, &p.q, &external, numbers).map_err(|e| e.to_string())
        });
        t.as_ref().map_err(|e| Missing::Uncovered(format!("simulation {}: {e}", sim.spec.name)))
    }

    /// The derivatives at step k of spatial case i.
    fn spatial_step(&self, i: usize, case: &SpatialCase, k: usize) -> Result<&SpatialStepTangent, Missing> {
        let p = case.sweep.points.get(k).filter(|p| p.accepted).ok_or_else(|| not_accepted(&case.name, k))?;
        let z = &self.cases[i];
        let t = self.spatial_steps[i][k].get_or_init(|| {
            let numbers = SpatialTangents { cables: &z.cables, contacts: &z.contacts, point: &z.point };
            let load = case.sweep.loading.load(p.prescribed);
            spatial_step_tangent(&case.model, &p.x, &load, &case.sweep.loading.held, numbers).map_err(|e| e.to_string())
        });
        t.as_ref().map_err(|e| Missing::Uncovered(format!("spatial case {}: {e}", case.name)))
    }
}

fn not_accepted(sweep: &str, k: usize) -> Missing {
    Missing::Steps(format!("{sweep}: step {k} was not accepted"))
}

impl Reader for Run<'_> {
    fn n(&self) -> usize {
        self.n
    }

    fn view(&self, sweep: &SweepName) -> Option<&dyn SweepView> {
        self.result.sweep(sweep)
    }

    fn step(&self, sweep: &SweepName, k: usize, q: Quantity) -> Result<Tangent, Missing> {
        let constant = |v: f64| Tangent::constant(v, self.n);
        if let Some((i, sim)) = self.simulation(sweep) {
            let t = self.planar_step(i, sim, k)?;
            return Ok(match q {
                Quantity::Angle(0) => t.theta.scale(-DEG),
                Quantity::Angle(_) | Quantity::Translation(2) => constant(0.0),
                Quantity::Translation(i) => t.p[i].clone(),
                Quantity::Moment => {
                    return Err(Missing::Uncovered("the moment at an angle has no exact derivative".into()))
                }
                _ => element(q, sweep, &t.cables, &t.contacts, &t.contact_force)?,
            });
        }
        let (i, case) = self.case(sweep).ok_or_else(|| Missing::Absent(format!("the run has no sweep {sweep}")))?;
        let t = self.spatial_step(i, case, k)?;
        let mirror = if case.left { -DEG } else { DEG };
        Ok(match q {
            Quantity::Angle(0) => t.x[0].scale(-DEG),
            Quantity::Angle(a) if a < 3 => t.x[a].scale(mirror),
            Quantity::Translation(a) if a < 3 => t.x[3 + a].clone(),
            Quantity::Moment => {
                return Err(Missing::Uncovered(format!("the moment of {sweep} has no exact derivative")))
            }
            _ => element(q, sweep, &t.cables, &t.contacts, &t.contact_total)?,
        })
    }

    fn named(&self, what: Named) -> Result<Tangent, Missing> {
        let ligament = |name: &str| {
            self.experiment
                .atlas
                .ligament_index(name)
                .ok_or_else(|| Missing::Absent(format!("the atlas has no ligament {name}")))
        };
        match what {
            Named::MeanPeak3d(sweep) => {
                let (_, sim) =
                    self.simulation(sweep).ok_or_else(|| Missing::Absent(format!("no simulation {sweep}")))?;
                let peaks = &self.calibrations[sim.calibration].peak_force_3d;
                let sum = peaks.iter().fold(Tangent::constant(0.0, self.n), |acc, p| acc.add(p));
                Ok(sum.scale(1.0 / peaks.len() as f64))
            }
            Named::Fit(l, p) => {
                let base = self.result.calibrations.iter().position(|c| c.label == "base");
                let base = base.ok_or_else(|| Missing::Absent("the run has no base calibration".into()))?;
                Ok(self.calibrations[base].fits[ligament(l)?][p].clone())
            }
            Named::FrontalAngle(l) => Ok(self.frontal[ligament(l)?].clone()),
            Named::Length3d(l) => Ok(self.length_3d[ligament(l)?].clone()),
            Named::LengthChange(sweep, k, l) => {
                let (i, sim) =
                    self.simulation(sweep).ok_or_else(|| Missing::Absent(format!("no simulation {sweep}")))?;
                let t = self.planar_step(i, sim, k)?;
                Ok(length_change(&self.calibrations[sim.calibration].attachments[ligament(l)?], t, self.n))
            }
        }
    }
}

/// An element's quantity at a step of either model: a cable's force, strain or length, a contact
/// pair's force or penetration, or the pairs' summed force.
fn element(
    q: Quantity,
    sweep: &SweepName,
    cables: &[[Tangent; 3]],
    contacts: &[[Tangent; 2]],
    total: &Tangent,
) -> Result<Tangent, Missing> {
    let absent = |what: &str, k: usize| Missing::Absent(format!("{sweep} has no {what} {k}"));
    Ok(match q {
        Quantity::Force(l) => cables.get(l).ok_or_else(|| absent("ligament", l))?[0].clone(),
        Quantity::Strain(l) => cables.get(l).ok_or_else(|| absent("ligament", l))?[1].clone(),
        Quantity::Length(l) => cables.get(l).ok_or_else(|| absent("ligament", l))?[2].clone(),
        Quantity::ContactForce(c) => contacts.get(c).ok_or_else(|| absent("contact pair", c))?[0].clone(),
        Quantity::Penetration(c) => contacts.get(c).ok_or_else(|| absent("contact pair", c))?[1].clone(),
        Quantity::ContactTotal => total.clone(),
        _ => return Err(Missing::Uncovered(format!("{q:?} of {sweep} is not an element's"))),
    })
}

/// A ligament's 3D length at a step over its neutral length, − 1: its partial derivatives by
/// the six attachment coordinates and the pose (local dual numbers), chained with theirs by
/// the parameters.
fn length_change(z: &[Tangent; 6], t: &StepTangent, n: usize) -> Tangent {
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
    let mut d = RowDVector::zeros(n);
    for (j, x) in z.iter().chain(q).enumerate() {
        d += &x.d * change.d[j];
    }
    Tangent { v: change.v, d }
}
