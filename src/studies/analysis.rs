//! What a study's samples say: one-at-a-time effects (for tornado plots), Monte Carlo
//! statistics, Morris μ*/σ and Sobol indices, with percentile-bootstrap intervals.

use serde::{Deserialize, Serialize};

use super::design::{Design, Method};
use super::stats::{
    bootstrap, bootstrap_all, bootstrap_seed, mean, mean_of, percentile, population_std_dev, std_dev, std_dev_of,
    Interval,
};

/// How a sample ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleStatus {
    /// Every output has its value.
    Ok,
    /// Some outputs depend on load steps that were not accepted (NaN); the rest are kept.
    Partial,
    /// Nothing could be evaluated.
    Failed,
    /// The perturbed atlas breaks a rule of the atlas format (an attachment past the margin
    /// on the wrong side, a sphere pair that no longer nests): outside the model's domain, not
    /// a failure of the solvers. No output.
    Refused,
}

impl SampleStatus {
    /// The word samples.csv writes for it.
    pub fn name(self) -> &'static str {
        match self {
            SampleStatus::Ok => "ok",
            SampleStatus::Partial => "partial",
            SampleStatus::Failed => "failed",
            SampleStatus::Refused => "refused",
        }
    }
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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

/// One exact derivative of an output by a parameter at the atlas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LocalDerivative {
    /// The output.
    pub output: String,
    /// The parameter.
    pub parameter: String,
    /// The output at the atlas.
    pub base: f64,
    /// The parameter's atlas value.
    pub value: f64,
    /// ∂output/∂parameter (per mm for coordinates).
    pub derivative: f64,
    /// derivative × scale: the linear change for a +scale move, comparable to a one-at-a-time
    /// study's plus − base.
    pub per_scale: f64,
    /// derivative × value / base, the relative change per relative change; None where the
    /// output or the parameter is zero at the atlas.
    pub elasticity: Option<f64>,
}

/// A local study's analysis from its Jacobian (outputs × parameters) at the atlas, whose
/// outputs are `base` and parameters `values`.
pub fn local(
    jacobian: &nalgebra::DMatrix<f64>,
    base: &[f64],
    outputs: &[String],
    parameters: &[String],
    values: &[f64],
    scales: &[f64],
) -> Analysis {
    let mut derivatives = Vec::new();
    for (o, output) in outputs.iter().enumerate() {
        let mut per_output: Vec<LocalDerivative> = parameters
            .iter()
            .enumerate()
            .map(|(p, parameter)| {
                let d = jacobian[(o, p)];
                LocalDerivative {
                    output: output.clone(),
                    parameter: parameter.clone(),
                    base: base[o],
                    value: values[p],
                    derivative: d,
                    per_scale: d * scales[p],
                    elasticity: (base[o] != 0.0 && values[p] != 0.0).then(|| d * values[p] / base[o]),
                }
            })
            .collect();
        per_output.sort_by(|a, b| b.per_scale.abs().total_cmp(&a.per_scale.abs()).then(a.parameter.cmp(&b.parameter)));
        derivatives.extend(per_output);
    }
    Analysis::Local { derivatives }
}

/// Monte Carlo statistics of one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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

/// Morris measures of one factor on one output, in two conventions: per unit of the parameter
/// (per mm of a coordinate; μ, μ*, σ) and per unit of the factor's range scaled to [0, 1], as
/// SALib reports them (μ* × 2 scale; `_range`). A group of several parameters has no sign and no
/// single unit, so only its `mu_star_range` (SALib's group μ*) is defined; the rest are NaN.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct MorrisMeasure {
    /// The output.
    pub output: String,
    /// The factor: a parameter, or a group's name.
    pub parameter: String,
    /// Trajectories whose two points both succeeded.
    pub n: usize,
    /// Mean elementary effect, per unit of the parameter.
    pub mu: f64,
    /// Mean of |elementary effect|, μ*, per unit of the parameter.
    pub mu_star: f64,
    /// Bootstrap interval of μ* (95 %).
    pub mu_star_ci: Interval,
    /// Standard deviation of the elementary effects, σ, per unit of the parameter.
    pub sigma: f64,
    /// μ per unit of the range (SALib's `mu`).
    pub mu_range: f64,
    /// μ* per unit of the range (SALib's `mu_star`).
    pub mu_star_range: f64,
    /// Bootstrap interval of `mu_star_range` (95 %).
    pub mu_star_range_ci: Interval,
    /// σ per unit of the range (SALib's `sigma`).
    pub sigma_range: f64,
}

