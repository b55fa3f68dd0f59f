//! A sharded study: one shard run on its own, the shards checked against the study as it is
//! now, and merged into what one unsharded run writes.

use std::path::{Path, PathBuf};

use super::file::Study;
use super::row_sums;
use super::run::{evaluate_range, parse_samples, summarise, RunOptions, StudyRun, StudySummary};
use super::shard::{write_shard, Shard, ShardSummary, SHARD_FILE, SHARD_LAYOUT};
use crate::error::{Error, Result};
use crate::io::{csv_line, write_atomic};

/// Runs (or resumes) one shard of a study into `out`: its samples.csv holds only its slice of
/// the samples, shard.json says which; [`merge_shards`] makes the whole study of all shards.
pub(crate) fn run_shard(study: &Study, opts: &RunOptions, shard: Shard) -> Result<StudyRun<ShardSummary>> {
    let range = shard.range(study.design.len());
    let (rows, computed_now) = evaluate_range(study, opts, range, Some(shard))?;
    let summary = write_shard(&opts.out, shard, study.design.len(), &rows)?;
    Ok(StudyRun { summary, rows, computed_now })
}

/// Checks the folders of every shard of a study before a merge: each of this study as it is
/// now (study.json equal), each of 1..N of one split present once. Returns them in order.
pub(crate) fn check_shards(study: &Study, shards: &[PathBuf]) -> Result<Vec<(ShardSummary, PathBuf)>> {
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
/// `check_shards` (which returns `found`) and be complete.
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
