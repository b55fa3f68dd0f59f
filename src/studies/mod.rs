//! Studies (TOML, experiments/): the whole pipeline (3D targets, calibration, sweeps) re-run
//! per sample of a design over named atlas parameters, in parallel, deterministic for any
//! thread count, streamed to disk and resumable.

pub mod analysis;
pub mod batch;
pub mod design;
pub mod row_sums;
pub mod stats;

use std::io::Write;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Action, Error, Result};
use crate::experiment::output::Output;
use crate::experiment::perturbed::{cases_read, is_refused_atlas, perturbed_outputs, perturbed_run, Evaluated};
use crate::experiment::sensitivity::output_jacobian;
use crate::experiment::Experiment;
use crate::geometry::parameter::ParameterPath;
use crate::io::progress::{Cancel, Progress, Silent};
use crate::io::read_toml;
use crate::io::stamp::{Layout, Stamp};
use crate::io::{csv_line, write_atomic, write_json};
use crate::statics::equilibrium::EquilibriumSolver;
use analysis::{analyse, Analysis, SampleRow, SampleStatus};
use design::{Design, Distribution, Given, Method, Sequence, MAX_SOBOL_PARAMETERS, MAX_SOBOL_POINTS};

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

/// How to run a study.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Complete an interrupted run in `out`.
    pub resume: bool,
    /// Told of the samples as they finish (a terminal bar, tqdm).
    pub progress: Option<std::sync::Arc<dyn Progress>>,
    /// Raised by another thread (Ctrl-C) to stop the run after the samples being evaluated:
    /// they are written, and the run returns [`Error::Interrupted`], resumable.
    pub cancel: Option<Cancel>,
}

impl RunOptions {
    /// Checks the thread count: 1 to [`THREADS_PER_CORE`] per core of this machine.
    pub fn validate(&self) -> Result<()> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        match self.threads {
            Some(t) if t == 0 || t > THREADS_PER_CORE * cores => Err(Error::argument(
                "study",
                "threads",
                t,
                format!(
                    "must be between 1 and {} ({THREADS_PER_CORE} per core of this machine)",
                    THREADS_PER_CORE * cores
                ),
            )),
            _ => Ok(()),
        }
    }
}

/// The layout of a study's summary.json.
pub const SUMMARY_LAYOUT: Layout = Layout { name: "study-summary", version: 2 };

/// What a study run wrote.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StudySummary {
    /// Its layout ([`SUMMARY_LAYOUT`]) and the talus that wrote it.
    #[serde(flatten)]
    pub stamp: Stamp,
    /// The study's name.
    pub study: String,
    /// Its description.
    pub description: String,
    /// The experiment file, as the study file names it.
    pub experiment: String,
    /// Seed of the design.
    pub seed: u64,
    /// Samples in the design (pipeline runs).
    pub samples: usize,
    /// The parameters.
    pub parameters: Vec<String>,
    /// Their scales.
    pub scales: Vec<f64>,
    /// The factors (groups, or the parameters themselves), in the order of the indices.
    #[serde(default)]
    pub factors: Vec<String>,
    /// The outputs.
    pub outputs: Vec<String>,
    /// Samples in samples.csv.
    pub evaluated: usize,
    /// Samples with no output from a failure (an unusable fit, a pipeline that failed).
    pub failed: usize,
    /// Samples some of whose outputs depend on load steps that were not accepted; the other
    /// outputs are kept and analysed.
    #[serde(default)]
    pub partial: usize,
    /// Samples whose perturbed atlas the atlas format's rules refuse (outside the model's
    /// domain, not failures): no output.
    #[serde(default)]
    pub refused: usize,
    /// The first failed, partial or refused samples, with their reasons.
    pub failures: Vec<(usize, String)>,
    /// What a reader must know before trusting the indices (S1 above ST beyond their intervals).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// The method's analysis.
    pub analysis: Analysis,
}

/// Samples evaluated in parallel between two flushes to disk.
const CHUNK: usize = 512;

/// Longest time between two syncs of samples.csv to the disk.
const SYNC_EVERY: std::time::Duration = std::time::Duration::from_secs(1);