/// Sobol first- and total-order indices of one factor on one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SobolIndex {
    /// The output.
    pub output: String,
    /// The factor: a parameter, or a group's name.
    pub parameter: String,
    /// Rows of the Saltelli design whose samples all succeeded.
    pub n: usize,
    /// First-order index S1 (Saltelli 2010).
    pub first_order: f64,
    /// Bootstrap interval of S1 (95 %).
    pub first_order_ci: Interval,
    /// Total-order index ST (Jansen 1999).
    pub total_order: f64,
    /// Bootstrap interval of ST (95 %).
    pub total_order_ci: Interval,
}

impl SobolIndex {
    /// "S1 v [low, high]  ST v [low, high]" with `digits` decimals.
    pub fn text(&self, digits: usize) -> String {
        let (a, b) = (self.first_order_ci, self.total_order_ci);
        format!(
            "S1 {:.*} [{:.*}, {:.*}]  ST {:.*} [{:.*}, {:.*}]",
            digits,
            self.first_order,
            digits,
            a.low,
            digits,
            a.high,
            digits,
            self.total_order,
            digits,
            b.low,
            digits,
            b.high
        )
    }
}

/// The second-order index of two factors on one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SobolPair {
    /// The output.
    pub output: String,
    /// The first factor.
    pub first: String,
    /// The second factor.
    pub second: String,
    /// Rows of the Saltelli design whose samples all succeeded.
    pub n: usize,
    /// Second-order index S2 (Saltelli 2002).
    pub second_order: f64,
    /// Bootstrap interval of S2 (95 %).
    pub second_order_ci: Interval,
}

/// The results of a study, by method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
        /// Per output and factor, μ, μ* and σ.
        measures: Vec<MorrisMeasure>,
    },
    /// Exact local derivatives at the atlas.
    Local {
        /// Per output and parameter, ∂output/∂parameter, sorted per output by |per_scale|.
        derivatives: Vec<LocalDerivative>,
    },
    /// Sobol indices (Saltelli sampling).
    Sobol {
        /// Per output and factor, S1 and ST.
        indices: Vec<SobolIndex>,
        /// Per output and pair of factors, S2 (empty unless the design has second order).
        pairs: Vec<SobolPair>,
    },
}

impl Analysis {
    /// What a reader must know before trusting the indices: S1 above ST beyond both 95 %
    /// intervals (impossible for converged estimates, since ST ≥ S1) by more than
    /// [`NEGLIGIBLE_INDEX`] (a factor without effect has both at the solver's noise, 1e-9).
    pub fn warnings(&self) -> Vec<String> {
        let Analysis::Sobol { indices, .. } = self else { return Vec::new() };
        indices
            .iter()
            .filter(|x| x.first_order_ci.low > x.total_order_ci.high + NEGLIGIBLE_INDEX)
            .map(|x| {
                format!(
                    "{}: {}: {}: S1 exceeds ST beyond their 95 % intervals: the estimates have not converged at \
                     N = {}; raise samples",
                    x.output,
                    x.parameter,
                    x.text(4),
                    x.n
                )
            })
            .collect()
    }
}

/// A gap between Sobol indices below which it means nothing: a thousandth of the variance.
pub const NEGLIGIBLE_INDEX: f64 = 1e-3;

