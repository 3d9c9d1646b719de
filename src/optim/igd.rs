//! Inverted generational distance (IGD) and its Pareto-compliant variant IGD+ (Ishibuchi et al.
//! 2015): how far, on average, a reference front's points are from the nearest obtained point.

/// Mean over `reference` of the Euclidean distance to the nearest point of `front`. Infinite for
/// an empty front, NaN for an empty reference.
pub fn igd(front: &[Vec<f64>], reference: &[Vec<f64>]) -> f64 {
    mean_nearest(front, reference, |a, z| a.iter().zip(z).map(|(a, z)| (a - z).powi(2)).sum())
}

/// Like [`igd`], but a point counts only the amounts by which it is worse than the reference
/// point (`max(a_i − z_i, 0)`), so that a front that dominates another never scores worse.
pub fn igd_plus(front: &[Vec<f64>], reference: &[Vec<f64>]) -> f64 {
    mean_nearest(front, reference, |a, z| {
        a.iter().zip(z).map(|(a, z)| (a - z).max(0.0).powi(2)).sum()
    })
}

fn mean_nearest(
    front: &[Vec<f64>],
    reference: &[Vec<f64>],
    squared: impl Fn(&[f64], &[f64]) -> f64,
) -> f64 {
    let total: f64 = reference
        .iter()
        .map(|z| front.iter().map(|a| squared(a, z)).fold(f64::INFINITY, f64::min).sqrt())
        .sum();
    total / reference.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sets() -> impl Strategy<Value = Vec<Vec<f64>>> {
        prop::collection::vec(prop::collection::vec(0.0..1.0f64, 2), 1..12)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(100))]
        #[test]
        fn matches_the_definition(front in sets(), reference in sets()) {
            // Brute force by explicit loops over every pair.
            let (mut plain, mut plus) = (0.0, 0.0);
            for z in &reference {
                let (mut best, mut best_plus) = (f64::INFINITY, f64::INFINITY);
                for a in &front {
                    let d = ((a[0] - z[0]).powi(2) + (a[1] - z[1]).powi(2)).sqrt();
                    let dp = ((a[0] - z[0]).max(0.0).powi(2) + (a[1] - z[1]).max(0.0).powi(2)).sqrt();
                    best = best.min(d);
                    best_plus = best_plus.min(dp);
                }
                plain += best;
                plus += best_plus;
            }
            let n = reference.len() as f64;
            prop_assert!((igd(&front, &reference) - plain / n).abs() < 1e-12);
            prop_assert!((igd_plus(&front, &reference) - plus / n).abs() < 1e-12);
            prop_assert!(igd_plus(&front, &reference) <= igd(&front, &reference) + 1e-12);
            prop_assert!(igd(&reference, &reference).abs() < 1e-12);
        }
    }

    #[test]
    fn dominating_front_scores_zero_igd_plus() {
        let reference = vec![vec![0.5, 0.5], vec![1.0, 0.0]];
        assert_eq!(igd_plus(&[vec![0.0, 0.0]], &reference), 0.0);
        assert!(igd(&[vec![0.0, 0.0]], &reference) > 0.5);
        assert!(igd(&[], &reference).is_infinite());
    }
}
