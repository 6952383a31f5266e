//! illum-cpu: the acceleration structure, sampling, and the CPU engines
//! (`trace`: direct light + shadows + mirror recursion + AO; `path`: unidirectional path
//! tracing, the global-illumination reference).

// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it is also true for NaN, so a
// NaN input takes the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accel;
pub mod bench;
#[cfg(feature = "embree-baseline")]
pub mod bench_embree;
pub mod layers;
pub mod path;
pub mod render;
pub mod sampling;
pub mod trace;
pub mod world;

pub use render::{render, RenderOptions, RenderOutput};
pub use world::World;
