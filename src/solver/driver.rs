//! One entry point for every fit: a least-squares problem, its parameters (bounds, fixed), a
//! solver chosen by value (LM by default, or argmin's Gauss–Newton with line search, trust
//! region with Steihaug, Nelder–Mead), optional multi-start, and the statistics at the minimum.

use std::borrow::Cow;
use std::sync::{Arc, Mutex};

use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{
    CostFunction, Error as ArgminError, Executor, Gradient, Hessian, IterState, State, TerminationReason, KV,
};
use argmin::solver::gaussnewton::GaussNewtonLS;
use argmin::solver::linesearch::condition::ArmijoCondition;
use argmin::solver::linesearch::BacktrackingLineSearch;
use argmin::solver::neldermead::NelderMead;
use argmin::solver::trustregion::{Steihaug, TrustRegion};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::lm::{minimize, LeastSquaresProblem, LevenbergMarquardt, LmTermination};
use super::parameters::{Bounded, Parameterization};
use super::random::{latin_hypercube, Rng};
use super::statistics::{FitStatistics, Sigma};
use crate::error::{count_setting, Error, Result};

/// Which solver runs a fit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum SolverKind {
    /// Levenberg–Marquardt, Moré's scaled trust region (MINPACK's algorithm).
    #[default]
    Lm,
    /// argmin's Gauss–Newton with a backtracking (Armijo) line search.
    GaussNewton,
    /// argmin's trust region with the Steihaug subproblem on the Gauss–Newton Hessian JᵀJ,
    /// stopped at a stationary point (argmin 0.11's trust region has no stopping test of its
    /// own; its Dogleg takes a zero step when the Cauchy point leaves the region, so it is not
    /// offered).
    TrustRegion,
    /// argmin's Nelder–Mead simplex on ½‖f‖² (no derivatives).
    NelderMead,
}

/// Multi-start: `starts` starting points (the given one first, then a seeded Latin hypercube
/// within the bounds), every distinct minimum reported, the best one returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MultiStart {
    /// Starts, the given one included.
    pub starts: usize,
    /// Seed of the Latin hypercube.
    #[serde(default)]
    pub seed: u64,
}

/// Solver settings shared by every kind.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// Which solver.
    pub kind: SolverKind,
    /// Relative reduction of ‖f‖² at which to stop (LM's ftol; the cost change for the others).
    pub ftol: f64,
    /// Relative step at which to stop (LM).
    pub xtol: f64,
    /// Budget of residual evaluations.
    pub max_evaluations: u64,
    /// Budget of iterations.
    pub max_iterations: u64,
    /// Multi-start from a Latin hypercube, if any.
    pub multistart: Option<MultiStart>,
    /// Eliminate a parameter the model is linear in (A of a ligament law) by variable
    /// projection, leaving LM one parameter (Golub & Pereyra 1973): the same minimum, reached
    /// in fewer steps. `false` runs LM on all parameters, as MINPACK's `lmder` does.
    pub separable: bool,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            kind: SolverKind::Lm,
            ftol: 1e-12,
            xtol: 1e-12,
            max_evaluations: 2000,
            max_iterations: 1000,
            multistart: None,
            separable: true,
        }
    }
}

/// Most starts a multi-start may ask for (each is a whole fit).
pub const MAX_STARTS: usize = crate::error::rule::MAX_STARTS;

impl SolverSettings {
    /// Checks every setting.
    pub fn validate(&self) -> Result<()> {
        self.lm()?;
        count_setting("max_iterations", self.max_iterations)?;
        if let Some(m) = self.multistart {
            if !crate::error::rule::starts(m.starts) {
                return Err(Error::Config {
                    setting: "multistart.starts",
                    value: m.starts.to_string(),
                    reason: crate::error::rule::STARTS,
                });
            }
        }
        Ok(())
    }

    /// The LM solver these settings configure.
    pub fn lm(&self) -> Result<LevenbergMarquardt> {
        LevenbergMarquardt::new().with_ftol(self.ftol)?.with_xtol(self.xtol)?.with_max_evaluations(self.max_evaluations)
    }
}

/// Why a fit stopped, in the same form for every solver.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Termination {
    /// The solver that stopped.
    pub solver: SolverKind,
    /// A stable identifier, e.g. `ftol` or `max-iterations`.
    pub code: Cow<'static, str>,
    /// A sentence for people.
    pub text: Cow<'static, str>,
    /// Whether a convergence test (not a budget) stopped it.
    pub converged: bool,
}

