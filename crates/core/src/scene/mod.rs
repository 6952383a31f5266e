//! The scene model: what a scene file describes, after validation.
//!
//! Units: lengths in scene units, angles in radians internally (degrees in files), colours as
//! linear RGB, power Φ in watts, irradiance E in W/m², radiance L in W/(m²·sr).

pub mod gltf;
mod load;
pub mod obj;
mod save;
pub mod set;
pub mod tree;

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Mat4, Vec3};

pub use load::{load_file, load_str, Format, IMPLEMENTED_ENGINES, PATH_NEEDS_PHYSICAL};
pub use save::to_toml;
pub use tree::SceneError;

use crate::camera::Camera;
use crate::light::Light;
use crate::shading::{Convention, Material};
use crate::tonemap::Tonemap;

/// Which renderer draws the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    /// Whitted-style CPU ray tracer: direct light, hard shadows, mirror recursion.
    Trace,
    /// Unidirectional CPU path tracer (global illumination reference).
    Path,
    /// GPU rasteriser.
    Raster,
}

impl Engine {
    pub const NAMES: [&'static str; 3] = ["trace", "path", "raster"];
    pub fn parse(s: &str) -> Option<Engine> {
        match s {
            "trace" => Some(Engine::Trace),
            "path" => Some(Engine::Path),
            "raster" => Some(Engine::Raster),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Engine::Trace => "trace",
            Engine::Path => "path",
            Engine::Raster => "raster",
        }
    }
}

/// The `[render]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel: 1 = one ray through each pixel centre; > 1 = stratified jitter.
    pub samples: u32,
    pub engine: Engine,
    pub convention: Convention,
    /// Mirror-reflection recursion depth (trace) / maximum bounces (path).
    pub max_depth: u32,
    pub seed: u64,
    /// EV: the PNG shows tonemap(2^exposure · L).
    pub exposure: f32,
    pub tonemap: Tonemap,
    /// Radiance of rays that hit nothing, W/(m²·sr).
    pub background: Vec3,
    /// Shadow rays per shading point towards each area light.
    pub light_samples: u32,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 960,
            height: 540,
            samples: 1,
            engine: Engine::Trace,
            convention: Convention::Physical,
            max_depth: 5,
            seed: 0,
            exposure: 0.0,
            tonemap: Tonemap::Clamp,
            background: Vec3::ZERO,
            light_samples: 16,
        }
    }
}

/// E_a of the `[ambient]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AmbientIrradiance {
    /// E_a in W/m².
    Value(f32),
    /// Estimated from the lights' flux and the scene's area and reflectance.
    Auto,
}

/// The `[ambient]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct Ambient {
    pub irradiance: AmbientIrradiance,
    /// C_a, the colour of the ambient light.
    pub color: Vec3,
    /// Cosine-weighted occlusion rays per shading point; 0 = off (A = 1).
    pub occlusion_samples: u32,
    /// Occluders farther than this do not count (scene units; may be +inf).
    pub occlusion_distance: f32,
}

impl Default for Ambient {
    fn default() -> Self {
        Ambient {
            irradiance: AmbientIrradiance::Value(0.0),
            color: Vec3::ONE,
            occlusion_samples: 0,
            occlusion_distance: f32::INFINITY,
        }
    }
}

/// A triangle mesh in world space (transforms are applied at load time).
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Per-vertex shading normals (world space), empty for flat shading.
    pub normals: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Per-triangle index into [`Scene::materials`].
    pub materials: Vec<u32>,
    /// Where it came from, as the scene file wrote it (for saving the scene back).
    pub source: Option<MeshSource>,
}

/// A mesh object as written in a scene file: the file and the transform baked into the mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshSource {
    /// The path as written (relative to the scene file).
    pub file: String,
    pub smooth: bool,
    pub translate: Vec3,
    /// Degrees, applied X then Y then Z.
    pub rotate: Vec3,
    pub scale: Vec3,
    /// The scene material that overrides the file's, by name.
    pub material: Option<String>,
}

impl Mesh {
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let t = self.triangles[i];
        [self.positions[t[0] as usize], self.positions[t[1] as usize], self.positions[t[2] as usize]]
    }
}

/// A surface of the scene.
#[derive(Debug, Clone)]
pub enum Shape {
    Sphere {
        center: Vec3,
        radius: f32,
    },
    /// Infinite plane through `point` with unit `normal`.
    Plane {
        point: Vec3,
        normal: Vec3,
    },
    /// The parallelogram corner + s·edge1 + t·edge2, s, t ∈ [0, 1]; front face edge1 × edge2.
    Quad {
        corner: Vec3,
        edge1: Vec3,
        edge2: Vec3,
    },
    Mesh(Arc<Mesh>),
}

#[derive(Debug, Clone)]
pub struct Object {
    pub shape: Shape,
    /// Index into [`Scene::materials`] (meshes carry per-triangle materials instead).
    pub material: u32,
    /// Turns the geometric normal (the emitting side of an area light).
    pub flip: bool,
}

/// A validated scene.
#[derive(Debug, Clone)]
pub struct Scene {
    pub render: RenderSettings,
    pub camera: Camera,
    pub ambient: Ambient,
    pub materials: Vec<Material>,
    /// The first `declared_materials` materials are the file's `[[material]]`s; the others
    /// come from meshes (MTL) and are recreated when the mesh is loaded again.
    pub declared_materials: usize,
    pub objects: Vec<Object>,
    pub lights: Vec<Light>,
    /// Where the scene was loaded from (relative mesh paths resolve against its folder).
    pub source: Option<PathBuf>,
    /// Non-fatal problems found while loading (missing MTL, unsupported illum …).
    pub warnings: Vec<String>,
}

impl Scene {
    /// Every mesh triangle in world space, objects in order.
    pub fn mesh_triangles(&self) -> Vec<[Vec3; 3]> {
        self.objects
            .iter()
            .filter_map(|o| if let Shape::Mesh(m) = &o.shape { Some(m) } else { None })
            .flat_map(|m| (0..m.triangles.len()).map(|i| m.triangle(i)))
            .collect()
    }

    pub fn triangle_count(&self) -> usize {
        self.objects.iter().map(|o| if let Shape::Mesh(m) = &o.shape { m.triangles.len() } else { 0 }).sum()
    }

    /// Axis-aligned bounds of the finite geometry (planes excluded), or None if there is none.
    pub fn finite_bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for o in &self.objects {
            match &o.shape {
                Shape::Sphere { center, radius } => {
                    lo = lo.min(*center - *radius);
                    hi = hi.max(*center + *radius);
                }
                Shape::Quad { corner, edge1, edge2 } => {
                    for p in [*corner, *corner + *edge1, *corner + *edge2, *corner + *edge1 + *edge2] {
                        lo = lo.min(p);
                        hi = hi.max(p);
                    }
                }
                Shape::Mesh(m) => {
                    for p in &m.positions {
                        lo = lo.min(*p);
                        hi = hi.max(*p);
                    }
                }
                Shape::Plane { .. } => {}
            }
        }
        (lo.x <= hi.x).then_some((lo, hi))
    }
}

/// world_from_object = T · Rz · Ry · Rx · S (rotations applied X, then Y, then Z).
pub fn world_from_object(translate: Vec3, rotate_deg: Vec3, scale: Vec3) -> Mat4 {
    let r = Mat4::from_rotation_z(rotate_deg.z.to_radians())
        * Mat4::from_rotation_y(rotate_deg.y.to_radians())
        * Mat4::from_rotation_x(rotate_deg.x.to_radians());
    Mat4::from_translation(translate) * r * Mat4::from_scale(scale)
}
