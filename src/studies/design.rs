//! Sampling designs: which parameter perturbations each sample index stands for. Every point
//! is a pure function of (seed, index), so samples can run in any order, on any number of
//! threads, and resume.

use serde::{Deserialize, Serialize};

use super::stats::gaussian;
use crate::solver::random::Rng;

/// How a study samples its parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Each parameter alone at ±scale (the paper's simulation #3 is one such case).
    OneAtATime,
    /// Independent random perturbations of every parameter.
    MonteCarlo,
    /// Morris elementary effects on a grid of `levels` levels in ±scale.
    Morris,
    /// Sobol first- and total-order indices by Saltelli sampling in ±scale.
    Sobol,
}

/// The law of a Monte Carlo perturbation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Distribution {
    /// Normal with standard deviation `scale`.
    #[default]
    Gaussian,
    /// Uniform in [−scale, +scale].
    Uniform,
}

/// A design: method, per-parameter scales and its settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// The sampling method.
    pub method: Method,
    /// Per parameter, the scale of its perturbation.
    pub scales: Vec<f64>,
    /// Seed of every random draw.
    pub seed: u64,
    /// Monte Carlo samples, Morris trajectories or Sobol base samples N.
    pub samples: usize,
    /// Distribution of Monte Carlo samples.
    pub distribution: Distribution,
    /// Morris grid levels.
    pub levels: usize,
}

/// A Morris trajectory: per factor its start (in [0, 1]) and direction, and the order of moves.
pub struct Trajectory {
    /// Per factor, its start in [0, 1].
    pub start: Vec<f64>,
    /// Per factor, the direction of its move (±1).
    pub sign: Vec<f64>,
    /// The order in which the factors move.
    pub order: Vec<usize>,
    /// The move, in [0, 1] units.
    pub delta: f64,
}

impl Design {
    fn k(&self) -> usize {
        self.scales.len()
    }

    /// Number of samples the design evaluates.
    pub fn len(&self) -> usize {
        let k = self.k();
        match self.method {
            Method::OneAtATime => 1 + 2 * k,
            Method::MonteCarlo => self.samples,
            Method::Morris => self.samples * (k + 1),
            Method::Sobol => self.samples * (k + 2),
        }
    }

    /// Whether the design has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// From the unit interval to a perturbation in ±scale.
    fn spread(&self, u: &[f64]) -> Vec<f64> {
        u.iter().zip(&self.scales).map(|(u, s)| s * (2.0 * u - 1.0)).collect()
    }

    /// The Morris step Δ = p / (2 (p − 1)) on the unit interval.
    pub fn morris_delta(&self) -> f64 {
        self.levels as f64 / (2.0 * (self.levels as f64 - 1.0))
    }

    /// Morris trajectory `t`.
    pub fn trajectory(&self, t: usize) -> Trajectory {
        let k = self.k();
        let mut rng = Rng::for_item(self.seed, t as u64);
        let delta = self.morris_delta();
        let half = self.levels / 2;
        let mut start = Vec::with_capacity(k);
        let mut sign = Vec::with_capacity(k);
        for _ in 0..k {
            let base = rng.below(half) as f64 / (self.levels - 1) as f64;
            let up = rng.uniform() < 0.5;
            start.push(if up { base } else { base + delta });
            sign.push(if up { 1.0 } else { -1.0 });
        }
        let mut order: Vec<usize> = (0..k).collect();
        for i in (1..k).rev() {
            order.swap(i, rng.below(i + 1));
        }
        Trajectory { start, sign, order, delta }
    }

    /// The unit-interval coordinates of a Sobol row: A (even stream) and B (odd stream).
    fn sobol_rows(&self, row: usize) -> (Vec<f64>, Vec<f64>) {
        let k = self.k();
        let mut a = Rng::for_item(self.seed, 2 * row as u64);
        let mut b = Rng::for_item(self.seed, 2 * row as u64 + 1);
        ((0..k).map(|_| a.uniform()).collect(), (0..k).map(|_| b.uniform()).collect())
    }

    /// The perturbation of every parameter for sample `index`.
    pub fn point(&self, index: usize) -> Vec<f64> {
        let k = self.k();
        match self.method {
            Method::OneAtATime => {
                let mut d = vec![0.0; k];
                if index > 0 {
                    let (i, minus) = ((index - 1) / 2, (index - 1) % 2 == 1);
                    d[i] = if minus { -self.scales[i] } else { self.scales[i] };
                }
                d
            }
            Method::MonteCarlo => {
                let mut rng = Rng::for_item(self.seed, index as u64);
                match self.distribution {
                    Distribution::Gaussian => self.scales.iter().map(|s| s * gaussian(&mut rng)).collect(),
                    Distribution::Uniform => {
                        let u: Vec<f64> = (0..k).map(|_| rng.uniform()).collect();
                        self.spread(&u)
                    }
                }
            }
            Method::Morris => {
                let (t, step) = (index / (k + 1), index % (k + 1));
                let tr = self.trajectory(t);
                let mut x = tr.start.clone();
                for &f in &tr.order[..step] {
                    x[f] += tr.sign[f] * tr.delta;
                }
                self.spread(&x)
            }
            Method::Sobol => {
                let (row, slot) = (index / (k + 2), index % (k + 2));
                let (a, b) = self.sobol_rows(row);
                match slot {
                    0 => self.spread(&a),
                    1 => self.spread(&b),
                    j => {
                        let mut ab = a;
                        ab[j - 2] = b[j - 2];
                        self.spread(&ab)
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(method: Method) -> Design {
        Design {
            method,
            scales: vec![1.0, 2.0, 0.5],
            seed: 9,
            samples: 4,
            distribution: Distribution::Gaussian,
            levels: 4,
        }
    }

    #[test]
    fn one_at_a_time_moves_one_parameter_each_way() {
        let d = design(Method::OneAtATime);
        assert_eq!(d.len(), 7);
        assert_eq!(d.point(0), vec![0.0; 3]);
        assert_eq!(d.point(3), vec![0.0, 2.0, 0.0]);
        assert_eq!(d.point(4), vec![0.0, -2.0, 0.0]);
    }

    #[test]
    fn morris_steps_change_one_factor_by_delta() {
        let d = design(Method::Morris);
        assert_eq!(d.len(), 16);
        for t in 0..4 {
            for j in 1..4 {
                let (a, b) = (d.point(t * 4 + j - 1), d.point(t * 4 + j));
                let moved: Vec<usize> = (0..3).filter(|&i| a[i] != b[i]).collect();
                assert_eq!(moved.len(), 1);
                let i = moved[0];
                let unit_step = (b[i] - a[i]) / (2.0 * d.scales[i]);
                assert!((unit_step.abs() - d.morris_delta()).abs() < 1e-12);
                assert!(b.iter().zip(&d.scales).all(|(v, s)| v.abs() <= s + 1e-12));
            }
        }
    }

    #[test]
    fn sobol_ab_matrices_share_all_but_one_column() {
        let d = design(Method::Sobol);
        assert_eq!(d.len(), 20);
        let (a, b, ab1) = (d.point(5), d.point(6), d.point(8));
        assert_eq!((ab1[0], ab1[1], ab1[2]), (a[0], b[1], a[2]));
        assert_eq!(d.point(5), d.point(5), "a pure function of the index");
    }
}
