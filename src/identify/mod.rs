//! Identification of attachment geometry from target outcomes (`talus identify`): an outer
//! least-squares fit over named atlas parameters, each bounded around the atlas, whose inner
//! loop is the whole pipeline (3D targets, calibration, sweeps); scalar and curve targets, an
//! optional prior toward the atlas, multi-start, and the identifiability of the result.

pub mod profile;
pub mod tradeoff;

use std::path::{Path, PathBuf};
use std::time::Instant;

use argmin::core::{Error as ArgminError, Jacobian, Operator};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{rule, Error, Result};
use crate::experiment::output::Output;
use crate::experiment::perturbed::{perturbed_run, read_outputs};
use crate::experiment::sensitivity::{output_jacobian, DerivativeMethod};
use crate::experiment::view::SweepName;
use crate::experiment::{Experiment, ExperimentResult};
use crate::geometry::atlas::Atlas;
use crate::geometry::parameter::ParameterPath;
use crate::geometry::pattern;
use crate::geometry::priors::{End, Priors};
use crate::io::read_toml;
use crate::io::stamp::{Layout, Stamp};
use crate::solver::driver::{fit, MultiStart, SolverKind, SolverSettings, Termination};
use crate::solver::parameters::{ParamSpec, Parameterization};
use crate::solver::statistics::Sigma;
use crate::solver::svd::{svd, Svd};
use crate::statics::equilibrium::EquilibriumSolver;

/// Parameters to identify: a pattern, the bound of the shift from the atlas, and optionally
/// a prior (σ) pulling the shift toward zero.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct IdParameter {
    /// The atlas parameters (a pattern such as `PTT.tfs.*`).
    pub pattern: String,
    /// Largest shift from the atlas either way [parameter units].
    pub bound: f64,
    /// Standard deviation of a prior toward the atlas, if any.
    #[serde(default)]
    pub prior_sigma: Option<f64>,
}

/// A target value of one output; the residual is weight · (model − value) / scale, the scale
/// being |value| (a relative error) unless given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScalarTarget {
    /// The output (`sim1.dorsiflexion_deg`…).
    pub output: String,
    /// Its target value.
    pub value: f64,
    /// Scale of the residual (default |value|).
    #[serde(default)]
    pub scale: Option<f64>,
    /// Weight of the residual.
    #[serde(default = "one")]
    pub weight: f64,
}

/// A range an output must stay in (an anatomist's check, such as a ligament's 3D length
/// `length_3d.CF` within a published range): an exact penalty, zero inside [min, max] and
/// weight · excess / scale outside, so that LM keeps it unless the targets pay more than the
/// weight for leaving.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Constraint {
    /// The output (`length_3d.CF`, `frontal_angle.ATF`…).
    pub output: String,
    /// Its least allowed value.
    #[serde(default)]
    pub min: Option<f64>,
    /// Its largest allowed value.
    #[serde(default)]
    pub max: Option<f64>,
    /// Scale of the excess [output units] (default 1).
    #[serde(default = "one")]
    pub scale: f64,
    /// Weight of the penalty (default 100: a 0.01-unit excess costs as much as a unit residual).
    #[serde(default = "hundred")]
    pub weight: f64,
}

fn hundred() -> f64 {
    100.0
}

/// The anatomical priors weighed into the objective ([`Priors`]): each ligament's neutral 3D
/// length and each length change along `simulation` as a residual weight · (value − mean) / SD,
/// and each change's in-vivo sign as an exact penalty.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AnatomyTerms {
    /// The priors file, relative to this file (default: the bundled priors).
    #[serde(default)]
    pub priors: Option<PathBuf>,
    /// The sweep the length changes are read along: a simulation's name, or `spatial.CASE`
    /// (a sagittal case: its cables' 3D lengths at its ends).
    pub simulation: String,
    /// Weight of every prior's residual (0: reported beside the targets, not fitted).
    #[serde(default = "one")]
    pub weight: f64,
    /// Least magnitude of a change with its in-vivo sign (a fraction, default 0.005), below
    /// which the penalty 100 · (shortfall) applies; 0 turns the sign penalty off.
    #[serde(default = "default_sign_margin")]
    pub sign_margin: f64,
}

fn default_sign_margin() -> f64 {
    0.005
}

impl AnatomyTerms {
    /// The priors the table names (relative to `dir`, the identification file's folder), or the
    /// bundled ones.
    pub fn read_priors(&self, dir: &Path) -> Result<std::borrow::Cow<'static, Priors>> {
        Ok(match &self.priors {
            Some(p) => std::borrow::Cow::Owned(Priors::from_file(dir.join(p))?),
            None => std::borrow::Cow::Borrowed(Priors::bundled()),
        })
    }
}

/// An anatomy weight: finite and ≥ 0, else the error naming `path`'s `[anatomy] weight`.
fn check_anatomy_weight(path: &Path, weight: f64) -> Result<()> {
    if weight.is_finite() && weight >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(path, "anatomy", "weight", weight.to_string(), "must be finite and >= 0"))
    }
}

/// A measured curve: a CSV of loads and measured values, each row compared with the sweep's
/// output at that load. By default a moment–angle curve of a planar simulation (columns
/// `m_ext_nm` and `theta_deg`, the output `theta_deg_at.X`); with `output`, any family read at
/// a value of the sweep (`inversion_deg_at.X`, `force_n_at.X.CF`, X standing for each row's
/// load) of a simulation or a spatial case (`spatial.inversion_pf0_ATF`), from the columns
/// `load` and `value`; `scale` in the output's unit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CurveTarget {
    /// The CSV, relative to the identification file.
    pub file: PathBuf,
    /// The sweep it is compared with: a simulation's name, or `spatial.CASE`.
    pub simulation: String,
    /// The output read at each load, with `X` for the load (default `theta_deg_at.X`).
    #[serde(default)]
    pub output: Option<String>,
    /// Scale of the residuals (the output's unit; degrees for the default).
    #[serde(default = "one")]
    pub scale: f64,
    /// Weight of the residuals.
    #[serde(default = "one")]
    pub weight: f64,
}

impl CurveTarget {
    /// The CSV's two columns: the load's and the measured value's.
    fn columns(&self) -> (&'static str, &'static str) {
        match self.output {
            None => ("m_ext_nm", "theta_deg"),
            Some(_) => ("load", "value"),
        }
    }

    /// The output compared with the row at `load`, or why the template makes none.
    fn output_at(&self, load: f64) -> std::result::Result<Output, String> {
        let template = self.output.as_deref().unwrap_or("theta_deg_at.X");
        let parts: Vec<&str> = template.split('.').collect();
        if parts.iter().filter(|p| **p == "X").count() != 1 {
            return Err("must hold `X` (the load) once as a part between dots, as in `inversion_deg_at.X`".into());
        }
        let at = load.to_string();
        let named: Vec<&str> = parts.iter().map(|p| if *p == "X" { at.as_str() } else { p }).collect();
        format!("{}.{}", self.simulation, named.join(".")).parse()
    }
}

