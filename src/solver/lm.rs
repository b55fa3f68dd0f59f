//! Levenberg–Marquardt as Moré's scaled trust region (Moré 1978; MINPACK `lmder`, the solver
//! behind SciPy's `curve_fit`), written as an argmin [`Solver`]. argmin 0.11 has none
//! (argmin-rs/argmin#591).
//!
//! The trust-region subproblem min ‖J p + f‖ s.t. ‖D p‖ ≤ Δ is solved on the SVD of the scaled
//! Jacobian J D⁻¹ (one-sided Jacobi, computed once per Jacobian), with Moré's safeguarded
//! Newton iteration on the Levenberg parameter; the step-bound, ratio and convergence tests are
//! MINPACK's.

use argmin::core::{
    Error as ArgminError, Executor, IterState, Jacobian, Operator, Problem, Solver, State, TerminationReason,
    TerminationStatus, KV,
};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{count_setting, positive_setting, Error, Result};

/// A nonlinear least-squares problem: residuals f(x) and their Jacobian ∂f/∂x.
pub trait LeastSquaresProblem:
    Operator<Param = DVector<f64>, Output = DVector<f64>> + Jacobian<Param = DVector<f64>, Jacobian = DMatrix<f64>>
{
}

impl<T> LeastSquaresProblem for T where
    T: Operator<Param = DVector<f64>, Output = DVector<f64>> + Jacobian<Param = DVector<f64>, Jacobian = DMatrix<f64>>
{
}

/// argmin state used by the least-squares solvers.
pub(crate) type LsState = IterState<DVector<f64>, (), DMatrix<f64>, (), DVector<f64>, f64>;

/// Why the solver stopped (MINPACK's `info`, plus the cases MINPACK folds elsewhere).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum LmTermination {
    /// The residuals are exactly zero.
    ZeroResidual,
    /// Actual and predicted relative reductions of ‖f‖² are both at most `ftol` (info 1).
    Ftol,
    /// The relative change of the scaled parameters is at most `xtol` (info 2).
    Xtol,
    /// Both of the above (info 3).
    FtolAndXtol,
    /// f is orthogonal to every Jacobian column to within `gtol` (info 4).
    Gtol,
    /// No further reduction of ‖f‖² is possible in double precision (info 6).
    FtolAtMachinePrecision,
    /// No further improvement of x is possible in double precision (info 7).
    XtolAtMachinePrecision,
    /// f is orthogonal to the Jacobian columns to machine precision (info 8).
    GtolAtMachinePrecision,
    /// The evaluation budget ran out (info 5): not converged.
    MaxEvaluations,
    /// argmin's iteration budget ran out: not converged.
    MaxIterations,
}

impl LmTermination {
    /// Whether the solver stopped at a stationary point rather than on a budget.
    pub fn converged(self) -> bool {
        !matches!(self, LmTermination::MaxEvaluations | LmTermination::MaxIterations)
    }

    /// The identifier in files (the serde name).
    pub fn code(self) -> &'static str {
        match self {
            LmTermination::ZeroResidual => "zero-residual",
            LmTermination::Ftol => "ftol",
            LmTermination::Xtol => "xtol",
            LmTermination::FtolAndXtol => "ftol-and-xtol",
            LmTermination::Gtol => "gtol",
            LmTermination::FtolAtMachinePrecision => "ftol-at-machine-precision",
            LmTermination::XtolAtMachinePrecision => "xtol-at-machine-precision",
            LmTermination::GtolAtMachinePrecision => "gtol-at-machine-precision",
            LmTermination::MaxEvaluations => "max-evaluations",
            LmTermination::MaxIterations => "max-iterations",
        }
    }

    /// A sentence for reports.
    pub fn text(self) -> &'static str {
        match self {
            LmTermination::ZeroResidual => "residuals are exactly zero",
            LmTermination::Ftol => "relative reduction of the sum of squares below ftol",
            LmTermination::Xtol => "relative step below xtol",
            LmTermination::FtolAndXtol => "relative reduction below ftol and relative step below xtol",
            LmTermination::Gtol => "residual orthogonal to the Jacobian within gtol",
            LmTermination::FtolAtMachinePrecision => "no further reduction possible in double precision",
            LmTermination::XtolAtMachinePrecision => "no further improvement of x possible in double precision",
            LmTermination::GtolAtMachinePrecision => "residual orthogonal to the Jacobian to machine precision",
            LmTermination::MaxEvaluations => "evaluation budget exhausted (not converged)",
            LmTermination::MaxIterations => "iteration budget exhausted (not converged)",
        }
    }
}

