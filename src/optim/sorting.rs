//! Non-dominated sorting under Pareto domination or Deb's constrained domination (all objectives
//! minimised), by the efficient non-dominated sort (see [`Sorter`]).

use std::cmp::Ordering;

use crate::pareto::compare;
pub use crate::pareto::dominates;

/// Fronts of indices into `points`, best first (front 0 is the non-dominated set). Points with
/// equal objectives share a front; indices within a front are in lexicographic order of objectives.
/// All points are expected to have the same width.
pub fn non_dominated_sort(points: &[Vec<f64>]) -> Vec<Vec<usize>> {
    let width = points.first().map_or(0, Vec::len);
    let flat: Vec<f64> = points.iter().flat_map(|p| p.iter().copied()).collect();
    let mut sorter = Sorter::default();
    sorter.sort(points.len(), width, &flat, None);
    (0..sorter.front_count()).map(|f| sorter.front(f).to_vec()).collect()
}

/// Deb's constrained domination: a feasible point (violation 0) beats an infeasible one, a smaller
/// violation beats a larger, and between feasible points Pareto domination decides.
pub(crate) fn compare_constrained(
    a: &[f64],
    a_violation: f64,
    b: &[f64],
    b_violation: f64,
) -> Ordering {
    if a_violation == 0.0 && b_violation == 0.0 {
        compare(a, b)
    } else if a_violation < b_violation {
        Ordering::Less
    } else if b_violation < a_violation {
        Ordering::Greater
    } else {
        Ordering::Equal
    }
}

/// Reusable buffers for repeated sorts (one per generation), so the loop allocates little.
///
/// Feasible points are sorted by the efficient non-dominated sort with binary search (ENS-BS,
/// Zhang et al. 2015): in lexicographic order no point can dominate an earlier one, so each point
/// joins the first front none of whose members dominates it (fronts are nested, hence the binary
/// search). With one or two objectives only a front's last member needs checking, so the sort is
/// O(N log N). With three, each front keeps its members' (f2, f3) staircase (see [`Staircase`]),
/// so asking whether a front dominates a point is a binary search: O(N log² N) in all, where the
/// plain scan is O(M N²) when one front holds everything (late in a run, the usual case). With
/// more objectives a front's members are scanned. Infeasible points follow, one front per distinct
/// violation, smallest first (Deb's constrained domination).
#[derive(Default)]
pub(crate) struct Sorter {
    /// Feasible indices in lexicographic order of objectives, then infeasible ones by violation.
    sorted: Vec<usize>,
    fronts: Vec<Vec<usize>>,
    /// With three objectives, each front's staircase.
    staircases: Vec<Staircase>,
    /// Rank of each point (0 = first front).
    pub ranks: Vec<usize>,
    /// Indices grouped front by front; front `f` is `order[starts[f]..starts[f + 1]]`.
    order: Vec<usize>,
    starts: Vec<usize>,
}

