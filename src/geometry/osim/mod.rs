//! OpenSim models (.osim): the force expressions talus writes and reads, and an atlas read
//! from a model's ligament path points and body frames.
//!
//! OpenSim works in m, N and Pa; an atlas in mm, N and MPa. A model's neutral pose is its
//! default coordinate values: every attachment is expressed in the TFS body's frame there
//! (TCS points too, since the TCS frame equals the TFS frame at neutral).

/// Millimetres per metre: atlas lengths are in mm, OpenSim's in m.
pub(crate) const MM_PER_M: f64 = 1000.0;

/// Pascals per megapascal: atlas moduli are in MPa, OpenSim's in Pa.
pub(crate) const PA_PER_MPA: f64 = 1e6;

mod expression;
mod import;

pub use expression::ForceExpression;
pub use import::{import_atlas, ImportOptions, ImportedAtlas};
