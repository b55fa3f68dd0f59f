//! A ligament law fitted to tensile-test data, and the law evaluated.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::{atlas::*, errors::*};
use talus::calibration::tensile::{fit_law as fit_law_rs, TensileData};
use talus::model::law::Law;
use talus::report::text;

/// Fits a ligament law to tensile-test points; returns the report's JSON (as `talus fit-law
/// --out` writes it) and its text (as `talus fit-law` prints it).
#[pyfunction]
#[pyo3(signature = (strain, force, sigma, law, start, absolute_sigma, solver, multistart, seed, projection, name))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn fit_law(
    py: Python<'_>,
    strain: PyReadonlyArray1<'_, f64>,
    force: PyReadonlyArray1<'_, f64>,
    sigma: Option<PyReadonlyArray1<'_, f64>>,
    law: &str,
    start: Option<[f64; 2]>,
    absolute_sigma: bool,
    solver: &str,
    multistart: u32,
    seed: u64,
    projection: bool,
    name: &str,
) -> PyResult<(String, String)> {
    let law: Law = parse_name("fit_law", "law", law, "funk, literal, blankevoort")?;
    let settings = solver_settings("fit_law", solver, multistart, seed, projection)?;
    let data = TensileData {
        name: name.to_string(),
        strain: strain.as_array().to_vec(),
        force: force.as_array().to_vec(),
        sigma: sigma.map(|s| s.as_array().to_vec()),
    };
    let report = py
        .detach(|| fit_law_rs(&data, law, start, &settings, absolute_sigma))
        .map_err(by_keyword("fit_law", &[("force_n", "force"), ("sigma_n", "sigma")]))?;
    let text = text::law_fit_report(name, &report, data.sigma.is_some(), absolute_sigma);
    Ok((serde_json::to_string(&report).expect("a report serialises"), text))
}

/// The force [N] of a ligament law with parameters (a, b) at each strain (a fraction).
#[pyfunction]
pub(crate) fn law_force<'py>(
    py: Python<'py>,
    law: &str,
    a: f64,
    b: f64,
    strain: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let law: Law = parse_name("law_force", "law", law, "funk, literal, blankevoort")?;
    Ok(PyArray1::from_vec(py, strain.as_array().iter().map(|&e| law.force([a, b], e)).collect()))
}
