//! Running a study: samples evaluated in parallel and streamed to samples.csv, resumed from
//! what a previous run wrote, then analysed into summary.json.

use std::io::Write;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::analysis::{analyse, Analysis, SampleRow, SampleStatus};
use super::design::Design;
use super::file::{Study, StudyFile, THREADS_PER_CORE};
use super::shard::{write_shard, Shard, ShardSummary, SHARD_FILE};
use super::{analysis, row_sums};
use crate::error::{Action, Error, Result};
use crate::experiment::perturbed::{cases_read, is_refused_atlas, perturbed_run, Evaluated};
use crate::experiment::sensitivity::output_jacobian;
use crate::io::progress::{Cancel, Progress, Silent};
use crate::io::stamp::{Layout, Stamp};
use crate::io::{csv_line, write_atomic, write_json};
use crate::statics::equilibrium::EquilibriumSolver;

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
pub(super) fn parse_samples(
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

/// The layout of study.json.
pub(crate) const RECORD_LAYOUT: Layout = Layout { name: "study", version: 1 };

/// study.json: the study file and its design as a run saw them, what a resume and a merge must
/// find unchanged (the talus version included: a study is not continued by another talus).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub(crate) struct StudyRecord {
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
    pub(super) fn config(&self) -> String {
        let record =
            StudyRecord { stamp: RECORD_LAYOUT.stamp(), study: self.file.clone(), design: self.design.clone() };
        format!("{}\n", serde_json::to_string_pretty(&record).expect("a study always serialises"))
    }
}

/// Evaluates the samples `range` of a study into `out/samples.csv` (resuming what a previous
/// run wrote there), and returns every row of the range and how many this run computed. The
/// rows are kept as they are computed (the resumed ones as read once): samples.csv is never
/// read back whole.
pub(super) fn evaluate_range(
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

pub(super) fn summarise(study: &Study, rows: &[SampleRow], out: &Path, threads: Option<usize>) -> Result<StudySummary> {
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
