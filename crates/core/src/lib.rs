//! illum-core: the scene model and loading, the camera, materials and BRDFs (`shading`),
//! lights (`light`), tone mapping and image I/O. No GPU and no threads.

pub mod ambient;
pub mod camera;
pub mod compare;
pub mod demo;
pub mod fit;
pub mod image;
pub mod light;
pub mod scene;
pub mod shading;
pub mod tonemap;

pub use glam;
pub use scene::{Scene, SceneError};
