//! How an accepted equilibrium moves with the model's numbers, by the implicit function
//! theorem: R(q; z) = 0 (Eq. 19) gives dq/dp = −(∂R/∂q)⁻¹ (∂R/∂z)(dz/dp), with ∂R/∂q the
//! analytic Jacobian Newton used, and ∂R/∂z element by element: each cable and contact pair
//! is evaluated once in dual numbers seeded on its own [`NUMBERS`] numbers and on q, whatever
//! the number of parameters p behind them (dz/dp comes from the calibration's stage).

use nalgebra::{Matrix3, RowDVector};

use super::model::{PlanarLoad, PlanarModel};
use crate::error::{Error, Result};
use crate::model::cable::CableOf;
use crate::model::contact::ContactOf;
use crate::model::span::PlacementOf;
use crate::solver::dual::{Dual, Real};
pub use crate::solver::tangent::{NumberTangents, Tangent};

/// Numbers per element: a cable's [a_x, a_y, b_x, b_y, slack length, A, B]; a contact pair's
/// [O_a x, O_a y, O_b x, O_b y, r_a, r_b, K].
pub const NUMBERS: usize = 7;

/// An element's numbers and the pose, seeded.
type Local = Dual<{ NUMBERS + 3 }>;

/// One accepted step with the derivatives of what outputs read there.
#[derive(Clone, Debug)]
pub(crate) struct StepTangent {
    /// θ \[rad\].
    pub theta: Tangent,
    /// The translation (px, py) \[mm\].
    pub p: [Tangent; 2],
    /// Per cable, its force \[N\], strain and length \[mm\].
    pub cables: Vec<[Tangent; 3]>,
    /// Per contact pair, its force \[N\] and penetration \[mm\].
    pub contacts: Vec<[Tangent; 2]>,
    /// Magnitude of the summed contact force \[N\].
    pub contact_force: Tangent,
}

/// The derivatives of an element's numbers: each cable's and contact pair's (the [`NUMBERS`]
/// of each) and the external force's point of application (its x and y in the TCS frame).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ModelTangents<'a> {
    /// Per cable.
    pub cables: &'a [NumberTangents],
    /// Per contact pair.
    pub contacts: &'a [NumberTangents],
    /// The load's point.
    pub point: &'a NumberTangents,
}

