//! What a planar solve ends with: an accepted equilibrium and how it was reached, or a failure
//! with its reason (the reasons and methods are both statics' vocabulary, [`crate::equilibrium`]).
//! A leaf of the statics: the Newton solver
//! ([`super::equilibrium`]), the reduced problem at an angle ([`super::angle`]) and the scan
//! ([`super::bracket`]) all return these, and none of them imports another for them.

use nalgebra::{Matrix3, Vector3};

pub use crate::equilibrium::{FailureReason, Method};

/// An accepted equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equilibrium {
    /// The pose (θ \[rad\], px, py \[mm\]).
    pub q: Vector3<f64>,
    /// Residual loads there (ΣFx, ΣFy \[N\], ΣM \[N·mm\]).
    pub residual: Vector3<f64>,
    /// Jacobian at q: the tangent stiffness for the next load step's predictor.
    pub jacobian: Matrix3<f64>,
    /// Newton iterations.
    pub iterations: u32,
    /// Model evaluations.
    pub evaluations: u32,
    /// How it was found.
    pub method: Method,
}

/// A solve that did not reach the threshold, with the best point it found (never a result)
/// and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Failure {
    /// The best pose found; not an equilibrium.
    pub best_q: Vector3<f64>,
    /// |ΣFx| + |ΣFy| + |ΣM| there.
    pub best_residual_l1: f64,
    /// Newton iterations spent.
    pub iterations: u32,
    /// Model evaluations spent.
    pub evaluations: u32,
    /// Why no equilibrium was accepted.
    pub reason: FailureReason,
}
