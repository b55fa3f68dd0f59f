//! The planar stiffness fit (Eq. 10): find (A, B) so that law(ε_2D,j; A, B) matches F_3D/sag,j
//! over the displacements j, from the literature values. Ligaments whose A or B is tied are
//! fitted together as one group; fixed parameters stay at their value.

use std::borrow::Cow;

use argmin::core::{Error as ArgminError, Jacobian, Operator};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::model::law::Law;
use crate::solver::driver::{fit, FitOutcome, Minimum, SolverKind, SolverSettings, Termination};
use crate::solver::lm::{ScalarEval, ScalarLeastSquares};
use crate::solver::parameters::{ParamSpec, Parameterization};
use crate::solver::statistics::{FitStatistics, Sigma};

/// The points of one ligament: planar strains and the projected 3D forces they must give, with
/// a weight 1/σ per point (1 when the noise is unknown).
#[derive(Clone, Debug, PartialEq)]
pub struct Member {
    /// Planar strain ε_2D at each displacement.
    pub strain: Vec<f64>,
    /// The projected 3D force it must give \[N\].
    pub target: Vec<f64>,
    /// Weight 1/σ of each point.
    pub weight: Vec<f64>,
}

impl Member {
    /// Unweighted points.
    pub fn new(strain: Vec<f64>, target: Vec<f64>) -> Member {
        let weight = vec![1.0; strain.len()];
        Member { strain, target, weight }
    }
}

/// Eq. (10) residuals of a group of ligaments, stacked; `layout[i]` gives the indices of
/// member i's A and B in the parameter vector (shared indices tie parameters). Slack points
/// (ε_2D ≤ 0) predict zero force (Eq. 8).
#[derive(Clone, Debug, PartialEq)]
pub struct GroupFitProblem {
    /// The law every member follows.
    pub law: Law,
    /// The ligaments fitted together.
    pub members: Vec<Member>,
    /// Per member, the indices of its A and B in the parameter vector.
    pub layout: Vec<[usize; 2]>,
}

impl GroupFitProblem {
    /// One ligament with parameters [A, B].
    pub fn single(law: Law, strain: Vec<f64>, target: Vec<f64>) -> GroupFitProblem {
        GroupFitProblem { law, members: vec![Member::new(strain, target)], layout: vec![[0, 1]] }
    }

    fn n_residuals(&self) -> usize {
        self.members.iter().map(|m| m.strain.len()).sum()
    }

    /// The weighted targets, stacked like the residuals.
    pub fn targets(&self) -> Vec<f64> {
        self.members.iter().flat_map(|m| m.target.iter().zip(&m.weight).map(|(t, w)| t * w)).collect()
    }
}

impl Operator for GroupFitProblem {
    type Param = DVector<f64>;
    type Output = DVector<f64>;

    fn apply(&self, x: &DVector<f64>) -> std::result::Result<DVector<f64>, ArgminError> {
        let mut out = Vec::with_capacity(self.n_residuals());
        for (m, [ia, ib]) in self.members.iter().zip(&self.layout) {
            let params = [x[*ia], x[*ib]];
            out.extend(
                m.strain.iter().zip(&m.target).zip(&m.weight).map(|((e, t), w)| (self.law.force(params, *e) - t) * w),
            );
        }
        Ok(DVector::from_vec(out))
    }
}

impl Jacobian for GroupFitProblem {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;

    fn jacobian(&self, x: &DVector<f64>) -> std::result::Result<DMatrix<f64>, ArgminError> {
        let mut jac = DMatrix::zeros(self.n_residuals(), x.len());
        let mut row = 0;
        for (m, [ia, ib]) in self.members.iter().zip(&self.layout) {
            let params = [x[*ia], x[*ib]];
            for (e, w) in m.strain.iter().zip(&m.weight) {
                let d = self.law.eval(params, *e).d_params;
                jac[(row, *ia)] += d[0] * w;
                jac[(row, *ib)] += d[1] * w;
                row += 1;
            }
        }
        Ok(jac)
    }
}

/// Eq. (10) for one ligament as a problem in B alone. The law is linear in A (F = A g(ε; B)),
/// so at each B the best A is the weighted linear least-squares value Σw²g t / Σw²g² (or A is
/// fixed); LM then runs on the projected residuals w (A(B) g − t), whose exact derivative is
/// w (A g_B + A'(B) g) (variable projection, Golub & Pereyra 1973).
///
/// It is two problems in one: a [`ScalarLeastSquares`], which the calibration solves with
/// [`LevenbergMarquardt::minimize_scalar`](crate::solver::lm::LevenbergMarquardt::minimize_scalar)
/// on the stack, and an argmin problem in a 1-vector (residuals and n×1 Jacobian), which any
/// argmin solver, ours included, solves through the Executor. The calibration keeps the direct
/// path, measured cheaper (see docs/pipeline.md, "Why the separable fit bypasses argmin's Executor").
#[derive(Clone, Debug)]
pub struct Projected {
    law: Law,
    fixed_a: Option<f64>,
    /// Taut points: weight, target, strain, and room for g and ∂g/∂B at the current B.
    taut: Vec<ProjectedPoint>,
    /// Σ (w t)² over the slack points, whose residuals no parameter changes.
    slack_rss: f64,
    n: usize,
    /// The lower bound of B, which steps approach by at most half the distance.
    lower_b: f64,
}

