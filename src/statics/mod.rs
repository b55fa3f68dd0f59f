//! Planar statics: the assembled model, equilibrium solves (Eq. 19) and moment sweeps.

pub mod equilibrium;
pub mod model;
pub mod sweep;