/// An error raised inside an argmin run.
fn solver_error(message: impl std::fmt::Display) -> ArgminError {
    ArgminError::msg(message.to_string())
}

/// A failure of [`LevenbergMarquardt::minimize_scalar`].
fn scalar_failure(message: impl Into<String>) -> Error {
    Error::numerical("Levenberg–Marquardt on one parameter", message)
}

/// Smallest positive normal double, MINPACK's `dwarf`.
const DWARF: f64 = f64::MIN_POSITIVE;

/// The solver: tolerances as in MINPACK, configured with validating `with_*` builders.
#[derive(Clone, Debug)]
pub struct LevenbergMarquardt {
    tol: Tolerances,
    work: Option<Work>,
    termination: Option<LmTermination>,
}

/// MINPACK's tolerances and budget, and its initial step bound.
#[derive(Clone, Copy, Debug)]
struct Tolerances {
    ftol: f64,
    xtol: f64,
    gtol: f64,
    max_evaluations: u64,
    step_bound: f64,
}

/// Iteration state that argmin's `IterState` has no place for.
#[derive(Clone, Debug)]
struct Work {
    x: DVector<f64>,
    f: DVector<f64>,
    fnorm: f64,
    diag: DVector<f64>,
    delta: f64,
    par: f64,
    xnorm: f64,
    evaluations: u64,
    jacobian_evaluations: u64,
    first: bool,
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        let tol = f64::EPSILON.sqrt();
        LevenbergMarquardt {
            tol: Tolerances { ftol: tol, xtol: tol, gtol: 0.0, max_evaluations: 10_000, step_bound: 1.0 },
            work: None,
            termination: None,
        }
    }
}

fn check_tolerance(setting: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::Config { setting, value: value.to_string(), reason: "must be finite and >= 0" })
    }
}

impl LevenbergMarquardt {
    /// MINPACK's defaults, ftol = xtol = √ε and gtol = 0, with 10 000 evaluations and an
    /// initial step bound of 1 × ‖D x0‖ rather than MINPACK's 100: with 100 the first step of
    /// NIST BoxBOD from start 1 runs off to b2 → ∞ (as SciPy's does), with 1 all 54 NIST runs
    /// certify and the MGH problems cost no more.
    pub fn new() -> Self {
        Self::default()
    }

    /// Relative reduction of ‖f‖² below which the solver stops.
    pub fn with_ftol(mut self, ftol: f64) -> Result<Self> {
        self.tol.ftol = check_tolerance("ftol", ftol)?;
        Ok(self)
    }

    /// Relative scaled step below which the solver stops.
    pub fn with_xtol(mut self, xtol: f64) -> Result<Self> {
        self.tol.xtol = check_tolerance("xtol", xtol)?;
        Ok(self)
    }

    /// Cosine between f and the Jacobian columns below which the solver stops.
    pub fn with_gtol(mut self, gtol: f64) -> Result<Self> {
        self.tol.gtol = check_tolerance("gtol", gtol)?;
        Ok(self)
    }

    /// Budget of residual evaluations.
    pub fn with_max_evaluations(mut self, n: u64) -> Result<Self> {
        self.tol.max_evaluations = count_setting("max_evaluations", n)?;
        Ok(self)
    }

    /// Initial trust radius as a multiple of ‖D x0‖ (MINPACK's `factor`; 100 reproduces MINPACK).
    pub fn with_step_bound(mut self, factor: f64) -> Result<Self> {
        self.tol.step_bound = positive_setting("step_bound", factor)?;
        Ok(self)
    }

    /// Why the last run stopped.
    pub fn termination(&self) -> Option<LmTermination> {
        self.termination
    }