/// Sobol indices from the outputs of the complete rows of a Saltelli design, normalised as
/// SALib does (centred on the mean of every output, divided by their standard deviation), for
/// the rows `rs` (a bootstrap resample): S1 of each factor, then ST, then S2 of each pair
/// (j < k). Var is the population variance of the A and B outputs (NumPy's `np.var`).
/// S1_j = mean(f_B (f_ABj − f_A)) / Var (Saltelli 2010); ST_j = mean((f_A − f_ABj)²) / (2 Var)
/// (Jansen 1999); S2_jk = mean(f_BAj f_ABk − f_A f_B) / Var − S1_j − S1_k (Saltelli 2002).
fn saltelli_indices(y: &[f64], design: &Design, rs: &[usize]) -> Vec<f64> {
    let (step, g) = (design.sobol_step(), design.factors());
    let n = rs.len() as f64;
    let at = |r: usize, s: usize| y[r * step + s];
    let (a, b) = (0, step - 1);
    let centre = rs.iter().map(|&r| at(r, a) + at(r, b)).sum::<f64>() / (2.0 * n);
    let var = rs.iter().map(|&r| (at(r, a) - centre).powi(2) + (at(r, b) - centre).powi(2)).sum::<f64>() / (2.0 * n);
    let mean = |term: &dyn Fn(usize) -> f64| rs.iter().map(|&r| term(r)).sum::<f64>() / n;
    let s1: Vec<f64> = (0..g).map(|j| mean(&|r| at(r, b) * (at(r, 1 + j) - at(r, a))) / var).collect();
    let mut all = s1.clone();
    all.extend((0..g).map(|j| mean(&|r| (at(r, a) - at(r, 1 + j)).powi(2)) / (2.0 * var)));
    if design.second_order {
        for j in 0..g {
            for k in j + 1..g {
                let v = mean(&|r| at(r, 1 + g + j) * at(r, 1 + k) - at(r, a) * at(r, b)) / var;
                all.push(v - s1[j] - s1[k]);
            }
        }
    }
    all
}

const PCTS: [f64; 7] = [2.5, 5.0, 25.0, 50.0, 75.0, 95.0, 97.5];

/// Analyses the rows of a design (rows in index order, all of the design present); `factors`
/// names the design's factors (its parameters, for one-at-a-time and Monte Carlo). None for a
/// local design, whose analysis ([`local`]) is made of derivatives, not of rows.
pub fn analyse(
    design: &Design,
    rows: &[SampleRow],
    factors: &[String],
    outputs: &[String],
    resamples: usize,
) -> Option<Analysis> {
    Some(match design.method {
        Method::Local => return None,
        Method::OneAtATime => one_at_a_time(design, rows, factors, outputs),
        Method::MonteCarlo => monte_carlo(design, rows, outputs, resamples),
        Method::Morris => morris(design, rows, factors, outputs, resamples),
        Method::Sobol => sobol(design, rows, factors, outputs, resamples),
    })
}

