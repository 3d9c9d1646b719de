//! Latin-hypercube draws: N points in (0, 1)^d, each coordinate's N values in N distinct equal
//! strata, from one seed. Generated up front in one sequence, so the draws do not depend on how
//! many threads then solve them; the same seed gives the same draws for every design (common
//! random numbers).

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
}
