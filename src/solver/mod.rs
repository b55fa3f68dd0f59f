//! Least-squares machinery: Levenberg–Marquardt through argmin's Executor, forward-mode
//! automatic differentiation (and the tangents of exact sensitivities), and fit statistics.

pub mod driver;
pub mod dual;
pub mod lm;
pub mod parameters;
pub mod random;
pub mod statistics;
pub(crate) mod svd;
pub mod tangent;
