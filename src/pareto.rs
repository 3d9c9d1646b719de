//! Pareto domination (minimisation), the one definition shared by the optimiser's sorting, the
//! sweep's non-dominated designs and the accuracy study's frontier.

use std::cmp::Ordering;

/// Whether `a` Pareto-dominates `b`: no worse in every objective and better in at least one.
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    compare(a, b) == Ordering::Less
}

/// `Less`: `a` dominates `b`; `Greater`: `b` dominates `a`; `Equal`: neither.
pub fn compare(a: &[f64], b: &[f64]) -> Ordering {
    let (mut a_better, mut b_better) = (false, false);
    for (x, y) in a.iter().zip(b) {
        if x < y {
            a_better = true;
        } else if y < x {
            b_better = true;
        }
        if a_better && b_better {
            return Ordering::Equal;
        }
    }
    match (a_better, b_better) {
        (true, false) => Ordering::Less,
        (false, true) => Ordering::Greater,
        _ => Ordering::Equal,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn domination_needs_one_strict_improvement() {
        assert!(dominates(&[1.0, 2.0], &[1.0, 3.0]));
        assert!(!dominates(&[1.0, 3.0], &[1.0, 3.0]), "equal points do not dominate");
        assert!(!dominates(&[0.0, 4.0], &[1.0, 3.0]), "a trade-off does not dominate");
        assert_eq!(compare(&[2.0, 2.0], &[1.0, 1.0]), Ordering::Greater);
    }
}
