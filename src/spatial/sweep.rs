//! Spatial sweeps: equilibria along a path of loads (moments about an anatomical axis, or
//! forces such as a drawer's), marching outward from the unloaded joint in both directions,
//! each load reached from its neighbour's equilibrium by load continuation
//! ([`super::equilibrium::SpatialSolver::continue_to`]). The held coordinates (a prescribed
//! plantarflexion, the planar reduction) and a constant force are brought in first, from neutral.

use nalgebra::{Matrix6, Vector3};

use super::equilibrium::{stability, stiffness, Held, SpatialEquilibrium, SpatialFailure, SpatialSolver, Start};
use super::model::{Load, SpatialModel};
use super::pose::{Chart, SpatialPose};
use crate::equilibrium::outward;
use crate::equilibrium::{FailureReason, Method};

/// What a spatial sweep prescribes: at each of its values λ the load `base` + λ · `rate` (a
/// couple and a force at `base`'s point), with the held chart coordinates at their values.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialLoading {
    /// The load at λ = 0 (a constant compression, say); its point is the sweep's.
    pub base: Load,
    /// The load per unit of λ (its point is not read).
    pub rate: Load,
    /// The values λ (N·m of a moment, N of a force).
    pub values: Vec<f64>,
    /// The chart coordinates held, at their values in `held_at`.
    pub held: Held,
    /// The values of the held coordinates.
    pub held_at: Chart,
}

/// The outcome at one value of the sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialPoint {
    /// The value prescribed (λ, in the sweep's unit).
    pub prescribed: f64,
    /// The load applied, with the reaction that holds held coordinates.
    pub load: Load,
    /// Whether the net load fell below the threshold; if not, `x` is only the best point found.
    pub accepted: bool,
    /// The chart coordinates.
    pub x: Chart,
    /// |ΣF| + |ΣM| there.
    pub residual_l1: f64,
    /// The symmetric stiffness that decides stability ([`stiffness`]), for an accepted point.
    pub stiffness: Option<Matrix6<f64>>,
    /// How it was solved.
    pub method: Method,
    /// Why it was not accepted.
    pub reason: Option<FailureReason>,
    /// Newton iterations.
    pub iterations: u32,
    /// Model evaluations.
    pub evaluations: u32,
}

impl SpatialPoint {
    /// The pose, for an accepted point.
    pub fn pose(&self) -> Option<SpatialPose> {
        self.accepted.then(|| SpatialPose::from_chart(&self.x))
    }
}

/// All points of a sweep, in the order of its moments.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialSweep {
    /// What was prescribed.
    pub loading: SpatialLoading,
    /// One per moment.
    pub points: Vec<SpatialPoint>,
}

impl SpatialSweep {
    /// The smallest eigenvalue of a point's stiffness and whether it is positive (stable), for
    /// an accepted point of this sweep (its held coordinates are the loading's).
    pub fn stability(&self, p: &SpatialPoint) -> Option<(f64, bool)> {
        p.stiffness.as_ref().map(|k| stability(k, &self.loading.held))
    }
}

/// Largest change of a joint angle \[rad\] accepted between consecutive equilibria.
const MAX_JUMP_RAD: f64 = 0.5;

impl SpatialLoading {
    /// Moments `values` [N·m] along the unit direction `axis` (TFS components), nothing else.
    pub fn moments(axis: Vector3<f64>, values: Vec<f64>, held: Held, held_at: Chart) -> SpatialLoading {
        SpatialLoading {
            base: Load::default(),
            rate: Load { moment: axis * 1000.0, ..Load::default() },
            values,
            held,
            held_at,
        }
    }

    /// The prescribed load at λ (a zero part of `base` or `rate` is left out of the sum, so that a
    /// moment sweep's load is the rate's multiple exactly, signed zeros included).
    pub fn load(&self, lambda: f64) -> Load {
        let along = |base: Vector3<f64>, rate: Vector3<f64>| match (base == Vector3::zeros(), rate == Vector3::zeros())
        {
            (_, true) => base,
            (true, false) => rate * lambda,
            (false, false) => base + rate * lambda,
        };
        Load {
            moment: along(self.base.moment, self.rate.moment),
            force: along(self.base.force, self.rate.force),
            point: self.base.point,
        }
    }
}

fn point(m: f64, eq: &SpatialEquilibrium, model: &SpatialModel, held: &Held) -> SpatialPoint {
    // At neutral every cable sits at its kink: the stiffness certainly there counts them slack.
    let jacobian: Matrix6<f64> =
        if eq.x == Chart::zeros() { model.generalised(&eq.x, &eq.load, false).1 } else { eq.jacobian };
    SpatialPoint {
        prescribed: m,
        load: eq.load,
        accepted: true,
        x: eq.x,
        residual_l1: eq.residual_l1(),
        stiffness: stiffness(&eq.x, &jacobian, held),
        method: eq.method,
        reason: None,
        iterations: eq.iterations,
        evaluations: eq.evaluations,
    }
}

