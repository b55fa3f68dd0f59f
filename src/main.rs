//! The `talus` command: parses its arguments, calls the library's job (`talus::jobs`) and
//! prints what it returns. Errors are printed with their causes, and a refused folder or an
//! option out of range with the command line's own words for what to do.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use clap::{Parser, Subcommand};

use talus::calibration::CalibrationSettings;
use talus::error::{Action, Error};
use talus::experiment::Experiment;
use talus::geometry::osim::ImportOptions;
use talus::io::job::Reuse;
use talus::jobs::{self, Folder};
use talus::model::law::Law;
use talus::solver::driver::{MultiStart, SolverKind, SolverSettings};

/// What `--force` does, for every command that has it.
const FORCE_HELP: &str = "Replace the files that another talus job (or an interrupted run) recorded in the \
     folder. Only those: a folder that holds any other file is refused, naming it. Never /, the home folder, a \
     folder holding the current folder or a .git, or one holding an input of this job";

/// Planar joint models from 3D anatomy: the planar ankle of Borucka & Ciszkiewicz (2019).
///
/// Units: mm, N, N*mm and MPa inside; external moments in N*m. Sign: a negative moment is
/// dorsiflexion, a positive one plantarflexion, and theta_deg is reported in that sense
/// (plantarflexion positive), which is a negative rotation about z (x anterior, y superior,
/// z = x × y).
#[derive(Parser)]
#[command(name = "talus", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// What `talus study` can do besides running a study.
#[derive(Subcommand)]
enum StudyAction {
    /// Merge the folders of every shard of a study (`--shard K/N`) into the files one
    /// unsharded run writes, byte for byte; every shard must have finished, with the inputs
    /// as they are now.
    Merge {
        /// The shards' output folders, all N of them, in any order.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Output folder of the whole study.
        #[arg(long)]
        out: PathBuf,
        /// Worker threads for the analysis [default: all cores].
        #[arg(long, allow_negative_numbers = true)]
        threads: Option<usize>,
        #[arg(long, help = FORCE_HELP)]
        force: bool,
        /// Skip the figures (for a small study, most of its time).
        #[arg(long)]
        no_figures: bool,
    },
}

