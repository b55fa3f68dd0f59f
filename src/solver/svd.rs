//! Singular value decomposition of the small dense matrices of least squares by one-sided
//! Jacobi rotations (Hestenes 1958), for the LM step and the fit statistics.
//!
//! Kept for speed on the calibration's matrices, not for accuracy. Measured against nalgebra's
//! `SVD::new` (2026-12-16, release, this file swapped for it): the 54 NIST runs certify either
//! way with the same digits (parameters mean 9.29 vs 9.31, min 6.4 vs 6.6), and MGH 21/21
//! either way; the six-ligament calibration takes 32–34 µs with this SVD and 45 µs with
//! nalgebra's, and one ligament fit 4–6 µs vs 8 µs: Jacobi is 2.5× faster on 4×1 and 4×2
//! Jacobians (0.4 vs 0.9 µs, 0.65 vs 1.7 µs), 1.2–1.8× on 8×4 and 50×3, and 2× slower from
//! about 25×10 up, sizes only the identification's outer fit reaches (it uses nalgebra's).

use nalgebra::{DMatrix, DVector};

/// J = U diag(s) Vᵀ with U m×n (orthonormal columns where s > 0, zero columns where s = 0),
/// s ≥ 0 in decreasing order, V n×n orthogonal.
#[derive(Clone, Debug, PartialEq)]
pub struct Svd {
    /// Left singular vectors.
    pub u: DMatrix<f64>,
    /// Singular values, largest first.
    pub s: DVector<f64>,
    /// Right singular vectors.
    pub v: DMatrix<f64>,
}

/// Most sweeps of rotations; convergence is quadratic and takes a handful.
const MAX_SWEEPS: usize = 60;

/// The SVD of `a` (any shape; n columns).
pub fn svd(a: &DMatrix<f64>) -> Svd {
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
        assert!((back - &wide).abs().max() < 1e-14 && d.s[2] < 1e-15);
    }
}
