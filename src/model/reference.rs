//! Reference designs as model types: the paper's eight-segment case study (model.md, "The paper's
//! case study"). Used by tests, benchmarks and the accuracy study; documents describe the same
//! designs in `examples/`.

use crate::model::beam::{Beam, Layer, Magnetization, Segment};
use crate::model::electrostriction::Electrostriction;
use crate::model::scene::{MagneticField, Scene};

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
