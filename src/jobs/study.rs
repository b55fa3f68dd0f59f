//! `talus study`: a study run whole, or one shard of it, into its folder; and the merge of a
//! study's shards into the files one whole run writes.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::Folder;
use crate::error::{Error, Result};
use crate::formats::study::{write_salib, write_study};
use crate::io::job::{Manifest, Reuse};
use crate::io::progress::{Cancel, Progress};
use crate::report::draw_study;
use crate::studies::design::Method;
use crate::studies::{
    check_shards, merge_shards, run_shard, run_study, Overrides, RunOptions, Samples, Shard, ShardSummary, Study,
    StudyRecord, StudyRun, StudySummary, SHARD_FILE,
};

/// How to run a study.
#[derive(Clone, Debug, Default)]
pub struct StudyOptions {
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Compute only this shard of the samples; [`merge`] joins the shards.
    pub shard: Option<Shard>,
    /// Also write `salib/`: SALib's problem, design and outputs (Morris and Sobol, whole studies).
    pub export_salib: bool,
    /// Draw the figures of a whole study (most of a small study's time; off by default).
    pub figures: bool,
    /// Told of the samples as they finish.
    pub progress: Option<Arc<dyn Progress>>,
    /// Raised to stop the study after the samples in flight, leaving a resumable folder.
    pub cancel: Option<Cancel>,
}

/// What a study computed: the whole study's summary, or one shard's.
#[derive(Debug)]
pub enum StudyOutcome {
    /// A whole study, analysed.
    Whole(Box<StudyRun<StudySummary>>),
    /// One shard: its samples only, to be merged.
    Shard(StudyRun<ShardSummary>),
}

impl StudyOutcome {
    /// What a study's run says of itself: a whole study's analysis, or a shard's samples and
    /// how to join the shards (`seconds`: the caller's whole time).
    pub fn report(&self, study: &Study, out: &Path, seconds: f64) -> String {
        match self {
            StudyOutcome::Whole(run) => format!(
                "{}wrote {}\n",
                crate::report::text::study_report(&run.summary, study.design.method, run.computed_now, seconds),
                out.display()
            ),
            StudyOutcome::Shard(StudyRun { summary: s, computed_now, .. }) => {
                let (k, n) = (s.shard.index, s.shard.count);
                format!(
                    "study {} shard {k}/{n}: samples {}..{} of {}, {} failed, {} partial, {} refused; {} computed now in {seconds:.2} s\n\
                     wrote {}; join the {n} shards with `talus study merge DIR_1 … DIR_{n} --out DIR`\n",
                    study.file.name,
                    s.first,
                    s.end,
                    s.total,
                    s.failed,
                    s.partial,
                    s.refused,
                    computed_now,
                    out.display()
                )
            }
        }
    }
}

/// Runs `study` (read from `main`) into `folder`, whole or as `options.shard`; a resumed
/// folder keeps the samples it holds.
pub fn study(study: &Study, main: &Path, folder: &Folder, options: &StudyOptions) -> Result<StudyOutcome> {
    if options.export_salib {
        if options.shard.is_some() {
            return Err(Error::argument(
                "study",
                "export_salib",
                true,
                "SALib's files are written by the merge of the shards' whole study, not by one shard",
            ));
        }
        if !matches!(study.design.method, Method::Morris | Method::Sobol) {
            return Err(Error::argument(
                "study",
                "export_salib",
                true,
                format!("SALib analyses Morris and Sobol designs; this study is {}", study.design.method.name()),
            ));
        }
    }
    let run = RunOptions {
        out: folder.out.clone(),
        threads: options.threads,
        resume: folder.reuse == Reuse::Resume,
        progress: options.progress.clone(),
        cancel: options.cancel.clone(),
    };
    run.validate()?;
    let job = folder.open("study", main, study.inputs())?;
    let outcome = match options.shard {
        Some(shard) => StudyOutcome::Shard(run_shard(study, &run, shard)?),
        None => {
            let ran = run_study(study, &run)?;
            write_study(&folder.out, &ran.summary)?;
            if options.figures {
                draw_study(&folder.out, &ran.summary)?;
            }
            if options.export_salib {
                write_salib(&folder.out, study, &ran.rows)?;
            }
            StudyOutcome::Whole(Box::new(ran))
        }
    };
    job.finish()?;
    Ok(outcome)
}

