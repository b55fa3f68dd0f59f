//! Moment-controlled equilibria where Newton on Eq. (19) cannot start: across free play (no
//! stiffness until a ligament engages), kinks and folds. The equilibria under M_z are the roots
//! of the reduced residual r(θ) = M_z + M(θ), with M(θ) the elastic moment once the forces
//! balance at θ ([`super::angle`]). From a known pose the scan moves θ the way the potential
//! V − M_z θ falls, in steps of at most 0.01 rad, until r changes sign; the root is then
//! bracketed and refined by Newton in θ with bisection as the safeguard.
//!
//! Why this and not arclength continuation or Newton along the null direction: r(θ) is
//! continuous for every geometry (the balance at fixed θ is a convex problem), so a sign change
//! proves an equilibrium, and within a full turn the scan misses only roots that come in pairs
//! closer than its step (a fold narrower than 0.01 rad); the first root in the downhill direction is the one the joint reaches quasi-statically,
//! through snap-through if the branch it was on folds. Measured on the 1 000-atlas campaign
//! (`examples/statics_campaign.rs`), it accepts every load at which the independent θ scan finds
//! an equilibrium; the Newton path stays first because it is 20–30 times cheaper per load
//! (bench: ~3 µs for Newton's 11–13 iterations out of neutral, 80–100 µs for the scan).

use nalgebra::Vector3;

use super::angle::{balance_at, Balanced};
use super::model::{residual_l1, PlanarLoad, PlanarModel};
use super::outcome::{Equilibrium, Failure, FailureReason, Method};
use super::stability::rotational_stiffness;

/// Longest scan step in θ \[rad\]: folds narrower than this may be stepped over.
pub(crate) const MAX_SCAN_STEP_RAD: f64 = 0.01;

/// Refinement steps inside a bracket.
const MAX_REFINEMENTS: u32 = 200;

/// An equilibrium found by the scan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bracketed {
    /// The equilibrium found.
    pub equilibrium: Equilibrium,
    /// The scan crossed poses where dM/dθ has the unstable sign: the equilibrium it started
    /// from had folded, and this one is reached by snap-through.
    pub snapped: bool,
}

/// One search: the model and load, the tolerance, and what the balances have cost so far.
struct Search<'a> {
    model: &'a PlanarModel,
    external: &'a PlanarLoad,
    tol: f64,
    iterations: u32,
    evaluations: u32,
}

impl Search<'_> {
    /// The forces balanced at `theta` from the translation of `from`, its cost counted; the
    /// balance leaves most of the tolerance to the moment.
    fn balance(&mut self, theta: f64, from: &Vector3<f64>) -> Result<Balanced, FailureReason> {
        let b = balance_at(self.model, theta, from.fixed_rows::<2>(1).into(), self.external, self.tol / 16.0)?;
        self.iterations += b.iterations;
        self.evaluations += b.evaluations;
        Ok(b)
    }

    fn accepted(&self, b: &Balanced) -> bool {
        residual_l1(&b.residual) < self.tol
    }

    fn fail(&self, reason: FailureReason, best: &Balanced) -> Failure {
        Failure {
            best_q: best.q,
            best_residual_l1: residual_l1(&best.residual),
            iterations: self.iterations,
            evaluations: self.evaluations,
            reason,
        }
    }

    fn found(&self, b: &Balanced, snapped: bool) -> Bracketed {
        Bracketed {
            equilibrium: Equilibrium {
                q: b.q,
                residual: b.residual,
                jacobian: b.jacobian,
                iterations: self.iterations,
                evaluations: self.evaluations,
                method: Method::Bracketing,
            },
            snapped,
        }
    }

    /// Newton in θ on r(θ) inside a bracket whose ends have opposite signs (`a` keeps the
    /// sign of `direction`), bisecting whenever Newton would leave the bracket or stops
    /// halving |r|.
    fn refine(&mut self, (mut a, mut b): (Balanced, Balanced), direction: f64) -> Result<Balanced, Failure> {
        let mut best = if a.residual[2].abs() < b.residual[2].abs() { a } else { b };
        let mut last_r = f64::INFINITY;
        for _ in 0..MAX_REFINEMENTS {
            let (lo, hi) = (a.q[0].min(b.q[0]), a.q[0].max(b.q[0]));
            let k = rotational_stiffness(&best.stiffness);
            let newton = best.q[0] + best.residual[2] / k;
            let use_newton = k > 0.0 && newton > lo && newton < hi && best.residual[2].abs() < 0.5 * last_r;
            let theta = if use_newton { newton } else { 0.5 * (lo + hi) };
            if theta <= lo || theta >= hi {
                // The bracket is as narrow as doubles allow and r still changes sign across
                // it: the reduced moment jumps over the load (a law with a jump at slack).
                return Err(self.fail(FailureReason::Discontinuity, &best));
            }
            last_r = best.residual[2].abs();
            let from = if (theta - a.q[0]).abs() < (theta - b.q[0]).abs() { a.q } else { b.q };
            let trial = self.balance(theta, &from).map_err(|reason| self.fail(reason, &best))?;
            if self.accepted(&trial) {
                return Ok(trial);
            }
            if trial.residual[2].signum() == direction {
                a = trial;
            } else {
                b = trial;
            }
            if trial.residual[2].abs() < best.residual[2].abs() {
                best = trial;
            }
        }
        Err(self.fail(FailureReason::BudgetExhausted, &best))
    }
}