    fn finish(&mut self, state: LsState, reason: LmTermination) -> LsState {
        self.termination = Some(reason);
        state
    }
}

/// Solves the scaled trust-region subproblem on the SVD (s, c = Uᵀf) of J D⁻¹: returns the
/// Levenberg parameter and writes the step's coordinates in the right singular basis into `a`
/// (Moré's lmpar).
fn lmpar(s: &[f64], c: &[f64], n: usize, delta: f64, par0: f64, rank_tol: f64, a: &mut [f64]) -> f64 {
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let rank = s.iter().filter(|&&si| si > rank_tol).count();
    for i in 0..s.len() {
        a[i] = if s[i] > rank_tol { -c[i] / s[i] } else { 0.0 };
    }
    let mut dxnorm = norm(a);
    let mut fp = dxnorm - delta;
    if fp <= 0.1 * delta {
        return 0.0;
    }
    let mut parl = 0.0;
    if rank == n {
        let sum: f64 = s.iter().zip(c.iter()).map(|(si, ci)| ci * ci / si.powi(4)).sum();
        parl = fp / (delta * sum / (dxnorm * dxnorm));
    }
    let gnorm = s.iter().zip(c).map(|(si, ci)| (si * ci).powi(2)).sum::<f64>().sqrt();
    let mut paru = gnorm / delta;
    if paru == 0.0 {
        paru = DWARF / delta.min(0.1);
    }
    let mut par = par0.max(parl).min(paru);
    if par == 0.0 {
        par = gnorm / dxnorm;
    }
    for iter in 1..=10 {
        if par == 0.0 {
            par = DWARF.max(0.001 * paru);
        }
        for i in 0..s.len() {
            a[i] = -s[i] * c[i] / (s[i] * s[i] + par);
        }
        dxnorm = norm(a);
        let previous = fp;
        fp = dxnorm - delta;
        if fp.abs() <= 0.1 * delta || (parl == 0.0 && fp <= previous && previous < 0.0) || iter == 10 {
            break;
        }
        let ysq: f64 =
            (0..s.len()).map(|i| (s[i] * c[i]).powi(2) / (s[i] * s[i] + par).powi(3)).sum::<f64>() / (dxnorm * dxnorm);
        let parc = fp / (delta * ysq);
        if fp > 0.0 {
            parl = parl.max(par);
        } else if fp < 0.0 {
            paru = paru.min(par);
        }
        par = parl.max(par + parc);
    }
    par
}

/// Moré's trust radius Δ and Levenberg parameter λ, updated after every trial step.
#[derive(Clone, Copy, Debug)]
struct Region {
    delta: f64,
    par: f64,
}

/// How a trial step fared: MINPACK's actual and predicted relative reductions of ‖f‖² and
/// their ratio; the step is accepted when the ratio reaches 1e-4.
#[derive(Clone, Copy, Debug)]
struct Judgement {
    actred: f64,
    prered: f64,
    ratio: f64,
    accepted: bool,
}

impl Region {
    /// Judges a trial step from ‖f‖ = `fnorm` to ‖f‖ = `fnorm1`, of scaled length `pnorm`
    /// with ‖J p‖ = `jp_norm`, and shrinks or widens the region (lmder after lmpar).
    fn judge(&mut self, fnorm: f64, fnorm1: f64, pnorm: f64, jp_norm: f64) -> Judgement {
        let actred = if 0.1 * fnorm1 < fnorm { 1.0 - (fnorm1 / fnorm).powi(2) } else { -1.0 };
        let temp1 = jp_norm / fnorm;
        let temp2 = self.par.sqrt() * pnorm / fnorm;
        let prered = temp1 * temp1 + 2.0 * temp2 * temp2;
        let dirder = -(temp1 * temp1 + temp2 * temp2);
        let ratio = if prered != 0.0 { actred / prered } else { 0.0 };
        if ratio <= 0.25 {
            let mut temp = if actred >= 0.0 { 0.5 } else { 0.5 * dirder / (dirder + 0.5 * actred) };
            if 0.1 * fnorm1 >= fnorm || temp < 0.1 {
                temp = 0.1;
            }
            self.delta = temp * self.delta.min(pnorm / 0.1);
            self.par /= temp;
        } else if self.par == 0.0 || ratio >= 0.75 {
            self.delta = pnorm / 0.5;
            self.par *= 0.5;
        }
        Judgement { actred, prered, ratio, accepted: ratio >= 1e-4 }
    }
}

