//! Every job of the CLI as one call (run, study, merge, identify, promote, tradeoff, batch,
//! OpenSim, plot, selftest): arguments converted, the job called without the GIL, its outcome
//! handed back.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use numpy::PyArray1;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::PyList;

use crate::{atlas::*, errors::*, frames::*};
use talus::error::Error;
use talus::experiment::Experiment;
use talus::io::job::Reuse;
use talus::io::progress::{Cancel, Progress};
use talus::jobs::{self, Folder};
use talus::studies::{Overrides, Shard, Study};

/// The folder of a job called from Python: `out`, as `resume` and `force` ask; the manifest
/// records the call.
pub(crate) fn folder(function: &'static str, out: &Path, main: &Path, resume: bool, force: bool) -> PyResult<Folder> {
    let reuse = Reuse::asked(function, resume, force).map_err(py_err)?;
    let command = vec![format!("(python) talus.{function}"), main.display().to_string()];
    Ok(Folder::new(out).with_reuse(reuse).with_command(command))
}

/// What `run_experiment` hands Python: summary.json's text (`summary`), per simulation its
/// table (`simulations`: (name, columns)), per calibration its fits' and targets' columns
/// (`calibrations`: (label, fits, targets)), the load steps not accepted (planar and spatial),
/// the warnings, per spatial sweep its table (`spatial`) and spatial/summary.json's text
/// (`spatial_summary`, None without spatial sweeps).
#[pyclass(frozen, get_all, module = "talus._talus", name = "RunOutput")]
pub(crate) struct RunOutput {
    summary: String,
    simulations: Py<PyList>,
    calibrations: Py<PyList>,
    failures: Vec<String>,
    warnings: Vec<String>,
    spatial: Py<PyList>,
    spatial_summary: Option<String>,
}

/// Runs an experiment file (with `atlas`, on that atlas instead of the file's, checked as the
/// file would be); with `out`, writes the folder `talus run` writes (see [`RunOutput`]).
#[pyfunction]
#[pyo3(signature = (path, out, figures, force, atlas=None))]
pub(crate) fn run_experiment(
    py: Python<'_>,
    path: PathBuf,
    out: Option<PathBuf>,
    figures: bool,
    force: bool,
    atlas: Option<&PyAtlas>,
) -> PyResult<RunOutput> {
    if let (Some(a), Some(_)) = (atlas, &out) {
        return Err(invalid(
            "run_experiment",
            "atlas",
            a.atlas.meta.name.clone(),
            "an atlas in memory runs without out= (a folder's manifest names the files it read): \
             write it with Atlas.to_toml and name it in the experiment to keep a folder",
        ));
    }
    let experiment = py
        .detach(|| {
            let experiment = Experiment::from_file(&path)?;
            match atlas {
                Some(a) => experiment.with_atlas(a.atlas.clone(), &a.source),
                None => Ok(experiment),
            }
        })
        .map_err(py_err)?;
    let folder = out.as_deref().map(|o| folder("run_experiment", o, &path, false, force)).transpose()?;
    // The run and every table with the GIL released: only the arrays are made holding it.
    let (run, tables) = py
        .detach(|| {
            let run = match &folder {
                Some(folder) => jobs::run::run(&experiment, &path, folder, figures),
                None => jobs::run::compute(&experiment).map(|(run, _)| run),
            }?;
            let tables = run.tables();
            Ok::<_, Error>((run, tables))
        })
        .map_err(py_err)?;
    let named = |tables: Vec<(String, talus::io::table::Table)>| -> PyResult<Py<PyList>> {
        let list = PyList::empty(py);
        for (name, table) in tables {
            list.append((name, table_to_py(py, table)?))?;
        }
        Ok(list.unbind())
    };
    let calibrations = PyList::empty(py);
    for (label, fits, targets) in tables.calibrations {
        calibrations.append((label, table_to_py(py, fits)?, table_to_py(py, targets)?))?;
    }
    Ok(RunOutput {
        summary: serde_json::to_string(&run.summary).expect("a summary serialises"),
        simulations: named(tables.simulations)?,
        calibrations: calibrations.unbind(),
        failures: run.failures(),
        warnings: run.warnings.clone(),
        spatial: named(tables.spatial)?,
        spatial_summary: run.spatial_summary.as_ref().map(|s| serde_json::to_string(s).expect("a summary serialises")),
    })
}

