//! illum-cpu: the acceleration structure, sampling, and the CPU engines
//! (`trace`: direct light + shadows + mirror recursion + AO; `path`: unidirectional path
//! tracing, the global-illumination reference).

pub mod accel;
pub mod path;
pub mod render;
pub mod sampling;
pub mod trace;
pub mod world;

pub use render::{render, RenderOptions, RenderOutput};
pub use world::World;
