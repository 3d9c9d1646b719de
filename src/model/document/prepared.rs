//! A simulation document parsed once for many solves that differ only in numbers named by JSON
//! pointers — an optimisation's design variables. Each solve writes its numbers into the typed
//! document and validates it as usual, instead of writing them into a JSON tree and deserialising
//! that again with path tracking (about 12 % of an M-shape evaluation's instructions, callgrind).
//! The validation, the errors and the result are the same as for the JSON document.

use std::sync::Arc;

use serde_json::Value;

use super::{from_value, MagnetizationDocument, SegmentDocument, Simulation, SimulationDocument};
use crate::cancel::CancelToken;
use crate::limits::Limits;
use crate::model::error::{Error, InputError};
use crate::model::sensitivity::{parameter_of_pointer, request_for, Parameter, Sensitivities};
use crate::model::simulate::{self, SimulationResult};

/// A parsed simulation document and the numbers each solve overwrites.
#[derive(Debug, Clone)]
pub struct PreparedSimulation {
    document: SimulationDocument,
    parameters: Vec<Parameter>,
    /// The pointers, and `output.sensitivities[k]` for errors: made once, shared by every
    /// solve's sensitivity requests.
    pointers: Vec<Arc<str>>,
    fields: Vec<Arc<str>>,
}

impl PreparedSimulation {
    /// Parses `document` once for solves that set the numbers at `pointers`. `None` when the typed
    /// path does not cover it (the caller then keeps to the JSON document): a pointer names a
    /// number it does not write (solver settings, stage steps, points of a table, the objectives),
    /// a field the document leaves out, or the document asks for sensitivities, which are read
    /// from the JSON.
    pub fn new(document: &Value, pointers: &[String]) -> Option<Self> {
        if document.pointer("/output/sensitivities").is_some() {
            return None;
        }
        let parsed: SimulationDocument = from_value(document).ok()?;
        let parameters: Vec<Parameter> =
            pointers.iter().map(|p| parameter_of_pointer(p)).collect::<Option<_>>()?;
        let mut probe = parsed.clone();
        if !parameters.iter().all(|p| write(&mut probe, p, 0.0)) {
            return None;
        }
        let fields = (0..pointers.len()).map(|k| format!("output.sensitivities[{k}]").into());
        Some(Self {
            document: parsed,
            parameters,
            pointers: pointers.iter().map(|p| Arc::from(p.as_str())).collect(),
            fields: fields.collect(),
        })
    }

    /// Solves the document with `values` (one per pointer, in order) written in, under `limits`:
    /// what `simulate_json_cancellable` gives for the JSON document with the same numbers.
    pub fn simulate(
        &self,
        values: &[f64],
        limits: &Limits,
        cancel: &CancelToken,
    ) -> Result<SimulationResult, Error> {
        let simulation = self.simulation(values, limits, cancel)?;
        Ok(simulate::run(&simulation)?)
    }

    /// As [`simulate`](Self::simulate), with the sensitivities of the outputs with respect to
    /// every number it writes, in the order of the pointers: what the JSON document with
    /// `output.sensitivities` set to the pointers gives, without a JSON tree or parsing the
    /// pointers per solve.
    pub fn simulate_with_sensitivities(
        &self,
        values: &[f64],
        limits: &Limits,
        cancel: &CancelToken,
    ) -> Result<(SimulationResult, Sensitivities), Error> {
        let simulation = self.simulation(values, limits, cancel)?;
        let requests = self
            .parameters
            .iter()
            .zip(self.pointers.iter().zip(&self.fields))
            .zip(values)
            .map(|((parameter, (pointer, field)), &value)| {
                request_for(&simulation, pointer, field, parameter.clone(), value)
            })
            .collect::<Result<Vec<_>, _>>()?;
        match simulate::run_with_derivatives(&simulation, &requests)? {
            (result, Some(sensitivities)) => Ok((result, sensitivities)),
            // Only a document with no pointers at all gets no sensitivities.
            (_, None) => Err(Error::Input(InputError::new(
                "output.sensitivities",
                "no pointers to differentiate",
            ))),
        }
    }

    /// The validated simulation with `values` written in.
    fn simulation(
        &self,
        values: &[f64],
        limits: &Limits,
        cancel: &CancelToken,
    ) -> Result<Simulation, Error> {
        debug_assert_eq!(values.len(), self.parameters.len());
        let mut document = self.document.clone();
        for (parameter, &value) in self.parameters.iter().zip(values) {
            write(&mut document, parameter, value);
        }
        let mut simulation = Simulation::from_document_with(&document, limits)?;
        simulation.solver.cancel = cancel.clone();
        Ok(simulation)
    }
}

