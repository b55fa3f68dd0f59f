//! Stability of an equilibrium under a constant external moment: stable when the tangent
//! stiffness (the Hessian of the elastic energy in q, see `super::model::tangent_stiffness`)
//! is positive definite, i.e. when the equilibrium is a strict minimum of V − M_z θ.

use nalgebra::{Matrix2, Matrix3, Vector2};
use serde::Serialize;

/// What the tangent stiffness says of one equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Stability {
    /// Smallest eigenvalue of the tangent stiffness, in the mixed units of q = (θ \[rad\],
    /// px, py \[mm\]) (N·mm/rad², N/rad, N/mm). Its sign, not its size, is invariant to units.
    pub min_eigenvalue: f64,
    /// Rotational stiffness of the joint dM/dθ [N·mm/rad] with the translations free to
    /// balance (the Schur complement K_θθ − K_θp K_pp⁻¹ K_pθ); zero in free play.
    pub rotational_stiffness: f64,
}

impl Stability {
    /// From a symmetric tangent stiffness.
    pub fn of(k: &Matrix3<f64>) -> Stability {
        Stability { min_eigenvalue: smallest_eigenvalue(k), rotational_stiffness: rotational_stiffness(k) }
    }

    /// Positive definite tangent stiffness: a strict local minimum of the potential.
    pub fn stable(&self) -> bool {
        self.min_eigenvalue > 0.0
    }
}

/// Whether a symmetric 3×3 matrix is positive definite, by its leading principal minors
/// (Sylvester): the sweep's cheap test, without the eigenvalue.
pub(crate) fn positive_definite(k: &Matrix3<f64>) -> bool {
    let m2 = k[(0, 0)] * k[(1, 1)] - k[(0, 1)] * k[(1, 0)];
    k[(0, 0)] > 0.0 && m2 > 0.0 && k.determinant() > 0.0
}

/// Smallest eigenvalue of a symmetric 3×3 matrix, in closed form (Smith 1961): the three
/// eigenvalues are q + 2p cos(φ + 2πk/3) with q = tr/3 and φ from det((A − qI)/p).
pub(crate) fn smallest_eigenvalue(a: &Matrix3<f64>) -> f64 {
    let off = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let q = a.trace() / 3.0;
    let (d0, d1, d2) = (a[(0, 0)] - q, a[(1, 1)] - q, a[(2, 2)] - q);
    let p = ((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * off) / 6.0).sqrt();
    if off == 0.0 || !p.is_finite() {
        return a[(0, 0)].min(a[(1, 1)]).min(a[(2, 2)]);
    }
    let b = (a - Matrix3::from_diagonal_element(q)) / p;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let estimate = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    refine_root(a, estimate)
}

/// Newton steps on det(A − λI) from `lambda`. The closed form loses accuracy where acos is
/// ill-conditioned (r near ±1: two eigenvalues close beside a far one, as a joint's 1e5 N·mm/rad
/// beside 1e2 N/mm makes them), by up to p·√ε; the determinant and its derivative, computed from
/// the entries, have the root to working precision in two or three steps.
fn refine_root(a: &Matrix3<f64>, mut lambda: f64) -> f64 {
    let f = |l: f64| (a - Matrix3::from_diagonal_element(l)).determinant();
    for _ in 0..4 {
        let m = a - Matrix3::from_diagonal_element(lambda);
        // d/dλ det(A − λI) = −(the sum of the principal 2×2 minors of A − λI).
        let minors = m[(1, 1)] * m[(2, 2)] - m[(1, 2)] * m[(2, 1)] + m[(0, 0)] * m[(2, 2)] - m[(0, 2)] * m[(2, 0)]
            + m[(0, 0)] * m[(1, 1)]
            - m[(0, 1)] * m[(1, 0)];
        let (value, slope) = (m.determinant(), -minors);
        if value == 0.0 || slope == 0.0 || !slope.is_finite() {
            break;
        }
        let next = lambda - value / slope;
        // A step that does not bring the determinant closer to 0 (a double root) is not taken.
        if !next.is_finite() || f(next).abs() >= value.abs() {
            break;
        }
        lambda = next;
    }
    lambda
}

/// dM/dθ with the translations in balance: K_θθ − K_θp K_pp⁻¹ K_pθ; K_θθ where K_pp is
/// singular (nothing resists translation, so nothing couples it to the rotation).
pub(crate) fn rotational_stiffness(k: &Matrix3<f64>) -> f64 {
    let kpp = Matrix2::new(k[(1, 1)], k[(1, 2)], k[(2, 1)], k[(2, 2)]);
    let kpt = Vector2::new(k[(1, 0)], k[(2, 0)]);
    match kpp.try_inverse() {
        Some(inv) if kpp.determinant().abs() > f64::EPSILON * kpp.norm_squared() => k[(0, 0)] - kpt.dot(&(inv * kpt)),
        _ => k[(0, 0)],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn hand_values() {
        let d = Matrix3::from_diagonal(&nalgebra::Vector3::new(3.0, -1.0, 2.0));
        assert_eq!(smallest_eigenvalue(&d), -1.0);
        // [[2, 1, 0], [1, 2, 0], [0, 0, 5]]: eigenvalues 1, 3, 5.
        let a = Matrix3::new(2.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 5.0);
        assert!((smallest_eigenvalue(&a) - 1.0).abs() < 1e-14);
        // Rotation decoupled from translation: dM/dθ = K_θθ.
        assert_eq!(rotational_stiffness(&Matrix3::new(4.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 3.0)), 4.0);
        // K_θθ = 4, K_θx = 2, K_xx = 2: 4 − 2·2/2 = 2 (y decoupled).
        assert!((rotational_stiffness(&Matrix3::new(4.0, 2.0, 0.0, 2.0, 2.0, 0.0, 0.0, 0.0, 3.0)) - 2.0).abs() < 1e-15);
        assert!(!Stability::of(&Matrix3::zeros()).stable());
    }

    proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(2026), ..Default::default() })]

        /// The closed form agrees with nalgebra's iterative symmetric eigensolver, over the
        /// mixed scales of a joint's stiffness (1e5 N·mm/rad beside 1e2 N/mm).
        #[test]
        fn smallest_eigenvalue_matches_the_iterative_solver(v in proptest::collection::vec(-1.0f64..1.0, 6),
                                                            scale in prop_oneof![Just(1.0), Just(1e3)]) {
            let s = [scale, 1.0, 1.0];
            let mut a = Matrix3::new(v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5]);
            for i in 0..3 {
                for j in 0..3 {
                    a[(i, j)] *= s[i] * s[j];
                }
            }
            let reference = a.symmetric_eigenvalues().min();
            prop_assert!((smallest_eigenvalue(&a) - reference).abs() <= 1e-9 * a.abs().max(), "{} vs {reference}",
                         smallest_eigenvalue(&a));
            // Positive definite exactly when Cholesky succeeds, by either test.
            if reference.abs() > 1e-9 * a.abs().max() {
                prop_assert_eq!(Stability::of(&a).stable(), a.cholesky().is_some());
                prop_assert_eq!(positive_definite(&a), a.cholesky().is_some());
            }
        }
    }
}
