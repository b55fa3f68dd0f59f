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
//!
//! # Every job, from a program
//!
//! ```
//! use std::path::Path;
//! use talus::experiment::Experiment;
//! use talus::jobs::{self, Folder};
//! use talus::studies::{Overrides, Samples, Study};
//! use talus::identify::Identification;
//!
//! # fn main() -> talus::Result<()> {
//! let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
//! let work = std::env::temp_dir().join(format!("talus-jobs-{}", std::process::id()));
//! std::fs::create_dir_all(&work).expect("a folder to work in");
//!
//! // talus run: the paper's experiment into its folder (figures off: plot draws them below).
//! let paper = repo.join("experiments/paper.toml");
//! let run = jobs::run::run(&Experiment::from_file(&paper)?, &paper, &Folder::new(work.join("paper")), false)?;
//! assert!(run.failure().is_none(), "every load step accepted");
//!
//! // talus calibrate, then talus sweep of the fitted model over simulation #2's loads.
//! let atlas = repo.join("atlas_geometry/borucka2019-plausible.toml");
//! let settings = talus::CalibrationSettings::default();
//! jobs::calibrate::calibrate_to(&atlas, &settings, &work.join("fitted.json"))?;
//! let sim2 = Experiment::from_file(&paper)?.file.simulations[1].clone();
//! let sweep = jobs::sweep::sweep_fitted(&work.join("fitted.json"), &sim2, Some(&work.join("sim2.csv")))?;
//! println!("{}", sweep.ends()); // theta -24.28 deg at -5 N*m; theta 33.46 deg at 5 N*m
//!
//! // talus fit-law on tensile data.
//! let data = work.join("tensile.csv");
//! std::fs::write(&data, "strain,force_n\n0.01,0.35\n0.02,0.78\n0.03,1.42\n0.04,2.31\n0.05,3.62\n").unwrap();
//! let fit = jobs::fit_law::fit_law_csv(&data, &Default::default(), None)?;
//! assert!(fit.failure().is_none());
//!
//! // talus study: 20 Monte Carlo samples of the whole pipeline.
//! let file = repo.join("experiments/monte_carlo.toml");
//! let study = Study::from_file(&file, &Overrides { samples: Samples::Count(20), seed: None })?;
//! jobs::study::study(&study, &file, &Folder::new(work.join("mc")), &Default::default())?;
//!
//! // talus batch over a folder of two atlases.
//! let subjects = work.join("subjects");
//! std::fs::create_dir_all(&subjects).unwrap();
//! for name in ["borucka2019.toml", "borucka2019-plausible.toml"] {
//!     std::fs::copy(repo.join("atlas_geometry").join(name), subjects.join(name)).unwrap();
//! }
//! let batch = jobs::batch::batch(&subjects, None, &Folder::new(work.join("batch")), &Default::default())?;
//! assert!(batch.failed().is_empty());
//!
//! // talus identify, then talus promote of the identified atlas; talus tradeoff at one weight.
//! let file = repo.join("experiments/identify_paper_map.toml");
//! jobs::identify::identify(&Identification::from_file(&file)?, &file, &Folder::new(work.join("identified")))?;
//! jobs::promote::promote(&work.join("identified"), &work.join("my_atlas.toml"), false)?;
//! let file = repo.join("experiments/identify_plausible.toml");
//! let front = jobs::tradeoff::tradeoff(&Identification::from_file(&file)?, &file, &[0.08], &[], &Folder::new(work.join("tradeoff")), false)?;
//! assert_eq!(front.atlases.len(), 1);
//!
//! // talus export-osim and import-osim.
//! let exported = jobs::osim::export_osim(&work.join("fitted.json"), None)?;
//! let options = talus::geometry::osim::ImportOptions::default();
//! jobs::osim::import_osim(&exported[0].spatial, &work.join("imported.toml"), &options)?;
//!
//! // talus plot: the run's figures and report.md; talus selftest.
//! let figures = jobs::plot::plot(&work.join("paper"), None, None)?;
//! assert!(!figures.is_empty());
//! assert!(jobs::selftest::mgh()?.failed().is_empty());
//! # std::fs::remove_dir_all(&work).ok();
//! # Ok(())
//! # }
//! ```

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