fn one() -> f64 {
    1.0
}

fn yes() -> bool {
    true
}

fn default_iterations() -> u64 {
    60
}

fn default_step() -> f64 {
    1e-4
}

fn default_starts() -> usize {
    1
}

fn default_profile_points() -> usize {
    8
}

fn default_profile_span() -> f64 {
    3.0
}

/// An identification file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct IdentifyFile {
    /// Name, the default results folder.
    pub name: String,
    /// What it identifies.
    #[serde(default)]
    pub description: String,
    /// The experiment whose pipeline is the inner loop, relative to this file.
    pub experiment: PathBuf,
    /// The atlas to start from, relative to this file, instead of the experiment's own.
    #[serde(default)]
    pub atlas: Option<PathBuf>,
    /// Outer solver: `lm` on the sensitivities or `nelder-mead`.
    #[serde(default)]
    pub solver: SolverKind,
    /// How LM's sensitivities are computed: `exact` (the default: dual numbers and the implicit
    /// function theorem through the fits and the equilibria) or `finite-differences` (forward
    /// differences of whole runs, with `step`).
    #[serde(default)]
    pub sensitivities: DerivativeMethod,
    /// Starts (a seeded Latin hypercube within the bounds when > 1).
    #[serde(default = "default_starts")]
    pub starts: usize,
    /// Seed of the starts.
    #[serde(default)]
    pub seed: u64,
    /// Iteration budget of the outer solver.
    #[serde(default = "default_iterations")]
    pub max_iterations: u64,
    /// Step of `finite-differences` sensitivities [parameter units].
    #[serde(default = "default_step")]
    pub step: f64,
    /// Where to copy the identified atlas as well (relative to this file), once the
    /// identification has converged; a converged one is always written to the output folder as
    /// [`IDENTIFIED_ATLAS`], an unconverged one nowhere. Never one of the identification's inputs.
    #[serde(default)]
    pub write_atlas: Option<PathBuf>,
    /// Profiles of the objective along this many of the least determined directions of the
    /// posterior (0: none), each at `profile_points` distances over ±`profile_span` posterior
    /// sds; they need a posterior, so a prior or more targets than parameters.
    #[serde(default)]
    pub profiles: usize,
    /// Points per profile.
    #[serde(default = "default_profile_points")]
    pub profile_points: usize,
    /// Half-width of a profile, in posterior sds along its direction.
    #[serde(default = "default_profile_span")]
    pub profile_span: f64,
    /// Count a geometry whose ligament fits end on a bound (a ligament calibrated to A = 0,
    /// i.e. removed) as a failed evaluation, so that the identification keeps every ligament.
    #[serde(default = "yes")]
    pub reject_bound_fits: bool,
    /// The parameters identified.
    #[serde(rename = "parameter")]
    pub parameters: Vec<IdParameter>,
    /// Scalar targets.
    #[serde(rename = "target", default)]
    pub targets: Vec<ScalarTarget>,
    /// Moment–angle curve targets.
    #[serde(rename = "curve", default)]
    pub curves: Vec<CurveTarget>,
    /// Ranges outputs must stay in.
    #[serde(rename = "constraint", default)]
    pub constraints: Vec<Constraint>,
    /// Anatomical priors weighed into the objective.
    #[serde(default)]
    pub anatomy: Option<AnatomyTerms>,
}

/// One residual of the objective.
#[derive(Clone, Debug, PartialEq)]
struct Term {
    output: Output,
    value: f64,
    scale: f64,
    weight: f64,
    /// The file's entry that set it (`target[0]`, `curve[1]`, `anatomy`).
    entry: String,
}

/// One constraint, checked: the penalty is weight · (v − max or min − v) / scale outside.
#[derive(Clone, Debug, PartialEq)]
struct Limit {
    output: Output,
    min: f64,
    max: f64,
    scale: f64,
    weight: f64,
    /// The file's entry and field that set it (`constraint[0]` `weight`, `anatomy` `sign_margin`).
    entry: (String, &'static str),
}

impl Limit {
    /// The penalty residual at value v, and its derivative in v.
    fn penalty(&self, v: f64) -> (f64, f64) {
        let k = self.weight / self.scale;
        if v > self.max {
            (k * (v - self.max), k)
        } else if v < self.min {
            (k * (v - self.min), k)
        } else {
            (0.0, 0.0)
        }
    }
}

/// The outer problem: shifts of the parameters → weighted target residuals, constraint
/// penalties (the anatomy's sign penalties among them), anatomical prior terms and coordinate
/// prior terms, in that order.
#[derive(Clone)]
pub struct IdentifyProblem {
    experiment: Experiment,
    parameters: Vec<ParameterPath>,
    terms: Vec<Term>,
    limits: Vec<Limit>,
    /// The anatomical priors' residuals: value the prior's mean, scale its SD.
    anatomy: Vec<Term>,
    priors: Vec<Option<f64>>,
    step: f64,
    derivatives: DerivativeMethod,
    solver: EquilibriumSolver,
    reject_bound_fits: bool,
    /// Pipeline runs so far (shared by the clones the solvers make).
    runs: std::sync::Arc<std::sync::atomic::AtomicU64>,
    /// The last run, which the exact Jacobian at the point just evaluated reuses.
    last: LastRun,
}

/// A run of the pipeline at some shifts.
type Run = std::sync::Arc<(Experiment, ExperimentResult)>;

/// The last successful run of one problem and its shifts. LM evaluates the residuals at a point
/// and then its Jacobian there: one run serves both. A clone starts empty, so that parallel
/// starts keep their own.
#[derive(Default)]
struct LastRun(std::sync::Mutex<Option<(Vec<f64>, Run)>>);

impl Clone for LastRun {
    fn clone(&self) -> LastRun {
        LastRun::default()
    }
}

impl LastRun {
    /// The run at exactly these shifts (bit for bit), if it is the last one.
    fn at(&self, x: &[f64]) -> Option<Run> {
        let last = self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        last.as_ref()
            .filter(|(at, _)| at.len() == x.len() && at.iter().zip(x).all(|(a, b)| a.to_bits() == b.to_bits()))
            .map(|(_, run)| run.clone())
    }

    fn keep(&self, x: &[f64], run: Run) {
        *self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner()) = Some((x.to_vec(), run));
    }
}

