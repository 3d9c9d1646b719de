//! Criterion benchmarks of the solver: the effects a scene calls for, side by side (electric only
//! — closed form; magnetic only; the full case study), each preset on the case study, and the
//! cost of one robust evaluation of the paper's M-shape design (nominal, first order, sampling).
use std::time::Duration;

use beamopt::model::config::SolverConfig;
use beamopt::model::reference::CaseStudy;
use beamopt::model::simulate_json;
use beamopt::model::solve::solve;
use criterion::{criterion_group, criterion_main, Criterion};
use serde_json::{json, Value};

fn scenes(c: &mut Criterion) {
    let case = CaseStudy::default();
    let beam = case.beam();
    let full = case.scene();
    let (electric, magnetic) = (case.electric_only_scene(), case.magnetic_only_scene());
    let config = SolverConfig::default();
    let mut group = c.benchmark_group("effects");
    for (name, scene) in
        [("electric_only", &electric), ("magnetic_only", &magnetic), ("case_study", &full)]
    {
        group.bench_function(name, |b| b.iter(|| solve(&beam, scene, &config).unwrap()));
    }
    group.finish();
    let mut group = c.benchmark_group("presets");
    for preset in SolverConfig::PRESETS {
        let config = SolverConfig::preset(preset).unwrap();
        group.bench_function(preset, |b| b.iter(|| solve(&beam, &full, &config).unwrap()));
    }
    group.finish();
}

/// The paper's M-shape design with 5 % scatter on both moduli and the MAE remanence (one draw
/// for its four patches), analysed by `method`.
fn m_shape_under_scatter(method: Value) -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/m-shape-design.json");
    let text = std::fs::read_to_string(path).expect("the example exists");
    let mut document: Value = serde_json::from_str(&text).expect("JSON");
    let remanences: Vec<String> = [1, 3, 5, 7]
        .iter()
        .map(|s| format!("/beam/segments/{s}/layers/2/magnetization/remanence"))
        .collect();
    document["uncertainty"] = json!({
        "inputs": [
            {"paths": ["/beam/materials/eap/youngs_modulus"], "distribution": "normal",
             "relative_std": 0.05},
            {"paths": ["/beam/materials/passive/youngs_modulus"], "distribution": "normal",
             "relative_std": 0.05},
            {"name": "remanence", "paths": remanences, "distribution": "normal",
             "relative_std": 0.05}
        ],
        "method": method
    });
    document
}

fn robust_evaluation(c: &mut Criterion) {
    let mut group = c.benchmark_group("robust_evaluation");
    let nominal = {
        let mut document = m_shape_under_scatter(json!("first_order"));
        document.as_object_mut().expect("object").remove("uncertainty");
        document
    };
    group.bench_function("nominal", |b| b.iter(|| simulate_json(&nominal).unwrap()));
    let first_order = m_shape_under_scatter(json!("first_order"));
    group.bench_function("first_order", |b| b.iter(|| simulate_json(&first_order).unwrap()));
    // Each sampled evaluation is N solves: few iterations, but enough for a median.
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    for samples in [64, 256, 1024] {
        for sequence in ["latin_hypercube", "sobol"] {
            let document = m_shape_under_scatter(
                json!({"sampling": {"samples": samples, "seed": 1, "sequence": sequence}}),
            );
            let name = format!("sampling_{samples}_{sequence}");
            group.bench_function(name, |b| b.iter(|| simulate_json(&document).unwrap()));
        }
    }
    group.finish();
}

criterion_group!(benches, scenes, robust_evaluation);
criterion_main!(benches);