/// The step at the accepted equilibrium q of `model` under `external`, with the derivatives
/// of its pose, cable forces, strains and lengths and contact forces by the parameters whose
/// effect on each element's numbers `numbers` gives. Err where ∂R/∂q is singular (no unique
/// motion).
pub(crate) fn step_tangent(
    model: &PlanarModel,
    q: &nalgebra::Vector3<f64>,
    external: &PlanarLoad,
    numbers: ModelTangents,
) -> Result<StepTangent> {
    let ModelTangents { cables, contacts, point } = numbers;
    let n = point.n;
    let at = PlacementOf::new(std::array::from_fn(|i| Local::variable(q[i], NUMBERS + i)));
    let seed = |v: [f64; NUMBERS]| -> [Local; NUMBERS] { std::array::from_fn(|k| Local::variable(v[k], k)) };
    let cable_states: Vec<_> = model
        .cables
        .iter()
        .map(|c| {
            let f = c.numbers();
            let z = seed([f.tfs[0], f.tfs[1], f.tcs[0], f.tcs[1], f.slack_length, f.params[0], f.params[1]]);
            CableOf {
                tfs: [z[0], z[1]],
                tcs: [z[2], z[3]],
                slack_length: z[4],
                depth: Local::c(f.depth),
                law: f.law,
                params: [z[5], z[6]],
            }
            .state(&at)
        })
        .collect();
    let contact_states: Vec<_> = model
        .contacts
        .iter()
        .map(|c| {
            let f = c.numbers();
            let z =
                seed([f.tfs_center[0], f.tfs_center[1], f.tcs_center[0], f.tcs_center[1], f.r_a, f.r_b, f.stiffness]);
            ContactOf { tfs_center: [z[0], z[1]], tcs_center: [z[2], z[3]], r_a: z[4], r_b: z[5], stiffness: z[6] }
                .state(&at)
        })
        .collect();
    // Adds ∂(value)/∂z · dz/dp of one element's local dual value to `row`, without temporaries.
    let add_by_numbers = |x: &Local, dz: &NumberTangents, row: &mut [f64]| dz.chain_into(&x.d[..NUMBERS], row);
    // ∂R/∂p, summed over the elements (row-major, 3 × n).
    let mut r_p = vec![0.0; 3 * n];
    // The external force's moment (R b + p) × F, with b seeded.
    let force_moment = external.has_force().then(|| {
        let b = [Local::variable(external.point_mm.x, 0), Local::variable(external.point_mm.y, 1)];
        let (sn, cs) = (at.sin, at.cos);
        let arm = [cs * b[0] - sn * b[1] + at.p[0], sn * b[0] + cs * b[1] + at.p[1]];
        let zero = Local::c(0.0);
        [zero, zero, arm[0] * external.force_n.y - arm[1] * external.force_n.x]
    });
    let loads = cable_states
        .iter()
        .map(|s| s.load)
        .zip(cables)
        .chain(contact_states.iter().map(|s| s.load).zip(contacts))
        .chain(force_moment.map(|l| (l, point)));
    for (load, dz) in loads {
        for (i, l) in load.iter().enumerate() {
            add_by_numbers(l, dz, &mut r_p[i * n..(i + 1) * n]);
        }
    }
    let (_, jac) = model.residual_and_jacobian(q, external);
    let inverse: Matrix3<f64> = jac.try_inverse().ok_or_else(|| {
        Error::numerical(
            format!(
                "the sensitivity of the equilibrium at {} N*m, {:?} N",
                external.moment_nm,
                external.force_n.as_slice()
            ),
            format!("the Jacobian of Eq. (19) is singular at q = {:?}", [q[0], q[1], q[2]]),
        )
    })?;
    // dq/dp = −J⁻¹ ∂R/∂p (row-major, 3 × n).
    let mut dq = vec![0.0; 3 * n];
    for i in 0..3 {
        for j in 0..3 {
            let c = -inverse[(i, j)];
            for (d, r) in dq[i * n..(i + 1) * n].iter_mut().zip(&r_p[j * n..(j + 1) * n]) {
                *d += c * r;
            }
        }
    }
    // d(value)/dp = ∂/∂z · dz/dp + ∂/∂q · dq/dp.
    let total = |x: &Local, dz: &NumberTangents| -> Tangent {
        let mut d = vec![0.0; n];
        add_by_numbers(x, dz, &mut d);
        for i in 0..3 {
            for (a, b) in d.iter_mut().zip(&dq[i * n..(i + 1) * n]) {
                *a += x.d[NUMBERS + i] * b;
            }
        }
        Tangent { v: x.v, d: RowDVector::from_vec(d) }
    };
    let (mut fx, mut fy) = (Tangent::constant(0.0, n), Tangent::constant(0.0, n));
    for (load, dz) in contact_states.iter().map(|s| s.load).zip(contacts) {
        fx = fx.add(&total(&load[0], dz));
        fy = fy.add(&total(&load[1], dz));
    }
    let magnitude = fx.v.hypot(fy.v);
    let contact_force = if magnitude > 0.0 {
        Tangent { v: magnitude, d: (&fx.d * fx.v + &fy.d * fy.v) / magnitude }
    } else {
        Tangent::constant(0.0, n)
    };
    Ok(StepTangent {
        theta: Tangent { v: q[0], d: RowDVector::from_row_slice(&dq[..n]) },
        p: std::array::from_fn(|i| Tangent {
            v: q[i + 1],
            d: RowDVector::from_row_slice(&dq[(i + 1) * n..(i + 2) * n]),
        }),
        cables: cable_states
            .iter()
            .zip(cables)
            .map(|(s, dz)| [total(&s.force, dz), total(&s.strain, dz), total(&s.length, dz)])
            .collect(),
        contacts: contact_states
            .iter()
            .zip(contacts)
            .map(|(s, dz)| [total(&s.force, dz), total(&s.penetration, dz)])
            .collect(),
        contact_force,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ball-and-cable fixture with the cable's TCS attachment x as the parameter (its slack
    /// length, the neutral length, moving with it): dq/dx against central differences of
    /// re-solved equilibria.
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
            // dz/dx: b_x moves 1, the slack length (b − a)_x / l.
            let mut dz = NumberTangents { d: vec![0.0; NUMBERS], n: 1 };
            dz.d[2] = 1.0;
            dz.d[4] = (c.tcs.x - c.tfs.x) / c.slack_length;
            let numbers = ModelTangents {
                cables: &[dz],
                contacts: &[NumberTangents { d: vec![0.0; NUMBERS], n: 1 }],
                point: &NumberTangents { d: vec![0.0; 2], n: 1 },
            };
            let t = step_tangent(&model, &q, &PlanarLoad::moment(m), numbers).unwrap();
            let h = 1e-5;
            let (qp, qm) = (solve(10.0 + h, m).1, solve(10.0 - h, m).1);
            let fd = (qp[0] - qm[0]) / (2.0 * h);
            assert!((t.theta.d[0] - fd).abs() <= 1e-6 * fd.abs().max(1e-3), "m {m}: {} vs {fd}", t.theta.d[0]);
            assert_eq!(t.theta.v, q[0]);
        }
    }
}