impl Tolerances {
    /// The first trust radius: the step bound times ‖D x0‖ (the bound itself at x0 = 0).
    fn initial_radius(&self, xnorm: f64) -> f64 {
        if xnorm == 0.0 {
            self.step_bound
        } else {
            self.step_bound * xnorm
        }
    }

    /// MINPACK's stopping tests after a trial, with ‖f‖, Δ and ‖D x‖ as they stand after it.
    fn test(
        &self,
        j: &Judgement,
        fnorm: f64,
        delta: f64,
        xnorm: f64,
        gnorm: f64,
        evaluations: u64,
    ) -> Option<LmTermination> {
        let ftol_met = j.actred.abs() <= self.ftol && j.prered <= self.ftol && 0.5 * j.ratio <= 1.0;
        let xtol_met = delta <= self.xtol * xnorm;
        if fnorm == 0.0 {
            Some(LmTermination::ZeroResidual)
        } else if ftol_met && xtol_met {
            Some(LmTermination::FtolAndXtol)
        } else if ftol_met {
            Some(LmTermination::Ftol)
        } else if xtol_met {
            Some(LmTermination::Xtol)
        } else if evaluations >= self.max_evaluations {
            Some(LmTermination::MaxEvaluations)
        } else if j.actred.abs() <= f64::EPSILON && j.prered <= f64::EPSILON && 0.5 * j.ratio <= 1.0 {
            Some(LmTermination::FtolAtMachinePrecision)
        } else if delta <= f64::EPSILON * xnorm {
            Some(LmTermination::XtolAtMachinePrecision)
        } else if gnorm <= f64::EPSILON {
            Some(LmTermination::GtolAtMachinePrecision)
        } else {
            None
        }
    }
}

fn finite_norm(v: &DVector<f64>) -> f64 {
    if v.iter().all(|x| x.is_finite()) {
        v.norm()
    } else {
        f64::INFINITY
    }
}

