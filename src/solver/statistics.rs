//! What a fit's data say about its parameters: covariance, standard errors, correlation,
//! goodness of fit and information criteria, or an explicit "not estimable".

use std::borrow::Cow;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// How the covariance is scaled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Sigma {
    /// (JᵀJ)⁻¹ · RSS/(n − p): residuals in data units with unknown noise (SciPy's
    /// `absolute_sigma=False`, lmfit's `scale_covar=True`; how NIST certifies its standard deviations).
    #[default]
    Relative,
    /// (JᵀJ)⁻¹ as it is: residuals already divided by known standard deviations.
    Absolute,
}

/// Parameter uncertainty, when the data determine the parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "kebab-case")]
pub enum Uncertainty {
    /// The data determine the free parameters.
    Estimable {
        /// Standard error of each free parameter.
        std_errors: Vec<f64>,
        /// Their covariance matrix, row by row.
        covariance: Vec<Vec<f64>>,
        /// Their correlation matrix, row by row.
        correlation: Vec<Vec<f64>>,
    },
    /// They cannot be estimated.
    NotEstimable {
        /// Why not (rank deficiency, no degree of freedom).
        reason: Cow<'static, str>,
    },
}

/// Statistics of a least-squares fit at its solution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitStatistics {
    /// Residuals that carry information (observations).
    pub n: usize,
    /// Free parameters.
    pub p: usize,
    /// Numerical rank of the Jacobian (singular values above 1e-12 of the largest).
    pub rank: usize,
    /// Residual sum of squares (weighted).
    pub rss: f64,
    /// sqrt(RSS / n).
    pub rms: f64,
    /// 1 − RSS/TSS about the mean of the observations, when they are given.
    pub r_squared: Option<f64>,
    /// n ln(RSS/n) + 2p, when RSS > 0 and n > p.
    pub aic: Option<f64>,
    /// n ln(RSS/n) + p ln n, when RSS > 0 and n > p.
    pub bic: Option<f64>,
    /// How the covariance is scaled.
    pub sigma: Sigma,
    /// The covariance, or why it cannot be estimated.
    pub uncertainty: Uncertainty,
}

/// Ratio of singular values below which JᵀJ is taken as singular.
const RANK_RTOL: f64 = 1e-12;

impl FitStatistics {
    /// Statistics from the Jacobian and residuals at the solution; `observed` gives R².
    pub fn new(jac: &DMatrix<f64>, residuals: &DVector<f64>, observed: Option<&[f64]>, sigma: Sigma) -> FitStatistics {
        let (n, p) = jac.shape();
        let rss = residuals.norm_squared();
        let r_squared = observed.map(|y| {
            let mean = y.iter().sum::<f64>() / y.len() as f64;
            let tss: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
            1.0 - rss / tss
        });
        let informative = n > p && rss > 0.0;
        let ll = n as f64 * (rss / n as f64).ln();
        let (rank, uncertainty) = uncertainty(jac, rss, sigma);
        FitStatistics {
            n,
            p,
            rank,
            rss,
            rms: (rss / n.max(1) as f64).sqrt(),
            r_squared,
            aic: informative.then_some(ll + 2.0 * p as f64),
            bic: informative.then_some(ll + p as f64 * (n as f64).ln()),
            sigma,
            uncertainty,
        }
    }

    /// Standard errors, when estimable.
    pub fn std_errors(&self) -> Option<&[f64]> {
        match &self.uncertainty {
            Uncertainty::Estimable { std_errors, .. } => Some(std_errors),
            Uncertainty::NotEstimable { .. } => None,
        }
    }

    /// Correlation between parameters i and j, when estimable.
    pub fn correlation(&self, i: usize, j: usize) -> Option<f64> {
        match &self.uncertainty {
            Uncertainty::Estimable { correlation, .. } => Some(correlation[i][j]),
            Uncertainty::NotEstimable { .. } => None,
        }
    }
}

