//! The hypervolume indicator: the measure of the region dominated by a set of points and bounded
//! by a reference point (all objectives minimised).
//!
//! Exact in every dimension: an O(n log n) sweep for 2 objectives, an O(n log n) sweep over a
//! staircase (Beume et al. 2009) for 3, and for 4 or more objectives slicing along the last
//! objective down to the 3-objective sweep, exact but O(n^(d-2) log n): fine for the fronts of
//! a few hundred points that NSGA-II keeps, slow beyond.

use std::cmp::Ordering;
use std::collections::BTreeMap;

/// Hypervolume of `points` against `reference`. Points that do not strictly dominate the reference
/// add nothing; points of another width than `reference` are ignored.
pub fn hypervolume(points: &[Vec<f64>], reference: &[f64]) -> f64 {
    let views: Vec<&[f64]> = points.iter().map(Vec::as_slice).collect();
    hypervolume_of(&views, reference)
}

pub(crate) fn hypervolume_of(points: &[&[f64]], reference: &[f64]) -> f64 {
    let inside: Vec<&[f64]> = points
        .iter()
        .copied()
        .filter(|p| p.len() == reference.len() && p.iter().zip(reference).all(|(v, r)| v < r))
        .collect();
    slice(inside, reference)
}

fn slice(mut points: Vec<&[f64]>, reference: &[f64]) -> f64 {
    match reference.len() {
        _ if points.is_empty() => 0.0,
        0 => 0.0,
        1 => reference[0] - points.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min),
        2 => sweep_2d(&mut points, reference),
        3 => sweep_3d(&mut points, reference),
        d => {
            points.sort_by(|a, b| a[d - 1].total_cmp(&b[d - 1]));
            let mut volume = 0.0;
            for i in 0..points.len() {
                let next = points.get(i + 1).map_or(reference[d - 1], |p| p[d - 1]);
                let height = next - points[i][d - 1];
                if height > 0.0 {
                    let projected: Vec<&[f64]> = points[..=i].iter().map(|p| &p[..d - 1]).collect();
                    volume += slice(projected, &reference[..d - 1]) * height;
                }
            }
            volume
        }
    }
}

fn sweep_2d(points: &mut [&[f64]], reference: &[f64]) -> f64 {
    points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let (mut top, mut area) = (reference[1], 0.0);
    for p in points.iter() {
        if p[1] < top {
            area += (reference[0] - p[0]) * (top - p[1]);
            top = p[1];
        }
    }
    area
}

/// An `f64` ordered by `total_cmp`, as a map key.
#[derive(Clone, Copy, PartialEq)]
struct Key(f64);
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Key {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// Sweeps up the third objective, keeping the 2-D non-dominated staircase of the points seen so
/// far (x → y, y decreasing in x) and its dominated area.
fn sweep_3d(points: &mut [&[f64]], reference: &[f64]) -> f64 {
    points.sort_by(|a, b| a[2].total_cmp(&b[2]));
    let mut staircase: BTreeMap<Key, f64> = BTreeMap::new();
    let (mut area, mut volume) = (0.0, 0.0);
    for i in 0..points.len() {
        area += insert(&mut staircase, points[i][0], points[i][1], reference);
        let next = points.get(i + 1).map_or(reference[2], |p| p[2]);
        volume += area * (next - points[i][2]);
    }
    volume
}

/// Adds (x, y) to the staircase; the area it adds.
fn insert(staircase: &mut BTreeMap<Key, f64>, x: f64, y: f64, reference: &[f64]) -> f64 {
    if let Some((_, &left_y)) = staircase.range(..=Key(x)).next_back() {
        if left_y <= y {
            return 0.0; // dominated in the projection
        }
    }
    let mut top = staircase.range(..Key(x)).next_back().map_or(reference[1], |(_, &v)| v);
    let (mut from, mut gain) = (x, 0.0);
    loop {
        match staircase.range(Key(x)..).next().map(|(k, &v)| (k.0, v)) {
            Some((next_x, next_y)) if next_y >= y => {
                gain += (next_x - from) * (top - y);
                from = next_x;
                top = next_y;
                staircase.remove(&Key(next_x));
            }
            Some((next_x, _)) => {
                gain += (next_x - from) * (top - y);
                break;
            }
            None => {
                gain += (reference[0] - from) * (top - y);
                break;
            }
        }
    }
    staircase.insert(Key(x), y);
    gain
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Inclusion–exclusion over all subsets: the union of the boxes [p, reference].
    fn brute_force(points: &[Vec<f64>], reference: &[f64]) -> f64 {
        let n = points.len();
        let mut total = 0.0;
        for mask in 1u32..(1 << n) {
            let mut volume = 1.0;
            for (d, r) in reference.iter().enumerate() {
                let corner = (0..n)
                    .filter(|i| mask & (1 << i) != 0)
                    .map(|i| points[i][d])
                    .fold(f64::NEG_INFINITY, f64::max);
                volume *= (r - corner).max(0.0);
            }
            total += if mask.count_ones() % 2 == 1 { volume } else { -volume };
        }
        total
    }

    fn point_sets(width: usize) -> impl Strategy<Value = Vec<Vec<f64>>> {
        // A coarse grid (ties, duplicates) mixed with continuous values; some beyond the reference.
        let value = prop_oneof![(0..6i32).prop_map(|v| v as f64 / 5.0), 0.0..1.2f64];
        prop::collection::vec(prop::collection::vec(value, width), 0..9)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(150))]
        #[test]
        fn two_objectives_match_brute_force(points in point_sets(2)) {
            let r = [1.1, 1.0];
            prop_assert!((hypervolume(&points, &r) - brute_force(&points, &r)).abs() < 1e-9);
        }
        #[test]
        fn three_objectives_match_brute_force(points in point_sets(3)) {
            let r = [1.1, 1.0, 1.05];
            prop_assert!((hypervolume(&points, &r) - brute_force(&points, &r)).abs() < 1e-9);
        }
        #[test]
        fn four_objectives_match_brute_force(points in point_sets(4)) {
            let r = [1.1, 1.0, 1.05, 1.2];
            prop_assert!((hypervolume(&points, &r) - brute_force(&points, &r)).abs() < 1e-9);
        }
    }

    #[test]
    fn simple_cases() {
        assert_eq!(hypervolume(&[], &[1.0, 1.0]), 0.0);
        assert_eq!(hypervolume(&[vec![0.5, 0.5]], &[1.0, 1.0]), 0.25);
        assert_eq!(hypervolume(&[vec![0.5, 1.0]], &[1.0, 1.0]), 0.0, "on the reference's edge");
        assert_eq!(hypervolume(&[vec![0.0, 0.0, 0.0]], &[1.0, 2.0, 3.0]), 6.0);
    }
}
