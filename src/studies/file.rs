//! A study file (TOML) and the study it makes: its parameters, outputs, design and sizes,
//! checked against its experiment.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::design::{Design, Distribution, Given, Method, Sequence, MAX_SOBOL_PARAMETERS, MAX_SOBOL_POINTS};
use crate::error::{Error, Result};
use crate::experiment::output::Output;
use crate::experiment::perturbed::{perturbed_outputs, Evaluated};
use crate::experiment::Experiment;
use crate::geometry::parameter::ParameterPath;
use crate::io::read_toml;
use crate::statics::equilibrium::EquilibriumSolver;

/// A group of parameters and the size of their perturbation (±scale for one-at-a-time,
/// σ for Gaussian Monte Carlo, the half-width of the uniform range otherwise).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ParameterGroup {
    /// Pattern of atlas parameters (`*.tfs.*`, `PTT.A`).
    pub pattern: String,
    /// Size of the perturbation [parameter units].
    pub scale: f64,
    /// For Morris and Sobol: the factor these parameters belong to. Parameters of one group
    /// move together and get one index (SALib's `groups`); a parameter without a group is a
    /// factor of its own.
    #[serde(default)]
    pub group: Option<String>,
}

/// A study file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Name, the default results folder.
    pub name: String,
    /// What it studies.
    #[serde(default)]
    pub description: String,
    /// The experiment whose pipeline each sample runs, relative to the study file.
    pub experiment: PathBuf,
    /// one-at-a-time, monte-carlo, morris or sobol.
    pub method: Method,
    /// Seed of the design.
    #[serde(default)]
    pub seed: u64,
    /// Monte Carlo samples, Morris trajectories or Sobol base samples.
    #[serde(default)]
    pub samples: Option<usize>,
    /// Distribution of Monte Carlo samples.
    #[serde(default)]
    pub distribution: Distribution,
    /// For Sobol: the base points, `sobol` (quasi-random, the default) or `pseudo-random`.
    #[serde(default)]
    pub sequence: Option<Sequence>,
    /// For Sobol: also the second-order indices S2 of every pair of factors (N (2g + 2) runs
    /// instead of N (g + 2)).
    #[serde(default)]
    pub second_order: bool,
    /// Morris grid levels (even).
    #[serde(default = "default_levels")]
    pub levels: usize,
    /// Bootstrap resamples for confidence intervals.
    #[serde(default = "default_bootstrap")]
    pub bootstrap: usize,
    /// Outputs of interest (see `experiment::output`).
    pub outputs: Vec<String>,
    /// The perturbed parameters, by pattern.
    #[serde(rename = "parameter")]
    pub parameters: Vec<ParameterGroup>,
}

fn default_levels() -> usize {
    4
}

/// Most pipeline runs (and bootstrap resamples) a study may ask for: 10⁸, about three hours at
/// 10 000 samples per second.
pub const MAX_RUNS: usize = 100_000_000;

impl StudyFile {
    /// The study as its TOML file holds it (what `talus.Study.to_toml` returns).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a study file always serialises to TOML")
    }
}

/// Most worker threads per core a study may start.
pub const THREADS_PER_CORE: usize = 8;

fn default_bootstrap() -> usize {
    1000
}

/// A loaded study: its experiment, the parameters its patterns name and its design.
#[derive(Clone, Debug)]
pub struct Study {
    /// The study file.
    pub path: PathBuf,
    /// Its contents.
    pub file: StudyFile,
    /// The experiment each sample runs.
    pub experiment: Experiment,
    /// The parameters the patterns name.
    pub parameters: Vec<ParameterPath>,
    /// The names of the design's factors: its groups, or its parameters.
    pub factors: Vec<String>,
    /// What the user should know before trusting the results (a Sobol N not a power of 2).
    pub warnings: Vec<String>,
    /// The outputs, parsed.
    pub outputs: Vec<Output>,
    /// The design.
    pub design: Design,
}

/// Overrides of what a study file says: its samples (or a design given whole) and its seed.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Where the samples come from.
    pub samples: Samples,
    /// Seed, overriding the file.
    pub seed: Option<u64>,
}