/// A study's progress as two counters, which the waiting Python thread reads and hands to its
/// callback: the study's own thread never takes the GIL.
#[derive(Default)]
pub(crate) struct Counter {
    total: std::sync::atomic::AtomicUsize,
    done: std::sync::atomic::AtomicUsize,
}

impl Progress for Counter {
    fn start(&self, total: usize, done: usize) {
        self.total.store(total, Ordering::Relaxed);
        self.done.store(done, Ordering::Relaxed);
    }

    fn advance(&self, items: usize) {
        self.done.fetch_add(items, Ordering::Relaxed);
    }
}

/// Runs `job` on a thread of its own while this one waits without the GIL, hands `progress`
/// (done, total) to `callback` when it moves, and looks for Ctrl-C ten times a second (Python's
/// signal handlers run only on the main thread, with the GIL): Ctrl-C raises `cancel` and waits
/// for the job to stop after the work in flight.
pub(crate) fn run_watched<T: Send + 'static>(
    py: Python<'_>,
    cancel: &Cancel,
    progress: &Counter,
    callback: Option<&Bound<'_, PyAny>>,
    job: impl FnOnce() -> talus::Result<T> + Send + 'static,
) -> PyResult<T> {
    let (sender, receiver) = std::sync::mpsc::channel();
    // A Mutex makes the receiver shareable with the GIL-free closures below.
    let receiver = std::sync::Mutex::new(receiver);
    let wait = |timeout: Duration| receiver.lock().expect("only this thread locks it").recv_timeout(timeout);
    let worker = std::thread::spawn(move || {
        let _ = sender.send(job());
    });
    let mut shown = (usize::MAX, usize::MAX);
    let outcome = loop {
        let now = (progress.done.load(Ordering::Relaxed), progress.total.load(Ordering::Relaxed));
        if let Some(f) = callback.filter(|_| now != shown && now.1 > 0) {
            f.call1(now)?;
            shown = now;
        }
        match py.detach(|| wait(Duration::from_millis(100))) {
            Ok(outcome) => break outcome,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                if let Err(interrupt) = py.check_signals() {
                    cancel.raise();
                    let finished = py.detach(|| wait(Duration::MAX));
                    let _ = worker.join();
                    return Err(match finished {
                        Ok(Err(e @ Error::Interrupted { .. })) => PyKeyboardInterrupt::new_err(e.chain()),
                        _ => interrupt,
                    });
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                return Err(py_err(Error::numerical("talus", "the job's thread ended without a result")))
            }
        }
    };
    let _ = worker.join();
    if let Some(f) = callback {
        let now = (progress.done.load(Ordering::Relaxed), progress.total.load(Ordering::Relaxed));
        if now != shown && now.1 > 0 {
            f.call1(now)?;
        }
    }
    outcome.map_err(py_err)
}

