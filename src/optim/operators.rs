//! Variation and sampling on the genome: SBX crossover and polynomial mutation (as pymoo implements
//! them), uniform and Latin-hypercube initialisation, and the map between a point `x` and its
//! genes that keeps simplex groups feasible by construction.
//!
//! Genes: a `Real` is its own gene, bounded by its range. A `Simplex` group of `size` numbers
//! becomes `size` genes in [0, 1] (its position on the unit simplex); after variation the genes are
//! normalised back onto the simplex, so every child satisfies `x_i ≥ min_fraction·total` and
//! `Σ x_i = total` without any penalty.

use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::error::Error;
use super::problem::Variable;

/// Relative tolerance on a simplex group's sum and lower bounds when checking supplied points.
const SIMPLEX_TOLERANCE: f64 = 1e-9;

/// How the numbers of `x` map to genes, with each gene's bounds.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    groups: Vec<SimplexGroup>,
    names: Vec<String>,
    /// For each variable, where its numbers start in `x`.
    starts: Vec<usize>,
}

#[derive(Debug, Clone)]
struct SimplexGroup {
    variable: usize,
    start: usize,
    size: usize,
    /// The smallest value of a component, `min_fraction · total`.
    floor: f64,
    /// What is left to share out above the floors, `total · (1 − size · min_fraction)`.
    span: f64,
    total: f64,
}

impl Layout {
    /// Checks the variables (errors name `variables[i]`) and lays out their genes.
    pub fn new(variables: &[Variable]) -> Result<Self, Error> {
        let mut layout =
            Layout { lower: vec![], upper: vec![], groups: vec![], names: vec![], starts: vec![] };
        for (i, variable) in variables.iter().enumerate() {
            let field = format!("variables[{i}] ({})", variable.name());
            layout.starts.push(layout.lower.len());
            layout.names.push(variable.name().to_string());
            match *variable {
                Variable::Real { min, max, .. } => {
                    if !(min.is_finite() && max.is_finite() && min <= max) {
                        return Err(Error::invalid(
                            field,
                            format!("needs finite min ≤ max, got [{min}, {max}]"),
                        ));
                    }
                    layout.lower.push(min);
                    layout.upper.push(max);
                }
                Variable::Simplex { size, total, min_fraction, .. } => {
                    if size == 0 {
                        return Err(Error::invalid(field, "size must be at least 1"));
                    }
                    if !(total.is_finite() && total > 0.0) {
                        return Err(Error::invalid(
                            field,
                            format!("total must be positive and finite, got {total}"),
                        ));
                    }
                    let reserved = size as f64 * min_fraction;
                    if !(min_fraction >= 0.0 && reserved <= 1.0 + SIMPLEX_TOLERANCE) {
                        return Err(Error::invalid(
                            field,
                            format!(
                                "min_fraction must be in [0, 1/size] = [0, {}], got {min_fraction}",
                                1.0 / size as f64
                            ),
                        ));
                    }
                    let span = (total * (1.0 - reserved)).max(0.0);
                    let fixed = size == 1 || span == 0.0;
                    let gene_bounds =
                        if fixed { (1.0 / size as f64, 1.0 / size as f64) } else { (0.0, 1.0) };
                    layout.groups.push(SimplexGroup {
                        variable: i,
                        start: layout.lower.len(),
                        size,
                        floor: min_fraction * total,
                        span,
                        total,
                    });
                    layout.lower.extend(std::iter::repeat_n(gene_bounds.0, size));
                    layout.upper.extend(std::iter::repeat_n(gene_bounds.1, size));
                }
            }
        }
        Ok(layout)
    }

    /// Numbers in a point (and genes in a genome).
    pub fn width(&self) -> usize {
        self.lower.len()
    }