impl Sorter {
    /// Sorts `count` points whose objectives lie row by row in `objectives` (`width` per point),
    /// under constrained domination when `violations` is given.
    pub fn sort(
        &mut self,
        count: usize,
        width: usize,
        objectives: &[f64],
        violations: Option<&[f64]>,
    ) {
        let Sorter { sorted, fronts, staircases, ranks, order, starts } = self;
        let row = |i: usize| &objectives[i * width..(i + 1) * width];
        let violation = |i: usize| violations.map_or(0.0, |v| v[i]);
        fronts.iter_mut().for_each(Vec::clear);
        staircases.iter_mut().for_each(|s| s.steps.clear());
        let mut front_count = 0;

        sorted.clear();
        sorted.extend((0..count).filter(|&i| violation(i) == 0.0));
        sorted.sort_by(|&a, &b| lexicographic(row(a), row(b)).then(a.cmp(&b)));
        for &p in sorted.iter() {
            let dominated_by = |f: usize| match width {
                // Members of a front, in lexicographic order, have non-increasing last
                // objective: the last member is the only candidate dominator.
                0..=2 => {
                    fronts[f].last().is_some_and(|&q| compare(row(q), row(p)) == Ordering::Less)
                }
                3 => staircases[f].dominates(row(p), row),
                _ => fronts[f].iter().rev().any(|&q| compare(row(q), row(p)) == Ordering::Less),
            };
            let (mut low, mut high) = (0, front_count);
            while low < high {
                let middle = (low + high) / 2;
                if dominated_by(middle) {
                    low = middle + 1;
                } else {
                    high = middle;
                }
            }
            if low == front_count {
                front_count += 1;
                if fronts.len() < front_count {
                    fronts.push(Vec::new());
                }
                if width == 3 && staircases.len() < front_count {
                    staircases.push(Staircase::default());
                }
            }
            fronts[low].push(p);
            if width == 3 {
                staircases[low].insert(p, row(p));
            }
        }

        sorted.clear();
        sorted.extend((0..count).filter(|&i| violation(i) != 0.0));
        sorted.sort_by(|&a, &b| violation(a).total_cmp(&violation(b)).then(a.cmp(&b)));
        for (k, &p) in sorted.iter().enumerate() {
            if k == 0 || violation(p) != violation(sorted[k - 1]) {
                front_count += 1;
                if fronts.len() < front_count {
                    fronts.push(Vec::new());
                }
            }
            fronts[front_count - 1].push(p);
        }

        ranks.clear();
        ranks.resize(count, 0);
        order.clear();
        starts.clear();
        for (rank, front) in fronts[..front_count].iter().enumerate() {
            starts.push(order.len());
            for &i in front {
                ranks[i] = rank;
            }
            order.extend_from_slice(front);
        }
        starts.push(order.len());
    }

    pub fn front_count(&self) -> usize {
        self.starts.len().saturating_sub(1)
    }

    pub fn front(&self, f: usize) -> &[usize] {
        &self.order[self.starts[f]..self.starts[f + 1]]
    }
}

/// The members of a three-objective front that no other member beats in (f2, f3): f2 increasing,
/// f3 strictly decreasing. Points arrive in lexicographic order, so every member q has
/// q.f1 ≤ p.f1 for a newcomer p; q then dominates p exactly when q ≤ p in f2 and f3 and q ≠ p. If
/// any member does, the step with the largest f2 ≤ p.f2 (the lowest f3 there) does too.
#[derive(Default)]
struct Staircase {
    /// (f2, f3, index of the point).
    steps: Vec<(f64, f64, usize)>,
}

impl Staircase {
    fn dominates<'a>(&self, p: &[f64], row: impl Fn(usize) -> &'a [f64]) -> bool {
        let below = self.steps.partition_point(|s| s.0 <= p[1]);
        below > 0 && {
            let (_, f3, q) = self.steps[below - 1];
            f3 <= p[2] && row(q) != p
        }
    }

    /// Adds member `p`, dropping the steps it beats in (f2, f3); nothing if a step beats it.
    fn insert(&mut self, index: usize, p: &[f64]) {
        let below = self.steps.partition_point(|s| s.0 <= p[1]);
        if below > 0 && self.steps[below - 1].1 <= p[2] {
            return;
        }
        let start = self.steps.partition_point(|s| s.0 < p[1]);
        let end = start + self.steps[start..].partition_point(|s| s.1 >= p[2]);
        self.steps.splice(start..end, [(p[1], p[2], index)]);
    }
}

