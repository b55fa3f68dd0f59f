//! The spatial model over any [`Real`], and how an accepted 6-DOF equilibrium moves with the
//! model's numbers: Q(x; z) = 0 gives dx/dp = −(∂Q/∂x)⁻¹ (∂Q/∂z)(dz/dp) on the free chart
//! coordinates, with ∂Q/∂x the exact Jacobian the solver used and ∂Q/∂z element by element:
//! each cable, contact pair and the external force's point evaluated once in dual numbers
//! seeded on its own numbers and on the chart.
//!
//! Q is the generalised force of [`super::model`]: (Bᵀ·M_t, F), the moment about the TCS
//! origin projected on the joint coordinate system's axes B (ISB, Wu et al. 2002).

use nalgebra::{DMatrix, RowDVector};

use super::equilibrium::Held;
use super::model::{Load, SpatialModel};
use super::pose::Chart;
use crate::error::{Error, Result};
use crate::model::contact::hertz;
use crate::model::law::Law;
use crate::solver::dual::{Dual, Real};
use crate::solver::tangent::{NumberTangents, Tangent};

/// Numbers per cable: [TFS x, y, z, TCS x, y, z, slack length, A, B].
pub(crate) const CABLE_NUMBERS: usize = 9;
/// Numbers per contact pair: [O_a x, y, z, O_b x, y, z, r_b − r_a, K].
pub(crate) const CONTACT_NUMBERS: usize = 8;
/// Numbers of the external force's point: [x, y, z] in the TCS frame.
pub(crate) const POINT_NUMBERS: usize = 3;

/// Slots of a local dual number: an element's numbers first, then the six chart coordinates.
const CHART: usize = CABLE_NUMBERS;

/// An element's numbers and the chart, seeded.
type Local = Dual<{ CABLE_NUMBERS + 6 }>;

/// A pose over any [`Real`]: R = Rz(α)·Rx(β)·Ry(γ) (rows), the JCS axes B (columns e1, e2, e3)
/// and the translation.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PlacementOf3<T> {
    /// R, row-major.
    pub r: [[T; 3]; 3],
    /// B, by columns: e1 = Z, e2 = Rz(α)·X, e3 = R·Y.
    pub b: [[T; 3]; 3],
    /// The translation \[mm\].
    pub t: [T; 3],
}

