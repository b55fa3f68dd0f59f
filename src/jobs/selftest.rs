//! `talus selftest`: the least-squares solver certified on the NIST StRD datasets and the
//! Moré–Garbow–Hillstrom problems.

use std::path::Path;

use crate::certify::mgh::{self, MghRow};
use crate::certify::nist::{certification_solver, NistRow};
use crate::certify::{nist_passes, run_nist, scipy_baseline_at_6_digits};
use crate::error::Result;

/// The NIST certification: a row per dataset and start.
#[derive(Debug)]
pub struct NistOutcome {
    /// Iterations, digits reached and termination per run.
    pub rows: Vec<NistRow>,
    /// SciPy curve_fit's runs that reach 6 digits, of all (when the baseline file is there).
    pub scipy_at_6_digits: Option<(usize, usize)>,
}

impl NistOutcome {
    /// The runs below the thresholds, as `dataset start k`.
    pub fn failed(&self) -> Vec<String> {
        self.rows.iter().filter(|r| !nist_passes(r)).map(|r| format!("{} start {}", r.dataset, r.start)).collect()
    }
}

/// Certifies the solver on the 27 NIST StRD datasets from both starts: the bundled copies, or
/// the `.dat` files of `dir`.
pub fn nist(dir: Option<&Path>) -> Result<NistOutcome> {
    Ok(NistOutcome { rows: run_nist(dir)?, scipy_at_6_digits: scipy_baseline_at_6_digits(dir).ok() })
}

/// Certifies the solver on the Moré–Garbow–Hillstrom problems from their standard starts.
pub fn mgh() -> Result<Vec<MghRow>> {
    mgh::problems().iter().map(|p| mgh::certify(p, certification_solver())).collect()
}