#[derive(Subcommand)]
enum Command {
    /// Run an experiment file: calibrate its atlas, then every moment sweep.
    ///
    /// Writes under the output folder: fitted.json, fitted.csv and targets.csv for the atlas
    /// (prefixed SIM_ for a simulation that modifies the atlas and so is calibrated anew),
    /// one SIM.csv per simulation (m_ext_nm, theta_deg, px_mm, py_mm, residual, accepted,
    /// strain_<LIG>, force_<LIG>_n, contact_force_n, penetration_<PAIR>_mm, stable,
    /// min_eigenvalue, stiffness_nm_per_rad, equilibria, method, reason, iterations,
    /// evaluations), SIM_parent.csv (the same simulation on the 3D-cable parent model: the
    /// planar motion and contacts with the 3D ligaments projected on the plane, which the planar
    /// cables stand in for), summary.json, and fitted.osim and fitted_3d.osim (the planar and
    /// the 3D model as OpenSim models, see `talus export-osim --help`). Exits non-zero, after
    /// writing everything, if any load step was not accepted.
    Run {
        /// Experiment TOML (see experiments/paper.toml).
        experiment: PathBuf,
        /// Output folder [default: results/<experiment name>/].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Skip the figures and report.md (most of the wall time); `talus plot` draws them later.
        #[arg(long)]
        no_figures: bool,
        #[arg(long, help = FORCE_HELP)]
        force: bool,
    },
    /// Calibrate an atlas: 3D targets, then one planar (A, B) fit per ligament (Eq. 10).
    ///
    /// Uses the paper's four displacements (±4 mm along x and y). Writes FILE (fitted.json:
    /// schema version, law, settings, per-ligament A [N], B, RMS residual [N], status,
    /// iterations, termination reason, and the atlas itself) and, beside it and named after it,
    /// FILE's stem .csv (the fits) and FILE's stem _targets.csv (per ligament and displacement:
    /// 3D strain, 3D force [N], its sagittal projection [N] and the planar strain):
    /// fitted.json, fitted.csv, fitted_targets.csv, each table with its sidecar FILE.csv.json
    /// (layout, SHA-256, talus version). A fit that cannot be used (not converged,
    /// non-physical) writes the two tables but no fitted.json, and exits non-zero.
    Calibrate {
        /// Atlas TOML (see atlas_geometry/borucka2019.toml).
        atlas: PathBuf,
        /// Ligament law: funk, F = A(exp(B eps) - 1); literal, F = A exp(B eps - 1) as printed.
        #[arg(long, value_enum, default_value_t = Law::Funk)]
        law: Law,
        /// Where to write fitted.json.
        #[arg(long, default_value = "fitted.json")]
        out: PathBuf,
        #[command(flatten)]
        solver: SolverArgs,
    },
    /// Fit a ligament law to your own tensile-test data and print the report.
    ///
    /// DATA.csv has a header row naming the columns `strain` (a fraction: 0.01 = 1 %) and
    /// `force_n` (force [N]), and optionally `sigma_n`, the standard deviation of each force
    /// [N] (the residuals are then weighted by 1/sigma). Other columns are ignored, `#` starts a
    /// comment line. Prints A and B (for blankevoort: A = k [N], B = eps_l) with standard errors,
    /// their correlation, RMS residual, R^2, AIC/BIC and the solver's termination reason.
    FitLaw {
        /// Tensile-test CSV (see above).
        data: PathBuf,
        /// funk: A(exp(B eps) - 1); literal: A exp(B eps - 1); blankevoort: toe A eps^2/(4B) to 2B, then A(eps - B).
        #[arg(long, value_enum, default_value_t = Law::Funk)]
        law: Law,
        /// Starting A,B [default: read off the data].
        #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
        start: Option<[f64; 2]>,
        /// Use sigma_n as known standard deviations: covariance (J^T W J)^-1, not scaled by the residual variance.
        #[arg(long)]
        absolute_sigma: bool,
        /// Also write the report as JSON.
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        solver: SolverArgs,
    },
    /// Solve a moment sweep on a fitted model (fitted.json from `talus run` or `talus calibrate`).
    ///
    /// Prints the sweep table as CSV (columns as for `talus run`) to standard output, or writes
    /// it to --out. With --angle the sweep prescribes rotations [deg] instead of moments and
    /// m_ext_nm is the moment that holds each. Exits non-zero if any step was not accepted.
    Sweep {
        /// fitted.json.
        fitted: PathBuf,
        /// First external moment [N*m] (negative: dorsiflexion), force [N] along a force --axis,
        /// or angle [deg] with --angle.
        #[arg(long, allow_negative_numbers = true)]
        from: f64,
        /// Last external moment [N*m] (positive: plantarflexion), force [N], or angle [deg].
        #[arg(long, allow_negative_numbers = true)]
        to: f64,
        /// Number of loads (or angles), ends included.
        #[arg(long, default_value_t = 51, allow_negative_numbers = true)]
        steps: usize,
        /// Prescribe the rotation (angle control, as a joint rig does) instead of the load.
        #[arg(long, conflicts_with = "axis")]
        angle: bool,
        /// The load swept, in the sagittal plane: plantarflexion (moments [N*m], the default),
        /// anterior-drawer, posterior-drawer, distraction or compression (forces [N] at the
        /// contacts' centroid).
        #[arg(long, value_enum)]
        axis: Option<talus::experiment::load::Axis>,
        /// CSV file to write instead of standard output, with its sidecar FILE.csv.json
        /// (layout, SHA-256, talus version).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run a study: the whole pipeline re-run per sample of a design over atlas parameters.
    ///
    /// STUDY.toml names the experiment each sample runs, the method (one-at-a-time,
    /// monte-carlo, morris, sobol: quasi-random by default, `second_order = true` for S2), the
    /// perturbed parameters by pattern (`PTT.tfs.y`, `*.tfs.*`, `medial.tcs_radius`, `ATT.A`,
    /// `*.reference_strain`) with their scale [parameter units: mm, N, MPa, strain] and an optional `group` (one factor for
    /// Morris and Sobol), and the outputs. Writes under the output folder samples.csv (one row
    /// per sample, streamed as samples finish: index, status, message, perturbations d:<PARAM>,
    /// outputs), summary.json, the method's table (oat.csv, monte_carlo.csv, morris.csv, or
    /// sobol.csv and sobol_s2.csv) and figures/. A sample that fails is recorded with its reason
    /// and never stops the study; the files are identical for any --threads, and for any split
    /// into --shard K/N merged by `talus study merge`.
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Study {
        #[command(subcommand)]
        action: Option<StudyAction>,
        /// Study TOML (see experiments/sensitivity_oat.toml).
        #[arg(required_unless_present = "list_outputs")]
        study: Option<PathBuf>,
        /// Print the families of outputs a study (or an identification) can read, with their
        /// grammar and units, and exit.
        #[arg(long, exclusive = true)]
        list_outputs: bool,
        /// Output folder [default: results/<study name>/].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads [default: all cores].
        #[arg(long, allow_negative_numbers = true)]
        threads: Option<usize>,
        /// Monte Carlo samples, Morris trajectories or Sobol base samples, overriding the file.
        #[arg(long, allow_negative_numbers = true)]
        samples: Option<usize>,
        /// Seed, overriding the file.
        #[arg(long, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Complete an interrupted run in the output folder without recomputing its samples.
        #[arg(long, conflicts_with = "force")]
        resume: bool,
        #[arg(long, help = FORCE_HELP)]
        force: bool,
        /// Compute only shard K of N (K = 1..N) of the samples, for one task of a job array;
        /// `talus study merge` joins the N folders into the whole study.
        #[arg(long, value_name = "K/N", allow_hyphen_values = true)]
        shard: Option<talus::studies::Shard>,
        /// Also write OUT/salib/: SALib's problem.json, the design X.txt and the outputs Y.txt
        /// in SALib's row order, and analyze.py (Morris and Sobol).
        #[arg(long, conflicts_with = "shard")]
        export_salib: bool,
        /// Run a design made elsewhere instead of generating one: one row of parameter
        /// perturbations per sample (numbers separated by blanks or commas, SALib's X as
        /// `np.savetxt` writes it), in the method's row order (SALib's).
        #[arg(long, conflicts_with = "samples", value_name = "FILE")]
        samples_from: Option<PathBuf>,
        /// Skip the figures (for a small study, most of its time).
        #[arg(long)]
        no_figures: bool,
    },
    /// Calibrate (and sweep, per an experiment) every atlas of a folder or glob, in parallel.
    ///
    /// Writes OUT/batch.csv (a row per subject, sorted by file name: status, message, A, B, RMS
    /// residual [N] and fit status per ligament; with --experiment, per simulation the
    /// dorsiflexion and plantarflexion range [deg], peak contact and ligament forces [N]) and
    /// OUT/<subject>/fitted.json. A failing subject gets its message in its row; the batch goes
    /// on, and the command exits non-zero at the end if any subject failed.
    Batch {
        /// A folder of atlas TOML files, or a glob such as `atlases/subject*.toml`.
        atlases: PathBuf,
        /// Experiment whose calibration settings and simulations each subject runs.
        #[arg(long)]
        experiment: Option<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        #[arg(long, help = FORCE_HELP)]
        force: bool,
    },
    /// Identify attachment geometry from target outcomes: an outer least-squares fit over
    /// named, bounded atlas parameters whose inner loop is the whole pipeline.
    ///
    /// IDENTIFY.toml names the experiment, the parameters (patterns, ±bound [mm], optional
    /// prior sigma toward the atlas), scalar targets (an output and its value; residual
    /// relative to the value unless a scale is given) and curve targets (CSV of m_ext_nm,
    /// theta_deg), the solver (lm on finite-difference sensitivities, or nelder-mead), starts
    /// and seed. Writes the identified atlas (with its provenance in `[meta] source`) where the
    /// file says, and OUT/identify.json: identified values and shifts, each target against the
    /// atlas and the identified atlas, and the identifiability (singular values of the
    /// sensitivities and the undetermined combinations).
    Identify {
        /// Identification TOML (see experiments/identify_paper.toml).
        file: PathBuf,
        /// Folder for identify.json and identified_atlas.toml [default: results/<name>/].
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long, help = FORCE_HELP)]
        force: bool,
    },
    /// Promote the atlas an identification wrote into FOLDER to an atlas file the experiments
    /// name (such as atlas_geometry/NAME.toml): only from a converged fit. Identifications
    /// write only into their own folder; this is the explicit step that replaces a bundled atlas.
    Promote {
        /// The identification's folder (identify.json and identified_atlas.toml).
        folder: PathBuf,
        /// The atlas file to write: a new file, or one an earlier promotion wrote.
        #[arg(long)]
        to: PathBuf,
        /// Replace a file promote did not write (a pinned bundled atlas, a file of a job's
        /// folder); never the identification's own files or inputs.
        #[arg(long)]
        force: bool,
    },
    /// The trade-off between an identification's targets and its anatomical priors: the
    /// identification at each weight of its [anatomy] table, each atlas run through the
    /// experiment and scored (headline numbers within 5 %, RMS over the paper's reported
    /// values, worst |z| over the anatomy, in-vivo signs), with reference atlases beside them.
    ///
    /// Writes OUT/tradeoff.csv, tradeoff.json, atlas_wW.toml per weight and pareto.svg/.png,
    /// and prints the table with the chosen atlas (every |z| <= 2 and every sign as in vivo,
    /// then the most headline numbers within 5 %, then the lowest RMS) in bold.
    Tradeoff {
        /// Identification TOML with an [anatomy] table (experiments/identify_plausible.toml).
        file: PathBuf,
        /// Anatomy weights, comma-separated.
        #[arg(long, value_delimiter = ',', required = true)]
        weights: Vec<f64>,
        /// Reference atlases scored beside (repeatable).
        #[arg(long = "reference")]
        references: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Skip the Pareto figure.
        #[arg(long)]
        no_figures: bool,
        #[arg(long, help = FORCE_HELP)]
        force: bool,
    },
    /// Redraw the figures (and report.md) of a results folder from its CSV and JSON files.
    ///
    /// Reads summary.json, fitted.json (and SIM_fitted.json) and the SIM.csv and
    /// SIM_parent.csv files that `talus run` wrote; writes figures/*.svg and figures/*.png and report.md. Nothing is
    /// recomputed but the continuous force-displacement curves of the Fig. 3 analogues and the
    /// report's strains of ligaments with short sagittal projections (both from fitted.json).
    ///
    /// With --measured FILE.csv, a user's measurements are drawn beside the model and the
    /// report gives their RMS difference; the file is kept in the folder as measured.csv, so
    /// that a later `talus plot` draws it again. Its format: a header, then one row per
    /// measured load; the first column `m_ext_nm` (the external moment in N*m, negative in
    /// dorsiflexion), then any of `theta_deg` (the angle, negative in dorsiflexion),
    /// `force_<LIG>_n` for the folder's ligaments and `contact_force_n`. An empty cell is a
    /// quantity not measured at that load; every other cell must be a finite number. The model
    /// is interpolated linearly between its accepted steps at each measured load.
    Plot {
        /// A folder written by `talus run`.
        results: PathBuf,
        /// A CSV of measurements to draw beside the model (see above).
        #[arg(long, value_name = "FILE.csv")]
        measured: Option<PathBuf>,
        /// The simulation to compare the measurements with [default: the one whose load range
        /// holds the most measured loads].
        #[arg(long, value_name = "SIM")]
        simulation: Option<String>,
    },
    /// Export a fitted model as OpenSim models: the planar model and the 3D model behind it.
    ///
    /// SOURCE is a fitted.json (writes OUT, default SOURCE with .osim, and OUT's stem _3d.osim
    /// beside it) or a results folder of `talus run` (writes, into the folder OUT, STEM.osim and
    /// STEM_3d.osim for each of its fitted.json and SIM_fitted.json). The planar model: TFS
    /// welded to ground, TCS on a PlanarJoint (theta in rad, px and py in m; the paper's angle is
    /// -theta in degrees), each ligament an ExpressionBasedPointToPointForce with its law and
    /// fitted A, B (blankevoort: a Blankevoort1991Ligament), each Hertz pair a point-to-point
    /// force K delta^1.5 between the sphere centres. The 3D model: TCS on a FreeJoint, 3D
    /// attachments, literature A, B. Units m, N, Pa; provenance in the file's first comment.
    ExportOsim {
        /// fitted.json, or a folder written by `talus run`.
        source: PathBuf,
        /// The planar .osim file (for a folder: the folder to write into).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Read an atlas from an OpenSim model: ligament attachments and contact spheres.
    ///
    /// Each ligament is a force element of MODEL.osim (Ligament or Blankevoort1991Ligament with
    /// a two-point path, PointToPointSpring, ExpressionBasedPointToPointForce) joining a TFS
    /// body and a TCS body; each contact an ExpressionBasedPointToPointForce with talus's Hertz
    /// expression. Points are expressed in the first TFS body's frame at the model's default
    /// coordinates (the neutral pose), in mm. A, B come from a talus law the element carries
    /// (Funk or literal expression, Blankevoort1991Ligament) or from --stiffness. Paths with
    /// via points or wrapping, offset-frame path points and joints with spline functions between
    /// the two segments are refused, naming the element (joints elsewhere are not evaluated).
    ImportOsim {
        /// OpenSim model (.osim, OpenSim 4 format).
        model: PathBuf,
        /// The atlas TOML to write.
        #[arg(long)]
        out: PathBuf,
        /// The ligament elements, in atlas order [default: every ligament element].
        #[arg(long, value_delimiter = ',')]
        ligaments: Option<Vec<String>>,
        /// Bodies of the tibia–fibula segment; the first one's frame is the atlas frame.
        #[arg(long, value_delimiter = ',', default_value = "TFS")]
        tfs_bodies: Vec<String>,
        /// Bodies of the talus–calcaneus segment.
        #[arg(long, value_delimiter = ',', default_value = "TCS")]
        tcs_bodies: Vec<String>,
        /// Literature A,B for every ligament (overrides what the elements carry).
        #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
        stiffness: Option<[f64; 2]>,
        /// The atlas's side: left or right.
        #[arg(long, default_value = "")]
        side: String,
    },
    /// Certify the least-squares solver on independent references and print the table.
    ///
    /// `nist`: the 27 NIST StRD nonlinear-regression datasets from both starts; per run the
    /// iterations, evaluations, min log relative error (LRE, digits) of the parameters, the LRE of
    /// the residual sum of squares, the min LRE of the standard deviations and the termination
    /// reason. `mgh`: the Moré–Garbow–Hillstrom problems from their standard starts. Exits
    /// non-zero if any run misses its threshold.
    Selftest {
        #[arg(value_enum)]
        suite: Suite,
        /// Folder of NIST `.dat` files to use instead of the copies bundled in the binary.
        #[arg(long)]
        dir: Option<PathBuf>,
    },
}