fn cross<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot<T: Real>(a: [T; 3], b: [T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl<T: Real> PlacementOf3<T> {
    /// The placement of chart coordinates x = (α, β, γ, tx, ty, tz).
    pub fn new(x: [T; 6]) -> PlacementOf3<T> {
        let (sa, ca, sb, cb, sg, cg) = (x[0].sin(), x[0].cos(), x[1].sin(), x[1].cos(), x[2].sin(), x[2].cos());
        let r = [
            [ca * cg - sa * sb * sg, -sa * cb, ca * sg + sa * sb * cg],
            [sa * cg + ca * sb * sg, ca * cb, sa * sg - ca * sb * cg],
            [-cb * sg, sb, cb * cg],
        ];
        let zero = T::c(0.0);
        let b = [[zero, zero, T::c(1.0)], [ca, sa, zero], [r[0][1], r[1][1], r[2][1]]];
        PlacementOf3 { r, b, t: [x[3], x[4], x[5]] }
    }

    /// R·v.
    fn rotate(&self, v: [T; 3]) -> [T; 3] {
        [dot(self.r[0], v), dot(self.r[1], v), dot(self.r[2], v)]
    }

    /// The generalised force (Bᵀ·(r × F), F) of a force F whose line passes through the point
    /// r from the TCS origin (and a couple `m`).
    fn generalised(&self, r: [T; 3], f: [T; 3], m: [T; 3]) -> [T; 6] {
        let rf = cross(r, f);
        let mt = [rf[0] + m[0], rf[1] + m[1], rf[2] + m[2]];
        [dot(self.b[0], mt), dot(self.b[1], mt), dot(self.b[2], mt), f[0], f[1], f[2]]
    }
}

/// A pull of magnitude f toward a fixed point, from a point carried by the TCS, over any
/// [`Real`]: its lever r = R·local, length and unit vector (Eqs. 3–5 and 13, 15 in 3D).
struct PullOf<T> {
    r: [T; 3],
    length: T,
    unit: [T; 3],
}

impl<T: Real> PullOf<T> {
    fn new(fixed: [T; 3], local: [T; 3], at: &PlacementOf3<T>) -> PullOf<T> {
        let r = at.rotate(local);
        let d = [r[0] + at.t[0] - fixed[0], r[1] + at.t[1] - fixed[1], r[2] + at.t[2] - fixed[2]];
        let length = dot(d, d).sqrt();
        PullOf { r, length, unit: [d[0] / length, d[1] / length, d[2] / length] }
    }

    fn force(&self, f: T) -> [T; 3] {
        [-self.unit[0] * f, -self.unit[1] * f, -self.unit[2] * f]
    }
}

/// What an element does at a pose over any [`Real`]: its generalised force, the force's
/// magnitude and vector, and (a cable's) length and strain.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ElementOf<T> {
    /// Its share of Q.
    pub q: [T; 6],
    /// Force magnitude \[N\].
    pub force: T,
    /// The force on the TCS \[N\].
    pub vector: [T; 3],
    /// Length \[mm\] (a contact pair's: its centres' distance).
    pub length: T,
    /// Strain (a contact pair's: its penetration δ \[mm\]).
    pub strain: T,
}

/// A 3D cable (Eqs. 3–9 in 3D) from its numbers [`CABLE_NUMBERS`] at a placement.
pub(crate) fn cable_of<T: Real>(z: &[T; CABLE_NUMBERS], law: Law, at: &PlacementOf3<T>) -> ElementOf<T> {
    let pull = PullOf::new([z[0], z[1], z[2]], [z[3], z[4], z[5]], at);
    let strain = (pull.length - z[6]) / z[6];
    let force = law.force([z[7], z[8]], strain);
    let vector = pull.force(force);
    ElementOf { q: at.generalised(pull.r, vector, [T::c(0.0); 3]), force, vector, length: pull.length, strain }
}

/// A Hertz sphere pair (Eqs. 11–16 in 3D) from its numbers [`CONTACT_NUMBERS`] at a placement.
pub(crate) fn contact_of<T: Real>(z: &[T; CONTACT_NUMBERS], at: &PlacementOf3<T>) -> ElementOf<T> {
    let pull = PullOf::new([z[0], z[1], z[2]], [z[3], z[4], z[5]], at);
    let penetration = pull.length + z[6];
    let force = hertz(z[7], penetration).0;
    let vector = pull.force(force);
    ElementOf {
        q: at.generalised(pull.r, vector, [T::c(0.0); 3]),
        force,
        vector,
        length: pull.length,
        strain: penetration,
    }
}

/// The external load's share of Q: its couple and its force at the point `point` of the TCS.
pub(crate) fn load_of<T: Real>(point: &[T; POINT_NUMBERS], load: &Load, at: &PlacementOf3<T>) -> [T; 6] {
    let (f, m) = (load.force, load.moment);
    at.generalised(at.rotate(*point), [T::c(f.x), T::c(f.y), T::c(f.z)], [T::c(m.x), T::c(m.y), T::c(m.z)])
}

impl SpatialModel {
    /// Cable k's numbers.
    pub(crate) fn cable_numbers(&self, k: usize) -> [f64; CABLE_NUMBERS] {
        let c = &self.cables[k];
        [c.tfs.x, c.tfs.y, c.tfs.z, c.tcs.x, c.tcs.y, c.tcs.z, c.slack_length, c.params[0], c.params[1]]
    }

    /// Contact pair k's numbers.
    pub(crate) fn contact_numbers(&self, k: usize) -> [f64; CONTACT_NUMBERS] {
        let c = &self.contacts[k];
        [
            c.tfs_center.x,
            c.tfs_center.y,
            c.tfs_center.z,
            c.tcs_center.x,
            c.tcs_center.y,
            c.tcs_center.z,
            c.offset,
            c.stiffness,
        ]
    }

    #[cfg(test)]
    /// Q(x) with every element evaluated over any [`Real`] ([`cable_of`], [`contact_of`],
    /// [`load_of`]): the one definition the exact derivatives use, which the analytic
    /// Jacobian of [`SpatialModel::residual_and_jacobian`] is checked against.
    pub(crate) fn generalised_of<T: Real>(&self, x: [T; 6], load: &Load) -> [T; 6] {
        let at = PlacementOf3::new(x);
        let p = load.point;
        let mut q = load_of(&[T::c(p.x), T::c(p.y), T::c(p.z)], load, &at);
        let mut add = |e: [T; 6]| q = std::array::from_fn(|i| q[i] + e[i]);
        for k in 0..self.cables.len() {
            add(cable_of(&self.cable_numbers(k).map(T::c), self.cables[k].law, &at).q);
        }
        for k in 0..self.contacts.len() {
            add(contact_of(&self.contact_numbers(k).map(T::c), &at).q);
        }
        q
    }
}

/// The derivatives of the spatial model's numbers by the parameters: per cable, per contact
/// pair, and of the external force's point.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SpatialTangents<'a> {
    /// Per cable of the model ([`CABLE_NUMBERS`] rows each).
    pub cables: &'a [NumberTangents],
    /// Per contact pair ([`CONTACT_NUMBERS`] rows each).
    pub contacts: &'a [NumberTangents],
    /// The point ([`POINT_NUMBERS`] rows).
    pub point: &'a NumberTangents,
}