/// Runs (or resumes) a study file into `out`, as `talus study` does, whole or as shard
/// `shard` = (k, n); returns `("whole", summary JSON)` or `("shard", the shard's JSON)`.
/// Ctrl-C stops it after the samples being evaluated (they are kept: resume continues).
#[pyfunction]
#[pyo3(signature = (path, out, samples, seed, threads, resume, force, shard, samples_from, export_salib, figures, progress))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn study<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: PathBuf,
    samples: Option<usize>,
    seed: Option<u64>,
    threads: Option<usize>,
    resume: bool,
    force: bool,
    shard: Option<(usize, usize)>,
    samples_from: Option<PathBuf>,
    export_salib: bool,
    figures: bool,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<StudyReturn<'py>> {
    let shard = shard
        .map(|(index, count)| {
            Shard::new(index, count).map_err(|reason| invalid("study", "shard", format!("({index}, {count})"), &reason))
        })
        .transpose()?;
    let folder = folder("study", &out, &path, resume, force)?;
    let samples = talus::studies::Samples::asked("study", samples, samples_from).map_err(py_err)?;
    let study = py.detach(|| Study::from_file(&path, &Overrides { samples, seed })).map_err(py_err)?;
    let counter = Arc::new(Counter::default());
    let cancel = Cancel::new();
    let options = jobs::study::StudyOptions {
        threads,
        shard,
        export_salib,
        figures,
        progress: Some(counter.clone()),
        cancel: Some(cancel.clone()),
    };
    let (header, design) = (study.header(), study.design.clone());
    let outcome = run_watched(py, &cancel, &counter, progress.as_ref(), move || {
        jobs::study::study(&study, &path, &folder, &options)
    })?;
    Ok(match outcome {
        jobs::study::StudyOutcome::Whole(run) => (
            "whole".into(),
            serde_json::to_string(&run.summary).expect("a summary serialises"),
            sample_columns(py, header, &design, &run.rows),
            method_tables(&run.summary.analysis),
        ),
        jobs::study::StudyOutcome::Shard(run) => (
            "shard".into(),
            serde_json::to_string(&run.summary).expect("a summary serialises"),
            sample_columns(py, header, &design, &run.rows),
            Vec::new(),
        ),
    })
}

/// What `study` returns: whole or shard, the summary's JSON, the rows by column, and the
/// method's tables (none for a shard).
pub(crate) type StudyReturn<'py> = (String, String, SampleColumns<'py>, Vec<MethodTable>);

/// One of a study method's tables: file name, header, rows of text cells.
pub(crate) type MethodTable = (String, Vec<String>, Vec<Vec<String>>);

/// A study's rows as samples.csv holds them, by column: the column names, then index, status,
/// message, and the perturbations and outputs as one row-major array (a row per sample).
pub(crate) type SampleColumns<'py> = (Vec<String>, Vec<usize>, Vec<String>, Vec<String>, Bound<'py, PyArray1<f64>>);

pub(crate) fn sample_columns<'py>(
    py: Python<'py>,
    header: Vec<String>,
    design: &talus::studies::design::Design,
    rows: &[talus::studies::analysis::SampleRow],
) -> SampleColumns<'py> {
    let mut values = Vec::with_capacity(rows.len() * header.len().saturating_sub(3));
    for r in rows {
        values.extend(design.point(r.index));
        values.extend(&r.outputs);
    }
    (
        header,
        rows.iter().map(|r| r.index).collect(),
        rows.iter().map(|r| r.status.name().to_string()).collect(),
        rows.iter().map(|r| r.message.clone()).collect(),
        PyArray1::from_vec(py, values),
    )
}

/// The method's tables (oat.csv, monte_carlo.csv…) as the study writes them: name, header, rows.
pub(crate) fn method_tables(analysis: &talus::studies::analysis::Analysis) -> Vec<MethodTable> {
    talus::formats::study::tables(analysis)
        .into_iter()
        .map(|(name, header, rows)| (name.to_string(), header.into_iter().map(String::from).collect(), rows))
        .collect()
}

/// Merges the folders of every shard of one study into `out`, as `talus study merge` does;
/// returns the whole study's summary JSON.
#[pyfunction]
#[pyo3(signature = (shards, out, threads, force, figures))]
pub(crate) fn merge_shards<'py>(
    py: Python<'py>,
    shards: Vec<PathBuf>,
    out: PathBuf,
    threads: Option<usize>,
    force: bool,
    figures: bool,
) -> PyResult<(String, SampleColumns<'py>, Vec<MethodTable>)> {
    let main = shards.first().cloned().unwrap_or_default();
    let folder = folder("merge_shards", &out, &main, false, force)?;
    let (study, merged) = py.detach(|| jobs::study::merge(&shards, &folder, threads, figures)).map_err(py_err)?;
    Ok((
        serde_json::to_string(&merged.summary).expect("a summary serialises"),
        sample_columns(py, study.header(), &study.design, &merged.rows),
        method_tables(&merged.summary.analysis),
    ))
}