    /// Checks a user-supplied point; errors start with `field`.
    pub fn check_point(&self, x: &[f64], field: &str) -> Result<(), Error> {
        if x.len() != self.width() {
            return Err(Error::invalid(
                field,
                format!("expected {} numbers, got {}", self.width(), x.len()),
            ));
        }
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(format!("{field}[{k}]"), "not a finite number"));
        }
        let mut in_group = vec![false; self.width()];
        for g in &self.groups {
            let name = &self.names[g.variable];
            let values = &x[g.start..g.start + g.size];
            let tolerance = SIMPLEX_TOLERANCE * g.total;
            let sum: f64 = values.iter().sum();
            if (sum - g.total).abs() > tolerance {
                return Err(Error::invalid(
                    field,
                    format!("simplex '{name}' must sum to {}, got {sum}", g.total),
                ));
            }
            if let Some(k) = values.iter().position(|&v| v < g.floor - tolerance) {
                return Err(Error::invalid(
                    format!("{field}[{}]", g.start + k),
                    format!(
                        "simplex '{name}' component {} is below its minimum {}",
                        values[k], g.floor
                    ),
                ));
            }
            in_group[g.start..g.start + g.size].iter_mut().for_each(|b| *b = true);
        }
        for (k, &v) in x.iter().enumerate() {
            if !in_group[k] && !(self.lower[k]..=self.upper[k]).contains(&v) {
                let variable = self.starts.iter().rposition(|&s| s <= k).unwrap_or(0);
                return Err(Error::invalid(
                    format!("{field}[{k}]"),
                    format!(
                        "'{}' = {v} is outside [{}, {}]",
                        self.names[variable], self.lower[k], self.upper[k]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The genes of point `x`.
    pub fn to_genes(&self, x: &[f64], genes: &mut [f64]) {
        genes.copy_from_slice(x);
        for g in &self.groups {
            let part = &mut genes[g.start..g.start + g.size];
            if self.lower[g.start] == self.upper[g.start] {
                part.fill(self.lower[g.start]);
            } else {
                part.iter_mut().for_each(|v| *v = ((*v - g.floor) / g.span).clamp(0.0, 1.0));
            }
        }
    }

    /// The point of `genes`, after normalising each simplex group's genes onto the unit simplex.
    pub fn to_point(&self, genes: &mut [f64], x: &mut [f64]) {
        for g in &self.groups {
            let part = &mut genes[g.start..g.start + g.size];
            part.iter_mut().for_each(|v| *v = v.max(0.0));
            let sum: f64 = part.iter().sum();
            if sum > 0.0 && sum.is_finite() {
                part.iter_mut().for_each(|v| *v /= sum);
            } else {
                part.fill(1.0 / g.size as f64);
            }
        }
        x.copy_from_slice(genes);
        for g in &self.groups {
            for v in &mut x[g.start..g.start + g.size] {
                *v = g.floor + g.span * *v;
            }
        }
    }

    /// Uniformly random genes: uniform in each real's range, uniform on each simplex (normalised
    /// exponential draws are a flat Dirichlet).
    pub fn random_genes(&self, rng: &mut ChaCha8Rng, genes: &mut [f64]) {
        for (k, gene) in genes.iter_mut().enumerate() {
            let u: f64 = rng.gen();
            *gene = self.lower[k] + u * (self.upper[k] - self.lower[k]);
        }
        self.exponential_in_groups(genes);
    }

    /// `count` genomes forming a Latin hypercube: each gene's range is cut into `count` strata and
    /// every stratum is used once.
    pub fn latin_hypercube(&self, count: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        let mut genomes = vec![vec![0.0; self.width()]; count];
        let mut strata: Vec<usize> = (0..count).collect();
        for k in 0..self.width() {
            strata.shuffle(rng);
            for (genome, &stratum) in genomes.iter_mut().zip(&strata) {
                let u = (stratum as f64 + rng.gen::<f64>()) / count as f64;
                genome[k] = self.lower[k] + u * (self.upper[k] - self.lower[k]);
            }
        }
        for genome in &mut genomes {
            self.exponential_in_groups(genome);
        }
        genomes
    }

    /// Maps uniform simplex genes in [0, 1) to exponential draws, which normalise to a uniform
    /// point on the simplex.
    fn exponential_in_groups(&self, genes: &mut [f64]) {
        for g in &self.groups {
            if self.lower[g.start] == self.upper[g.start] {
                continue;
            }
            for v in &mut genes[g.start..g.start + g.size] {
                *v = -(1.0 - *v).ln();
            }
        }
    }
}

/// Simulated binary crossover of two genomes in place (pymoo's `SBX`): with `probability` the pair
/// is crossed; then each gene with probability 1/2, spread by `eta`, children swapped with
/// probability 1/2, clipped to the bounds.
pub(crate) fn sbx(
    a: &mut [f64],
    b: &mut [f64],
    lower: &[f64],
    upper: &[f64],
    eta: f64,
    probability: f64,
    rng: &mut ChaCha8Rng,
) {
    if rng.gen::<f64>() >= probability {
        return;
    }
    let power = Power::new(eta + 1.0);
    for k in 0..a.len() {
        if rng.gen::<f64>() >= 0.5 || (a[k] - b[k]).abs() <= 1e-14 || lower[k] == upper[k] {
            continue;
        }
        let (y1, y2) = if a[k] < b[k] { (a[k], b[k]) } else { (b[k], a[k]) };
        let delta = y2 - y1;
        let u: f64 = rng.gen();
        let spread = |beta: f64| {
            let alpha = 2.0 - 1.0 / power.of(beta);
            if u <= 1.0 / alpha {
                power.root(u * alpha)
            } else {
                power.root(1.0 / (2.0 - u * alpha))
            }
        };
        let mut c1 = 0.5 * ((y1 + y2) - spread(1.0 + 2.0 * (y1 - lower[k]) / delta) * delta);
        let mut c2 = 0.5 * ((y1 + y2) + spread(1.0 + 2.0 * (upper[k] - y2) / delta) * delta);
        if rng.gen::<f64>() < 0.5 {
            std::mem::swap(&mut c1, &mut c2);
        }
        a[k] = c1.clamp(lower[k], upper[k]);
        b[k] = c2.clamp(lower[k], upper[k]);
    }
}

/// Share of children that polynomial mutation touches at all: pymoo's `PM(prob=0.9)`, against
/// which the operators are validated. The others keep their crossover genes, which spares
/// converging designs some disruption (measurable on ZDT4, see docs/optimizer.md).
pub(crate) const MUTATED_CHILDREN: f64 = 0.9;

/// Polynomial mutation in place (pymoo's `PM`, Deb's bounded form): with `child_probability` the
/// genome is mutated, then each gene with `gene_probability`, perturbation distribution index
/// `eta`, clipped to the bounds.
pub(crate) fn polynomial_mutation(
    genes: &mut [f64],
    lower: &[f64],
    upper: &[f64],
    eta: f64,
    child_probability: f64,
    gene_probability: f64,
    rng: &mut ChaCha8Rng,
) {
    if rng.gen::<f64>() >= child_probability {
        return;
    }
    let power = Power::new(eta + 1.0);
    for k in 0..genes.len() {
        if rng.gen::<f64>() >= gene_probability || lower[k] == upper[k] {
            continue;
        }
        let (y, range) = (genes[k], upper[k] - lower[k]);
        let u: f64 = rng.gen();
        let step = if u <= 0.5 {
            let xy = 1.0 - (y - lower[k]) / range;
            (2.0 * u + (1.0 - 2.0 * u) * power.of(xy)).powf(power.inverse) - 1.0
        } else {
            let xy = 1.0 - (upper[k] - y) / range;
            1.0 - (2.0 * (1.0 - u) + 2.0 * (u - 0.5) * power.of(xy)).powf(power.inverse)
        };
        genes[k] = (y + step * range).clamp(lower[k], upper[k]);
    }
}

/// `v^exponent` and `v^(1/exponent)` for the η + 1 of SBX and PM: by repeated multiplication
/// when the exponent is a small integer, and the root by repeated square roots when it is a power
/// of two (η_c = 15), several times faster than `powf` in the hottest loop.
struct Power {
    exponent: f64,
    integer: Option<i32>,
    inverse: f64,
}

impl Power {
    fn new(exponent: f64) -> Self {
        let integer =
            (exponent.fract() == 0.0 && exponent.abs() <= 64.0).then_some(exponent as i32);
        Self { exponent, integer, inverse: 1.0 / exponent }
    }

    fn root(&self, v: f64) -> f64 {
        match self.integer {
            Some(n) if n > 0 && (n as u32).is_power_of_two() => {
                (0..n.trailing_zeros()).fold(v, |r, _| r.sqrt())
            }
            _ => v.powf(self.inverse),
        }
    }

    fn of(&self, v: f64) -> f64 {
        match self.integer {
            Some(n) => v.powi(n),
            None => v.powf(self.exponent),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::SeedableRng;

    fn mixed() -> Layout {
        Layout::new(&[
            Variable::Real { name: "a".into(), min: -1.0, max: 2.0 },
            Variable::Simplex { name: "l".into(), size: 4, total: 3.0, min_fraction: 0.1 },
            Variable::Real { name: "b".into(), min: 0.0, max: 1.0 },
        ])
        .unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn variation_keeps_points_feasible(seed in 0u64..1000) {
            let layout = mixed();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let n = layout.width();
            let mut genomes = layout.latin_hypercube(2, &mut rng);
            let (first, second) = genomes.split_at_mut(1);
            let (a, b) = (&mut first[0], &mut second[0]);
            for _ in 0..20 {
                sbx(a, b, &layout.lower, &layout.upper, 2.0, 1.0, &mut rng);
                polynomial_mutation(a, &layout.lower, &layout.upper, 5.0, 1.0, 0.5, &mut rng);
                let mut x = vec![0.0; n];
                layout.to_point(a, &mut x);
                prop_assert!(layout.check_point(&x, "x").is_ok(), "{:?}: {:?}", x, layout.check_point(&x, "x"));
                // Round trip through genes is stable.
                let mut genes = vec![0.0; n];
                layout.to_genes(&x, &mut genes);
                let mut again = vec![0.0; n];
                layout.to_point(&mut genes, &mut again);
                for (p, q) in x.iter().zip(&again) {
                    prop_assert!((p - q).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn powers_agree_with_powf() {
        for exponent in [16.0, 21.0, 2.5] {
            let p = Power::new(exponent);
            for v in [1e-9, 0.3, 0.999, 1.0, 7.0] {
                assert!((p.of(v) / v.powf(exponent) - 1.0).abs() < 1e-13);
                assert!((p.root(v) / v.powf(1.0 / exponent) - 1.0).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn latin_hypercube_uses_every_stratum_once() {
        let layout =
            Layout::new(&[Variable::Real { name: "a".into(), min: 0.0, max: 10.0 }]).unwrap();
        let genomes = layout.latin_hypercube(10, &mut ChaCha8Rng::seed_from_u64(1));
        let mut strata: Vec<usize> = genomes.iter().map(|g| g[0].floor() as usize).collect();
        strata.sort();
        assert_eq!(strata, (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn invalid_variables_and_points_are_named() {
        let err = Layout::new(&[Variable::Simplex {
            name: "l".into(),
            size: 4,
            total: 1.0,
            min_fraction: 0.3,
        }])
        .unwrap_err();
        assert_eq!(err.field(), "variables[0] (l)");
        assert!(err.message().starts_with("min_fraction"), "{err}");
        let layout = mixed();
        assert_eq!(
            layout.check_point(&[0.0; 5], "p").unwrap_err(),
            Error::invalid("p", "expected 6 numbers, got 5")
        );
        let err = layout.check_point(&[0.0, 1.0, 1.0, 0.5, 0.5, 3.0], "p").unwrap_err();
        assert_eq!(err.field(), "p[5]");
        assert!(err.message().starts_with("'b' = 3 is outside"), "{err}");
        let err = layout.check_point(&[0.0, 1.0, 1.0, 0.5, 0.4, 0.5], "p").unwrap_err();
        assert_eq!(err.field(), "p");
        assert!(err.message().contains("must sum to 3"), "{err}");
    }

    #[test]
    fn mutation_leaves_a_tenth_of_children_alone() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let parent = vec![0.5; 4];
        let untouched = (0..2000)
            .filter(|_| {
                let mut child = parent.clone();
                let (lower, upper) = (&[0.0; 4], &[1.0; 4]);
                polynomial_mutation(
                    &mut child,
                    lower,
                    upper,
                    20.0,
                    MUTATED_CHILDREN,
                    1.0,
                    &mut rng,
                );
                child == parent
            })
            .count();
        // Binomial(2000, 0.1): mean 200, standard deviation 13.4.
        assert!((150..250).contains(&untouched), "{untouched} of 2000 unmutated");
    }

    #[test]
    fn sbx_children_spread_around_parents() {
        // With eta large, children stay near the parents; the mean is preserved before clipping.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut a, mut b) = (vec![0.4], vec![0.6]);
        sbx(&mut a, &mut b, &[0.0], &[1.0], 100.0, 1.0, &mut rng);
        let mut crossed = 0;
        for _ in 0..200 {
            let (mut a, mut b) = (vec![0.4], vec![0.6]);
            sbx(&mut a, &mut b, &[0.0], &[1.0], 100.0, 1.0, &mut rng);
            assert!((a[0] + b[0] - 1.0).abs() < 1e-12);
            assert!((a[0] - 0.5).abs() < 0.2 && (b[0] - 0.5).abs() < 0.2);
            crossed += usize::from(a[0] != 0.4 && a[0] != 0.6);
        }
        assert!((60..140).contains(&crossed), "about half the genes cross: {crossed}");
    }
}
