//! Electrostriction laws ε(E): the in-plane eigenstrain of an electro-active layer.
//!
//! Laws are even in the field (the strain does not depend on its sign). A `table` law is a PCHIP
//! curve ([`Pchip`]) with exactly scipy's `PchipInterpolator` slopes, so a curve exported from
//! Python reproduces here.

/// An electrostriction law (model.md, "Electrostriction").
#[derive(Debug, Clone, PartialEq)]
pub enum Electrostriction {
    /// ε = a E².
    Quadratic { coefficient: f64 },
    /// ε = ε_sat tanh²(E / E_sat).
    Saturating { strain_sat: f64, field_sat: f64 },
    /// Monotone PCHIP through (E, ε) points with ε(0) = 0.
    Table(Pchip),
}

impl Electrostriction {
    /// Strain at field `field` (V/m). For a table, `|field|` must lie inside it (checked at
    /// validation through [`Electrostriction::max_field`]); outside it the end value is held.
    pub fn strain(&self, field: f64) -> f64 {
        let e = field.abs();
        match self {
            Self::Quadratic { coefficient } => coefficient * e * e,
            Self::Saturating { strain_sat, field_sat } => {
                strain_sat * (e / field_sat).tanh().powi(2)
            }
            Self::Table(curve) => curve.value(e),
        }
    }

    /// Largest |E| at which the law is defined.
    pub fn max_field(&self) -> f64 {
        match self {
            Self::Table(curve) => curve.max_x(),
            _ => f64::INFINITY,
        }
    }
}

/// Piecewise-cubic Hermite interpolant preserving monotonicity: Fritsch–Butland weighted
/// harmonic-mean slopes inside, Moler's shape-preserving one-sided slopes at the ends, exactly as
/// scipy's `PchipInterpolator._find_derivatives`.
#[derive(Debug, Clone, PartialEq)]
pub struct Pchip {
    x: Vec<f64>,
    y: Vec<f64>,
    slopes: Vec<f64>,
}

impl Pchip {
    /// Builds the interpolant. The caller guarantees `x` strictly increasing, `x.len() == y.len()`
    /// and at least two points (the document validation does).
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Self {
        let slopes = pchip_slopes(&x, &y);
        Self { x, y, slopes }
    }

    /// First abscissa.
    pub fn min_x(&self) -> f64 {
        self.x.first().copied().unwrap_or(0.0)
    }

    /// Last abscissa.
    pub fn max_x(&self) -> f64 {
        self.x.last().copied().unwrap_or(0.0)
    }

    /// Slopes dy/dx at the knots.
    pub fn slopes(&self) -> &[f64] {
        &self.slopes
    }

    /// Value at `x`; outside the knots the end value is held (no extrapolation).
    pub fn value(&self, x: f64) -> f64 {
        let n = self.x.len();
        if n == 0 {
            return 0.0;
        }
        if n == 1 || x <= self.x[0] {
            return self.y[0];
        }
        if x >= self.x[n - 1] {
            return self.y[n - 1];
        }
        // Interval [x_{i-1}, x_i] containing x.
        let i = self.x.partition_point(|&xi| xi <= x).clamp(1, n - 1);
        let h = self.x[i] - self.x[i - 1];
        let t = (x - self.x[i - 1]) / h;
        let (t2, t3) = (t * t, t * t * t);
        let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
        let h10 = t3 - 2.0 * t2 + t;
        let h01 = -2.0 * t3 + 3.0 * t2;
        let h11 = t3 - t2;
        h00 * self.y[i - 1]
            + h10 * h * self.slopes[i - 1]
            + h01 * self.y[i]
            + h11 * h * self.slopes[i]
    }
}

/// numpy's `sign`: 0 for 0.
fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// scipy's `_find_derivatives` for one-dimensional data.
fn pchip_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len().min(y.len());
    if n < 2 {
        return vec![0.0; n];
    }
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let m: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
    if n == 2 {
        // Two points: the straight line.
        return vec![m[0], m[0]];
    }
    let mut d = vec![0.0; n];
    for k in 1..n - 1 {
        let (m0, m1) = (m[k - 1], m[k]);
        if sign(m0) != sign(m1) || m0 == 0.0 || m1 == 0.0 {
            d[k] = 0.0;
        } else {
            let w1 = 2.0 * h[k] + h[k - 1];
            let w2 = h[k] + 2.0 * h[k - 1];
            d[k] = (w1 + w2) / (w1 / m0 + w2 / m1);
        }
    }
    d[0] = edge_slope(h[0], h[1], m[0], m[1]);
    d[n - 1] = edge_slope(h[n - 2], h[n - 3], m[n - 2], m[n - 3]);
    d
}

