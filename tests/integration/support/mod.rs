//! Helpers shared by the test files (and, through `#[path]`, by the examples).

pub mod campaign;
pub mod folder;
pub mod literal;
pub mod lm_crate;
pub mod reduced_scan;
pub mod svg;
