//! illum-cpu: the acceleration structure, sampling, and the CPU engines
//! (`trace`: direct light + shadows + mirror recursion + AO).

pub mod accel;
pub mod bench;
#[cfg(feature = "embree-baseline")]
pub mod bench_embree;
pub mod render;
pub mod sampling;
pub mod trace;
pub mod world;

pub use render::{render, RenderOptions, RenderOutput};
pub use world::World;
