//! Moment sweeps: equilibria at a list of external moments, marching outward from M = 0 in
//! both directions with a tangent predictor, bisecting a load step that fails.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::equilibrium::{solve3, Equilibrium, EquilibriumSolver, Failure, Guess, Method};
use super::model::{residual_l1, PlanarModel};
use crate::error::{Error, Result};

/// Loads from `from_nm` to `to_nm` [N·m] in `steps` equal steps, ends included.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    pub from_nm: f64,
    pub to_nm: f64,
    pub steps: usize,
}

impl SweepSpec {
    /// Checks the range; `context` names the file or flag.
    pub fn validate(&self, context: &str) -> Result<()> {
        let bad = |field: &str, value: String, reason: &str| Error::Invalid {
            path: context.into(),
            entry: "sweep".into(),
            field: field.into(),
            value,
            reason: reason.into(),
        };
        if !self.from_nm.is_finite() {
            return Err(bad("from_nm", self.from_nm.to_string(), "must be finite"));
        }
        if !self.to_nm.is_finite() {
            return Err(bad("to_nm", self.to_nm.to_string(), "must be finite"));
        }
        if self.steps < 2 || self.steps > 1_000_000 {
            return Err(bad("steps", self.steps.to_string(), "must be between 2 and 1000000"));
        }
        if self.from_nm >= self.to_nm {
            return Err(bad("to_nm", self.to_nm.to_string(), "must exceed from_nm"));
        }
        Ok(())
    }

    /// The loads [N·m], equally spaced, snapped to 12 significant digits of the range so that
    /// decimal steps come out as the nearest doubles (−0.2, not −0.20000000000000018).
    pub fn loads(&self) -> Vec<f64> {
        let n = (self.steps - 1) as f64;
        let scale = self.from_nm.abs().max(self.to_nm.abs());
        let k = 12 - scale.log10().floor() as i32;
        // 10^k is exact for 0 <= k <= 22, so the division rounds once, to the nearest double.
        let snap = (0..=22).contains(&k).then(|| 10f64.powi(k));
        (0..self.steps)
            .map(|i| {
                let raw = self.from_nm + (self.to_nm - self.from_nm) * (i as f64 / n);
                snap.map_or(raw, |p| (raw * p).round() / p)
            })
            .collect()
    }
}

/// The outcome at one load.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepPoint {
    pub m_ext_nm: f64,
    /// Whether |ΣFx| + |ΣFy| + |ΣM| fell below the threshold; if not, `q` is only the best
    /// point found and must not be reported as a result.
    pub accepted: bool,
    pub q: Vector3<f64>,
    pub residual_l1: f64,
    /// Newton (and fallback) iterations spent on this load, sub-steps included.
    pub iterations: u32,
    pub evaluations: u32,
    /// Bisections of the load step that were needed.
    pub bisections: u32,
    pub method: Method,
}

/// All points of a sweep, in load order.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    pub points: Vec<SweepPoint>,
}

impl Sweep {
    /// Loads whose equilibrium was not accepted.
    pub fn failed_loads(&self) -> Vec<f64> {
        self.points.iter().filter(|p| !p.accepted).map(|p| p.m_ext_nm).collect()
    }
}

/// Most bisections of one load step before the load is declared failed.
const MAX_BISECTIONS: u32 = 30;

/// Bisections tried with plain Newton before Levenberg–Marquardt is allowed to help: a
/// shorter step is cheaper than a fallback.
const NEWTON_ONLY_BISECTIONS: u32 = 6;

/// Largest rotation [rad] accepted between consecutive equilibria of a branch; a longer jump
/// means the solve left the branch (θ is periodic), so the step is bisected instead.
const MAX_JUMP_RAD: f64 = 0.5;

/// The last accepted equilibria of a branch, for the predictor.
struct Branch {
    m: f64,
    eq: Equilibrium,
    previous: Option<(f64, Vector3<f64>)>,
}

impl Branch {
    /// Tangent predictor dq = K⁻¹ dM, with a second-order correction through the previous point
    /// kept only when it lowers the residual. Out of neutral, Newton starts from neutral itself:
    /// there every cable and contact sits at its kink, and the one-sided tangent stiffness
    /// sends the guess deep into the exponential and Hertz branches (10⁴ times the load's
    /// residual), from which Newton crawls back.
    fn predict(&self, model: &PlanarModel, m: f64) -> (Guess, u32) {
        if self.m == 0.0 {
            return (Guess::at(self.eq.q), 0);
        }
        let h = m - self.m;
        // ∂r/∂M = (0, 0, −1000) N·mm per N·m, so K dq = (0, 0, 1000) dM.
        let Some(tangent) = solve3(&self.eq.jacobian, &Vector3::new(0.0, 0.0, 1000.0)) else {
            return (Guess::at(self.eq.q), 0);
        };
        let linear = self.eq.q + tangent * h;
        let Some((m_prev, q_prev)) = self.previous else { return (Guess::at(linear), 0) };
        let s = m_prev - self.m;
        let curvature = (q_prev - self.eq.q - tangent * s) / (s * s);
        let quadratic = linear + curvature * (h * h);
        // The second-order predictor, kept only when it lowers the residual of the linear one.
        // When it already leaves less than 1 % of the load step unbalanced, it is kept without
        // evaluating the linear one.
        let quad = model.residual_and_jacobian(&quadratic, m);
        if residual_l1(&quad.0) <= 0.01 * 1000.0 * h.abs() {
            return (Guess { q: quadratic, evaluated: Some(quad) }, 1);
        }
        let lin = model.residual_and_jacobian(&linear, m);
        let guess = if residual_l1(&quad.0) < residual_l1(&lin.0) {
            Guess { q: quadratic, evaluated: Some(quad) }
        } else {
            Guess { q: linear, evaluated: Some(lin) }
        };
        (guess, 2)
    }
}

