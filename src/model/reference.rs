//! Reference designs as model types: the paper's eight-segment case study (model.md, "The paper's
//! case study") and the tip-load elastica with its exact solution. Used by tests, benchmarks and
//! the accuracy study; documents describe the case study in `examples/`.

use crate::model::beam::{Beam, Layer, Magnetization, Segment};
use crate::model::electrostriction::Electrostriction;
use crate::model::scene::{Input, MagneticField, Scene, Stage};

/// Case-study parameters; `Default` is the optimisation's setting with M = 0.3 T everywhere and
/// equal lengths, the M-shape load case.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseStudy {
    /// Remanence of the MAE patches on segments 2, 4, 6, 8 (T).
    pub remanence: [f64; 4],
    /// Segment lengths (m).
    pub lengths: [f64; 8],
    /// Passive modulus as a fraction of the EAP's.
    pub passive_ratio: f64,
    /// Magnetic field strength (A/m), pointing up.
    pub field: f64,
    /// Electric field (V/m).
    pub electric_field: f64,
    /// Tip force (N).
    pub tip_force: [f64; 2],
}

impl Default for CaseStudy {
    fn default() -> Self {
        Self {
            remanence: [0.3; 4],
            lengths: [0.03 / 8.0; 8],
            passive_ratio: 0.1,
            field: 7.0e4,
            electric_field: 5.0e7,
            tip_force: [0.01, 0.0],
        }
    }
}

impl CaseStudy {
    pub fn beam(&self) -> Beam {
        let eap_modulus = 2.0e8;
        let eap = Layer {
            material: "eap".into(),
            thickness: 30e-6,
            youngs_modulus: eap_modulus,
            density: None,
            electrostriction: Some(Electrostriction::Saturating {
                strain_sat: 0.01,
                field_sat: 5.67e7,
            }),
            magnetization: None,
        };
        let passive = Layer {
            material: "passive".into(),
            thickness: 62e-6,
            youngs_modulus: self.passive_ratio * eap_modulus,
            density: None,
            electrostriction: None,
            magnetization: None,
        };
        let segments = (0..8)
            .map(|i| {
                let mut layers = vec![eap.clone(), passive.clone()];
                if i % 2 == 1 {
                    let patch = i / 2;
                    layers.push(Layer {
                        material: "mae".into(),
                        thickness: 520e-6,
                        youngs_modulus: 3.5e6,
                        density: None,
                        electrostriction: None,
                        magnetization: Some(Magnetization {
                            remanence: self.remanence[patch],
                            // Alternating +s, −s, +s, −s (patches 2 and 6 along +s).
                            angle: if patch % 2 == 0 { 0.0 } else { std::f64::consts::PI },
                        }),
                    });
                }
                Segment { length: self.lengths[i], layers }
            })
            .collect();
        Beam { width: 0.01, clamp_angle: 0.0, segments }
    }

    /// The case-study scene with the electric field alone (no shape-dependent effect: a closed
    /// form).
    pub fn electric_only_scene(&self) -> Scene {
        Scene { magnetic_field: MagneticField::default(), tip_force: [0.0, 0.0], ..self.scene() }
    }

    /// The case-study scene with the magnetic field alone.
    pub fn magnetic_only_scene(&self) -> Scene {
        Scene { electric_field: 0.0, tip_force: [0.0, 0.0], ..self.scene() }
    }

    pub fn scene(&self) -> Scene {
        Scene {
            magnetic_field: MagneticField {
                strength: self.field,
                angle: std::f64::consts::FRAC_PI_2,
            },
            electric_field: self.electric_field,
            tip_force: self.tip_force,
            tip_moment: 0.0,
            gravity: [0.0, 0.0],
            sequence: Scene::default_sequence(),
        }
    }
}

/// The cantilever elastica under a dead downward tip load: a uniform beam of length 1 and
/// bending stiffness 1, so the load is `α = P L² / EI`, ramped in `steps` equal increments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TipLoadElastica {
    /// P L² / EI (≥ 0).
    pub alpha: f64,
    /// Increments of the mechanical stage.
    pub steps: usize,
}

impl Default for TipLoadElastica {
    fn default() -> Self {
        Self { alpha: 10.0, steps: 10 }
    }
}