/// Parses the bytes of samples.csv (`path`), returning its rows and the byte length they
/// cover. Only its last line may be incomplete (a run interrupted while writing it; it is
/// dropped); any other row that is not a sample of this study, in order from index `first`, is
/// an error naming its line.
fn parse_samples(
    path: &Path,
    bytes: &[u8],
    header: &[String],
    outputs: usize,
    first: usize,
) -> Result<(Vec<SampleRow>, usize)> {
    let head = csv_line(header);
    let parse = |message: String| Error::Parse { path: path.to_path_buf(), format: "study samples CSV", message };
    if !bytes.starts_with(&head) {
        return Err(Error::Folder {
            path: path.to_path_buf(),
            reason: "its header does not match this study".into(),
            actions: &[Action::Restart],
        });
    }
    let mut rows = Vec::new();
    let mut offset = head.len();
    let mut reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(&bytes[head.len()..]);
    let mut rec = csv::StringRecord::new();
    loop {
        let line = rows.len() + 2;
        match reader.read_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(parse(format!("line {line}: {e}"))),
        }
        let end = head.len() + reader.position().byte() as usize;
        if bytes.get(end.wrapping_sub(1)) != Some(&b'\n') {
            if end >= bytes.len() {
                break; // the half-written last line of an interrupted run
            }
            return Err(parse(format!("line {line}: not a whole line")));
        }
        let bad = |what: String| parse(format!("line {line}: {what}; the file was changed or is from another run"));
        if rec.len() != header.len() {
            return Err(bad(format!("{} fields where the header has {}", rec.len(), header.len())));
        }
        let index = first + rows.len();
        if rec[0].parse::<usize>().ok() != Some(index) {
            return Err(bad(format!("`index` = {:?} where sample {index} comes next", &rec[0])));
        }
        let status = match &rec[1] {
            "ok" => SampleStatus::Ok,
            "partial" => SampleStatus::Partial,
            "failed" => SampleStatus::Failed,
            "refused" => SampleStatus::Refused,
            other => return Err(bad(format!("`status` = {other:?} is none of ok, partial, failed, refused"))),
        };
        let mut outs = Vec::with_capacity(outputs);
        for i in header.len() - outputs..header.len() {
            let v = rec[i].parse::<f64>().ok().filter(|v| status != SampleStatus::Ok || v.is_finite());
            outs.push(v.ok_or_else(|| {
                bad(format!("`{}` = {:?} is not a finite number in an `ok` row", header[i], &rec[i]))
            })?);
        }
        rows.push(SampleRow { index, status, message: rec[2].to_string(), outputs: outs });
        offset = end;
    }
    Ok((rows, offset))
}

/// A slice of a study's samples for one machine of a job array: shard `index` of `count`
/// (1-based, as `K/N` on the command line) computes the samples
/// ⌊total (K − 1) / N⌋ … ⌊total K / N⌋ − 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Shard {
    /// This shard, 1 to `count`.
    pub index: usize,
    /// How many shards the study is split into.
    pub count: usize,
}

impl Shard {
    /// The sample indices of this shard in a design of `total` samples.
    pub fn range(&self, total: usize) -> std::ops::Range<usize> {
        let at = |k: usize| (total as u128 * k as u128 / self.count as u128) as usize;
        at(self.index - 1)..at(self.index)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Shard, String> {
        let parsed = s
            .split_once('/')
            .and_then(|(k, n)| Some((k.trim().parse::<usize>().ok()?, n.trim().parse::<usize>().ok()?)));
        let not_a_shard = || format!("`{s}` is not K/N with 1 <= K <= N <= {MAX_SHARDS} (shard K of N)");
        let (index, count) = parsed.ok_or_else(not_a_shard)?;
        Shard::new(index, count).map_err(|_| not_a_shard())
    }
}

impl Shard {
    /// Shard `index` of `count`, or why there is no such shard.
    pub fn new(index: usize, count: usize) -> std::result::Result<Shard, String> {
        if (1..=count).contains(&index) && count <= MAX_SHARDS {
            Ok(Shard { index, count })
        } else {
            Err(format!("shard {index} of {count}: need 1 <= k <= n <= {MAX_SHARDS}"))
        }
    }
}

/// Most shards a study may be split into.
pub const MAX_SHARDS: usize = 100_000;

/// The layout of shard.json.
pub const SHARD_LAYOUT: Layout = Layout { name: "shard", version: 2 };

/// What a shard's folder says of itself (shard.json).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ShardSummary {
    /// Its layout ([`SHARD_LAYOUT`]) and the talus that wrote it.
    #[serde(flatten)]
    pub stamp: Stamp,
    /// The shard.
    pub shard: Shard,
    /// Its first sample index.
    pub first: usize,
    /// One past its last sample index.
    pub end: usize,
    /// Samples in the whole design.
    pub total: usize,
    /// Samples with no output from a failure.
    pub failed: usize,
    /// Samples with some outputs missing.
    pub partial: usize,
    /// Samples whose perturbed atlas was refused by the atlas format's rules.
    #[serde(default)]
    pub refused: usize,
}