/// Solver options shared by the fitting commands.
#[derive(clap::Args)]
struct SolverArgs {
    /// Least-squares solver.
    #[arg(long, value_enum, default_value_t = SolverKind::Lm)]
    solver: SolverKind,
    /// Number of starts (a seeded Latin hypercube within the bounds), 1 to 100000; 1 fits from
    /// the start only.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..=talus::solver::driver::MAX_STARTS as i64))]
    multistart: u32,
    /// Seed of the multi-start.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    seed: u64,
    /// Run LM on (A, B) as MINPACK's lmder does, instead of on B with A eliminated by variable
    /// projection (the same minimum, in more steps).
    #[arg(long)]
    no_projection: bool,
}

impl SolverArgs {
    fn settings(&self) -> SolverSettings {
        SolverSettings {
            kind: self.solver,
            multistart: (self.multistart > 1)
                .then_some(MultiStart { starts: self.multistart as usize, seed: self.seed }),
            separable: !self.no_projection,
            ..SolverSettings::default()
        }
    }
}

fn parse_pair(text: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = text.split(',').collect();
    match parts.as_slice() {
        [a, b] => match (a.trim().parse::<f64>(), b.trim().parse::<f64>()) {
            (Ok(a), Ok(b)) if a.is_finite() && b.is_finite() => Ok([a, b]),
            _ => Err(format!("{text:?}: expected two finite numbers A,B")),
        },
        _ => Err(format!("{text:?}: expected A,B")),
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Suite {
    Nist,
    Mgh,
}

fn main() -> ExitCode {
    // Like other Unix tools, end quietly when the reader of our output goes away
    // (`talus ... | head`) instead of panicking on the broken pipe.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let mut causes = e.chain();
            eprintln!("error: {}", in_cli_words(causes.next().expect("an error")));
            for cause in causes {
                eprintln!("  caused by: {}", in_cli_words(cause));
            }
            if let Some(hint) = hint(&e) {
                eprintln!("  {hint}");
            }
            ExitCode::FAILURE
        }
    }
}

