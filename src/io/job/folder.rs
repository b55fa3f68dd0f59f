//! Taking a folder for a job: which of its files talus wrote (recorded in its manifest or
//! journaled), which it may replace, and the refusals that name every other file.

use std::path::{Path, PathBuf};

use super::manifest::portable;
use super::{canonical, folder, read_journal, FileHash, JobSpec, Manifest, Reuse, JOURNAL, MANIFEST, NAMED};
use crate::error::{Action, Error, Result};

/// Every entry of the folder that is not a folder, relative to it, the manifest and journal left out;
/// temporary files of interrupted atomic writes are removed on the way.
pub(super) fn entries(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut found = Vec::new();
    walk(dir, Path::new(""), &mut found)?;
    found.retain(|p| p != Path::new(MANIFEST) && p != Path::new(JOURNAL));
    found.sort();
    Ok(found)
}

fn walk(root: &Path, rel: &Path, found: &mut Vec<PathBuf>) -> Result<()> {
    let dir = root.join(rel);
    let listing = std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, "cannot list folder", e))?;
    for entry in listing {
        let entry = entry.map_err(|e| Error::io(&dir, "cannot list folder", e))?;
        let path = rel.join(entry.file_name());
        let kind = entry.file_type().map_err(|e| Error::io(root.join(&path), "cannot inspect", e))?;
        if kind.is_dir() {
            walk(root, &path, found)?;
        } else if kind.is_file() && is_temporary(&entry.file_name().to_string_lossy()) {
            let _ = std::fs::remove_file(root.join(&path));
        } else {
            found.push(path);
        }
    }
    Ok(())
}

/// The temporary sibling that [`write_atomic`] writes first (`.NAME.tmpPID`).
pub(super) fn is_temporary(name: &str) -> bool {
    name.starts_with('.')
        && name.rsplit_once(".tmp").is_some_and(|(_, pid)| {
            pid.split('.').next().is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
        })
}

/// Takes a folder that holds the manifest `m` of a previous job for `spec`, as `reuse` allows:
/// checks it and removes the previous job's files (the files a resume keeps, returned).
#[allow(clippy::too_many_arguments)]
pub(super) fn take(
    dir: &Path,
    m: &Manifest,
    entries: &[PathBuf],
    spec: &JobSpec,
    main_input: &str,
    reuse: Reuse,
    inputs: &[FileHash],
) -> Result<Vec<String>> {
    let owned = owned(dir, m);
    let others: Vec<&PathBuf> = entries.iter().filter(|p| !owned.contains(&portable(p))).collect();
    let same = m.job == spec.kind && m.main_input == main_input;
    match reuse {
        Reuse::Force => {
            if !others.is_empty() {
                return Err(unrecorded(dir, &others, Some(m)));
            }
            refuse_edited(dir, m)?;
            remove(dir, entries)?;
            Ok(Vec::new())
        }
        _ if !same => Err(folder(
            dir,
            format!("holds the results of `talus {}` ({MANIFEST})", m.command.join(" ")),
            &[Action::Elsewhere, Action::Force],
        )),
        _ if !others.is_empty() => Err(unrecorded(dir, &others, Some(m))),
        Reuse::Resume => {
            check_inputs(dir, m, spec, inputs)?;
            // What the run recorded must be as it recorded it (a killed run's rows are vouched
            // for by the job itself, as it resumes).
            if m.recorded {
                m.verify(dir, &[])?;
            }
            Ok(entries.iter().map(|p| portable(p)).collect())
        }
        Reuse::Replace if !m.finished && spec.resumable => Err(folder(
            dir,
            format!("holds an interrupted run of `talus {}`", m.command.join(" ")),
            &[Action::Resume, Action::Force],
        )),
        Reuse::Replace => {
            refuse_edited(dir, m)?;
            remove(dir, entries)?;
            Ok(Vec::new())
        }
    }
}

