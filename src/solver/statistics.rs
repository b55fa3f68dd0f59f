//! What a fit's data say about its parameters: covariance, standard errors, correlation,
//! goodness of fit and information criteria, or an explicit "not estimable".

use std::borrow::Cow;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// How the covariance is scaled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
    /// Residual degrees of freedom, n − p (0 when n ≤ p).
    #[serde(default)]
    pub dof: usize,
    /// Akaike's criterion up to a constant. Unknown noise (`relative`): n ln(RSS/n) + 2p, when
    /// RSS > 0 and n > p + 1. Known noise (`absolute`, residuals in units of σ): χ² + 2p, χ² = RSS.
    pub aic: Option<f64>,
    /// AIC with the small-sample correction 2p(p + 1)/(n − p − 1), when n > p + 1 (Hurvich &
    /// Tsai 1989); the one to compare while n/p < 40 (Burnham & Anderson 2002).
    #[serde(default)]
    pub aicc: Option<f64>,
    /// Schwarz's criterion up to a constant: the AIC with p ln n in place of 2p.
    pub bic: Option<f64>,
    /// Why the standard errors (or the criteria) should be read with care, when they should:
    /// fewer than 3 residual degrees of freedom.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub caveat: Option<String>,
    /// How the covariance is scaled.
    pub sigma: Sigma,
    /// The covariance, or why it cannot be estimated.
    pub uncertainty: Uncertainty,
}

/// Student's t quantile t(0.975, k) for k = 1, 2 residual degrees of freedom.
const T_975: [f64; 2] = [12.706, 4.303];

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
        // −2 ln L up to a constant: the profile over an unknown σ, or χ² for a known one.
        let misfit = match sigma {
            // At n = p + 1 the noise rests on one residual and AICc is undefined: none is given.
            Sigma::Relative => (n > p + 1 && rss > 0.0).then(|| n as f64 * (rss / n as f64).ln()),
            Sigma::Absolute => (n > 0).then_some(rss),
        };
        let (pf, nf) = (p as f64, n as f64);
        let aic = misfit.map(|m| m + 2.0 * pf);
        let (rank, uncertainty) = uncertainty(jac, rss, sigma);
        let dof = n.saturating_sub(p);
        let caveat = match (&uncertainty, dof) {
            (Uncertainty::Estimable { .. }, 1 | 2) => Some(format!(
                "{dof} residual degree(s) of freedom: the standard errors are rough (95 % interval ± {} se, Student's t)",
                T_975[dof - 1]
            )),
            (Uncertainty::Estimable { .. }, 0) => Some("no residual degree of freedom: the standard errors rest on the given sigma alone".into()),
            _ => None,
        };
        FitStatistics {
            n,
            p,
            rank,
            rss,
            rms: (rss / n.max(1) as f64).sqrt(),
            r_squared,
            dof,
            aic,
            aicc: aic.filter(|_| n > p + 1).map(|a| a + 2.0 * pf * (pf + 1.0) / (nf - pf - 1.0)),
            bic: misfit.map(|m| m + pf * nf.ln()),
            caveat,
            sigma,
            uncertainty,
        }
    }

    /// The criterion to compare models by: AICc while n/p < 40 and it is defined, else AIC,
    /// with its name.
    pub fn criterion(&self) -> Option<(&'static str, f64)> {
        if (self.n as f64) < 40.0 * self.p as f64 {
            self.aicc.map(|v| ("AICc", v))
        } else {
            self.aic.map(|v| ("AIC", v))
        }
    }

    /// Standard errors, when estimable.
    pub(crate) fn std_errors(&self) -> Option<&[f64]> {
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
    fn small_samples_get_aicc_and_a_caveat_and_known_noise_its_own_criteria() {
        // n = 3, p = 2: one degree of freedom, AICc undefined (n − p − 1 = 0).
        let jac = DMatrix::from_fn(3, 2, |i, k| if k == 0 { 1.0 } else { i as f64 });
        let r = DVector::from_vec(vec![0.1, -0.2, 0.1]);
        let st = FitStatistics::new(&jac, &r, None, Sigma::Relative);
        assert_eq!((st.dof, st.aic, st.aicc, st.bic), (1, None, None, None));
        assert!(st.caveat.as_deref().unwrap().contains("± 12.706 se"), "{:?}", st.caveat);
        assert_eq!(st.criterion(), None);
        // n = 6, p = 2: AICc = AIC + 2·2·3/3 = AIC + 4; n/p < 40 picks it.
        let jac = DMatrix::from_fn(6, 2, |i, k| if k == 0 { 1.0 } else { i as f64 });
        let r = DVector::from_vec(vec![0.1, -0.2, 0.1, 0.05, -0.1, 0.05]);
        let st = FitStatistics::new(&jac, &r, None, Sigma::Relative);
        assert!((st.aicc.unwrap() - st.aic.unwrap() - 4.0).abs() < 1e-12 && st.caveat.is_none());
        assert_eq!(st.criterion().unwrap().0, "AICc");
        // Known noise: χ² + 2p and χ² + p ln n, whatever n ln(RSS/n) would say.
        let known = FitStatistics::new(&jac, &r, None, Sigma::Absolute);
        let chi2 = r.norm_squared();
        assert!((known.aic.unwrap() - (chi2 + 4.0)).abs() < 1e-15);
        assert!((known.bic.unwrap() - (chi2 + 2.0 * 6f64.ln())).abs() < 1e-15);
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
