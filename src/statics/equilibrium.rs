//! Static equilibrium of the TCS under an external moment (Eq. 19): damped Newton with a
//! backtracking line search on static-size types, Levenberg–Marquardt as the fallback.

use argmin::core::{Error as ArgminError, Jacobian, Operator};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::model::{residual_l1, PlanarModel};
use crate::error::{count_setting, positive_setting, Result};
use crate::solver::lm::{minimize, LevenbergMarquardt};

/// The paper's acceptance threshold on |ΣFx| + |ΣFy| + |ΣM| [N, N, N·mm].
pub const ACCEPT_TOL: f64 = 1e-10;

/// How an equilibrium was reached.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    Newton,
    /// Newton stalled; Levenberg–Marquardt, then Newton again, reached it.
    LevenbergMarquardt,
}

/// An accepted equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equilibrium {
    pub q: Vector3<f64>,
    pub residual: Vector3<f64>,
    /// Jacobian at q: the tangent stiffness for the next load step's predictor.
    pub jacobian: Matrix3<f64>,
    pub iterations: u32,
    pub evaluations: u32,
    pub method: Method,
}

/// A solve that did not reach the threshold, with the best point it found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Failure {
    pub best_q: Vector3<f64>,
    pub best_residual_l1: f64,
    pub iterations: u32,
    pub evaluations: u32,
}

/// Damped Newton settings, built with validating `with_*` methods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EquilibriumSolver {
    tolerance: f64,
    max_iterations: u32,
    min_damping: f64,
    max_step: [f64; 2],
    lm_fallback: bool,
}

impl Default for EquilibriumSolver {
    fn default() -> Self {
        EquilibriumSolver {
            tolerance: ACCEPT_TOL,
            max_iterations: 30,
            min_damping: 1e-10,
            max_step: [0.1, 1.0],
            lm_fallback: true,
        }
    }
}

/// A starting pose, with its residual and Jacobian when the caller has them already (the
/// sweep's predictor evaluates its candidates), so that Newton does not evaluate it again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guess {
    pub q: Vector3<f64>,
    pub evaluated: Option<(Vector3<f64>, Matrix3<f64>)>,
}

impl Guess {
    /// A guess to be evaluated by the solver.
    pub fn at(q: Vector3<f64>) -> Guess {
        Guess { q, evaluated: None }
    }
}

