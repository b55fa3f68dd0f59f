//! `talus export-osim` and `talus import-osim`: fitted models to OpenSim models, and an atlas
//! from an OpenSim model.

use std::path::{Path, PathBuf};

use super::refuse_input_as_output;
use crate::calibration::fitted::FittedModel;
use crate::error::{Error, Result};
use crate::formats::write_osim;
use crate::geometry::osim::{import_atlas, ImportOptions, ImportedAtlas};
use crate::io::job::FileHash;
use crate::io::write_atomic;

/// One exported model: the planar .osim and the 3D one beside it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exported {
    /// The fitted.json read.
    pub source: PathBuf,
    /// The planar model.
    pub planar: PathBuf,
    /// The 3D model (`PLANAR_3d.osim`).
    pub spatial: PathBuf,
}

/// Exports the fitted.json at `source` to `out` (default: `source` with .osim) and the 3D
/// model beside it; or, for a results folder of `talus run`, each of its fitted.json and
/// SIM_fitted.json into the folder `out` (which it then needs).
pub fn export_osim(source: &Path, out: Option<&Path>) -> Result<Vec<Exported>> {
    if source.is_dir() {
        let Some(dir) = out else {
            return Err(Error::argument(
                "export-osim",
                "out",
                "none",
                format!("{} is a results folder: name the folder to write the models into", source.display()),
            ));
        };
        let listing = std::fs::read_dir(source).map_err(|e| Error::io(source, "cannot list folder", e))?;
        let mut names: Vec<String> = listing
            .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
            .filter(|n| n == "fitted.json" || n.ends_with("_fitted.json"))
            .collect();
        names.sort();
        if names.is_empty() {
            return Err(Error::File {
                path: source.to_path_buf(),
                reason: "holds no fitted.json (is it a folder written by `talus run`?)".into(),
            });
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create folder", e))?;
        let models = names.iter().map(|name| (source.join(name), dir.join(name.replace(".json", ".osim"))));
        return models.map(|(fitted, planar)| export_one(&fitted, &planar, dir)).collect();
    }
    let planar = out.map_or_else(|| source.with_extension("osim"), Path::to_path_buf);
    if planar.extension().is_none_or(|e| e != "osim") {
        return Err(Error::argument("export-osim", "out", planar.display(), "an OpenSim model is a .osim file"));
    }
    let base = planar.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(base).map_err(|e| Error::io(base, "cannot create folder", e))?;
    Ok(vec![export_one(source, &planar, base)?])
}

/// Writes the planar and 3D models of one fitted.json; their provenance names it relative to `base`.
fn export_one(fitted: &Path, planar: &Path, base: &Path) -> Result<Exported> {
    refuse_input_as_output(&[planar], &[fitted])?;
    let model = FittedModel::from_file(fitted)?;
    let spatial = write_osim(&model, planar, &[FileHash::of(fitted, base)?])?;
    Ok(Exported { source: fitted.to_path_buf(), planar: planar.to_path_buf(), spatial })
}

/// Reads an atlas from the OpenSim model at `model` and writes it as TOML to `out`, with a
/// header naming its source; the notes say what the reader assumed.
pub fn import_osim(model: &Path, out: &Path, options: &ImportOptions) -> Result<ImportedAtlas> {
    refuse_input_as_output(&[out], &[model])?;
    let text = crate::io::read_text(model, "OpenSim model")?;
    let imported = import_atlas(&text, model, options)?;
    let header = format!(
        "# Atlas read by talus {} import-osim from {}. Coordinates in mm in the TFS frame.\n",
        crate::io::stamp::TALUS_VERSION,
        model.display()
    );
    write_atomic(out, format!("{header}{}", imported.atlas.to_toml_string()).as_bytes())?;
    Ok(imported)
}

/// What `talus export-osim` prints: a line per exported model pair.
pub fn export_report(exported: &[Exported]) -> String {
    exported
        .iter()
        .map(|e| format!("wrote {} (planar) and {} (3D)\n", e.planar.display(), e.spatial.display()))
        .collect()
}

/// What `talus import-osim` prints once the atlas is written to `out` (its notes go apart).
pub fn import_report(imported: &ImportedAtlas, out: &Path) -> String {
    let law = imported.law.map_or(String::new(), |l| format!("; its ligaments carry law {l}"));
    let (ligaments, contacts) = (imported.atlas.ligaments.len(), imported.atlas.contacts.len());
    format!("wrote {}: {ligaments} ligaments, {contacts} contacts{law}\n", out.display())
}
