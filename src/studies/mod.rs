//! Studies (TOML, experiments/): the whole pipeline (3D targets, calibration, sweeps) re-run
//! per sample of a design over named atlas parameters, in parallel, deterministic for any
//! thread count, streamed to disk and resumable.

pub mod analysis;
pub mod batch;
pub mod design;
pub mod row_sums;
pub mod stats;

mod file;
mod merge;
mod run;
mod shard;

pub use file::*;
pub use merge::*;
pub use run::*;
pub use shard::*;