#[derive(Clone, Copy, Debug)]
struct ProjectedPoint {
    w: f64,
    t: f64,
    strain: f64,
    g: f64,
    g_b: f64,
}

impl Projected {
    /// The problem of one ligament's points; `fixed_a` holds A, `lower_b` bounds B below.
    pub fn new(law: Law, m: &Member, fixed_a: Option<f64>, lower_b: f64) -> Projected {
        let mut taut = Vec::with_capacity(m.strain.len());
        let mut slack_rss = 0.0;
        for ((&strain, &t), &w) in m.strain.iter().zip(&m.target).zip(&m.weight) {
            if strain > 0.0 {
                taut.push(ProjectedPoint { w, t, strain, g: 0.0, g_b: 0.0 });
            } else {
                slack_rss += (w * t).powi(2);
            }
        }
        Projected { law, fixed_a, taut, slack_rss, n: m.strain.len(), lower_b }
    }

    /// g and ∂g/∂B at every taut point, stored, and A(B) with its derivative.
    fn project(&mut self, b: f64) -> (f64, f64) {
        for p in &mut self.taut {
            let s = self.law.shape(b, p.strain);
            (p.g, p.g_b) = (s.force, s.d_params[1]);
        }
        self.best_a(self.taut.iter().map(|p| (p.g, p.g_b)))
    }

    /// A(B) and A'(B), without storing g.
    fn projection(&self, b: f64) -> (f64, f64) {
        self.best_a(self.taut.iter().map(|p| {
            let s = self.law.shape(b, p.strain);
            (s.force, s.d_params[1])
        }))
    }

    /// A = Σw²g t / Σw²g² and its derivative in B, from (g, ∂g/∂B) at the taut points.
    fn best_a(&self, shapes: impl Iterator<Item = (f64, f64)>) -> (f64, f64) {
        let (mut gg, mut gt, mut ht, mut gh) = (0.0, 0.0, 0.0, 0.0);
        for (p, (g, g_b)) in self.taut.iter().zip(shapes) {
            let w2 = p.w * p.w;
            gg += w2 * g * g;
            gt += w2 * g * p.t;
            ht += w2 * g_b * p.t;
            gh += w2 * g * g_b;
        }
        match self.fixed_a {
            Some(a) => (a, 0.0),
            None => {
                let a = gt / gg;
                (a, (ht - 2.0 * a * gh) / gg)
            }
        }
    }
}

impl Operator for Projected {
    type Param = DVector<f64>;
    type Output = DVector<f64>;

    /// The residuals at B = x\[0\]: w (A(B) g − t) at the taut points, then the slack points'
    /// (which no parameter changes) as one entry of the same norm, zeros after it.
    fn apply(&self, x: &DVector<f64>) -> std::result::Result<DVector<f64>, ArgminError> {
        let (a, _) = self.projection(x[0]);
        let mut r = DVector::from_element(self.n, 0.0);
        for (k, p) in self.taut.iter().enumerate() {
            r[k] = p.w * (a * self.law.shape(x[0], p.strain).force - p.t);
        }
        if self.n > self.taut.len() {
            r[self.taut.len()] = -self.slack_rss.sqrt();
        }
        Ok(r)
    }
}

impl Jacobian for Projected {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;

    /// ∂r/∂B: w (A g_B + A'(B) g) at the taut points, 0 at the slack ones.
    fn jacobian(&self, x: &DVector<f64>) -> std::result::Result<DMatrix<f64>, ArgminError> {
        let (a, a_b) = self.projection(x[0]);
        let mut j = DMatrix::zeros(self.n, 1);
        for (k, p) in self.taut.iter().enumerate() {
            let s = self.law.shape(x[0], p.strain);
            j[(k, 0)] = p.w * (a * s.d_params[1] + a_b * s.force);
        }
        Ok(j)
    }
}

impl ScalarLeastSquares for Projected {
    fn n_residuals(&self) -> usize {
        self.n
    }

    fn lower_bound(&self) -> f64 {
        self.lower_b
    }

    fn evaluate(&mut self, b: f64) -> ScalarEval {
        let (a, a_b) = self.project(b);
        let (mut rss, mut jtf, mut jj) = (self.slack_rss, 0.0, 0.0);
        for p in &self.taut {
            let r = p.w * (a * p.g - p.t);
            let j = p.w * (a * p.g_b + a_b * p.g);
            rss += r * r;
            jtf += j * r;
            jj += j * j;
        }
        ScalarEval { fnorm: rss.sqrt(), jtf, jnorm: jj.sqrt() }
    }
}

