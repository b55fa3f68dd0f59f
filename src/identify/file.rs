//! The identification file (TOML): its parameters, targets, curves, constraints and anatomy
//! terms, checked against its experiment, and the problem they make.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::problem::{IdentifyProblem, LastRun, Limit, Term};
use crate::error::{rule, Error, Result};
use crate::experiment::output::Output;
use crate::experiment::sensitivity::DerivativeMethod;
use crate::experiment::view::SweepName;
use crate::experiment::Experiment;
use crate::geometry::atlas::Atlas;
use crate::geometry::pattern;
use crate::geometry::priors::{End, Priors};
use crate::io::read_toml;
use crate::solver::driver::SolverKind;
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
    pub(crate) fn read_priors(&self, dir: &Path) -> Result<std::borrow::Cow<'static, Priors>> {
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
    /// `identified_atlas.toml`, an unconverged one nowhere. Never one of the identification's inputs.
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
    pub(super) fn copy_path(&self) -> Option<PathBuf> {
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
    pub(crate) fn with_anatomy_weight(&self, weight: f64) -> Result<Identification> {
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