/// One distinct minimum found by multi-start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Minimum {
    /// The parameters.
    pub params: Vec<f64>,
    /// Its residual sum of squares.
    pub rss: f64,
    /// How many starts ended here.
    pub starts: usize,
}

/// The result of a fit.
#[derive(Clone, Debug, PartialEq)]
pub struct FitOutcome {
    /// All parameters, fixed ones included, in external units.
    pub params: Vec<f64>,
    /// Residuals at the best parameters.
    pub residuals: DVector<f64>,
    /// Their sum of squares.
    pub rss: f64,
    /// Iterations over every start.
    pub iterations: u64,
    /// Residual evaluations over every start.
    pub evaluations: u64,
    /// Why the best start stopped.
    pub termination: Termination,
    /// Over the free parameters and the informative residuals.
    pub statistics: FitStatistics,
    /// Bounds the best parameters end on.
    pub active_bounds: Vec<String>,
    /// Distinct minima of a multi-start, best first; empty for a single start.
    pub minima: Vec<Minimum>,
}

/// The raw end of one run, in external parameters.
struct Run {
    x: DVector<f64>,
    iterations: u64,
    evaluations: u64,
    termination: Termination,
}

impl Termination {
    /// The report of an LM run.
    pub(crate) fn of_lm(t: LmTermination) -> Termination {
        Termination { solver: SolverKind::Lm, code: t.code().into(), text: t.text().into(), converged: t.converged() }
    }
}

/// ½‖f‖², its gradient Jᵀf and the Gauss–Newton Hessian JᵀJ, for argmin's cost-based solvers.
#[derive(Clone)]
struct SumOfSquares<O>(O);

impl<O: LeastSquaresProblem> CostFunction for SumOfSquares<O> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, u: &DVector<f64>) -> std::result::Result<f64, ArgminError> {
        let f = self.0.apply(u)?;
        let c = 0.5 * f.norm_squared();
        Ok(if c.is_finite() { c } else { f64::INFINITY })
    }
}

impl<O: LeastSquaresProblem> Gradient for SumOfSquares<O> {
    type Param = DVector<f64>;
    type Gradient = DVector<f64>;
    fn gradient(&self, u: &DVector<f64>) -> std::result::Result<DVector<f64>, ArgminError> {
        Ok(self.0.jacobian(u)?.tr_mul(&self.0.apply(u)?))
    }
}

impl<O: LeastSquaresProblem> Hessian for SumOfSquares<O> {
    type Param = DVector<f64>;
    type Hessian = DMatrix<f64>;
    fn hessian(&self, u: &DVector<f64>) -> std::result::Result<DMatrix<f64>, ArgminError> {
        let j = self.0.jacobian(u)?;
        Ok(j.tr_mul(&j))
    }
}

/// State of argmin's trust-region method on a least-squares cost.
type TrState = IterState<DVector<f64>, DVector<f64>, (), DMatrix<f64>, (), f64>;

/// argmin 0.11's trust region never stops by itself (only on its iteration budget): this
/// wrapper stops it at a stationary point, when ‖Jᵀf‖ ≤ gtol · ‖J‖_F · ‖f‖ (MINPACK's
/// gradient test, with ‖J‖_F² = tr JᵀJ read off the Gauss–Newton Hessian), or when the cost
/// has not changed by more than ftol (relative) for [`STALL_ITERATIONS`] iterations, by which
/// time the radius has shrunk a millionfold.
#[derive(Clone)]
struct StopAtStationary<S> {
    inner: S,
    gtol: f64,
    ftol: f64,
    previous: f64,
    stalled: u32,
}

/// Cosine tolerance of [`StopAtStationary`].
const STATIONARY_GTOL: f64 = 1e-10;

/// Iterations without a relative cost change above ftol that count as "no further reduction".
const STALL_ITERATIONS: u32 = 10;

/// The exit text of a run stopped by [`StopAtStationary`] on a stalled cost.
const NO_FURTHER_REDUCTION: &str = "no further reduction of the cost within ftol";