impl IdentifyProblem {
    /// Every output the objective reads: the targets', the constraints', the anatomy's.
    fn read(&self) -> Vec<Output> {
        let terms = self.terms.iter().map(|t| t.output.clone());
        terms
            .chain(self.limits.iter().map(|l| l.output.clone()))
            .chain(self.anatomy.iter().map(|t| t.output.clone()))
            .collect()
    }

    /// The RMS relative difference of the targets as `result` (a run on `atlas`) gives them:
    /// what identify.json reports as `rms_relative_identified` for the identified atlas.
    pub fn targets_rms_relative(&self, atlas: &Atlas, result: &ExperimentResult) -> Result<f64> {
        let outputs: Vec<Output> = self.terms.iter().map(|t| t.output.clone()).collect();
        let values = read_outputs(atlas, result, &outputs).complete()?;
        Ok(rms(self.terms.iter().zip(values).map(|(t, v)| relative(v, t.value))))
    }

    /// The anatomy as `result` (a run on `atlas`) has it: the worst |z| over the `[anatomy]`
    /// priors (neutral lengths and length changes), and whether every length change has its
    /// in-vivo sign (None without a change prior).
    pub fn anatomy_scores(&self, atlas: &Atlas, result: &ExperimentResult) -> Result<(f64, Option<bool>)> {
        let outputs: Vec<Output> = self.anatomy.iter().map(|t| t.output.clone()).collect();
        let values = read_outputs(atlas, result, &outputs).complete()?;
        let worst = self.anatomy.iter().zip(&values).map(|(t, v)| ((v - t.value) / t.scale).abs()).fold(0.0, f64::max);
        let signs: Vec<bool> = self
            .anatomy
            .iter()
            .zip(&values)
            .filter(|(t, _)| t.output.is_length_change())
            .map(|(t, v)| v * t.value > 0.0)
            .collect();
        Ok((worst, (!signs.is_empty()).then(|| signs.iter().all(|&s| s))))
    }

    /// The pipeline run at shifts x: the last one if it was there, else a new one (counted).
    fn run(&self, x: &[f64]) -> Result<Run> {
        if let Some(run) = self.last.at(x) {
            return Ok(run);
        }
        self.runs.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let cases = crate::experiment::perturbed::cases_read(&self.read());
        let run = Run::new(perturbed_run(
            &self.experiment,
            &self.parameters,
            x,
            &self.solver,
            self.reject_bound_fits,
            &cases,
        )?);
        self.last.keep(x, run.clone());
        Ok(run)
    }

    /// The experiment whose pipeline is the inner loop.
    pub fn experiment(&self) -> &Experiment {
        &self.experiment
    }

    /// Pipeline runs so far, by this problem and its clones.
    pub fn pipeline_runs(&self) -> u64 {
        self.runs.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Model outputs at shifts x (the targets', the constraints', the anatomy's); Err when the
    /// pipeline fails there.
    pub fn outputs(&self, x: &[f64]) -> Result<Vec<f64>> {
        let run = self.run(x)?;
        read_outputs(&run.0.atlas, &run.1, &self.read()).complete()
    }

    /// Residuals, or None where the pipeline fails.
    fn residuals(&self, x: &[f64]) -> Option<Vec<f64>> {
        let model = self.outputs(x).ok()?;
        let term = |(t, m): (&Term, &f64)| t.weight * (m - t.value) / t.scale;
        let (n, k) = (self.terms.len(), self.limits.len());
        let mut r: Vec<f64> = self.terms.iter().zip(&model).map(term).collect();
        r.extend(self.limits.iter().zip(&model[n..]).map(|(l, v)| l.penalty(*v).0));
        r.extend(self.anatomy.iter().zip(&model[n + k..]).map(term));
        r.extend(self.priors.iter().zip(x).filter_map(|(p, v)| p.map(|s| v / s)));
        Some(r)
    }

    /// Refuses a start the solver could not take, naming the file's entry that made it so: a
    /// pipeline that fails at the starting atlas, or a residual that is not finite or so large
    /// that the sum of squares overflows (a weight of 1e300).
    fn check_start(&self, path: &Path) -> Result<()> {
        let zero = vec![0.0; self.parameters.len()];
        let model = self.outputs(&zero).map_err(|e| e.within("the pipeline at the starting atlas"))?;
        let r = self.residuals(&zero).expect("the run at the start is there");
        let largest = (f64::MAX / r.len().max(1) as f64).sqrt();
        let (n, k) = (self.terms.len(), self.limits.len());
        for (t, i) in self.terms.iter().zip(0..).chain(self.anatomy.iter().zip(n + k..)) {
            let (rv, m) = (r[i], model[i]);
            if rv.is_nan() || rv.abs() > largest {
                let reason = format!(
                    "makes the residual of {} = weight * (model - value) / scale = {:e} * ({m:e} - {:e}) / {:e} = {rv:e} at the starting atlas, beyond the {largest:.1e} a sum of squares holds",
                    t.output, t.weight, t.value, t.scale
                );
                return Err(Error::invalid(path, &t.entry, "weight", format!("{:e}", t.weight), &reason));
            }
        }
        for ((l, rv), m) in self.limits.iter().zip(&r[n..n + k]).zip(&model[n..]) {
            if rv.is_nan() || rv.abs() > largest {
                let reason = format!(
                    "makes the penalty of {} = {rv:e} at the starting atlas (model {m:e}, bounds [{:e}, {:e}]), beyond the {largest:.1e} a sum of squares holds",
                    l.output, l.min, l.max
                );
                let value = if l.entry.1 == "weight" { l.weight } else { l.min.max(-l.max) };
                return Err(Error::invalid(path, &l.entry.0, l.entry.1, format!("{value:e}"), &reason));
            }
        }
        Ok(())
    }

    fn n_residuals(&self) -> usize {
        self.terms.len() + self.limits.len() + self.anatomy.len() + self.priors.iter().filter(|p| p.is_some()).count()
    }

    /// The residuals' exact Jacobian at shifts x: the run there (usually the one the residuals
    /// just made) and [`output_jacobian`].
    fn exact_jacobian(&self, x: &[f64]) -> Result<DMatrix<f64>> {
        let run = self.run(x)?;
        let (experiment, result) = &*run;
        let outputs = self.read();
        let d = output_jacobian(experiment, result, &self.parameters, &outputs)?;
        let mut jac = DMatrix::zeros(self.n_residuals(), x.len());
        for (i, t) in self.terms.iter().enumerate() {
            jac.set_row(i, &(d.row(i) * (t.weight / t.scale)));
        }
        let n = self.terms.len();
        if !self.limits.is_empty() {
            let values = read_outputs(&experiment.atlas, result, &outputs[n..n + self.limits.len()]).complete()?;
            for (j, (l, v)) in self.limits.iter().zip(values).enumerate() {
                jac.set_row(n + j, &(d.row(n + j) * l.penalty(v).1));
            }
        }
        let n = n + self.limits.len();
        for (j, t) in self.anatomy.iter().enumerate() {
            jac.set_row(n + j, &(d.row(n + j) * (t.weight / t.scale)));
        }
        let priors = self.priors.iter().enumerate().filter_map(|(k, p)| p.map(|s| (k, s)));
        for (row, (k, sigma)) in (n + self.anatomy.len()..).zip(priors) {
            jac[(row, k)] = 1.0 / sigma;
        }
        Ok(jac)
    }
}

impl Operator for IdentifyProblem {
    type Param = DVector<f64>;
    type Output = DVector<f64>;

    /// A failed evaluation is never a good one: its residuals are NaN, which every solver rejects.
    fn apply(&self, x: &DVector<f64>) -> std::result::Result<DVector<f64>, ArgminError> {
        Ok(match self.residuals(x.as_slice()) {
            Some(r) => DVector::from_vec(r),
            None => DVector::from_element(self.n_residuals(), f64::NAN),
        })
    }
}

impl Jacobian for IdentifyProblem {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;

    /// Exact ([`output_jacobian`]), or forward differences of the residuals (backward where
    /// the forward point fails) with the columns in parallel.
    fn jacobian(&self, x: &DVector<f64>) -> std::result::Result<DMatrix<f64>, ArgminError> {
        if self.derivatives == DerivativeMethod::Exact {
            return self.exact_jacobian(x.as_slice()).map_err(|e| ArgminError::msg(e.to_string()));
        }
        let base =
            self.residuals(x.as_slice()).ok_or_else(|| ArgminError::msg("the pipeline fails at the current point"))?;
        let columns: Vec<Option<Vec<f64>>> = (0..x.len())
            .into_par_iter()
            .map(|k| {
                for h in [self.step, -self.step] {
                    let mut xh = x.clone();
                    xh[k] += h;
                    if let Some(r) = self.residuals(xh.as_slice()) {
                        return Some(r.iter().zip(&base).map(|(a, b)| (a - b) / h).collect());
                    }
                }
                None
            })
            .collect();
        let mut jac = DMatrix::zeros(base.len(), x.len());
        for (k, c) in columns.into_iter().enumerate() {
            let c = c.ok_or_else(|| ArgminError::msg(format!("the pipeline fails on both sides of parameter {k}")))?;
            jac.set_column(k, &DVector::from_vec(c));
        }
        Ok(jac)
    }
}

/// A loaded identification.
pub struct Identification {
    /// The identification file.
    pub path: PathBuf,
    /// Its contents.
    pub file: IdentifyFile,
    /// The objective.
    pub problem: IdentifyProblem,
    /// Per parameter, the largest shift either way.
    pub bounds: Vec<f64>,
}

/// Reads a curve CSV: its `columns` (the load's and the value's), a row each.
pub fn read_curve(path: &Path, columns: (&str, &str)) -> Result<Vec<(f64, f64)>> {
    let parse = |message: String| Error::Parse { path: path.to_path_buf(), format: "curve CSV", message };
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(std::io::Cursor::new(crate::io::read_bytes(path, "curve CSV")?));
    let h = r.headers().map_err(|e| parse(e.to_string()))?.clone();
    let (x, y) = columns;
    let (Some(xi), Some(yi)) = (h.iter().position(|c| c == x), h.iter().position(|c| c == y)) else {
        return Err(parse(format!("the header must name `{x}` and `{y}`")));
    };
    let mut out = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| parse(e.to_string()))?;
        let line = rec.position().map_or(0, |p| p.line());
        let num = |i: usize, name: &str| -> Result<f64> {
            let t = rec.get(i).unwrap_or("");
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| parse(format!("line {line}: `{name}` = {t:?} is not a finite number")))
        };
        out.push((num(xi, x)?, num(yi, y)?));
    }
    Ok(out)
}

