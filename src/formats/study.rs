//! A study's tables and figures, from its summary; and its design and outputs as SALib reads
//! them.

use std::path::Path;

use crate::error::Result;
use crate::io::stamp::{Layout, Stamp, TALUS_VERSION};
use crate::io::{csv_bytes, write_atomic, write_json};
use crate::studies::analysis::{Analysis, SampleRow, SobolIndex, SobolPair};
use crate::studies::design::Method;
use crate::studies::{Study, StudySummary};

/// A table: file name, header, rows.
pub type Table = (&'static str, Vec<&'static str>, Vec<Vec<String>>);

fn numbers(values: &[f64]) -> impl Iterator<Item = String> + '_ {
    values.iter().map(|v| v.to_string())
}

/// The columns of monte_carlo.csv.
const MONTE_CARLO_COLUMNS: [&str; 15] = [
    "output",
    "n",
    "mean",
    "mean_ci_low",
    "mean_ci_high",
    "std_dev",
    "std_dev_ci_low",
    "std_dev_ci_high",
    "p2.5",
    "p5",
    "p25",
    "p50",
    "p75",
    "p95",
    "p97.5",
];

/// The columns of morris.csv.
const MORRIS_COLUMNS: [&str; 13] = [
    "output",
    "factor",
    "n",
    "mu",
    "mu_star",
    "mu_star_ci_low",
    "mu_star_ci_high",
    "sigma",
    "mu_range",
    "mu_star_range",
    "mu_star_range_ci_low",
    "mu_star_range_ci_high",
    "sigma_range",
];

/// The method's tables: oat.csv, monte_carlo.csv, morris.csv, local.csv, or sobol.csv (and
/// sobol_s2.csv with second order).
pub fn tables(analysis: &Analysis) -> Vec<Table> {
    match analysis {
        Analysis::OneAtATime { effects } => vec![(
            "oat.csv",
            vec!["output", "parameter", "base", "plus", "minus", "per_unit", "swing"],
            effects
                .iter()
                .map(|e| {
                    let mut r = vec![e.output.clone(), e.parameter.clone()];
                    r.extend(numbers(&[e.base, e.plus, e.minus, e.per_unit, e.swing]));
                    r
                })
                .collect(),
        )],
        Analysis::Local { derivatives } => vec![(
            "local.csv",
            vec!["output", "parameter", "base", "value", "derivative", "per_scale", "elasticity"],
            derivatives
                .iter()
                .map(|d| {
                    let mut r = vec![d.output.clone(), d.parameter.clone()];
                    r.extend(numbers(&[d.base, d.value, d.derivative, d.per_scale, d.elasticity.unwrap_or(f64::NAN)]));
                    r
                })
                .collect(),
        )],
        Analysis::MonteCarlo { statistics } => vec![(
            "monte_carlo.csv",
            MONTE_CARLO_COLUMNS.to_vec(),
            statistics
                .iter()
                .map(|s| {
                    let mut r = vec![s.output.clone(), s.n.to_string()];
                    r.extend(numbers(&[s.mean, s.mean_ci.low, s.mean_ci.high]));
                    r.extend(numbers(&[s.std_dev, s.std_dev_ci.low, s.std_dev_ci.high]));
                    r.extend(numbers(&s.percentiles));
                    r
                })
                .collect(),
        )],
        Analysis::Morris { measures } => vec![(
            "morris.csv",
            MORRIS_COLUMNS.to_vec(),
            measures
                .iter()
                .map(|m| {
                    let mut r = vec![m.output.clone(), m.parameter.clone(), m.n.to_string()];
                    r.extend(numbers(&[m.mu, m.mu_star, m.mu_star_ci.low, m.mu_star_ci.high, m.sigma]));
                    r.extend(numbers(&[
                        m.mu_range,
                        m.mu_star_range,
                        m.mu_star_range_ci.low,
                        m.mu_star_range_ci.high,
                        m.sigma_range,
                    ]));
                    r
                })
                .collect(),
        )],
        Analysis::Sobol { indices, pairs } => sobol_tables(indices, pairs),
    }
}

/// sobol.csv, and sobol_s2.csv when the design has second-order pairs.
fn sobol_tables(indices: &[SobolIndex], pairs: &[SobolPair]) -> Vec<Table> {
    let mut t = vec![(
        "sobol.csv",
        vec!["output", "factor", "n", "S1", "S1_ci_low", "S1_ci_high", "ST", "ST_ci_low", "ST_ci_high"],
        indices
            .iter()
            .map(|x| {
                let mut r = vec![x.output.clone(), x.parameter.clone(), x.n.to_string()];
                r.extend(numbers(&[x.first_order, x.first_order_ci.low, x.first_order_ci.high]));
                r.extend(numbers(&[x.total_order, x.total_order_ci.low, x.total_order_ci.high]));
                r
            })
            .collect(),
    )];
    if !pairs.is_empty() {
        t.push((
            "sobol_s2.csv",
            vec!["output", "factor_1", "factor_2", "n", "S2", "S2_ci_low", "S2_ci_high"],
            pairs
                .iter()
                .map(|p| {
                    let mut r = vec![p.output.clone(), p.first.clone(), p.second.clone(), p.n.to_string()];
                    r.extend(numbers(&[p.second_order, p.second_order_ci.low, p.second_order_ci.high]));
                    r
                })
                .collect(),
        ));
    }
    t
}