/// Solves J x = b for a 3×3 J by its adjugate (x = adj(J) b / det J), None when J is
/// singular to working precision.
pub fn solve3(j: &Matrix3<f64>, b: &Vector3<f64>) -> Option<Vector3<f64>> {
    let (c0, c1, c2) = (j.column(0), j.column(1), j.column(2));
    // Rows of adj(J) are the cross products of J's columns.
    let (r0, r1, r2) = (c1.cross(&c2), c2.cross(&c0), c0.cross(&c1));
    let det = c0.dot(&r0);
    let scale = c0.norm() * c1.norm() * c2.norm();
    if det.is_nan() || det.abs() <= f64::EPSILON * scale {
        return None;
    }
    let x = Vector3::new(r0.dot(b), r1.dot(b), r2.dot(b)) / det;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

impl EquilibriumSolver {
    pub fn new() -> Self {
        Self::default()
    }

    /// Acceptance threshold on |ΣFx| + |ΣFy| + |ΣM|.
    pub fn with_tolerance(mut self, tol: f64) -> Result<Self> {
        self.tolerance = positive_setting("tolerance", tol)?;
        Ok(self)
    }

    /// Newton iterations per solve.
    pub fn with_max_iterations(mut self, n: u32) -> Result<Self> {
        self.max_iterations = count_setting("max_iterations", n)?;
        Ok(self)
    }

    /// Longest Newton step: |Δθ| \[rad\] and |Δp| \[mm\]; longer steps are scaled down.
    pub fn with_max_step(mut self, theta_rad: f64, p_mm: f64) -> Result<Self> {
        self.max_step = [positive_setting("max_step.theta", theta_rad)?, positive_setting("max_step.p", p_mm)?];
        Ok(self)
    }

    /// Whether to try Levenberg–Marquardt when Newton stalls.
    pub fn with_lm_fallback(mut self, on: bool) -> Self {
        self.lm_fallback = on;
        self
    }

    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Damped Newton from q0 without the fallback; Err carries the best point when it stalls.
    pub fn newton(
        &self,
        model: &PlanarModel,
        m_ext_nm: f64,
        q0: Vector3<f64>,
    ) -> std::result::Result<Equilibrium, Failure> {
        self.newton_from(model, m_ext_nm, Guess::at(q0))
    }

    /// Damped Newton from a guess whose residual and Jacobian may already be known.
    pub fn newton_from(
        &self,
        model: &PlanarModel,
        m_ext_nm: f64,
        guess: Guess,
    ) -> std::result::Result<Equilibrium, Failure> {
        let q0 = guess.q;
        let (mut evaluations, (mut r, mut jac)) = match guess.evaluated {
            Some(e) => (0, e),
            None => (1, model.residual_and_jacobian(&q0, m_ext_nm)),
        };
        let mut q = q0;
        let mut damping: f64 = 1.0;
        for iteration in 0..=self.max_iterations {
            let l1 = residual_l1(&r);
            if l1 < self.tolerance {
                return Ok(Equilibrium {
                    q,
                    residual: r,
                    jacobian: jac,
                    iterations: iteration,
                    evaluations,
                    method: Method::Newton,
                });
            }
            let stalled = Failure { best_q: q, best_residual_l1: l1, iterations: iteration, evaluations };
            if iteration == self.max_iterations || !l1.is_finite() {
                return Err(stalled);
            }
            let Some(mut dq) = solve3(&jac, &-r) else { return Err(stalled) };
            // Trust the linearisation only so far: θ is periodic and the cables kink at slack.
            let reach = (dq[0].abs() / self.max_step[0]).max(dq.fixed_rows::<2>(1).norm() / self.max_step[1]);
            if reach > 1.0 {
                dq /= reach;
            }
            let merit = r.norm_squared();
            // The line search starts at twice the last damping: across a kink the same
            // damping is needed step after step, and halving down to it each time wastes
            // evaluations.
            let mut alpha = (2.0 * damping).min(1.0);
            loop {
                let trial = q + dq * alpha;
                let (rt, jt) = model.residual_and_jacobian(&trial, m_ext_nm);
                evaluations += 1;
                let mt = rt.norm_squared();
                if mt.is_finite() && mt <= (1.0 - 2e-4 * alpha) * merit {
                    (q, r, jac) = (trial, rt, jt);
                    damping = alpha;
                    break;
                }
                alpha *= 0.5;
                if alpha < self.min_damping {
                    return Err(stalled);
                }
            }
        }
        unreachable!("the loop returns at its last iteration")
    }

    /// Equilibrium under `m_ext_nm` [N·m] from the guess q0.
    pub fn solve(
        &self,
        model: &PlanarModel,
        m_ext_nm: f64,
        q0: Vector3<f64>,
    ) -> std::result::Result<Equilibrium, Failure> {
        self.solve_from(model, m_ext_nm, Guess::at(q0))
    }

    /// As [`EquilibriumSolver::solve`], from a guess whose evaluation may be known.
    pub fn solve_from(
        &self,
        model: &PlanarModel,
        m_ext_nm: f64,
        guess: Guess,
    ) -> std::result::Result<Equilibrium, Failure> {
        let failure = match self.newton_from(model, m_ext_nm, guess) {
            Ok(eq) => return Ok(eq),
            Err(f) => f,
        };
        if !self.lm_fallback {
            return Err(failure);
        }
        let problem = EquilibriumProblem { model, m_ext_nm };
        let lm = LevenbergMarquardt::new()
            .with_ftol(1e-15)
            .and_then(|s| s.with_xtol(1e-15))
            .and_then(|s| s.with_max_evaluations(500))
            .expect("constant settings are valid");
        let Ok(result) = minimize(problem, DVector::from_column_slice(failure.best_q.as_slice()), lm, 1000) else {
            return Err(failure);
        };
        let q_lm = Vector3::new(result.x[0], result.x[1], result.x[2]);
        let spent = (failure.iterations + result.iterations as u32, failure.evaluations + result.evaluations as u32);
        match self.newton(model, m_ext_nm, q_lm) {
            Ok(eq) => Ok(Equilibrium {
                iterations: eq.iterations + spent.0,
                evaluations: eq.evaluations + spent.1,
                method: Method::LevenbergMarquardt,
                ..eq
            }),
            Err(f) => {
                let better = f.best_residual_l1 < failure.best_residual_l1;
                let best = if better { f } else { failure };
                Err(Failure { iterations: f.iterations + spent.0, evaluations: f.evaluations + spent.1, ..best })
            }
        }
    }
}

/// Eq. (19) as a least-squares problem for the fallback.
struct EquilibriumProblem<'a> {
    model: &'a PlanarModel,
    m_ext_nm: f64,
}

impl Operator for EquilibriumProblem<'_> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;

    fn apply(&self, q: &DVector<f64>) -> std::result::Result<DVector<f64>, ArgminError> {
        let r = self.model.residual(&Vector3::new(q[0], q[1], q[2]), self.m_ext_nm);
        Ok(DVector::from_column_slice(r.as_slice()))
    }
}

impl Jacobian for EquilibriumProblem<'_> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;

    fn jacobian(&self, q: &DVector<f64>) -> std::result::Result<DMatrix<f64>, ArgminError> {
        let (_, j) = self.model.residual_and_jacobian(&Vector3::new(q[0], q[1], q[2]), self.m_ext_nm);
        Ok(DMatrix::from_column_slice(3, 3, j.as_slice()))
    }
}
