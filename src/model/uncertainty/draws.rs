//! The uniform draws of a sampling analysis: N points in (0, 1)^d from one seed, either a Latin
//! hypercube (each coordinate's N values in N distinct equal strata) or scrambled Sobol' points
//! (Owen-scrambled, seeded, from `sobol_burley`). Generated up front in one sequence, so the
//! draws do not depend on how many threads then solve them; the same seed gives the same draws
//! for every design (common random numbers).

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How the points fill the unit cube; named in documents as [`Sequence::name`] gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sequence {
    #[default]
    LatinHypercube,
    /// Owen-scrambled Sobol' points; balanced best when the number of draws is a power of two.
    Sobol,
}

impl Sequence {
    /// The name the documents use.
    pub fn name(self) -> &'static str {
        match self {
            Self::LatinHypercube => "latin_hypercube",
            Self::Sobol => "sobol",
        }
    }

    /// `samples` points of dimension `dimensions` from `seed`, `[sample][dimension]`.
    pub fn points(self, samples: usize, dimensions: usize, seed: u64) -> Vec<Vec<f64>> {
        match self {
            Self::LatinHypercube => latin_hypercube(samples, dimensions, seed),
            Self::Sobol => sobol(samples, dimensions, seed),
        }
    }
}

/// The most Sobol' points the generator gives (its index is 16 bits).
pub const MAX_SOBOL_SAMPLES: usize = 1 << 16;
/// The most Sobol' dimensions the generator has direction numbers for.
pub const MAX_SOBOL_DIMENSIONS: usize = sobol_burley::NUM_DIMENSIONS as usize;

/// `samples` Owen-scrambled Sobol' points of dimension `dimensions`, `[sample][dimension]`.
///
/// # Panics
/// When `samples` or `dimensions` exceed [`MAX_SOBOL_SAMPLES`] or [`MAX_SOBOL_DIMENSIONS`]
/// (validation keeps the documents well below both).
pub fn sobol(samples: usize, dimensions: usize, seed: u64) -> Vec<Vec<f64>> {
    assert!(samples <= MAX_SOBOL_SAMPLES && dimensions <= MAX_SOBOL_DIMENSIONS);
    // The generator takes a 32-bit seed: fold both halves in so every bit of ours counts.
    let seed = (seed ^ (seed >> 32)) as u32;
    // The generator's numbers are multiples of 2^-24 in [0, 1): move each to the middle of its
    // cell, so none is exactly 0 (the inverse transforms are infinite there).
    let half_cell = 0.5 / f64::from(1u32 << 24);
    (0..samples as u32)
        .map(|i| {
            (0..dimensions as u32)
                .map(|d| f64::from(sobol_burley::sample(i, d, seed)) + half_cell)
                .collect()
        })
        .collect()
}

/// `samples` points of dimension `dimensions`, `[sample][dimension]`.
pub fn latin_hypercube(samples: usize, dimensions: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut points = vec![vec![0.0; dimensions]; samples];
    let mut strata: Vec<usize> = (0..samples).collect();
    for d in 0..dimensions {
        strata.shuffle(&mut rng);
        for (point, &stratum) in points.iter_mut().zip(&strata) {
            let jitter: f64 = rng.gen();
            // Never exactly 0 or 1: the inverse transforms are infinite there.
            point[d] = ((stratum as f64 + jitter) / samples as f64)
                .clamp(f64::EPSILON, 1.0 - f64::EPSILON);
        }
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documents_name_each_sequence_as_it_reports_itself() {
        for sequence in [Sequence::LatinHypercube, Sequence::Sobol] {
            let read: Sequence = serde_json::from_value(sequence.name().into()).unwrap();
            assert_eq!(read, sequence);
        }
        assert!(serde_json::from_value::<Sequence>("halton".into()).is_err());
    }

    #[test]
    fn each_coordinate_fills_every_stratum_once() {
        let n = 50;
        let points = latin_hypercube(n, 3, 7);
        for d in 0..3 {
            let mut strata: Vec<usize> =
                points.iter().map(|p| (p[d] * n as f64).floor() as usize).collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "dimension {d}");
        }
        assert_eq!(points, latin_hypercube(n, 3, 7), "same seed, same draws");
        assert_ne!(points, latin_hypercube(n, 3, 8));
    }

    #[test]
    fn sobol_points_are_balanced_and_seeded() {
        // 64 points of a (t, m, s)-net: each coordinate has exactly one point in each of the 64
        // equal intervals, and every pair of coordinates puts 4 in each of the 4×4 squares.
        let n = 64;
        let points = sobol(n, 4, 11);
        for d in 0..4 {
            let mut cells: Vec<usize> =
                points.iter().map(|p| (p[d] * n as f64).floor() as usize).collect();
            cells.sort_unstable();
            assert_eq!(cells, (0..n).collect::<Vec<_>>(), "dimension {d}");
            assert!(points.iter().all(|p| p[d] > 0.0 && p[d] < 1.0));
        }
        let mut squares = [[0usize; 4]; 4];
        for p in &points {
            squares[(p[0] * 4.0) as usize][(p[1] * 4.0) as usize] += 1;
        }
        assert_eq!(squares, [[4; 4]; 4], "dimensions 0 and 1 stratify jointly");
        assert_eq!(points, sobol(n, 4, 11), "same seed, same draws");
        assert_ne!(points, sobol(n, 4, 12));
        assert_ne!(points, sobol(n, 4, 11 + (1 << 40)), "the seed's high bits count");
    }
}
