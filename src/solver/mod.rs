//! Least-squares solvers, run through argmin's Executor.

pub mod lm;