/// A target's value, scale and weight: finite, scale > 0, weight >= 0.
fn check_term(path: &Path, entry: &str, value: f64, scale: f64, weight: f64) -> Result<()> {
    let bad = |field: &str, v: f64, reason: &str| Err(Error::invalid(path, entry, field, v.to_string(), reason));
    if !value.is_finite() {
        return bad("value", value, "must be finite");
    }
    if !rule::positive(scale) {
        return bad("scale", scale, rule::POSITIVE);
    }
    if !(weight.is_finite() && weight >= 0.0) {
        return bad("weight", weight, "must be finite and >= 0");
    }
    Ok(())
}

impl Identification {
    /// Every file the identification reads: itself, the experiment and its atlas, the
    /// starting atlas and the curves.
    pub fn inputs(&self) -> Vec<PathBuf> {
        let dir = self.path.parent().unwrap_or(Path::new("."));
        let mut files = vec![self.path.clone()];
        files.extend(self.problem.experiment.inputs());
        files.extend(self.file.curves.iter().map(|c| dir.join(&c.file)));
        files.extend(self.file.anatomy.iter().filter_map(|a| a.priors.as_ref()).map(|p| dir.join(p)));
        files.dedup();
        files
    }

    /// Where `write_atlas` asks for a copy of the identified atlas.
    fn copy_path(&self) -> Option<PathBuf> {
        self.file.write_atlas.as_ref().map(|w| self.path.parent().unwrap_or(Path::new(".")).join(w))
    }