/// Runs a sweep. Every load gets a point; loads that fail are marked, never dropped.
pub fn sweep(model: &PlanarModel, spec: &SweepSpec, solver: &EquilibriumSolver) -> Sweep {
    let loads = spec.loads();
    let neutral = solver.solve(model, 0.0, Vector3::zeros());
    let mut points: Vec<Option<SweepPoint>> = vec![None; loads.len()];
    let mut up: Vec<usize> = (0..loads.len()).filter(|&i| loads[i] >= 0.0).collect();
    let mut down: Vec<usize> = (0..loads.len()).filter(|&i| loads[i] < 0.0).collect();
    up.sort_by(|&a, &b| loads[a].total_cmp(&loads[b]));
    down.sort_by(|&a, &b| loads[b].total_cmp(&loads[a]));
    for branch_indices in [up, down] {
        let mut branch = neutral.ok().map(|eq| Branch { m: 0.0, eq, previous: None });
        for i in branch_indices {
            let target = loads[i];
            points[i] = Some(match branch.as_mut() {
                Some(b) => advance(model, solver, b, target),
                None => SweepPoint {
                    m_ext_nm: target,
                    accepted: false,
                    q: Vector3::repeat(f64::NAN),
                    residual_l1: f64::NAN,
                    iterations: 0,
                    evaluations: 0,
                    bisections: 0,
                    method: Method::Newton,
                },
            });
        }
    }
    Sweep { points: points.into_iter().map(|p| p.expect("every load is visited")).collect() }
}

/// Moves a branch to `target`, halving the step while a solve fails.
fn advance(model: &PlanarModel, solver: &EquilibriumSolver, branch: &mut Branch, target: f64) -> SweepPoint {
    let (mut iterations, mut evaluations, mut bisections) = (0, 0, 0);
    let mut goal = target;
    let mut method = Method::Newton;
    loop {
        let (guess, spent) = branch.predict(model, goal);
        evaluations += spent;
        let attempt = if bisections < NEWTON_ONLY_BISECTIONS {
            solver.newton_from(model, goal, guess)
        } else {
            solver.solve_from(model, goal, guess)
        };
        let solved = attempt.and_then(|eq| {
            if (eq.q[0] - branch.eq.q[0]).abs() <= MAX_JUMP_RAD {
                Ok(eq)
            } else {
                Err(Failure {
                    best_q: eq.q,
                    best_residual_l1: residual_l1(&eq.residual),
                    iterations: eq.iterations,
                    evaluations: eq.evaluations,
                })
            }
        });
        match solved {
            Ok(eq) => {
                iterations += eq.iterations;
                evaluations += eq.evaluations;
                if eq.method == Method::LevenbergMarquardt {
                    method = eq.method;
                }
                branch.previous = Some((branch.m, branch.eq.q));
                branch.m = goal;
                branch.eq = eq;
                if goal == target {
                    return SweepPoint {
                        m_ext_nm: target,
                        accepted: true,
                        q: eq.q,
                        residual_l1: residual_l1(&eq.residual),
                        iterations,
                        evaluations,
                        bisections,
                        method,
                    };
                }
                goal = target;
            }
            Err(failure) => {
                iterations += failure.iterations;
                evaluations += failure.evaluations;
                if bisections == MAX_BISECTIONS {
                    return SweepPoint {
                        m_ext_nm: target,
                        accepted: false,
                        q: failure.best_q,
                        residual_l1: failure.best_residual_l1,
                        iterations,
                        evaluations,
                        bisections,
                        method,
                    };
                }
                bisections += 1;
                goal = branch.m + (goal - branch.m) / 2.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loads_are_the_nearest_doubles_of_the_decimal_steps() {
        let loads = SweepSpec { from_nm: -5.0, to_nm: 5.0, steps: 51 }.loads();
        assert_eq!((loads[0], loads[24], loads[25], loads[50]), (-5.0, -0.2, 0.0, 5.0));
        let loads = SweepSpec { from_nm: -0.2, to_nm: 0.2, steps: 51 }.loads();
        assert_eq!((loads[0], loads[25], loads[26], loads[50]), (-0.2, 0.0, 0.008, 0.2));
    }

    #[test]
    fn invalid_ranges_are_named() {
        let e = SweepSpec { from_nm: 1.0, to_nm: 1.0, steps: 5 }.validate("cli").unwrap_err();
        assert!(e.to_string().contains("`to_nm` = 1"), "{e}");
        let e = SweepSpec { from_nm: f64::NAN, to_nm: 1.0, steps: 5 }.validate("cli").unwrap_err();
        assert!(e.to_string().contains("from_nm"), "{e}");
        assert!(SweepSpec { from_nm: 0.0, to_nm: 1.0, steps: 1 }.validate("cli").is_err());
    }
}
