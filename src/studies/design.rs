//! Sampling designs: which parameter perturbations each sample index stands for. Every point
//! is a pure function of (seed, index), so samples can run in any order, on any number of
//! threads, on any machine of a job array, and resume. Morris and Sobol designs perturb
//! factors: a parameter alone, or a named group of parameters that moves as one (as SALib's
//! `groups`).

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::stats::gaussian;
use crate::solver::random::Rng;

/// How a study samples its parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Each parameter alone at ±scale (the paper's simulation #3 is one such case).
    OneAtATime,
    /// Independent random perturbations of every parameter.
    MonteCarlo,
    /// Morris elementary effects on a grid of `levels` levels in ±scale.
    Morris,
    /// Sobol first-, total- (and optionally second-) order indices by Saltelli sampling in ±scale.
    Sobol,
    /// Every ∂output/∂parameter at the atlas, exact, from one run (dual numbers and the implicit
    /// function theorem through the fits and the equilibria).
    Local,
}

impl Method {
    /// The method as a study file names it.
    pub fn name(&self) -> &'static str {
        match self {
            Method::OneAtATime => "one-at-a-time",
            Method::MonteCarlo => "monte-carlo",
            Method::Morris => "morris",
            Method::Sobol => "sobol",
            Method::Local => "local",
        }
    }
}

/// The law of a Monte Carlo perturbation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Distribution {
    /// Normal with standard deviation `scale`.
    #[default]
    Gaussian,
    /// Uniform in [−scale, +scale].
    Uniform,
}

/// Where the base matrices A and B of a Sobol design come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Sequence {
    /// Owen-scrambled Sobol low-discrepancy points (Burley 2020, Joe–Kuo directions) in 2k
    /// dimensions, A the first k and B the last k, as SALib's `sobol.sample` does; the
    /// integration error falls about as 1/N instead of 1/√N. Values are f32 (24 bits).
    #[default]
    Sobol,
    /// Independent pseudo-random points (xoshiro256++), A and B from two streams per row.
    PseudoRandom,
}

impl Sequence {
    /// The sequence as a study file names it.
    pub fn name(&self) -> &'static str {
        match self {
            Sequence::Sobol => "sobol",
            Sequence::PseudoRandom => "pseudo-random",
        }
    }
}

/// Most base samples of a quasi-random Sobol design (the sequence's length, 2^16).
pub(crate) const MAX_SOBOL_POINTS: usize = 1 << 16;

/// Most parameters of a quasi-random Sobol design: A and B take 2k of its 256 dimensions.
pub(crate) const MAX_SOBOL_PARAMETERS: usize = sobol_burley::NUM_DIMENSIONS as usize / 2;

/// A design made elsewhere (`--samples-from`): its rows of perturbations, and their source.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Given {
    /// The file it was read from (not serialised: a merge of shards finds it elsewhere).
    #[serde(skip)]
    pub source: String,
    /// SHA-256 of that file.
    pub sha256: String,
    /// The rows, one perturbation per parameter each (not serialised: the hash stands for them).
    #[serde(skip)]
    pub rows: Arc<Vec<Vec<f64>>>,
}

/// A design: method, per-parameter scales, factors and settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Design {
    /// The sampling method.
    pub method: Method,
    /// Per parameter, the scale of its perturbation.
    pub scales: Vec<f64>,
    /// Per factor, the parameters it moves (one factor per parameter unless grouped).
    pub groups: Vec<Vec<usize>>,
    /// Seed of every random draw.
    pub seed: u64,
    /// Monte Carlo samples, Morris trajectories or Sobol base samples N.
    pub samples: usize,
    /// Distribution of Monte Carlo samples.
    pub distribution: Distribution,
    /// Morris grid levels.
    pub levels: usize,
    /// The base points of a Sobol design.
    pub sequence: Sequence,
    /// Whether a Sobol design has the BA matrices of second-order indices (N (2k + 2) runs).
    pub second_order: bool,
    /// Rows made elsewhere, which replace the generated ones.
    pub given: Option<Given>,
}