/// Writes `value` into the field `parameter` names; false when the document has no such field
/// (nothing is created).
fn write(document: &mut SimulationDocument, parameter: &Parameter, value: f64) -> bool {
    let beam = &mut document.beam;
    let scene = document.scene.as_mut();
    let slot: Option<&mut f64> = match parameter {
        Parameter::Width => Some(&mut beam.width),
        Parameter::SegmentLength { segment } => {
            beam.segments.get_mut(*segment).map(|s| &mut s.length)
        }
        Parameter::LayerThickness { segment, layer } => beam
            .segments
            .get_mut(*segment)
            .and_then(|s| s.layers.get_mut(*layer))
            .map(|l| &mut l.thickness),
        Parameter::Remanence { segment, layer } => {
            magnetization(&mut beam.segments, *segment, *layer).map(|m| &mut m.remanence)
        }
        Parameter::MagnetizationAngle { segment, layer } => {
            magnetization(&mut beam.segments, *segment, *layer).map(|m| &mut m.angle_deg)
        }
        Parameter::YoungsModulus { material } => {
            beam.materials.get_mut(material).map(|m| &mut m.youngs_modulus)
        }
        Parameter::Density { material } => {
            beam.materials.get_mut(material).and_then(|m| m.density.as_mut())
        }
        Parameter::MagneticFieldStrength => {
            scene.and_then(|s| s.magnetic_field.as_mut()).map(|f| &mut f.strength)
        }
        Parameter::MagneticFieldAngle => {
            scene.and_then(|s| s.magnetic_field.as_mut()).map(|f| &mut f.angle_deg)
        }
        Parameter::ElectricField => scene.and_then(|s| s.electric_field.as_mut()),
        Parameter::TipForce { component } => {
            scene.and_then(|s| s.tip_force.as_mut()).map(|f| &mut f[*component])
        }
        Parameter::TipMoment => scene.and_then(|s| s.tip_moment.as_mut()),
        Parameter::Gravity { component } => {
            scene.and_then(|s| s.gravity.as_mut()).map(|g| &mut g[*component])
        }
        // The objectives are the problem's, not the design's.
        Parameter::CostConstant { .. } => None,
    };
    match slot {
        Some(slot) => {
            *slot = value;
            true
        }
        None => false,
    }
}

/// The magnetisation of layer `layer` of segment `segment`, if there is one.
fn magnetization(
    segments: &mut [SegmentDocument],
    segment: usize,
    layer: usize,
) -> Option<&mut MagnetizationDocument> {
    segments
        .get_mut(segment)
        .and_then(|s| s.layers.get_mut(layer))
        .and_then(|l| l.magnetization.as_mut())
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;
    use crate::model::simulate::simulate_json_cancellable;

    fn example() -> Value {
        serde_json::from_str(include_str!("../../../examples/m-shape-design.json")).expect("JSON")
    }

    fn pointers(list: &[&str]) -> Vec<String> {
        list.iter().map(|p| p.to_string()).collect()
    }

    #[test]
    fn solves_exactly_as_the_json_document_with_the_same_numbers() {
        let list = pointers(&[
            "/beam/segments/1/layers/2/magnetization/remanence",
            "/beam/segments/0/length",
            "/beam/segments/2/length",
            "/beam/materials/passive/youngs_modulus",
            "/scene/magnetic_field/strength",
            "/scene/tip_force/0",
        ]);
        let base = example();
        let prepared = PreparedSimulation::new(&base, &list).expect("typed path covers these");
        let values = [0.41, 0.004, 0.0035, 1.7e7, 65_000.0, 0.008];
        let mut document = base.clone();
        for (pointer, value) in list.iter().zip(values) {
            *document.pointer_mut(pointer).expect("resolves") = json!(value);
        }
        let limits = Limits::default();
        let cancel = CancelToken::default();
        let typed = prepared.simulate(&values, &limits, &cancel).expect("solves");
        let from_json = simulate_json_cancellable(&document, &limits, &cancel).expect("solves");
        assert_eq!(typed.tip, from_json.tip);
        assert_eq!(typed.shape, from_json.shape);
        assert_eq!(typed.objectives, from_json.objectives);
        assert_eq!(typed.diagnostics.newton_iterations, from_json.diagnostics.newton_iterations);
    }

    #[test]
    fn invalid_numbers_give_the_json_documents_error() {
        let list = pointers(&["/beam/segments/3/layers/1/thickness"]);
        let base = example();
        let prepared = PreparedSimulation::new(&base, &list).expect("typed");
        let mut document = base.clone();
        *document.pointer_mut(&list[0]).expect("resolves") = json!(-1e-5);
        let limits = Limits::default();
        let cancel = CancelToken::default();
        let typed = prepared.simulate(&[-1e-5], &limits, &cancel).expect_err("negative");
        let from_json = simulate_json_cancellable(&document, &limits, &cancel).expect_err("same");
        assert_eq!(typed.to_string(), from_json.to_string());
        assert!(typed.to_string().contains("beam.segments[3].layers[1].thickness"), "{typed}");
    }

    #[test]
    fn numbers_it_does_not_write_keep_the_json_path() {
        let base = example();
        for pointer in ["/solver/elements", "/scene/sequence/1/steps", "/objectives/1/price_per_kg"]
        {
            assert!(PreparedSimulation::new(&base, &pointers(&[pointer])).is_none(), "{pointer}");
        }
        // A field the document leaves out is not created.
        assert!(PreparedSimulation::new(&base, &pointers(&["/scene/gravity/1"])).is_none());
        let mut asking = base.clone();
        asking["output"]["sensitivities"] = json!(["/beam/width"]);
        assert!(PreparedSimulation::new(&asking, &pointers(&["/beam/width"])).is_none());
    }
}
