//! A job folder's manifest: what it says of the job (talus version, command line, the SHA-256
//! of every input) and of every file the job wrote, and how those hashes are checked again.

use std::fs::File;
use std::path::{Component, Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{canonical, folder, MANIFEST};
use crate::error::{Action, Error, Result};
use crate::io::stamp::Layout;

/// The manifest's layout. 2: each output names its layout (`schema`, `schema_version`).
pub const LAYOUT: Layout = Layout { name: "manifest", version: 2 };

/// A file and its SHA-256.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FileHash {
    /// Path relative to the job's folder (inputs may lie outside it: `../..`).
    pub path: String,
    /// SHA-256 of its bytes, lowercase hexadecimal.
    pub sha256: String,
    /// Its length \[bytes\].
    pub bytes: u64,
    /// An output's layout (`sweep`, `fitted`…; the JSON Schema of a JSON file is
    /// `schemas/NAME.schema.json`), where it has one of talus's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schema: Option<String>,
    /// That layout's version.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schema_version: Option<u32>,
}

/// What a job's folder says about the job that wrote it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Layout version of this file.
    pub schema_version: u32,
    /// The talus that ran the job.
    pub talus_version: String,
    /// The kind of job (`run`, `study`, `batch`, `identify`).
    pub job: String,
    /// The job's main input as its folder sees it: what makes a second run the same job.
    pub main_input: String,
    /// The command line, arguments after the program name.
    pub command: Vec<String>,
    /// Every file the job read, with its hash when it started.
    pub inputs: Vec<FileHash>,
    /// Whether the job got to its end (with or without failed items); false while it runs or
    /// if it was interrupted.
    pub finished: bool,
    /// Whether `outputs` lists every file the job wrote: true once it finished or returned an
    /// error, false while it runs or if it was killed (its files are then unknown).
    pub recorded: bool,
    /// Every file the job wrote, with its hash when it finished.
    pub outputs: Vec<FileHash>,
}

impl Manifest {
    /// Checks that every output the manifest recorded in `dir` is there with the size and
    /// SHA-256 it had, except those under the `skipped` prefixes; the error names the file.
    pub(crate) fn verify(&self, dir: &Path, skipped: &[&str]) -> Result<()> {
        let base = canonical(dir)?;
        for out in self.outputs.iter().filter(|o| !skipped.iter().any(|r| o.path.starts_with(r))) {
            let path = dir.join(&out.path);
            let now = FileHash::of(&path, &base).map_err(|_| {
                folder(&path, format!("is missing: `talus {}` wrote it ({MANIFEST})", self.command.join(" ")), &[])
            })?;
            if now.sha256 != out.sha256 {
                return Err(folder(
                    &path,
                    format!(
                        "changed since `talus {}` wrote it ({} bytes then, {} now; SHA-256 in {MANIFEST}): rerun the job",
                        self.command.join(" "),
                        out.bytes,
                        now.bytes
                    ),
                    &[],
                ));
            }
        }
        Ok(())
    }

    /// The manifest of a job's folder; Err if the folder has none or it does not parse.
    pub fn read(dir: &Path) -> Result<Manifest> {
        read_manifest(dir)?.ok_or_else(|| Error::File {
            path: dir.join(MANIFEST),
            reason: "is missing: the folder is not a talus job's".into(),
        })
    }
}

pub(super) fn read_manifest(dir: &Path) -> Result<Option<Manifest>> {
    let path = dir.join(MANIFEST);
    match std::fs::read_to_string(&path) {
        Ok(text) => {
            let m: Manifest = serde_json::from_str(&text)
                .map_err(|e| folder(&path, format!("malformed job manifest JSON: {e}"), &[Action::Elsewhere]))?;
            let stamp =
                crate::io::stamp::Stamp { schema_version: m.schema_version, talus_version: m.talus_version.clone() };
            stamp.check(&path, "manifest", LAYOUT)?;
            Ok(Some(m))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(path, "cannot read", e)),
    }
}

/// The SHA-256 of a file, named relative to the folder `base`.
impl FileHash {
    /// The file at `path` as it is now, named relative to the folder `base` (as a manifest of a
    /// job in `base` names it), or as given where `base` does not exist yet.
    pub fn of(path: &Path, base: &Path) -> Result<FileHash> {
        let (sha256, bytes) = sha256_of_file(path)?;
        let name = match std::fs::canonicalize(base) {
            Ok(base) => relative_or_given(path, &base),
            Err(_) => portable(path),
        };
        Ok(FileHash { path: name, sha256, bytes, schema: None, schema_version: None })
    }
}

/// The SHA-256 (lowercase hexadecimal) and length of a file, read in blocks: a study's
/// samples.csv of a million rows (810 MB) is never held in memory whole.
fn sha256_of_file(path: &Path) -> Result<(String, u64)> {
    use sha2::Digest;
    use std::io::Read;
    let mut file = File::open(path).map_err(|e| Error::io(path, "cannot read", e))?;
    let mut hasher = sha2::Sha256::new();
    let mut block = vec![0u8; 1 << 16];
    let mut length = 0u64;
    loop {
        match file.read(&mut block) {
            Ok(0) => break,
            Ok(n) => {
                hasher.update(&block[..n]);
                length += n as u64;
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(Error::io(path, "cannot read", e)),
        }
    }
    Ok((crate::io::hex(&hasher.finalize()), length))
}

/// `path` relative to the folder `base` (both resolved), or as given if it cannot be resolved (a
/// glob).
pub(super) fn relative_or_given(path: &Path, base: &Path) -> String {
    match std::fs::canonicalize(path) {
        Ok(p) => portable(&relative(base, &p)),
        Err(_) => portable(path),
    }
}

/// The path from the folder `from` to `to`, both absolute and resolved.
fn relative(from: &Path, to: &Path) -> PathBuf {
    let a: Vec<Component> = from.components().collect();
    let b: Vec<Component> = to.components().collect();
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..a.len() {
        out.push("..");
    }
    for c in &b[common..] {
        out.push(c.as_os_str());
    }
    out
}

/// A path with `/` separators, as manifests store it.
pub(super) fn portable(path: &Path) -> String {
    let parts = path
        .components()
        .filter(|c| !matches!(c, Component::RootDir))
        .map(|c| c.as_os_str().to_string_lossy())
        .collect::<Vec<_>>()
        .join("/");
    if path.has_root() {
        format!("/{parts}")
    } else {
        parts
    }
}
