//! Certification of the least-squares solver on independent references: the NIST StRD
//! nonlinear-regression datasets and the Moré–Garbow–Hillstrom test problems.

pub mod mgh;
pub mod nist;

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};
use nist::{certification_solver, Dataset, NistRow, DATASETS};

/// Digits a certified run must match: parameters and RSS.
pub(crate) const MIN_LRE_VALUES: f64 = 6.0;
/// Digits a certified run must match: standard deviations.
pub(crate) const MIN_LRE_SD: f64 = 4.0;

/// Whether a NIST row meets the certification thresholds.
pub fn nist_passes(row: &NistRow) -> bool {
    let rss_ok = match row.lre_rss {
        Some(l) => l >= MIN_LRE_VALUES,
        None => row.rss.is_finite(),
    };
    row.min_lre_params >= MIN_LRE_VALUES && rss_ok && row.min_lre_sd >= MIN_LRE_SD && row.termination.converged()
}

/// All 27 datasets from both starts: the bundled copies, or those of `dir`.
pub fn run_nist(dir: Option<&Path>) -> Result<Vec<NistRow>> {
    let mut rows = Vec::with_capacity(54);
    for name in DATASETS {
        let data = match dir {
            Some(dir) => Dataset::from_file(&dir.join(format!("{name}.dat")))?,
            None => Dataset::bundled(name)?,
        };
        for start in [1, 2] {
            rows.push(nist::certify(&data, start, certification_solver())?);
        }
    }
    Ok(rows)
}

/// How many runs SciPy's defaults bring to ≥ 6 digits, from `scipy-baseline.csv` (not
/// certified): the bundled copy, or that of `dir`.
pub(crate) fn scipy_baseline_at_6_digits(dir: Option<&Path>) -> Result<(usize, usize)> {
    let (path, text) = match dir {
        Some(dir) => {
            let path = dir.join("scipy-baseline.csv");
            let text = crate::io::read_text(&path, "SciPy baseline CSV")?;
            (path, text)
        }
        None => (
            Path::new("data/nist-strd/scipy-baseline.csv").to_path_buf(),
            include_str!("../../data/nist-strd/scipy-baseline.csv").to_string(),
        ),
    };
    let body: String = text.lines().filter(|l| !l.starts_with('#')).map(|l| format!("{l}\n")).collect();
    let mut reader = csv::Reader::from_reader(body.as_bytes());
    let headers = reader
        .headers()
        .map_err(|e| Error::Parse { path: path.clone(), format: "CSV", message: e.to_string() })?
        .clone();
    let cols: Vec<usize> = ["curve_fit_lm_start1_min_lre", "curve_fit_lm_start2_min_lre"]
        .iter()
        .filter_map(|c| headers.iter().position(|h| h == *c))
        .collect();
    let (mut good, mut all) = (0, 0);
    for record in reader.records() {
        let record = record.map_err(|e| Error::Parse { path: path.clone(), format: "CSV", message: e.to_string() })?;
        for &c in &cols {
            all += 1;
            good += usize::from(record.get(c).and_then(|v| v.parse::<f64>().ok()).is_some_and(|v| v >= MIN_LRE_VALUES));
        }
    }
    Ok((good, all))
}

fn digits(v: Option<f64>) -> String {
    v.map_or("n/a*".into(), |v| format!("{v:.1}"))
}

/// The NIST table, one row per dataset and start.
pub(crate) fn nist_table(rows: &[NistRow]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<9} {:>5} {:>5} {:>6} {:>10} {:>7} {:>9}  {:<4} termination",
        "dataset", "start", "iter", "evals", "LRE param", "LRE RSS", "LRE sd", "pass"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:<9} {:>5} {:>5} {:>6} {:>10.1} {:>7} {:>9.1}  {:<4} {}",
            r.dataset,
            r.start,
            r.iterations,
            r.evaluations,
            r.min_lre_params,
            digits(r.lre_rss),
            r.min_lre_sd,
            if nist_passes(r) { "yes" } else { "NO" },
            r.termination.text()
        );
    }
    let passed = rows.iter().filter(|r| nist_passes(r)).count();
    let _ = writeln!(
        out,
        "\n{passed}/{} runs: parameters and RSS >= {MIN_LRE_VALUES} digits, standard deviations >= {MIN_LRE_SD} (LRE capped at 11)",
        rows.len()
    );
    let _ = writeln!(
        out,
        "* Lanczos1: the certified RSS (1.43e-25) is below the resolution of the data once read into doubles \
         (each y is rounded by up to 1.1e-16 relative, about 0.2 % of a residual), so its RSS is not graded by LRE \
         and its standard deviations are graded with the certified residual variance, i.e. on (J^T J)^-1 alone."
    );
    out
}

/// The MGH table, one row per problem.
pub(crate) fn mgh_table(rows: &[mgh::MghRow]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>2} {:<22} {:>5} {:>6} {:>13} {:>11} {:>6} {:>6}  {:<4} termination",
        "#", "problem", "iter", "evals", "F", "F* (MGH)", "LRE F", "LRE x", "ok"
    );
    for r in rows {
        let opt = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.1}"));
        let _ = writeln!(
            out,
            "{:>2} {:<22} {:>5} {:>6} {:>13.6e} {:>11.6e} {:>6} {:>6}  {:<4} {}{}",
            r.number,
            r.name,
            r.iterations,
            r.evaluations,
            r.f,
            r.f_star,
            opt(r.lre_f),
            opt(r.min_lre_x),
            if r.reached { "yes" } else { "NO" },
            r.termination.text(),
            if r.note.is_empty() { String::new() } else { format!("; {}", r.note) }
        );
    }
    let reached = rows.iter().filter(|r| r.reached).count();
    let _ = writeln!(
        out,
        "\n{reached}/{} problems reach the published minimum (F* to 5 of its ~6 published digits; F < {:e} where F* = 0)",
        rows.len(),
        mgh::ZERO_F
    );
    out
}
