//! Least-squares machinery: Levenberg–Marquardt through argmin's Executor, forward-mode
//! automatic differentiation, and fit statistics.

pub mod dual;
pub mod fit;
pub mod lm;
pub mod parameters;
pub mod random;
pub mod statistics;
pub mod svd;
