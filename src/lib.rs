//! talus: identify the parameters of planar joint models from 3D anatomy, then use them.
//!
//! The pipeline, one folder per stage: [`geometry`] (atlas, pose, parameter paths) →
//! [`model`] (ligament laws, cables, Hertz contacts) → [`targets`] (3D ligament forces under
//! displacements, Section 2.3) → [`calibration`] (planar stiffness per ligament, Eq. 10) →
//! [`statics`] (equilibrium, Eq. 19, moment and angle sweeps) → [`spatial`] (the same joint's
//! 3D model in six degrees of freedom, with angle control and sectioning) → [`experiment`] (an atlas, a
//! calibration and its simulations, with their summaries, named outputs and their exact
//! sensitivities to atlas parameters) → [`studies`]
//! (sensitivity designs, batches) and [`identify`] (geometry from target outcomes) →
//! [`formats`] (the files: CSV tables, JSON summaries, OpenSim models) → [`report`] (figures,
//! report.md, the printed text) → [`jobs`] (each command of talus as one
//! function, which the binary and the Python package call). [`solver`] holds the least-squares
//! machinery and [`certify`] its certification on NIST StRD and MGH problems.
//!
//! # The layer rule
//!
//! A module imports only the layers below it, never a sibling or a layer above:
//!
//! | layer | modules |
//! |---|---|
//! | 0 | [`error`] |
//! | 1 | [`io`] (reading inputs, atomic writes, CSV bytes, the output folder of a job) |
//! | 2 | [`geometry`], [`solver`] |
//! | 3 | [`model`], [`equilibrium`], [`certify`] |
//! | 4 | [`targets`] |
//! | 5 | [`calibration`] |
//! | 6 | [`statics`], [`spatial`]: the two models, side by side |
//! | 7 | [`experiment`] |
//! | 8 | [`studies`], [`identify`] |
//! | 9 | [`formats`] |
//! | 10 | [`report`] |
//! | 11 | [`jobs`], what the binary and the Python package call |
//!
//! `tests/integration/layers.rs` reads the sources and fails on any import against this table.
//!
//! # A calibration and a sweep
//!
//! ```
//! use talus::{Atlas, CalibrationSettings, FittedModel, PlanarModel, SweepSpec};
//!
//! # fn main() -> talus::Result<()> {
//! let atlas = Atlas::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/atlas_geometry/borucka2019.toml"))?;
//! // Funk law, the paper's ±4 mm displacements; Err if a fit cannot be used.
//! let fitted = FittedModel::calibrated(&atlas, &CalibrationSettings::default())?;
//! let spec = SweepSpec { from_nm: -5.0, to_nm: 5.0, steps: 51 }; // the paper's simulation #2
//! let sweep = PlanarModel::from_fitted(&fitted)?.sweep(&spec)?;
//! let last = sweep.points.last().expect("51 steps");
//! // Accepted only when |ΣFx| + |ΣFy| + |ΣM| < 1e-10; None otherwise.
//! let plantarflexion = last.theta_deg().expect("accepted");
//! assert!((20.0..50.0).contains(&plantarflexion), "{plantarflexion} deg at +5 N·m");
//! # Ok(())
//! # }
//! ```
//!
//! Every command of the `talus` binary is one function of [`jobs`], for a program that wants
//! what the CLI writes: `jobs::run::run`, `jobs::study::study`, `jobs::identify::identify`…
#![warn(missing_docs)]

pub mod calibration;
pub mod certify;
pub mod equilibrium;
pub mod error;
pub mod experiment;
pub mod formats;
pub mod geometry;
pub mod identify;
pub mod io;
pub mod jobs;
pub mod model;
pub mod report;
pub mod solver;
pub mod spatial;
pub mod statics;
pub mod studies;
pub mod targets;

/// The Rust blocks of the README and of the guide (docs/), compiled and run as doc tests so
/// that none rots; tests/python/test_docs.py runs their other blocks.
#[cfg(doctest)]
mod guide {
    #[doc = include_str!("../README.md")]
    struct Readme;
    #[doc = include_str!("../docs/library.md")]
    struct Library;
}

pub use calibration::fitted::FittedModel;
pub use calibration::{calibrate, Calibration, CalibrationSettings};
pub use error::{Error, Result};
pub use experiment::{run_experiment, Experiment, ExperimentResult};
pub use geometry::atlas::Atlas;
pub use model::law::Law;
pub use statics::equilibrium::{EquilibriumSolver, FailureReason};
pub use statics::model::{paper_angle_deg, PlanarModel};
pub use statics::sweep::{angle_sweep, sweep, AngleSweepSpec, Sweep, SweepSpec};