/// The first equilibrium under the external load from pose `start`, going the way the
/// potential falls, to |ΣFx| + |ΣFy| + |ΣM| < `tol`.
pub fn bracket(
    model: &PlanarModel,
    external: &PlanarLoad,
    start: Vector3<f64>,
    tol: f64,
) -> Result<Bracketed, Failure> {
    let mut search = Search { model, external, tol, iterations: 0, evaluations: 0 };
    let first = search.balance(start[0], &start).map_err(|reason| Failure {
        best_q: start,
        best_residual_l1: f64::NAN,
        iterations: 0,
        evaluations: 0,
        reason,
    })?;
    if search.accepted(&first) {
        return Ok(search.found(&first, false));
    }
    // r(θ) decreases in magnitude along a stable branch as θ moves toward sign(r).
    let direction = first.residual[2].signum();
    let mut snapped = false;
    let mut near = first;
    loop {
        let r = near.residual[2];
        let k = rotational_stiffness(&near.stiffness);
        let predicted = if k > 0.0 { 1.5 * r.abs() / k } else { f64::INFINITY };
        let step = predicted.clamp(1e-9, MAX_SCAN_STEP_RAD);
        let next =
            search.balance(near.q[0] + direction * step, &near.q).map_err(|reason| search.fail(reason, &near))?;
        let r_next = next.residual[2];
        if search.accepted(&next) {
            return Ok(search.found(&next, snapped));
        }
        if r_next.signum() != direction {
            let root = search.refine((near, next), direction)?;
            return Ok(search.found(&root, snapped));
        }
        // |r| grows only where dM/dθ has the unstable sign (beyond rounding).
        if r_next.abs() > r.abs() * (1.0 + 1e-9) + tol {
            snapped = true;
        }
        if (next.q[0] - start[0]).abs() > std::f64::consts::TAU {
            return Err(search.fail(FailureReason::NoEquilibrium, &first));
        }
        near = next;
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::ball_and_cable as free_play_model;
    use super::*;

    #[test]
    fn crosses_free_play_that_defeats_newton() {
        let m = free_play_model();
        // −0.05 N·m (dorsiflexion) turns the TCS toward θ > 0, where nothing resists for
        // 0.64 rad: Newton from neutral has a singular tangent.
        let newton = crate::statics::equilibrium::EquilibriumSolver::new().newton(
            &m,
            &PlanarLoad::moment(-0.05),
            Vector3::zeros(),
        );
        assert!(newton.is_err());
        let found = bracket(&m, &PlanarLoad::moment(-0.05), Vector3::zeros(), 1e-10).unwrap();
        let eq = found.equilibrium;
        assert!(residual_l1(&m.residual(&eq.q, &PlanarLoad::moment(-0.05))) < 1e-10);
        let engaged = 2.0 * (1.0f64 / 3.0).atan();
        assert!(eq.q[0] > engaged && eq.q[0] < engaged + 0.05, "{}", eq.q);
        assert!(m.state(&eq.q).cables[0].force > 0.0);
        assert!(!found.snapped);
    }

    #[test]
    fn a_load_no_pose_balances_is_reported_as_such() {
        // Without the cable nothing can hold any moment: the scan turns a full circle.
        let mut m = free_play_model();
        m.cables.clear();
        let e = bracket(&m, &PlanarLoad::moment(0.05), Vector3::zeros(), 1e-10).unwrap_err();
        assert_eq!(e.reason, FailureReason::NoEquilibrium);
    }
}