/// An error as the command line names things: a job's option by its flag.
fn in_cli_words(e: &(dyn std::error::Error + 'static)) -> String {
    match e.downcast_ref::<Error>() {
        Some(Error::Argument { option, index: None, value, reason, .. }) => {
            format!("{} {value}: {reason}", flag(option))
        }
        _ => e.to_string(),
    }
}

/// The flag of a job's option (`samples_from`: `--samples-from`); a positional argument as the
/// usage line names it.
fn flag(option: &str) -> String {
    match option {
        "shards" => "the shard folders (DIR_1 … DIR_N)".to_string(),
        _ => format!("--{}", option.replace('_', "-")),
    }
}

/// What to do about a refused folder, in the command line's words.
fn hint(e: &anyhow::Error) -> Option<String> {
    let actions = e.chain().find_map(|c| match c.downcast_ref::<Error>().map(Error::root) {
        Some(Error::Folder { actions, .. }) if !actions.is_empty() => Some(*actions),
        _ => None,
    })?;
    let words: Vec<&str> = actions
        .iter()
        .map(|a| match a {
            Action::Elsewhere => "choose another --out",
            Action::Force => "add --force to replace them",
            Action::Resume => "add --resume to complete it",
            Action::Restart => "run without --resume to start anew",
            Action::Move => "move them out of the folder",
            Action::Wait => "wait for that job",
            Action::OtherTarget => "choose another --to",
        })
        .collect();
    Some(format!("hint: {}", words.join(", or ")))
}

fn run() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Run { experiment, out, no_figures, force } => run_command(&experiment, out, !no_figures, force),
        Command::Calibrate { atlas, law, out, solver } => calibrate_command(&atlas, law, &out, solver.settings()),
        Command::FitLaw { data, law, start, absolute_sigma, out, solver } => {
            let options = jobs::fit_law::LawFitOptions { law, start, absolute_sigma, solver: solver.settings() };
            fit_law_command(&data, &options, out.as_deref())
        }
        Command::Selftest { suite, dir } => selftest_command(suite, dir.as_deref()),
        Command::Study { action: Some(StudyAction::Merge { shards, out, threads, force, no_figures }), .. } => {
            let start = Instant::now();
            let (study, merged) = jobs::study::merge(&shards, &folder(&out, false, force)?, threads, !no_figures)?;
            print!("{}", jobs::study::merge_report(&study, &merged, shards.len(), &out, start.elapsed().as_secs_f64()));
            Ok(())
        }
        Command::Study {
            action: None,
            study,
            out,
            threads,
            samples,
            seed,
            resume,
            force,
            shard,
            export_salib,
            samples_from,
            no_figures,
            list_outputs,
        } => {
            if list_outputs {
                print!("{}", talus::experiment::output::listing());
                return Ok(());
            }
            let study = study.context("talus study needs a STUDY.toml (or `merge`)")?;
            let samples = talus::studies::Samples::asked("study", samples, samples_from)?;
            let overrides = talus::studies::Overrides { samples, seed };
            let options = jobs::study::StudyOptions {
                threads,
                shard,
                export_salib,
                figures: !no_figures,
                progress: Some(Arc::new(bar::Bar::default())),
                cancel: None,
            };
            study_command(&study, out, &overrides, resume, force, &options)
        }
        Command::Batch { atlases, experiment, out, force } => {
            batch_command(&atlases, experiment.as_deref(), &out, force)
        }
        Command::Identify { file, out, force } => identify_command(&file, out, force),
        Command::Promote { folder, to, force } => {
            print!("{}", jobs::promote::promote(&folder, &to, force)?.report());
            Ok(())
        }
        Command::Tradeoff { file, weights, references, out, no_figures, force } => {
            let id = talus::identify::Identification::from_file(&file)?;
            let outcome =
                jobs::tradeoff::tradeoff(&id, &file, &weights, &references, &folder(&out, false, force)?, !no_figures)?;
            print!("{}", outcome.report());
            Ok(())
        }
        Command::Plot { results, measured, simulation } => {
            let figures = jobs::plot::plot(&results, measured.as_deref(), simulation.as_deref())?;
            print!("{}", jobs::plot::report(&results, &figures));
            Ok(())
        }
        Command::ExportOsim { source, out } => {
            print!("{}", jobs::osim::export_report(&jobs::osim::export_osim(&source, out.as_deref())?));
            Ok(())
        }
        Command::ImportOsim { model, out, ligaments, tfs_bodies, tcs_bodies, stiffness, side } => {
            let options = ImportOptions { ligaments, tfs_bodies, tcs_bodies, stiffness, side };
            let imported = jobs::osim::import_osim(&model, &out, &options)?;
            for note in &imported.notes {
                eprintln!("note: {note}");
            }
            print!("{}", jobs::osim::import_report(&imported, &out));
            Ok(())
        }
        Command::Sweep { fitted, from, to, steps, angle, axis, out } => {
            let spec = talus::experiment::SimulationSpec::ranged("sweep", axis, (from, to), steps, angle);
            sweep_command(&fitted, &spec, out.as_deref())
        }
    }
}

