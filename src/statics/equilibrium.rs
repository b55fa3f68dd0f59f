//! Static equilibrium of the TCS under an external moment (Eq. 19): damped Newton with a
//! backtracking line search on static-size types, and, where Newton cannot start (free play,
//! kinks, folds), the scan of the reduced moment of [`super::bracket`].

use nalgebra::{Matrix3, Vector3};

use super::model::{residual_l1, PlanarLoad, PlanarModel};
pub use super::outcome::{Equilibrium, Failure, FailureReason, Method};

pub use crate::equilibrium::Newton;
use crate::equilibrium::NewtonSettings;

/// Damped Newton settings, built with validating `with_*` methods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EquilibriumSolver {
    newton: NewtonSettings,
    min_damping: f64,
    bracketing: bool,
}

impl Default for EquilibriumSolver {
    fn default() -> Self {
        EquilibriumSolver { newton: NewtonSettings::paper(30), min_damping: 1e-10, bracketing: true }
    }
}

/// A starting pose, with its residual and Jacobian when the caller has them already (the
/// sweep's predictor evaluates its candidates), so that Newton does not evaluate it again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Guess {
    /// The pose.
    pub q: Vector3<f64>,
    /// Residual and Jacobian at q, if known.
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
pub(crate) fn solve3(j: &Matrix3<f64>, b: &Vector3<f64>) -> Option<Vector3<f64>> {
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

impl Newton for EquilibriumSolver {
    fn newton_settings(&mut self) -> &mut NewtonSettings {
        &mut self.newton
    }
}

impl EquilibriumSolver {
    /// The paper's acceptance (|ΣFx| + |ΣFy| + |ΣM| < 1e-10) with bracketing on.
    pub fn new() -> Self {
        Self::default()
    }

    #[cfg(test)]
    /// Whether to scan the reduced moment when Newton fails (on by default; off leaves the
    /// loads Newton cannot reach unaccepted).
    pub(crate) fn with_bracketing(mut self, on: bool) -> Self {
        self.bracketing = on;
        self
    }

    /// Whether the reduced-moment scan backs Newton up.
    pub fn bracketing(&self) -> bool {
        self.bracketing
    }

    /// The acceptance threshold on |ΣFx| + |ΣFy| + |ΣM|.
    pub fn tolerance(&self) -> f64 {
        self.newton.tolerance
    }

    /// Damped Newton from q0 alone; Err carries the best point when it stalls.
    pub fn newton(
        &self,
        model: &PlanarModel,
        external: &PlanarLoad,
        q0: Vector3<f64>,
    ) -> std::result::Result<Equilibrium, Failure> {
        self.newton_from(model, external, Guess::at(q0))
    }

    /// Damped Newton from a guess whose residual and Jacobian may already be known.
    fn newton_from(
        &self,
        model: &PlanarModel,
        external: &PlanarLoad,
        guess: Guess,
    ) -> std::result::Result<Equilibrium, Failure> {
        let q0 = guess.q;
        let (mut evaluations, (mut r, mut jac)) = match guess.evaluated {
            Some(e) => (0, e),
            None => (1, model.residual_and_jacobian(&q0, external)),
        };
        let mut q = q0;
        let mut damping: f64 = 1.0;
        for iteration in 0..=self.newton.max_iterations {
            let l1 = residual_l1(&r);
            if l1 < self.newton.tolerance {
                return Ok(Equilibrium {
                    q,
                    residual: r,
                    jacobian: jac,
                    iterations: iteration,
                    evaluations,
                    method: Method::Newton,
                });
            }
            let spent = evaluations;
            let failure = move |reason| Failure {
                best_q: q,
                best_residual_l1: l1,
                iterations: iteration,
                evaluations: spent,
                reason,
            };
            if !l1.is_finite() {
                return Err(failure(FailureReason::NonFinite));
            }
            if iteration == self.newton.max_iterations {
                return Err(failure(FailureReason::BudgetExhausted));
            }
            let Some(mut dq) = solve3(&jac, &-r) else { return Err(failure(FailureReason::Stalled)) };
            // Trust the linearisation only so far: θ is periodic and the cables kink at slack.
            let reach =
                (dq[0].abs() / self.newton.max_step[0]).max(dq.fixed_rows::<2>(1).norm() / self.newton.max_step[1]);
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
                let (rt, jt) = model.residual_and_jacobian(&trial, external);
                evaluations += 1;
                let mt = rt.norm_squared();
                if mt.is_finite() && mt <= (1.0 - 2e-4 * alpha) * merit {
                    (q, r, jac) = (trial, rt, jt);
                    damping = alpha;
                    break;
                }
                alpha *= 0.5;
                if alpha < self.min_damping {
                    return Err(failure(FailureReason::Stalled));
                }
            }
        }
        unreachable!("the loop returns at its last iteration")
    }

    /// Equilibrium under the external load from the guess q0.
    pub fn solve(
        &self,
        model: &PlanarModel,
        external: &PlanarLoad,
        q0: Vector3<f64>,
    ) -> std::result::Result<Equilibrium, Failure> {
        self.solve_from(model, external, Guess::at(q0))
    }

    /// As [`EquilibriumSolver::solve`], from a guess whose evaluation may be known: Newton,
    /// then the reduced-moment scan from the guess's pose.
    fn solve_from(
        &self,
        model: &PlanarModel,
        external: &PlanarLoad,
        guess: Guess,
    ) -> std::result::Result<Equilibrium, Failure> {
        match self.newton_then_scan(model, external, guess, guess.q, |_| Some(())) {
            Ok(solved) => Ok(solved.equilibrium),
            Err(Unsolved { scan: Some(f), .. }) => Err(f),
            // Newton's equilibrium is always kept here: only its failure comes back unsolved.
            Err(Unsolved { newton, .. }) => newton,
        }
    }

    /// Newton from `guess`, kept if `keep` returns something for its equilibrium; otherwise
    /// (with bracketing on) the reduced-moment scan from `scan_from`. The iterations and
    /// evaluations of a scan include Newton's. What a sweep follows a branch with: it keeps
    /// only an equilibrium on its branch and scans from the branch's last pose.
    // Unsolved carries Newton's equilibrium (184 bytes): returned once per load, on the stack;
    // a Box would allocate on every failed load.
    #[allow(clippy::result_large_err)]
    pub(crate) fn newton_then_scan<T>(
        &self,
        model: &PlanarModel,
        external: &PlanarLoad,
        guess: Guess,
        scan_from: Vector3<f64>,
        keep: impl Fn(&Equilibrium) -> Option<T>,
    ) -> std::result::Result<Solved<T>, Unsolved> {
        let newton = self.newton_from(model, external, guess);
        if let Ok(eq) = &newton {
            if let Some(kept) = keep(eq) {
                return Ok(Solved { equilibrium: *eq, snapped: false, kept: Some(kept) });
            }
        }
        if !self.bracketing {
            return Err(Unsolved { newton, scan: None });
        }
        let (iterations, evaluations) = match &newton {
            Ok(eq) => (eq.iterations, eq.evaluations),
            Err(f) => (f.iterations, f.evaluations),
        };
        match super::bracket::bracket(model, external, scan_from, self.newton.tolerance) {
            Ok(found) => Ok(Solved {
                equilibrium: Equilibrium {
                    iterations: found.equilibrium.iterations + iterations,
                    evaluations: found.equilibrium.evaluations + evaluations,
                    ..found.equilibrium
                },
                snapped: found.snapped,
                kept: None,
            }),
            Err(f) => Err(Unsolved {
                newton,
                scan: Some(Failure {
                    iterations: f.iterations + iterations,
                    evaluations: f.evaluations + evaluations,
                    ..f
                }),
            }),
        }
    }
}