/// The fit of a lone ligament with B free by LM on the projected problem, when the settings
/// allow it and at least two taut points inform it; `None` leaves the fit to the general path,
/// as does a projected minimum that is not strictly inside the bounds. Residuals, Jacobian and
/// statistics come from g and ∂g/∂B at the minimum, as the general path computes them.
fn separable_outcome(
    law: Law,
    members: &[GroupMember],
    params: &Parameterization,
    solver: &SolverSettings,
    sigma: Sigma,
) -> Result<Option<FitOutcome>> {
    let [m] = members else { return Ok(None) };
    let n_taut = m.member.strain.iter().filter(|&&e| e > 0.0).count();
    if !solver.separable
        || solver.kind != SolverKind::Lm
        || solver.multistart.is_some()
        || m.fixed[1].is_some()
        || n_taut < 2
    {
        return Ok(None);
    }
    let b_spec = &params.specs[1];
    let mut problem = Projected::new(law, &m.member, m.fixed[0], b_spec.lower);
    // The mapped start only where the bounds allow it; the literature value is inside them.
    let start = m.start_b.filter(|b| b_spec.lower < *b && *b < b_spec.upper).unwrap_or(m.literature[1]);
    let Ok(r) = solver.lm()?.minimize_scalar(&mut problem, start, solver.max_iterations) else {
        return Ok(None);
    };
    let (a, b) = (problem.project(r.x).0, r.x);
    if !r.termination.converged() || !params.strictly_inside(&[a, b]) {
        return Ok(None);
    }
    let taut = &problem.taut;
    let free_a = m.fixed[0].is_none();
    let jac = DMatrix::from_fn(taut.len(), 1 + free_a as usize, |i, k| {
        let q = &taut[i];
        if free_a && k == 0 {
            q.g * q.w
        } else {
            a * q.g_b * q.w
        }
    });
    let informative = DVector::from_iterator(taut.len(), taut.iter().map(|q| (a * q.g - q.t) * q.w));
    let observed: Vec<f64> = taut.iter().map(|q| q.t * q.w).collect();
    let mut next_taut = taut.iter();
    let residuals = DVector::from_iterator(
        m.member.strain.len(),
        m.member.strain.iter().zip(&m.member.target).zip(&m.member.weight).map(|((&e, &t), &w)| {
            if e > 0.0 {
                next_taut.next().map_or(f64::NAN, |q| (a * q.g - t) * w)
            } else {
                (0.0 - t) * w
            }
        }),
    );
    Ok(Some(FitOutcome {
        params: vec![a, b],
        rss: residuals.norm_squared(),
        residuals,
        iterations: r.iterations,
        evaluations: r.evaluations,
        termination: Termination::of_lm(r.termination),
        statistics: FitStatistics::new(&jac, &informative, Some(&observed), sigma),
        active_bounds: Vec::new(),
        minima: Vec::new(),
    }))
}

/// How far the target points determine the parameters, and whether the fit can be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum FitStatus {
    /// More informative points than free parameters and a full-rank Jacobian.
    Determined,
    /// As many informative points as free parameters: the law interpolates them; no residual
    /// degree of freedom judges the fit, and no standard errors exist.
    ExactlyDetermined,
    /// Fewer informative points than free parameters, or a rank-deficient Jacobian: the points
    /// do not fix the parameters; the values depend on the start.
    Underdetermined,
    /// A fitted parameter is not positive: the cable would not be a tension-only law.
    NonPhysical,
    /// The solver stopped on a budget or aborted.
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
            FitStatus::ExactlyDetermined => "exactly determined (interpolates its points)",
            FitStatus::Underdetermined => "UNDERDETERMINED by its points",
            FitStatus::NonPhysical => "NON-PHYSICAL (A or B <= 0)",
            FitStatus::NotConverged => "NOT CONVERGED",
        }
    }

    /// The status of a fit from its convergence, statistics and parameters.
    pub fn of(converged: bool, st: &FitStatistics, a: f64, b: f64) -> FitStatus {
        if !converged {
            FitStatus::NotConverged
        } else if !(a > 0.0 && b > 0.0) {
            FitStatus::NonPhysical
        } else if st.n < st.p || st.rank < st.p {
            FitStatus::Underdetermined
        } else if st.n == st.p {
            FitStatus::ExactlyDetermined
        } else {
            FitStatus::Determined
        }
    }
}

