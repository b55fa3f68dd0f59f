//! Studies (TOML, experiments/): the whole pipeline (3D targets, calibration, sweeps) re-run
//! per sample of a design over named atlas parameters, in parallel, deterministic for any
//! thread count, streamed to disk and resumable.

pub mod analysis;
pub mod batch;
pub mod design;
pub mod stats;

use std::io::Write;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::experiment::output::Output;
use crate::experiment::perturbed::{perturbed_outputs, Evaluated};
use crate::experiment::Experiment;
use crate::geometry::parameter::ParameterPath;
use crate::io::read_toml;
use crate::io::{csv_line, write_atomic};
use crate::statics::equilibrium::EquilibriumSolver;
use analysis::{analyse, Analysis, SampleRow, SampleStatus};
use design::{Design, Distribution, Method};

/// A group of parameters and the size of their perturbation (±scale for one-at-a-time,
/// σ for Gaussian Monte Carlo, the half-width of the uniform range otherwise).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterGroup {
    /// Pattern of atlas parameters (`*.tfs.*`, `PTT.A`).
    pub pattern: String,
    /// Size of the perturbation [parameter units].
    pub scale: f64,
}

/// A study file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// The outputs, parsed.
    pub outputs: Vec<Output>,
    /// The design.
    pub design: Design,
}

/// Command-line overrides of a study.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Samples, overriding the file.
    pub samples: Option<usize>,
    /// Seed, overriding the file.
    pub seed: Option<u64>,
}

impl Study {
    /// Reads a study, its experiment and atlas, and checks patterns, outputs and settings.
    pub fn from_file(path: &Path, overrides: &Overrides) -> Result<Study> {
        let file: StudyFile = read_toml(path, "study TOML")?;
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
        let experiment = Experiment::from_file(&path.parent().unwrap_or(Path::new(".")).join(&file.experiment))?;
        let groups: Vec<String> = file.parameters.iter().map(|g| g.pattern.clone()).collect();
        if groups.is_empty() {
            return Err(bad("parameter", "[]".into(), "at least one [[parameter]] is required"));
        }
        for (k, g) in file.parameters.iter().enumerate() {
            if !(g.scale.is_finite() && g.scale > 0.0) {
                return Err(bad(&format!("parameter[{k}].scale"), g.scale.to_string(), "must be finite and > 0"));
            }
        }
        let expanded = crate::geometry::pattern::expand(&groups, &experiment.atlas, path)?;
        let scales = expanded.iter().map(|(_, k)| file.parameters[*k].scale).collect();
        let parameters: Vec<ParameterPath> = expanded.into_iter().map(|(p, _)| p).collect();
        if file.outputs.is_empty() {
            return Err(bad("outputs", "[]".into(), "name at least one output"));
        }
        let outputs = file
            .outputs
            .iter()
            .map(|o| o.parse::<Output>().map_err(|e| bad("outputs", format!("{o:?}"), &e)))
            .collect::<Result<Vec<Output>>>()?;
        for o in &outputs {
            o.check(&experiment).map_err(|e| bad("outputs", format!("\"{o}\""), &e))?;
        }
        let samples = overrides.samples.or(file.samples).unwrap_or(match file.method {
            Method::OneAtATime => 0,
            Method::MonteCarlo => 1000,
            Method::Morris => 20,
            Method::Sobol => 256,
        });
        if file.method != Method::OneAtATime && samples == 0 {
            return Err(bad("samples", "0".into(), "must be >= 1"));
        }
        if file.method == Method::Morris && (file.levels < 2 || !file.levels.is_multiple_of(2)) {
            return Err(bad("levels", file.levels.to_string(), "Morris needs an even number of levels >= 2"));
        }
        let design = Design {
            method: file.method,
            scales,
            seed: overrides.seed.unwrap_or(file.seed),
            samples,
            distribution: file.distribution,
            levels: file.levels,
        };
        // Every size derived from the user's numbers is checked before anything is allocated.
        let per_sample = match file.method {
            Method::OneAtATime | Method::MonteCarlo => 1,
            Method::Morris => parameters.len() + 1,
            Method::Sobol => parameters.len() + 2,
        };
        if file.method != Method::OneAtATime && samples.checked_mul(per_sample).is_none_or(|runs| runs > MAX_RUNS) {
            return Err(bad(
                "samples",
                samples.to_string(),
                &format!("the design would need more than {MAX_RUNS} pipeline runs ({per_sample} per sample)"),
            ));
        }
        if file.bootstrap == 0 || file.bootstrap > MAX_RUNS {
            return Err(bad(
                "bootstrap",
                file.bootstrap.to_string(),
                &format!("must be between 1 and {MAX_RUNS}: the intervals are percentiles of the resamples"),
            ));
        }
        Ok(Study { path: path.to_path_buf(), file, experiment, parameters, outputs, design })
    }