/// Where a study's samples come from: one choice, so that a count and a given design cannot
/// both be asked for.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Samples {
    /// As the file says (or the method's default).
    #[default]
    AsFiled,
    /// This many (Monte Carlo samples, Morris trajectories or Sobol base samples).
    Count(usize),
    /// A design made elsewhere (SALib's X, as `np.savetxt` writes it): one row of parameter
    /// perturbations per sample, in the method's row order.
    Given(PathBuf),
}

impl Samples {
    /// The choice of the two switches a caller has (a count, a design file); Err if both.
    pub fn asked(job: &'static str, count: Option<usize>, given: Option<PathBuf>) -> Result<Samples> {
        match (count, given) {
            (Some(n), Some(_)) => Err(Error::argument(
                job,
                "samples",
                n,
                "a sample count and a given design (samples_from) exclude each other",
            )),
            (Some(n), None) => Ok(Samples::Count(n)),
            (None, Some(path)) => Ok(Samples::Given(path)),
            (None, None) => Ok(Samples::AsFiled),
        }
    }
}

impl Study {
    /// Reads a study, its experiment and atlas, and checks patterns, outputs and settings.
    pub fn from_file(path: impl AsRef<Path>, overrides: &Overrides) -> Result<Study> {
        let path = path.as_ref();
        Study::from_study_file(read_toml(path, "study TOML")?, path, overrides)
    }

    /// A study from its file's fields (built in memory, as Python's `talus.Study` is), checked as
    /// [`Study::from_file`] checks a file at `path`: its experiment is read relative to `path`'s
    /// folder, and errors name `path`.
    pub fn from_study_file(file: StudyFile, path: &Path, overrides: &Overrides) -> Result<Study> {
        let bad = |field: &str, value: String, reason: &str| Error::Invalid {
            path: path.to_path_buf(),
            entry: "study".into(),
            field: field.into(),
            value,
            reason: reason.into(),
        };
        if file.name.trim().is_empty() || file.name.contains(['/', '\\']) {
            return Err(bad("name", format!("{:?}", file.name), "needs a name usable as a folder"));
        }
        let experiment = Experiment::from_file(path.parent().unwrap_or(Path::new(".")).join(&file.experiment))?;
        let groups: Vec<String> = file.parameters.iter().map(|g| g.pattern.clone()).collect();
        if groups.is_empty() {
            return Err(bad("parameter", "[]".into(), "at least one [[parameter]] is required"));
        }
        for (k, g) in file.parameters.iter().enumerate() {
            if !crate::error::rule::positive(g.scale) {
                return Err(bad(&format!("parameter[{k}].scale"), g.scale.to_string(), crate::error::rule::POSITIVE));
            }
        }
        let expanded = crate::geometry::pattern::expand(&groups, &experiment.atlas, path)?;
        let scales = expanded.iter().map(|(_, k)| file.parameters[*k].scale).collect();
        let entries: Vec<usize> = expanded.iter().map(|(_, k)| *k).collect();
        let parameters: Vec<ParameterPath> = expanded.into_iter().map(|(p, _)| p).collect();
        let (factors, members) = factors(&file, &parameters, &entries, &bad)?;
        let outputs = study_outputs(&file, &experiment, &bad)?;
        let samples = sample_count(&file, overrides, &bad)?;
        let mut design = Design {
            method: file.method,
            scales,
            groups: members,
            seed: overrides.seed.unwrap_or(file.seed),
            samples,
            distribution: file.distribution,
            levels: file.levels,
            sequence: file.sequence.unwrap_or_default(),
            second_order: file.second_order,
            given: None,
        };
        let mut warnings = Vec::new();
        if let Samples::Given(from) = &overrides.samples {
            let (given, rows) = given_design(from, &design)?;
            design.samples = match file.method {
                Method::Sobol => rows / design.sobol_step(),
                Method::Morris => rows / (design.factors() + 1),
                _ => rows,
            };
            design.given = Some(given);
        }
        warnings.extend(check_size(path, &file, &design, parameters.len(), &bad)?);
        Ok(Study { path: path.to_path_buf(), file, experiment, parameters, factors, warnings, outputs, design })
    }