/// Merges the folders of every shard of one study into `folder`, as one whole run writes it
/// (byte for byte). The study is found where the first shard's manifest saw it; every shard
/// must have finished, with the inputs as they are now; `figures` draws the study's figures.
/// Returns the study and its summary.
pub fn merge(
    shards: &[PathBuf],
    folder: &Folder,
    threads: Option<usize>,
    figures: bool,
) -> Result<(Study, StudyRun<StudySummary>)> {
    let Some(first) = shards.first() else {
        return Err(Error::argument("study merge", "shards", "none", "name the folders of every shard"));
    };
    // A shard folder as the output would lose its samples to the merge's own job.
    if let Some(shard) = crate::io::input_at(&folder.out, shards) {
        return Err(Error::Folder {
            path: folder.out.clone(),
            reason: format!("is one of the shards ({})", shard.display()),
            actions: &[crate::error::Action::Elsewhere],
        });
    }
    let manifests = shards.iter().map(|d| finished_shard(d)).collect::<Result<Vec<Manifest>>>()?;
    let study = recorded_study(first, &manifests[0])?;
    let now = study
        .inputs()
        .iter()
        .map(|p| Ok(crate::io::sha256_hex(&crate::io::read_bytes(p, "input")?)))
        .collect::<Result<Vec<String>>>()?;
    for (dir, m) in shards.iter().zip(&manifests) {
        if let Some(changed) = m.inputs.iter().find(|i| !now.contains(&i.sha256)) {
            return Err(Error::File {
                path: dir.clone(),
                reason: format!("its input {} has changed since the shard ran: rerun that shard", changed.path),
            });
        }
    }
    let found = check_shards(&study, shards)?;
    // The shards' files are inputs too: hashed in the manifest, and never inside the merged folder.
    let mut inputs = study.inputs();
    inputs.extend(shards.iter().flat_map(|d| [d.join("samples.csv"), d.join(SHARD_FILE)]));
    let job = folder.open("study", &study.path, inputs)?;
    let merged = merge_shards(&study, &found, &folder.out, threads)?;
    write_study(&folder.out, &merged.summary)?;
    if figures {
        draw_study(&folder.out, &merged.summary)?;
    }
    job.finish()?;
    Ok((study, merged))
}

/// The manifest of a shard's folder, which must be a finished study's whose files are all as it
/// recorded them (size and SHA-256).
fn finished_shard(dir: &Path) -> Result<Manifest> {
    let m = Manifest::read(dir)?;
    if m.job != "study" || !m.finished {
        return Err(Error::Folder {
            path: dir.to_path_buf(),
            reason: if m.job != "study" {
                format!("is a `{}` job's folder; merge takes finished study shards", m.job)
            } else {
                "is a shard that did not finish; merge takes finished study shards".into()
            },
            actions: &[crate::error::Action::Resume],
        });
    }
    // Shards travel between machines and file systems: every file must be as the shard wrote it.
    m.verify(dir, &[])?;
    Ok(m)
}

/// The study a shard ran: its file and, if it ran a given design, that file, where the shard's
/// manifest saw them, with the samples and seed it recorded.
fn recorded_study(first: &Path, manifest: &Manifest) -> Result<Study> {
    let record_path = first.join("study.json");
    let recorded = crate::io::read_text(&record_path, "study JSON")?;
    let StudyRecord { design, .. } = serde_json::from_str(&recorded).map_err(|e| Error::Parse {
        path: record_path.clone(),
        format: "study JSON",
        message: e.to_string(),
    })?;
    let path = first.join(&manifest.main_input);
    let samples = match &design.given {
        Some(g) => Samples::Given(
            manifest.inputs.iter().find(|i| i.sha256 == g.sha256).map(|i| first.join(&i.path)).ok_or_else(|| {
                Error::File { path: first.to_path_buf(), reason: "its design file is not among its inputs".into() }
            })?,
        ),
        None => Samples::Count(design.samples),
    };
    Study::from_file(&path, &Overrides { samples, seed: Some(design.seed) })
}

/// What `talus study merge` prints: the merged study's report (`seconds`: the caller's whole
/// time), then how many shards went into `out`.
pub fn merge_report(study: &Study, merged: &StudyRun<StudySummary>, shards: usize, out: &Path, seconds: f64) -> String {
    format!(
        "{}merged {shards} shards into {}\n",
        crate::report::text::study_report(&merged.summary, study.design.method, merged.summary.samples, seconds),
        out.display()
    )
}
