//! illum-gpu: the `raster` engine — the lecture's illumination models on the GPU with wgpu.
//!
//! Each feature keeps its Rust and its shader in one folder: `shading/` (the WGSL twins of
//! `illum_core::shading` and `illum_core::light`), `raster/` (the forward pass), `shadow/` (shadow maps), `ssao/` (screen-space ambient occlusion), `tonemap/` (the display's
//! tone mapping), `viewer/` (`illum view`, feature `viewer`). Structs and
//! constants shared with WGSL are declared once in Rust (`layout`). docs/gpu.md says what the
//! engine does and what differs from the CPU `trace` engine.

pub mod context;
mod fullscreen;
pub mod layout;
pub mod raster;
pub mod shading;
pub mod shadow;
pub mod ssao;
pub mod tonemap;
#[cfg(feature = "viewer")]
pub mod viewer;

pub use context::{Gpu, GpuError};
pub use raster::{render, Raster, RasterOutput};