/// The outcome of one ligament's fit, with the statistics of the group it was fitted in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FitReport {
    /// The ligament.
    pub name: String,
    /// Fitted planar A \[N\]. (JSON keys are the CSV's column names; schema 1's are read too.)
    #[serde(rename = "A_n", alias = "A")]
    pub a: f64,
    /// Fitted planar B [–].
    #[serde(rename = "B")]
    pub b: f64,
    /// Standard error of A \[N\], when the points determine it.
    #[serde(rename = "A_se_n", alias = "std_error_a")]
    pub std_error_a: Option<f64>,
    /// Standard error of B, when the points determine it.
    #[serde(rename = "B_se", alias = "std_error_b")]
    pub std_error_b: Option<f64>,
    /// Correlation of A and B, when both are free and determined.
    #[serde(rename = "corr_AB", alias = "correlation_ab")]
    pub correlation_ab: Option<f64>,
    /// Where the fit started, A \[N\]: in a calibration the atlas's literature value, in
    /// `fit-law` the given or data-derived start.
    #[serde(rename = "start_A_n", alias = "literature_a")]
    pub start_a: f64,
    /// Where the fit started, B.
    #[serde(rename = "start_B", alias = "literature_b")]
    pub start_b: f64,
    /// RMS of this ligament's Eq. (10) residuals over all its points \[N\], unweighted (the
    /// weighted one, in units of σ, is `statistics.rms`).
    pub rms_residual_n: f64,
    /// Points of the fit (one per displacement).
    pub n_points: usize,
    /// Points with ε_2D > 0, the only ones that carry information on (A, B).
    pub n_taut: usize,
    /// Whether the points determine the fit, and whether it can be used.
    pub status: FitStatus,
    /// Parameters held fixed (`A`, `B`).
    pub fixed: Vec<String>,
    /// Ligaments fitted jointly with this one through a tied parameter.
    pub tied_with: Vec<String>,
    /// Bounds the fit ends on (`A >= 0`…).
    pub active_bounds: Vec<String>,
    /// Solver iterations.
    pub iterations: u64,
    /// Residual evaluations.
    pub evaluations: u64,
    /// Why the solver stopped.
    pub termination: Termination,
    /// Names of the group's free parameters, in the order of the statistics.
    pub parameters: Vec<Cow<'static, str>>,
    /// RSS, R², AIC/BIC and the covariance of the group's fit.
    pub statistics: FitStatistics,
    /// Distinct minima of a multi-start (best first).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub minima: Vec<Minimum>,
}

/// One ligament going into a group fit.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupMember {
    /// The ligament.
    pub name: String,
    /// Its points.
    pub member: Member,
    /// Literature [A, B], the start of the fit.
    pub literature: [f64; 2],
    /// Fixed values of A and B, if any.
    pub fixed: [Option<f64>; 2],
    /// Where the separable fit starts B, when something better than the literature value is
    /// known (the general fit always starts from the literature values).
    pub start_b: Option<f64>,
}

/// Bounds of A and B for every ligament.
pub(crate) type LawBounds = [[f64; 2]; 2];