/// A Morris trajectory: per parameter its start (in [0, 1]) and direction, and the order in
/// which the factors move.
pub(crate) struct Trajectory {
    /// Per parameter, its start in [0, 1].
    pub start: Vec<f64>,
    /// Per parameter, the direction of its move (±1).
    pub sign: Vec<f64>,
    /// The order in which the factors move.
    pub order: Vec<usize>,
    /// The move, in [0, 1] units.
    pub delta: f64,
}

/// The slot of a sample in its row of a Saltelli design, in SALib's order: A, AB_1 … AB_g,
/// (BA_1 … BA_g,) B.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Slot {
    /// The base matrix A.
    A,
    /// A with factor j's columns from B.
    AB(usize),
    /// B with factor j's columns from A (second order only).
    BA(usize),
    /// The base matrix B.
    B,
}

impl Design {
    fn k(&self) -> usize {
        self.scales.len()
    }

    /// Number of factors (groups, or parameters when ungrouped).
    pub fn factors(&self) -> usize {
        self.groups.len()
    }

    /// Samples per row of a Saltelli design: g + 2, or 2g + 2 with second order.
    pub(crate) fn sobol_step(&self) -> usize {
        if self.second_order {
            2 * self.factors() + 2
        } else {
            self.factors() + 2
        }
    }

    /// Number of samples the design evaluates.
    pub fn len(&self) -> usize {
        if let Some(g) = &self.given {
            return g.rows.len();
        }
        match self.method {
            Method::OneAtATime => 1 + 2 * self.k(),
            Method::Local => 1,
            Method::MonteCarlo => self.samples,
            Method::Morris => self.samples * (self.factors() + 1),
            Method::Sobol => self.samples * self.sobol_step(),
        }
    }

    /// Whether the design has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The slot of position `s` in a Saltelli row.
    pub(crate) fn slot(&self, s: usize) -> Slot {
        let g = self.factors();
        match s {
            0 => Slot::A,
            s if s == self.sobol_step() - 1 => Slot::B,
            s if s <= g => Slot::AB(s - 1),
            s => Slot::BA(s - 1 - g),
        }
    }

    /// From the unit interval to a perturbation in ±scale.
    fn spread(&self, u: &[f64]) -> Vec<f64> {
        u.iter().zip(&self.scales).map(|(u, s)| s * (2.0 * u - 1.0)).collect()
    }

    /// The Morris step Δ = p / (2 (p − 1)) on the unit interval.
    fn morris_delta(&self) -> f64 {
        self.levels as f64 / (2.0 * (self.levels as f64 - 1.0))
    }

    /// Morris trajectory `t`: every parameter of a factor moves when the factor does.
    pub(crate) fn trajectory(&self, t: usize) -> Trajectory {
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
        let mut order: Vec<usize> = (0..self.factors()).collect();
        for i in (1..order.len()).rev() {
            order.swap(i, rng.below(i + 1));
        }
        Trajectory { start, sign, order, delta }
    }

    /// The unit-interval coordinates of row `row` of the base matrices A and B.
    fn sobol_rows(&self, row: usize) -> (Vec<f64>, Vec<f64>) {
        let k = self.k();
        match self.sequence {
            Sequence::Sobol => {
                let seed = (self.seed ^ (self.seed >> 32)) as u32;
                let u = |d: usize| sobol_burley::sample(row as u32, d as u32, seed) as f64;
                ((0..k).map(u).collect(), (k..2 * k).map(u).collect())
            }
            Sequence::PseudoRandom => {
                let mut a = Rng::for_item(self.seed, 2 * row as u64);
                let mut b = Rng::for_item(self.seed, 2 * row as u64 + 1);
                ((0..k).map(|_| a.uniform()).collect(), (0..k).map(|_| b.uniform()).collect())
            }
        }
    }