/// The shard file of a shard's folder.
pub const SHARD_FILE: &str = "shard.json";

/// The layout of study.json.
pub const RECORD_LAYOUT: Layout = Layout { name: "study", version: 1 };

/// study.json: the study file and its design as a run saw them, what a resume and a merge must
/// find unchanged (the talus version included: a study is not continued by another talus).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StudyRecord {
    /// Its layout ([`RECORD_LAYOUT`]) and the talus that wrote it.
    #[serde(flatten)]
    pub stamp: Stamp,
    /// The study file.
    pub study: StudyFile,
    /// Its design.
    pub design: Design,
}

impl Study {
    /// study.json's text.
    fn config(&self) -> String {
        let record =
            StudyRecord { stamp: RECORD_LAYOUT.stamp(), study: self.file.clone(), design: self.design.clone() };
        format!("{}\n", serde_json::to_string_pretty(&record).expect("a study always serialises"))
    }
}

/// Writes a shard's shard.json: its slice of a design of `total` samples, and what its rows say.
fn write_shard(out: &Path, shard: Shard, total: usize, rows: &[SampleRow]) -> Result<ShardSummary> {
    let range = shard.range(total);
    let count = |status: SampleStatus| rows.iter().filter(|r| r.status == status).count();
    let summary = ShardSummary {
        stamp: SHARD_LAYOUT.stamp(),
        shard,
        first: range.start,
        end: range.end,
        total,
        failed: count(SampleStatus::Failed),
        partial: count(SampleStatus::Partial),
        refused: count(SampleStatus::Refused),
    };
    write_json(&out.join(SHARD_FILE), &summary)?;
    Ok(summary)
}

/// Evaluates the samples `range` of a study into `out/samples.csv` (resuming what a previous
/// run wrote there), and returns every row of the range and how many this run computed. The
/// rows are kept as they are computed (the resumed ones as read once): samples.csv is never
/// read back whole.
fn evaluate_range(
    study: &Study,
    opts: &RunOptions,
    range: std::ops::Range<usize>,
    shard: Option<Shard>,
) -> Result<(Vec<SampleRow>, usize)> {
    opts.validate()?;
    let out = &opts.out;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, "cannot create folder", e))?;
    let samples_path = out.join("samples.csv");
    let mut kept = start_or_resume(study, opts, &range, shard)?;
    let done = kept.len().min(range.len());
    let append = |path: &Path| {
        std::fs::OpenOptions::new().append(true).open(path).map_err(|e| Error::io(path, "cannot open", e))
    };
    let sums_path = out.join(row_sums::SUMS_FILE);
    let (mut file, mut sums) = (append(&samples_path)?, append(&sums_path)?);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::solver("starting the thread pool", e))?;
    let bar = opts.progress.clone().unwrap_or_else(|| std::sync::Arc::new(Silent));
    bar.start(range.len(), done);
    let solver = EquilibriumSolver::new();
    let computed_now = range.len() - done;
    let mut start = range.start + done;
    let mut synced = std::time::Instant::now();
    while start < range.end {
        let end = (start + CHUNK).min(range.end);
        let (computed, lines): (Vec<SampleRow>, Vec<Vec<u8>>) =
            pool.install(|| (start..end).into_par_iter().map(|i| sample_line(study, i, &solver)).unzip());
        file.write_all(&lines.concat()).map_err(|e| Error::io(&samples_path, "cannot append", e))?;
        // Copied on this thread, so that the rows kept for the analysis do not pin the memory
        // of the workers' arenas, where each sample's temporaries come and go.
        kept.extend(computed.into_iter().map(|r| SampleRow { outputs: r.outputs.as_slice().to_vec(), ..r }));
        // Then the lines that vouch for them: a crash between the two leaves rows a resume
        // computes again.
        let lines: String = lines.iter().enumerate().map(|(k, r)| row_sums::line(start + k, r)).collect();
        sums.write_all(lines.as_bytes()).map_err(|e| Error::io(&sums_path, "cannot append", e))?;
        // Written rows survive the process; syncing them to the disk as well, at most once a
        // second, bounds what a power cut can lose without stalling both threads per chunk.
        if end == range.end || synced.elapsed() >= SYNC_EVERY {
            file.sync_data().map_err(|e| Error::io(&samples_path, "cannot sync", e))?;
            sums.sync_data().map_err(|e| Error::io(&sums_path, "cannot sync", e))?;
            synced = std::time::Instant::now();
        }
        bar.advance(end - start);
        start = end;
        if start < range.end && opts.cancel.as_ref().is_some_and(Cancel::raised) {
            bar.finish();
            file.sync_data().map_err(|e| Error::io(&samples_path, "cannot sync", e))?;
            sums.sync_data().map_err(|e| Error::io(&sums_path, "cannot sync", e))?;
            return Err(Error::Interrupted {
                path: out.clone(),
                done: start - range.start,
                total: range.len(),
                resumable: true,
            });
        }
    }
    bar.finish();
    if kept.len() != range.len() {
        return Err(Error::Parse {
            path: samples_path,
            format: "study samples CSV",
            message: format!("holds {} samples where {} were written", kept.len(), range.len()),
        });
    }
    Ok((kept, computed_now))
}

