//! beamopt: large-displacement equilibrium and multi-objective optimisation of multi-field actuated,
//! multilayered, segmented flexible beams (magneto-active patches, an electro-active layer and a
//! passive substrate).
//!
//! The numeric core is synchronous and pure:
//! - [`model`] — the physics: validated beams and scenes, effects, discretisations, Newton and
//!   continuation, stability and events, closed forms, objectives of a simulation.
//! - [`optim`] — NSGA-II and quality indicators, generic over a [`optim::Problem`]; no beam inside.
//! - [`design`] — the bridge: problem and sweep documents become `optim::Problem`s over model
//!   simulations; SVG rendering of shapes and fronts.
//!
//! Dependencies point one way: `design → optim, model`. `model` and `optim` know nothing of each
//! other, of HTTP, async or databases; both use the leaf modules [`limits`], [`cancel`] and
//! [`pareto`]. The command-line front end lives in the binary (`src/cli`).
//!
//! The job service stacks on top: [`http`] → [`jobs`] → [`store`]; [`service`] assembles them
//! (store, workers, the API on a listener) into one `run(config, listener, shutdown)`.

pub mod cancel;
pub mod design;
pub mod http;
pub mod jobs;
pub mod limits;
pub mod model;
pub mod optim;
pub mod pareto;
pub mod service;
pub mod store;
