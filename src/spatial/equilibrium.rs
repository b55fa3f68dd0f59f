//! Spatial equilibrium of the TCS (Eq. 19 in six degrees of freedom): damped Newton in the
//! chart on static-size types, with any chart coordinates held (angle control, the planar
//! reduction), and load continuation that halves its step where Newton cannot reach the next
//! load from the last equilibrium (free play, kinks). Acceptance is the paper's: the net load
//! with the holding reaction, |ΣF| + |ΣM| summed over its six components, below 1e-10.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use super::model::{Load, SpatialModel};
use super::pose::{dual_axes, jcs_axes, Chart, SpatialPose, ALPHA, BETA};
use crate::equilibrium::{FailureReason, Method};
use crate::equilibrium::{Newton, NewtonSettings};

/// Which chart coordinates (α, β, γ, tx, ty, tz) are held at their given values.
pub(crate) type Held = [bool; 6];

/// Every coordinate free: moment control in six degrees of freedom.
pub const FREE: Held = [false; 6];

/// The planar reduction: β, γ and tz held at zero, leaving the paper's (θ, px, py).
pub const PLANAR: Held = [false, true, true, false, false, true];

/// Newton stops below this fraction of the tolerance: the net load summed by another route
/// (another rounding, as a reader recomputes it from the outputs) differs by up to ~3e-11 at
/// the bundled atlas's loads. Where no step lowers it further, below the tolerance is accepted.
pub(super) const MARGIN: f64 = 0.5;

/// The rounding of the net load's terms (ε·Σ|term|) counts as reaching the tolerance from this
/// fraction of it on: below, a solve that stops short of 1e-10 is a solver's failure.
const PRECISION_SCALE: f64 = 16.0;

/// A net load within this many roundings of its terms is at double precision's floor.
const PRECISION_REACH: f64 = 16.0;

/// An accepted spatial equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialEquilibrium {
    /// The chart coordinates.
    pub x: Chart,
    /// The load applied, with the reaction that holds the held coordinates.
    pub load: Load,
    /// The net load left on the TCS with that reaction, (F \[N\], M about the TFS origin \[N·mm\]).
    pub residual: Vector6<f64>,
    /// dQ/dx there (for the next step's predictor).
    pub jacobian: Matrix6<f64>,
    /// Newton iterations.
    pub iterations: u32,
    /// Model evaluations.
    pub evaluations: u32,
    /// How it was found.
    pub method: Method,
}

impl SpatialEquilibrium {
    /// The pose.
    pub fn pose(&self) -> SpatialPose {
        SpatialPose::from_chart(&self.x)
    }

    /// |ΣF| + |ΣM| summed over the six components.
    pub fn residual_l1(&self) -> f64 {
        self.residual.abs().sum()
    }
}

/// A solve that did not reach the threshold: its best point (never a result) and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialFailure {
    /// The best chart point found.
    pub best_x: Chart,
    /// |ΣF| + |ΣM| there.
    pub best_residual_l1: f64,
    /// Newton iterations spent.
    pub iterations: u32,
    /// Model evaluations spent.
    pub evaluations: u32,
    /// Why.
    pub reason: FailureReason,
}

/// Damped Newton settings for the spatial statics, built with validating `with_*` methods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialSolver {
    newton: NewtonSettings,
    max_halvings: u32,
}

impl Default for SpatialSolver {
    fn default() -> Self {
        SpatialSolver { newton: NewtonSettings::paper(40), max_halvings: 3 }
    }
}

/// The reaction that holds the held coordinates, from the generalised forces Q there: the
/// force −Q_t on held translations, acting at the TCS origin, and the couple m with
/// Bᵀ·m = −Q_rot on held rotations.
fn reaction(q: &Vector6<f64>, held: &Held, b: &Matrix3<f64>) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let mask = |i: usize| if held[i] { -q[i] } else { 0.0 };
    let rot = Vector3::new(mask(0), mask(1), mask(2));
    let moment = if rot == Vector3::zeros() { rot } else { dual_axes(b)? * rot };
    Some((moment, Vector3::new(mask(3), mask(4), mask(5))))
}