/// One-sided three-point end slope, limited to keep the shape (scipy's `_edge_case`).
fn edge_slope(h0: f64, h1: f64, m0: f64, m1: f64) -> f64 {
    let d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if sign(d) != sign(m0) {
        0.0
    } else if sign(m0) != sign(m1) && d.abs() > 3.0 * m0.abs() {
        3.0 * m0
    } else {
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * (1.0 + b.abs())
    }

    #[test]
    fn slopes_match_hand_computed_scipy_values() {
        // h = [1, 1], m = [1, 3]: interior harmonic mean (3+3)/(3/1+3/3) = 1.5; left end
        // (3·1 − 3)/2 = 0; right end (3·3 − 1)/2 = 4.
        let p = Pchip::new(vec![0.0, 1.0, 2.0], vec![0.0, 1.0, 4.0]);
        assert!(close(p.slopes()[0], 0.0), "{:?}", p.slopes());
        assert!(close(p.slopes()[1], 1.5), "{:?}", p.slopes());
        assert!(close(p.slopes()[2], 4.0), "{:?}", p.slopes());
        // Hermite basis at t = 1/2: (1/2, 1/8, 1/2, −1/8).
        assert!(close(p.value(0.5), 0.5 - 0.125 * 1.5));
        assert!(close(p.value(1.5), 0.5 + 0.125 * 1.5 + 2.0 - 0.5));
        assert!(close(p.value(1.0), 1.0));
    }

    #[test]
    fn unequal_spacing_uses_weighted_harmonic_mean() {
        // h = [1, 2], m = [2, 0.5]: w1 = 2·2 + 1 = 5, w2 = 2 + 2 = 4, d1 = 9 / (5/2 + 4/0.5) = 6/7.
        let p = Pchip::new(vec![0.0, 1.0, 3.0], vec![0.0, 2.0, 3.0]);
        assert!(close(p.slopes()[1], 9.0 / 10.5), "{:?}", p.slopes());
        // Left end: ((2·1 + 2)·2 − 1·0.5)/3 = 7.5/3 = 2.5, same sign as m0, m0 and m1 agree in sign.
        assert!(close(p.slopes()[0], 2.5), "{:?}", p.slopes());
        // Right end: ((2·2 + 1)·0.5 − 2·2)/3 = −0.5 → opposite sign to m = 0.5 → 0.
        assert!(close(p.slopes()[2], 0.0), "{:?}", p.slopes());
    }

    #[test]
    fn end_slope_is_limited_to_three_secants() {
        // m = [1, −10]: d0 = (3 + 10)/2 = 6.5 > 3·1 with a sign change → 3; interior 0 (extremum);
        // right end (3·(−10) − 1)/2 = −15.5, |−15.5| < 30 → kept.
        let p = Pchip::new(vec![0.0, 1.0, 2.0], vec![0.0, 1.0, -9.0]);
        assert!(close(p.slopes()[0], 3.0), "{:?}", p.slopes());
        assert!(close(p.slopes()[1], 0.0), "{:?}", p.slopes());
        assert!(close(p.slopes()[2], -15.5), "{:?}", p.slopes());
        assert!(close(p.value(0.5), 0.125 * 3.0 + 0.5));
    }

    #[test]
    fn two_points_interpolate_linearly() {
        let p = Pchip::new(vec![0.0, 4.0], vec![0.0, 2.0]);
        assert!(close(p.value(1.0), 0.5));
        assert!(close(p.value(3.0), 1.5));
    }

    #[test]
    fn monotone_data_give_a_monotone_curve() {
        // Steep then flat data where a cubic spline would overshoot.
        let x = vec![0.0, 1e7, 2e7, 3e7, 5e7, 8e7];
        let y = vec![0.0, 1e-4, 2e-3, 4.9e-3, 5e-3, 5e-3];
        let p = Pchip::new(x, y);
        let mut previous = p.value(0.0);
        for k in 1..=8000 {
            let v = p.value(k as f64 * 1e4);
            // Round-off allowance: 1e-14 of the strain scale.
            assert!(
                v >= previous - 5e-17,
                "decreases at E = {}: {} < {}",
                k as f64 * 1e4,
                v,
                previous
            );
            assert!(v <= 5e-3 + 1e-15, "overshoots at {}: {}", k, v);
            previous = v;
        }
    }

    #[test]
    fn laws_give_hand_values() {
        let q = Electrostriction::Quadratic { coefficient: 2e-18 };
        assert!(close(q.strain(5e7), 2e-18 * 2.5e15));
        assert!(close(q.strain(-5e7), q.strain(5e7)));
        let s = Electrostriction::Saturating { strain_sat: 0.01, field_sat: 5.67e7 };
        let t = (5e7f64 / 5.67e7).tanh();
        assert!(close(s.strain(5e7), 0.01 * t * t));
        // The case study's calibration: about 0.5 % at 50 MV/m.
        assert!((s.strain(5e7) - 0.005).abs() < 1e-4, "{}", s.strain(5e7));
        assert_eq!(s.max_field(), f64::INFINITY);
        let table = Electrostriction::Table(Pchip::new(vec![0.0, 1e7], vec![0.0, 1e-3]));
        assert_eq!(table.max_field(), 1e7);
        assert!(close(table.strain(-5e6), 5e-4));
    }
}