/// The output folder of a job, as `--resume` and `--force` ask (clap refuses both); the
/// manifest records the command line.
fn folder(out: &Path, resume: bool, force: bool) -> anyhow::Result<Folder> {
    let reuse = Reuse::asked("talus", resume, force)?;
    Ok(Folder::new(out).with_reuse(reuse).with_command(std::env::args().skip(1).collect()))
}

/// Ends a command: Err with the outcome's failure (a step not accepted, a fit not usable…),
/// after everything was written and printed.
fn verdict(failure: Option<String>) -> anyhow::Result<()> {
    match failure {
        Some(why) => Err(anyhow::anyhow!(why)),
        None => Ok(()),
    }
}

fn run_command(path: &Path, out: Option<PathBuf>, figures: bool, force: bool) -> anyhow::Result<()> {
    let start = Instant::now();
    let experiment = Experiment::from_file(path)?;
    let out = out.unwrap_or_else(|| jobs::default_folder(&experiment.file.name));
    let run = jobs::run::run(&experiment, path, &folder(&out, false, force)?, figures)?;
    for w in &run.warnings {
        eprintln!("warning: {w}");
    }
    print!("{}", run.report(&out, start.elapsed()));
    verdict(run.failure())
}

fn calibrate_command(atlas_path: &Path, law: Law, out: &Path, solver: SolverSettings) -> anyhow::Result<()> {
    let settings = CalibrationSettings { law, solver, ..CalibrationSettings::default() };
    let outcome = jobs::calibrate::calibrate_to(atlas_path, &settings, out)?;
    print!("{}", outcome.report(atlas_path));
    outcome.fitted?;
    println!("wrote {}", out.display());
    Ok(())
}