impl<O: LeastSquaresProblem> Solver<O, LsState> for LevenbergMarquardt {
    fn name(&self) -> &str {
        "Levenberg-Marquardt (More trust region)"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: LsState,
    ) -> std::result::Result<(LsState, Option<KV>), ArgminError> {
        let mut state = state;
        let x = state.take_param().ok_or_else(|| solver_error("no initial parameters"))?;
        if x.iter().any(|v| !v.is_finite()) {
            return Err(solver_error(format!("initial parameters are not finite: {x}")));
        }
        let f = problem.apply(&x)?;
        let fnorm = finite_norm(&f);
        if !fnorm.is_finite() {
            return Err(solver_error("residuals are not finite at the initial parameters"));
        }
        self.termination = None;
        let n = x.len();
        self.work = Some(Work {
            x: x.clone(),
            f: f.clone(),
            fnorm,
            diag: DVector::from_element(n, 1.0),
            delta: 0.0,
            par: 0.0,
            xnorm: 0.0,
            evaluations: 1,
            jacobian_evaluations: 0,
            first: true,
        });
        let state = state.param(x).residuals(f).cost(0.5 * fnorm * fnorm);
        if fnorm == 0.0 {
            return Ok((self.finish(state, LmTermination::ZeroResidual), None));
        }
        Ok((state, None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        state: LsState,
    ) -> std::result::Result<(LsState, Option<KV>), ArgminError> {
        let tol = self.tol;
        let w = self.work.as_mut().ok_or_else(|| solver_error("init was not called"))?;
        let jac = problem.jacobian(&w.x)?;
        w.jacobian_evaluations += 1;
        let (m, n) = jac.shape();
        if m != w.f.len() || n != w.x.len() {
            return Err(argmin::argmin_error!(
                InvalidParameter,
                format!("Jacobian is {m}x{n}, expected {}x{}", w.f.len(), w.x.len())
            ));
        }
        if jac.iter().any(|v| !v.is_finite()) {
            return Err(solver_error(format!("Jacobian is not finite at x = {}", w.x)));
        }
        let acnorm = DVector::from_fn(n, |j, _| jac.column(j).norm());
        if w.first {
            w.diag = acnorm.map(|v| if v == 0.0 { 1.0 } else { v });
            w.xnorm = w.diag.component_mul(&w.x).norm();
            w.delta = tol.initial_radius(w.xnorm);
        }
        let jtf = jac.tr_mul(&w.f);
        let gnorm =
            (0..n).filter(|&j| acnorm[j] != 0.0).map(|j| (jtf[j] / (w.fnorm * acnorm[j])).abs()).fold(0.0, f64::max);
        if gnorm <= tol.gtol {
            return Ok((self.finish(state, LmTermination::Gtol), None));
        }
        for j in 0..n {
            w.diag[j] = w.diag[j].max(acnorm[j]);
        }
        let mut scaled = jac;
        for j in 0..n {
            let d = w.diag[j];
            scaled.column_mut(j).unscale_mut(d);
        }
        let super::svd::Svd { u, s, v } = super::svd::svd(&scaled);
        let c = u.tr_mul(&w.f);
        let rank_tol = s.max() * (m.max(n) as f64) * f64::EPSILON;
        let mut accepted = false;
        let mut termination = None;
        let mut a = DVector::zeros(s.len());
        while !accepted && termination.is_none() {
            let par = lmpar(s.as_slice(), c.as_slice(), n, w.delta, w.par, rank_tol, a.as_mut_slice());
            w.par = par;
            let z = &v * &a;
            let step = z.component_div(&w.diag);
            let x_new = &w.x + &step;
            let pnorm = z.norm();
            if w.first {
                w.delta = w.delta.min(pnorm);
            }
            let f_new = problem.apply(&x_new)?;
            w.evaluations += 1;
            let fnorm1 = finite_norm(&f_new);
            let jp_norm = s.iter().zip(a.iter()).map(|(si, ai)| (si * ai).powi(2)).sum::<f64>().sqrt();
            let mut region = Region { delta: w.delta, par: w.par };
            let judged = region.judge(w.fnorm, fnorm1, pnorm, jp_norm);
            (w.delta, w.par) = (region.delta, region.par);
            if judged.accepted {
                w.x = x_new;
                w.f = f_new;
                w.xnorm = w.diag.component_mul(&w.x).norm();
                w.fnorm = fnorm1;
                accepted = true;
            }
            termination = tol.test(&judged, w.fnorm, w.delta, w.xnorm, gnorm, w.evaluations);
        }
        w.first = false;
        let (x, f, fnorm) = (w.x.clone(), w.f.clone(), w.fnorm);
        let state = state.param(x).residuals(f).cost(0.5 * fnorm * fnorm);
        // No key-value log: building one costs allocations on every iteration of every fit.
        Ok(match termination {
            Some(reason) => (self.finish(state, reason), None),
            None => (state, None),
        })
    }

    fn terminate(&mut self, _state: &LsState) -> TerminationStatus {
        match self.termination {
            Some(t) if t.converged() => TerminationStatus::Terminated(TerminationReason::SolverConverged),
            Some(t) => TerminationStatus::Terminated(TerminationReason::SolverExit(t.text().to_string())),
            None => TerminationStatus::NotTerminated,
        }
    }
}

/// The outcome of one least-squares run.
#[derive(Clone, Debug)]
pub struct LeastSquaresResult {
    /// The parameters reached.
    pub x: DVector<f64>,
    /// Residuals there.
    pub residuals: DVector<f64>,
    /// Residual sum of squares ‖f‖².
    pub rss: f64,
    /// Jacobian evaluations (MINPACK's outer iterations).
    pub iterations: u64,
    /// Residual evaluations, the initial one included.
    pub evaluations: u64,
    /// Why it stopped.
    pub termination: LmTermination,
}

/// Runs `solver` on `problem` from `x0` through argmin's Executor, at most `max_iters` iterations.
pub fn minimize<O: LeastSquaresProblem>(
    problem: O,
    x0: DVector<f64>,
    solver: LevenbergMarquardt,
    max_iters: u64,
) -> Result<LeastSquaresResult> {
    let result = Executor::new(problem, solver)
        .configure(|s| s.param(x0).max_iters(max_iters))
        .run()
        .map_err(|e| Error::solver("Levenberg–Marquardt", e))?;
    let solver = result.solver();
    let work = solver.work.as_ref().expect("init ran");
    let termination = match (solver.termination, result.state().get_termination_reason()) {
        (Some(t), _) => t,
        (None, _) => LmTermination::MaxIterations,
    };
    Ok(LeastSquaresResult {
        x: work.x.clone(),
        residuals: work.f.clone(),
        rss: work.fnorm * work.fnorm,
        iterations: work.jacobian_evaluations,
        evaluations: work.evaluations,
        termination,
    })
}

/// A least-squares problem in one parameter whose residuals need not be stored: at x it gives
/// ‖f‖, Jᵀf and ‖J‖ in one pass, so that an accepted trial needs no second evaluation.
pub trait ScalarLeastSquares {
    /// Number of residuals m (for the rank tolerance, as for an m×1 Jacobian).
    fn n_residuals(&self) -> usize;
    /// Residual norm and derivatives at x.
    fn evaluate(&mut self, x: f64) -> ScalarEval;
    /// A bound x must stay above; a step toward it covers at most half the distance.
    fn lower_bound(&self) -> f64 {
        f64::NEG_INFINITY
    }
}

/// ‖f‖, Jᵀf and ‖J‖ at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalarEval {
    /// ‖f‖.
    pub fnorm: f64,
    /// Jᵀf.
    pub jtf: f64,
    /// ‖J‖.
    pub jnorm: f64,
}

/// The outcome of a one-parameter run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalarResult {
    /// The parameter reached.
    pub x: f64,
    /// ‖f‖ at x.
    pub fnorm: f64,
    /// Iterations.
    pub iterations: u64,
    /// Evaluations.
    pub evaluations: u64,
    /// Why it stopped.
    pub termination: LmTermination,
}