    /// Reads and checks an identification file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Identification> {
        let path = path.as_ref();
        let file: IdentifyFile = read_toml(path, "identification TOML")?;
        let dir = path.parent().unwrap_or(Path::new("."));
        check_settings(path, &file)?;
        let experiment = experiment_of(dir, &file)?;
        let groups: Vec<String> = file.parameters.iter().map(|p| p.pattern.clone()).collect();
        let expanded = pattern::expand(&groups, &experiment.atlas, path)?;
        let bounds = expanded.iter().map(|(_, k)| file.parameters[*k].bound).collect();
        let priors = expanded.iter().map(|(_, k)| file.parameters[*k].prior_sigma).collect();
        let parameters = expanded.into_iter().map(|(p, _)| p).collect();
        let terms = target_terms(path, dir, &file, &experiment)?;
        let mut limits = constraint_limits(path, &file, &experiment)?;
        let anatomy = match &file.anatomy {
            Some(a) => anatomy_terms(path, dir, a, &experiment, &mut limits)?,
            None => Vec::new(),
        };
        if terms.is_empty() {
            return Err(Error::invalid(
                path,
                "identification",
                "target",
                "[]".into(),
                "give at least one [[target]] or [[curve]]",
            ));
        }
        let problem = IdentifyProblem {
            experiment,
            parameters,
            terms,
            limits,
            anatomy,
            priors,
            step: file.step,
            derivatives: file.sensitivities,
            solver: EquilibriumSolver::new(),
            reject_bound_fits: file.reject_bound_fits,
            runs: Default::default(),
            last: LastRun::default(),
        };
        let id = Identification { path: path.to_path_buf(), file, problem, bounds };
        id.check_write_atlas()?;
        Ok(id)
    }

    /// The same identification with every anatomical prior weighing `weight` (a point of the
    /// trade-off between the targets and the anatomy); Err if the file has no `[anatomy]`.
    pub fn with_anatomy_weight(&self, weight: f64) -> Result<Identification> {
        let mut file = self.file.clone();
        let Some(anatomy) = file.anatomy.as_mut() else {
            return Err(Error::invalid(
                &self.path,
                "identification",
                "anatomy",
                "none".into(),
                "a trade-off needs an [anatomy] table",
            ));
        };
        check_anatomy_weight(&self.path, weight)?;
        anatomy.weight = weight;
        let mut problem = self.problem.clone();
        problem.runs = Default::default();
        problem.anatomy.iter_mut().for_each(|t| t.weight = weight);
        Ok(Identification { path: self.path.clone(), file, problem, bounds: self.bounds.clone() })
    }

    /// Refuses a `write_atlas` that names one of the identification's inputs.
    fn check_write_atlas(&self) -> Result<()> {
        if let Some(copy) = self.copy_path() {
            if let Some(input) = crate::io::input_at(&copy, &self.inputs()) {
                return Err(Error::invalid(
                    &self.path,
                    "identification",
                    "write_atlas",
                    format!("{:?}", self.file.write_atlas.as_ref().map_or(String::new(), |w| w.display().to_string())),
                    &format!(
                        "is {}, an input of this identification, which it would overwrite: name another file",
                        input.display()
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The identification's scalar settings and each parameter group's bound and prior.
fn check_settings(path: &Path, file: &IdentifyFile) -> Result<()> {
    let bad = |field: &str, value: String, reason: &str| Error::invalid(path, "identification", field, value, reason);
    if !rule::positive(file.step) {
        return Err(bad("step", file.step.to_string(), rule::POSITIVE));
    }
    if !rule::starts(file.starts) {
        return Err(bad("starts", file.starts.to_string(), rule::STARTS));
    }
    if file.max_iterations == 0 {
        return Err(bad("max_iterations", "0".into(), "must be >= 1"));
    }
    if file.profiles > 0 && !(2..=1000).contains(&file.profile_points) {
        return Err(bad("profile_points", file.profile_points.to_string(), "must be between 2 and 1000"));
    }
    if !rule::positive(file.profile_span) {
        return Err(bad("profile_span", file.profile_span.to_string(), rule::POSITIVE));
    }
    for (k, p) in file.parameters.iter().enumerate() {
        if !rule::positive(p.bound) {
            return Err(Error::invalid(path, &format!("parameter[{k}]"), "bound", p.bound.to_string(), rule::POSITIVE));
        }
        if let Some(s) = p.prior_sigma.filter(|s| !rule::positive(*s)) {
            return Err(Error::invalid(path, &format!("parameter[{k}]"), "prior_sigma", s.to_string(), rule::POSITIVE));
        }
    }
    Ok(())
}

/// The experiment the identification fits, on its own `atlas` when the file names one.
fn experiment_of(dir: &Path, file: &IdentifyFile) -> Result<Experiment> {
    let mut experiment = Experiment::from_file(dir.join(&file.experiment))?;
    if let Some(atlas) = &file.atlas {
        let atlas_path = dir.join(atlas);
        experiment.atlas = Atlas::from_file(&atlas_path)?;
        experiment.calibration_settings().validate(&experiment.atlas, &atlas_path)?;
        experiment.atlas_path = atlas_path;
    }
    Ok(experiment)
}

/// The target terms: each `[[target]]`, then each point of each `[[curve]]` file.
fn target_terms(path: &Path, dir: &Path, file: &IdentifyFile, experiment: &Experiment) -> Result<Vec<Term>> {
    let mut terms = Vec::new();
    for (k, t) in file.targets.iter().enumerate() {
        let entry = format!("target[{k}]");
        let output: Output = t
            .output
            .parse()
            .map_err(|e: String| Error::invalid(path, &entry, "output", format!("{:?}", t.output), &e))?;
        output.check(experiment).map_err(|e| Error::invalid(path, &entry, "output", format!("{:?}", t.output), &e))?;
        let scale = t.scale.unwrap_or(if t.value != 0.0 { t.value.abs() } else { 1.0 });
        check_term(path, &entry, t.value, scale, t.weight)?;
        terms.push(Term { output, value: t.value, scale, weight: t.weight, entry });
    }
    for (k, c) in file.curves.iter().enumerate() {
        let entry = format!("curve[{k}]");
        let bad =
            |field: &str, value: &str, reason: &str| Error::invalid(path, &entry, field, format!("{value:?}"), reason);
        let known = match SweepName::named(&c.simulation) {
            SweepName::Planar(sim) => experiment.file.simulations.iter().any(|s| s.name == sim),
            SweepName::Spatial(case) => {
                experiment.file.spatial.iter().flat_map(|s| s.cases()).any(|(n, _, _)| n == case)
            }
        };
        if !known {
            return Err(bad("simulation", &c.simulation, "the experiment has no such simulation or spatial case"));
        }
        check_term(path, &entry, 0.0, c.scale, c.weight)?;
        let template = c.output.as_deref().unwrap_or("theta_deg_at.X");
        c.output_at(0.0).map_err(|e| bad("output", template, &e))?;
        let points = read_curve(&dir.join(&c.file), c.columns())?;
        if points.is_empty() {
            return Err(Error::Parse {
                path: dir.join(&c.file),
                format: "curve CSV",
                message: format!(
                    "no data rows: a curve target needs at least one ({}, {})",
                    c.columns().0,
                    c.columns().1
                ),
            });
        }
        for (load, value) in points {
            let output = c.output_at(load).map_err(|e| bad("output", template, &e))?;
            output.check(experiment).map_err(|e| {
                Error::invalid(dir.join(&c.file), &format!("load {load}"), "output", output.to_string(), &e)
            })?;
            terms.push(Term { output, value, scale: c.scale, weight: c.weight, entry: entry.clone() });
        }
    }
    Ok(terms)
}

/// The soft constraints, `[[constraint]]`, each a range of an output.
fn constraint_limits(path: &Path, file: &IdentifyFile, experiment: &Experiment) -> Result<Vec<Limit>> {
    let mut limits = Vec::new();
    for (k, c) in file.constraints.iter().enumerate() {
        let entry = format!("constraint[{k}]");
        let bad = |field: &str, value: String, reason: &str| Error::invalid(path, &entry, field, value, reason);
        let output: Output = c.output.parse().map_err(|e: String| bad("output", format!("{:?}", c.output), &e))?;
        output.check(experiment).map_err(|e| bad("output", format!("{:?}", c.output), &e))?;
        let (min, max) = (c.min.unwrap_or(f64::NEG_INFINITY), c.max.unwrap_or(f64::INFINITY));
        if c.min.is_none() && c.max.is_none() {
            return Err(bad("min", "none".into(), "give `min`, `max` or both"));
        }
        if min.is_nan() || max.is_nan() || min >= max || min == f64::INFINITY || max == f64::NEG_INFINITY {
            return Err(bad("max", format!("{max} (min = {min})"), "needs finite bounds with min < max"));
        }
        check_term(path, &entry, 0.0, c.scale, c.weight)?;
        limits.push(Limit { output, min, max, scale: c.scale, weight: c.weight, entry: (entry, "weight") });
    }
    Ok(limits)
}

/// The anatomical priors' residuals (a neutral length and a length change per prior whose
/// ligament the atlas has), and each change's sign penalty appended to `limits`.
fn anatomy_terms(
    path: &Path,
    dir: &Path,
    a: &AnatomyTerms,
    experiment: &Experiment,
    limits: &mut Vec<Limit>,
) -> Result<Vec<Term>> {
    let bad = |field: &str, value: String, reason: &str| Error::invalid(path, "anatomy", field, value, reason);
    check_anatomy_weight(path, a.weight)?;
    if !(0.0..1.0).contains(&a.sign_margin) {
        let reason = "must be in [0, 1): a length change as a fraction of the neutral length, and none reaches 100 %";
        return Err(bad("sign_margin", a.sign_margin.to_string(), reason));
    }
    let priors = a.read_priors(dir)?;
    // A prior of a ligament the atlas lacks is refused, not dropped: its term would vanish.
    let source = a.priors.as_ref().map_or_else(|| path.to_path_buf(), |p| dir.join(p));
    let names = priors
        .length
        .iter()
        .map(|p| ("length", &p.ligament))
        .chain(priors.length_change.iter().map(|p| ("length_change", &p.ligament)));
    for (table, l) in names {
        if experiment.atlas.ligament_index(l).is_none() {
            let atlas: Vec<&str> = experiment.atlas.ligaments.iter().map(|l| l.name.as_str()).collect();
            let reason = format!("is not a ligament of the atlas ({}): the prior would be dropped", atlas.join(", "));
            return Err(Error::invalid(
                &source,
                &format!("anatomy priors [[{table}]]"),
                "ligament",
                format!("{l:?}"),
                &reason,
            ));
        }
    }
    let mut terms: Vec<Term> = priors
        .length
        .iter()
        .map(|p| Term {
            output: Output::length_3d(&p.ligament),
            value: p.mean_mm,
            scale: p.sd_mm,
            weight: a.weight,
            entry: "anatomy".into(),
        })
        .collect();
    for p in &priors.length_change {
        let keyword = match p.end {
            End::Dorsi => "length_change_dorsi",
            End::Plantar => "length_change_plantar",
        };
        let output = Output::of(SweepName::named(&a.simulation), keyword, Some(&p.ligament), None)
            .expect("the length changes are families");
        output.check(experiment).map_err(|e| bad("simulation", format!("{:?}", a.simulation), &e))?;
        if a.sign_margin > 0.0 {
            let (min, max) =
                if p.mean > 0.0 { (a.sign_margin, f64::INFINITY) } else { (f64::NEG_INFINITY, -a.sign_margin) };
            limits.push(Limit {
                output: output.clone(),
                min,
                max,
                scale: 1.0,
                weight: hundred(),
                entry: ("anatomy".into(), "sign_margin"),
            });
        }
        terms.push(Term { output, value: p.mean, scale: p.sd, weight: a.weight, entry: "anatomy".into() });
    }
    Ok(terms)
}

/// One identified parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct IdentifiedParameter {
    /// The parameter path.
    pub name: String,
    /// Its atlas value.
    pub atlas: f64,
    /// Its identified value.
    pub identified: f64,
    /// identified − atlas.
    pub shift: f64,
    /// The bound of the shift.
    pub bound: f64,
    /// Whether the shift ends on its bound.
    pub at_bound: bool,
    /// Its standard deviation under the Laplace approximation of the posterior at the
    /// identified point, √((JᵀJ)⁻¹)ᵢᵢ over every residual (targets and priors), each residual
    /// read as one standard deviation: meaningful where each target's `scale` is its
    /// uncertainty and each `prior_sigma` an anatomical one. None where JᵀJ is singular
    /// (a direction neither the targets nor a prior determine).
    pub posterior_sd: Option<f64>,
}

/// One target against the atlas and the identified atlas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TargetOutcome {
    /// The output, or the curve point (`sim2.theta_deg_at.M`).
    pub output: String,
    /// Its target value.
    pub target: f64,
    /// The value with the starting atlas (None if its pipeline fails).
    pub atlas: Option<f64>,
    /// The value with the identified atlas.
    pub identified: f64,
    /// (atlas − target) / target.
    pub atlas_relative_difference: Option<f64>,
    /// (identified − target) / target.
    pub identified_relative_difference: f64,
}

/// One constraint against the atlas and the identified atlas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ConstraintOutcome {
    /// The output.
    pub output: String,
    /// Its least allowed value (None: unbounded below).
    pub min: Option<f64>,
    /// Its largest allowed value (None: unbounded above).
    pub max: Option<f64>,
    /// The value with the starting atlas (None if its pipeline fails).
    pub atlas: Option<f64>,
    /// The value with the identified atlas.
    pub identified: f64,
    /// Whether the identified value is within [min, max].
    pub satisfied: bool,
}

/// One anatomical prior against the atlas and the identified atlas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct AnatomyOutcome {
    /// The output (`length_3d.CF`, `sim2.length_change_plantar.CF`).
    pub output: String,
    /// The prior's mean.
    pub mean: f64,
    /// The prior's SD.
    pub sd: f64,
    /// The value with the starting atlas (None if its pipeline fails).
    pub atlas: Option<f64>,
    /// The value with the identified atlas.
    pub identified: f64,
    /// (identified − mean) / SD.
    pub z: f64,
}

/// What the targets determine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Identifiability {
    /// Singular values of the scaled sensitivity matrix of the targets (prior rows left out).
    pub singular_values: Vec<f64>,
    /// Directions the targets leave undetermined (singular value below 1e-3 of the largest, or
    /// more parameters than targets): each as its largest components.
    pub undetermined: Vec<Vec<(String, f64)>>,
}

/// The layout of identify.json.
pub const LAYOUT: Layout = Layout { name: "identify", version: 1 };

/// The report of an identification.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct IdentifyReport {
    /// Its layout ([`LAYOUT`]) and the talus that wrote it.
    #[serde(flatten)]
    pub stamp: Stamp,
    /// The identification's name.
    pub name: String,
    /// The experiment file.
    pub experiment: String,
    /// Every parameter, atlas and identified.
    pub parameters: Vec<IdentifiedParameter>,
    /// Every target, atlas and identified.
    pub targets: Vec<TargetOutcome>,
    /// Every constraint, atlas and identified.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub constraints: Vec<ConstraintOutcome>,
    /// Every anatomical prior, atlas and identified.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub anatomy: Vec<AnatomyOutcome>,
    /// ½‖r‖² at the atlas.
    pub objective_start: f64,
    /// ½‖r‖² at the identified atlas.
    pub objective_end: f64,
    /// RMS over the scalar targets of the relative difference, with the starting atlas.
    pub rms_relative_atlas: Option<f64>,
    /// The same with the identified atlas.
    pub rms_relative_identified: f64,
    /// What the targets determine.
    pub identifiability: Identifiability,
    /// The Laplace posterior covariance of the parameters [parameter units²], rows and
    /// columns in the order of `parameters`; None where `posterior_sd` is.
    #[serde(default)]
    pub posterior_covariance: Option<Vec<Vec<f64>>>,
    /// Profiles of the objective along the least determined directions (`profiles`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub profiles: Vec<profile::Profile>,
    /// Why the outer solver stopped.
    pub termination: Termination,
    /// How the outer solver's sensitivities were computed: `exact` (dual numbers through the
    /// fits and the planar and 6-DOF equilibria) or `finite-differences`; None for a solver that
    /// reads none (Nelder–Mead).
    #[serde(default)]
    pub sensitivities: Option<DerivativeMethod>,
    /// Outer iterations.
    pub iterations: u64,
    /// Objective evaluations.
    pub evaluations: u64,
    /// Runs of the whole pipeline, finite differences included.
    pub pipeline_runs: u64,
    /// Starts run.
    pub starts: usize,
    /// Wall time \[s\].
    pub seconds: f64,
    /// The identified atlas's file in the output folder ([`IDENTIFIED_ATLAS`]); None when the
    /// outer solver did not converge: no atlas is written from such a fit.
    pub atlas_file: Option<String>,
    /// Where it was copied as well (`write_atlas`), if the file asks and the outer solver
    /// converged.
    #[serde(default)]
    pub copied_to: Option<String>,
}