/// The load with the reaction added, as one [`Load`] whose force acts at the load's point: the
/// reaction's force acts at the TCS origin, so its couple is moved to that point, by
/// −(R·point) × F, at the pose `x`.
fn with_reaction(load: &Load, (moment, force): (Vector3<f64>, Vector3<f64>), x: &Chart) -> Load {
    let mut total = Load { moment: load.moment + moment, force: load.force + force, point: load.point };
    if load.point != Vector3::zeros() && force != Vector3::zeros() {
        total.moment -= (SpatialPose::from_chart(x).matrix() * load.point).cross(&force);
    }
    total
}

/// The load with the reaction that holds the held coordinates at x (generalised forces `q`),
/// as the acceptance and the rounding floor read it; None where the chart is singular.
fn total_load(load: &Load, held: &Held, x: &Chart, q: &Vector6<f64>) -> Option<Load> {
    Some(with_reaction(load, reaction(q, held, &jcs_axes(x[ALPHA], x[BETA]))?, x))
}

/// The net load (F, M_O) left with the reaction on: Bᵀ·M_t and F are Q on the free coordinates.
fn residual_with_reaction(q: &Vector6<f64>, held: &Held, x: &Chart, b: &Matrix3<f64>) -> Option<Vector6<f64>> {
    let free = |i: usize| if held[i] { 0.0 } else { q[i] };
    let rot = Vector3::new(free(0), free(1), free(2));
    let m_t = if rot == Vector3::zeros() { rot } else { dual_axes(b)? * rot };
    let f = Vector3::new(free(3), free(4), free(5));
    let m_o = m_t + x.fixed_rows::<3>(3).cross(&f);
    Some(Vector6::new(f.x, f.y, f.z, m_o.x, m_o.y, m_o.z))
}

/// Where a load continuation starts: an equilibrium and its load, with what the predictor may
/// use — its Jacobian, and the branch's equilibrium before it.
#[derive(Clone, Copy, Debug)]
pub struct Start<'a> {
    /// The chart coordinates.
    pub x: &'a Chart,
    /// The load there (without the reaction of held coordinates).
    pub load: &'a Load,
    /// dQ/dx there, for the tangent predictor.
    pub jacobian: Option<&'a Matrix6<f64>>,
    /// The equilibrium before it on the same branch and its load, for the second-order term.
    pub previous: Option<(&'a Chart, &'a Load)>,
}

impl<'a> Start<'a> {
    /// A start with nothing known but the point and its load.
    pub fn at(x: &'a Chart, load: &'a Load) -> Start<'a> {
        Start { x, load, jacobian: None, previous: None }
    }
}

/// The predictor from the equilibrium x (Jacobian `jac`, under `from`) to `target` (x with the
/// held coordinates moved) under `to`: the tangent −J⁻¹·ΔQ on the free coordinates, with ΔQ
/// the change of Q that the load's change (Bᵀ·ΔM, ΔF) and the held coordinates' (J·Δx) make;
/// and, when the branch's previous equilibrium lies on the same line of loads, the curvature
/// through it. A step longer than 0.2 rad or 2 mm (a kink ahead) is not trusted: `target`.
fn predict(
    x: &Chart,
    jac: &Matrix6<f64>,
    held: &Held,
    target: &Chart,
    (from, to): (&Load, &Load),
    previous: Option<(&Chart, &Load)>,
) -> Chart {
    let b = jcs_axes(x[ALPHA], x[BETA]);
    let change = Load { moment: to.moment - from.moment, force: to.force - from.force, point: to.point };
    let m = b.transpose() * change.moment_about_tcs(|| SpatialPose::from_chart(x).matrix());
    let f = change.force;
    let dq = Vector6::new(m.x, m.y, m.z, f.x, f.y, f.z) + jac * (target - x);
    let Some(tangent) = solve_free(jac, &-dq, held) else { return *target };
    if tangent.fixed_rows::<3>(0).amax() > 0.2 || tangent.fixed_rows::<3>(3).amax() > 2.0 {
        return *target;
    }
    let linear = target + tangent;
    let Some((x_prev, l_prev)) = previous else { return linear };
    // The previous load at σ along the step (σ = −1 for equal steps back): kept only on one line.
    let (step, back) = (load_vector(to) - load_vector(from), load_vector(l_prev) - load_vector(from));
    let sigma = back.dot(&step) / step.norm_squared();
    let on_line = (back - step * sigma).norm() <= 1e-9 * back.norm() && sigma < 0.0 && held_unchanged(x, target, held);
    if !on_line {
        return linear;
    }
    let curvature = (x_prev - x - tangent * sigma) / (sigma * sigma);
    if curvature.amax() > 0.5 * tangent.amax().max(1e-12) {
        return linear;
    }
    linear + curvature
}