/// One-at-a-time: per output, each parameter's effect (rows 1 + 2p and 2 + 2p against the base
/// row 0), largest swing first.
fn one_at_a_time(design: &Design, rows: &[SampleRow], factors: &[String], outputs: &[String]) -> Analysis {
    let value = |i: usize, o: usize| rows[i].outputs[o];
    let mut effects = Vec::new();
    for (o, out) in outputs.iter().enumerate() {
        let mut per_output: Vec<OatEffect> = (0..factors.len())
            .map(|p| {
                let (base, plus, minus) = (value(0, o), value(1 + 2 * p, o), value(2 + 2 * p, o));
                OatEffect {
                    output: out.clone(),
                    parameter: factors[p].clone(),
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

/// Monte Carlo: per output, mean, standard deviation (with bootstrap intervals) and percentiles
/// of its finite values.
fn monte_carlo(design: &Design, rows: &[SampleRow], outputs: &[String], resamples: usize) -> Analysis {
    let value = |i: usize, o: usize| rows[i].outputs[o];
    Analysis::MonteCarlo {
        statistics: outputs
            .iter()
            .enumerate()
            .map(|(o, out)| {
                let v: Vec<f64> = (0..rows.len()).map(|i| value(i, o)).filter(|x| x.is_finite()).collect();
                let mut sorted = v.clone();
                sorted.sort_by(f64::total_cmp);
                let seed = bootstrap_seed(design.seed, o as u64);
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
    }
}

/// Morris: per output and factor, the elementary effects of its trajectories summarised as μ, μ*
/// and σ, per unit of the parameter and of its range.
fn morris(design: &Design, rows: &[SampleRow], factors: &[String], outputs: &[String], resamples: usize) -> Analysis {
    let value = |i: usize, o: usize| rows[i].outputs[o];
    let g = design.factors();
    let mut measures = Vec::new();
    let points: Vec<Vec<f64>> = (0..rows.len()).map(|i| design.point(i)).collect();
    for (o, out) in outputs.iter().enumerate() {
        // Per factor, its elementary effects per unit of its range, one per trajectory.
        let mut ee: Vec<Vec<f64>> = vec![Vec::new(); g];
        for t in 0..rows.len() / (g + 1) {
            for j in t * (g + 1) + 1..(t + 1) * (g + 1) {
                let (a, b) = (&points[j - 1], &points[j]);
                let Some(p) = (0..a.len()).find(|&p| a[p] != b[p]) else { continue };
                let Some(f) = design.groups.iter().position(|m| m.contains(&p)) else { continue };
                let unit = (b[p] - a[p]) / (2.0 * design.scales[p]);
                let step = if design.groups[f].len() == 1 { unit } else { unit.abs() };
                let e = (value(j, o) - value(j - 1, o)) / step;
                if e.is_finite() {
                    ee[f].push(e);
                }
            }
        }
        for (f, e) in ee.iter().enumerate() {
            let abs: Vec<f64> = e.iter().map(|x| x.abs()).collect();
            // Per unit of the parameter: a single parameter's range is 2 scale wide.
            let per_unit = match design.groups[f].as_slice() {
                [p] => 1.0 / (2.0 * design.scales[*p]),
                _ => f64::NAN,
            };
            let signed = |v: f64| if design.groups[f].len() == 1 { v } else { f64::NAN };
            let seed = bootstrap_seed(design.seed, (o * g + f) as u64);
            let [range_ci] = bootstrap(abs.len(), resamples, seed, |idx| [mean_of(idx.iter().map(|&i| abs[i]))]);
            let mu_star_range = mean(&abs);
            measures.push(MorrisMeasure {
                output: out.clone(),
                parameter: factors[f].clone(),
                n: e.len(),
                mu: signed(mean(e)) * per_unit,
                mu_star: mu_star_range * per_unit,
                mu_star_ci: Interval { low: range_ci.low * per_unit, high: range_ci.high * per_unit },
                sigma: signed(std_dev(e)) * per_unit,
                mu_range: signed(mean(e)),
                mu_star_range,
                mu_star_range_ci: range_ci,
                sigma_range: signed(std_dev(e)),
            });
        }
    }
    Analysis::Morris { measures }
}

/// Sobol: per output, first- and total-order indices (and second-order pairs when the design has
/// them) on the standardised outputs of the complete Saltelli blocks, with bootstrap intervals.
fn sobol(design: &Design, rows: &[SampleRow], factors: &[String], outputs: &[String], resamples: usize) -> Analysis {
    let value = |i: usize, o: usize| rows[i].outputs[o];
    let (step, g) = (design.sobol_step(), design.factors());
    let (mut indices, mut pairs) = (Vec::new(), Vec::new());
    for (o, out) in outputs.iter().enumerate() {
        let complete: Vec<usize> =
            (0..rows.len() / step).filter(|&r| (0..step).all(|s| value(r * step + s, o).is_finite())).collect();
        let raw: Vec<f64> =
            complete.iter().flat_map(|&r| (0..step).map(move |s| r * step + s)).map(|i| value(i, o)).collect();
        let (m, sd) = (mean(&raw), population_std_dev(&raw));
        let y: Vec<f64> = raw.iter().map(|v| (v - m) / sd).collect();
        let all: Vec<usize> = (0..complete.len()).collect();
        let point = saltelli_indices(&y, design, &all);
        let seed = bootstrap_seed(design.seed, o as u64);
        let ci = bootstrap_all(complete.len(), resamples, seed, point.len(), |idx| saltelli_indices(&y, design, idx));
        for j in 0..g {
            indices.push(SobolIndex {
                output: out.clone(),
                parameter: factors[j].clone(),
                n: complete.len(),
                first_order: point[j],
                first_order_ci: ci[j],
                total_order: point[g + j],
                total_order_ci: ci[g + j],
            });
        }
        let mut at = 2 * g..point.len();
        for j in 0..g {
            for k in j + 1..g {
                let Some(i) = at.next() else { break };
                pairs.push(SobolPair {
                    output: out.clone(),
                    first: factors[j].clone(),
                    second: factors[k].clone(),
                    n: complete.len(),
                    second_order: point[i],
                    second_order_ci: ci[i],
                });
            }
        }
    }
    Analysis::Sobol { indices, pairs }
}

/// The analytic Sobol indices of two test functions with known indices, and the functions, for
/// estimator tests and the convergence bench (examples/sobol_convergence.rs).
pub mod reference {
    use std::f64::consts::PI;

    /// Ishigami & Homma (1990): sin x1 + a sin² x2 + b x3⁴ sin x1 on [−π, π]³.
    pub fn ishigami(x: &[f64], a: f64, b: f64) -> f64 {
        x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
    }

    /// Ishigami's first-order, total-order indices and S13 (its only nonzero S2).
    pub fn ishigami_indices(a: f64, b: f64) -> ([f64; 3], [f64; 3], f64) {
        let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
        let v2 = a * a / 8.0;
        let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
        let v = v1 + v2 + v13;
        ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v], v13 / v)
    }

    use super::{Design, SampleRow, SampleStatus};

    /// The rows of a design evaluated by a function of the perturbations (one output, `y`).
    pub fn evaluate(design: &Design, f: impl Fn(&[f64]) -> f64) -> Vec<SampleRow> {
        (0..design.len())
            .map(|i| SampleRow {
                index: i,
                status: SampleStatus::Ok,
                message: String::new(),
                outputs: vec![f(&design.point(i))],
            })
            .collect()
    }

    /// Sobol's g-function: Π (|4 x_i − 2| + a_i) / (1 + a_i) on [0, 1]^k.
    pub fn g_function(x: &[f64], a: &[f64]) -> f64 {
        x.iter().zip(a).map(|(x, a)| ((4.0 * x - 2.0).abs() + a) / (1.0 + a)).product()
    }

    /// The g-function's first- and total-order indices: V_i = 1 / (3 (1 + a_i)²).
    pub fn g_function_indices(a: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let vi: Vec<f64> = a.iter().map(|a| 1.0 / (3.0 * (1.0 + a).powi(2))).collect();
        let all: f64 = vi.iter().map(|v| 1.0 + v).product();
        let v = all - 1.0;
        (vi.iter().map(|x| x / v).collect(), vi.iter().map(|x| x * all / (1.0 + x) / v).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::reference::*;
    use super::*;
    use crate::studies::design::{Distribution, Sequence};
    use std::f64::consts::PI;

    fn design(method: Method, scales: Vec<f64>, groups: Vec<Vec<usize>>, samples: usize) -> Design {
        Design {
            method,
            scales,
            groups,
            seed: 3,
            samples,
            distribution: Distribution::Uniform,
            levels: 4,
            sequence: Sequence::Sobol,
            second_order: false,
            given: None,
        }
    }

    fn singles(k: usize) -> Vec<Vec<usize>> {
        (0..k).map(|p| vec![p]).collect()
    }

    fn names(k: usize) -> Vec<String> {
        (1..=k).map(|i| format!("x{i}")).collect()
    }

    fn run(design: &Design, f: impl Fn(&[f64]) -> f64, resamples: usize) -> Analysis {
        analyse(design, &evaluate(design, f), &names(design.factors()), &["y".into()], resamples)
            .expect("a sampled design")
    }

    fn sobol(a: &Analysis) -> (&[SobolIndex], &[SobolPair]) {
        let Analysis::Sobol { indices, pairs } = a else { panic!("not a Sobol analysis") };
        (indices, pairs)
    }

    /// An additive function (a mean of 100 far above its spread, as a range of motion has):
    /// S1 = ST = (16, 4, 0) / 20; the offset must not matter.
    #[test]
    fn sobol_indices_of_an_additive_function() {
        let d = design(Method::Sobol, vec![1.0; 3], singles(3), 4096);
        let a = run(&d, |x| 100.0 + 4.0 * x[0] + 2.0 * x[1], 50);
        for (ix, expect) in sobol(&a).0.iter().zip([0.8, 0.2, 0.0]) {
            assert!((ix.first_order - expect).abs() < 0.01, "{ix:?}");
            assert!((ix.total_order - expect).abs() < 0.01, "{ix:?}");
            assert!(ix.first_order_ci.low <= ix.first_order && ix.first_order <= ix.first_order_ci.high);
        }
    }

    /// Ishigami (a = 7, b = 0.1) at N = 8192: S1, ST and S2 against the analytic values, for
    /// both sequences; x3 acts only through its interaction with x1 (S1 = 0, ST = S13).
    #[test]
    fn sobol_indices_of_ishigami() {
        let (s1, st, s13) = ishigami_indices(7.0, 0.1);
        assert!((s1[0] - 0.3139).abs() < 5e-5 && (st[0] - 0.5576).abs() < 5e-5 && (st[2] - 0.2437).abs() < 5e-5);
        for (sequence, tol) in [(Sequence::Sobol, 0.01), (Sequence::PseudoRandom, 0.04)] {
            let mut d = design(Method::Sobol, vec![PI; 3], singles(3), 8192);
            d.sequence = sequence;
            d.second_order = true;
            let a = run(&d, |x| ishigami(x, 7.0, 0.1), 200);
            let (indices, pairs) = sobol(&a);
            for (j, ix) in indices.iter().enumerate() {
                assert!((ix.first_order - s1[j]).abs() < tol, "{sequence:?} S1 {ix:?}");
                assert!((ix.total_order - st[j]).abs() < tol, "{sequence:?} ST {ix:?}");
                let ci = ix.total_order_ci;
                assert!(ci.low - tol < st[j] && st[j] < ci.high + tol, "{sequence:?} {ix:?}");
            }
            let s2: Vec<f64> = pairs.iter().map(|p| p.second_order).collect();
            assert_eq!(
                pairs.iter().map(|p| (p.first.as_str(), p.second.as_str())).collect::<Vec<_>>(),
                [("x1", "x2"), ("x1", "x3"), ("x2", "x3")]
            );
            for (got, expect) in s2.iter().zip([0.0, s13, 0.0]) {
                assert!((got - expect).abs() < 3.0 * tol, "{sequence:?} S2 {s2:?}");
            }
            assert!(a.warnings().is_empty(), "{:?}", a.warnings());
        }
    }

    /// The g-function (a = 0, 1, 4.5, 9, 99, 99) on [0, 1]^6, as ±0.5 around 0.5.
    #[test]
    fn sobol_indices_of_the_g_function() {
        let coefficients = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0];
        let (s1, st) = g_function_indices(&coefficients);
        let d = design(Method::Sobol, vec![0.5; 6], singles(6), 8192);
        let a = run(&d, |x| g_function(&x.iter().map(|x| x + 0.5).collect::<Vec<_>>(), &coefficients), 100);
        for (j, ix) in sobol(&a).0.iter().enumerate() {
            assert!((ix.first_order - s1[j]).abs() < 0.01, "S1 {j}: {ix:?} vs {}", s1[j]);
            assert!((ix.total_order - st[j]).abs() < 0.01, "ST {j}: {ix:?} vs {}", st[j]);
        }
    }

    /// A group is one factor: Ishigami with {x1, x3} grouped has S1 = ST = V(x1, x3) / V =
    /// ST1 of the ungrouped function, and x2 keeps its 0.4424.
    #[test]
    fn sobol_indices_of_a_group() {
        let (_, st, _) = ishigami_indices(7.0, 0.1);
        let d = design(Method::Sobol, vec![PI; 3], vec![vec![0, 2], vec![1]], 8192);
        assert_eq!(d.len(), 8192 * 4);
        let a = run(&d, |x| ishigami(x, 7.0, 0.1), 50);
        let indices = sobol(&a).0;
        assert_eq!(indices.len(), 2);
        for (ix, expect) in indices.iter().zip([st[0], st[1]]) {
            assert!((ix.first_order - expect).abs() < 0.01 && (ix.total_order - expect).abs() < 0.01, "{ix:?}");
        }
    }

    /// S1 beyond ST beyond both intervals is flagged, naming output, factor and N.
    #[test]
    fn s1_above_st_is_a_convergence_warning() {
        let ix = |low: f64| SobolIndex {
            output: "sim2.dorsiflexion_deg".into(),
            parameter: "PTT.tcs.y".into(),
            n: 256,
            first_order: 0.22,
            first_order_ci: Interval { low, high: 0.25 },
            total_order: 0.197,
            total_order_ci: Interval { low: 0.18, high: 0.205 },
        };
        let flagged = Analysis::Sobol { indices: vec![ix(0.21)], pairs: vec![] }.warnings();
        assert_eq!(flagged.len(), 1);
        assert!(
            flagged[0].contains("PTT.tcs.y") && flagged[0].contains("N = 256") && flagged[0].contains("raise samples")
        );
        assert!(
            Analysis::Sobol { indices: vec![ix(0.19)], pairs: vec![] }.warnings().is_empty(),
            "overlapping intervals"
        );
    }

    fn morris(a: &Analysis) -> &[MorrisMeasure] {
        let Analysis::Morris { measures } = a else { panic!("not a Morris analysis") };
        measures
    }

    /// Known elementary effects: 3 d1 − 0.5 d2 has constant ones; d3² on the 4-level grid of
    /// ±s moves between −s and s/3, or −s/3 and s, so every |effect| is exactly 2s/3 per unit
    /// while its sign varies. SALib's convention is per unit of the range: × 2 scale.
    #[test]
    fn morris_measures_of_known_elementary_effects() {
        let d = design(Method::Morris, vec![1.0, 2.0, 1.5], singles(3), 40);
        let m = run(&d, |x| 3.0 * x[0] - 0.5 * x[1] + x[2] * x[2], 20);
        let m = morris(&m);
        assert!((m[0].mu - 3.0).abs() < 1e-12 && (m[0].mu_star - 3.0).abs() < 1e-12 && m[0].sigma.abs() < 1e-12);
        assert!((m[1].mu + 0.5).abs() < 1e-12 && (m[1].mu_star - 0.5).abs() < 1e-12 && m[1].sigma.abs() < 1e-12);
        assert!((m[2].mu_star - 1.0).abs() < 1e-12 && m[2].sigma > 0.5, "{:?}", m[2]);
        for (x, s) in m.iter().zip([1.0, 2.0, 1.5]) {
            assert!((x.mu_star_range - x.mu_star * 2.0 * s).abs() < 1e-12 && x.n == 40);
            assert!((x.mu_range - x.mu * 2.0 * s).abs() < 1e-12 && (x.sigma_range - x.sigma * 2.0 * s).abs() < 1e-12);
            assert!(x.mu_star_ci.low <= x.mu_star + 1e-12 && x.mu_star <= x.mu_star_ci.high + 1e-12);
        }
    }

    /// A group moves as one: with 3 d1 (d2 inert) grouped, each step changes y by 3 × Δ × 2s,
    /// so the group's μ* per unit of range is 6s; per-unit measures and signs are undefined.
    #[test]
    fn morris_measures_of_a_group() {
        let d = design(Method::Morris, vec![1.0, 1.0, 0.5], vec![vec![0, 1], vec![2]], 30);
        let m = run(&d, |x| 3.0 * x[0] + 2.0 * x[2], 10);
        let m = morris(&m);
        assert_eq!(m.len(), 2);
        assert!((m[0].mu_star_range - 6.0).abs() < 1e-12 && m[0].mu_star.is_nan() && m[0].mu.is_nan());
        assert!(m[0].sigma_range.is_nan());
        assert!((m[1].mu_star_range - 2.0).abs() < 1e-12 && (m[1].mu - 2.0).abs() < 1e-12);
    }
}