/// Fits a group of ligaments. `tie[k]` shares parameter k (0 = A, 1 = B) across the group;
/// `sigma` says whether the weights are known 1/σ (absolute) or the noise is estimated.
pub fn fit_group(
    law: Law,
    members: &[GroupMember],
    tie: [bool; 2],
    bounds: &LawBounds,
    solver: &SolverSettings,
    sigma: Sigma,
) -> Result<Vec<FitReport>> {
    // Parameter layout: per member its A and B, or the group's shared slot.
    let mut specs: Vec<ParamSpec> = Vec::new();
    let mut layout = vec![[0usize; 2]; members.len()];
    for k in 0..2 {
        let label = ["A", "B"][k];
        if tie[k] {
            let first = &members[0];
            let fixed = members.iter().find_map(|m| m.fixed[k]);
            let mut spec =
                ParamSpec::free(label, fixed.unwrap_or(first.literature[k])).bounded(bounds[k][0], bounds[k][1]);
            spec.fixed = fixed.is_some();
            specs.push(spec);
            let idx = specs.len() - 1;
            layout.iter_mut().for_each(|l| l[k] = idx);
        } else {
            for (i, m) in members.iter().enumerate() {
                let name: Cow<'static, str> =
                    if members.len() == 1 { label.into() } else { format!("{}.{label}", m.name).into() };
                let mut spec =
                    ParamSpec::free(name, m.fixed[k].unwrap_or(m.literature[k])).bounded(bounds[k][0], bounds[k][1]);
                spec.fixed = m.fixed[k].is_some();
                specs.push(spec);
                layout[i][k] = specs.len() - 1;
            }
        }
    }
    let params = Parameterization::new(specs)?;
    let outcome = match separable_outcome(law, members, &params, solver, sigma)? {
        Some(outcome) => outcome,
        None => {
            let problem = GroupFitProblem {
                law,
                members: members.iter().map(|m| m.member.clone()).collect(),
                layout: layout.clone(),
            };
            let targets = problem.targets();
            fit(problem, &params, solver, Some(&targets), sigma)?
        }
    };
    let free_names: Vec<Cow<'static, str>> =
        params.free_indices().iter().map(|&i| params.specs[i].name.clone()).collect();
    let position = |slot: usize| params.free_indices().iter().position(|&i| i == slot);
    let mut offset = 0;
    let mut reports = Vec::with_capacity(members.len());
    // What every member of the group shares, moved into the last report, cloned for the others.
    let mut shared = Some((outcome.termination, free_names, outcome.statistics, outcome.minima, outcome.active_bounds));
    for (i, (m, [ia, ib])) in members.iter().zip(&layout).enumerate() {
        let (a, b) = (outcome.params[*ia], outcome.params[*ib]);
        let n = m.member.strain.len();
        // In newtons: a weighted residual is w (F − t), w = 1/σ.
        let rss: f64 =
            outcome.residuals.rows(offset, n).iter().zip(&m.member.weight).map(|(r, w)| (r / w).powi(2)).sum();
        offset += n;
        let (termination, parameters, statistics, minima, active_bounds) =
            if i + 1 == members.len() { shared.take() } else { shared.clone() }.expect("taken by the last member");
        let se = |slot| position(slot).and_then(|k| statistics.std_errors().map(|s| s[k]));
        let correlation_ab = position(*ia).zip(position(*ib)).and_then(|(i, j)| statistics.correlation(i, j));
        reports.push(FitReport {
            name: m.name.clone(),
            a,
            b,
            std_error_a: se(*ia),
            std_error_b: se(*ib),
            correlation_ab,
            start_a: m.literature[0],
            start_b: m.literature[1],
            rms_residual_n: (rss / n.max(1) as f64).sqrt(),
            n_points: n,
            n_taut: m.member.strain.iter().filter(|&&e| e > 0.0).count(),
            status: FitStatus::of(termination.converged, &statistics, a, b),
            fixed: (0..2).filter(|&k| m.fixed[k].is_some()).map(|k| ["A", "B"][k].to_string()).collect(),
            tied_with: members.iter().filter(|o| o.name != m.name).map(|o| o.name.clone()).collect(),
            active_bounds,
            iterations: outcome.iterations,
            evaluations: outcome.evaluations,
            termination,
            parameters,
            statistics,
            minima,
        });
    }
    Ok(reports)
}

#[cfg(test)]
mod tests {
    use super::*;

    const OPEN: LawBounds = [[0.0, f64::INFINITY], [0.0, f64::INFINITY]];

    fn synthetic(law: Law, truth: [f64; 2], strains: &[f64]) -> GroupMember {
        let member = Member::new(strains.to_vec(), strains.iter().map(|&e| law.force(truth, e)).collect());
        GroupMember { name: "SYN".into(), member, literature: [0.2868, 34.62], fixed: [None; 2], start_b: None }
    }

    #[test]
    fn the_projected_problem_solved_through_argmin_s_executor_reaches_the_direct_minimum() {
        // Noisy points of a Funk law, one slack: the two paths must agree on B and on ‖f‖.
        let truth = [40.0, 25.0];
        let strains = [0.012, 0.021, 0.034, -0.01];
        let noise = [0.3, -0.2, 0.25, 0.4];
        let member = Member::new(
            strains.to_vec(),
            strains.iter().zip(noise).map(|(&e, n)| Law::Funk.force(truth, e) + n).collect(),
        );
        let mut direct = Projected::new(Law::Funk, &member, None, 0.0);
        let lm = SolverSettings::default().lm().unwrap();
        let d = lm.minimize_scalar(&mut direct, 30.0, 100).unwrap();
        let e = crate::solver::lm::minimize(direct.clone(), DVector::from_element(1, 30.0), lm, 100).unwrap();
        assert!(d.termination.converged() && e.termination.converged(), "{:?} {:?}", d.termination, e.termination);
        assert!((e.x[0] - d.x).abs() <= 1e-9 * d.x, "B: Executor {} vs direct {}", e.x[0], d.x);
        assert!((e.rss.sqrt() - d.fnorm).abs() <= 1e-12 * d.fnorm, "{} vs {}", e.rss.sqrt(), d.fnorm);
        // The argmin residuals are the direct ones: same norm at any B.
        let r = direct.apply(&DVector::from_element(1, 20.0)).unwrap();
        assert!((r.norm() - direct.evaluate(20.0).fnorm).abs() < 1e-12);
    }

    fn one(law: Law, m: GroupMember) -> FitReport {
        fit_group(law, &[m], [false; 2], &OPEN, &SolverSettings::default(), Sigma::Relative).unwrap().remove(0)
    }

