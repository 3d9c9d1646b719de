//! The statistics of one output: from first order (a normal with the linearised spread) or from
//! sampled values, with the sampling estimate's standard errors (those of independent draws:
//! Latin-hypercube draws are never less accurate for a mean, so the errors are conservative).

use std::collections::BTreeMap;

use serde::Serialize;

use super::normal;

/// Mean, standard deviation and quantiles of one output, by quantile level (`"0.05"`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Statistic {
    pub mean: f64,
    pub std: f64,
    pub quantiles: BTreeMap<String, f64>,
    /// Sampling only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub standard_error: Option<StandardErrors>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StandardErrors {
    pub mean: f64,
    pub std: f64,
    pub quantiles: BTreeMap<String, f64>,
}

/// The spread of one output as an estimator sees it; any statistic can be read from it.
#[derive(Debug, Clone, PartialEq)]
pub enum Spread {
    /// Normal with the nominal as mean and the linearised standard deviation.
    FirstOrder { mean: f64, std: f64 },
    /// The values of the draws that solved, ascending (at least one).
    Sampled { sorted: Vec<f64> },
}

/// How a quantile level is written as a key.
pub fn quantile_key(q: f64) -> String {
    format!("{q}")
}

impl Spread {
    /// The spread of sampled `values` (in any order); `None` without any.
    pub fn sampled(mut values: Vec<f64>) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        values.sort_by(f64::total_cmp);
        Some(Self::Sampled { sorted: values })
    }

    pub fn mean(&self) -> f64 {
        match self {
            Self::FirstOrder { mean, .. } => *mean,
            Self::Sampled { sorted } => sorted.iter().sum::<f64>() / sorted.len() as f64,
        }
    }

    /// The standard deviation (sampling: with Bessel's correction; 0 for a single draw).
    pub fn std(&self) -> f64 {
        match self {
            Self::FirstOrder { std, .. } => *std,
            Self::Sampled { sorted } if sorted.len() < 2 => 0.0,
            Self::Sampled { sorted } => {
                let mean = self.mean();
                let sum: f64 = sorted.iter().map(|v| (v - mean) * (v - mean)).sum();
                (sum / (sorted.len() - 1) as f64).sqrt()
            }
        }
    }

    /// The quantile at level `q` in (0, 1): the normal's for first order, linear interpolation
    /// between order statistics for samples.
    pub fn quantile(&self, q: f64) -> f64 {
        match self {
            Self::FirstOrder { mean, std } => mean + std * normal::quantile(q),
            Self::Sampled { sorted } => interpolate(sorted, q * (sorted.len() - 1) as f64),
        }
    }

    /// The statistic with quantiles at `levels`, and for samples the standard errors.
    pub fn statistic(&self, levels: &[f64]) -> Statistic {
        let quantiles = levels.iter().map(|&q| (quantile_key(q), self.quantile(q))).collect();
        let standard_error = match self {
            Self::FirstOrder { .. } => None,
            Self::Sampled { sorted } => {
                let n = sorted.len() as f64;
                let std = self.std();
                Some(StandardErrors {
                    mean: std / n.sqrt(),
                    std: if n > 1.0 { std / (2.0 * (n - 1.0)).sqrt() } else { 0.0 },
                    quantiles: levels
                        .iter()
                        .map(|&q| (quantile_key(q), quantile_error(sorted, q)))
                        .collect(),
                })
            }
        };
        Statistic { mean: self.mean(), std: self.std(), quantiles, standard_error }
    }
}

/// The value at fractional rank `rank` (0-based) of ascending `sorted`.
fn interpolate(sorted: &[f64], rank: f64) -> f64 {
    let rank = rank.clamp(0.0, (sorted.len() - 1) as f64);
    let below = rank.floor() as usize;
    let above = (below + 1).min(sorted.len() - 1);
    let t = rank - below as f64;
    sorted[below] + t * (sorted[above] - sorted[below])
}

/// A distribution-free standard error of the q-quantile: the count of draws below it is binomial
/// with standard deviation √(n q (1 − q)), so half the spread of the order statistics that far
/// either side.
fn quantile_error(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len() as f64;
    let centre = q * (n - 1.0);
    let reach = (n * q * (1.0 - q)).sqrt();
    0.5 * (interpolate(sorted, centre + reach) - interpolate(sorted, centre - reach))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampled_statistics_of_a_known_list() {
        let spread = Spread::sampled(vec![3.0, 1.0, 2.0, 4.0, 5.0]).expect("values");
        assert_eq!(spread.mean(), 3.0);
        assert!((spread.std() - 2.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(spread.quantile(0.5), 3.0);
        assert_eq!(spread.quantile(0.25), 2.0);
        assert!((spread.quantile(0.1) - 1.4).abs() < 1e-15);
        let statistic = spread.statistic(&[0.5]);
        let errors = statistic.standard_error.expect("sampling has errors");
        assert!((errors.mean - 2.5f64.sqrt() / 5f64.sqrt()).abs() < 1e-15);
        assert!(errors.quantiles["0.5"] > 0.0);
        assert!(Spread::sampled(Vec::new()).is_none());
    }

    #[test]
    fn first_order_quantiles_are_the_normals() {
        let spread = Spread::FirstOrder { mean: 1.0, std: 2.0 };
        assert!((spread.quantile(0.975) - (1.0 + 2.0 * 1.959_964)).abs() < 1e-5);
        assert!(spread.statistic(&[0.5]).standard_error.is_none());
    }
}