/// The method's tables of a study's summary (its figures are [`crate::report::draw_study`]'s).
pub fn write_study(out: &Path, summary: &StudySummary) -> Result<()> {
    for (name, header, rows) in tables(&summary.analysis) {
        write_atomic(&out.join(name), &csv_bytes(&header, rows))?;
    }
    Ok(())
}

/// The layout of salib/problem.json.
pub(crate) const SALIB_PROBLEM: Layout = Layout { name: "salib-problem", version: 1 };

/// salib/problem.json: SALib's problem dictionary (SALib reads its keys and ignores the stamp).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub(crate) struct SalibProblem {
    /// Its layout ([`SALIB_PROBLEM`]) and the talus that wrote it.
    #[serde(flatten)]
    pub stamp: Stamp,
    /// How many parameters.
    pub num_vars: usize,
    /// Their names, as in samples.csv.
    pub names: Vec<String>,
    /// Each parameter's perturbation range (±scale).
    pub bounds: Vec<[f64; 2]>,
    /// Each parameter's group, for a grouped design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<Vec<String>>,
}

/// The folder `--export-salib` writes under a study's output folder.
pub(crate) const SALIB_DIR: &str = "salib";

/// Writes `out/salib/`: problem.json (SALib's problem: names, bounds of the perturbations,
/// groups), X.txt (the design, a row per sample in SALib's row order, as `np.loadtxt` reads
/// it), Y.txt (a column per output; NaN for a failed sample) and analyze.py, which runs
/// SALib's analyser of the method on them. Morris and Sobol only.
pub(crate) fn write_salib(out: &Path, study: &Study, rows: &[SampleRow]) -> Result<()> {
    let dir = out.join(SALIB_DIR);
    std::fs::create_dir_all(&dir).map_err(|e| crate::Error::io(&dir, "cannot create folder", e))?;
    let (parameters, outputs) = study.names();
    let design = &study.design;
    let mut groups = vec![String::new(); parameters.len()];
    for (f, members) in design.groups.iter().enumerate() {
        for &p in members {
            groups[p] = study.factors[f].clone();
        }
    }
    let grouped = design.groups.iter().any(|m| m.len() > 1);
    let problem = SalibProblem {
        stamp: SALIB_PROBLEM.stamp(),
        num_vars: parameters.len(),
        bounds: design.scales.iter().map(|s| [-s, *s]).collect(),
        names: parameters.clone(),
        groups: grouped.then_some(groups),
    };
    write_json(&dir.join("problem.json"), &problem)?;
    let mut x = format!(
        "# talus {TALUS_VERSION} study {}: one row of perturbations per sample ({})\n",
        study.file.name,
        parameters.join(" ")
    );
    let mut y = format!("# {}\n", outputs.join(" "));
    for (i, row) in rows.iter().enumerate() {
        x.push_str(&design.point(i).iter().map(|v| v.to_string()).collect::<Vec<_>>().join(" "));
        x.push('\n');
        y.push_str(&row.outputs.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(" "));
        y.push('\n');
    }
    write_atomic(&dir.join("X.txt"), x.as_bytes())?;
    write_atomic(&dir.join("Y.txt"), y.as_bytes())?;
    let call = match design.method {
        Method::Sobol => format!(
            "sobol.analyze(problem, y, calc_second_order={}, num_resamples={}, seed={})",
            if design.second_order { "True" } else { "False" },
            study.file.bootstrap,
            design.seed
        ),
        _ => format!(
            "morris.analyze(problem, X, y, num_levels={}, num_resamples={}, seed={})",
            design.levels, study.file.bootstrap, design.seed
        ),
    };
    let module = if design.method == Method::Sobol { "sobol" } else { "morris" };
    let script = format!(
        r#""""SALib's analysis of talus study `{name}` (written with the study, as its SALib export).

Point estimates equal talus's {table} to rounding when every sample succeeded: talus analyses
only the complete rows, SALib cannot skip a NaN. Confidence intervals differ by construction:
SALib's are normal approximations (1.96 bootstrap standard deviations), talus's percentile
bootstraps of its own resamples.
"""
import json
import pathlib

import numpy as np
from SALib.analyze import {module}

here = pathlib.Path(__file__).parent
problem = json.loads((here / "problem.json").read_text())
X = np.loadtxt(here / "X.txt", ndmin=2)
Y = np.loadtxt(here / "Y.txt", ndmin=2)
outputs = {outputs:?}
for j, output in enumerate(outputs):
    y = Y[:, j]
    print(output)
    print({call})
"#,
        name = study.file.name,
        table = if design.method == Method::Sobol { "sobol.csv" } else { "morris.csv (its `_range` columns)" },
    );
    write_atomic(&dir.join("analyze.py"), script.as_bytes())?;
    Ok(())
}
