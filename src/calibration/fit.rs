//! One ligament's planar stiffness fit (Eq. 10): find (A, B) so that law(ε_2D,j; A, B) matches
//! F_3D/sag,j over the displacements j, by Levenberg–Marquardt from the literature values.

use argmin::core::{Error as ArgminError, Jacobian, Operator};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::model::law::Law;
use crate::solver::lm::{minimize, LevenbergMarquardt, LmTermination};
use crate::targets::LigamentTargets;

/// Eq. (10) residuals of one ligament; slack points (ε_2D ≤ 0) predict zero force (Eq. 8).
#[derive(Clone, Debug)]
pub struct LigamentFitProblem {
    pub law: Law,
    pub strain: Vec<f64>,
    pub target: Vec<f64>,
}

impl Operator for LigamentFitProblem {
    type Param = DVector<f64>;
    type Output = DVector<f64>;

    fn apply(&self, p: &DVector<f64>) -> std::result::Result<DVector<f64>, ArgminError> {
        let params = [p[0], p[1]];
        Ok(DVector::from_fn(self.strain.len(), |j, _| self.law.force(params, self.strain[j]) - self.target[j]))
    }
}

impl Jacobian for LigamentFitProblem {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;

    fn jacobian(&self, p: &DVector<f64>) -> std::result::Result<DMatrix<f64>, ArgminError> {
        let params = [p[0], p[1]];
        Ok(DMatrix::from_fn(self.strain.len(), 2, |j, k| self.law.eval(params, self.strain[j]).d_params[k]))
    }
}

/// How far the target points determine (A, B), and whether the fit can be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FitStatus {
    /// More taut points than parameters and a full-rank Jacobian: a least-squares fit.
    Determined,
    /// As many taut points as parameters: the law interpolates them; no residual degree of
    /// freedom judges the fit.
    ExactlyDetermined,
    /// Fewer taut points than parameters, or a rank-deficient Jacobian: the points do not fix
    /// (A, B); the values depend on the start.
    Underdetermined,
    /// A fitted parameter is not positive: the cable would not be a tension-only exponential.
    NonPhysical,
    /// The solver ran out of budget.
    NotConverged,
}

impl FitStatus {
    /// Whether the parameters may be used in a sweep.
    pub fn usable(self) -> bool {
        !matches!(self, FitStatus::NonPhysical | FitStatus::NotConverged)
    }

    /// A phrase for tables.
    pub fn text(self) -> &'static str {
        match self {
            FitStatus::Determined => "determined",
            FitStatus::ExactlyDetermined => "exactly determined (interpolates its 2 taut points)",
            FitStatus::Underdetermined => "UNDERDETERMINED by its points",
            FitStatus::NonPhysical => "NON-PHYSICAL (A or B <= 0)",
            FitStatus::NotConverged => "NOT CONVERGED",
        }
    }
}

/// The outcome of one ligament's fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    pub name: String,
    /// Fitted planar A [N].
    #[serde(rename = "A")]
    pub a: f64,
    /// Fitted planar B [–].
    #[serde(rename = "B")]
    pub b: f64,
    /// Start of the fit: the literature A [N].
    pub literature_a: f64,
    /// Start of the fit: the literature B.
    pub literature_b: f64,
    /// RMS of the Eq. (10) residuals over all points [N].
    pub rms_residual_n: f64,
    pub n_points: usize,
    /// Points with ε_2D > 0, the only ones that carry information on (A, B).
    pub n_taut: usize,
    pub status: FitStatus,
    pub iterations: u64,
    pub evaluations: u64,
    pub termination: LmTermination,
}

/// Solver settings of a calibration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitSettings {
    pub ftol: f64,
    pub xtol: f64,
    pub max_evaluations: u64,
}

impl Default for FitSettings {
    fn default() -> Self {
        FitSettings { ftol: 1e-12, xtol: 1e-12, max_evaluations: 2000 }
    }
}

impl FitSettings {
    /// The configured solver; errors name the bad setting.
    pub fn solver(&self) -> Result<LevenbergMarquardt> {
        LevenbergMarquardt::new().with_ftol(self.ftol)?.with_xtol(self.xtol)?.with_max_evaluations(self.max_evaluations)
    }
}

/// Ratio of singular values of the Jacobian below which it is taken as rank-deficient.
const RANK_RTOL: f64 = 1e-10;

