//! The solver driver (`solver::driver::fit`) on hand-made problems and the Moré–Garbow–Hillstrom
//! problems of `certify::mgh`: every solver kind, a singular normal matrix, multi-start.

use talus::certify::mgh;
use talus::solver::driver::{fit, MultiStart, SolverKind, SolverSettings};
use talus::solver::dual::AutoDiff;
use talus::solver::parameters::ParamSpec;
use talus::solver::parameters::Parameterization;
use talus::solver::statistics::Sigma;

fn problem(number: u32) -> mgh::Problem {
    mgh::problems().into_iter().find(|p| p.number == number).unwrap()
}

fn specs(x0: &[f64]) -> Parameterization {
    Parameterization::new(x0.iter().enumerate().map(|(i, &v)| ParamSpec::free(format!("x{i}"), v)).collect()).unwrap()
}

#[test]
fn every_solver_kind_minimises_rosenbrock_with_the_same_report() {
    let p = problem(1);
    for kind in [SolverKind::Lm, SolverKind::GaussNewton, SolverKind::TrustRegion, SolverKind::NelderMead] {
        let settings = SolverSettings { kind, ftol: 1e-14, max_iterations: 5000, ..SolverSettings::default() };
        let out = fit(AutoDiff(p.clone()), &specs(&p.x0), &settings, None, Sigma::Relative).unwrap();
        assert_eq!(out.termination.solver, kind);
        assert!(out.evaluations > 0, "{kind:?}");
        let tol = if kind == SolverKind::NelderMead { 1e-3 } else { 1e-6 };
        assert!(
            (out.params[0] - 1.0).abs() < tol && (out.params[1] - 1.0).abs() < tol,
            "{kind:?}: {:?} {:?}",
            out.params,
            out.termination
        );
    }
}

/// f = (x0 − 1, x0 − 2): x1 does not enter, so JᵀJ is singular everywhere.
#[derive(Clone)]
struct Degenerate;

impl talus::solver::dual::Residuals for Degenerate {
    fn n_params(&self) -> usize {
        2
    }
    fn n_residuals(&self) -> usize {
        2
    }
    fn eval<T: talus::solver::dual::Real>(&self, x: &[T], out: &mut [T]) {
        out[0] = x[0] - 1.0 + x[1] * 0.0;
        out[1] = x[0] - 2.0;
    }
}

#[test]
fn gauss_newton_on_a_singular_normal_matrix_stops_with_its_state() {
    let settings = SolverSettings { kind: SolverKind::GaussNewton, ..SolverSettings::default() };
    let out = fit(AutoDiff(Degenerate), &specs(&[0.3, 0.7]), &settings, None, Sigma::Relative).unwrap();
    assert_eq!((out.termination.code.as_ref(), out.termination.converged), ("aborted", false), "{out:?}");
    assert_eq!(out.params, vec![0.3, 0.7]);
    assert!(matches!(out.statistics.uncertainty, talus::solver::statistics::Uncertainty::NotEstimable { .. }));
    // LM handles the same problem: x0 = 1.5, x1 untouched.
    let out =
        fit(AutoDiff(Degenerate), &specs(&[0.3, 0.7]), &SolverSettings::default(), None, Sigma::Relative).unwrap();
    assert!((out.params[0] - 1.5).abs() < 1e-12 && out.params[1] == 0.7 && out.termination.converged);
}

#[test]
fn multistart_finds_the_global_minimum_of_freudenstein_roth() {
    let p = problem(2);
    let params = Parameterization::new(vec![
        ParamSpec::free("x1", 0.5).bounded(-20.0, 20.0),
        ParamSpec::free("x2", -2.0).bounded(-10.0, 10.0),
    ])
    .unwrap();
    let settings = SolverSettings { multistart: Some(MultiStart { starts: 20, seed: 3 }), ..SolverSettings::default() };
    let out = fit(AutoDiff(p), &params, &settings, None, Sigma::Relative).unwrap();
    assert!(out.rss < 1e-20, "{:?}", out.minima);
    assert!((out.params[0] - 5.0).abs() < 1e-8 && (out.params[1] - 4.0).abs() < 1e-8);
    assert!(out.minima.len() >= 2, "the local minimum 48.98 is reported too: {:?}", out.minima);
    assert!(out.minima.iter().any(|m| (m.rss - 48.9842).abs() < 1e-3));
    let again = fit(AutoDiff(problem(2)), &params, &settings, None, Sigma::Relative).unwrap();
    assert_eq!(out, again, "seeded: identical");
}

#[test]
fn a_bound_that_binds_is_reported() {
    // Rosenbrock with x1 <= 0.5: the constrained minimum sits on the bound.
    let p = problem(1);
    let params = Parameterization::new(vec![
        ParamSpec::free("x1", -1.2).bounded(f64::NEG_INFINITY, 0.5),
        ParamSpec::free("x2", 1.0),
    ])
    .unwrap();
    let out = fit(AutoDiff(p), &params, &SolverSettings::default(), None, Sigma::Relative).unwrap();
    assert!((out.params[0] - 0.5).abs() < 1e-6, "{:?}", out.params);
    assert_eq!(out.active_bounds, vec!["x1 <= 0.5".to_string()]);
}