/// Starts `out/samples.csv` (with study.json and a shard's record), or, resuming, checks that
/// the study is the one that began there and drops a line half written; the rows already done.
fn start_or_resume(
    study: &Study,
    opts: &RunOptions,
    range: &std::ops::Range<usize>,
    shard: Option<Shard>,
) -> Result<Vec<SampleRow>> {
    let out = &opts.out;
    let samples_path = out.join("samples.csv");
    let header = study.header();
    let config_path = out.join("study.json");
    let config = study.config();
    let shard_path = out.join(SHARD_FILE);
    if opts.resume && samples_path.exists() {
        let previous = std::fs::read_to_string(&config_path).unwrap_or_default();
        let previous_shard =
            std::fs::read(&shard_path).ok().and_then(|b| serde_json::from_slice::<ShardSummary>(&b).ok());
        if previous != config || previous_shard.map(|p| p.shard) != shard {
            return Err(Error::Folder {
                path: config_path,
                reason: "the study, its seed/samples, its shard or the talus version changed since this run started"
                    .into(),
                actions: &[Action::Restart],
            });
        }
        return keep_vouched_rows(study, out, range.start);
    }
    write_atomic(&config_path, config.as_bytes())?;
    if let Some(shard) = shard {
        // Written first, so that an interrupted shard can resume; run_shard rewrites it.
        write_shard(out, shard, study.design.len(), &[])?;
    }
    write_atomic(&out.join(row_sums::SUMS_FILE), b"")?;
    write_atomic(&samples_path, &csv_line(&header))?;
    Ok(Vec::new())
}

/// Resuming: keeps the rows of `out/samples.csv` that samples.sums vouches for, in order, and
/// cuts both files after them (a row changed, cut short or not vouched for is computed again);
/// the rows kept, numbered from `first`.
fn keep_vouched_rows(study: &Study, out: &Path, first: usize) -> Result<Vec<SampleRow>> {
    let (samples_path, sums_path) = (out.join("samples.csv"), out.join(row_sums::SUMS_FILE));
    let header = study.header();
    let bytes = crate::io::read_bytes(&samples_path, "study samples CSV")?;
    let head = csv_line(&header).len();
    let sums = match std::fs::read(&sums_path) {
        Ok(sums) => sums,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(Error::io(&sums_path, "cannot read", e)),
    };
    let (_, length, sums_length) = row_sums::vouched(&bytes, head, &sums, first);
    // The kept rows must still read as this study's (its header included).
    let (rows, _) =
        parse_samples(&samples_path, &bytes[..length.max(head.min(bytes.len()))], &header, study.outputs.len(), first)?;
    for (path, length) in [(&samples_path, length), (&sums_path, sums_length)] {
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|e| Error::io(path, "cannot open", e))?;
        file.set_len(length as u64).map_err(|e| Error::io(path, "cannot truncate", e))?;
    }
    Ok(rows)
}

/// One sample: its row, and its CSV line (index, status ok, partial, failed or refused with the reason,
/// the design's deltas and the outputs, NaN where the sample failed), which reads back as the row.
fn sample_line(study: &Study, i: usize, solver: &EquilibriumSolver) -> (SampleRow, Vec<u8>) {
    let deltas = study.design.point(i);
    let (status, message, outputs) = match study.evaluate(&deltas, solver) {
        Ok(Evaluated { incomplete: None, values }) => (SampleStatus::Ok, String::new(), values),
        Ok(Evaluated { incomplete: Some(m), values }) => (SampleStatus::Partial, m.replace('\n', " "), values),
        Err(e) => {
            let status = if is_refused_atlas(&e) { SampleStatus::Refused } else { SampleStatus::Failed };
            (status, e.chain().replace('\n', " "), vec![f64::NAN; study.outputs.len()])
        }
    };
    let mut line = csv_line(&[i.to_string().as_str(), status.name(), &message]);
    line.pop(); // its line break: the numbers follow
    for x in deltas.iter().chain(&outputs) {
        line.push(b',');
        crate::io::push_f64(&mut line, *x);
    }
    line.push(b'\n');
    (SampleRow { index: i, status, message, outputs }, line)
}