    /// Every file the study reads: itself, its experiment and atlas.
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut files = vec![self.path.clone()];
        files.extend(self.experiment.inputs());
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

    fn header(&self) -> Vec<String> {
        let (params, outputs) = self.names();
        let mut h: Vec<String> = ["index", "status", "message"].map(String::from).into();
        h.extend(params.iter().map(|p| format!("d:{p}")));
        h.extend(outputs);
        h
    }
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
    /// Show a progress bar on a terminal.
    pub progress: bool,
}

impl RunOptions {
    /// Checks the thread count: 1 to [`THREADS_PER_CORE`] per core of this machine.
    pub fn validate(&self) -> Result<()> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        match self.threads {
            Some(t) if t == 0 || t > THREADS_PER_CORE * cores => Err(Error::invalid(
                "command line",
                "study",
                "--threads",
                t.to_string(),
                &format!(
                    "must be between 1 and {} ({THREADS_PER_CORE} per core of this machine)",
                    THREADS_PER_CORE * cores
                ),
            )),
            _ => Ok(()),
        }
    }
}

/// What a study run wrote.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudySummary {
    /// The study's name.
    pub study: String,
    /// Its description.
    pub description: String,
    /// The experiment file.
    pub experiment: String,
    /// Seed of the design.
    pub seed: u64,
    /// Samples in the design (pipeline runs).
    pub samples: usize,
    /// The parameters.
    pub parameters: Vec<String>,
    /// Their scales.
    pub scales: Vec<f64>,
    /// The outputs.
    pub outputs: Vec<String>,
    /// Samples in samples.csv.
    pub evaluated: usize,
    /// Samples with no output (an invalid atlas, an unusable fit).
    pub failed: usize,
    /// Samples some of whose outputs depend on load steps that were not accepted; the other
    /// outputs are kept and analysed.
    #[serde(default)]
    pub partial: usize,
    /// The first failed or partial samples, with their reasons.
    pub failures: Vec<(usize, String)>,
    /// Samples this run computed (the rest were resumed from disk).
    pub computed_now: usize,
    /// The method's analysis.
    pub analysis: Analysis,
}

/// The terminal's progress bar of a study (feature `progress`, and only on a terminal).
struct Progress {
    #[cfg(feature = "progress")]
    bar: indicatif::ProgressBar,
}

impl Progress {
    #[cfg(feature = "progress")]
    fn new(show: bool, total: usize, done: usize) -> Progress {
        use std::io::IsTerminal;
        let bar = if show && std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(total as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} samples, {per_sec}, ETA {eta}")
                    .expect("valid template"),
            );
            b.set_position(done as u64);
            b
        } else {
            indicatif::ProgressBar::hidden()
        };
        Progress { bar }
    }

    #[cfg(not(feature = "progress"))]
    fn new(_show: bool, _total: usize, _done: usize) -> Progress {
        Progress {}
    }

    fn advance(&self, _samples: usize) {
        #[cfg(feature = "progress")]
        self.bar.inc(_samples as u64);
    }

    fn finish(&self) {
        #[cfg(feature = "progress")]
        self.bar.finish_and_clear();
    }
}

/// Samples evaluated in parallel between two flushes to disk.
const CHUNK: usize = 512;

/// Longest time between two syncs of samples.csv to the disk.
const SYNC_EVERY: std::time::Duration = std::time::Duration::from_secs(1);

/// Reads samples.csv whole, returning its rows and the byte length they cover. Only its last
/// line may be incomplete (a run interrupted while writing it; it is dropped); any other row
/// that is not a sample of this study, in order, is an error naming its line.
fn read_samples(path: &Path, header: &[String], outputs: usize) -> Result<(Vec<SampleRow>, usize)> {
    let bytes = crate::io::read_bytes(path, "study samples CSV")?;
    let head = csv_line(header);
    let parse = |message: String| Error::Parse { path: path.to_path_buf(), format: "study samples CSV", message };
    if !bytes.starts_with(&head) {
        return Err(parse("its header does not match this study: remove the folder or run without --resume".into()));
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
        if rec[0].parse::<usize>().ok() != Some(rows.len()) {
            return Err(bad(format!("`index` = {:?} where sample {} comes next", &rec[0], rows.len())));
        }
        let status = match &rec[1] {
            "ok" => SampleStatus::Ok,
            "partial" => SampleStatus::Partial,
            "failed" => SampleStatus::Failed,
            other => return Err(bad(format!("`status` = {other:?} is none of ok, partial, failed"))),
        };
        let mut outs = Vec::with_capacity(outputs);
        for i in header.len() - outputs..header.len() {
            let v = rec[i].parse::<f64>().ok().filter(|v| status != SampleStatus::Ok || v.is_finite());
            outs.push(v.ok_or_else(|| {
                bad(format!("`{}` = {:?} is not a finite number in an `ok` row", header[i], &rec[i]))
            })?);
        }
        rows.push(SampleRow { index: rows.len(), status, message: rec[2].to_string(), outputs: outs });
        offset = end;
    }
    Ok((rows, offset))
}

