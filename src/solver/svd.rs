//! Singular value decomposition of the small dense matrices of least squares by one-sided
//! Jacobi rotations (Hestenes 1958), for the LM step and the fit statistics.
//!
//! Kept for speed on the calibration's matrices, not for accuracy. Measured against nalgebra's
//! `SVD::new` (2026-12-16, release, this file swapped for it): the 54 NIST runs certify either
//! way with the same digits (parameters mean 9.29 vs 9.31, min 6.4 vs 6.6), and MGH 21/21
//! either way; the six-ligament calibration takes 32–34 µs with this SVD and 45 µs with
//! nalgebra's, and one ligament fit 4–6 µs vs 8 µs: Jacobi is 2.5× faster on 4×1 and 4×2
//! Jacobians (0.4 vs 0.9 µs, 0.65 vs 1.7 µs), 1.2–1.8× on 8×4 and 50×3, and 2× slower from
//! about 25×10 up, sizes only the identification's outer fit reaches: above
//! [`JACOBI_MAX_COLUMNS`] columns [`svd`] hands the matrix to nalgebra. A wide matrix (fewer
//! rows than columns, as an identification with more parameters than targets has) is
//! decomposed through its transpose: Jacobi on its columns would rotate pairs of the
//! rank-deficient columns for every one of its sweeps (measured: the LM steps of
//! experiments/identify_paper.toml, 16 × 36, took 90 % of the identification's time).

use nalgebra::{DMatrix, DVector};

/// J = U diag(s) Vᵀ, thin: with k = min(m, n), U m×k (orthonormal columns where s > 0, zero
/// columns where s = 0), s ≥ 0 (k values) in decreasing order, V n×k with orthonormal columns.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Svd {
    /// Left singular vectors.
    pub u: DMatrix<f64>,
    /// Singular values, largest first.
    pub s: DVector<f64>,
    /// Right singular vectors.
    pub v: DMatrix<f64>,
}

/// Most sweeps of rotations; convergence is quadratic and takes a handful.
const MAX_SWEEPS: usize = 60;

/// Most columns (of the taller orientation) decomposed by Jacobi rotations; beyond, nalgebra's
/// bidiagonalization is faster.
pub(crate) const JACOBI_MAX_COLUMNS: usize = 10;

/// The thin SVD of `a`, any shape.
pub(crate) fn svd(a: &DMatrix<f64>) -> Svd {
    let (m, n) = a.shape();
    if m.min(n) > JACOBI_MAX_COLUMNS {
        return bidiagonal(a);
    }
    if m < n {
        // Aᵀ = W S Vᵀ gives A = V S Wᵀ.
        let t = jacobi(&a.transpose());
        return Svd { u: t.v, s: t.s, v: t.u };
    }
    jacobi(a)
}

/// nalgebra's SVD (Golub–Kahan bidiagonalization), its values sorted largest first.
fn bidiagonal(a: &DMatrix<f64>) -> Svd {
    let d = a.clone().svd(true, true);
    let (u, v_t) = (d.u.expect("requested"), d.v_t.expect("requested"));
    let mut order: Vec<usize> = (0..d.singular_values.len()).collect();
    order.sort_by(|&i, &j| d.singular_values[j].total_cmp(&d.singular_values[i]));
    Svd {
        u: DMatrix::from_fn(u.nrows(), order.len(), |r, c| u[(r, order[c])]),
        s: DVector::from_fn(order.len(), |i, _| d.singular_values[order[i]]),
        v: DMatrix::from_fn(v_t.ncols(), order.len(), |r, c| v_t[(order[c], r)]),
    }
}

