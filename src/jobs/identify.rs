//! `talus identify`: attachment geometry identified from target outcomes, written with its
//! record into its folder (and, from a converged fit, to the file's `write_atlas`).

use std::path::{Path, PathBuf};

use super::Folder;
use crate::error::Result;
use crate::geometry::atlas::Atlas;
use crate::identify::{identify as identify_atlas, Identification, IdentifyReport};
use crate::io::write_atomic;

/// What an identification found and wrote.
#[derive(Debug)]
pub struct IdentifyOutcome {
    /// identify.json: the identified values, the targets, the identifiability; whether it converged.
    pub report: IdentifyReport,
    /// The atlas at the last point (identified, if the fit converged).
    pub atlas: Atlas,
    /// identify.json's path.
    pub record: PathBuf,
    /// Where the identified atlas was written in the folder: nowhere from a fit that did not converge.
    pub atlas_path: Option<PathBuf>,
    /// Where it was copied as the file's `write_atlas` asks (a converged fit only).
    pub copy: Option<PathBuf>,
}

impl IdentifyOutcome {
    /// The identification's report, then what it wrote where.
    pub fn report(&self) -> String {
        let mut text = crate::report::text::identify_report(&self.report);
        let record = self.record.display();
        text.push_str(&match &self.atlas_path {
            Some(atlas) => format!("wrote {} and {record}\n", atlas.display()),
            None => format!("wrote {record}\n"),
        });
        if let Some(copy) = &self.copy {
            text.push_str(&format!("copied the identified atlas to {} (write_atlas)\n", copy.display()));
        }
        text
    }

    /// That the fit did not converge (and so wrote no atlas), as one sentence; None if it did.
    pub fn failure(&self) -> Option<String> {
        let termination = &self.report.termination;
        (!termination.converged).then(|| {
            format!(
                "the identification did not converge ({}): no atlas written; {} holds the values of its last point",
                termination.text,
                self.record.display()
            )
        })
    }
}

/// Identifies `id` (read from `main`) into `folder`: identify.json always, the identified atlas
/// (and its copy to the file's `write_atlas`) only from a converged fit.
pub fn identify(id: &Identification, main: &Path, folder: &Folder) -> Result<IdentifyOutcome> {
    let job = folder.open("identify", main, id.inputs())?;
    let (report, atlas) = identify_atlas(id)?;
    let toml = atlas.to_toml_string();
    let atlas_path = report.atlas_file.as_ref().map(|file| folder.out.join(file));
    if let Some(path) = &atlas_path {
        write_atomic(path, toml.as_bytes())?;
    }
    let record = folder.out.join("identify.json");
    crate::io::write_json(&record, &report)?;
    job.finish()?;
    // Outside the folder, after its record: the job's own files are complete whatever happens here.
    let copy = report.copied_to.as_ref().map(PathBuf::from);
    if let Some(path) = &copy {
        write_atomic(path, toml.as_bytes())?;
    }
    Ok(IdentifyOutcome { report, atlas, record, atlas_path, copy })
}