/// The numerical rank of J and, when the data allow, the parameter uncertainty; one SVD.
fn uncertainty(jac: &DMatrix<f64>, rss: f64, sigma: Sigma) -> (usize, Uncertainty) {
    let (n, p) = jac.shape();
    if p == 0 || n == 0 {
        return (0, Uncertainty::NotEstimable { reason: "no free parameters or no informative points".into() });
    }
    let super::svd::Svd { s, v, .. } = super::svd::svd(jac);
    let rank = if s.max() == 0.0 { 0 } else { s.iter().filter(|&&v| v > RANK_RTOL * s.max()).count() };
    if sigma == Sigma::Relative && n <= p {
        let reason = "no more informative points than parameters (n <= p): no residual degree of freedom";
        return (rank, Uncertainty::NotEstimable { reason: reason.into() });
    }
    if rank < p {
        return (
            rank,
            Uncertainty::NotEstimable { reason: format!("the Jacobian has rank {rank} < {p} parameters").into() },
        );
    }
    // (JᵀJ)⁻¹ = V S⁻² Vᵀ, without forming JᵀJ.
    let mut covariance: Vec<Vec<f64>> =
        (0..p).map(|i| (0..p).map(|k| (0..p).map(|l| v[(i, l)] / (s[l] * s[l]) * v[(k, l)]).sum()).collect()).collect();
    // The correlation does not depend on the scale; from (JᵀJ)⁻¹ it stays defined at RSS = 0.
    let inv = &covariance;
    let correlation = (0..p).map(|i| (0..p).map(|j| inv[i][j] / (inv[i][i] * inv[j][j]).sqrt()).collect()).collect();
    let scale = match sigma {
        Sigma::Relative => rss / (n - p) as f64,
        Sigma::Absolute => 1.0,
    };
    covariance.iter_mut().flatten().for_each(|x| *x *= scale);
    let std_errors = (0..p).map(|i| covariance[i][i].sqrt()).collect();
    (rank, Uncertainty::Estimable { std_errors, covariance, correlation })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_matches_the_textbook_formulas() {
        // y = a + b x on x = 0..4: se(b)² = s² / Σ(x − x̄)², s² = RSS/(n − 2).
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let r = DVector::from_vec(vec![0.1, -0.2, 0.05, 0.15, -0.1]);
        let jac = DMatrix::from_fn(5, 2, |i, k| if k == 0 { 1.0 } else { x[i] });
        let st = FitStatistics::new(&jac, &r, None, Sigma::Relative);
        let s2 = r.norm_squared() / 3.0;
        let se = st.std_errors().unwrap();
        assert!((se[1] - (s2 / 10.0).sqrt()).abs() < 1e-15);
        assert!((se[0] - (s2 * (1.0 / 5.0 + 4.0 / 10.0)).sqrt()).abs() < 1e-15);
        // corr(a, b) = −x̄ / sqrt(mean(x²)) = −2/sqrt(6).
        assert!((st.correlation(0, 1).unwrap() + 2.0 / 6f64.sqrt()).abs() < 1e-14);
        let ll = 5.0 * (r.norm_squared() / 5.0).ln();
        assert!(
            (st.aic.unwrap() - (ll + 4.0)).abs() < 1e-12 && (st.bic.unwrap() - (ll + 2.0 * 5f64.ln())).abs() < 1e-12
        );
    }

    #[test]
    fn too_few_points_or_a_rank_deficient_jacobian_are_not_estimable() {
        let r = DVector::from_vec(vec![0.1, -0.2]);
        let jac = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 4.0]);
        assert!(matches!(
            FitStatistics::new(&jac, &r, None, Sigma::Relative).uncertainty,
            Uncertainty::NotEstimable { .. }
        ));
        let r = DVector::from_vec(vec![0.1, -0.2, 0.3]);
        let jac = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 2.0, 4.0, 3.0, 6.0]);
        let st = FitStatistics::new(&jac, &r, None, Sigma::Relative);
        assert!(matches!(st.uncertainty, Uncertainty::NotEstimable { ref reason } if reason.contains("rank 1")));
    }
}