/// One accepted spatial step with the derivatives of what outputs read there.
#[derive(Clone, Debug)]
pub(crate) struct SpatialStepTangent {
    /// The chart coordinates (α, β, γ \[rad\], t \[mm\]).
    pub x: [Tangent; 6],
    /// Per cable of the model: its force \[N\], strain and length \[mm\].
    pub cables: Vec<[Tangent; 3]>,
    /// Per contact pair: its force \[N\] and penetration \[mm\].
    pub contacts: Vec<[Tangent; 2]>,
    /// The magnitude of the contact pairs' summed force \[N\].
    pub contact_total: Tangent,
}

/// The step at the accepted equilibrium x of `model` under the prescribed `load` (without the
/// reaction of held coordinates, which acts on them alone), its held coordinates `held`, with
/// the derivatives of its chart coordinates, cable forces, strains and lengths and contact
/// forces by the parameters behind `numbers`. Err where ∂Q/∂x on the free coordinates is
/// singular (no unique motion, as in free play).
pub(crate) fn spatial_step_tangent(
    model: &SpatialModel,
    x: &Chart,
    load: &Load,
    held: &Held,
    numbers: SpatialTangents,
) -> Result<SpatialStepTangent> {
    let n = numbers.point.n;
    let at = PlacementOf3::new(std::array::from_fn(|j| Local::variable(x[j], CHART + j)));
    let seed = |v: &[f64]| -> [Local; CABLE_NUMBERS] {
        std::array::from_fn(|k| if k < v.len() { Local::variable(v[k], k) } else { Local::c(0.0) })
    };
    let cables: Vec<ElementOf<Local>> = (0..model.cables.len())
        .map(|k| {
            let z = seed(&model.cable_numbers(k));
            cable_of(&z, model.cables[k].law, &at)
        })
        .collect();
    let contacts: Vec<ElementOf<Local>> = (0..model.contacts.len())
        .map(|k| {
            let z = seed(&model.contact_numbers(k));
            contact_of(&std::array::from_fn(|i| z[i]), &at)
        })
        .collect();
    let p = seed(load.point.as_slice());
    let external = load_of(&[p[0], p[1], p[2]], load, &at);
    // ∂Q/∂p summed over the elements (6 × n), and ∂Q/∂x beside it.
    let mut q_p = DMatrix::<f64>::zeros(6, n);
    let mut add = |q: &[Local; 6], dz: &NumberTangents, count: usize| {
        for (i, qi) in q.iter().enumerate() {
            let mut row = vec![0.0; n];
            dz.chain_into(&qi.d[..count], &mut row);
            for (j, v) in row.into_iter().enumerate() {
                q_p[(i, j)] += v;
            }
        }
    };
    for (e, dz) in cables.iter().zip(numbers.cables) {
        add(&e.q, dz, CABLE_NUMBERS);
    }
    for (e, dz) in contacts.iter().zip(numbers.contacts) {
        add(&e.q, dz, CONTACT_NUMBERS);
    }
    add(&external, numbers.point, POINT_NUMBERS);
    let (_, jac) = model.residual_and_jacobian(x, load);
    // dx/dp = −J⁻¹ ∂Q/∂p on the free coordinates; the held ones do not move.
    let mut a = jac;
    for i in (0..6).filter(|&i| held[i]) {
        a.row_mut(i).fill(0.0);
        a.column_mut(i).fill(0.0);
        a[(i, i)] = 1.0;
        q_p.row_mut(i).fill(0.0);
    }
    let dx = a.lu().solve(&(-q_p)).filter(|d| d.iter().all(|v| v.is_finite())).ok_or_else(|| {
        Error::numerical(
            "the sensitivity of a spatial equilibrium",
            format!("the Jacobian of the generalised forces is singular at x = {:?}", x.as_slice()),
        )
    })?;
    let total = |v: &Local, dz: &NumberTangents, count: usize| -> Tangent {
        let mut d = vec![0.0; n];
        dz.chain_into(&v.d[..count], &mut d);
        for j in 0..6 {
            let c = v.d[CHART + j];
            if c != 0.0 {
                for (a, b) in d.iter_mut().zip(dx.row(j).iter()) {
                    *a += c * b;
                }
            }
        }
        Tangent { v: v.v, d: RowDVector::from_vec(d) }
    };
    let contact_forces: Vec<[Tangent; 3]> = contacts
        .iter()
        .zip(numbers.contacts)
        .map(|(e, dz)| std::array::from_fn(|i| total(&e.vector[i], dz, CONTACT_NUMBERS)))
        .collect();
    let summed: [Tangent; 3] =
        std::array::from_fn(|i| contact_forces.iter().fold(Tangent::constant(0.0, n), |s, f| s.add(&f[i])));
    let magnitude = (summed[0].v.powi(2) + summed[1].v.powi(2) + summed[2].v.powi(2)).sqrt();
    let contact_total = if magnitude > 0.0 {
        let d = (&summed[0].d * summed[0].v + &summed[1].d * summed[1].v + &summed[2].d * summed[2].v) / magnitude;
        Tangent { v: magnitude, d }
    } else {
        Tangent::constant(0.0, n)
    };
    Ok(SpatialStepTangent {
        x: std::array::from_fn(|j| Tangent { v: x[j], d: dx.row(j).into_owned() }),
        cables: cables
            .iter()
            .zip(numbers.cables)
            .map(|(e, dz)| {
                [
                    total(&e.force, dz, CABLE_NUMBERS),
                    total(&e.strain, dz, CABLE_NUMBERS),
                    total(&e.length, dz, CABLE_NUMBERS),
                ]
            })
            .collect(),
        contacts: contacts
            .iter()
            .zip(numbers.contacts)
            .map(|(e, dz)| [total(&e.force, dz, CONTACT_NUMBERS), total(&e.strain, dz, CONTACT_NUMBERS)])
            .collect(),
        contact_total,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::atlas::Atlas;
    use nalgebra::Vector3;
    use nalgebra::Vector6;
    use proptest::prelude::*;

    /// The generalised forces at x as a vector, in f64 through the generic definition.
    fn generalised_vector(model: &SpatialModel, x: &Chart, load: &Load) -> Vector6<f64> {
        Vector6::from(model.generalised_of(std::array::from_fn(|j| x[j]), load))
    }

    fn model() -> SpatialModel {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("atlas_geometry/borucka2019-map.toml");
        SpatialModel::new(&Atlas::from_file(&path).unwrap(), Law::Funk, &[]).unwrap()
    }

    proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(41), ..Default::default() })]

        /// The generic definition gives the analytic model's Q, and its dual numbers the
        /// analytic Jacobian, at any pose and load, away from the kinks.
        #[test]
        fn the_generic_model_is_the_analytic_one(
            a in -0.5f64..0.5, b in -0.3f64..0.3, g in -0.3f64..0.3,
            tx in -2.0f64..2.0, ty in -2.0f64..2.0, tz in -2.0f64..2.0,
            mx in -5e3f64..5e3, fz in -300.0f64..300.0, bx in -10.0f64..10.0, by in -30.0f64..5.0) {
            let m = model();
            let x = Chart::new(a, b, g, tx, ty, tz);
            let s = m.state(&super::super::pose::SpatialPose::from_chart(&x));
            prop_assume!(s.cables.iter().all(|c| c.strain.abs() > 1e-4));
            prop_assume!(s.contacts.iter().all(|c| c.penetration.abs() > 1e-4));
            let load = Load {
                moment: Vector3::new(mx, 0.3 * mx, -0.5 * mx),
                force: Vector3::new(0.2 * fz, fz, -0.1 * fz),
                point: Vector3::new(bx, by, 0.5 * bx),
            };
            let (q, jac) = m.residual_and_jacobian(&x, &load);
            let generic = generalised_vector(&m, &x, &load);
            prop_assert!((generic - q).abs().max() <= 1e-9 * (1.0 + q.abs().max()), "{generic} vs {q}");
            let d = m.generalised_of(std::array::from_fn(|j| Dual::<6>::variable(x[j], j)), &load);
            for i in 0..6 {
                for j in 0..6 {
                    prop_assert!((d[i].d[j] - jac[(i, j)]).abs() <= 1e-9 * (1.0 + jac.abs().max()),
                        "J[{i},{j}] = {} vs {}", jac[(i, j)], d[i].d[j]);
                }
            }
        }
    }
}