impl<O, S: argmin::core::Solver<O, TrState>> argmin::core::Solver<O, TrState> for StopAtStationary<S> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn init(
        &mut self,
        problem: &mut argmin::core::Problem<O>,
        state: TrState,
    ) -> std::result::Result<(TrState, Option<KV>), ArgminError> {
        self.inner.init(problem, state)
    }

    fn next_iter(
        &mut self,
        problem: &mut argmin::core::Problem<O>,
        state: TrState,
    ) -> std::result::Result<(TrState, Option<KV>), ArgminError> {
        self.inner.next_iter(problem, state)
    }

    fn terminate(&mut self, state: &TrState) -> argmin::core::TerminationStatus {
        let inner = self.inner.terminate(state);
        if inner.terminated() {
            return inner;
        }
        let cost = state.get_cost();
        if let (Some(g), Some(h)) = (state.get_gradient(), state.get_hessian()) {
            if g.norm() <= self.gtol * h.trace().sqrt() * (2.0 * cost).sqrt() {
                return argmin::core::TerminationStatus::Terminated(TerminationReason::SolverConverged);
            }
        }
        let change = (self.previous - cost).abs();
        self.stalled = if change <= self.ftol * cost { self.stalled + 1 } else { 0 };
        self.previous = cost;
        if self.stalled >= STALL_ITERATIONS {
            return argmin::core::TerminationStatus::Terminated(TerminationReason::SolverExit(
                NO_FURTHER_REDUCTION.into(),
            ));
        }
        argmin::core::TerminationStatus::NotTerminated
    }
}

/// Keeps the last parameters an argmin run reached, so that a run that aborts (Gauss–Newton on
/// a singular JᵀJ) does not lose its state.
#[derive(Clone, Default)]
struct LastParam(Arc<Mutex<Option<DVector<f64>>>>);

impl<I: State<Param = DVector<f64>>> Observe<I> for LastParam {
    fn observe_iter(&mut self, state: &I, _kv: &KV) -> std::result::Result<(), ArgminError> {
        if let (Some(p), Ok(mut slot)) = (state.get_param(), self.0.lock()) {
            *slot = Some(p.clone());
        }
        Ok(())
    }
}

fn argmin_termination(kind: SolverKind, reason: Option<&TerminationReason>) -> Termination {
    let (code, converged) = match reason {
        Some(TerminationReason::SolverConverged) => ("solver-converged", true),
        Some(TerminationReason::TargetCostReached) => ("target-cost-reached", true),
        Some(TerminationReason::MaxItersReached) => ("max-iterations", false),
        Some(TerminationReason::SolverExit(t)) if t == NO_FURTHER_REDUCTION => ("no-further-reduction", true),
        Some(TerminationReason::SolverExit(_)) => ("solver-exit", false),
        Some(_) | None => ("stopped", false),
    };
    let text = reason.map_or("not terminated".into(), |r| r.text().to_string().into());
    Termination { solver: kind, code: code.into(), text, converged }
}

fn counts(map: &std::collections::HashMap<&str, u64>, keys: &[&str]) -> u64 {
    keys.iter().filter_map(|k| map.get(*k)).sum()
}