impl TipLoadElastica {
    pub fn beam(&self) -> Beam {
        let thickness: f64 = 0.01;
        Beam {
            width: 1.0,
            clamp_angle: 0.0,
            segments: vec![Segment {
                length: 1.0,
                layers: vec![Layer {
                    material: "elastic".into(),
                    thickness,
                    // EI = Y w t³ / 12 = 1.
                    youngs_modulus: 12.0 / thickness.powi(3),
                    density: None,
                    electrostriction: None,
                    magnetization: None,
                }],
            }],
        }
    }

    pub fn scene(&self) -> Scene {
        Scene {
            magnetic_field: MagneticField::default(),
            electric_field: 0.0,
            tip_force: [0.0, -self.alpha],
            tip_moment: 0.0,
            gravity: [0.0, 0.0],
            sequence: vec![Stage { ramp: vec![Input::TipForce], steps: self.steps.max(1) }],
        }
    }

    /// The exact solution, by shooting (see [`elastica`]), sampled at `samples + 1` points.
    pub fn exact(&self, samples: usize) -> Elastica {
        elastica(self.alpha, samples)
    }
}

/// Exact tip-load elastica: positions r(s) at `s = k / samples`, k = 0..=samples, and the tip.
#[derive(Debug, Clone, PartialEq)]
pub struct Elastica {
    pub positions: Vec<[f64; 2]>,
    pub tip: [f64; 2],
    /// Tip angle (rad).
    pub tip_angle: f64,
}

/// Tip (x, z, angle) of the cantilever elastica θ'' = α cos θ, θ(0) = 0, θ'(1) = 0 (downward tip
/// load, α = PL²/EI ≥ 0, L = 1). See [`elastica`].
pub fn elastica_tip(alpha: f64) -> (f64, f64, f64) {
    let e = elastica(alpha, 1);
    (e.tip[0], e.tip[1], e.tip_angle)
}

/// The cantilever elastica θ'' = α cos θ by shooting from the tip with classical RK4 on at least
/// 20 000 steps (truncation error far below round-off), the tip angle found by bisection: an
/// independent check of the finite elements. Negative or non-finite `α` is taken as 0.
pub fn elastica(alpha: f64, samples: usize) -> Elastica {
    let alpha = if alpha.is_finite() { alpha.max(0.0) } else { 0.0 };
    let samples = samples.max(1);
    // Every sample point must be a grid point.
    let per_sample = 20_000usize.div_ceil(samples);
    let steps = per_sample * samples;
    // Backwards from the tip: y = (θ, θ', x − x_tip, z − z_tip) at s; ds = −h.
    let integrate = |tip_angle: f64, record: &mut Vec<[f64; 2]>| {
        let h = -1.0 / steps as f64;
        let f = |y: [f64; 4]| [y[1], alpha * y[0].cos(), y[0].cos(), y[0].sin()];
        let add = |y: [f64; 4], k: [f64; 4], c: f64| {
            [y[0] + c * k[0], y[1] + c * k[1], y[2] + c * k[2], y[3] + c * k[3]]
        };
        let mut y = [tip_angle, 0.0, 0.0, 0.0];
        record.push([y[2], y[3]]);
        for step in 1..=steps {
            let k1 = f(y);
            let k2 = f(add(y, k1, 0.5 * h));
            let k3 = f(add(y, k2, 0.5 * h));
            let k4 = f(add(y, k3, h));
            for i in 0..4 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            if step % per_sample == 0 {
                record.push([y[2], y[3]]);
            }
        }
        y
    };
    let mut scratch = Vec::new();
    // θ(0) is monotone in the tip angle on (−π/2, 0]: bisection to the clamp condition θ(0) = 0.
    let (mut lo, mut hi) = (-std::f64::consts::FRAC_PI_2 + 1e-12, 0.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        scratch.clear();
        if integrate(mid, &mut scratch)[0] > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let tip_angle = 0.5 * (lo + hi);
    let mut from_tip = Vec::with_capacity(samples + 1);
    let y = integrate(tip_angle, &mut from_tip);
    // Recorded from the tip (s = 1) to the clamp (s = 0), relative to the tip.
    let tip = [-y[2], -y[3]];
    let positions = from_tip.iter().rev().map(|d| [tip[0] + d[0], tip[1] + d[1]]).collect();
    Elastica { positions, tip, tip_angle }
}
