//! Geometry: the atlas file, named parameters and the planar pose.

pub mod atlas;
pub mod osim;
pub mod parameter;
pub mod pattern;
pub mod pose;