    /// Every file the study reads: itself, its experiment and atlas (and a given design).
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut files = vec![self.path.clone()];
        files.extend(self.experiment.inputs());
        files.extend(self.design.given.iter().map(|g| PathBuf::from(&g.source)));
        files
    }

    /// Runs the pipeline for one perturbation; Err carries the reason the sample failed.
    pub fn evaluate(&self, deltas: &[f64], solver: &EquilibriumSolver) -> Result<Evaluated> {
        perturbed_outputs(&self.experiment, &self.parameters, deltas, &self.outputs, solver)
    }

    /// Names of the parameters and outputs, for headers.
    pub fn names(&self) -> (Vec<String>, Vec<String>) {
        (self.parameters.iter().map(|p| p.to_string()).collect(), self.outputs.iter().map(|o| o.to_string()).collect())
    }

    /// samples.csv's columns: index, status, message, `d:PARAMETER` per parameter (its
    /// perturbation), then the outputs.
    pub fn header(&self) -> Vec<String> {
        let (params, outputs) = self.names();
        let mut h: Vec<String> = ["index", "status", "message"].map(String::from).into();
        h.extend(params.iter().map(|p| format!("d:{p}")));
        h.extend(outputs);
        h
    }
}

/// The study's outputs, parsed and checked against its experiment.
fn study_outputs(
    file: &StudyFile,
    experiment: &Experiment,
    bad: &dyn Fn(&str, String, &str) -> Error,
) -> Result<Vec<Output>> {
    if file.outputs.is_empty() {
        return Err(bad("outputs", "[]".into(), "name at least one output"));
    }
    let outputs: Vec<Output> = file
        .outputs
        .iter()
        .map(|o| o.parse::<Output>().map_err(|e| bad("outputs", format!("{o:?}"), &e)))
        .collect::<Result<Vec<Output>>>()?;
    for o in &outputs {
        o.check(experiment).map_err(|e| bad("outputs", format!("\"{o}\""), &e))?;
    }
    Ok(outputs)
}

/// The samples asked (the override, the file, or the method's default), and the settings that
/// belong to one method only.
fn sample_count(file: &StudyFile, overrides: &Overrides, bad: &dyn Fn(&str, String, &str) -> Error) -> Result<usize> {
    let count = match overrides.samples {
        Samples::Count(n) => Some(n),
        _ => None,
    };
    let samples = count.or(file.samples).unwrap_or(match file.method {
        Method::OneAtATime | Method::Local => 0,
        Method::MonteCarlo => 1000,
        Method::Morris => 20,
        Method::Sobol => 256,
    });
    if !matches!(file.method, Method::OneAtATime | Method::Local) && samples == 0 {
        return Err(bad("samples", "0".into(), "must be >= 1"));
    }
    if file.method == Method::Morris && (file.levels < 2 || !file.levels.is_multiple_of(2)) {
        return Err(bad("levels", file.levels.to_string(), "Morris needs an even number of levels >= 2"));
    }
    if file.method != Method::Sobol {
        if let Some(s) = file.sequence {
            return Err(bad("sequence", s.name().into(), "chooses the base points of a Sobol design only"));
        }
        if file.second_order {
            return Err(bad("second_order", "true".into(), "second-order indices are a Sobol design's"));
        }
    }
    Ok(samples)
}

/// Checks every size derived from the user's numbers before anything is allocated; the
/// warnings a Sobol design's sample count deserves.
fn check_size(
    path: &Path,
    file: &StudyFile,
    design: &Design,
    parameters: usize,
    bad: &dyn Fn(&str, String, &str) -> Error,
) -> Result<Vec<String>> {
    let samples = design.samples;
    let mut warnings = Vec::new();
    // Every size derived from the user's numbers is checked before anything is allocated.
    let per_sample = match file.method {
        Method::OneAtATime | Method::MonteCarlo | Method::Local => 1,
        Method::Morris => design.factors() + 1,
        Method::Sobol => design.sobol_step(),
    };
    if !matches!(file.method, Method::OneAtATime | Method::Local)
        && design.samples.checked_mul(per_sample).is_none_or(|runs| runs > MAX_RUNS)
    {
        return Err(bad(
            "samples",
            samples.to_string(),
            &format!("the design would need more than {MAX_RUNS} pipeline runs ({per_sample} per sample)"),
        ));
    }
    if design.given.is_none() && file.method == Method::Sobol && design.sequence == Sequence::Sobol {
        if samples > MAX_SOBOL_POINTS || parameters > MAX_SOBOL_PARAMETERS {
            return Err(bad(
                "sequence",
                "sobol".into(),
                &format!(
                    "the quasi-random sequence has {MAX_SOBOL_POINTS} points in {} dimensions, and this design needs \
                     {samples} in {} (A and B): lower samples, or set sequence = \"pseudo-random\"",
                    2 * MAX_SOBOL_PARAMETERS,
                    2 * parameters
                ),
            ));
        }
        if !samples.is_power_of_two() {
            warnings.push(format!(
                "{}: samples = {samples} is not a power of 2: the Sobol points are balanced only at powers of 2 \
                 (use {} or {})",
                path.display(),
                samples.next_power_of_two() / 2,
                samples.next_power_of_two()
            ));
        }
    }
    if file.bootstrap == 0 || file.bootstrap > MAX_RUNS {
        return Err(bad(
            "bootstrap",
            file.bootstrap.to_string(),
            &format!("must be between 1 and {MAX_RUNS}: the intervals are percentiles of the resamples"),
        ));
    }
    Ok(warnings)
}

