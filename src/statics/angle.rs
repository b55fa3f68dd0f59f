//! The reduced problem at a prescribed rotation (angle control, as joint rigs and laxity tests
//! run): the TCS held at θ, the translation p = (px, py) that balances the forces, and the
//! moment that holds it there.
//!
//! At fixed θ every element's energy is a convex, non-decreasing function of a distance that is
//! itself convex in p, so the balance of forces is the minimum of a convex energy: it exists for
//! every θ (the contact pairs penetrate without bound as p grows), and damped Newton on that
//! energy reaches it from any start, across free play and kinks where Newton on Eq. (19) alone
//! stalls. The moment it leaves, M(θ), is continuous; moment-controlled equilibria are its
//! roots (see [`super::bracket`]).

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use super::model::{tangent_stiffness, PlanarLoad, PlanarModel};
use super::outcome::FailureReason;
use super::stability::Stability;

/// Longest translation of one Newton step \[mm\].
const MAX_STEP_MM: f64 = 1.0;

/// Newton iterations of one balance.
const MAX_ITERATIONS: u32 = 60;

/// The forces balanced at a prescribed θ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Balanced {
    /// The balanced pose (θ as given).
    pub q: Vector3<f64>,
    /// Residual of Eq. (19) at q under the external load the balance was asked for.
    pub residual: Vector3<f64>,
    /// The residual's Jacobian there (Eq. 19).
    pub jacobian: Matrix3<f64>,
    /// Moment about the TFS origin at q of the elastic forces and the load's force [N·mm]: the
    /// external moment that holds the TCS at θ is its opposite.
    pub elastic_moment_nmm: f64,
    /// The symmetric tangent stiffness at q.
    pub stiffness: Matrix3<f64>,
    /// Newton iterations.
    pub iterations: u32,
    /// Model evaluations.
    pub evaluations: u32,
}

impl Balanced {
    /// The external moment [N·m, the paper's sense] that holds the TCS at this θ.
    pub fn reaction_moment_nm(&self) -> f64 {
        // The external moment about z is −1000 m_ext (see `external_moment_nmm`).
        self.elastic_moment_nmm / 1000.0
    }

    /// dM/dθ with p balanced [N·mm/rad]: the slope of the reduced moment.
    pub fn stability(&self) -> Stability {
        Stability::of(&self.stiffness)
    }
}

/// Balances the forces at rotation `theta` \[rad\] from the translation guess `p0` \[mm\], to
/// |ΣFx| + |ΣFy| < `force_tol` \[N\], under the load's force; its moment only enters the
/// reported residual.
pub fn balance_at(
    model: &PlanarModel,
    theta: f64,
    p0: Vector2<f64>,
    external: &PlanarLoad,
    force_tol: f64,
) -> Result<Balanced, FailureReason> {
    let at = |p: &Vector2<f64>| Vector3::new(theta, p.x, p.y);
    let mut p = p0;
    let (mut r, mut jac) = model.residual_and_jacobian(&at(&p), external);
    let mut energy = model.potential(&at(&p), external);
    let mut evaluations = 1;
    for iteration in 0..=MAX_ITERATIONS {
        let force = Vector2::new(r[0], r[1]);
        if !(force.x.is_finite() && force.y.is_finite() && r[2].is_finite() && energy.is_finite()) {
            return Err(FailureReason::NonFinite);
        }
        if force.abs().sum() < force_tol {
            let q = at(&p);
            return Ok(Balanced {
                q,
                residual: r,
                jacobian: jac,
                elastic_moment_nmm: r[2] - super::model::external_moment_nmm(external.moment_nm),
                stiffness: tangent_stiffness(&q, &r, &jac),
                iterations: iteration,
                evaluations,
            });
        }
        if iteration == MAX_ITERATIONS {
            break;
        }
        // The energy's Hessian in p is −∂F/∂p; its gradient is −F.
        let hessian = Matrix2::new(-jac[(0, 1)], -jac[(0, 2)], -jac[(1, 1)], -jac[(1, 2)]);
        let hessian = (hessian + hessian.transpose()) / 2.0;
        let mut step = match hessian.cholesky() {
            Some(c) => c.solve(&force),
            None => force / force.norm() * MAX_STEP_MM,
        };
        if step.dot(&force) <= 0.0 || !step.iter().all(|v| v.is_finite()) {
            step = force / force.norm() * MAX_STEP_MM;
        }
        if step.norm() > MAX_STEP_MM {
            step *= MAX_STEP_MM / step.norm();
        }
        let slope = -step.dot(&force);
        // Near the minimum the energy's predicted decrease falls below its rounding (the laws'
        // energies cancel to ~1e-13 relative at small strains): there the merit is the force.
        let by_force = slope.abs() < 1e-8 * energy.abs();
        let mut alpha = 1.0;
        loop {
            let trial = p + step * alpha;
            let (rt, jt) = model.residual_and_jacobian(&at(&trial), external);
            let et = model.potential(&at(&trial), external);
            evaluations += 1;
            let descent = if by_force {
                rt[0].abs() + rt[1].abs() < force.abs().sum()
            } else {
                et <= energy + 1e-4 * alpha * slope
            };
            if et.is_finite() && descent {
                (p, r, jac, energy) = (trial, rt, jt, et);
                break;
            }
            alpha *= 0.5;
            // A step below the rounding of p cannot lower anything further.
            if alpha * step.norm() < 4.0 * f64::EPSILON * (p.norm() + 1.0) {
                return Err(stall_reason(model, &at(&p), force));
            }
        }
    }
    Err(FailureReason::BudgetExhausted)
}