/// Fits one ligament's planar (A, B) from `start` (normally its literature values).
pub fn fit_ligament(targets: &LigamentTargets, law: Law, start: [f64; 2], settings: &FitSettings) -> Result<FitReport> {
    let problem = LigamentFitProblem {
        law,
        strain: targets.points.iter().map(|p| p.strain_2d).collect(),
        target: targets.points.iter().map(|p| p.force_3d_sag).collect(),
    };
    let n_points = problem.strain.len();
    let n_taut = problem.strain.iter().filter(|&&e| e > 0.0).count();
    let check = problem.clone();
    let result = minimize(problem, DVector::from_vec(start.to_vec()), settings.solver()?, u64::MAX)
        .map_err(|e| Error::numerical(format!("calibration of {}", targets.name), e.to_string()))?;
    let (a, b) = (result.x[0], result.x[1]);
    let jac = check.jacobian(&result.x).map_err(|e| Error::numerical(&targets.name, e.to_string()))?;
    let sv = jac.singular_values();
    let rank_deficient = sv.max() == 0.0 || sv.min() <= RANK_RTOL * sv.max();
    let status = if !result.termination.converged() {
        FitStatus::NotConverged
    } else if !(a > 0.0 && b > 0.0) {
        FitStatus::NonPhysical
    } else if n_taut < 2 || rank_deficient {
        FitStatus::Underdetermined
    } else if n_taut == 2 {
        FitStatus::ExactlyDetermined
    } else {
        FitStatus::Determined
    };
    Ok(FitReport {
        name: targets.name.clone(),
        a,
        b,
        literature_a: start[0],
        literature_b: start[1],
        rms_residual_n: (result.rss / n_points as f64).sqrt(),
        n_points,
        n_taut,
        status,
        iterations: result.iterations,
        evaluations: result.evaluations,
        termination: result.termination,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::targets::TargetPoint;

    fn synthetic(law: Law, truth: [f64; 2], strains: &[f64]) -> LigamentTargets {
        let points = strains
            .iter()
            .map(|&e| TargetPoint {
                displacement: [0.0; 3],
                strain_3d: e,
                force_3d: law.force(truth, e),
                force_3d_sag: law.force(truth, e),
                strain_2d: e,
            })
            .collect();
        LigamentTargets { name: "SYN".into(), slack_length_3d: 1.0, slack_length_2d: 1.0, points }
    }

    #[test]
    fn recovers_known_parameters_from_synthetic_targets() {
        for law in [Law::Funk, Law::Literal] {
            let truth = [0.41, 22.5];
            let t = synthetic(law, truth, &[0.02, 0.05, 0.09, 0.13, -0.04]);
            let r = fit_ligament(&t, law, [0.2868, 34.62], &FitSettings::default()).unwrap();
            assert!((r.a - truth[0]).abs() < 1e-10 * truth[0], "{law:?}: A = {}", r.a);
            assert!((r.b - truth[1]).abs() < 1e-10 * truth[1], "{law:?}: B = {}", r.b);
            assert_eq!((r.status, r.n_taut, r.n_points), (FitStatus::Determined, 4, 5));
            assert!(r.rms_residual_n < 1e-10);
        }
    }

    #[test]
    fn too_few_taut_points_are_reported_not_hidden() {
        let t = synthetic(Law::Funk, [0.3, 30.0], &[0.05, -0.02, -0.1]);
        let r = fit_ligament(&t, Law::Funk, [0.2868, 34.62], &FitSettings::default()).unwrap();
        assert_eq!(r.status, FitStatus::Underdetermined);
        let t = synthetic(Law::Funk, [0.3, 30.0], &[0.05, 0.08, -0.1]);
        let r = fit_ligament(&t, Law::Funk, [0.2868, 34.62], &FitSettings::default()).unwrap();
        assert_eq!(r.status, FitStatus::ExactlyDetermined);
        assert!((r.a - 0.3).abs() < 1e-9 && (r.b - 30.0).abs() < 1e-8, "{r:?}");
        let t = synthetic(Law::Funk, [0.3, 30.0], &[-0.05, -0.1]);
        let r = fit_ligament(&t, Law::Funk, [0.2868, 34.62], &FitSettings::default()).unwrap();
        assert_eq!((r.status, r.a, r.b), (FitStatus::Underdetermined, 0.2868, 34.62));
    }

    #[test]
    fn fit_jacobian_matches_central_differences() {
        let p = LigamentFitProblem { law: Law::Funk, strain: vec![0.03, 0.11, -0.02], target: vec![1.0, 2.0, 0.0] };
        let x = DVector::from_vec(vec![0.3, 25.0]);
        let jac = p.jacobian(&x).unwrap();
        for k in 0..2 {
            let h = 1e-6 * x[k];
            let mut dx = DVector::zeros(2);
            dx[k] = h;
            let fd = (p.apply(&(&x + &dx)).unwrap() - p.apply(&(&x - &dx)).unwrap()) / (2.0 * h);
            for j in 0..3 {
                assert!((jac[(j, k)] - fd[j]).abs() <= 1e-7 * (1.0 + fd[j].abs()), "J[{j},{k}]");
            }
        }
    }
}