fn load_vector(l: &Load) -> Vector6<f64> {
    Vector6::new(l.moment.x, l.moment.y, l.moment.z, l.force.x, l.force.y, l.force.z)
}

fn held_unchanged(x: &Chart, target: &Chart, held: &Held) -> bool {
    (0..6).all(|i| !held[i] || x[i] == target[i])
}

/// Solves the Newton system on the free coordinates (held rows and columns as identity).
pub(super) fn solve_free(jac: &Matrix6<f64>, rhs: &Vector6<f64>, held: &Held) -> Option<Vector6<f64>> {
    let mut a = *jac;
    let mut b = *rhs;
    for i in 0..6 {
        if held[i] {
            a.row_mut(i).fill(0.0);
            a.column_mut(i).fill(0.0);
            a[(i, i)] = 1.0;
            b[i] = 0.0;
        }
    }
    let dx = a.lu().solve(&b)?;
    dx.iter().all(|v| v.is_finite()).then_some(dx)
}

fn masked_norm_squared(q: &Vector6<f64>, held: &Held) -> f64 {
    (0..6).filter(|&i| !held[i]).map(|i| q[i] * q[i]).sum()
}

impl Newton for SpatialSolver {
    fn newton_settings(&mut self) -> &mut NewtonSettings {
        &mut self.newton
    }
}

impl SpatialSolver {
    /// The paper's acceptance (1e-10 over the six components).
    pub fn new() -> Self {
        Self::default()
    }

    /// The acceptance threshold.
    pub fn tolerance(&self) -> f64 {
        self.newton.tolerance
    }

    /// Damped Newton under `load` from `x0`, the held coordinates kept at x0's values.
    pub fn newton(
        &self,
        model: &SpatialModel,
        load: &Load,
        held: &Held,
        x0: Chart,
    ) -> std::result::Result<SpatialEquilibrium, SpatialFailure> {
        let mut x = x0;
        let (mut q, mut jac) = model.residual_and_jacobian(&x, load);
        let mut evaluations = 1;
        let mut damping: f64 = 1.0;
        for iteration in 0..=self.newton.max_iterations {
            let (l1, accepted) = self.verdict(model, load, held, &x, &q, self.newton.tolerance * MARGIN);
            let failure = move |reason| SpatialFailure {
                best_x: x,
                best_residual_l1: l1,
                iterations: iteration,
                evaluations,
                reason,
            };
            if let Some((residual, total)) = accepted {
                return Ok(SpatialEquilibrium {
                    x,
                    load: total,
                    residual,
                    jacobian: jac,
                    iterations: iteration,
                    evaluations,
                    method: Method::Newton,
                });
            }
            if !l1.is_finite() {
                return Err(failure(FailureReason::NonFinite));
            }
            if iteration == self.newton.max_iterations {
                let spent = (iteration, evaluations);
                return self.at_the_floor(
                    model,
                    load,
                    held,
                    x,
                    (q, jac),
                    spent,
                    FailureReason::BudgetExhausted,
                    failure,
                );
            }
            let Some(mut dx) = solve_free(&jac, &-q, held) else { return Err(failure(FailureReason::Stalled)) };
            let reach = (dx.fixed_rows::<3>(0).amax() / self.newton.max_step[0])
                .max(dx.fixed_rows::<3>(3).norm() / self.newton.max_step[1]);
            if reach > 1.0 {
                dx /= reach;
            }
            let merit = masked_norm_squared(&q, held);
            let mut alpha = (2.0 * damping).min(1.0);
            loop {
                let trial = x + dx * alpha;
                let (qt, jt) = model.residual_and_jacobian(&trial, load);
                evaluations += 1;
                let mt = masked_norm_squared(&qt, held);
                if mt.is_finite() && mt <= (1.0 - 2e-4 * alpha) * merit {
                    (x, q, jac) = (trial, qt, jt);
                    damping = alpha;
                    break;
                }
                alpha *= 0.5;
                // Below the tolerance already, a step that does not lower the net load is at
                // the rounding floor: no smaller one will.
                if alpha < 1e-10 || l1 < self.newton.tolerance {
                    let spent = (iteration, evaluations);
                    return self.at_the_floor(model, load, held, x, (q, jac), spent, FailureReason::Stalled, failure);
                }
            }
        }
        unreachable!("the loop returns at its last iteration")
    }

