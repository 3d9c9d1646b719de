//! Electrostriction laws ε(E): the in-plane eigenstrain of an electro-active layer.
//!
//! Laws are even in the field (the strain does not depend on its sign).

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
    /// validation through [`Electrostriction::max_field`]).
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

/// Piecewise-cubic Hermite interpolant preserving monotonicity (Fritsch–Carlson, as scipy's
/// `PchipInterpolator`).
#[derive(Debug, Clone, PartialEq)]
pub struct Pchip {
    x: Vec<f64>,
    y: Vec<f64>,
    slopes: Vec<f64>,
}

impl Pchip {
    /// Builds the interpolant; `x` strictly increasing, at least two points (validated by caller).
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Self {
        // TODO(document helper): PCHIP slopes.
        let slopes = vec![0.0; x.len()];
        Self { x, y, slopes }
    }

    pub fn max_x(&self) -> f64 {
        *self.x.last().unwrap_or(&0.0)
    }

    pub fn value(&self, x: f64) -> f64 {
        let _ = &self.slopes;
        let i = self.x.partition_point(|&xi| xi <= x).clamp(1, self.x.len() - 1);
        let (x0, x1, y0, y1) = (self.x[i - 1], self.x[i], self.y[i - 1], self.y[i]);
        y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    }
}
