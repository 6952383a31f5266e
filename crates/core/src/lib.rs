//! illum-core: the scene model and loading, the camera, materials and BRDFs (`shading`),
//! lights (`light`), tone mapping and image I/O. No GPU and no threads.

// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it is also true for NaN, so a
// NaN input takes the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod ambient;
pub mod camera;
pub mod demo;
pub mod image;
pub mod light;
pub mod scene;
pub mod shading;
pub mod tonemap;

#[cfg(test)]
mod props;

pub use glam;
pub use scene::{Scene, SceneError};
