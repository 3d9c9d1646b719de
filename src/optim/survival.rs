//! Selection in NSGA-II: crowding distance, elitist (μ+λ) survival by constrained non-dominated
//! rank then crowding, and the binary mating tournament.

use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::population::Individual;
use super::sorting::{compare_constrained, Sorter};
use std::cmp::Ordering;

/// Crowding distance of a front's extreme points. Finite (not `f64::INFINITY`) so that
/// checkpoints serialise to plain JSON; real distances are at most the number of objectives.
pub(crate) const BOUNDARY_CROWDING: f64 = f64::MAX;

/// Buffers reused from generation to generation.
#[derive(Default)]
pub(crate) struct Survival {
    sorter: Sorter,
    objectives: Vec<f64>,
    violations: Vec<f64>,
    crowding: Vec<f64>,
    unique: Vec<usize>,
    by_objective: Vec<usize>,
}

impl Survival {
    /// Keeps the best `survivors` of `candidates`, in front order, with their rank and crowding
    /// distance set (crowding computed over each whole front, as Deb et al. and pymoo do). Ties
    /// in crowding on the splitting front are broken at random with `rng` (pymoo's
    /// `randomized_argsort`), so no position in the population is favoured.
    pub fn select(
        &mut self,
        mut candidates: Vec<Individual>,
        survivors: usize,
        rng: &mut ChaCha8Rng,
    ) -> Vec<Individual> {
        let count = candidates.len();
        let width = candidates.first().map_or(0, |c| c.objectives.len());
        self.objectives.clear();
        self.violations.clear();
        for c in &candidates {
            self.objectives.extend_from_slice(&c.objectives);
            self.violations.push(c.violation);
        }
        self.sorter.sort(count, width, &self.objectives, Some(&self.violations));
        self.crowding.clear();
        self.crowding.resize(count, 0.0);

        let mut chosen = Vec::with_capacity(survivors.min(count));
        for f in 0..self.sorter.front_count() {
            if chosen.len() >= survivors {
                break;
            }
            let front = self.sorter.front(f);
            assign_crowding(
                &self.objectives,
                width,
                front,
                &mut self.crowding,
                &mut self.unique,
                &mut self.by_objective,
                rng,
            );
            if chosen.len() + front.len() <= survivors {
                chosen.extend_from_slice(front);
            } else {
                // The splitting front: most isolated first. Shuffled first, so that the stable
                // sort leaves ties (the extremes, at least) in random order.
                let start = chosen.len();
                chosen.extend_from_slice(front);
                chosen[start..].shuffle(rng);
                let crowding = &self.crowding;
                chosen[start..].sort_by(|&a, &b| crowding[b].total_cmp(&crowding[a]));
                chosen.truncate(survivors);
            }
        }

        for &i in &chosen {
            candidates[i].rank = self.sorter.ranks[i];
            candidates[i].crowding = self.crowding[i];
        }
        let mut slots: Vec<Option<Individual>> = candidates.into_iter().map(Some).collect();
        chosen.iter().filter_map(|&i| slots[i].take()).collect()
    }
}

/// Crowding distance (pymoo's convention): per objective, the gap between a point's neighbours
/// normalised by the front's range; extremes get [`BOUNDARY_CROWDING`]; exact duplicates after the
/// first get 0, so that copies are the first to go. Points that tie in an objective are ordered
/// at random, as pymoo's front order leaves them, rather than lexicographically, which always gave
/// a tied extreme's boundary (and the larger gap) to the same one of them.
fn assign_crowding(
    objectives: &[f64],
    width: usize,
    front: &[usize],
    crowding: &mut [f64],
    unique: &mut Vec<usize>,
    by_objective: &mut Vec<usize>,
    rng: &mut ChaCha8Rng,
) {
    let row = |i: usize| &objectives[i * width..(i + 1) * width];
    unique.clear();
    unique.extend_from_slice(front);
    unique.sort_by(|&a, &b| lexicographic(row(a), row(b)).then(a.cmp(&b)));
    unique.dedup_by(|later, earlier| {
        let duplicate = row(*later) == row(*earlier);
        if duplicate {
            crowding[*later] = 0.0;
        }
        duplicate
    });
    if unique.len() <= 2 {
        for &i in unique.iter() {
            crowding[i] = BOUNDARY_CROWDING;
        }
        return;
    }
    for &i in unique.iter() {
        crowding[i] = 0.0;
    }
    unique.shuffle(rng);
    for m in 0..width {
        by_objective.clear();
        by_objective.extend_from_slice(unique);
        by_objective
            .sort_by(|&a, &b| objectives[a * width + m].total_cmp(&objectives[b * width + m]));
        let first = by_objective[0];
        let last = by_objective[by_objective.len() - 1];
        crowding[first] = BOUNDARY_CROWDING;
        crowding[last] = BOUNDARY_CROWDING;
        let range = objectives[last * width + m] - objectives[first * width + m];
        if range <= 0.0 {
            continue;
        }
        for k in 1..by_objective.len() - 1 {
            let i = by_objective[k];
            if crowding[i] == BOUNDARY_CROWDING {
                continue;
            }
            let gap = objectives[by_objective[k + 1] * width + m]
                - objectives[by_objective[k - 1] * width + m];
            crowding[i] += gap / range;
        }
    }
}

fn lexicographic(a: &[f64], b: &[f64]) -> Ordering {
    a.iter().zip(b).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne()).unwrap_or(Ordering::Equal)
}