/// Runs (or resumes) a study; every result streams to `out/samples.csv` as it finishes, then
/// the analysis goes to `out/summary.json` (`formats::study` writes its tables, `report::draw_study` its figures).
/// The files are the same however often the study was interrupted.
pub fn run_study(study: &Study, opts: &RunOptions) -> Result<StudyRun<StudySummary>> {
    let (rows, computed_now) = evaluate_range(study, opts, 0..study.design.len(), None)?;
    let summary = summarise(study, &rows, &opts.out, opts.threads)?;
    Ok(StudyRun { summary, rows, computed_now })
}

/// What a run of a study (or of one shard) computed: its summary (summary.json, or shard.json),
/// its rows in design order (samples.csv's, parsed), and how many of them this call computed
/// (the rest were resumed from the folder, or merged from shards).
#[derive(Clone, Debug)]
pub struct StudyRun<S> {
    /// summary.json's (or shard.json's) contents.
    pub summary: S,
    /// The rows, in design order.
    pub rows: Vec<SampleRow>,
    /// Rows this call computed.
    pub computed_now: usize,
}

/// Runs (or resumes) one shard of a study into `out`: its samples.csv holds only its slice of
/// the samples, shard.json says which; [`merge_shards`] makes the whole study of all shards.
pub fn run_shard(study: &Study, opts: &RunOptions, shard: Shard) -> Result<StudyRun<ShardSummary>> {
    let range = shard.range(study.design.len());
    let (rows, computed_now) = evaluate_range(study, opts, range, Some(shard))?;
    let summary = write_shard(&opts.out, shard, study.design.len(), &rows)?;
    Ok(StudyRun { summary, rows, computed_now })
}

/// Checks the folders of every shard of a study before a merge: each of this study as it is
/// now (study.json equal), each of 1..N of one split present once. Returns them in order.
pub fn check_shards(study: &Study, shards: &[PathBuf]) -> Result<Vec<(ShardSummary, PathBuf)>> {
    let config = study.config();
    let total = study.design.len();
    let mut found: Vec<(ShardSummary, PathBuf)> = Vec::new();
    for dir in shards {
        let path = dir.join(SHARD_FILE);
        let text = crate::io::read_text(&path, "study shard JSON")?;
        let summary: ShardSummary = serde_json::from_str(&text).map_err(|e| Error::Parse {
            path: path.clone(),
            format: "study shard JSON",
            message: e.to_string(),
        })?;
        summary.stamp.check(&path, "study shard", SHARD_LAYOUT)?;
        let recorded = crate::io::read_text(&dir.join("study.json"), "study JSON")?;
        if recorded != config {
            return Err(Error::File {
                path: dir.join("study.json"),
                reason: format!(
                    "is not the design of {} as it is now: the shards must come from one study",
                    study.path.display()
                ),
            });
        }
        if summary.total != total || summary.shard.range(total) != (summary.first..summary.end) {
            return Err(Error::File {
                path,
                reason: format!("does not describe a shard of this design of {total} samples"),
            });
        }
        if let Some((_, other)) = found.iter().find(|(s, _)| s.shard == summary.shard) {
            return Err(Error::File {
                path,
                reason: format!("is shard {}/{}, as {} is", summary.shard.index, summary.shard.count, other.display()),
            });
        }
        found.push((summary, dir.clone()));
    }
    found.sort_by_key(|(s, _)| s.shard.index);
    let count = found.first().map_or(0, |(s, _)| s.shard.count);
    let indices: Vec<usize> =
        found.iter().filter(|(s, _)| s.shard.count == count).map(|(s, _)| s.shard.index).collect();
    if count == 0 || indices != (1..=count).collect::<Vec<_>>() {
        let missing: Vec<String> =
            (1..=count).filter(|i| !indices.contains(i)).map(|i| format!("{i}/{count}")).collect();
        return Err(Error::argument(
            "study merge",
            "shards",
            format!("{} folder(s)", shards.len()),
            format!("need every shard of one split exactly once; missing {}", missing.join(", ")),
        ));
    }
    Ok(found)
}