/// Why a balance stalls: at a cable whose force jumps at slack, sitting at that slack (no
/// translation balances a force that jumps); at the rounding of forces too large for the
/// absolute tolerance; or else a line search that found no descent.
fn stall_reason(model: &PlanarModel, q: &Vector3<f64>, force: Vector2<f64>) -> FailureReason {
    let state = model.state(q);
    let at_jump = model.cables.iter().zip(&state.cables).any(|(c, s)| c.law.jumps_at_slack() && s.strain.abs() < 1e-9);
    let carried: f64 =
        state.cables.iter().map(|c| c.force).sum::<f64>() + state.contacts.iter().map(|c| c.force).sum::<f64>();
    if at_jump {
        FailureReason::Discontinuity
    } else if force.abs().sum() <= 1e-12 * carried {
        FailureReason::Precision
    } else {
        FailureReason::Stalled
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::ball_and_cable;
    use super::*;

    #[test]
    fn free_play_is_balanced_where_it_starts() {
        let m = ball_and_cable();
        // Rotating by +0.1 rad about the socket centre shortens the cable: nothing acts.
        let b = balance_at(&m, 0.1, Vector2::new(0.05, 0.0), &PlanarLoad::default(), 1e-12).unwrap();
        assert_eq!((b.q[1], b.q[2], b.iterations), (0.05, 0.0, 0));
        assert_eq!(b.reaction_moment_nm(), 0.0);
        assert_eq!(b.stability().rotational_stiffness, 0.0);
    }

    #[test]
    fn a_taut_cable_is_balanced_by_the_socket_and_its_moment_is_the_cable_s() {
        let m = ball_and_cable();
        let theta = -0.2;
        // Forces of ~4 kN: 1e-11 N is a few roundings.
        let b = balance_at(&m, theta, Vector2::zeros(), &PlanarLoad::default(), 1e-11).unwrap();
        assert!(b.residual[0].abs() + b.residual[1].abs() < 1e-11);
        let s = m.state(&b.q);
        assert!(s.cables[0].force > 0.0 && s.contacts[0].force > 0.0);
        // The contact force passes through the socket centre (the origin): the moment about
        // it is the cable's alone, and the TCS is pulled back toward neutral.
        let cable_moment = s.cables[0].load[2];
        assert!((b.elastic_moment_nmm - cable_moment).abs() < 1e-9 * cable_moment.abs());
        assert!(b.elastic_moment_nmm > 0.0 && b.stability().rotational_stiffness > 0.0);
        // The balance is the energy's minimum: any nearby translation stores more.
        for d in [Vector2::new(1e-3, 0.0), Vector2::new(0.0, -1e-3), Vector2::new(-7e-4, 7e-4)] {
            let e0 = m.energy(&b.q);
            let e1 = m.energy(&Vector3::new(theta, b.q[1] + d.x, b.q[2] + d.y));
            assert!(e1 > e0, "{e1} <= {e0}");
        }
        // From far away it is found all the same.
        let far = balance_at(&m, theta, Vector2::new(3.0, -2.0), &PlanarLoad::default(), 1e-11).unwrap();
        assert!((far.q - b.q).norm() < 1e-9, "{} vs {}", far.q, b.q);
    }

    #[test]
    fn a_model_that_overflows_is_reported_not_balanced() {
        let mut m = ball_and_cable();
        m.cables[0].params = [5.0, 1e5];
        assert_eq!(
            balance_at(&m, 1.0, Vector2::zeros(), &PlanarLoad::default(), 1e-12).unwrap_err(),
            FailureReason::NonFinite
        );
    }
}