/// What an identification hands Python: identify.json's text (`record`), the report as
/// printed (`report`), the atlas at the last point, where it was written (`atlas_path`, None
/// from a fit that did not converge) and copied (`copy`).
#[pyclass(frozen, get_all, module = "talus._talus", name = "Identified")]
pub(crate) struct Identified {
    record: String,
    report: String,
    atlas: PyAtlas,
    atlas_path: Option<PathBuf>,
    copy: Option<PathBuf>,
}

/// Identifies attachment geometry as `talus identify` does, into `out` (see [`Identified`]).
#[pyfunction]
#[pyo3(signature = (path, out, force))]
pub(crate) fn identify(py: Python<'_>, path: PathBuf, out: PathBuf, force: bool) -> PyResult<Identified> {
    let folder = folder("identify", &out, &path, false, force)?;
    let outcome = py
        .detach(|| {
            let id = talus::identify::Identification::from_file(&path)?;
            jobs::identify::identify(&id, &path, &folder)
        })
        .map_err(py_err)?;
    let source = outcome.atlas_path.clone().unwrap_or_else(|| outcome.record.clone());
    Ok(Identified {
        record: serde_json::to_string(&outcome.report).expect("a report serialises"),
        report: outcome.report(),
        atlas: PyAtlas { atlas: outcome.atlas, source },
        atlas_path: outcome.atlas_path,
        copy: outcome.copy,
    })
}

/// Promotes an identification's atlas from `folder` to `to`, as `talus promote` does.
#[pyfunction]
#[pyo3(signature = (folder, to, force))]
pub(crate) fn promote(py: Python<'_>, folder: PathBuf, to: PathBuf, force: bool) -> PyResult<PathBuf> {
    py.detach(|| jobs::promote::promote(&folder, &to, force)).map(|p| p.to).map_err(py_err)
}

/// What a trade-off hands Python: tradeoff.json's points (`points`, JSON text), the chosen
/// point's index (`chosen`) and each weight's atlas file (`atlases`).
#[pyclass(frozen, get_all, module = "talus._talus", name = "TradeoffOutput")]
pub(crate) struct TradeoffOutput {
    points: String,
    chosen: Option<usize>,
    atlases: Vec<PathBuf>,
}

/// The trade-off of an identification's anatomy weights into `out`, as `talus tradeoff` does
/// (see [`TradeoffOutput`]).
#[pyfunction]
#[pyo3(signature = (path, weights, references, out, figures, force))]
pub(crate) fn tradeoff(
    py: Python<'_>,
    path: PathBuf,
    weights: Vec<f64>,
    references: Vec<PathBuf>,
    out: PathBuf,
    figures: bool,
    force: bool,
) -> PyResult<TradeoffOutput> {
    let folder = folder("tradeoff", &out, &path, false, force)?;
    let outcome = py
        .detach(|| {
            let id = talus::identify::Identification::from_file(&path)?;
            jobs::tradeoff::tradeoff(&id, &path, &weights, &references, &folder, figures)
        })
        .map_err(py_err)?;
    Ok(TradeoffOutput {
        points: serde_json::to_string(&outcome.points).expect("trade-off points serialise"),
        chosen: outcome.chosen,
        atlases: outcome.atlases,
    })
}

/// What a batch hands Python: batch.csv's header and rows (text, as the CSV has them), the
/// failed subjects and the partial ones.
#[pyclass(frozen, get_all, module = "talus._talus", name = "BatchOutput")]
pub(crate) struct BatchOutput {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
    failed: Vec<String>,
    partial: Vec<String>,
}