/// Solves the normal equation Jᵀf = 0 after convergence, kept step by step while |Jᵀf|
/// shrinks: at the minimum ‖f‖ is flat to rounding, so the ratio test can no longer tell a
/// better point from a worse one, while Jᵀf still can. The first step is Gauss–Newton's
/// (slope JᵀJ), later ones are secant steps on Jᵀf, which converge however large the
/// residual; this fixes the last digits independently of the path that led there.
fn polish<P: ScalarLeastSquares>(problem: &mut P, out: &mut ScalarResult, mut at: ScalarEval) {
    let mut slope = at.jnorm * at.jnorm;
    for _ in 0..POLISH_STEPS {
        if slope == 0.0 || at.jtf == 0.0 || !slope.is_finite() {
            return;
        }
        let x = out.x - at.jtf / slope;
        let next = problem.evaluate(x);
        out.evaluations += 1;
        if !(next.jtf.abs() < at.jtf.abs() && next.fnorm.is_finite()) {
            return;
        }
        slope = (next.jtf - at.jtf) / (x - out.x);
        (out.x, out.fnorm, at) = (x, next.fnorm, next);
    }
}

/// Most polishing steps.
const POLISH_STEPS: usize = 6;

impl LevenbergMarquardt {
    /// The same algorithm on one parameter, on the stack and without argmin's Executor (a
    /// ligament fit is a few steps: measured 7–8× cheaper than [`minimize`] on the same
    /// projected problem, 2.8–3.8 µs against 20.9–29.2 µs for ATT; see docs/pipeline.md): the m×1
    /// Jacobian's SVD is s = ‖J‖, c = Jᵀf/‖J‖; lmpar, the radius updates and the stopping tests
    /// are those of [`Solver::next_iter`], with D = 1; a converged run is then polished.
    pub fn minimize_scalar<P: ScalarLeastSquares>(
        &self,
        problem: &mut P,
        x0: f64,
        max_iters: u64,
    ) -> Result<ScalarResult> {
        let tol = self.tol;
        if !x0.is_finite() {
            return Err(scalar_failure(format!("initial parameter is not finite: {x0}")));
        }
        let mut at = problem.evaluate(x0);
        if !at.fnorm.is_finite() {
            return Err(scalar_failure("residuals are not finite at the initial parameter"));
        }
        let mut out = ScalarResult {
            x: x0,
            fnorm: at.fnorm,
            iterations: 0,
            evaluations: 1,
            termination: LmTermination::ZeroResidual,
        };
        if at.fnorm == 0.0 {
            return Ok(out);
        }
        let rank_scale = problem.n_residuals().max(1) as f64 * f64::EPSILON;
        // In one dimension the scaling D = 1 loses nothing (so ‖D x‖ = |x| and the step is
        // the scaled step): the first radius is the step bound times |x0| and every update is
        // relative, so the run is invariant to the units of x. MINPACK's running maximum of ‖J‖
        // (its mode 1) would shrink the radius in x's units whenever ‖J‖ grows, and crawl
        // across a plateau of ‖f‖ in steps of constant length.
        let mut region = Region { delta: tol.initial_radius(x0.abs()), par: 0.0 };
        for iteration in 0..max_iters {
            if !(at.jtf.is_finite() && at.jnorm.is_finite()) {
                return Err(scalar_failure(format!("Jacobian is not finite at x = {}", out.x)));
            }
            out.iterations += 1;
            let gnorm = if at.jnorm == 0.0 { 0.0 } else { (at.jtf / (at.fnorm * at.jnorm)).abs() };
            if gnorm <= tol.gtol {
                out.termination = LmTermination::Gtol;
                return Ok(out);
            }
            let s = at.jnorm;
            let c = if at.jnorm == 0.0 { 0.0 } else { at.jtf / at.jnorm };
            loop {
                // The step points down when c > 0; toward the bound, the region keeps at least
                // half the distance to it, so one step cannot land at the bound (B → 0 turns
                // every exponential law into a line, a plateau LM would stop on).
                let room = out.x - problem.lower_bound();
                if c > 0.0 && room > 0.0 {
                    region.delta = region.delta.min(0.5 * room);
                }
                let mut a = [0.0];
                region.par = lmpar(&[s], &[c], 1, region.delta, region.par, s * rank_scale, &mut a);
                let pnorm = a[0].abs();
                if iteration == 0 {
                    region.delta = region.delta.min(pnorm);
                }
                let x_new = out.x + a[0];
                let trial = problem.evaluate(x_new);
                out.evaluations += 1;
                let fnorm1 = if trial.fnorm.is_finite() { trial.fnorm } else { f64::INFINITY };
                let judged = region.judge(out.fnorm, fnorm1, pnorm, (s * a[0]).abs());
                if judged.accepted {
                    (out.x, out.fnorm, at) = (x_new, fnorm1, trial);
                }
                if let Some(t) = tol.test(&judged, out.fnorm, region.delta, out.x.abs(), gnorm, out.evaluations) {
                    out.termination = t;
                    if t.converged() {
                        polish(problem, &mut out, at);
                    }
                    return Ok(out);
                }
                if judged.accepted {
                    break;
                }
            }
        }
        out.termination = LmTermination::MaxIterations;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as least squares: f = (10 (x2 − x1²), 1 − x1).
    struct Rosenbrock;

    impl Operator for Rosenbrock {
        type Param = DVector<f64>;
        type Output = DVector<f64>;
        fn apply(&self, x: &DVector<f64>) -> std::result::Result<DVector<f64>, ArgminError> {
            Ok(DVector::from_vec(vec![10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]]))
        }
    }

