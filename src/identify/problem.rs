//! The identification as a least-squares problem for argmin: its residuals (targets,
//! constraints, anatomy, priors), their exact Jacobian, and the pipeline run each needs.

use std::path::Path;

use argmin::core::{Error as ArgminError, Jacobian, Operator};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::experiment::output::Output;
use crate::experiment::perturbed::{perturbed_run, read_outputs};
use crate::experiment::sensitivity::{output_jacobian, DerivativeMethod};
use crate::experiment::{Experiment, ExperimentResult};
use crate::geometry::atlas::Atlas;
use crate::geometry::parameter::ParameterPath;
use crate::statics::equilibrium::EquilibriumSolver;

/// One residual of the objective.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Term {
    pub(super) output: Output,
    pub(super) value: f64,
    pub(super) scale: f64,
    pub(super) weight: f64,
    /// The file's entry that set it (`target[0]`, `curve[1]`, `anatomy`).
    pub(super) entry: String,
}

/// One constraint, checked: the penalty is weight · (v − max or min − v) / scale outside.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Limit {
    pub(super) output: Output,
    pub(super) min: f64,
    pub(super) max: f64,
    pub(super) scale: f64,
    pub(super) weight: f64,
    /// The file's entry and field that set it (`constraint[0]` `weight`, `anatomy` `sign_margin`).
    pub(super) entry: (String, &'static str),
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
    pub(super) experiment: Experiment,
    pub(super) parameters: Vec<ParameterPath>,
    pub(super) terms: Vec<Term>,
    pub(super) limits: Vec<Limit>,
    /// The anatomical priors' residuals: value the prior's mean, scale its SD.
    pub(super) anatomy: Vec<Term>,
    pub(super) priors: Vec<Option<f64>>,
    pub(super) step: f64,
    pub(super) derivatives: DerivativeMethod,
    pub(super) solver: EquilibriumSolver,
    pub(super) reject_bound_fits: bool,
    /// Pipeline runs so far (shared by the clones the solvers make).
    pub(super) runs: std::sync::Arc<std::sync::atomic::AtomicU64>,
    /// The last run, which the exact Jacobian at the point just evaluated reuses.
    pub(super) last: LastRun,
}

/// A run of the pipeline at some shifts.
pub(super) type Run = std::sync::Arc<(Experiment, ExperimentResult)>;

/// The last successful run of one problem and its shifts. LM evaluates the residuals at a point
/// and then its Jacobian there: one run serves both. A clone starts empty, so that parallel
/// starts keep their own.
#[derive(Default)]
pub(super) struct LastRun(pub(super) std::sync::Mutex<Option<(Vec<f64>, Run)>>);

impl Clone for LastRun {
    fn clone(&self) -> LastRun {
        LastRun::default()
    }
}

impl LastRun {
    /// The run at exactly these shifts (bit for bit), if it is the last one.
    pub(super) fn at(&self, x: &[f64]) -> Option<Run> {
        let last = self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        last.as_ref()
            .filter(|(at, _)| at.len() == x.len() && at.iter().zip(x).all(|(a, b)| a.to_bits() == b.to_bits()))
            .map(|(_, run)| run.clone())
    }

    pub(super) fn keep(&self, x: &[f64], run: Run) {
        *self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner()) = Some((x.to_vec(), run));
    }
}

impl IdentifyProblem {
    /// Every output the objective reads: the targets', the constraints', the anatomy's.
    pub(super) fn read(&self) -> Vec<Output> {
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
    pub(crate) fn anatomy_scores(&self, atlas: &Atlas, result: &ExperimentResult) -> Result<(f64, Option<bool>)> {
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
    pub(super) fn run(&self, x: &[f64]) -> Result<Run> {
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
    pub(super) fn residuals(&self, x: &[f64]) -> Option<Vec<f64>> {
        let model = self.outputs(x).ok()?;
        let term = |(t, m): (&Term, &f64)| t.weight * (m - t.value) / t.scale;
        let (n, k) = (self.terms.len(), self.limits.len());
        let mut r: Vec<f64> = self.terms.iter().zip(&model).map(term).collect();
        r.extend(self.limits.iter().zip(&model[n..]).map(|(l, v)| l.penalty(*v).0));
        r.extend(self.anatomy.iter().zip(&model[n + k..]).map(term));
        r.extend(self.priors.iter().zip(x).filter_map(|(p, v)| p.map(|s| v / s)));
        Some(r)
    }

    /// The model outputs and residuals at the starting atlas; or the refusal of a start the
    /// solver could not take, naming the file's entry that made it so: a pipeline that fails
    /// there, or a residual that is not finite or so large that the sum of squares overflows (a
    /// weight of 1e300).
    pub(super) fn check_start(&self, path: &Path) -> Result<(Vec<f64>, Vec<f64>)> {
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
        Ok((model, r))
    }

    pub(super) fn n_residuals(&self) -> usize {
        self.terms.len() + self.limits.len() + self.anatomy.len() + self.priors.iter().filter(|p| p.is_some()).count()
    }

    /// The residuals' exact Jacobian at shifts x: the run there (usually the one the residuals
    /// just made) and [`output_jacobian`].
    pub(super) fn exact_jacobian(&self, x: &[f64]) -> Result<DMatrix<f64>> {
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

/// A model value's relative difference to its target, m / t − 1 (the difference itself for a
/// target of 0).
pub(super) fn relative(m: f64, t: f64) -> f64 {
    if t != 0.0 {
        m / t - 1.0
    } else {
        m
    }
}

/// The root mean square of some values (0 of none).
pub(super) fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (sum / n.max(1) as f64).sqrt()
}