/// Calibrates (and sweeps, per `experiment`) every atlas of a folder or glob into `out`, as
/// `talus batch` does (see [`BatchOutput`]).
#[pyfunction]
#[pyo3(signature = (atlases, experiment, out, force, progress))]
pub(crate) fn batch(
    py: Python<'_>,
    atlases: PathBuf,
    experiment: Option<PathBuf>,
    out: PathBuf,
    force: bool,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<BatchOutput> {
    let folder = folder("batch", &out, &atlases, false, force)?;
    let experiment = py.detach(|| experiment.as_deref().map(Experiment::from_file).transpose()).map_err(py_err)?;
    let counter = Arc::new(Counter::default());
    let cancel = Cancel::new();
    let options = jobs::batch::BatchOptions { progress: Some(counter.clone()), cancel: Some(cancel.clone()) };
    let outcome = run_watched(py, &cancel, &counter, progress.as_ref(), move || {
        jobs::batch::batch(&atlases, experiment.as_ref(), &folder, &options)
    })?;
    let (failed, partial) = (outcome.failed(), outcome.partial());
    let (header, rows) = outcome.table;
    Ok(BatchOutput { header, rows, failed, partial })
}

/// Exports a fitted.json (or every fitted model of a run's folder) as OpenSim models, as
/// `talus export-osim` does; returns (source, planar model, 3D model) per export.
#[pyfunction]
#[pyo3(signature = (source, out))]
pub(crate) fn export_osim(
    py: Python<'_>,
    source: PathBuf,
    out: Option<PathBuf>,
) -> PyResult<Vec<(PathBuf, PathBuf, PathBuf)>> {
    let exported = py.detach(|| jobs::osim::export_osim(&source, out.as_deref())).map_err(py_err)?;
    Ok(exported.into_iter().map(|e| (e.source, e.planar, e.spatial)).collect())
}

/// What an import hands Python: the atlas, the law its elements carry (if one) and the
/// reader's notes.
#[pyclass(frozen, get_all, module = "talus._talus", name = "ImportOutput")]
pub(crate) struct ImportOutput {
    atlas: PyAtlas,
    law: Option<String>,
    notes: Vec<String>,
}

/// Reads an atlas from an OpenSim model and writes it to `out`, as `talus import-osim` does
/// (see [`ImportOutput`]).
#[pyfunction]
#[pyo3(signature = (model, out, ligaments, tfs_bodies, tcs_bodies, stiffness, side))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn import_osim(
    py: Python<'_>,
    model: PathBuf,
    out: PathBuf,
    ligaments: Option<Vec<String>>,
    tfs_bodies: Vec<String>,
    tcs_bodies: Vec<String>,
    stiffness: Option<[f64; 2]>,
    side: String,
) -> PyResult<ImportOutput> {
    let options = talus::geometry::osim::ImportOptions { ligaments, tfs_bodies, tcs_bodies, stiffness, side };
    let imported = py.detach(|| jobs::osim::import_osim(&model, &out, &options)).map_err(py_err)?;
    Ok(ImportOutput {
        atlas: PyAtlas { atlas: imported.atlas, source: out },
        law: imported.law.map(String::from),
        notes: imported.notes,
    })
}

/// Redraws the figures and report.md of a run's folder, with `measured` beside the model, as
/// `talus plot` does; returns (path without extension, paper figure, caption) per figure.
#[pyfunction]
#[pyo3(signature = (results, measured, simulation))]
pub(crate) fn plot(
    py: Python<'_>,
    results: PathBuf,
    measured: Option<PathBuf>,
    simulation: Option<String>,
) -> PyResult<Vec<(String, String, String)>> {
    let figures =
        py.detach(|| jobs::plot::plot(&results, measured.as_deref(), simulation.as_deref())).map_err(py_err)?;
    Ok(figures.into_iter().map(|f| (f.path.display().to_string(), f.figure.paper, f.figure.caption)).collect())
}

/// Certifies the least-squares solver (`nist` or `mgh`), as `talus selftest` does; returns what it
/// prints (the table) and the runs that missed their thresholds.
#[pyfunction]
#[pyo3(signature = (suite, dir))]
pub(crate) fn selftest(py: Python<'_>, suite: &str, dir: Option<PathBuf>) -> PyResult<(String, Vec<String>)> {
    match suite {
        "nist" => {
            let outcome = py.detach(|| jobs::selftest::nist(dir.as_deref())).map_err(py_err)?;
            Ok((outcome.report(), outcome.failed()))
        }
        "mgh" => {
            let outcome = py.detach(jobs::selftest::mgh).map_err(py_err)?;
            Ok((outcome.report(), outcome.failed()))
        }
        other => Err(invalid("selftest", "suite", format!("{other:?}"), "must be one of nist, mgh")),
    }
}