    /// The acceptance test at x, where the generalised forces are `q`: |ΣF| + |ΣM| with the
    /// reaction on, and the total load and net load when it is below `within`. The net load
    /// is derived from Q while it is far from the tolerance; near it, it is computed directly
    /// from the pose and the total load, as a reader of the outputs would recompute it.
    pub(super) fn verdict(
        &self,
        model: &SpatialModel,
        load: &Load,
        held: &Held,
        x: &Chart,
        q: &Vector6<f64>,
        within: f64,
    ) -> (f64, Option<(Vector6<f64>, Load)>) {
        let b = jcs_axes(x[ALPHA], x[BETA]);
        let estimate = residual_with_reaction(q, held, x, &b).map_or(f64::NAN, |r| r.abs().sum());
        if estimate.is_nan() || estimate >= 4.0 * self.newton.tolerance {
            return (estimate, None);
        }
        let Some(total) = total_load(load, held, x, q) else { return (estimate, None) };
        let residual = model.wrench(&SpatialPose::from_chart(x), &total);
        let l1 = residual.abs().sum();
        (l1, (l1 < within).then_some((residual, total)))
    }

    /// Where Newton can lower the net load no further (or its budget ran out): accepted if it
    /// is below the tolerance itself; else the failure, for `reason` or, where the net load is
    /// within a few roundings of its terms and those reach the tolerance's scale, for
    /// [`FailureReason::Precision`]: the equilibrium is there to double precision, but 1e-10
    /// cannot be shown.
    #[allow(clippy::too_many_arguments)]
    fn at_the_floor(
        &self,
        model: &SpatialModel,
        load: &Load,
        held: &Held,
        x: Chart,
        (q, jacobian): (Vector6<f64>, Matrix6<f64>),
        (iterations, evaluations): (u32, u32),
        reason: FailureReason,
        failure: impl Fn(FailureReason) -> SpatialFailure,
    ) -> std::result::Result<SpatialEquilibrium, SpatialFailure> {
        let (l1, accepted) = self.verdict(model, load, held, &x, &q, self.newton.tolerance);
        if let Some((residual, total)) = accepted {
            return Ok(SpatialEquilibrium {
                x,
                load: total,
                residual,
                jacobian,
                iterations,
                evaluations,
                method: Method::Newton,
            });
        }
        Err(failure(if self.at_precision_floor(model, load, held, &x, &q, l1) {
            FailureReason::Precision
        } else {
            reason
        }))
    }

    /// Whether the net load `l1` at x (generalised forces `q`) is within a few roundings of its
    /// terms, and those reach the tolerance's scale: no pose can be shown to balance to 1e-10.
    pub(super) fn at_precision_floor(
        &self,
        model: &SpatialModel,
        load: &Load,
        held: &Held,
        x: &Chart,
        q: &Vector6<f64>,
        l1: f64,
    ) -> bool {
        let rounding = total_load(load, held, x, q)
            .map_or(0.0, |total| model.wrench_rounding(&SpatialPose::from_chart(x), &total));
        rounding >= self.newton.tolerance / PRECISION_SCALE && l1 <= PRECISION_REACH * rounding
    }

