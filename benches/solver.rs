//! Criterion benchmarks of the solver: the effects a scene calls for, side by side (electric only
//! — closed form; magnetic only; the full case study), and each preset on the case study.
use beamopt::model::config::SolverConfig;
use beamopt::model::reference::CaseStudy;
use beamopt::model::solve::solve;
use criterion::{criterion_group, criterion_main, Criterion};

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

criterion_group!(benches, scenes);
criterion_main!(benches);
