//! The jobs: every command of talus as one library function, which the binary and the Python
//! package both call. A job takes its parsed input (an experiment, a study…) or a path, its
//! options and, where it writes a folder, a [`Folder`]; it returns a typed outcome and prints
//! nothing. Whether an outcome is a failure (a load step not accepted, a fit that did not
//! converge) is its caller's to decide: the outcome says so.
//!
//! | command | job | writes |
//! |---|---|---|
//! | `talus run` | [`run::run`] | a folder (its manifest, tables, figures, .osim models) |
//! | `talus calibrate` | [`calibrate::calibrate_to`] | fitted.json and its two tables |
//! | `talus sweep` | [`sweep::sweep_fitted`] | a sweep CSV, or nothing |
//! | `talus fit-law` | [`fit_law::fit_law_csv`] | the report's JSON, or nothing |
//! | `talus study` | [`study::study`] (whole or one shard), [`study::merge`] | a folder |
//! | `talus batch` | [`batch::batch`] | a folder |
//! | `talus identify` | [`identify::identify`] | a folder (and `write_atlas`) |
//! | `talus promote` | [`promote::promote`] | the atlas file it names, with its provenance |
//! | `talus tradeoff` | [`tradeoff::tradeoff`] | a folder |
//! | `talus export-osim` | [`osim::export_osim`] | .osim models |
//! | `talus import-osim` | [`osim::import_osim`] | an atlas TOML |
//! | `talus plot` | [`plot::plot`] | a run folder's figures and report.md |
//! | `talus selftest` | [`selftest::nist`], [`selftest::mgh`] | nothing |

pub mod batch;
pub mod calibrate;
pub mod fit_law;
pub mod identify;
pub mod osim;
pub mod plot;
pub mod promote;
pub mod run;
pub mod selftest;
pub mod study;
pub mod sweep;
pub mod tradeoff;

use std::path::{Path, PathBuf};

use crate::error::{Action, Error, Result};
use crate::formats::layouts;
use crate::io::job::{Job, JobSpec, Reuse};

/// The output folder of a job: where, how a folder that already holds files is treated, and the
/// command its manifest records (the CLI's arguments, or the Python call).
#[derive(Clone, Debug)]
pub struct Folder {
    /// The folder.
    pub out: PathBuf,
    /// Replace a previous run of the same job (the default), resume it, or force.
    pub reuse: Reuse,
    /// What the manifest records as the command.
    pub command: Vec<String>,
}

impl Folder {
    /// The folder `out`, replacing a previous run of the same job.
    pub fn new(out: impl AsRef<Path>) -> Folder {
        Folder { out: out.as_ref().to_path_buf(), reuse: Reuse::Replace, command: Vec::new() }
    }

    /// How a folder that holds files is treated.
    pub fn with_reuse(mut self, reuse: Reuse) -> Folder {
        self.reuse = reuse;
        self
    }

    /// The command the manifest records.
    pub fn with_command(mut self, command: Vec<String>) -> Folder {
        self.command = command;
        self
    }

    /// Takes the folder for a job of `kind` reading `main` and `inputs` (see [`crate::io::job`]).
    pub fn open(&self, kind: &'static str, main: &Path, inputs: Vec<PathBuf>) -> Result<Job> {
        let spec = JobSpec {
            kind,
            main: main.to_path_buf(),
            inputs,
            command: self.command.clone(),
            resumable: kind == "study",
            layout: layouts::layout,
        };
        Job::open(&self.out, &spec, self.reuse)
    }
}

/// The folder a job writes when its caller names none: `results/<name>/`, beside the caller.
pub fn default_folder(name: &str) -> PathBuf {
    Path::new("results").join(name)
}

/// Refuses an output file that is one of the job's inputs (an output named as the atlas).
pub fn refuse_input_as_output(outputs: &[&Path], inputs: &[&Path]) -> Result<()> {
    for o in outputs {
        if let Some(i) = crate::io::input_at(o, inputs) {
            return Err(Error::Folder {
                path: o.to_path_buf(),
                reason: format!("is an input of this job ({}); it would be overwritten", i.display()),
                actions: &[Action::Elsewhere],
            });
        }
    }
    Ok(())
}
