//! talus: identify the parameters of planar joint models from 3D anatomy, then use them.
//!
//! The pipeline, one folder per stage: [`geometry`] (atlas, pose) → [`targets`] (3D ligament
//! forces under displacements, Section 2.3) → [`calibration`] (planar stiffness fit, Eq. 10) →
//! [`statics`] (equilibrium, Eq. 19, and moment sweeps) → [`experiment`] → [`export`].
//! [`model`] holds the elements (ligament laws, cables, Hertz contacts) and [`solver`] the
//! least-squares machinery.

pub mod calibration;
pub mod certify;
pub mod error;
pub mod experiment;
pub mod export;
pub mod geometry;
pub mod identify;
pub mod model;
pub mod solver;
pub mod statics;
pub mod studies;
pub mod targets;

pub use error::{Error, Result};