    #[test]
    fn recovers_known_parameters_from_synthetic_targets() {
        for law in [Law::Funk, Law::Literal] {
            let truth = [0.41, 22.5];
            let r = one(law, synthetic(law, truth, &[0.02, 0.05, 0.09, 0.13, -0.04]));
            assert!((r.a - truth[0]).abs() < 1e-10 * truth[0], "{law:?}: A = {}", r.a);
            assert!((r.b - truth[1]).abs() < 1e-10 * truth[1], "{law:?}: B = {}", r.b);
            assert_eq!((r.status, r.n_taut, r.n_points), (FitStatus::Determined, 4, 5));
            assert_eq!(r.statistics.n, 4, "the slack point is not an observation");
            assert!(r.rms_residual_n < 1e-10);
            // A and B of this law are strongly anti-correlated.
            assert!(r.correlation_ab.unwrap() < -0.9, "{:?}", r.correlation_ab);
        }
    }

    #[test]
    fn too_few_taut_points_are_reported_not_hidden() {
        let r = one(Law::Funk, synthetic(Law::Funk, [0.3, 30.0], &[0.05, -0.02, -0.1]));
        assert_eq!(r.status, FitStatus::Underdetermined);
        let r = one(Law::Funk, synthetic(Law::Funk, [0.3, 30.0], &[0.05, 0.08, -0.1]));
        assert_eq!(r.status, FitStatus::ExactlyDetermined);
        assert!(r.std_error_a.is_none());
        assert!((r.a - 0.3).abs() < 1e-9 && (r.b - 30.0).abs() < 1e-8, "{r:?}");
        let r = one(Law::Funk, synthetic(Law::Funk, [0.3, 30.0], &[-0.05, -0.1]));
        assert_eq!(r.status, FitStatus::Underdetermined);
        // No taut point: the parameters stay at the start (to the rounding of the bound transform).
        assert!((r.a / 0.2868 - 1.0).abs() < 1e-14 && (r.b / 34.62 - 1.0).abs() < 1e-14, "{r:?}");
    }

    #[test]
    fn a_fixed_b_leaves_a_to_fit() {
        let mut m = synthetic(Law::Funk, [0.3, 30.0], &[0.05, 0.08, 0.1]);
        m.fixed[1] = Some(30.0);
        let r = one(Law::Funk, m);
        assert_eq!((r.b, r.fixed.clone(), r.parameters.clone()), (30.0, vec!["B".to_string()], vec![Cow::from("A")]));
        assert!((r.a - 0.3).abs() < 1e-12 && r.status == FitStatus::Determined && r.std_error_b.is_none());
    }

    #[test]
    fn a_tied_b_is_one_parameter_for_the_group() {
        let mut m1 = synthetic(Law::Funk, [0.3, 25.0], &[0.05, 0.08, 0.1]);
        let mut m2 = synthetic(Law::Funk, [0.7, 25.0], &[0.02, 0.04, 0.12]);
        m1.name = "L1".into();
        m2.name = "L2".into();
        let r =
            fit_group(Law::Funk, &[m1, m2], [false, true], &OPEN, &SolverSettings::default(), Sigma::Relative).unwrap();
        assert_eq!(r[0].parameters, vec!["L1.A", "L2.A", "B"]);
        assert!((r[0].b - 25.0).abs() < 1e-9 && r[0].b == r[1].b);
        assert!((r[0].a - 0.3).abs() < 1e-10 && (r[1].a - 0.7).abs() < 1e-10);
        assert_eq!((r[0].tied_with.clone(), r[0].statistics.n, r[0].statistics.p), (vec!["L2".to_string()], 6, 3));
    }

    /// Noisy targets (a residual at the minimum), with weights.
    fn noisy(law: Law, truth: [f64; 2], strains: &[f64]) -> GroupMember {
        let mut m = synthetic(law, truth, strains);
        for (k, t) in m.member.target.iter_mut().enumerate() {
            *t *= 1.0 + 0.03 * if k % 2 == 0 { 1.0 } else { -1.0 };
        }
        m.member.weight = (0..strains.len()).map(|k| 1.0 + 0.25 * k as f64).collect();
        m
    }

    fn fit_with(law: Law, m: &GroupMember, separable: bool) -> FitReport {
        let s = SolverSettings { separable, ..SolverSettings::default() };
        fit_group(law, std::slice::from_ref(m), [false; 2], &OPEN, &s, Sigma::Relative).unwrap().remove(0)
    }

