//! SVG figures: Pareto-front projections and sweep scatter plots ([`scatter`]), deformed shapes
//! with their targets and layers coloured by material ([`beam`]), on a small hand-written writer.

pub mod beam;
pub mod scatter;
pub mod target;
pub mod writer;