fn sweep_command(path: &Path, spec: &talus::experiment::SimulationSpec, out: Option<&Path>) -> anyhow::Result<()> {
    let outcome = jobs::sweep::sweep_fitted(path, spec, out)?;
    match out {
        Some(file) => eprintln!("wrote {}: {}", file.display(), outcome.ends()),
        None => {
            use std::io::Write;
            std::io::stdout().write_all(&outcome.csv()).context("writing to standard output")?;
        }
    }
    for s in &outcome.sweep.snaps {
        eprintln!("{s}");
    }
    verdict(outcome.failure())
}

fn fit_law_command(path: &Path, options: &jobs::fit_law::LawFitOptions, out: Option<&Path>) -> anyhow::Result<()> {
    let outcome = jobs::fit_law::fit_law_csv(path, options, out)?;
    for w in &outcome.report.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    print!("{}", outcome.report(&path.display().to_string(), options.absolute_sigma));
    if let Some(out) = out {
        println!("wrote {}", out.display());
    }
    verdict(outcome.failure())
}

fn selftest_command(suite: Suite, dir: Option<&Path>) -> anyhow::Result<()> {
    let (report, failure) = match suite {
        Suite::Nist => jobs::selftest::nist(dir).map(|o| (o.report(), o.failure()))?,
        Suite::Mgh => jobs::selftest::mgh().map(|o| (o.report(), o.failure()))?,
    };
    print!("{report}");
    verdict(failure)
}

