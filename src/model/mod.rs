//! The PHRIT model's networks and objective, in burn (training framework): RefNet (canonical
//! SDF), per-part DeformNets and InvDeformNets with deformation skip connections, and the seven
//! loss terms. Input Jacobians are computed in forward mode ([`mlp`]).

pub mod deform;
pub mod infer;
pub mod losses;
pub mod mlp;
pub mod phrit;
pub mod refnet;
pub mod uv;

pub use deform::{DeformNet, DeformNetConfig};
pub use phrit::{Phrit, PhritConfig};
pub use refnet::{RefNet, RefNetConfig};
