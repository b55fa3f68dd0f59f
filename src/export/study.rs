//! A study's tables and figures, from its summary.

use std::path::Path;

use crate::error::Result;
use crate::io::{csv_bytes, write_atomic};
use crate::studies::analysis::Analysis;
use crate::studies::StudySummary;

/// The method's table (oat.csv, monte_carlo.csv, morris.csv or sobol.csv) and, with the
/// `plots` feature, the figures of a study's summary.
pub fn write_study(out: &Path, summary: &StudySummary) -> Result<()> {
    let (name, header, rows): (&str, Vec<&str>, Vec<Vec<String>>) = match &summary.analysis {
        Analysis::OneAtATime { effects } => (
            "oat.csv",
            vec!["output", "parameter", "base", "plus", "minus", "per_unit", "swing"],
            effects
                .iter()
                .map(|e| {
                    vec![
                        e.output.clone(),
                        e.parameter.clone(),
                        e.base.to_string(),
                        e.plus.to_string(),
                        e.minus.to_string(),
                        e.per_unit.to_string(),
                        e.swing.to_string(),
                    ]
                })
                .collect(),
        ),
        Analysis::MonteCarlo { statistics } => (
            "monte_carlo.csv",
            vec![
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
            ],
            statistics
                .iter()
                .map(|s| {
                    let mut r = vec![
                        s.output.clone(),
                        s.n.to_string(),
                        s.mean.to_string(),
                        s.mean_ci.low.to_string(),
                        s.mean_ci.high.to_string(),
                    ];
                    r.extend([s.std_dev, s.std_dev_ci.low, s.std_dev_ci.high].map(|v| v.to_string()));
                    r.extend(s.percentiles.map(|v| v.to_string()));
                    r
                })
                .collect(),
        ),
        Analysis::Morris { measures } => (
            "morris.csv",
            vec!["output", "parameter", "n", "mu", "mu_star", "mu_star_ci_low", "mu_star_ci_high", "sigma"],
            measures
                .iter()
                .map(|m| {
                    vec![
                        m.output.clone(),
                        m.parameter.clone(),
                        m.n.to_string(),
                        m.mu.to_string(),
                        m.mu_star.to_string(),
                        m.mu_star_ci.low.to_string(),
                        m.mu_star_ci.high.to_string(),
                        m.sigma.to_string(),
                    ]
                })
                .collect(),
        ),
        Analysis::Sobol { indices } => (
            "sobol.csv",
            vec!["output", "parameter", "n", "S1", "S1_ci_low", "S1_ci_high", "ST", "ST_ci_low", "ST_ci_high"],
            indices
                .iter()
                .map(|x| {
                    let mut r = vec![x.output.clone(), x.parameter.clone(), x.n.to_string()];
                    r.extend(
                        [
                            x.first_order,
                            x.first_order_ci.low,
                            x.first_order_ci.high,
                            x.total_order,
                            x.total_order_ci.low,
                            x.total_order_ci.high,
                        ]
                        .map(|v| v.to_string()),
                    );
                    r
                })
                .collect(),
        ),
    };
    write_atomic(&out.join(name), &csv_bytes(&header, rows))?;
    #[cfg(feature = "plots")]
    super::figures::draw_study(out, summary)?;
    Ok(())
}