    /// The perturbation of every parameter for sample `index`.
    pub fn point(&self, index: usize) -> Vec<f64> {
        if let Some(g) = &self.given {
            return g.rows[index].clone();
        }
        let k = self.k();
        match self.method {
            Method::Local => vec![0.0; k],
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
                let (t, step) = (index / (self.factors() + 1), index % (self.factors() + 1));
                let tr = self.trajectory(t);
                let mut x = tr.start.clone();
                for &f in &tr.order[..step] {
                    for &p in &self.groups[f] {
                        x[p] += tr.sign[p] * tr.delta;
                    }
                }
                self.spread(&x)
            }
            Method::Sobol => {
                let (row, s) = (index / self.sobol_step(), index % self.sobol_step());
                let (a, b) = self.sobol_rows(row);
                let crossed = |mut into: Vec<f64>, from: &[f64], f: usize| {
                    for &p in &self.groups[f] {
                        into[p] = from[p];
                    }
                    into
                };
                let u = match self.slot(s) {
                    Slot::A => a,
                    Slot::B => b,
                    Slot::AB(f) => crossed(a, &b, f),
                    Slot::BA(f) => crossed(b, &a, f),
                };
                self.spread(&u)
            }
        }
    }

    /// Checks that given rows have the layout the method's analysis reads (SALib's): Saltelli
    /// rows for Sobol, trajectories of one factor move of Δ each for Morris; Err names the row.
    pub(crate) fn check_layout(&self, rows: &[Vec<f64>]) -> Result<(), String> {
        let differs = |a: &[f64], b: &[f64]| -> Vec<usize> { (0..a.len()).filter(|&p| a[p] != b[p]).collect() };
        match self.method {
            Method::OneAtATime => Err("one-at-a-time studies make their own design".into()),
            Method::Local => Err("local studies evaluate the atlas itself".into()),
            Method::MonteCarlo => Ok(()),
            Method::Sobol => {
                let step = self.sobol_step();
                if rows.is_empty() || !rows.len().is_multiple_of(step) {
                    return Err(format!(
                        "{} rows are not a multiple of {step} (a Saltelli design of {} factors{})",
                        rows.len(),
                        self.factors(),
                        if self.second_order { " with second order" } else { ", first and total order" }
                    ));
                }
                for (r, chunk) in rows.chunks(step).enumerate() {
                    let (a, b) = (&chunk[0], &chunk[step - 1]);
                    for (s, row) in chunk.iter().enumerate().take(step - 1).skip(1) {
                        let (base, from, f, what) = match self.slot(s) {
                            Slot::AB(f) => (a, b, f, "A with"),
                            Slot::BA(f) => (b, a, f, "B with"),
                            _ => unreachable!("slots 1 to step - 2 cross one factor"),
                        };
                        let ok = (0..row.len())
                            .all(|p| row[p] == if self.groups[f].contains(&p) { from[p] } else { base[p] });
                        if !ok {
                            return Err(format!(
                                "row {} is not {what} factor {}'s columns crossed from the other base row of its block \
                                 (rows {}..{}; SALib's Saltelli layout)",
                                r * step + s + 1,
                                f + 1,
                                r * step + 1,
                                r * step + step
                            ));
                        }
                    }
                }
                Ok(())
            }
            Method::Morris => {
                let size = self.factors() + 1;
                if rows.is_empty() || !rows.len().is_multiple_of(size) {
                    return Err(format!(
                        "{} rows are not a multiple of {size} (trajectories of {} factors)",
                        rows.len(),
                        size - 1
                    ));
                }
                for (t, tr) in rows.chunks(size).enumerate() {
                    let mut seen = vec![false; self.factors()];
                    for j in 1..size {
                        let line = t * size + j + 1;
                        let moved = differs(&tr[j - 1], &tr[j]);
                        let f = moved.first().and_then(|p| self.groups.iter().position(|g| g.contains(p)));
                        let Some(f) = f.filter(|&f| self.groups[f] == moved && !seen[f]) else {
                            return Err(format!(
                                "row {line}: a Morris step moves exactly one factor not yet moved in its trajectory"
                            ));
                        };
                        seen[f] = true;
                        for &p in &moved {
                            let unit = (tr[j][p] - tr[j - 1][p]).abs() / (2.0 * self.scales[p]);
                            if (unit - self.morris_delta()).abs() > 1e-9 {
                                return Err(format!(
                                    "row {line}: parameter {} moves by {unit} of its range where levels = {} moves by {}",
                                    p + 1,
                                    self.levels,
                                    self.morris_delta()
                                ));
                            }
                        }
                    }
                }
                Ok(())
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
            groups: vec![vec![0], vec![1], vec![2]],
            seed: 9,
            samples: 4,
            distribution: Distribution::Gaussian,
            levels: 4,
            sequence: Sequence::Sobol,
            second_order: false,
            given: None,
        }
    }

    fn rows(d: &Design) -> Vec<Vec<f64>> {
        (0..d.len()).map(|i| d.point(i)).collect()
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
        let mut d = design(Method::Morris);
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
        assert_eq!(d.check_layout(&rows(&d)), Ok(()));
        // A group moves its parameters together: trajectories of 2 factors, 3 points each.
        d.groups = vec![vec![0, 2], vec![1]];
        assert_eq!(d.len(), 12);
        let (a, b) = (d.point(0), d.point(1));
        let moved: Vec<usize> = (0..3).filter(|&i| a[i] != b[i]).collect();
        assert!(moved == [0, 2] || moved == [1], "{moved:?}");
        assert_eq!(d.check_layout(&rows(&d)), Ok(()));
        let mut bad = rows(&d);
        bad[1][0] += 0.1;
        assert!(d.check_layout(&bad).unwrap_err().starts_with("row 2:"));
    }

    #[test]
    fn saltelli_rows_are_in_salib_order_and_cross_whole_groups() {
        for sequence in [Sequence::Sobol, Sequence::PseudoRandom] {
            let mut d = Design { sequence, ..design(Method::Sobol) };
            assert_eq!(d.len(), 20);
            let (a, ab2, b) = (d.point(5), d.point(7), d.point(9));
            assert_eq!((ab2[0], ab2[1], ab2[2]), (a[0], b[1], a[2]));
            assert_eq!(d.point(5), d.point(5), "a pure function of the index");
            assert_eq!(d.check_layout(&rows(&d)), Ok(()));
            d.second_order = true;
            d.groups = vec![vec![0, 1], vec![2]];
            assert_eq!((d.sobol_step(), d.len()), (6, 24));
            let r: Vec<Vec<f64>> = (6..12).map(|i| d.point(i)).collect();
            assert_eq!(r[1], vec![r[5][0], r[5][1], r[0][2]], "AB_1: A with group 1 from B");
            assert_eq!(r[3], vec![r[0][0], r[0][1], r[5][2]], "BA_1: B with group 1 from A");
            assert_eq!(d.check_layout(&rows(&d)), Ok(()));
            let mut bad = rows(&d);
            bad[8][2] = 0.123;
            assert!(d.check_layout(&bad).unwrap_err().starts_with("row 9 "), "{:?}", d.check_layout(&bad));
            assert!(d.check_layout(&bad[..23]).is_err());
        }
    }

    /// The first 2^m points of the scrambled Sobol sequence stratify every dimension: each of
    /// the 2^m intervals [i/2^m, (i+1)/2^m) holds exactly one point (a (0, m, 1)-net).
    #[test]
    fn quasi_random_rows_stratify_each_dimension() {
        let d = Design { samples: 64, ..design(Method::Sobol) };
        let mut cells = vec![vec![0usize; 64]; 6];
        for row in 0..64 {
            let (a, b) = d.sobol_rows(row);
            for (dim, u) in a.iter().chain(&b).enumerate() {
                cells[dim][(u * 64.0) as usize] += 1;
            }
        }
        assert!(cells.iter().all(|c| c.iter().all(|&n| n == 1)), "{cells:?}");
    }

    /// A design of k parameters in g random groups (every group non-empty).
    fn random_design(method: Method, k: usize, g: usize, assign: &[usize], second_order: bool, seed: u64) -> Design {
        let mut groups: Vec<Vec<usize>> = vec![Vec::new(); g];
        for (p, &a) in assign.iter().take(k).enumerate() {
            groups[if p < g { p } else { a % g }].push(p);
        }
        groups.iter_mut().for_each(|m| m.sort_unstable());
        Design {
            method,
            scales: (0..k).map(|p| 0.5 + p as f64).collect(),
            groups,
            seed,
            samples: 3,
            distribution: Distribution::Uniform,
            levels: 4,
            sequence: if seed.is_multiple_of(2) { Sequence::Sobol } else { Sequence::PseudoRandom },
            second_order,
            given: None,
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 600, rng_seed: proptest::test_runner::RngSeed::Fixed(2019), ..Default::default() })]

        /// Every generated Morris or Sobol design, grouped or not, with or without second order,
        /// has the layout `--samples-from` checks; moving any one coordinate of any one row
        /// (except where that row's value is copied elsewhere unchanged) breaks it, and the
        /// check names a row of the block it broke.
        #[test]
        fn generated_designs_have_their_layout_and_one_change_breaks_it(
            k in 1usize..7,
            g_fraction in 0.0f64..1.0,
            assign in proptest::collection::vec(0usize..7, 7),
            sobol in proptest::bool::ANY,
            second_order in proptest::bool::ANY,
            seed in 0u64..1000,
            row_pick in 0usize..1000,
            col_pick in 0usize..7,
        ) {
            let g = 1 + ((k - 1) as f64 * g_fraction) as usize;
            let method = if sobol { Method::Sobol } else { Method::Morris };
            let d = random_design(method, k, g, &assign, sobol && second_order, seed);
            let mut r = rows(&d);
            proptest::prop_assert_eq!(r.len(), d.len());
            proptest::prop_assert_eq!(d.check_layout(&r), Ok(()));
            // Each factor's parameters move together (Morris) or are crossed together (Sobol).
            let (i, c) = (row_pick % r.len(), col_pick % k);
            r[i][c] += 0.25 * d.scales[c];
            let block = if sobol { d.sobol_step() } else { d.factors() + 1 };
            let err = d.check_layout(&r);
            // In Sobol, every coordinate of every row is copied into another row of its block,
            // but for A when one factor holds every column and there is no BA: AB_1 is then B,
            // and A's values appear nowhere else. In Morris, any change moves a step off Δ or
            // moves a factor that does not move there.
            if sobol && g == 1 && !(second_order) && d.slot(i % block) == Slot::A {
                proptest::prop_assert_eq!(err, Ok(()));
                return Ok(());
            }
            let broken = err.clone().err();
            proptest::prop_assert!(broken.is_some(), "row {} column {} of {:?}", i, c, d);
            let named: usize = broken.unwrap().split(|ch: char| !ch.is_ascii_digit()).find(|w| !w.is_empty()).and_then(|w| w.parse().ok()).unwrap_or(0);
            proptest::prop_assert!(named >= 1 && (named - 1) / block == i / block, "{:?} for row {}", err, i + 1);
        }

        /// Shards partition the samples: consecutive, disjoint, covering 0..total, any N.
        #[test]
        fn shards_partition_the_samples(total in 0usize..100_000, count in 1usize..200) {
            let mut next = 0;
            for index in 1..=count {
                let r = crate::studies::Shard { index, count }.range(total);
                proptest::prop_assert_eq!(r.start, next);
                next = r.end;
            }
            proptest::prop_assert_eq!(next, total);
        }
    }
}