/// The factors of a design: per [[parameter]] entry with a `group`, one factor of that name
/// holding all its parameters; every other parameter a factor of its own. Named in order of
/// first appearance.
fn factors(
    file: &StudyFile,
    parameters: &[ParameterPath],
    entries: &[usize],
    bad: &dyn Fn(&str, String, &str) -> Error,
) -> Result<(Vec<String>, Vec<Vec<usize>>)> {
    let (mut names, mut members): (Vec<String>, Vec<Vec<usize>>) = (Vec::new(), Vec::new());
    let parameter_names: Vec<String> = parameters.iter().map(|p| p.to_string()).collect();
    for (p, &k) in entries.iter().enumerate() {
        let name = match &file.parameters[k].group {
            None => parameter_names[p].clone(),
            Some(g) => {
                let field = format!("parameter[{k}].group");
                if matches!(file.method, Method::OneAtATime | Method::MonteCarlo | Method::Local) {
                    return Err(bad(&field, format!("{g:?}"), "groups are factors of Morris and Sobol designs"));
                }
                if g.trim().is_empty() || g.contains([',', '"', '\n']) {
                    return Err(bad(&field, format!("{g:?}"), "needs a name without commas, quotes or line breaks"));
                }
                if parameter_names.contains(g) {
                    return Err(bad(&field, format!("{g:?}"), "is the name of a parameter: name the group otherwise"));
                }
                g.clone()
            }
        };
        match names.iter().position(|n| *n == name) {
            Some(f) => members[f].push(p),
            None => {
                names.push(name);
                members.push(vec![p]);
            }
        }
    }
    Ok((names, members))
}

/// Reads a design made elsewhere: numbers separated by blanks or commas, one row of k
/// perturbations per line, `#` comments (SALib's `np.savetxt` output), in the layout of the
/// design's method. Returns it and its row count.
fn given_design(path: &Path, design: &Design) -> Result<(Given, usize)> {
    let bytes = crate::io::read_bytes(path, "design file")?;
    let parse = |message: String| Error::Parse { path: path.to_path_buf(), format: "design file", message };
    let text = std::str::from_utf8(&bytes).map_err(|e| parse(format!("not UTF-8 text: {e}")))?;
    let k = design.scales.len();
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or_default().trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(|c: char| c == ',' || c.is_whitespace()).filter(|f| !f.is_empty()).collect();
        if fields.len() != k {
            return Err(parse(format!("line {}: {} numbers where the study has {k} parameters", n + 1, fields.len())));
        }
        let row = fields
            .iter()
            .enumerate()
            .map(|(c, f)| {
                f.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| parse(format!("line {}, column {}: {f:?} is not a finite number", n + 1, c + 1)))
            })
            .collect::<Result<Vec<f64>>>()?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(parse("holds no rows".into()));
    }
    if rows.len() > MAX_RUNS {
        return Err(parse(format!("{} rows: a study runs at most {MAX_RUNS}", rows.len())));
    }
    design.check_layout(&rows).map_err(|e| parse(format!("{e} (method {})", design.method.name())))?;
    let n = rows.len();
    Ok((
        Given {
            source: path.display().to_string(),
            sha256: crate::io::sha256_hex(&bytes),
            rows: std::sync::Arc::new(rows),
        },
        n,
    ))
}