/// A model value's relative difference to its target, m / t − 1 (the difference itself for a
/// target of 0).
fn relative(m: f64, t: f64) -> f64 {
    if t != 0.0 {
        m / t - 1.0
    } else {
        m
    }
}

/// The root mean square of some values (0 of none).
fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (sum / n.max(1) as f64).sqrt()
}

/// The identified atlas's file name in the output folder.
pub const IDENTIFIED_ATLAS: &str = "identified_atlas.toml";

/// Runs an identification and writes the identified atlas with its provenance.
pub fn identify(id: &Identification) -> Result<(IdentifyReport, Atlas)> {
    let start = Instant::now();
    let p = &id.problem;
    let specs = p
        .parameters
        .iter()
        .zip(&id.bounds)
        .map(|(name, b)| ParamSpec::free(name.to_string(), 0.0).bounded(-b, *b))
        .collect();
    let params = Parameterization::new(specs)?;
    p.check_start(&id.path)?;
    let zero = vec![0.0; p.parameters.len()];
    let at_atlas = p.outputs(&zero).ok();
    let objective_start = p.residuals(&zero).map_or(f64::INFINITY, |r| half_sum_of_squares(&r));
    let outcome = fit(p.clone(), &params, &outer_settings(&id.file), None, Sigma::Relative)?;
    let x = &outcome.params;
    let identified = p.outputs(x).map_err(|e| e.within("the pipeline on the identified atlas"))?;
    let jac = p
        .jacobian(&DVector::from_column_slice(x))
        .map_err(|e| Error::solver("sensitivities at the identified atlas", e))?;
    let names: Vec<String> = p.parameters.iter().map(|q| q.to_string()).collect();
    let identifiability = identifiability(&jac, p.terms.len(), &names);
    let laplace = profile::Laplace::of(&jac);
    let (mut atlas, parameters) = shifted_atlas(id, x, laplace.as_ref())?;
    let (targets, constraints, anatomy) = outcomes(p, at_atlas.as_deref(), &identified);
    let rms_relative_identified = rms(targets.iter().map(|t| t.identified_relative_difference));
    let rms_relative_atlas =
        targets.iter().map(|t| t.atlas_relative_difference).collect::<Option<Vec<f64>>>().map(|v| rms(v.into_iter()));
    let objective_end = half_sum_of_squares(outcome.residuals.as_slice());
    let profiles = profiles_at(id, x, objective_end, laplace.as_ref(), &names)?;
    let seconds = start.elapsed().as_secs_f64();
    let converged = outcome.termination.converged;
    let copied_to = id.copy_path().filter(|_| converged);
    record_provenance(&mut atlas, id, (objective_start, objective_end), &outcome.termination)?;
    let report = IdentifyReport {
        stamp: LAYOUT.stamp(),
        name: id.file.name.clone(),
        experiment: p.experiment.path.display().to_string(),
        parameters,
        targets,
        constraints,
        anatomy,
        objective_start,
        objective_end,
        rms_relative_atlas,
        rms_relative_identified,
        identifiability,
        posterior_covariance: laplace
            .as_ref()
            .map(|l| (0..l.covariance.nrows()).map(|i| l.covariance.row(i).iter().copied().collect()).collect()),
        profiles,
        termination: outcome.termination,
        sensitivities: (id.file.solver != SolverKind::NelderMead).then_some(id.file.sensitivities),
        iterations: outcome.iterations,
        evaluations: outcome.evaluations,
        pipeline_runs: p.pipeline_runs(),
        starts: id.file.starts,
        seconds,
        atlas_file: converged.then(|| IDENTIFIED_ATLAS.to_string()),
        copied_to: copied_to.map(|p| p.display().to_string()),
    };
    Ok((report, atlas))
}

