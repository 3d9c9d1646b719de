//! The distributions of the uncertain inputs, each around the document's own value (the nominal):
//! a draw maps a uniform number u in (0, 1) to a value (inverse transform, so that a stratified
//! u gives a stratified value), and each has the standard deviation first order uses.

use super::normal;

/// A size given absolutely or as a fraction of the nominal's magnitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    Absolute(f64),
    Relative(f64),
}

impl Scale {
    fn at(self, nominal: f64) -> f64 {
        match self {
            Self::Absolute(a) => a,
            Self::Relative(r) => r * nominal.abs(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// Mean = nominal; optionally cut at ± `truncation` standard deviations of the uncut normal.
    Normal { scale: Scale, truncation: Option<f64> },
    /// Centre = nominal.
    Uniform { half_width: Scale },
    /// Mean = nominal (> 0), standard deviation `relative_std` · nominal: ln X is normal with
    /// σ² = ln(1 + c²) and μ = ln(nominal) − σ²/2.
    Lognormal { relative_std: f64 },
}

impl Distribution {
    /// The value at `nominal` for the uniform number `u` in (0, 1).
    pub fn value(&self, nominal: f64, u: f64) -> f64 {
        match *self {
            Self::Normal { scale, truncation } => {
                let z = match truncation {
                    None => normal::quantile(u),
                    Some(k) => {
                        let below = normal::cdf(-k);
                        normal::quantile(below + u * (1.0 - 2.0 * below))
                    }
                };
                nominal + z * scale.at(nominal)
            }
            Self::Uniform { half_width } => nominal + (2.0 * u - 1.0) * half_width.at(nominal),
            Self::Lognormal { relative_std } => {
                let sigma2 = relative_std.mul_add(relative_std, 1.0).ln();
                nominal * (sigma2.sqrt() * normal::quantile(u) - 0.5 * sigma2).exp()
            }
        }
    }

    /// The standard deviation of the value at `nominal`.
    pub fn std(&self, nominal: f64) -> f64 {
        match *self {
            Self::Normal { scale, truncation } => {
                let sigma = scale.at(nominal);
                match truncation {
                    None => sigma,
                    // Var of N(0,1) cut at ±k: 1 − 2kφ(k)/(2Φ(k) − 1).
                    Some(k) => {
                        let mass = 2.0 * normal::cdf(k) - 1.0;
                        sigma * (1.0 - 2.0 * k * normal::density(k) / mass).max(0.0).sqrt()
                    }
                }
            }
            Self::Uniform { half_width } => half_width.at(nominal) / 3f64.sqrt(),
            Self::Lognormal { relative_std } => relative_std * nominal.abs(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean and standard deviation of the values at the midpoints of `n` equal strata of u.
    fn moments(d: &Distribution, nominal: f64, n: usize) -> (f64, f64) {
        let values: Vec<f64> =
            (0..n).map(|i| d.value(nominal, (i as f64 + 0.5) / n as f64)).collect();
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        (mean, var.sqrt())
    }

    #[test]
    fn every_distribution_has_the_nominal_as_mean_and_its_stated_std() {
        let cases = [
            Distribution::Normal { scale: Scale::Relative(0.05), truncation: None },
            Distribution::Normal { scale: Scale::Absolute(0.3), truncation: Some(1.5) },
            Distribution::Uniform { half_width: Scale::Relative(0.1) },
            Distribution::Lognormal { relative_std: 0.2 },
        ];
        for d in cases {
            let (mean, std) = moments(&d, 4.0, 200_000);
            assert!((mean - 4.0).abs() < 1e-3 * d.std(4.0), "{d:?}: mean {mean}");
            assert!((std / d.std(4.0) - 1.0).abs() < 2e-3, "{d:?}: std {std} vs {}", d.std(4.0));
        }
    }

    #[test]
    fn a_truncated_normal_stays_inside_its_cut() {
        let d = Distribution::Normal { scale: Scale::Absolute(1.0), truncation: Some(2.0) };
        assert!(d.value(0.0, 1e-12) >= -2.0 - 1e-6 && d.value(0.0, 1.0 - 1e-12) <= 2.0 + 1e-6);
        assert!(d.value(0.0, 1e-12) < -1.99);
    }
}
