//! `talus promote`: the one job that writes an identified atlas outside its folder. It copies
//! only what the identification's manifest vouches for, and replaces only an atlas it wrote.

use std::path::{Path, PathBuf};

use crate::error::{Action, Error, Result};
use crate::geometry::atlas::{Atlas, Meta, Promoted};
use crate::io::job::{FileHash, Manifest, MANIFEST};
use crate::io::write_atomic;

/// What a promotion wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Promotion {
    /// The identified atlas it copied (in the identification's folder).
    pub from: PathBuf,
    /// The atlas file it wrote.
    pub to: PathBuf,
    /// SHA-256 of the bytes it wrote.
    pub sha256: String,
    /// What `to` held before, if anything: the identification an earlier promotion recorded,
    /// or what `force` replaced.
    pub replaced: Option<String>,
}

impl Promotion {
    /// The one line the CLI prints.
    pub fn report(&self) -> String {
        let replaced = self.replaced.as_ref().map_or(String::new(), |r| format!("; it replaced {r}"));
        format!(
            "promoted {} to {} (SHA-256 {}, recorded in its [meta.promoted]){replaced}\n",
            self.from.display(),
            self.to.display(),
            self.sha256
        )
    }
}

/// Promotes the atlas the identification in `folder` wrote to `to`, named after `to`'s stem and
/// recording where it came from ([`Promoted`]). The folder must be a finished identification
/// whose files and inputs are as its manifest recorded them, from a converged fit. `to` may not
/// be one of the identification's own files or inputs; an existing `to` is replaced only if an
/// earlier promotion wrote it, unless `force` (a file of a job's folder, an experiment, a pinned
/// bundled atlas, a name that differs from an existing one only in case).
pub fn promote(folder: &Path, to: &Path, force: bool) -> Result<Promotion> {
    let manifest = verified_identification(folder)?;
    let record = folder.join("identify.json");
    let text = crate::io::read_text(&record, "identify.json")?;
    let report: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::Parse {
        path: record.clone(),
        format: "identify.json",
        message: e.to_string(),
    })?;
    let converged = report.pointer("/termination/converged").and_then(|c| c.as_bool()) == Some(true);
    let file = match report.get("atlas_file").and_then(|f| f.as_str()) {
        Some(file) if converged => file,
        _ => {
            let why = report.pointer("/termination/text").and_then(|t| t.as_str()).unwrap_or("no termination recorded");
            return Err(Error::invalid(
                &record,
                "identify",
                "atlas_file",
                "null".into(),
                &format!("the identification did not converge ({why}): there is no identified atlas to promote"),
            ));
        }
    };
    let from = folder.join(file);
    let inputs: Vec<PathBuf> = manifest.inputs.iter().map(|f| folder.join(&f.path)).collect();
    let outputs: Vec<PathBuf> =
        manifest.outputs.iter().map(|f| folder.join(&f.path)).chain([folder.join(MANIFEST)]).collect();
    for (own, what) in [(&inputs, "an input"), (&outputs, "a file")] {
        if crate::io::input_at(to, own).is_some() {
            let reason = format!("is {what} of the identification in {}: promote never replaces it", folder.display());
            return Err(refusal(to, reason, false));
        }
    }
    let replaced = check_target(to, force)?;
    let mut atlas = Atlas::from_file(&from)?;
    if let Some(stem) = to.file_stem() {
        atlas.meta.name = stem.to_string_lossy().into_owned();
    }
    atlas.meta.promoted = Some(Promoted {
        from: folder.display().to_string(),
        identify_sha256: crate::io::sha256_hex(text.as_bytes()),
        atlas_sha256: FileHash::of(&from, folder)?.sha256,
    });
    atlas.validate(to)?;
    let bytes = atlas.to_toml_string();
    write_atomic(to, bytes.as_bytes())?;
    Ok(Promotion { from, to: to.to_path_buf(), sha256: crate::io::sha256_hex(bytes.as_bytes()), replaced })
}

