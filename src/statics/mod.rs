//! Planar statics: the assembled model and its energy, equilibrium solves (Eq. 19), the
//! reduced problem at a prescribed angle, the reduced-moment scan, stability, and sweeps.

pub mod angle;
pub mod bracket;
pub mod equilibrium;
pub mod model;
pub mod stability;
pub mod sweep;
