//! Spatial equilibria where load continuation cannot reach the next load: across free play (a
//! cut ligament leaves the joint without stiffness until another engages, in two or three
//! coordinates at once), kinks and folds. Pseudo-transient continuation (Kelley & Keyes 1998,
//! SIAM J Numer Anal 35:508): implicit Euler steps of the damped motion D·ẋ = Q(x),
//! (D/Δt − dQ/dx)·δ = Q, with Δt grown by switched evolution relaxation (Δt ← Δt·|Q|/|Q⁺|) as
//! the residual falls, so that the last steps are Newton's. Where the joint is stable the
//! matrix is positive definite for every Δt; in free play D/Δt alone carries the step. The
//! equilibrium reached is the one the damped joint moves to from where it was: the
//! quasi-static answer, through snap-through if the branch it was on folded.

use nalgebra::{Matrix6, Vector6};

use super::equilibrium::{solve_free, Held, SpatialEquilibrium, SpatialFailure, SpatialSolver};
use super::model::{Load, SpatialModel};
use super::pose::Chart;
use crate::equilibrium::{FailureReason, Method};

/// The damping's length scale \[mm\]: a rotation of 1 rad weighs as a translation of this.
const LENGTH_MM: f64 = 20.0;

/// Pseudo-time steps per solve.
const MAX_STEPS: u32 = 2000;

/// Steps without a lower net load after which a solve at the rounding floor stops.
const STUCK_STEPS: u32 = 25;

impl SpatialSolver {
    /// The equilibrium under `load` that the damped joint reaches from `x0`, the held
    /// coordinates kept at x0's values.
    pub fn relax(
        &self,
        model: &SpatialModel,
        load: &Load,
        held: &Held,
        x0: Chart,
    ) -> std::result::Result<SpatialEquilibrium, SpatialFailure> {
        let d = Vector6::new(LENGTH_MM.powi(2), LENGTH_MM.powi(2), LENGTH_MM.powi(2), 1.0, 1.0, 1.0);
        let mut x = x0;
        let (mut q, mut jac) = model.residual_and_jacobian(&x, load);
        let mut evaluations = 1;
        let norm = |q: &Vector6<f64>| (0..6).filter(|&i| !held[i]).map(|i| q[i] * q[i] / d[i]).sum::<f64>().sqrt();
        let mut size = norm(&q);
        // The first step moves by about 0.05 mm (or 0.0025 rad).
        let mut dt = 0.05 / size.max(1e-300);
        let (mut best, mut since_best) = ((x, q, f64::INFINITY), 0);
        let failure = |(x, _, l1): (Chart, Vector6<f64>, f64), iterations, evaluations, reason| SpatialFailure {
            best_x: x,
            best_residual_l1: l1,
            iterations,
            evaluations,
            reason,
        };
        for step in 0..MAX_STEPS {
            let (l1, accepted) = self.verdict(model, load, held, &x, &q, self.tolerance() * super::equilibrium::MARGIN);
            (best, since_best) = if l1 < best.2 { ((x, q, l1), 0) } else { (best, since_best + 1) };
            // Stuck at double precision's floor: no pseudo-time step will show 1e-10.
            if since_best == STUCK_STEPS && self.at_precision_floor(model, load, held, &best.0, &best.1, best.2) {
                return Err(failure(best, step, evaluations, FailureReason::Precision));
            }
            if let Some((residual, total)) = accepted {
                let method = Method::Relaxation;
                return Ok(SpatialEquilibrium {
                    x,
                    load: total,
                    residual,
                    jacobian: jac,
                    iterations: step,
                    evaluations,
                    method,
                });
            }
            if !l1.is_finite() {
                break;
            }
            let mut a: Matrix6<f64> = -jac;
            for i in 0..6 {
                a[(i, i)] += d[i] / dt;
            }
            let Some(dx) = solve_free(&a, &q, held) else {
                dt /= 4.0;
                continue;
            };
            let trial = x + dx;
            let (qt, jt) = model.residual_and_jacobian(&trial, load);
            evaluations += 1;
            let next = norm(&qt);
            if !next.is_finite() || next > 10.0 * size {
                dt /= 4.0;
                continue;
            }
            // Growing where the residual falls; where it rises, Δt back to at most 1 (mm/N):
            // at a huge Δt the step is Newton's, which can cycle between two poses forever.
            dt = if next < size { dt * (size / next.max(1e-300)).clamp(2.0, 10.0) } else { dt.min(1.0) };
            (x, q, jac, size) = (trial, qt, jt, next);
        }
        let at_floor = self.at_precision_floor(model, load, held, &best.0, &best.1, best.2);
        Err(failure(
            best,
            MAX_STEPS,
            evaluations,
            if at_floor { FailureReason::Precision } else { FailureReason::BudgetExhausted },
        ))
    }
}
