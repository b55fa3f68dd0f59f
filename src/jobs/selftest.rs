//! `talus selftest`: the least-squares solver certified on the NIST StRD datasets and the
//! Moré–Garbow–Hillstrom problems.

use std::path::Path;

use crate::certify::mgh::{self, MghRow};
use crate::certify::nist::{certification_solver, NistRow};
use crate::certify::{mgh_table, nist_passes, nist_table, run_nist, scipy_baseline_at_6_digits};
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

    /// The table, and SciPy's baseline where it is known.
    pub fn report(&self) -> String {
        let mut text = nist_table(&self.rows);
        if let Some((good, all)) = self.scipy_at_6_digits {
            text.push_str(&format!("SciPy curve_fit with defaults (scipy-baseline.csv, not certified): {good}/{all} runs reach >= 6 digits in the parameters\n"));
        }
        text
    }

    /// The runs below the thresholds, as one sentence; None when all pass.
    pub fn failure(&self) -> Option<String> {
        missed(&self.failed(), "NIST run(s) below the thresholds")
    }
}

/// The MGH certification: a row per problem.
#[derive(Debug)]
pub struct MghOutcome {
    /// Iterations, the minimum reached and termination per problem.
    pub rows: Vec<MghRow>,
}

impl MghOutcome {
    /// The problems whose known minimum was missed.
    pub fn failed(&self) -> Vec<String> {
        self.rows.iter().filter(|r| !r.reached).map(|r| r.name.clone()).collect()
    }

    /// The table.
    pub fn report(&self) -> String {
        mgh_table(&self.rows)
    }

    /// The problems missed, as one sentence; None when all are reached.
    pub fn failure(&self) -> Option<String> {
        missed(&self.failed(), "MGH problem(s) missed")
    }
}

fn missed(failed: &[String], what: &str) -> Option<String> {
    (!failed.is_empty()).then(|| format!("{} {what}: {}", failed.len(), failed.join(", ")))
}

/// Certifies the solver on the 27 NIST StRD datasets from both starts: the bundled copies, or
/// the `.dat` files of `dir`.
pub fn nist(dir: Option<&Path>) -> Result<NistOutcome> {
    Ok(NistOutcome { rows: run_nist(dir)?, scipy_at_6_digits: scipy_baseline_at_6_digits(dir).ok() })
}

/// Certifies the solver on the Moré–Garbow–Hillstrom problems from their standard starts.
pub fn mgh() -> Result<MghOutcome> {
    let rows = mgh::problems().iter().map(|p| mgh::certify(p, certification_solver())).collect::<Result<_>>()?;
    Ok(MghOutcome { rows })
}