/// Binary tournament: `count` winners (indices into `population`). Competitors come from
/// concatenated random permutations, so every individual competes about equally often. The winner
/// c-dominates the other; otherwise the larger crowding distance; otherwise a coin toss.
pub(crate) fn tournament(
    population: &[Individual],
    count: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<usize> {
    let n = population.len();
    let mut competitors = Vec::with_capacity(2 * count + n);
    let mut permutation: Vec<usize> = (0..n).collect();
    while competitors.len() < 2 * count {
        permutation.shuffle(rng);
        competitors.extend_from_slice(&permutation);
    }
    competitors
        .chunks_exact(2)
        .take(count)
        .map(|pair| {
            let (a, b) = (&population[pair[0]], &population[pair[1]]);
            match compare_constrained(&a.objectives, a.violation, &b.objectives, b.violation) {
                Ordering::Less => pair[0],
                Ordering::Greater => pair[1],
                Ordering::Equal if a.crowding > b.crowding => pair[0],
                Ordering::Equal if b.crowding > a.crowding => pair[1],
                Ordering::Equal => pair[usize::from(rng.gen::<bool>())],
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn individual(objectives: &[f64], violation: f64) -> Individual {
        Individual {
            x: vec![],
            objectives: objectives.to_vec(),
            constraints: vec![],
            outputs: vec![],
            violation,
            failure: None,
            rank: 0,
            crowding: 0.0,
        }
    }

    #[test]
    fn crowding_of_a_line_front() {
        let objectives = [0.0, 4.0, 1.0, 3.0, 3.0, 1.0, 4.0, 0.0, 1.0, 3.0];
        let mut crowding = vec![-1.0; 5];
        let (mut u, mut b) = (vec![], vec![]);
        let mut rng = rand::SeedableRng::seed_from_u64(2);
        assign_crowding(&objectives, 2, &[0, 1, 2, 3, 4], &mut crowding, &mut u, &mut b, &mut rng);
        assert_eq!(crowding[0], BOUNDARY_CROWDING);
        assert_eq!(crowding[3], BOUNDARY_CROWDING);
        // Point 1: neighbours 0 and 2 in both objectives: 3/4 + 3/4.
        assert!((crowding[1] - 1.5).abs() < 1e-12);
        assert!((crowding[2] - 1.5).abs() < 1e-12);
        assert_eq!(crowding[4], 0.0, "the duplicate of point 1");
    }

    #[test]
    fn tied_extremes_share_the_boundary_at_random() {
        use rand::SeedableRng;
        // Points 0 and 1 tie at the lowest f3; either may hold that boundary.
        let objectives =
            [1.0, 3.0, 0.0, 3.0, 1.0, 0.0, 2.0, 2.0, 1.0, 0.0, 4.0, 2.0, 4.0, 0.0, 2.0];
        let (mut crowding, mut u, mut b) = (vec![0.0; 5], vec![], vec![]);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut boundary_held = [0; 2];
        for _ in 0..40 {
            assign_crowding(
                &objectives,
                3,
                &[0, 1, 2, 3, 4],
                &mut crowding,
                &mut u,
                &mut b,
                &mut rng,
            );
            assert_eq!([crowding[3], crowding[4]], [BOUNDARY_CROWDING; 2]);
            assert!((crowding[0] == BOUNDARY_CROWDING) != (crowding[1] == BOUNDARY_CROWDING));
            boundary_held[usize::from(crowding[1] == BOUNDARY_CROWDING)] += 1;
        }
        assert!(boundary_held.iter().all(|&n| n >= 8), "{boundary_held:?}");
    }

    #[test]
    fn survival_keeps_best_fronts_and_most_isolated() {
        let candidates = vec![
            individual(&[0.0, 4.0], 0.0),
            individual(&[1.0, 3.9], 0.0),
            individual(&[2.0, 2.0], 0.0),
            individual(&[4.0, 0.0], 0.0),
            individual(&[5.0, 5.0], 0.0),
            individual(&[0.0, 0.0], 1.0),
        ];
        use rand::SeedableRng;
        let kept = Survival::default().select(candidates, 3, &mut ChaCha8Rng::seed_from_u64(1));
        let mut kept: Vec<&[f64]> = kept.iter().map(|i| i.objectives.as_slice()).collect();
        // Front 0 has four points; the two extremes (in either order) and (2,2), more isolated
        // than (1,3.9).
        kept[..2].sort_by(|a, b| a[0].total_cmp(&b[0]));
        assert_eq!(kept, vec![&[0.0, 4.0][..], &[4.0, 0.0], &[2.0, 2.0]]);
    }

    #[test]
    fn crowding_ties_are_broken_at_random() {
        use rand::SeedableRng;
        // Evenly spaced: the three middle points tie in crowding; one of them survives.
        let line: Vec<Individual> =
            (0..5).map(|k| individual(&[k as f64, 4.0 - k as f64], 0.0)).collect();
        let mut survival = Survival::default();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut middles_kept = [0; 3];
        for _ in 0..60 {
            let kept = survival.select(line.clone(), 3, &mut rng);
            let middle = kept.iter().find(|i| i.crowding != BOUNDARY_CROWDING).unwrap();
            middles_kept[middle.objectives[0] as usize - 1] += 1;
        }
        assert!(middles_kept.iter().all(|&n| n >= 10), "{middles_kept:?}");
    }

    #[test]
    fn tournament_prefers_feasible() {
        use rand::SeedableRng;
        let population = vec![individual(&[9.0, 9.0], 0.0), individual(&[0.0, 0.0], 3.0)];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let winners = tournament(&population, 50, &mut rng);
        assert!(winners.iter().all(|&w| w == 0));
    }
}
