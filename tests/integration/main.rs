//! Every integration test in one binary: the library (with axum and sqlx) is linked once, not
//! once per file. Each module is one area; `support` holds the helpers they share. Run one area
//! with `cargo test --test integration service::`, one test by its name.

mod support;

mod bad_inputs;
mod cancellation;
mod choose;
mod connections;
mod design_optimize;
mod design_sweep;
mod durability;
mod energy_derivatives;
mod hard_cases;
mod hardening;
mod openapi;
mod optim_constraints;
mod optim_determinism;
mod properties;
mod read_caches;
mod scale_out;
mod sensitivities;
mod service;
mod simulate_cli;
mod solver_validation;
mod store;
mod stored_fronts;
mod study_cli;
mod svg_layout;
mod true_events;
mod uncertainty;
