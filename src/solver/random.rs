//! Seeded pseudo-random numbers that never change between releases (xoshiro256++), and Latin
//! hypercube samples for multi-start fits.

use rand_core::{RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// xoshiro256++ (Blackman & Vigna 2021) from rand_xoshiro, seeded through Rng as that
/// crate does: a fixed algorithm, so a seed always gives the same samples.
#[derive(Clone, Debug)]
pub struct Rng(Xoshiro256PlusPlus);

impl Rng {
    /// A generator from a seed (any u64).
    pub fn new(seed: u64) -> Self {
        Rng(Xoshiro256PlusPlus::seed_from_u64(seed))
    }

    /// A generator for item `index` of a stream seeded by `seed`, independent of the others
    /// (its state is four Rng outputs of a seed mixed with the index).
    pub fn for_item(seed: u64, index: u64) -> Self {
        Rng::new(seed ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [0, 1), 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform integer in 0..n (0 for n = 0).
    pub fn below(&mut self, n: usize) -> usize {
        let k = (self.uniform() * n as f64) as usize;
        // u·n can round up to n itself; wrap it to 0 without an integer division.
        if k >= n {
            k - n
        } else {
            k
        }
    }
}

/// `n` points of a Latin hypercube in [0, 1)^dim: each coordinate has exactly one point in
/// each of its n strata.
pub(crate) fn latin_hypercube(n: usize, dim: usize, rng: &mut Rng) -> Vec<Vec<f64>> {
    let mut points = vec![vec![0.0; dim]; n];
    for d in 0..dim {
        let mut strata: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            strata.swap(i, rng.below(i + 1));
        }
        for (p, s) in points.iter_mut().zip(strata) {
            p[d] = (s as f64 + rng.uniform()) / n as f64;
        }
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn below_stays_in_range_and_wraps_like_a_modulo() {
        let mut g = Rng::new(7);
        for n in [0usize, 1, 2, 3, 10, 1000, 100_003] {
            for _ in 0..2000 {
                let mut h = g.clone();
                let k = g.below(n);
                assert!(k < n.max(1));
                assert_eq!(k, (h.uniform() * n as f64) as usize % n.max(1));
            }
        }
    }

    #[test]
    fn the_stream_of_a_seed_is_pinned() {
        // xoshiro256++ seeded with four Rng outputs of 1234567, computed with an
        // independent Python transcription of both reference algorithms: a dependency update
        // that changed the stream (and so every study's samples) would fail here.
        let mut g = Rng::new(1234567);
        assert_eq!(
            [g.next_u64(), g.next_u64(), g.next_u64()],
            [437095814655224680, 8127161015984454572, 18128670339019551454]
        );
    }

    #[test]
    fn latin_hypercube_fills_every_stratum_once() {
        let mut g = Rng::new(7);
        let pts = latin_hypercube(10, 3, &mut g);
        for d in 0..3 {
            let mut seen: Vec<usize> = pts.iter().map(|p| (p[d] * 10.0) as usize).collect();
            seen.sort();
            assert_eq!(seen, (0..10).collect::<Vec<_>>());
        }
    }
}
