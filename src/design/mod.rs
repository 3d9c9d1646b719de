//! The bridge between documents and the optimiser: problem and sweep documents become
//! [`crate::optim::Problem`]s over model simulations; SVG rendering of shapes and fronts.