/// Refuses to remove a file the previous job recorded that changed since (a table the user
/// edited): its SHA-256 is not the manifest's, so it is no longer what talus wrote.
pub(super) fn refuse_edited(dir: &Path, m: &Manifest) -> Result<()> {
    let base = canonical(dir)?;
    let edited: Vec<&str> = m
        .outputs
        .iter()
        .filter(|o| FileHash::of(&dir.join(&o.path), &base).is_ok_and(|now| now.sha256 != o.sha256))
        .map(|o| o.path.as_str())
        .collect();
    if edited.is_empty() {
        return Ok(());
    }
    let mut names: Vec<String> = edited.iter().take(NAMED).map(|p| p.to_string()).collect();
    if edited.len() > NAMED {
        names.push(format!("and {} more", edited.len() - NAMED));
    }
    Err(folder(
        dir,
        format!(
            "holds files that changed since `talus {}` wrote them (SHA-256 in {MANIFEST}), which talus never removes: {}",
            m.command.join(" "),
            names.join(", ")
        ),
        &[Action::Move, Action::Elsewhere],
    ))
}

/// The files a previous job owns: those its manifest recorded, and those its journal named if
/// it was killed.
pub(super) fn owned(dir: &Path, m: &Manifest) -> std::collections::BTreeSet<String> {
    let mut owned: std::collections::BTreeSet<String> = m.outputs.iter().map(|o| o.path.clone()).collect();
    owned.extend(read_journal(dir));
    owned
}

/// The refusal of a folder that holds files no talus job wrote, naming the first few.
pub(super) fn unrecorded<P: AsRef<Path>>(dir: &Path, others: &[P], m: Option<&Manifest>) -> Error {
    let mut names: Vec<String> = others.iter().take(NAMED).map(|p| p.as_ref().display().to_string()).collect();
    if others.len() > NAMED {
        names.push(format!("and {} more", others.len() - NAMED));
    }
    let whose =
        m.map_or(String::from("no talus job wrote"), |m| format!("`talus {}` did not write", m.command.join(" ")));
    folder(
        dir,
        format!("holds files that {whose}, which talus never removes: {}", names.join(", ")),
        &[Action::Move, Action::Elsewhere],
    )
}

/// A resume refuses an input that changed since the run started, or one it did not read.
pub(super) fn check_inputs(dir: &Path, m: &Manifest, spec: &JobSpec, inputs: &[FileHash]) -> Result<()> {
    for (now, path) in inputs.iter().zip(&spec.inputs) {
        match m.inputs.iter().find(|i| i.path == now.path) {
            Some(then) if then.sha256 == now.sha256 => {}
            Some(_) => {
                return Err(folder(
                    path,
                    format!("changed since the run in {} started (SHA-256 in its {MANIFEST})", dir.display()),
                    &[Action::Restart],
                ))
            }
            None => {
                return Err(folder(
                    path,
                    format!("was not an input of the run in {} ({MANIFEST})", dir.display()),
                    &[Action::Restart],
                ))
            }
        }
    }
    Ok(())
}

/// Refuses to force a folder that must never be replaced: `/`, the home folder, one holding
/// the current folder, or one holding a `.git`.
pub(super) fn guard(dir: &Path, canonical: &Path) -> Result<()> {
    let home = std::env::var_os("HOME").and_then(|h| std::fs::canonicalize(h).ok());
    let current = std::env::current_dir().ok().and_then(|c| std::fs::canonicalize(c).ok());
    let why = if canonical.parent().is_none() {
        "is the root folder"
    } else if home.as_deref() == Some(canonical) {
        "is the home folder"
    } else if current.is_some_and(|c| c.starts_with(canonical)) {
        "holds the current folder"
    } else if dir.join(".git").exists() {
        "holds a .git repository"
    } else {
        return Ok(());
    };
    Err(folder(dir, format!("{why}, which talus never replaces"), &[Action::Elsewhere]))
}

/// Removes the files `entries` (relative to `dir`), then each folder they leave empty.
pub(super) fn remove(dir: &Path, entries: &[PathBuf]) -> Result<()> {
    for rel in entries {
        let path = dir.join(rel);
        std::fs::remove_file(&path).map_err(|e| Error::io(&path, "cannot remove", e))?;
        for parent in rel.ancestors().skip(1).filter(|p| !p.as_os_str().is_empty()) {
            let at = dir.join(parent);
            if std::fs::remove_dir(&at).is_err() {
                break; // not empty (or already gone)
            }
        }
    }
    Ok(())
}
