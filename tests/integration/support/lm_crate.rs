//! An adapter that runs the `levenberg-marquardt` crate (rust-cv, a MINPACK port) on talus's
//! least-squares problems, for cross-checks.

use levenberg_marquardt::{LeastSquaresProblem as LmCrateProblem, LevenbergMarquardt as LmCrate};
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use talus::calibration::ligament::{FitReport, GroupFitProblem};
use talus::calibration::{calibrate, Bound, Bounds, CalibrationSettings};
use talus::geometry::atlas::Atlas;
use talus::solver::driver::SolverSettings;
use talus::solver::lm::LeastSquaresProblem;

struct Adapter<O> {
    problem: O,
    x: DVector<f64>,
}

impl<O: LeastSquaresProblem> LmCrateProblem<f64, Dyn, Dyn> for Adapter<O> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.problem.apply(&self.x).ok()
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.problem.jacobian(&self.x).ok()
    }
}

/// What the crate reached: parameters and residual evaluations.
pub struct CrateResult {
    pub x: DVector<f64>,
    pub evaluations: usize,
}

/// Runs the crate with MINPACK's step bound 100 and tolerances `tol`.
pub fn solve<O: LeastSquaresProblem>(problem: O, x0: DVector<f64>, tol: f64) -> CrateResult {
    let solver = LmCrate::new().with_ftol(tol).with_xtol(tol).with_gtol(0.0).with_patience(10_000);
    let (adapter, report) = solver.minimize(Adapter { problem, x: x0 });
    CrateResult { x: adapter.x, evaluations: report.number_of_evaluations }
}

/// The bundled atlas calibrated without bounds (so that both solvers see the same problem),
/// with each ligament's fit problem and literature start.
pub fn ligament_problems(atlas: &Atlas, separable: bool) -> Vec<(FitReport, GroupFitProblem, DVector<f64>)> {
    let open = Bound { lower: None, upper: None };
    let settings = CalibrationSettings {
        bounds: Bounds { a: open, b: open },
        solver: SolverSettings { separable, ..SolverSettings::default() },
        ..CalibrationSettings::default()
    };
    let c = calibrate(atlas, &settings).expect("calibration");
    c.targets
        .ligaments
        .iter()
        .zip(c.fits.iter().zip(&atlas.ligaments))
        .map(|(t, (fit, spec))| {
            let problem = GroupFitProblem::single(
                settings.law,
                t.points.iter().map(|p| p.strain_2d).collect(),
                t.points.iter().map(|p| p.force_3d_sag).collect(),
            );
            (fit.clone(), problem, DVector::from_vec(vec![spec.a, spec.b]))
        })
        .collect()
}
