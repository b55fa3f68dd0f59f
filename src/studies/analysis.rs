//! What a study's samples say: one-at-a-time effects (for tornado plots), Monte Carlo
//! statistics, Morris μ*/σ and Sobol indices, with percentile-bootstrap intervals.

use serde::{Deserialize, Serialize};

use super::design::{Design, Method};
use super::stats::{bootstrap, mean, mean_of, percentile, std_dev, std_dev_of, Interval};

/// How a sample ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleStatus {
    /// Every output has its value.
    Ok,
    /// Some outputs depend on load steps that were not accepted (NaN); the rest are kept.
    Partial,
    /// Nothing could be evaluated.
    Failed,
}

/// One evaluated sample as read back from samples.csv; unavailable outputs are NaN.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleRow {
    /// Index in the design.
    pub index: usize,
    /// ok, partial or failed.
    pub status: SampleStatus,
    /// Why not ok.
    pub message: String,
    /// One value per output, NaN where unavailable.
    pub outputs: Vec<f64>,
}

/// One parameter's one-at-a-time effect on one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OatEffect {
    /// The output.
    pub output: String,
    /// The parameter perturbed.
    pub parameter: String,
    /// The output at the atlas.
    pub base: f64,
    /// With the parameter at +scale.
    pub plus: f64,
    /// With the parameter at −scale.
    pub minus: f64,
    /// (plus − minus) / (2 scale): change per unit of the parameter (per mm for coordinates).
    pub per_unit: f64,
    /// max(|plus − base|, |minus − base|), the tornado's sort key.
    pub swing: f64,
}

/// Monte Carlo statistics of one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct McStats {
    /// The output.
    pub output: String,
    /// Samples with a value.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Bootstrap interval of the mean (95 %).
    pub mean_ci: Interval,
    /// Standard deviation.
    pub std_dev: f64,
    /// Bootstrap interval of the standard deviation (95 %).
    pub std_dev_ci: Interval,
    /// 2.5, 5, 25, 50, 75, 95 and 97.5 %.
    pub percentiles: [f64; 7],
}

/// Morris measures of one parameter on one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MorrisMeasure {
    /// The output.
    pub output: String,
    /// The parameter.
    pub parameter: String,
    /// Trajectories whose two points both succeeded.
    pub n: usize,
    /// Mean elementary effect (per unit of the parameter).
    pub mu: f64,
    /// Mean of |elementary effect|, μ*.
    pub mu_star: f64,
    /// Bootstrap interval of μ* (95 %).
    pub mu_star_ci: Interval,
    /// Standard deviation of the elementary effects, σ.
    pub sigma: f64,
}

/// Sobol indices of one parameter on one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SobolIndex {
    /// The output.
    pub output: String,
    /// The parameter.
    pub parameter: String,
    /// Rows of the Saltelli design whose k + 2 samples all succeeded.
    pub n: usize,
    /// First-order index S1.
    pub first_order: f64,
    /// Bootstrap interval of S1 (95 %).
    pub first_order_ci: Interval,
    /// Total-order index ST.
    pub total_order: f64,
    /// Bootstrap interval of ST (95 %).
    pub total_order_ci: Interval,
}

/// The results of a study, by method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "kebab-case")]
pub enum Analysis {
    /// One-at-a-time.
    OneAtATime {
        /// Per output and parameter, the effect of ±scale.
        effects: Vec<OatEffect>,
    },
    /// Monte Carlo.
    MonteCarlo {
        /// Per output, mean, spread and percentiles.
        statistics: Vec<McStats>,
    },
    /// Morris elementary effects.
    Morris {
        /// Per output and parameter, μ, μ* and σ.
        measures: Vec<MorrisMeasure>,
    },
    /// Sobol indices (Saltelli sampling).
    Sobol {
        /// Per output and parameter, S1 and ST.
        indices: Vec<SobolIndex>,
    },
}

const PCTS: [f64; 7] = [2.5, 5.0, 25.0, 50.0, 75.0, 95.0, 97.5];