/// An equilibrium that [`EquilibriumSolver::newton_then_scan`] accepted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Solved<T> {
    /// The equilibrium; its method says whether Newton or the scan found it, and its counts
    /// include Newton's when the scan did.
    pub equilibrium: Equilibrium,
    /// The scan reached it by snap-through (see [`super::bracket::Bracketed::snapped`]).
    pub snapped: bool,
    /// What `keep` returned for Newton's equilibrium; None when the scan found it.
    pub kept: Option<T>,
}

/// Why [`EquilibriumSolver::newton_then_scan`] found no equilibrium: Newton's outcome (an
/// equilibrium it did not keep, or its failure) and the scan's failure, if it ran.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Unsolved {
    /// What Newton ended with.
    pub newton: std::result::Result<Equilibrium, Failure>,
    /// The scan's failure (its counts include Newton's), if bracketing was on.
    pub scan: Option<Failure>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::equilibrium::ACCEPT_TOL;
    use crate::model::cable::Cable;
    use crate::model::contact::Contact;
    use crate::model::law::Law;
    use nalgebra::Vector2;

    /// A ball in a socket at the origin and two opposed cables taut at neutral's both sides:
    /// one rotation pulls CCW, the other CW, so the joint is stiff both ways.
    fn stiff_joint() -> PlanarModel {
        PlanarModel {
            cables: vec![
                Cable::new("CCW", Vector2::new(-10.0, 30.0), Vector2::new(10.0, 30.0), Law::Funk, [2.0, 30.0]).unwrap(),
                Cable::new("CW", Vector2::new(10.0, -30.0), Vector2::new(-10.0, -30.0), Law::Funk, [2.0, 30.0])
                    .unwrap(),
            ],
            contacts: vec![Contact::new("ball", Vector2::zeros(), Vector2::zeros(), 20.0, 19.9, 10.0, 0.46).unwrap()],
        }
    }

    #[test]
    fn newton_reaches_the_equilibrium_the_balance_at_its_angle_confirms() {
        let m = stiff_joint();
        let eq = EquilibriumSolver::new().solve(&m, &PlanarLoad::moment(1.0), Vector3::new(-0.05, 0.0, 0.0)).unwrap();
        assert_eq!(eq.method, Method::Newton);
        assert!(residual_l1(&m.residual(&eq.q, &PlanarLoad::moment(1.0))) < ACCEPT_TOL);
        // +1 N·m is plantarflexion: a negative rotation about z.
        assert!(eq.q[0] < 0.0);
        // Holding the TCS at that angle takes exactly that moment.
        let held =
            super::super::angle::balance_at(&m, eq.q[0], Vector2::zeros(), &PlanarLoad::default(), 1e-12).unwrap();
        assert!((held.reaction_moment_nm() - 1.0).abs() < 1e-12, "{}", held.reaction_moment_nm());
        assert!((held.q - eq.q).norm() < 1e-9);
    }

    #[test]
    fn a_singular_tangent_stalls_newton_and_the_scan_takes_over() {
        // Neutral of a lone ball in its socket with one cable slackening one way: under a moment
        // toward the slack side Newton's tangent is singular; the scan crosses the free play.
        let m = super::super::fixtures::ball_and_cable();
        let newton = EquilibriumSolver::new().newton(&m, &PlanarLoad::moment(-0.05), Vector3::zeros()).unwrap_err();
        assert_eq!(newton.reason, FailureReason::Stalled);
        let eq = EquilibriumSolver::new().solve(&m, &PlanarLoad::moment(-0.05), Vector3::zeros()).unwrap();
        assert_eq!(eq.method, Method::Bracketing);
        assert!(residual_l1(&m.residual(&eq.q, &PlanarLoad::moment(-0.05))) < ACCEPT_TOL && eq.q[0] > 0.6);
        let off = EquilibriumSolver::new()
            .with_bracketing(false)
            .solve(&m, &PlanarLoad::moment(-0.05), Vector3::zeros())
            .unwrap_err();
        assert_eq!(off.reason, FailureReason::Stalled);
    }

    #[test]
    fn an_exhausted_budget_says_so_and_never_reports_its_best_point_as_a_result() {
        let m = stiff_joint();
        let solver = EquilibriumSolver::new().with_max_iterations(1).unwrap();
        let f = solver.newton(&m, &PlanarLoad::moment(4.0), Vector3::new(-0.02, 0.0, 0.0)).unwrap_err();
        assert_eq!((f.reason, f.iterations), (FailureReason::BudgetExhausted, 1));
        assert!(f.best_residual_l1 >= ACCEPT_TOL);
        assert!(EquilibriumSolver::new().with_max_iterations(0).is_err());
        assert!(EquilibriumSolver::new().with_tolerance(f64::NAN).is_err());
    }

    #[test]
    fn solve3_refuses_a_singular_matrix() {
        let j = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0);
        assert_eq!(solve3(&j, &Vector3::new(1.0, 1.0, 1.0)), None);
        let j = Matrix3::new(2.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 8.0);
        assert_eq!(solve3(&j, &Vector3::new(2.0, 4.0, 8.0)), Some(Vector3::new(1.0, 1.0, 1.0)));
    }
}
