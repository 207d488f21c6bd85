//! The shared core of every fit: the hand's parameters, the differentiable surface and its
//! reverse pass, the evidence cloud, what is fitted, the energy and its descent, the options,
//! the report and scores.

pub mod cloud;
pub(crate) mod energy;
pub(crate) mod fitter;
pub(crate) mod optimise;
pub(crate) mod options;
pub mod params;
pub(crate) mod report;
pub mod reverse;
pub(crate) mod score;
pub mod surface;
pub mod visibility;
pub mod vjp;