/// Analyses the rows of a design (rows in index order, all of the design present).
pub fn analyse(
    design: &Design,
    rows: &[SampleRow],
    parameters: &[String],
    outputs: &[String],
    resamples: usize,
) -> Analysis {
    let k = parameters.len();
    let value = |i: usize, o: usize| rows[i].outputs[o];
    match design.method {
        Method::OneAtATime => {
            let mut effects = Vec::new();
            for (o, out) in outputs.iter().enumerate() {
                let mut per_output: Vec<OatEffect> = (0..k)
                    .map(|p| {
                        let (base, plus, minus) = (value(0, o), value(1 + 2 * p, o), value(2 + 2 * p, o));
                        OatEffect {
                            output: out.clone(),
                            parameter: parameters[p].clone(),
                            base,
                            plus,
                            minus,
                            per_unit: (plus - minus) / (2.0 * design.scales[p]),
                            swing: (plus - base).abs().max((minus - base).abs()),
                        }
                    })
                    .collect();
                per_output.sort_by(|a, b| b.swing.total_cmp(&a.swing).then(a.parameter.cmp(&b.parameter)));
                effects.extend(per_output);
            }
            Analysis::OneAtATime { effects }
        }
        Method::MonteCarlo => Analysis::MonteCarlo {
            statistics: outputs
                .iter()
                .enumerate()
                .map(|(o, out)| {
                    let v: Vec<f64> = (0..rows.len()).map(|i| value(i, o)).filter(|x| x.is_finite()).collect();
                    let mut sorted = v.clone();
                    sorted.sort_by(f64::total_cmp);
                    let seed = design.seed ^ (o as u64).wrapping_mul(0x9E37);
                    let [mean_ci, std_dev_ci] = bootstrap(v.len(), resamples, seed, |idx| {
                        let resample = idx.iter().map(|&i| v[i]);
                        [mean_of(resample.clone()), std_dev_of(resample)]
                    });
                    McStats {
                        output: out.clone(),
                        n: v.len(),
                        mean: mean(&v),
                        mean_ci,
                        std_dev: std_dev(&v),
                        std_dev_ci,
                        percentiles: PCTS.map(|p| percentile(&sorted, p)),
                    }
                })
                .collect(),
        },
        Method::Morris => {
            let mut measures = Vec::new();
            for (o, out) in outputs.iter().enumerate() {
                // Elementary effects per factor, one per trajectory.
                let mut ee: Vec<Vec<f64>> = vec![Vec::new(); k];
                for t in 0..design.samples {
                    let tr = design.trajectory(t);
                    for (j, &f) in tr.order.iter().enumerate() {
                        let (a, b) = (value(t * (k + 1) + j, o), value(t * (k + 1) + j + 1, o));
                        let e = (b - a) / (tr.sign[f] * tr.delta * 2.0 * design.scales[f]);
                        if e.is_finite() {
                            ee[f].push(e);
                        }
                    }
                }
                for (p, e) in ee.iter().enumerate() {
                    let abs: Vec<f64> = e.iter().map(|x| x.abs()).collect();
                    let seed = design.seed ^ ((o * k + p) as u64).wrapping_mul(0x9E37);
                    measures.push(MorrisMeasure {
                        output: out.clone(),
                        parameter: parameters[p].clone(),
                        n: e.len(),
                        mu: mean(e),
                        mu_star: mean(&abs),
                        mu_star_ci: bootstrap(abs.len(), resamples, seed, |idx| [mean_of(idx.iter().map(|&i| abs[i]))])
                            [0],
                        sigma: std_dev(e),
                    });
                }
            }
            Analysis::Morris { measures }
        }
        Method::Sobol => {
            let mut indices = Vec::new();
            for (o, out) in outputs.iter().enumerate() {
                let complete: Vec<usize> = (0..design.samples)
                    .filter(|&r| (0..k + 2).all(|s| value(r * (k + 2) + s, o).is_finite()))
                    .collect();
                let f = |r: usize, s: usize| value(r * (k + 2) + s, o);
                // Total variance over the A and B outputs of the rows used.
                let variance = |rs: &[usize]| {
                    let all: Vec<f64> = rs.iter().flat_map(|&r| [f(r, 0), f(r, 1)]).collect();
                    std_dev(&all).powi(2)
                };
                // Saltelli 2010 first order, with f_B centred on the mean of the A and B outputs
                // (the same expectation, without the cancellation a large mean causes); Jansen
                // 1999 total order.
                let s1 = |rs: &[usize], j: usize| {
                    let centre = rs.iter().map(|&r| f(r, 0) + f(r, 1)).sum::<f64>() / (2 * rs.len()) as f64;
                    rs.iter().map(|&r| (f(r, 1) - centre) * (f(r, 2 + j) - f(r, 0))).sum::<f64>()
                        / rs.len() as f64
                        / variance(rs)
                };
                let st = |rs: &[usize], j: usize| {
                    rs.iter().map(|&r| (f(r, 0) - f(r, 2 + j)).powi(2)).sum::<f64>()
                        / (2.0 * rs.len() as f64)
                        / variance(rs)
                };
                for (j, parameter) in parameters.iter().enumerate() {
                    let seed = design.seed ^ ((o * k + j) as u64).wrapping_mul(0x9E37);
                    let [first_order_ci, total_order_ci] = bootstrap(complete.len(), resamples, seed, |idx| {
                        let rows: Vec<usize> = idx.iter().map(|&i| complete[i]).collect();
                        [s1(&rows, j), st(&rows, j)]
                    });
                    indices.push(SobolIndex {
                        output: out.clone(),
                        parameter: parameter.clone(),
                        n: complete.len(),
                        first_order: s1(&complete, j),
                        first_order_ci,
                        total_order: st(&complete, j),
                        total_order_ci,
                    });
                }
            }
            Analysis::Sobol { indices }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::design::Distribution;

    /// An additive test: y = 100 + 4 x1 + 2 x2 + 0 x3 on uniform ±1 has S1 = ST = (16, 4, 0) / 20;
    /// the offset of 100 (a mean far above the spread, as a range of motion has) must not matter.
    #[test]
    fn sobol_indices_of_an_additive_function() {
        let design = Design {
            method: Method::Sobol,
            scales: vec![1.0; 3],
            seed: 3,
            samples: 4000,
            distribution: Distribution::Uniform,
            levels: 4,
        };
        let rows: Vec<SampleRow> = (0..design.len())
            .map(|i| {
                let x = design.point(i);
                SampleRow {
                    index: i,
                    status: SampleStatus::Ok,
                    message: String::new(),
                    outputs: vec![100.0 + 4.0 * x[0] + 2.0 * x[1]],
                }
            })
            .collect();
        let params: Vec<String> = ["x1", "x2", "x3"].map(String::from).into();
        let Analysis::Sobol { indices } = analyse(&design, &rows, &params, &["y".into()], 50) else { panic!() };
        for (ix, expect) in indices.iter().zip([0.8, 0.2, 0.0]) {
            assert!((ix.first_order - expect).abs() < 0.05, "{ix:?}");
            assert!((ix.total_order - expect).abs() < 0.05, "{ix:?}");
            assert!(ix.first_order_ci.low <= ix.first_order && ix.first_order <= ix.first_order_ci.high);
        }
    }

    #[test]
    fn morris_of_a_linear_function_is_its_slopes() {
        let design = Design {
            method: Method::Morris,
            scales: vec![1.0, 2.0],
            seed: 1,
            samples: 10,
            distribution: Distribution::Uniform,
            levels: 4,
        };
        let rows: Vec<SampleRow> = (0..design.len())
            .map(|i| {
                let x = design.point(i);
                SampleRow {
                    index: i,
                    status: SampleStatus::Ok,
                    message: String::new(),
                    outputs: vec![3.0 * x[0] - 0.5 * x[1]],
                }
            })
            .collect();
        let Analysis::Morris { measures } = analyse(&design, &rows, &["a".into(), "b".into()], &["y".into()], 20)
        else {
            panic!()
        };
        assert!((measures[0].mu - 3.0).abs() < 1e-12 && (measures[0].mu_star - 3.0).abs() < 1e-12);
        assert!((measures[1].mu + 0.5).abs() < 1e-12 && measures[1].sigma.abs() < 1e-12);
    }
}