/// Runs (or resumes) a study; every result streams to `out/samples.csv` as it finishes, then
/// the analysis goes to `out/summary.json` (`export::study` writes its table and figures).
pub fn run_study(study: &Study, opts: &RunOptions) -> Result<StudySummary> {
    opts.validate()?;
    let out = &opts.out;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, "cannot create folder", e))?;
    let samples_path = out.join("samples.csv");
    let header = study.header();
    let total = study.design.len();
    let config_path = out.join("study.json");
    let config = serde_json::to_string_pretty(&(&study.file, &study.design)).expect("serialises");
    let mut done = 0;
    if opts.resume && samples_path.exists() {
        let previous = std::fs::read_to_string(&config_path).unwrap_or_default();
        if previous != config {
            return Err(Error::Invalid {
                path: config_path,
                entry: "study".into(),
                field: "design".into(),
                value: "changed".into(),
                reason:
                    "the study or its seed/samples changed since this run started; run without --resume to start anew"
                        .into(),
            });
        }
        let (rows, length) = read_samples(&samples_path, &header, study.outputs.len())?;
        done = rows.len().min(total);
        // Drop a line half written when the run was interrupted.
        let file = std::fs::OpenOptions::new()
            .write(true)
            .open(&samples_path)
            .map_err(|e| Error::io(&samples_path, "cannot open", e))?;
        file.set_len(length as u64).map_err(|e| Error::io(&samples_path, "cannot truncate", e))?;
    } else {
        write_atomic(&config_path, config.as_bytes())?;
        write_atomic(&samples_path, &csv_line(&header))?;
    }
    let mut file = std::fs::OpenOptions::new()
        .append(true)
        .open(&samples_path)
        .map_err(|e| Error::io(&samples_path, "cannot open", e))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::solver("starting the thread pool", e))?;
    let bar = Progress::new(opts.progress, total, done);
    let solver = EquilibriumSolver::new();
    let computed_now = total - done;
    let mut start = done;
    let mut synced = std::time::Instant::now();
    while start < total {
        let end = (start + CHUNK).min(total);
        let rows: Vec<Vec<u8>> = pool.install(|| {
            (start..end)
                .into_par_iter()
                .map(|i| {
                    let deltas = study.design.point(i);
                    let mut fields = vec![i.to_string()];
                    let result = study.evaluate(&deltas, &solver);
                    match &result {
                        Ok(Evaluated { incomplete: None, .. }) => fields.extend(["ok".to_string(), String::new()]),
                        Ok(Evaluated { incomplete: Some(m), .. }) => {
                            fields.extend(["partial".to_string(), m.replace('\n', " ")])
                        }
                        Err(e) => fields.extend(["failed".to_string(), e.chain().replace('\n', " ")]),
                    }
                    fields.extend(deltas.iter().map(|d| format!("{d}")));
                    match result {
                        Ok(e) => fields.extend(e.values.iter().map(|x| format!("{x}"))),
                        Err(_) => fields.extend(std::iter::repeat_n("NaN".to_string(), study.outputs.len())),
                    }
                    csv_line(&fields)
                })
                .collect()
        });
        file.write_all(&rows.concat()).map_err(|e| Error::io(&samples_path, "cannot append", e))?;
        // Written rows survive the process; syncing them to the disk as well, at most once a
        // second, bounds what a power cut can lose without stalling both threads per chunk.
        if end == total || synced.elapsed() >= SYNC_EVERY {
            file.sync_data().map_err(|e| Error::io(&samples_path, "cannot sync", e))?;
            synced = std::time::Instant::now();
        }
        bar.advance(end - start);
        start = end;
    }
    bar.finish();
    let (rows, _) = read_samples(&samples_path, &header, study.outputs.len())?;
    let (params, outputs) = study.names();
    let analysis = pool.install(|| analyse(&study.design, &rows, &params, &outputs, study.file.bootstrap));
    let failures: Vec<(usize, String)> =
        rows.iter().filter(|r| r.status != SampleStatus::Ok).take(20).map(|r| (r.index, r.message.clone())).collect();
    let summary = StudySummary {
        study: study.file.name.clone(),
        description: study.file.description.clone(),
        experiment: study.experiment.path.display().to_string(),
        seed: study.design.seed,
        samples: total,
        parameters: params,
        scales: study.design.scales.clone(),
        outputs,
        evaluated: rows.len(),
        failed: rows.iter().filter(|r| r.status == SampleStatus::Failed).count(),
        partial: rows.iter().filter(|r| r.status == SampleStatus::Partial).count(),
        failures,
        computed_now,
        analysis,
    };
    let json = serde_json::to_string_pretty(&summary).expect("a study summary always serialises");
    write_atomic(&out.join("summary.json"), json.as_bytes())?;
    Ok(summary)
}