/// Lexicographic order by value (`-0.0 == 0.0`, as domination sees them).
fn lexicographic(a: &[f64], b: &[f64]) -> Ordering {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.partial_cmp(y).unwrap_or(Ordering::Equal))
        .find(|o| o.is_ne())
        .unwrap_or(Ordering::Equal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Ranks by the definition: peel off the points no remaining point dominates.
    fn brute_force_ranks(points: &[Vec<f64>]) -> Vec<usize> {
        let mut rank = vec![usize::MAX; points.len()];
        let mut current = 0;
        while rank.contains(&usize::MAX) {
            let remaining: Vec<usize> =
                (0..points.len()).filter(|&i| rank[i] == usize::MAX).collect();
            let front: Vec<usize> = remaining
                .iter()
                .copied()
                .filter(|&i| !remaining.iter().any(|&j| dominates(&points[j], &points[i])))
                .collect();
            for i in front {
                rank[i] = current;
            }
            current += 1;
        }
        rank
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        // Small integer grids make ties and duplicates common.
        #[test]
        fn matches_brute_force(points in prop::collection::vec(prop::collection::vec(0..5i32, 4), 0..40),
                               width in 1usize..=4) {
            let points: Vec<Vec<f64>> = points.iter().map(|p| p[..width].iter().map(|&v| v as f64).collect()).collect();
            let fronts = non_dominated_sort(&points);
            let mut ranks = vec![usize::MAX; points.len()];
            for (r, front) in fronts.iter().enumerate() {
                for &i in front {
                    prop_assert_eq!(ranks[i], usize::MAX, "index {} in two fronts", i);
                    ranks[i] = r;
                }
            }
            prop_assert_eq!(ranks, brute_force_ranks(&points));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(100))]
        // Larger three-objective sets: long staircases, with steps replaced and ties in f2 or f3.
        #[test]
        fn three_objectives_match_brute_force(points in prop::collection::vec(prop::collection::vec(0..12i32, 3), 0..150)) {
            let points: Vec<Vec<f64>> = points.iter().map(|p| p.iter().map(|&v| v as f64).collect()).collect();
            let fronts = non_dominated_sort(&points);
            let mut ranks = vec![usize::MAX; points.len()];
            for (r, front) in fronts.iter().enumerate() {
                for &i in front {
                    ranks[i] = r;
                }
            }
            prop_assert_eq!(ranks, brute_force_ranks(&points));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn constrained_matches_brute_force(points in prop::collection::vec((prop::collection::vec(0..4i32, 3), 0..3i32), 0..40)) {
            let objectives: Vec<f64> = points.iter().flat_map(|(p, _)| p.iter().map(|&v| v as f64)).collect();
            let violations: Vec<f64> = points.iter().map(|&(_, v)| v as f64 / 2.0).collect();
            let n = points.len();
            let row = |i: usize| &objectives[i * 3..(i + 1) * 3];
            let mut expected = vec![usize::MAX; n];
            let mut current = 0;
            while expected.contains(&usize::MAX) {
                let remaining: Vec<usize> = (0..n).filter(|&i| expected[i] == usize::MAX).collect();
                let front: Vec<usize> = remaining.iter().copied().filter(|&i| !remaining.iter().any(|&j| {
                    compare_constrained(row(j), violations[j], row(i), violations[i]) == Ordering::Less
                })).collect();
                for i in front {
                    expected[i] = current;
                }
                current += 1;
            }
            let mut sorter = Sorter::default();
            sorter.sort(n, 3, &objectives, Some(&violations));
            prop_assert_eq!(&sorter.ranks, &expected);
        }
    }

    #[test]
    fn constrained_domination_prefers_feasible_then_smaller_violation() {
        let objectives = [0.0, 0.0, 5.0, 5.0, 1.0, 1.0, 2.0, 0.5];
        let violations = [2.0, 0.0, 1.0, 0.0];
        let mut sorter = Sorter::default();
        sorter.sort(4, 2, &objectives, Some(&violations));
        // Feasible: (5,5) and (2,0.5); (2,0.5) dominates (5,5). Then violation 1, then 2.
        assert_eq!(sorter.ranks, vec![3, 1, 2, 0]);
    }

    #[test]
    fn duplicates_share_a_front() {
        let fronts = non_dominated_sort(&[vec![1.0, 2.0], vec![1.0, 2.0], vec![2.0, 3.0]]);
        assert_eq!(fronts, vec![vec![0, 1], vec![2]]);
    }
}