    #[test]
    fn projecting_a_out_reaches_the_minimum_of_the_full_fit() {
        let cases = [
            (Law::Funk, [0.41, 22.5], vec![0.02, 0.05, 0.09, 0.13, -0.04]),
            (Law::Literal, [0.41, 22.5], vec![0.02, 0.05, 0.09, 0.13]),
            (Law::Blankevoort, [120.0, 0.03], vec![0.01, 0.04, 0.08, 0.12, 0.2]),
        ];
        for (law, truth, strains) in cases {
            let mut m = noisy(law, truth, &strains);
            if law == Law::Blankevoort {
                m.literature = [100.0, 0.05];
            }
            let (full, projected) = (fit_with(law, &m, false), fit_with(law, &m, true));
            assert!(projected.evaluations != full.evaluations || projected.iterations != full.iterations);
            // The full run stops on ftol = 1e-12, which fixes the minimum to about 1e-9.
            assert!((projected.a / full.a - 1.0).abs() < 1e-8, "{law:?}: A {} vs {}", projected.a, full.a);
            assert!((projected.b / full.b - 1.0).abs() < 1e-8, "{law:?}: B {} vs {}", projected.b, full.b);
            // The projected one sits closer to the normal equations Jᵀf = 0 of the full problem.
            let problem = GroupFitProblem { law, members: vec![m.member.clone()], layout: vec![[0, 1]] };
            let cosine = |r: &FitReport| {
                let x = DVector::from_vec(vec![r.a, r.b]);
                let (f, j) = (problem.apply(&x).unwrap(), problem.jacobian(&x).unwrap());
                (0..2).map(|k| (j.column(k).dot(&f) / (j.column(k).norm() * f.norm())).abs()).fold(0.0, f64::max)
            };
            assert!(cosine(&projected) < 1e-12, "{law:?}: {} (full run: {})", cosine(&projected), cosine(&full));
            // The weighted RMS is what both minimise (rms_residual_n is in newtons, unweighted).
            assert!(projected.statistics.rms <= full.statistics.rms * (1.0 + 1e-12));
            assert_eq!((projected.status, projected.parameters.clone()), (full.status, full.parameters.clone()));
            let (se_p, se_f) = (projected.std_error_b.unwrap(), full.std_error_b.unwrap());
            assert!((se_p / se_f - 1.0).abs() < 1e-6, "{law:?}: se(B) {se_p} vs {se_f}");
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(2000), ..Default::default() })]

        /// On random noisy data the projected fit and LM on (A, B) (run to tight tolerances)
        /// reach the same minimum, and the projected one is no worse.
        #[test]
        fn the_projected_minimum_is_the_full_minimum(a in 0.05f64..2.0, b in 5.0f64..60.0,
                                                   strains in proptest::collection::vec(-0.05f64..0.12, 3..7),
                                                   noise in proptest::collection::vec(-0.05f64..0.05, 7)) {
            let law = Law::Funk;
            let mut m = synthetic(law, [a, b], &strains);
            for (t, e) in m.member.target.iter_mut().zip(&noise) {
                *t *= 1.0 + e;
            }
            proptest::prop_assume!(strains.iter().filter(|&&e| e > 0.01).count() >= 3);
            let tight = SolverSettings { ftol: 1e-15, xtol: 1e-15, ..SolverSettings::default() };
            let run = |separable| {
                let s = SolverSettings { separable, ..tight };
                fit_group(law, std::slice::from_ref(&m), [false; 2], &OPEN, &s, Sigma::Relative).unwrap().remove(0)
            };
            let (projected, full) = (run(true), run(false));
            let scale = m.member.target.iter().fold(0.0, |x: f64, t| x.max(t.abs()));
            proptest::prop_assume!(full.status == FitStatus::Determined && full.active_bounds.is_empty());
            proptest::prop_assert_eq!(projected.status, FitStatus::Determined);
            // Along the A–B valley (correlation near -1) lmder stops where the sum of squares is
            // flat to rounding, up to ~1e-6 away in ill-conditioned cases: far inside the standard
            // errors. The projected fit sits on the normal equations Jᵀf = 0 to rounding.
            let (se_a, se_b) = (projected.std_error_a.unwrap(), projected.std_error_b.unwrap());
            proptest::prop_assert!((projected.a - full.a).abs() <= 1e-3 * se_a + 1e-9 * full.a, "A {} vs {} (se {se_a})", projected.a, full.a);
            proptest::prop_assert!((projected.b - full.b).abs() <= 1e-3 * se_b + 1e-9 * full.b, "B {} vs {} (se {se_b})", projected.b, full.b);
            let problem = GroupFitProblem { law, members: vec![m.member.clone()], layout: vec![[0, 1]] };
            let x = DVector::from_vec(vec![projected.a, projected.b]);
            let (f, j) = (problem.apply(&x).unwrap(), problem.jacobian(&x).unwrap());
            for k in 0..2 {
                let cosine = (j.column(k).dot(&f) / (j.column(k).norm() * f.norm())).abs();
                // The residuals themselves carry rounding of ε·|target|, which floors the cosine.
                let floor = 16.0 * f64::EPSILON * scale * (strains.len() as f64).sqrt() / f.norm();
                proptest::prop_assert!(cosine < 1e-12 + floor, "cosine {cosine} (floor {floor})");
            }
            proptest::prop_assert!(projected.statistics.rms <= full.statistics.rms * (1.0 + 1e-10) + 1e-14 * scale);
        }
    }

    #[test]
    fn the_projected_fit_does_not_land_on_the_linear_plateau_at_b_zero() {
        // From B = 34.62 the first Gauss–Newton step points far below B = 0; a step to B ≈ 0
        // (where the law is a line, a plateau of the sum of squares) used to end the fit there,
        // at A = 2.9e15, B = 7e-15, with 20 times the residual of the minimum.
        let strains = [0.05407952088042241, 0.02046862651932019, 0.0, 0.11805089660192924];
        let noise = [0.010251124875631968, 0.04973674780073829, 0.0, 0.029490393696496895];
        let mut m = synthetic(Law::Funk, [1.9203531124583357, 6.969834002026229], &strains);
        m.member.target.iter_mut().zip(noise).for_each(|(t, e)| *t *= 1.0 + e);
        let (projected, full) = (fit_with(Law::Funk, &m, true), fit_with(Law::Funk, &m, false));
        assert!((projected.b / 7.289325895855 - 1.0).abs() < 1e-11, "{projected:?}");
        assert!((projected.a / full.a - 1.0).abs() < 1e-9 && (projected.b / full.b - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_mapped_start_outside_the_bounds_is_not_used() {
        let mut m = noisy(Law::Funk, [0.3, 30.0], &[0.05, 0.08, 0.1]);
        m.start_b = Some(5.0);
        let bounds = [[0.0, f64::INFINITY], [10.0, f64::INFINITY]];
        let s = SolverSettings::default();
        let r = fit_group(Law::Funk, std::slice::from_ref(&m), [false; 2], &bounds, &s, Sigma::Relative).unwrap();
        m.start_b = None;
        let plain = fit_group(Law::Funk, std::slice::from_ref(&m), [false; 2], &bounds, &s, Sigma::Relative).unwrap();
        assert_eq!(r, plain);
        assert!(r[0].b > 10.0 && r[0].status == FitStatus::Determined, "{:?}", r[0]);
    }

    #[test]
    fn projected_residual_derivative_matches_central_differences() {
        for fixed_a in [None, Some(0.5)] {
            let m = noisy(Law::Funk, [0.41, 22.5], &[0.02, 0.05, 0.09, -0.01]);
            let mut p = Projected::new(Law::Funk, &m.member, fixed_a, 0.0);
            let (b, h) = (19.0, 1e-6);
            let at = p.evaluate(b);
            let half_rss = |p: &mut Projected, b: f64| 0.5 * p.evaluate(b).fnorm.powi(2);
            let fd = (half_rss(&mut p, b + h) - half_rss(&mut p, b - h)) / (2.0 * h);
            assert!((at.jtf - fd).abs() < 1e-6 * fd.abs(), "{fixed_a:?}: {} vs {fd}", at.jtf);
        }
    }

    #[test]
    fn a_fixed_a_and_a_projection_outside_the_bounds_fall_back_or_agree() {
        let mut m = noisy(Law::Funk, [0.3, 30.0], &[0.05, 0.08, 0.1]);
        m.fixed[0] = Some(0.3);
        let (full, projected) = (fit_with(Law::Funk, &m, false), fit_with(Law::Funk, &m, true));
        assert!((projected.b / full.b - 1.0).abs() < 1e-10 && projected.a == 0.3);
        // Targets that fall with strain want B < 0: the projection does not end strictly
        // inside the bounds, so the general path fits (and finds no minimum, B -> 0, A -> inf).
        let falling = GroupMember {
            member: Member::new(vec![0.05, 0.1, 0.2], vec![3.0, 2.0, 1.0]),
            ..synthetic(Law::Funk, [0.3, 30.0], &[0.05])
        };
        let (full, projected) = (fit_with(Law::Funk, &falling, false), fit_with(Law::Funk, &falling, true));
        assert_eq!(projected, full);
        assert_eq!(projected.status, FitStatus::Underdetermined);
    }

    #[test]
    fn group_jacobian_matches_central_differences() {
        let p = GroupFitProblem {
            law: Law::Funk,
            members: vec![
                Member { strain: vec![0.03, 0.11, -0.02], target: vec![1.0, 2.0, 0.0], weight: vec![1.0, 0.5, 2.0] },
                Member::new(vec![0.05, 0.07], vec![1.5, 2.5]),
            ],
            layout: vec![[0, 2], [1, 2]],
        };
        let x = DVector::from_vec(vec![0.3, 0.5, 25.0]);
        let jac = p.jacobian(&x).unwrap();
        for k in 0..3 {
            let h = 1e-6 * x[k];
            let mut dx = DVector::zeros(3);
            dx[k] = h;
            let fd = (p.apply(&(&x + &dx)).unwrap() - p.apply(&(&x - &dx)).unwrap()) / (2.0 * h);
            for j in 0..5 {
                assert!((jac[(j, k)] - fd[j]).abs() <= 1e-7 * (1.0 + fd[j].abs()), "J[{j},{k}]");
            }
        }
    }
}
