//! Descriptive statistics and bootstrap confidence intervals for study outputs.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::solver::random::Rng;

/// Mean of finite values.
pub fn mean(v: &[f64]) -> f64 {
    mean_of(v.iter().copied())
}

/// Sample standard deviation (n − 1).
pub(crate) fn std_dev(v: &[f64]) -> f64 {
    std_dev_of(v.iter().copied())
}

/// Mean of the values an iterator yields (a bootstrap resample, without copying it).
pub(crate) fn mean_of(values: impl ExactSizeIterator<Item = f64>) -> f64 {
    let n = values.len();
    values.sum::<f64>() / n as f64
}

/// Sample standard deviation (n − 1) of the values an iterator yields, in two passes.
pub(crate) fn std_dev_of(values: impl ExactSizeIterator<Item = f64> + Clone) -> f64 {
    let n = values.len();
    if n < 2 {
        return f64::NAN;
    }
    let m = mean_of(values.clone());
    (values.map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
}

/// Population standard deviation (n; NumPy's `np.std`), in two passes.
pub(crate) fn population_std_dev(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
}

/// Percentile p ∈ [0, 100] of sorted values, linear between order statistics (NumPy's default).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = p / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// A 95 % percentile-bootstrap interval of a statistic.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Interval {
    /// Lower end.
    pub low: f64,
    /// Upper end.
    pub high: f64,
}

/// Percentile bootstraps of the K statistics `stat` returns, over the same resamples of the
/// indices 0..n (seeded; resample b draws from its own stream, so the result does not depend
/// on the thread count).
pub fn bootstrap<const K: usize>(
    n: usize,
    resamples: usize,
    seed: u64,
    stat: impl Fn(&[usize]) -> [f64; K] + Sync,
) -> [Interval; K] {
    let intervals = bootstrap_all(n, resamples, seed, K, |idx| stat(idx).to_vec());
    std::array::from_fn(|k| intervals[k])
}

/// Percentile bootstraps of the `width` statistics `stat` returns (as [`bootstrap`], for a
/// number of statistics known at run time: every index of a Sobol analysis).
pub(crate) fn bootstrap_all(
    n: usize,
    resamples: usize,
    seed: u64,
    width: usize,
    stat: impl Fn(&[usize]) -> Vec<f64> + Sync,
) -> Vec<Interval> {
    if n == 0 || resamples == 0 {
        return vec![Interval { low: f64::NAN, high: f64::NAN }; width];
    }
    let values: Vec<Vec<f64>> = (0..resamples)
        .into_par_iter()
        .map(|b| {
            let mut rng = Rng::for_item(seed, b as u64);
            let idx: Vec<usize> = (0..n).map(|_| rng.below(n)).collect();
            stat(&idx)
        })
        .collect();
    (0..width)
        .map(|k| {
            let mut v: Vec<f64> = values.iter().map(|s| s[k]).filter(|x| x.is_finite()).collect();
            v.sort_by(f64::total_cmp);
            Interval { low: percentile(&v, 2.5), high: percentile(&v, 97.5) }
        })
        .collect()
}

/// The seed of the bootstrap of item `item` (an output, or an output and a factor) of a study
/// seeded by `seed`: a stream of its own, mixed (SplitMix64's finaliser) with a constant the
/// design's streams do not use, so no resample repeats the draws of a sample.
pub(crate) fn bootstrap_seed(seed: u64, item: u64) -> u64 {
    const DOMAIN: u64 = 0x626F_6F74_7374_7261; // "bootstra"
    let mut z = (seed ^ DOMAIN).wrapping_add(item.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Standard normal deviate from two uniforms (Box–Muller). Not rand_distr's ziggurat: that is
/// faster (4 ns against 27 ns a deviate, release, 2026-12-23), but a Monte Carlo sample draws at
/// most one deviate per parameter (under 1 µs of a sample's ~300 µs), and a switch would change
/// every seeded design users have already run; rand_distr 0.6 also needs rand_core 0.10 where
/// talus's xoshiro is on 0.9.
pub fn gaussian(rng: &mut Rng) -> f64 {
    let u1 = 1.0 - rng.uniform();
    let u2 = rng.uniform();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_values() {
        let v = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&v), 5.0);
        assert!((std_dev(&v) - (32.0f64 / 7.0).sqrt()).abs() < 1e-15);
        assert_eq!(percentile(&v, 50.0), 4.5);
        assert_eq!(percentile(&v, 0.0), 2.0);
        assert_eq!(percentile(&v, 100.0), 9.0);
    }

    #[test]
    fn bootstrap_interval_covers_the_mean_and_gaussian_is_standard() {
        let mut g = Rng::new(11);
        let x: Vec<f64> = (0..20000).map(|_| gaussian(&mut g)).collect();
        assert!(mean(&x).abs() < 0.03 && (std_dev(&x) - 1.0).abs() < 0.02);
        let [ci, sd] = bootstrap(x.len(), 200, 5, |idx| {
            let resample = idx.iter().map(|&i| x[i]);
            [mean_of(resample.clone()), std_dev_of(resample)]
        });
        assert!(ci.low < mean(&x) && mean(&x) < ci.high && ci.high - ci.low < 0.05);
        assert!(sd.low < std_dev(&x) && std_dev(&x) < sd.high && sd.high - sd.low < 0.05);
        // The resample's mean and its copy's mean agree to the bit.
        let [again] = bootstrap(x.len(), 200, 5, |idx| [mean(&idx.iter().map(|&i| x[i]).collect::<Vec<_>>())]);
        assert_eq!(again, ci);
    }

    /// The bootstrap's draws are not the design's: the first uniforms of the resample streams
    /// of 50 items never equal those of the first 10 000 sample streams of the same seed.
    #[test]
    fn bootstrap_streams_are_not_the_designs() {
        for seed in [0u64, 7, 2019] {
            let design: std::collections::HashSet<u64> =
                (0..10_000).map(|i| Rng::for_item(seed, i).next_u64()).collect();
            for item in 0..50 {
                for b in 0..200 {
                    assert!(!design.contains(&Rng::for_item(bootstrap_seed(seed, item), b).next_u64()));
                }
            }
        }
    }
}
