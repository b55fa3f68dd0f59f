//! The posterior of an identification beyond its Laplace approximation: the covariance
//! (JᵀJ)⁻¹ at the identified point, its least determined directions, and the profile of the
//! objective along each (re-minimized over every other direction), next to the parabola the
//! Laplace approximation predicts. Where the two part, the posterior is not Gaussian there.

use argmin::core::{Error as ArgminError, Jacobian, Operator};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::IdentifyProblem;
use crate::error::Result;
use crate::solver::driver::{fit, SolverKind, SolverSettings};
use crate::solver::parameters::{ParamSpec, Parameterization};
use crate::solver::statistics::Sigma;
use crate::solver::svd::{svd, Svd};

/// The Laplace posterior at the identified point: (JᵀJ)⁻¹ = V Σ⁻² Vᵀ over every residual
/// (targets and priors) from the SVD of J, and its directions, least determined first.
#[derive(Clone, Debug)]
pub struct Laplace {
    /// The covariance [parameter units²].
    pub covariance: DMatrix<f64>,
    /// Unit directions (columns), largest posterior sd first.
    pub directions: DMatrix<f64>,
    /// The posterior sd along each direction, 1/σ_k.
    pub sds: Vec<f64>,
}

impl Laplace {
    /// None where JᵀJ is singular to working precision (a direction neither the targets nor a
    /// prior determine), or J has fewer rows than columns.
    pub fn of(jac: &DMatrix<f64>) -> Option<Laplace> {
        let Svd { s, v, .. } = svd(jac);
        let smax = s.max();
        if s.len() < jac.ncols() || smax == 0.0 || s.min() <= 1e-10 * smax {
            return None;
        }
        // s is largest first: the directions, least determined (largest sd) first, run backwards.
        let k = s.len();
        let directions = DMatrix::from_fn(jac.ncols(), k, |i, j| v[(i, k - 1 - j)]);
        let scaled = DMatrix::from_fn(jac.ncols(), k, |i, j| v[(i, j)] / s[j]);
        Some(Laplace {
            covariance: &scaled * scaled.transpose(),
            directions,
            sds: (0..k).rev().map(|j| 1.0 / s[j]).collect(),
        })
    }
}

/// One point of a profile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ProfilePoint {
    /// Distance from the identified point along the direction [parameter units].
    pub t: f64,
    /// ½‖r‖² re-minimized over every other direction.
    pub objective: f64,
    /// What the Laplace approximation predicts there: objective_end + ½ (t / sd)².
    pub laplace: f64,
    /// Whether the re-minimization converged.
    pub converged: bool,
}

/// The profile along one of the least determined directions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Profile {
    /// Its largest components (parameter, component of the unit direction).
    pub direction: Vec<(String, f64)>,
    /// The Laplace posterior sd along it.
    pub posterior_sd: f64,
    /// From −span to +span posterior sds.
    pub points: Vec<ProfilePoint>,
}

/// The objective at `origin + t v + basis y`, as a problem in y.
#[derive(Clone)]
struct Along {
    problem: IdentifyProblem,
    origin: DVector<f64>,
    basis: DMatrix<f64>,
}

impl Operator for Along {
    type Param = DVector<f64>;
    type Output = DVector<f64>;

    fn apply(&self, y: &DVector<f64>) -> std::result::Result<DVector<f64>, ArgminError> {
        self.problem.apply(&(&self.origin + &self.basis * y))
    }
}

impl Jacobian for Along {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;

    fn jacobian(&self, y: &DVector<f64>) -> std::result::Result<DMatrix<f64>, ArgminError> {
        Ok(self.problem.jacobian(&(&self.origin + &self.basis * y))? * &self.basis)
    }
}

/// The profiles along the `count` least determined directions of `laplace` at the identified
/// shifts `x` (objective `objective`), each at `points` distances spread over ±`span` sds,
/// walked outward from the identified point so that each re-minimization starts from its
/// neighbour's. The bounds of the identification do not apply along a profile.
pub fn profiles(
    problem: &IdentifyProblem,
    x: &[f64],
    objective: f64,
    laplace: &Laplace,
    names: &[String],
    (count, points, span): (usize, usize, f64),
) -> Result<Vec<Profile>> {
    let n = x.len();
    let settings = SolverSettings {
        kind: SolverKind::Lm,
        ftol: 1e-10,
        xtol: 1e-10,
        max_evaluations: 10_000,
        max_iterations: 100,
        multistart: None,
        separable: false,
    };
    let mut out = Vec::new();
    for k in 0..count.min(n) {
        let v = laplace.directions.column(k).into_owned();
        let sd = laplace.sds[k];
        let basis = DMatrix::from_fn(n, n - 1, |i, j| laplace.directions[(i, if j < k { j } else { j + 1 })]);
        let half = points.div_ceil(2).max(1);
        let mut found = Vec::new();
        for side in [-1.0, 1.0] {
            let mut y = vec![0.0; n - 1];
            for step in 1..=half {
                let t = side * span * sd * step as f64 / half as f64;
                if n == 1 {
                    // No other direction to re-minimize over.
                    let r = problem.residuals(&[x[0] + v[0] * t]);
                    found.push(ProfilePoint {
                        t,
                        objective: r.as_ref().map_or(f64::NAN, |r| 0.5 * r.iter().map(|v| v * v).sum::<f64>()),
                        laplace: objective + 0.5 * (t / sd).powi(2),
                        converged: r.is_some(),
                    });
                    continue;
                }
                let along = Along {
                    problem: problem.clone(),
                    origin: DVector::from_column_slice(x) + &v * t,
                    basis: basis.clone(),
                };
                let specs = y.iter().enumerate().map(|(j, s)| ParamSpec::free(format!("y{j}"), *s)).collect();
                let outcome = fit(along, &Parameterization::new(specs)?, &settings, None, Sigma::Relative)?;
                y.clone_from(&outcome.params);
                found.push(ProfilePoint {
                    t,
                    objective: 0.5 * outcome.rss,
                    laplace: objective + 0.5 * (t / sd).powi(2),
                    converged: outcome.termination.converged,
                });
            }
        }
        found.push(ProfilePoint { t: 0.0, objective, laplace: objective, converged: true });
        found.sort_by(|a, b| a.t.total_cmp(&b.t));
        let mut direction: Vec<(String, f64)> = names.iter().cloned().zip(v.iter().copied()).collect();
        direction.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        direction.truncate(4);
        out.push(Profile { direction, posterior_sd: sd, points: found });
    }
    Ok(out)
}