    /// From the equilibrium `from` (under `from_load`) to `to_load` with the held coordinates
    /// moved to `held_values`' (the free ones of `held_values` are ignored): the whole step
    /// first, then halves of it as each part succeeds, up to 2^3 parts. `keep` decides
    /// whether an equilibrium continues the followed branch.
    pub fn continue_to(
        &self,
        model: &SpatialModel,
        held: &Held,
        start: Start<'_>,
        to: (&Chart, &Load),
        keep: impl Fn(&SpatialEquilibrium, &Chart) -> bool,
    ) -> std::result::Result<SpatialEquilibrium, SpatialFailure> {
        let from = (start.x, start.load);
        let (mut x, mut s) = (*from.0, 0.0f64);
        let (mut jacobian, mut last_load) = (start.jacobian.copied(), *from.1);
        let mut previous = start.previous.map(|(x, l)| (*x, *l));
        let (mut ds, mut halvings) = (1.0f64, 0);
        let (mut iterations, mut evaluations) = (0, 0);
        let at = |x: &Chart, s: f64| -> (Chart, Load) {
            let mut target = *x;
            for i in 0..6 {
                if held[i] {
                    target[i] = from.0[i] + (to.0[i] - from.0[i]) * s;
                }
            }
            let load = Load {
                moment: from.1.moment + (to.1.moment - from.1.moment) * s,
                force: from.1.force + (to.1.force - from.1.force) * s,
                point: to.1.point,
            };
            (target, load)
        };
        loop {
            let next = if s + ds >= 1.0 { 1.0 } else { s + ds };
            let (target, load) = at(&x, next);
            let start = match &jacobian {
                Some(j) if x != Chart::zeros() => {
                    predict(&x, j, held, &target, (&last_load, &load), previous.as_ref().map(|(x, l)| (x, l)))
                }
                _ => target,
            };
            match self.newton(model, &load, held, start) {
                Ok(eq) if keep(&eq, &x) => {
                    iterations += eq.iterations;
                    evaluations += eq.evaluations;
                    if next == 1.0 {
                        return Ok(SpatialEquilibrium { iterations, evaluations, ..eq });
                    }
                    previous = Some((x, last_load));
                    (x, s) = (eq.x, next);
                    (jacobian, last_load) = (Some(eq.jacobian), load);
                    ds = (2.0 * ds).min(1.0);
                }
                outcome => {
                    let spent = match &outcome {
                        Ok(eq) => (eq.iterations, eq.evaluations),
                        Err(f) => (f.iterations, f.evaluations),
                    };
                    iterations += spent.0;
                    evaluations += spent.1;
                    halvings += 1;
                    ds /= 2.0;
                    if halvings > self.max_halvings {
                        return Err(match outcome {
                            Ok(eq) => SpatialFailure {
                                best_x: eq.x,
                                best_residual_l1: eq.residual_l1(),
                                iterations,
                                evaluations,
                                reason: FailureReason::LeftBranch,
                            },
                            Err(f) => SpatialFailure { iterations, evaluations, ..f },
                        });
                    }
                }
            }
        }
    }
}

/// The tangent stiffness on the rotation manifold at an equilibrium, in the twist of the TCS
/// about its origin (ω \[rad\], v \[mm\]): S = −P⁻ᵀ·(dQ/dx)·P⁻¹ with P = diag(B, I), which at an
/// equilibrium does not depend on the chart; rows and columns (ωx, ωy, ωz, vx, vy, vz).
pub(crate) fn tangent_stiffness(x: &Chart, jacobian: &Matrix6<f64>) -> Option<Matrix6<f64>> {
    let inv = dual_axes(&jcs_axes(x[ALPHA], x[BETA]))?.transpose();
    let mut p_inv = Matrix6::identity();
    p_inv.fixed_view_mut::<3, 3>(0, 0).copy_from(&inv);
    Some(-(p_inv.transpose() * jacobian * p_inv))
}

