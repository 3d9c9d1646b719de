//! Criterion benchmarks of the solver (filled in with the solver).
use criterion::{criterion_group, criterion_main, Criterion};

fn solver(_c: &mut Criterion) {}

criterion_group!(benches, solver);
criterion_main!(benches);