    impl Jacobian for Rosenbrock {
        type Param = DVector<f64>;
        type Jacobian = DMatrix<f64>;
        fn jacobian(&self, x: &DVector<f64>) -> std::result::Result<DMatrix<f64>, ArgminError> {
            Ok(DMatrix::from_row_slice(2, 2, &[-20.0 * x[0], 10.0, -1.0, 0.0]))
        }
    }

    /// y = exp(b x) on five points, with a residual at the minimum.
    struct Growth;

    const XS: [f64; 5] = [0.0, 0.5, 1.0, 1.5, 2.0];
    const YS: [f64; 5] = [1.1, 1.5, 2.9, 4.2, 7.8];

    impl Operator for Growth {
        type Param = DVector<f64>;
        type Output = DVector<f64>;
        fn apply(&self, b: &DVector<f64>) -> std::result::Result<DVector<f64>, ArgminError> {
            Ok(DVector::from_fn(5, |i, _| (b[0] * XS[i]).exp() - YS[i]))
        }
    }

    impl Jacobian for Growth {
        type Param = DVector<f64>;
        type Jacobian = DMatrix<f64>;
        fn jacobian(&self, b: &DVector<f64>) -> std::result::Result<DMatrix<f64>, ArgminError> {
            Ok(DMatrix::from_fn(5, 1, |i, _| XS[i] * (b[0] * XS[i]).exp()))
        }
    }