/// The symmetric stiffness whose definiteness decides an equilibrium's stability. A constant
/// moment in space is not conservative, so the tangent stiffness is not symmetric (its skew
/// part is −½\[M\]×); positive second-order work (Hill's criterion: the symmetric part positive
/// definite) is sufficient for stability. With every coordinate free it is the symmetric part
/// of `tangent_stiffness`; with some held, the symmetric part of −dQ/dx on the free chart
/// coordinates (held rotations are chart coordinates, not twist components), the held rows
/// and columns zero.
pub fn stiffness(x: &Chart, jacobian: &Matrix6<f64>, held: &Held) -> Option<Matrix6<f64>> {
    if *held == FREE {
        let s = tangent_stiffness(x, jacobian)?;
        return Some((s + s.transpose()) / 2.0);
    }
    let mut k = -(jacobian + jacobian.transpose()) / 2.0;
    for i in (0..6).filter(|&i| held[i]) {
        k.row_mut(i).fill(0.0);
        k.column_mut(i).fill(0.0);
    }
    Some(k)
}

/// The smallest eigenvalue of a [`stiffness`] over the free coordinates (mixed units
/// N·mm/rad², N/rad, N/mm) and whether it is positive: the equilibrium is then stable.
pub fn stability(k: &Matrix6<f64>, held: &Held) -> (f64, bool) {
    let min = if *held == FREE {
        k.symmetric_eigenvalues().min()
    } else {
        let free: Vec<usize> = (0..6).filter(|&i| !held[i]).collect();
        nalgebra::DMatrix::from_fn(free.len(), free.len(), |i, j| k[(free[i], free[j])]).symmetric_eigenvalues().min()
    };
    (min, min > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::atlas::Atlas;
    use crate::model::law::Law;

    fn model() -> SpatialModel {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("atlas_geometry/borucka2019-map.toml");
        SpatialModel::new(&Atlas::from_file(&path).unwrap(), Law::Funk, &[]).unwrap()
    }

    #[test]
    fn newton_balances_an_inversion_moment_in_six_dof() {
        let m = model();
        let load = Load { moment: Vector3::new(1000.0, 0.0, 0.0), ..Load::default() };
        let solver = SpatialSolver::new();
        let eq = solver
            .continue_to(&m, &FREE, Start::at(&Chart::zeros(), &Load::default()), (&Chart::zeros(), &load), |_, _| true)
            .unwrap();
        let w = m.wrench(&eq.pose(), &load);
        assert!(w.abs().sum() < crate::equilibrium::ACCEPT_TOL, "{w}");
        // +x is inversion for a right ankle.
        assert!(eq.x[BETA] > 0.0, "{}", eq.x);
        let (min, stable) = stability(&stiffness(&eq.x, &eq.jacobian, &FREE).unwrap(), &FREE);
        assert!(stable, "{min}");
    }

    #[test]
    fn a_held_angle_is_held_and_its_reaction_balances() {
        let m = model();
        let x0 = Chart::new(-0.2, 0.0, 0.0, 0.0, 0.0, 0.0);
        let held = [true, false, false, false, false, false];
        let eq = SpatialSolver::new()
            .continue_to(&m, &held, Start::at(&Chart::zeros(), &Load::default()), (&x0, &Load::default()), |_, _| true)
            .unwrap();
        assert_eq!(eq.x[ALPHA], -0.2);
        // The reaction moment, applied as a load, balances the pose exactly.
        let w = m.wrench(&eq.pose(), &eq.load);
        assert!(w.abs().sum() < 1e-9, "{w}");
        // Plantarflexion is held by a moment toward dorsiflexion... the reaction resists the
        // ligaments' pull back to neutral: a negative rotation needs a negative z moment.
        assert!(eq.load.moment.z < 0.0, "{:?}", eq.load);
    }
}