/// The objective of the outer fit, ½ Σ r².
fn half_sum_of_squares(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

/// The outer solver as the file sets it: tight tolerances, its iterations and starts.
fn outer_settings(file: &IdentifyFile) -> SolverSettings {
    SolverSettings {
        kind: file.solver,
        ftol: 1e-10,
        xtol: 1e-10,
        max_evaluations: 100_000,
        max_iterations: file.max_iterations,
        multistart: (file.starts > 1).then_some(MultiStart { starts: file.starts, seed: file.seed }),
        separable: false,
    }
}

/// The profiles the identification asks for, along the posterior's least determined
/// directions from the identified shifts `x`; an error if it asks for some without a posterior.
fn profiles_at(
    id: &Identification,
    x: &[f64],
    objective_end: f64,
    laplace: Option<&profile::Laplace>,
    names: &[String],
) -> Result<Vec<profile::Profile>> {
    let p = &id.problem;
    Ok(match (laplace, id.file.profiles) {
        (_, 0) => Vec::new(),
        (Some(l), count) => {
            profile::profiles(p, x, objective_end, l, names, (count, id.file.profile_points, id.file.profile_span))?
        }
        (None, _) => {
            return Err(Error::invalid(
                &id.path,
                "identification",
                "profiles",
                id.file.profiles.to_string(),
                "profiles need a posterior, and the targets and priors leave a direction undetermined: give the \
                 parameters a prior_sigma",
            ))
        }
    })
}

/// The singular values of the targets' rows of the sensitivities (`targets` of them, priors and
/// constraints below) and the combinations they leave undetermined (below 1e-3 of the largest,
/// and the null space when there are fewer targets than parameters), by their four largest
/// components.
fn identifiability(jac: &DMatrix<f64>, targets: usize, names: &[String]) -> Identifiability {
    let data = jac.rows(0, targets).into_owned();
    let Svd { s: sv, v, .. } = svd(&data);
    let top = |row: DVector<f64>| {
        let mut comps: Vec<(String, f64)> = names.iter().cloned().zip(row.iter().copied()).collect();
        comps.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        comps.truncate(4);
        comps
    };
    let smax = sv.get(0).copied().unwrap_or(0.0);
    let mut undetermined: Vec<Vec<(String, f64)>> =
        (0..sv.len()).filter(|&i| sv[i] <= 1e-3 * smax).map(|i| top(v.column(i).into_owned())).collect();
    let null = names.len().saturating_sub(targets);
    if null > 0 {
        let what = format!("{null} combinations beyond the {targets} targets (the null space of the sensitivities)");
        undetermined.insert(0, vec![(what, f64::NAN)]);
    }
    Identifiability { singular_values: sv.iter().copied().collect(), undetermined }
}

/// The atlas moved by the shifts `x`, and each parameter before and after, with its
/// posterior sd where the Laplace posterior exists.
fn shifted_atlas(
    id: &Identification,
    x: &[f64],
    laplace: Option<&profile::Laplace>,
) -> Result<(Atlas, Vec<IdentifiedParameter>)> {
    let p = &id.problem;
    let posterior: Option<Vec<f64>> =
        laplace.map(|l| (0..l.covariance.nrows()).map(|i| l.covariance[(i, i)].sqrt()).collect());
    let mut atlas = p.experiment.atlas.clone();
    let mut parameters = Vec::new();
    for (k, ((name, shift), bound)) in p.parameters.iter().zip(x).zip(&id.bounds).enumerate() {
        let before = name.get(&atlas, &id.path)?;
        name.set(&mut atlas, before + shift, &id.path)?;
        parameters.push(IdentifiedParameter {
            name: name.to_string(),
            atlas: before,
            identified: before + shift,
            shift: *shift,
            bound: *bound,
            at_bound: (shift.abs() - bound).abs() <= 1e-6 * bound,
            posterior_sd: posterior.as_ref().map(|sd| sd[k]),
        });
    }
    Ok((atlas, parameters))
}

/// Each target, constraint and anatomical prior at the atlas (`at_atlas`, when its pipeline
/// ran) and at the identified atlas (`identified`: the outputs in [`IdentifyProblem::read`]'s order).
fn outcomes(
    p: &IdentifyProblem,
    at_atlas: Option<&[f64]>,
    identified: &[f64],
) -> (Vec<TargetOutcome>, Vec<ConstraintOutcome>, Vec<AnatomyOutcome>) {
    let rel = relative;
    let targets = p
        .terms
        .iter()
        .enumerate()
        .map(|(i, t)| TargetOutcome {
            output: t.output.to_string(),
            target: t.value,
            atlas: at_atlas.map(|v| v[i]),
            identified: identified[i],
            atlas_relative_difference: at_atlas.map(|v| rel(v[i], t.value)),
            identified_relative_difference: rel(identified[i], t.value),
        })
        .collect();
    let n = p.terms.len();
    let finite = |v: f64| Some(v).filter(|v| v.is_finite());
    let constraints = p
        .limits
        .iter()
        .enumerate()
        .map(|(j, l)| ConstraintOutcome {
            output: l.output.to_string(),
            min: finite(l.min),
            max: finite(l.max),
            atlas: at_atlas.map(|v| v[n + j]),
            identified: identified[n + j],
            satisfied: l.min <= identified[n + j] && identified[n + j] <= l.max,
        })
        .collect();
    let n = n + p.limits.len();
    let anatomy = p
        .anatomy
        .iter()
        .enumerate()
        .map(|(j, t)| AnatomyOutcome {
            output: t.output.to_string(),
            mean: t.value,
            sd: t.scale,
            atlas: at_atlas.map(|v| v[n + j]),
            identified: identified[n + j],
            z: (identified[n + j] - t.value) / t.scale,
        })
        .collect();
    (targets, constraints, anatomy)
}

/// Names the identified atlas (after the file it is copied to, if any, else after its origin)
/// and records in its `source` how it was identified; then checks it.
fn record_provenance(
    atlas: &mut Atlas,
    id: &Identification,
    (objective_start, objective_end): (f64, f64),
    termination: &Termination,
) -> Result<()> {
    let p = &id.problem;
    atlas.meta.name = match id.file.write_atlas.as_ref().and_then(|w| w.file_stem()) {
        Some(stem) => stem.to_string_lossy().into_owned(),
        None => format!("{}-identified", p.experiment.atlas.meta.name),
    };
    atlas.meta.source = format!(
        "Identified by `talus identify {}` ({}) on {} from the atlas {}: {} parameters within their bounds, objective \
         0.5 sum r^2 {:.6e} -> {:.6e}, {} ({}). Original source: {}",
        id.path.display(),
        id.file.description,
        today(),
        p.experiment.atlas_path.display(),
        p.parameters.len(),
        objective_start,
        objective_end,
        termination.text,
        termination.code,
        p.experiment.atlas.meta.source
    );
    // The start atlas's promotion is not this one's: only `talus promote` records one.
    atlas.meta.promoted = None;
    atlas.validate(Path::new(IDENTIFIED_ATLAS))
}

/// Today's date (UTC) as YYYY-MM-DD, from the system clock.
fn today() -> String {
    let days =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs() / 86_400) as i64;
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}