fn study_command(
    path: &Path,
    out: Option<PathBuf>,
    overrides: &talus::studies::Overrides,
    resume: bool,
    force: bool,
    options: &jobs::study::StudyOptions,
) -> anyhow::Result<()> {
    let start = Instant::now();
    let study = talus::studies::Study::from_file(path, overrides)?;
    for w in &study.warnings {
        eprintln!("warning: {w}");
    }
    let out = out.unwrap_or_else(|| jobs::default_folder(&study.file.name));
    let outcome = jobs::study::study(&study, path, &folder(&out, resume, force)?, options)?;
    print!("{}", outcome.report(&study, &out, start.elapsed().as_secs_f64()));
    Ok(())
}

fn batch_command(atlases: &Path, experiment: Option<&Path>, out: &Path, force: bool) -> anyhow::Result<()> {
    let experiment = experiment.map(Experiment::from_file).transpose()?;
    let options = jobs::batch::BatchOptions { progress: Some(Arc::new(bar::Bar::default())), cancel: None };
    let outcome = jobs::batch::batch(atlases, experiment.as_ref(), &folder(out, false, force)?, &options)?;
    print!("{}", outcome.report(out));
    verdict(outcome.failure())
}

fn identify_command(path: &Path, out: Option<PathBuf>, force: bool) -> anyhow::Result<()> {
    let id = talus::identify::Identification::from_file(path)?;
    let out = out.unwrap_or_else(|| jobs::default_folder(&id.file.name));
    let outcome = jobs::identify::identify(&id, path, &folder(&out, false, force)?)?;
    print!("{}", outcome.report());
    verdict(outcome.failure())
}

/// The terminal's progress bar of a study (only on a terminal).
mod bar {
    use std::io::IsTerminal;

    /// A bar drawn on standard error, hidden when that is not a terminal.
    #[derive(Default)]
    pub struct Bar(std::sync::OnceLock<indicatif::ProgressBar>);

    impl talus::io::progress::Progress for Bar {
        fn start(&self, total: usize, done: usize) {
            let bar = if std::io::stderr().is_terminal() {
                let b = indicatif::ProgressBar::new(total as u64);
                b.set_style(
                    indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} samples, {per_sec}, ETA {eta}")
                        .expect("valid template"),
                );
                b.set_position(done as u64);
                b
            } else {
                indicatif::ProgressBar::hidden()
            };
            let _ = self.0.set(bar);
        }

        fn advance(&self, items: usize) {
            if let Some(b) = self.0.get() {
                b.inc(items as u64);
            }
        }

        fn finish(&self) {
            if let Some(b) = self.0.get() {
                b.finish_and_clear();
            }
        }
    }
}
