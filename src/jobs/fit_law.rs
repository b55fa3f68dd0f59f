//! `talus fit-law`: a ligament law fitted to a user's tensile-test CSV.

use std::path::Path;

use super::refuse_input_as_output;
use crate::calibration::ligament::FitStatus;
use crate::calibration::tensile::{fit_law, LawFitReport, TensileData};
use crate::error::{Error, Result};
use crate::model::law::Law;
use crate::solver::driver::SolverSettings;

/// The data read and the fit's report.
#[derive(Debug)]
pub struct LawFitOutcome {
    /// The tensile-test points.
    pub data: TensileData,
    /// The fit: parameters, standard errors, statistics, termination.
    pub report: LawFitReport,
}

impl LawFitOutcome {
    /// The report `talus fit-law` prints: values, standard errors, correlation, statistics and
    /// termination (`name` names the data; `absolute_sigma` as the fit was asked).
    pub fn report(&self, name: &str, absolute_sigma: bool) -> String {
        crate::report::text::law_fit_report(name, &self.report, self.data.sigma.is_some(), absolute_sigma)
    }

    /// Why the fit cannot be used (not converged, non-physical, or its data leave it undetermined); None if it can.
    pub fn failure(&self) -> Option<String> {
        let f = &self.report.fit;
        (!f.status.usable() || f.status == FitStatus::Underdetermined)
            .then(|| format!("the fit cannot be used: {} ({})", f.status.text(), f.termination.text))
    }
}

/// How to fit a law to tensile data.
#[derive(Clone, Debug, Default)]
pub struct LawFitOptions {
    /// The law (Funk by default).
    pub law: Law,
    /// The starting (A, B); None reads one off the data.
    pub start: Option<[f64; 2]>,
    /// Take the `sigma_n` column as known standard deviations (covariance not scaled by the
    /// residual variance).
    pub absolute_sigma: bool,
    /// The least-squares solver.
    pub solver: SolverSettings,
}

/// Fits `options.law` to the CSV at `data` (`strain`, `force_n`, optional `sigma_n`); with
/// `out`, writes the report's JSON there.
pub fn fit_law_csv(data: &Path, options: &LawFitOptions, out: Option<&Path>) -> Result<LawFitOutcome> {
    if let Some(out) = out {
        refuse_input_as_output(&[out], &[data])?;
    }
    let points = TensileData::from_csv(data)?;
    if options.absolute_sigma && points.sigma.is_none() {
        return Err(Error::argument(
            "fit-law",
            "absolute_sigma",
            true,
            format!("takes the forces' standard deviations from a `sigma_n` column, which {} lacks", data.display()),
        ));
    }
    let report = fit_law(&points, options.law, options.start, &options.solver, options.absolute_sigma)?;
    if let Some(out) = out {
        crate::io::write_json(out, &report)?;
    }
    Ok(LawFitOutcome { data: points, report })
}