fn run_once<O: LeastSquaresProblem + Clone>(problem: &Bounded<O>, u0: DVector<f64>, s: &SolverSettings) -> Result<Run> {
    let to_x = |u: &DVector<f64>| problem.params.external(u).0;
    let fail = |e: ArgminError| Error::solver(format!("{:?} fit", s.kind), e);
    match s.kind {
        SolverKind::Lm => {
            let r = minimize(problem.clone(), u0, s.lm()?, s.max_iterations)
                .map_err(|e| e.within(format!("{:?} fit", s.kind)))?;
            Ok(Run {
                x: to_x(&r.x),
                iterations: r.iterations,
                evaluations: r.evaluations,
                termination: Termination::of_lm(r.termination),
            })
        }
        SolverKind::GaussNewton => {
            let ls = BacktrackingLineSearch::new(ArmijoCondition::new(1e-4).map_err(fail)?);
            let solver = GaussNewtonLS::new(ls).with_tolerance(s.ftol.max(f64::MIN_POSITIVE)).map_err(fail)?;
            let last = LastParam::default();
            let run = Executor::new(problem.clone(), solver)
                .configure(|st| st.param(u0.clone()).max_iters(s.max_iterations))
                .add_observer(last.clone(), ObserverMode::Always)
                .run();
            match run {
                Ok(res) => {
                    let st = res.state();
                    Ok(Run {
                        x: to_x(st.get_best_param().or(st.get_param()).unwrap_or(&u0)),
                        iterations: st.get_iter(),
                        evaluations: counts(&res.problem().counts, &["operator_count"]),
                        termination: argmin_termination(s.kind, st.get_termination_reason()),
                    })
                }
                Err(e) => {
                    let kept = last.0.lock().ok().and_then(|g| g.clone());
                    Ok(Run {
                        x: to_x(kept.as_ref().unwrap_or(&u0)),
                        iterations: 0,
                        evaluations: 0,
                        termination: Termination {
                            solver: s.kind,
                            code: "aborted".into(),
                            text: format!("Gauss-Newton aborted ({e}); the last iterate is kept").into(),
                            converged: false,
                        },
                    })
                }
            }
        }
        SolverKind::TrustRegion => {
            let solver = StopAtStationary {
                inner: TrustRegion::new(Steihaug::new().with_max_iters(50)),
                gtol: STATIONARY_GTOL,
                ftol: s.ftol,
                previous: f64::INFINITY,
                stalled: 0,
            };
            let res = Executor::new(SumOfSquares(problem.clone()), solver)
                .configure(|st| st.param(u0).max_iters(s.max_iterations))
                .run()
                .map_err(fail)?;
            let st: &TrState = res.state();
            Ok(Run {
                x: to_x(st.get_best_param().ok_or_else(|| Error::numerical("trust region", "no parameters"))?),
                iterations: st.get_iter(),
                evaluations: counts(&res.problem().counts, &["cost_count", "gradient_count", "hessian_count"]),
                termination: argmin_termination(s.kind, st.get_termination_reason()),
            })
        }
        SolverKind::NelderMead => {
            let simplex = std::iter::once(u0.clone())
                .chain((0..u0.len()).map(|k| {
                    let mut v = u0.clone();
                    v[k] += 0.05 * v[k].abs().max(0.1);
                    v
                }))
                .collect();
            let solver = NelderMead::new(simplex).with_sd_tolerance(s.ftol.max(f64::MIN_POSITIVE)).map_err(fail)?;
            let res = Executor::new(SumOfSquares(problem.clone()), solver)
                .configure(|st| st.max_iters(s.max_iterations))
                .run()
                .map_err(fail)?;
            let st = res.state();
            Ok(Run {
                x: to_x(st.get_best_param().ok_or_else(|| Error::numerical("Nelder-Mead", "no parameters"))?),
                iterations: st.get_iter(),
                evaluations: counts(&res.problem().counts, &["cost_count"]),
                termination: argmin_termination(s.kind, st.get_termination_reason()),
            })
        }
    }
}

/// One run that honours the bounds: first without them (MINPACK's path, untouched by any
/// transform); only if that ends outside the bounds, again from `u0` through the transform.
/// A local minimum strictly inside the bounds is a local minimum of the bounded problem.
fn run_within_bounds<O: LeastSquaresProblem + Clone>(
    problem: &Bounded<O>,
    u0: DVector<f64>,
    s: &SolverSettings,
) -> Result<Run> {
    if problem.params.has_bounds() {
        let free = Bounded { problem: problem.problem.clone(), params: problem.params.unbounded() };
        let x0 = problem.params.external(&u0).0;
        let run = run_once(&free, free.params.internal(x0.as_slice()), s)?;
        if run.termination.converged && problem.params.strictly_inside(run.x.as_slice()) {
            return Ok(run);
        }
        let bounded = run_once(problem, u0, s)?;
        return Ok(Run {
            iterations: run.iterations + bounded.iterations,
            evaluations: run.evaluations + bounded.evaluations,
            ..bounded
        });
    }
    run_once(problem, u0, s)
}

/// Starting points of a multi-start in internal coordinates: the given start, then a Latin
/// hypercube over the bounds (a decade either side of the start where a side is unbounded).
fn starts(params: &Parameterization, ms: &MultiStart) -> Vec<DVector<f64>> {
    let mut rng = Rng::new(ms.seed);
    let free = params.free_indices();
    let start: Vec<f64> = params.specs.iter().map(|s| s.start).collect();
    let mut out = vec![params.internal(&start)];
    for cell in latin_hypercube(ms.starts.saturating_sub(1), free.len(), &mut rng) {
        let mut x = start.clone();
        for (k, &i) in free.iter().enumerate() {
            let s = &params.specs[i];
            let t = cell[k];
            let scale = s.start.abs().max(1e-3);
            x[i] = match (s.lower.is_finite(), s.upper.is_finite()) {
                (true, true) => s.lower + (s.upper - s.lower) * (0.001 + 0.998 * t),
                (true, false) => s.lower + (s.start - s.lower) * 10f64.powf(2.0 * t - 1.0),
                (false, true) => s.upper - (s.upper - s.start) * 10f64.powf(2.0 * t - 1.0),
                (false, false) => s.start + scale * 10.0 * (2.0 * t - 1.0),
            };
        }
        out.push(params.internal(&x));
    }
    out
}

