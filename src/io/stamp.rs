//! What every file talus writes says of itself: the talus that wrote it, and the name and
//! version of its layout. A JSON file carries its [`Stamp`]; a CSV file, which pandas and R
//! should read as it is, is described by its folder's manifest.json (a job's folder) or by the
//! sidecar `FILE.csv.json` ([`Sidecar`]).

use std::path::Path;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A file's layout: its name (a JSON file's schema is `schemas/NAME.schema.json`) and version,
/// bumped on any incompatible change of its keys or columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Layout {
    /// The layout's name (`sweep`, `fitted`…).
    pub name: &'static str,
    /// Its version.
    pub version: u32,
}

impl Layout {
    /// The stamp a file of this layout carries, written by this talus.
    pub fn stamp(&self) -> Stamp {
        Stamp { schema_version: self.version, talus_version: TALUS_VERSION.to_string() }
    }
}

/// This talus's version.
pub const TALUS_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The two keys every JSON output starts with.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct Stamp {
    /// Version of this file's layout (0: written before layouts were versioned).
    #[serde(default)]
    pub schema_version: u32,
    /// The talus that wrote the file (empty: unknown).
    #[serde(default)]
    pub talus_version: String,
}

impl Stamp {
    /// Err unless this talus reads the layout version of `path` (`what`: "study summary"…).
    pub fn check(&self, path: &Path, what: &str, layout: Layout) -> Result<()> {
        if self.schema_version > layout.version {
            return Err(Error::Invalid {
                path: path.to_path_buf(),
                entry: what.into(),
                field: "schema_version".into(),
                value: self.schema_version.to_string(),
                reason: format!(
                    "written by talus {} in a newer layout; this talus {TALUS_VERSION} reads versions up to {}",
                    self.talus_version, layout.version
                ),
            });
        }
        Ok(())
    }
}

/// The layout of `FILE.csv.json`.
pub(crate) const SIDECAR: Layout = Layout { name: "sidecar", version: 1 };

/// `FILE.csv.json`: what a CSV written outside a job's folder is (`talus calibrate`,
/// `talus sweep --out`), as manifest.json says it of a job's CSV files.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct Sidecar {
    /// The sidecar's own stamp.
    #[serde(flatten)]
    pub stamp: Stamp,
    /// The CSV file, beside this one.
    pub path: String,
    /// The table's layout (`sweep`, `fits`, `targets`).
    pub schema: String,
    /// The table's layout version.
    pub table_version: u32,
    /// SHA-256 of the CSV's bytes, lowercase hexadecimal.
    pub sha256: String,
}

impl Sidecar {
    /// Writes `csv` to `path` (atomically) and its sidecar `path.json` beside it.
    pub fn write(path: &Path, csv: &[u8], layout: Layout) -> Result<()> {
        crate::io::write_atomic(path, csv)?;
        let sidecar = Sidecar {
            stamp: SIDECAR.stamp(),
            path: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            schema: layout.name.to_string(),
            table_version: layout.version,
            sha256: crate::io::sha256_hex(csv),
        };
        crate::io::write_json(&Sidecar::path_of(path), &sidecar)
    }

    /// The sidecar's path: `FILE.csv.json` for `FILE.csv`.
    pub(crate) fn path_of(csv: &Path) -> std::path::PathBuf {
        let mut name = csv.as_os_str().to_os_string();
        name.push(".json");
        name.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_of_a_newer_layout_is_refused_naming_its_version() {
        let layout = Layout { name: "summary", version: 2 };
        let older = Stamp { schema_version: 0, talus_version: String::new() };
        assert!(older.check(Path::new("s.json"), "summary", layout).is_ok());
        assert!(layout.stamp().check(Path::new("s.json"), "summary", layout).is_ok());
        let newer = Stamp { schema_version: 3, talus_version: "9.0.0".into() };
        let e = newer.check(Path::new("s.json"), "summary", layout).unwrap_err().to_string();
        for part in ["s.json", "schema_version", "3", "talus 9.0.0", "up to 2"] {
            assert!(e.contains(part), "{part}: {e}");
        }
    }

    #[test]
    fn a_sidecar_names_its_table_and_its_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("sweep.csv");
        Sidecar::write(&csv, b"a,b\n1,2\n", Layout { name: "sweep", version: 1 }).unwrap();
        let side: Sidecar =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("sweep.csv.json")).unwrap()).unwrap();
        assert_eq!((side.path.as_str(), side.schema.as_str(), side.table_version), ("sweep.csv", "sweep", 1));
        assert_eq!(side.sha256, crate::io::sha256_hex(b"a,b\n1,2\n"));
        assert_eq!(side.stamp, SIDECAR.stamp());
    }
}