/// One-sided Jacobi (Hestenes) on the columns of a tall (or square) `a`.
fn jacobi(a: &DMatrix<f64>) -> Svd {
    let (m, n) = a.shape();
    let mut w = a.clone();
    let mut v = DMatrix::<f64>::identity(n, n);
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        for p in 0..n {
            for q in p + 1..n {
                let (mut alpha, mut beta, mut gamma) = (0.0, 0.0, 0.0);
                for i in 0..m {
                    let (x, y) = (w[(i, p)], w[(i, q)]);
                    alpha += x * x;
                    beta += y * y;
                    gamma += x * y;
                }
                if gamma == 0.0 || gamma.abs() <= f64::EPSILON * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                for i in 0..m {
                    let (x, y) = (w[(i, p)], w[(i, q)]);
                    w[(i, p)] = c * x - s * y;
                    w[(i, q)] = s * x + c * y;
                }
                for i in 0..n {
                    let (x, y) = (v[(i, p)], v[(i, q)]);
                    v[(i, p)] = c * x - s * y;
                    v[(i, q)] = s * x + c * y;
                }
            }
        }
        if !rotated {
            break;
        }
    }
    // Columns of W are now orthogonal: their norms are the singular values. Sort them in
    // place, largest first (n is small), and normalise W into U.
    let mut s = DVector::from_fn(n, |j, _| w.column(j).norm());
    for k in 0..n {
        let largest = (k..n).fold(k, |best, j| if s[j] > s[best] { j } else { best });
        if largest != k {
            s.swap_rows(k, largest);
            w.swap_columns(k, largest);
            v.swap_columns(k, largest);
        }
        let norm = s[k];
        if norm > 0.0 {
            w.column_mut(k).unscale_mut(norm);
        } else {
            w.column_mut(k).fill(0.0);
        }
    }
    Svd { u: w, s, v }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reconstructs_and_matches_nalgebra() {
        let a = DMatrix::from_row_slice(
            5,
            3,
            &[1.0, 2.0, 3.0, 4.0, 5.0, 6.5, -1.0, 0.5, 2.0, 3.0, -2.0, 1e-3, 0.1, 0.2, 0.3],
        );
        let d = svd(&a);
        let back = &d.u * DMatrix::from_diagonal(&d.s) * d.v.transpose();
        assert!((back - &a).abs().max() < 1e-14);
        assert!((d.v.transpose() * &d.v - DMatrix::<f64>::identity(3, 3)).abs().max() < 1e-14);
        let mut reference: Vec<f64> = a.singular_values().iter().copied().collect();
        reference.sort_by(|x, y| y.total_cmp(x));
        for (x, y) in d.s.iter().zip(&reference) {
            assert!((x - y).abs() <= 1e-14 * reference[0], "{x} vs {y}");
        }
    }

    #[test]
    fn rank_deficient_and_wide_matrices() {
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 2.0, 4.0, 3.0, 6.0]);
        let d = svd(&a);
        assert!(d.s[1] <= 1e-15 * d.s[0]);
        let wide = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 2.0, 0.0, 3.0, 1.0]);
        let d = svd(&wide);
        let back = &d.u * DMatrix::from_diagonal(&d.s) * d.v.transpose();
        assert!((back - &wide).abs().max() < 1e-14 && d.s.len() == 2, "{d:?}");
        assert!((d.v.transpose() * &d.v - DMatrix::<f64>::identity(2, 2)).abs().max() < 1e-14);
    }

    /// Both branches (Jacobi up to JACOBI_MAX_COLUMNS, bidiagonalization beyond), tall and
    /// wide, rank-deficient or not: U S Vᵀ = A, orthonormal V, values sorted and equal to
    /// nalgebra's.
    #[test]
    fn every_shape_reconstructs() {
        let mut rng = crate::solver::random::Rng::new(7);
        for (m, n, rank) in [(4, 2, 2), (2, 9, 2), (16, 36, 16), (52, 36, 36), (16, 36, 5), (30, 12, 12), (9, 9, 3)] {
            let left = DMatrix::from_fn(m, rank, |_, _| rng.uniform() - 0.5);
            let right = DMatrix::from_fn(rank, n, |_, _| rng.uniform() - 0.5);
            let a = left * right;
            let d = svd(&a);
            let k = m.min(n);
            assert_eq!((d.u.shape(), d.s.len(), d.v.shape()), ((m, k), k, (n, k)), "{m}x{n}");
            let back = &d.u * DMatrix::from_diagonal(&d.s) * d.v.transpose();
            assert!((back - &a).abs().max() < 1e-13, "{m}x{n} rank {rank}");
            assert!(d.s.as_slice().windows(2).all(|w| w[0] >= w[1]), "{m}x{n}: unsorted");
            let mut reference: Vec<f64> = a.singular_values().iter().copied().collect();
            reference.sort_by(|x, y| y.total_cmp(x));
            for (x, y) in d.s.iter().zip(&reference) {
                assert!((x - y).abs() <= 1e-12 * reference[0], "{m}x{n}: {x} vs {y}");
            }
            for j in 0..rank {
                assert!((d.v.column(j).norm() - 1.0).abs() < 1e-12, "{m}x{n}: column {j}");
            }
        }
    }
}