/// The manifest of `folder` if it is a finished identification whose every recorded output and
/// input is as it was: the atlas promote copies is then the one this identification wrote.
fn verified_identification(folder: &Path) -> Result<Manifest> {
    let m = Manifest::read(folder)?;
    let path = folder.join(MANIFEST);
    if m.job != "identify" {
        return Err(Error::File {
            path,
            reason: format!(
                "records `talus {}`, not an identification: promote takes an identify folder",
                m.command.join(" ")
            ),
        });
    }
    if !m.finished || !m.recorded {
        return Err(Error::File {
            path,
            reason: format!("records `talus {}` as interrupted: rerun it to the end", m.command.join(" ")),
        });
    }
    m.verify(folder, &[])?;
    for input in &m.inputs {
        let at = folder.join(&input.path);
        let now = FileHash::of(&at, folder).ok();
        if now.as_ref().map(|n| &n.sha256) != Some(&input.sha256) {
            let state = if now.is_some() { "changed" } else { "is missing" };
            return Err(Error::File {
                path: at,
                reason: format!(
                    "{state} since `talus {}` read it (SHA-256 in {}): the identified atlas no longer follows from its inputs; rerun the identification",
                    m.command.join(" "),
                    path.display()
                ),
            });
        }
    }
    Ok(m)
}

/// Whether `to` may be written: a new file, or an atlas an earlier promotion wrote (returned as
/// what it replaces); anything else only with `force`.
fn check_target(to: &Path, force: bool) -> Result<Option<String>> {
    // What `to` is, and why only `force` may replace it.
    let unless_forced = |what: &str, why: &str| match force {
        true => Ok(Some(format!("a file that is {what} (forced)"))),
        false => Err(refusal(to, format!("is {what}{why}"), true)),
    };
    let name = to.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    if let Some(other) = case_variant(to.parent().unwrap_or(Path::new("")), &name).filter(|_| !force) {
        let reason = format!("differs only in case from {}, the same file where names ignore case", other.display());
        return Err(refusal(to, reason, true));
    }
    if let Some(job) = job_folder_of(to) {
        return unless_forced(&format!("in the folder of `talus {job}`"), ", whose files only that job writes");
    }
    if !to.exists() {
        return Ok(None);
    }
    match Atlas::from_file(to) {
        Ok(Atlas { meta: Meta { promoted: Some(p), .. }, .. }) => {
            Ok(Some(format!("the atlas promoted from {}", p.from)))
        }
        Ok(_) => {
            unless_forced("an atlas promote did not write", " (it has no [meta.promoted]): a pinned or hand-made atlas")
        }
        Err(_) => unless_forced("not an atlas", " (it does not read as an atlas TOML)"),
    }
}

/// The job whose folder holds `path` (a folder above it with a manifest), as its command.
fn job_folder_of(path: &Path) -> Option<String> {
    let absolute = std::path::absolute(path).ok()?;
    absolute.ancestors().skip(1).find_map(|dir| {
        dir.join(MANIFEST)
            .is_file()
            .then(|| Manifest::read(dir).map_or_else(|_| dir.display().to_string(), |m| m.command.join(" ")))
    })
}

/// Another entry of `dir` whose name equals `name` but for case.
fn case_variant(dir: &Path, name: &str) -> Option<PathBuf> {
    let lower = name.to_lowercase();
    let listed = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    std::fs::read_dir(listed)
        .ok()?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .find(|n| n != name && n.to_lowercase() == lower)
        .map(|n| dir.join(n))
}

/// A refused target; `force` says whether forcing would write it.
fn refusal(to: &Path, reason: String, force: bool) -> Error {
    let actions: &'static [Action] = if force { &[Action::OtherTarget, Action::Force] } else { &[Action::OtherTarget] };
    Error::Folder { path: to.to_path_buf(), reason, actions }
}
