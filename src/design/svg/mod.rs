//! SVG figures: Pareto-front projections and sweep scatter plots ([`scatter`]), deformed shapes
//! with their targets and layers coloured by material ([`beam`]), the accuracy study's error
//! against time ([`accuracy`]), all on one small hand-written [`writer`].

pub mod accuracy;
pub mod beam;
pub mod scatter;
pub mod target;
pub mod writer;