/// Merges the folders of every shard of a study into `out`, as one unsharded run would have
/// written it (samples.csv, study.json and summary.json byte for byte): the shards must pass
/// [`check_shards`] (which returns `found`) and be complete.
pub fn merge_shards(
    study: &Study,
    found: &[(ShardSummary, PathBuf)],
    out: &Path,
    threads: Option<usize>,
) -> Result<StudyRun<StudySummary>> {
    let (config, header, total) = (study.config(), study.header(), study.design.len());
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, "cannot create folder", e))?;
    let mut samples = csv_line(&header);
    let mut sums = Vec::new();
    let mut rows = Vec::with_capacity(total);
    for (s, dir) in found {
        sums.extend(crate::io::read_bytes(&dir.join(row_sums::SUMS_FILE), "study row sums")?);
        let path = dir.join("samples.csv");
        let bytes = crate::io::read_bytes(&path, "study samples CSV")?;
        let (part, length) = parse_samples(&path, &bytes, &header, study.outputs.len(), s.first)?;
        if part.len() != s.end - s.first {
            return Err(Error::File {
                path,
                reason: format!(
                    "holds {} of the shard's {} samples: resume the shard first",
                    part.len(),
                    s.end - s.first
                ),
            });
        }
        samples.extend_from_slice(&bytes[csv_line(&header).len()..length]);
        rows.extend(part);
    }
    write_atomic(&out.join("study.json"), config.as_bytes())?;
    write_atomic(&out.join("samples.csv"), &samples)?;
    write_atomic(&out.join(row_sums::SUMS_FILE), &sums)?;
    let summary = summarise(study, &rows, out, threads)?;
    Ok(StudyRun { summary, rows, computed_now: 0 })
}

/// A local study's analysis: the exact derivatives at the atlas (the run of its one sample).
fn local_analysis(study: &Study, rows: &[SampleRow]) -> Result<Analysis> {
    let row = rows.first().filter(|r| r.status == SampleStatus::Ok).ok_or_else(|| {
        Error::numerical(
            "the local study",
            format!(
                "the run at the atlas is not complete ({}): no derivative without every output",
                rows.first().map_or("not run", |r| r.message.as_str())
            ),
        )
    })?;
    let zero = vec![0.0; study.parameters.len()];
    let (experiment, result) = perturbed_run(
        &study.experiment,
        &study.parameters,
        &zero,
        &EquilibriumSolver::new(),
        false,
        &cases_read(&study.outputs),
    )?;
    let jacobian = output_jacobian(&experiment, &result, &study.parameters, &study.outputs)?;
    let values =
        study.parameters.iter().map(|p| p.get(&study.experiment.atlas, &study.path)).collect::<Result<Vec<f64>>>()?;
    let (params, outputs) = study.names();
    Ok(analysis::local(&jacobian, &row.outputs, &outputs, &params, &values, &study.design.scales))
}

fn summarise(study: &Study, rows: &[SampleRow], out: &Path, threads: Option<usize>) -> Result<StudySummary> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::solver("starting the thread pool", e))?;
    let (params, outputs) = study.names();
    let analysis = match pool.install(|| analyse(&study.design, rows, &study.factors, &outputs, study.file.bootstrap)) {
        Some(analysis) => analysis,
        None => local_analysis(study, rows)?,
    };
    let failures: Vec<(usize, String)> =
        rows.iter().filter(|r| r.status != SampleStatus::Ok).take(20).map(|r| (r.index, r.message.clone())).collect();
    let summary = StudySummary {
        stamp: SUMMARY_LAYOUT.stamp(),
        study: study.file.name.clone(),
        description: study.file.description.clone(),
        experiment: study.file.experiment.display().to_string(),
        seed: study.design.seed,
        samples: study.design.len(),
        parameters: params,
        scales: study.design.scales.clone(),
        factors: study.factors.clone(),
        outputs,
        evaluated: rows.len(),
        failed: rows.iter().filter(|r| r.status == SampleStatus::Failed).count(),
        partial: rows.iter().filter(|r| r.status == SampleStatus::Partial).count(),
        refused: rows.iter().filter(|r| r.status == SampleStatus::Refused).count(),
        failures,
        warnings: analysis.warnings(),
        analysis,
    };
    write_json(&out.join("summary.json"), &summary)?;
    Ok(summary)
}
