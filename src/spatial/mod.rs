//! Spatial statics: the ankle of the atlas in six degrees of freedom, its ligaments as 3D
//! cables (the model the calibration's 3D targets come from) and its contacts as 3D Hertz
//! sphere pairs, under moment vectors and forces, with angle control and ligament sectioning.
//!
//! The elements' laws are the planar model's ([`crate::model::law`],
//! [`crate::model::contact::hertz_stiffness`]). Imports run one way: `pose` is a leaf; `model`
//! uses it; `equilibrium` (Newton and load continuation) uses both; `relax` (pseudo-transient
//! continuation, where continuation fails) uses `equilibrium`; `sensitivity` (the model over
//! any `Real`, and how an equilibrium moves with its numbers) uses `model` and `equilibrium`;
//! `sweep` uses them all.

pub mod equilibrium;
pub mod model;
pub mod pose;
pub mod relax;
pub mod sensitivity;
pub mod sweep;