/// Fits `problem` over `params`; `observed` gives R².
pub fn fit<O>(
    problem: O,
    params: &Parameterization,
    settings: &SolverSettings,
    observed: Option<&[f64]>,
    sigma: Sigma,
) -> Result<FitOutcome>
where
    O: LeastSquaresProblem + Clone + Sync,
{
    settings.validate()?;
    let bounded = Bounded { problem, params: params.clone() };
    let x0: Vec<f64> = params.specs.iter().map(|s| s.start).collect();
    let (run, minima) = match &settings.multistart {
        None => (run_within_bounds(&bounded, params.internal(&x0), settings)?, Vec::new()),
        Some(ms) => {
            let runs: Vec<Result<(Run, f64)>> = starts(params, ms)
                .into_par_iter()
                .map(|u0| {
                    let run = run_within_bounds(&bounded, u0, settings)?;
                    // On a clone of its own: a problem that caches its last evaluation (identify's
                    // pipeline runs) then counts the same work whatever the order the starts end in.
                    let rss = bounded.problem.clone().apply(&run.x).map(|f| f.norm_squared()).unwrap_or(f64::INFINITY);
                    Ok((run, if rss.is_finite() { rss } else { f64::INFINITY }))
                })
                .collect();
            // A start whose run fails (its problem could not be evaluated) drops out; the fit
            // fails only when every start does.
            let mut first_error = None;
            let mut runs: Vec<(Run, f64)> =
                runs.into_iter().filter_map(|r| r.map_err(|e| first_error.get_or_insert(e).to_string()).ok()).collect();
            if runs.is_empty() {
                return Err(first_error.expect("a failed start"));
            }
            let mut minima: Vec<Minimum> = Vec::new();
            for (run, rss) in runs.iter().filter(|(r, _)| r.termination.converged) {
                let x = &run.x;
                let same = |m: &Minimum| {
                    m.params.iter().zip(x.iter()).all(|(a, b)| (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1e-12))
                };
                match minima.iter_mut().find(|m| same(m)) {
                    Some(m) => m.starts += 1,
                    None => minima.push(Minimum { params: x.as_slice().to_vec(), rss: *rss, starts: 1 }),
                }
            }
            minima.sort_by(|a, b| a.rss.total_cmp(&b.rss));
            // The best converged run, or the best of all when none converged.
            let best = (0..runs.len())
                .min_by(|&a, &b| {
                    let key = |i: usize| (!runs[i].0.termination.converged, runs[i].1);
                    key(a).partial_cmp(&key(b)).unwrap_or(std::cmp::Ordering::Equal)
                })
                .expect("at least one start");
            let iterations = runs.iter().map(|(r, _)| r.iterations).sum();
            let evaluations = runs.iter().map(|(r, _)| r.evaluations).sum();
            let (mut run, _) = runs.swap_remove(best);
            run.iterations = iterations;
            run.evaluations = evaluations;
            (run, minima)
        }
    };
    conclude(&bounded.problem, params, run, minima, observed, sigma)
}

/// The outcome at the point a run reached: residuals, statistics over the informative
/// residuals, active bounds.
fn conclude<O: LeastSquaresProblem>(
    problem: &O,
    params: &Parameterization,
    run: Run,
    minima: Vec<Minimum>,
    observed: Option<&[f64]>,
    sigma: Sigma,
) -> Result<FitOutcome> {
    let x = run.x;
    let residuals = problem.apply(&x).map_err(|e| Error::solver("residuals at the fitted parameters", e))?;
    let full = problem.jacobian(&x).map_err(|e| Error::solver("Jacobian at the fitted parameters", e))?;
    let free = params.free_indices();
    // A residual whose row of the Jacobian is identically zero (a slack cable) carries no
    // information on the parameters and is left out of the statistics.
    let rows: Vec<usize> = (0..full.nrows()).filter(|&r| free.iter().any(|&c| full[(r, c)] != 0.0)).collect();
    let jac = DMatrix::from_fn(rows.len(), free.len(), |r, k| full[(rows[r], free[k])]);
    let res = DVector::from_iterator(rows.len(), rows.iter().map(|&r| residuals[r]));
    let obs: Option<Vec<f64>> = observed.map(|y| rows.iter().map(|&r| y[r]).collect());
    let statistics = FitStatistics::new(&jac, &res, obs.as_deref(), sigma);
    Ok(FitOutcome {
        params: x.as_slice().to_vec(),
        rss: residuals.norm_squared(),
        residuals,
        iterations: run.iterations,
        evaluations: run.evaluations,
        termination: run.termination,
        statistics,
        active_bounds: params.active_bounds(x.as_slice()),
        minima,
    })
}
