//! Fitting a depth image: the crop to the hand and its back-projection, and the depth
//! benchmark.

pub mod crop;
pub mod eval;
