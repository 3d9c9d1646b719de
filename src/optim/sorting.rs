//! Non-dominated sorting: Deb's fast sort (O(M N²) comparisons, each pair compared once), under
//! Pareto domination or Deb's constrained domination. All objectives are minimised.

use std::cmp::Ordering;

/// Whether `a` Pareto-dominates `b`: no worse in every objective and better in at least one.
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    compare(a, b) == Ordering::Less
}

/// Fronts of indices into `points`, best first (front 0 is the non-dominated set). Points with
/// equal objectives share a front; indices within a front are in increasing order of discovery.
/// All points are expected to have the same width.
pub fn non_dominated_sort(points: &[Vec<f64>]) -> Vec<Vec<usize>> {
    let width = points.first().map_or(0, Vec::len);
    let flat: Vec<f64> = points.iter().flat_map(|p| p.iter().copied()).collect();
    let mut sorter = Sorter::default();
    sorter.sort(points.len(), width, &flat, None);
    (0..sorter.front_count()).map(|f| sorter.front(f).to_vec()).collect()
}

/// `Less`: `a` dominates `b`; `Greater`: `b` dominates `a`; `Equal`: neither.
pub(crate) fn compare(a: &[f64], b: &[f64]) -> Ordering {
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

/// Reusable buffers for repeated sorts (one per generation), so the loop allocates nothing.
#[derive(Default)]
pub(crate) struct Sorter {
    /// For each point, the points it dominates.
    dominated: Vec<Vec<usize>>,
    /// For each point, how many points dominate it (consumed while peeling fronts).
    dominator_count: Vec<usize>,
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
        let Sorter { dominated, dominator_count, ranks, order, starts } = self;
        if dominated.len() < count {
            dominated.resize_with(count, Vec::new);
        }
        dominated[..count].iter_mut().for_each(Vec::clear);
        dominator_count.clear();
        dominator_count.resize(count, 0);
        for i in 0..count {
            let a = &objectives[i * width..(i + 1) * width];
            for j in i + 1..count {
                let b = &objectives[j * width..(j + 1) * width];
                let relation = match violations {
                    Some(v) => compare_constrained(a, v[i], b, v[j]),
                    None => compare(a, b),
                };
                match relation {
                    Ordering::Less => {
                        dominated[i].push(j);
                        dominator_count[j] += 1;
                    }
                    Ordering::Greater => {
                        dominated[j].push(i);
                        dominator_count[i] += 1;
                    }
                    Ordering::Equal => {}
                }
            }
        }
        ranks.clear();
        ranks.resize(count, 0);
        order.clear();
        starts.clear();
        order.extend((0..count).filter(|&i| dominator_count[i] == 0));
        let (mut start, mut rank) = (0, 0);
        while start < order.len() {
            starts.push(start);
            let end = order.len();
            for k in start..end {
                let i = order[k];
                ranks[i] = rank;
                for &j in &dominated[i] {
                    dominator_count[j] -= 1;
                    if dominator_count[j] == 0 {
                        order.push(j);
                    }
                }
            }
            start = end;
            rank += 1;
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
        fn matches_brute_force(points in prop::collection::vec(prop::collection::vec(0..5i32, 3), 0..40),
                               width in 1usize..=3) {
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