fn failed(m: f64, load: Load, reason: FailureReason, best: (Chart, f64), cost: (u32, u32)) -> SpatialPoint {
    SpatialPoint {
        prescribed: m,
        load,
        accepted: false,
        x: best.0,
        residual_l1: best.1,
        stiffness: None,
        method: Method::Newton,
        reason: Some(reason),
        iterations: cost.0,
        evaluations: cost.1,
    }
}

/// Whether `eq` continues the branch last at `from`: no joint angle jumps by more than
/// [`MAX_JUMP_RAD`].
fn continues(eq: &SpatialEquilibrium, from: &Chart) -> bool {
    (0..3).all(|i| (eq.x[i] - from[i]).abs() <= MAX_JUMP_RAD)
}

/// Runs a sweep: the held coordinates and the force brought in from neutral, then every moment
/// from zero outward. Every moment gets a point; those not accepted carry their reason.
pub fn spatial_sweep(model: &SpatialModel, loading: &SpatialLoading, solver: &SpatialSolver) -> SpatialSweep {
    let held = &loading.held;
    let zero = Chart::zeros();
    let unloaded = loading.load(0.0);
    let base = solver
        .continue_to(model, held, Start::at(&zero, &Load::default()), (&loading.held_at, &unloaded), continues)
        .or_else(|_| solver.relax(model, &unloaded, held, loading.held_at));
    let [up, down] = outward(&loading.values);
    let mut points: Vec<Option<SpatialPoint>> = vec![None; loading.values.len()];
    for indices in [up, down] {
        let mut last: Option<(f64, SpatialEquilibrium)> = base.ok().map(|eq| (0.0, eq));
        // The branch's equilibrium before the last (its moment and coordinates).
        let mut before: Option<(f64, Chart)> = None;
        for i in indices {
            let m = loading.values[i];
            let target = loading.load(m);
            let Some((m0, eq0)) = &last else {
                let nowhere = (Chart::repeat(f64::NAN), f64::NAN);
                points[i] = Some(failed(m, target, FailureReason::Unreached, nowhere, (0, 0)));
                continue;
            };
            points[i] = Some(match advance(model, loading, solver, (*m0, eq0), before, m) {
                Ok(eq) => {
                    let p = point(m, &eq, model, held);
                    before = Some((*m0, eq0.x));
                    last = Some((m, eq));
                    p
                }
                // The branch goes on from its last equilibrium: a load not reached does not
                // leave the larger ones unreached.
                Err(f) => failed(m, target, f.reason, (f.best_x, f.best_residual_l1), (f.iterations, f.evaluations)),
            });
        }
    }
    SpatialSweep {
        loading: loading.clone(),
        points: points.into_iter().map(|p| p.expect("every moment is visited")).collect(),
    }
}

/// From the branch's last equilibrium (at moment `m0`, with the one `before` it) to moment
/// `m`: load continuation, then the damped motion where it fails. Out of neutral, where every
/// element sits at its kink, Newton's one-sided tangent misleads it (it stalls after ~60
/// evaluations on the bundled atlas): the damped motion starts there at once. The counts
/// include those of a continuation that failed.
fn advance(
    model: &SpatialModel,
    loading: &SpatialLoading,
    solver: &SpatialSolver,
    (m0, eq0): (f64, &SpatialEquilibrium),
    before: Option<(f64, Chart)>,
    m: f64,
) -> std::result::Result<SpatialEquilibrium, SpatialFailure> {
    let (held, target) = (&loading.held, loading.load(m));
    let spent = if eq0.x == Chart::zeros() {
        (0, 0)
    } else {
        let from_load = loading.load(m0);
        let prev_load = before.map(|(m, _)| loading.load(m));
        let start = Start {
            x: &eq0.x,
            load: &from_load,
            jacobian: Some(&eq0.jacobian),
            previous: before.as_ref().zip(prev_load.as_ref()).map(|((_, x), l)| (x, l)),
        };
        match solver.continue_to(model, held, start, (&eq0.x, &target), continues) {
            Ok(eq) => return Ok(eq),
            Err(f) => (f.iterations, f.evaluations),
        }
    };
    match solver.relax(model, &target, held, eq0.x) {
        Ok(eq) => {
            Ok(SpatialEquilibrium { iterations: eq.iterations + spent.0, evaluations: eq.evaluations + spent.1, ..eq })
        }
        Err(f) => Err(SpatialFailure { iterations: f.iterations + spent.0, evaluations: f.evaluations + spent.1, ..f }),
    }
}