    impl ScalarLeastSquares for Growth {
        fn n_residuals(&self) -> usize {
            5
        }
        fn evaluate(&mut self, b: f64) -> ScalarEval {
            let x = DVector::from_element(1, b);
            let (f, j) = (self.apply(&x).unwrap(), self.jacobian(&x).unwrap());
            ScalarEval { fnorm: f.norm(), jtf: j.column(0).dot(&f), jnorm: j.norm() }
        }
    }

    #[test]
    fn the_scalar_run_reaches_the_vector_run_minimum_and_polishes_it() {
        let solver = LevenbergMarquardt::new().with_ftol(1e-12).unwrap().with_xtol(1e-12).unwrap();
        let vector = minimize(Growth, DVector::from_element(1, 3.0), solver.clone(), 100).unwrap();
        let scalar = solver.minimize_scalar(&mut Growth, 3.0, 100).unwrap();
        assert!(scalar.termination.converged() && vector.termination.converged());
        assert!(scalar.evaluations <= vector.evaluations + 4, "{scalar:?} {vector:?}");
        // ftol = 1e-12 fixes the minimum to about 1e-9; at the polished point the normal
        // equation holds to rounding, closer than where the vector run stopped.
        assert!((scalar.x - vector.x[0]).abs() < 1e-8, "{} vs {}", scalar.x, vector.x[0]);
        let (at, stopped) = (Growth.evaluate(scalar.x), Growth.evaluate(vector.x[0]));
        assert!(at.jtf.abs() < 1e-14 * at.jnorm * at.fnorm && at.jtf.abs() < stopped.jtf.abs(), "{at:?} {stopped:?}");
        assert!(solver.minimize_scalar(&mut Growth, f64::NAN, 100).is_err());
    }

    #[test]
    fn rosenbrock_reaches_one_one() {
        let r = minimize(Rosenbrock, DVector::from_vec(vec![-1.2, 1.0]), LevenbergMarquardt::new(), 1000).unwrap();
        assert!((r.x[0] - 1.0).abs() < 1e-12 && (r.x[1] - 1.0).abs() < 1e-12, "{}", r.x);
        assert!(r.termination.converged(), "{:?}", r.termination);
        assert!(r.rss < 1e-24);
    }

    #[test]
    fn codes_are_the_serde_names() {
        use LmTermination::*;
        for t in [ZeroResidual, Ftol, Xtol, FtolAndXtol, Gtol, FtolAtMachinePrecision, XtolAtMachinePrecision]
            .into_iter()
            .chain([GtolAtMachinePrecision, MaxEvaluations, MaxIterations])
        {
            assert_eq!(serde_json::to_value(t).unwrap(), t.code());
        }
    }

    #[test]
    fn builders_reject_bad_settings() {
        assert!(LevenbergMarquardt::new().with_ftol(-1.0).is_err());
        assert!(LevenbergMarquardt::new().with_xtol(f64::NAN).is_err());
        assert!(LevenbergMarquardt::new().with_max_evaluations(0).is_err());
        assert!(LevenbergMarquardt::new().with_step_bound(0.0).is_err());
    }
}
