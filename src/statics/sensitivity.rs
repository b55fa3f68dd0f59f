//! How an accepted equilibrium moves with the model's numbers, by the implicit function
//! theorem: R(q; p) = 0 (Eq. 19) gives dq/dp = −(∂R/∂q)⁻¹ ∂R/∂p, with ∂R/∂q the analytic
//! Jacobian Newton used and ∂R/∂p from the model written over dual numbers.

use nalgebra::Vector3;

use super::equilibrium::solve3;
use super::model::{external_moment_nmm, PlanarModel};
use crate::error::{Error, Result};
use crate::model::cable::{CableOf, CableStateOf};
use crate::model::contact::{ContactOf, ContactStateOf};
use crate::solver::dual::{Dual, Real};

/// The planar model's numbers over any [`Real`] (see [`PlanarModel`]).
#[derive(Clone, Debug)]
pub struct PlanarModelOf<T> {
    /// One cable per ligament, in atlas order.
    pub cables: Vec<CableOf<T>>,
    /// The Hertz pairs.
    pub contacts: Vec<ContactOf<T>>,
}

/// Every element's state at one pose, over any [`Real`].
#[derive(Clone, Debug)]
pub struct ModelStateOf<T> {
    /// Per cable.
    pub cables: Vec<CableStateOf<T>>,
    /// Per contact pair.
    pub contacts: Vec<ContactStateOf<T>>,
}

impl<T: Real> ModelStateOf<T> {
    /// Magnitude of the summed contact force of all pairs \[N\].
    pub fn contact_force(&self) -> T {
        let (fx, fy) = self.contacts.iter().fold((T::c(0.0), T::c(0.0)), |(x, y), c| (x + c.load[0], y + c.load[1]));
        (fx * fx + fy * fy).sqrt()
    }
}

impl<T: Real> PlanarModelOf<T> {
    /// Every element's state at q.
    pub fn state(&self, q: [T; 3]) -> ModelStateOf<T> {
        ModelStateOf {
            cables: self.cables.iter().map(|c| c.state(q)).collect(),
            contacts: self.contacts.iter().map(|c| c.state(q)).collect(),
        }
    }

    /// Residual loads (ΣFx, ΣFy, ΣM) on the TCS under an external moment [N·m] (Eq. 19).
    pub fn residual(&self, q: [T; 3], m_ext_nm: f64) -> [T; 3] {
        let state = self.state(q);
        let loads = state.cables.iter().map(|c| c.load).chain(state.contacts.iter().map(|c| c.load));
        loads.fold([T::c(0.0), T::c(0.0), T::c(external_moment_nmm(m_ext_nm))], |r, l| {
            [r[0] + l[0], r[1] + l[1], r[2] + l[2]]
        })
    }
}

impl<const N: usize> PlanarModelOf<Dual<N>> {
    /// The pose q of an accepted equilibrium of `model` (these numbers in f64) under `m_ext_nm`,
    /// as dual numbers carrying dq/dp. Err where ∂R/∂q is singular (no unique motion).
    pub fn pose_tangent(&self, model: &PlanarModel, q: &Vector3<f64>, m_ext_nm: f64) -> Result<[Dual<N>; 3]> {
        let r = self.residual([q[0], q[1], q[2]].map(Dual::c), m_ext_nm);
        let (_, jac) = model.residual_and_jacobian(q, m_ext_nm);
        let columns = (0..N)
            .map(|k| {
                let rhs = Vector3::new(-r[0].d[k], -r[1].d[k], -r[2].d[k]);
                if rhs == Vector3::zeros() {
                    return Ok(rhs);
                }
                solve3(&jac, &rhs).ok_or_else(|| {
                    Error::numerical(
                        format!("the sensitivity of the equilibrium at {m_ext_nm} N*m"),
                        format!("the Jacobian of Eq. (19) is singular at q = {:?}", [q[0], q[1], q[2]]),
                    )
                })
            })
            .collect::<Result<Vec<Vector3<f64>>>>()?;
        Ok(std::array::from_fn(|i| Dual::with_gradient(q[i], std::array::from_fn(|k| columns[k][i]))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::cable::CableOf;

    /// The ball-and-cable fixture with the cable's TCS attachment x as the parameter: dq/dx
    /// against central differences of re-solved equilibria.
    #[test]
    fn the_pose_moves_as_re_solved_equilibria_do() {
        let solver = crate::statics::equilibrium::EquilibriumSolver::new();
        let solve = |x: f64, m: f64| {
            let mut model = crate::statics::fixtures::ball_and_cable();
            let c = &model.cables[0];
            model.cables[0] =
                crate::model::cable::Cable::new(&c.name, c.tfs, nalgebra::Vector2::new(x, c.tcs.y), c.law, c.params)
                    .unwrap();
            let sweep = crate::statics::sweep::sweep(
                &model,
                &crate::statics::sweep::SweepSpec { from_nm: 0.0, to_nm: m, steps: 11 },
                &solver,
            )
            .unwrap();
            let last = *sweep.points.last().unwrap();
            assert!(last.accepted);
            (model, last.q)
        };
        for m in [0.4, 1.5] {
            let (model, q) = solve(10.0, m);
            let c = &model.cables[0];
            let contact = model.contacts[0].numbers();
            let of = PlanarModelOf::<Dual<1>> {
                cables: vec![CableOf {
                    tfs: [c.tfs.x, c.tfs.y].map(Dual::c),
                    tcs: [Dual::variable(c.tcs.x, 0), Dual::c(c.tcs.y)],
                    // The slack length is the neutral length, so it moves with the attachment.
                    slack_length: (Dual::variable(c.tcs.x, 0) - c.tfs.x).hypot(Dual::c(c.tcs.y - c.tfs.y)),
                    depth: Dual::c(0.0),
                    law: c.law,
                    params: c.params.map(Dual::c),
                }],
                contacts: vec![ContactOf {
                    tfs_center: contact.tfs_center.map(Dual::c),
                    tcs_center: contact.tcs_center.map(Dual::c),
                    r_a: Dual::c(contact.r_a),
                    r_b: Dual::c(contact.r_b),
                    stiffness: Dual::c(contact.stiffness),
                }],
            };
            let dq = of.pose_tangent(&model, &q, m).unwrap();
            let h = 1e-5;
            let (qp, qm) = (solve(10.0 + h, m).1, solve(10.0 - h, m).1);
            for i in 0..3 {
                let fd = (qp[i] - qm[i]) / (2.0 * h);
                assert!((dq[i].d[0] - fd).abs() <= 1e-6 * fd.abs().max(1e-3), "m {m} q{i}: {} vs {fd}", dq[i].d[0]);
                assert_eq!(dq[i].v, q[i]);
            }
        }
    }
}
