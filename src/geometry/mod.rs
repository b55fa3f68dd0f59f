//! Geometry: the atlas file, the anatomy it must respect and the priors it is measured against,
//! named parameters and the planar pose.

pub mod anatomy;
pub mod atlas;
pub mod osim;
pub mod parameter;
pub mod pattern;
pub mod pose;
pub mod priors;
