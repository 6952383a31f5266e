//! glTF 2.0 (.gltf, .glb) through the gltf crate: meshes under the whole node hierarchy,
//! vertex normals, the first camera, KHR_lights_punctual lights, and materials mapped to the
//! lecture's models. The mapping (docs/gltf.md states it for users):
//!
//! - transforms: world_from_node = world_from_parent · parent_from_node (matrix or T·R·S),
//!   applied to positions; normals by its inverse transpose.
//! - lights (the node's −z axis is the light direction; glTF intensities are photometric, taken
//!   as radiometric one for one):
//!   point: intensity I (cd) as radiant intensity W/sr, so Φ = 4π·I;
//!   spot: Φ = 4π·I restricted by its cone, cutoff θ = outerConeAngle, falloff "smooth" with
//!   θ_inner = innerConeAngle: E = Φ/(4πd²)·smoothstep(cos θ, cos θ_inner, −I·D);
//!   directional: intensity (lux) as irradiance E (W/m²);
//!   `range` r applies the spec's window E·clamp(1 − (d/r)⁴, 0, 1).
//! - materials (metallic-roughness): diffuse ρd = baseColor·(1 − metallic); model Blinn-Phong
//!   with n = 2/α² − 2, α = roughness² (the Beckmann ↔ Blinn-Phong correspondence), capped at
//!   10⁴; specular ρs = mix(F0, baseColor, metallic) with the dielectric F0 = 0.04
//!   (= ((ior − 1)/(ior + 1))², ior 1.5); KHR_materials_specular and KHR_materials_ior give
//!   F0 = min(((ior−1)/(ior+1))²·specularColorFactor, 1)·specularFactor;
//!   emissive = emissiveFactor·emissiveStrength as radiance W/(m²·sr). Textures are not
//!   sampled: one warning names them and the factors are used.
//! - camera: the first node with a camera (depth first), looking down its −z with +y up, yfov
//!   as the vertical field of view; absent, a framing camera looks at the bounding sphere.

use std::path::Path;

use glam::{Mat3, Mat4, Vec3};

use super::{obj, Ambient, AmbientIrradiance, Mesh, Object, RenderSettings, Scene, SceneError, Shape};
use crate::camera::Camera;
use crate::light::{Falloff, Light, LightKind};
use crate::shading::{Material, Model};

/// Highest Blinn-Phong exponent a roughness maps to (roughness → 0 would give ∞).
pub const MAX_SHININESS: f32 = 1e4;
/// Vertical field of view of the framing camera, degrees.
pub const AUTO_FOV: f32 = 40.0;

/// Whether a path names a glTF file (by extension).
/// A binary glTF's 12-byte header must declare a total length of at least the header and at
/// most the file (found by fuzzing: a shorter length underflows inside the gltf crate).
fn check_glb_header(path: &Path, bytes: &[u8]) -> Result<(), String> {
    if bytes.len() >= 4 && &bytes[..4] == b"glTF" {
        let len = bytes.get(8..12).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
        match len {
            Some(l) if (12..=bytes.len()).contains(&l) => {}
            Some(l) => {
                return Err(format!("{}: GLB header declares {l} bytes, the file has {}", path.display(), bytes.len()))
            }
            None => return Err(format!("{}: truncated GLB header", path.display())),
        }
    }
    Ok(())
}

/// Every mesh primitive's accessor indices must exist before the gltf crate validates the
/// document: its validation indexes the accessors with them unchecked (found by fuzzing:
/// `POSITION: 5` with 4 accessors panicked inside gltf-json).
fn check_accessor_indices(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let Ok(g) = gltf::Gltf::from_slice_without_validation(bytes) else { return Ok(()) }; // reported by from_slice
    let n = g.document.as_json().accessors.len();
    for (mi, m) in g.document.as_json().meshes.iter().enumerate() {
        for (pi, p) in m.primitives.iter().enumerate() {
            let bad = p.attributes.values().map(|a| a.value()).chain(p.indices.map(|i| i.value())).find(|&i| i >= n);
            if let Some(i) = bad {
                return Err(format!(
                    "{}: meshes[{mi}].primitives[{pi}] refers to accessor {i}, but there are {n}",
                    path.display()
                ));
            }
        }
    }
    Ok(())
}

/// The gltf crate's readers assume each accessor has the type its semantic requires (they hit
/// `unreachable!` or an assertion otherwise; found by fuzzing): POSITION and NORMAL are VEC3 of
/// f32, indices SCALAR of u8/u16/u32, and a buffer view's stride holds an element.
fn check_primitive_accessors(prim: &gltf::Primitive) -> Result<(), String> {
    use gltf::accessor::{DataType, Dimensions};
    use gltf::mesh::Semantic;
    let check = |what: &str, a: &gltf::Accessor, dims: Dimensions, types: &[DataType]| -> Result<(), String> {
        if a.dimensions() != dims || !types.contains(&a.data_type()) {
            return Err(format!(
                "{what} accessor {} is {:?} of {:?}, expected {dims:?} of {types:?}",
                a.index(),
                a.dimensions(),
                a.data_type()
            ));
        }
        if let Some(stride) = a.view().and_then(|v| v.stride()) {
            if stride < a.size() {
                return Err(format!(
                    "{what} accessor {}: byte stride {stride} is smaller than an element ({})",
                    a.index(),
                    a.size()
                ));
            }
        }
        Ok(())
    };
    for (sem, a) in prim.attributes() {
        match sem {
            Semantic::Positions => check("POSITION", &a, Dimensions::Vec3, &[DataType::F32])?,
            Semantic::Normals => check("NORMAL", &a, Dimensions::Vec3, &[DataType::F32])?,
            _ => {}
        }
    }
    if let Some(a) = prim.indices() {
        check("indices", &a, Dimensions::Scalar, &[DataType::U8, DataType::U16, DataType::U32])?;
    }
    Ok(())
}

pub fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// n = 2/α² − 2 with α = roughness² (roughness clamped to [0, 1]), capped at [`MAX_SHININESS`].
pub fn shininess_from_roughness(roughness: f32) -> f32 {
    let a = roughness.clamp(0.0, 1.0).powi(2);
    if a <= 0.0 {
        return MAX_SHININESS;
    }
    (2.0 / (a * a) - 2.0).clamp(0.0, MAX_SHININESS)
}

/// The spec's range window clamp(1 − (d/r)⁴, 0, 1) (dimensionless).
pub fn range_window(d: f32, range: f32) -> f32 {
    (1.0 - (d / range).powi(4)).clamp(0.0, 1.0)
}

/// What a glTF file holds, in world space.
struct Contents {
    mesh: Mesh,
    camera: Option<(Camera, Option<f32>)>, // and its aspect ratio, if given
    lights: Vec<Light>,
    /// Node visits so far: bounds the work a (spec-violating) cyclic or shared hierarchy causes.
    visits: usize,
}

/// Node visits allowed for one file: a valid glTF visits each node once (a node has at most one
/// parent), so this only stops cycles (found by fuzzing: a node that is its own child overflowed
/// the stack) and exponential sharing.
const MAX_NODE_VISITS: usize = 1 << 20;
/// Hierarchy depth allowed (the recursion's stack use is bounded by it).
const MAX_NODE_DEPTH: usize = 256;

struct Reader<'a> {
    buffers: &'a [gltf::buffer::Data],
    name: String,
    /// glTF material index (None = the default material) → index in `materials`.
    mat_map: Vec<(Option<usize>, u32)>,
    material_override: Option<u32>,
    warnings: &'a mut Vec<String>,
}

fn read_file(path: &Path) -> Result<(gltf::Document, Vec<gltf::buffer::Data>), String> {
    if !path.is_file() {
        return Err(format!("mesh file not found: {}", path.display()));
    }
    let bytes = std::fs::read(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    check_glb_header(path, &bytes)?;
    check_accessor_indices(path, &bytes)?;
    let g =
        gltf::Gltf::from_slice(&bytes).map_err(|e| format!("{}: not a valid glTF 2.0 file: {e}", path.display()))?;
    let buffers = gltf::import_buffers(&g.document, path.parent(), g.blob)
        .map_err(|e| format!("{}: cannot load its buffers: {e}", path.display()))?;
    Ok((g.document, buffers))
}

fn texture_names(doc: &gltf::Document) -> Vec<String> {
    let mut out = Vec::new();
    for m in doc.materials() {
        let pbr = m.pbr_metallic_roughness();
        let mname = m.name().unwrap_or("unnamed").to_string();
        let mut infos: Vec<(&str, gltf::Texture)> = Vec::new();
        if let Some(t) = pbr.base_color_texture() {
            infos.push(("baseColor", t.texture()));
        }
        if let Some(t) = pbr.metallic_roughness_texture() {
            infos.push(("metallicRoughness", t.texture()));
        }
        if let Some(t) = m.normal_texture() {
            infos.push(("normal", t.texture()));
        }
        if let Some(t) = m.occlusion_texture() {
            infos.push(("occlusion", t.texture()));
        }
        if let Some(t) = m.emissive_texture() {
            infos.push(("emissive", t.texture()));
        }
        if let Some(s) = m.specular() {
            if let Some(t) = s.specular_texture() {
                infos.push(("specular", t.texture()));
            }
            if let Some(t) = s.specular_color_texture() {
                infos.push(("specularColor", t.texture()));
            }
        }
        for (slot, tex) in infos {
            let img = tex.source();
            let label = match (img.name(), img.source()) {
                (Some(n), _) => n.to_string(),
                (None, gltf::image::Source::Uri { uri, .. }) if !uri.starts_with("data:") => uri.to_string(),
                _ => format!("image {}", img.index()),
            };
            out.push(format!("\"{label}\" ({slot} of material \"{mname}\")"));
        }
    }
    out
}

/// The illum material of a glTF material (see the module doc).
pub fn convert_material(m: &gltf::Material, prefix: &str) -> Material {
    let pbr = m.pbr_metallic_roughness();
    let [r, g, b, _a] = pbr.base_color_factor();
    let base = Vec3::new(r, g, b).max(Vec3::ZERO);
    let metallic = pbr.metallic_factor().clamp(0.0, 1.0);
    let ior = m.ior().unwrap_or(1.5);
    let f0_ior = ((ior - 1.0) / (ior + 1.0)).powi(2);
    let f0 = match m.specular() {
        Some(s) => (Vec3::from(s.specular_color_factor()) * f0_ior).min(Vec3::ONE) * s.specular_factor(),
        None => Vec3::splat(f0_ior),
    };
    let diffuse = base * (1.0 - metallic);
    let emission = Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
    Material {
        name: format!(
            "{prefix}:{}",
            m.name().map(str::to_string).unwrap_or_else(|| format!("material{}", m.index().unwrap_or(0)))
        ),
        model: Model::BlinnPhong,
        diffuse,
        specular: f0.lerp(base, metallic),
        shininess: shininess_from_roughness(pbr.roughness_factor()),
        ambient: diffuse,
        mirror: Vec3::ZERO,
        emission: emission.max(Vec3::ZERO),
    }
}

impl Reader<'_> {
    fn material(&mut self, m: gltf::Material, materials: &mut Vec<Material>) -> u32 {
        if let Some(o) = self.material_override {
            return o;
        }
        let key = m.index();
        if let Some(&(_, i)) = self.mat_map.iter().find(|(k, _)| *k == key) {
            return i;
        }
        let mat = match key {
            Some(_) => convert_material(&m, &self.name),
            None => Material {
                name: format!("{}:default", self.name),
                model: Model::BlinnPhong,
                ..convert_material(&m, &self.name)
            },
        };
        materials.push(mat);
        let i = materials.len() as u32 - 1;
        self.mat_map.push((key, i));
        i
    }

    fn node(
        &mut self,
        node: gltf::Node,
        world_from_parent: Mat4,
        materials: &mut Vec<Material>,
        out: &mut Contents,
        depth: usize,
    ) -> Result<(), String> {
        out.visits += 1;
        if out.visits > MAX_NODE_VISITS {
            return Err(format!(
                "{}: the node hierarchy has a cycle or is shared too often (node {})",
                self.name,
                node.index()
            ));
        }
        let world = world_from_parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        let nname = node.name().map(|n| format!("\"{n}\"")).unwrap_or_else(|| format!("{}", node.index()));
        if !world.is_finite() {
            return Err(format!("{}: node {nname} has a non-finite transform", self.name));
        }
        if let Some(mesh) = node.mesh() {
            self.mesh(&mesh, world, materials, &mut out.mesh, &nname)?;
        }
        if let Some(cam) = node.camera() {
            if out.camera.is_none() {
                out.camera = Some(self.camera(&cam, world));
            }
        }
        if let Some(l) = node.light() {
            out.lights.push(self.light(&l, world, &nname));
        }
        for child in node.children() {
            if depth >= MAX_NODE_DEPTH {
                return Err(format!(
                    "{}: node {nname}: the hierarchy is deeper than {MAX_NODE_DEPTH} (a cycle?)",
                    self.name
                ));
            }
            self.node(child, world, materials, out, depth + 1)?;
        }
        Ok(())
    }

    fn mesh(
        &mut self,
        mesh: &gltf::Mesh,
        world: Mat4,
        materials: &mut Vec<Material>,
        out: &mut Mesh,
        nname: &str,
    ) -> Result<(), String> {
        let normal_m = Mat3::from_mat4(world).inverse().transpose();
        for prim in mesh.primitives() {
            use gltf::mesh::Mode;
            let mode = prim.mode();
            if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
                self.warnings.push(format!(
                    "{}: node {nname}: a primitive of mode {mode:?} is skipped (only triangles are rendered)",
                    self.name
                ));
                continue;
            }
            check_primitive_accessors(&prim).map_err(|e| format!("{}: node {nname}: {e}", self.name))?;
            let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
            let Some(pos) = reader.read_positions() else {
                self.warnings.push(format!("{}: node {nname}: a primitive without POSITION is skipped", self.name));
                continue;
            };
            let pos: Vec<Vec3> = pos.map(|p| world.transform_point3(Vec3::from(p))).collect();
            let nv = pos.len();
            let normals: Vec<Vec3> = match reader.read_normals() {
                Some(ns) => {
                    let mut v: Vec<Vec3> =
                        ns.map(|n| (normal_m * Vec3::from(n)).try_normalize().unwrap_or(Vec3::ZERO)).collect();
                    v.resize(nv, Vec3::ZERO);
                    v
                }
                // No normals: the spec asks for flat shading, which ZERO (geometric normal) gives.
                None => vec![Vec3::ZERO; nv],
            };
            let idx: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..nv as u32).collect(),
            };
            if let Some(&bad) = idx.iter().find(|&&i| i as usize >= nv) {
                return Err(format!("{}: node {nname}: index {bad} out of range ({nv} vertices)", self.name));
            }
            let tris: Vec<[u32; 3]> =
                match mode {
                    Mode::Triangles => idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
                    Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
                        .map(|k| {
                            if k % 2 == 0 {
                                [idx[k], idx[k + 1], idx[k + 2]]
                            } else {
                                [idx[k + 1], idx[k], idx[k + 2]]
                            }
                        })
                        .collect(),
                    _ => (1..idx.len().saturating_sub(1)).map(|k| [idx[0], idx[k], idx[k + 1]]).collect(),
                };
            // Only the vertices the triangles use are kept: primitives may share one large
            // accessor, and unused vertices would distort the bounds (and the framing camera).
            let mut remap = vec![u32::MAX; nv];
            let base = out.positions.len() as u32;
            let tris: Vec<[u32; 3]> = tris
                .into_iter()
                .map(|t| {
                    t.map(|i| {
                        let r = &mut remap[i as usize];
                        if *r == u32::MAX {
                            *r = out.positions.len() as u32 - base;
                            out.positions.push(pos[i as usize]);
                            out.normals.push(normals[i as usize]);
                        }
                        base + *r
                    })
                })
                .collect();
            if out.positions[base as usize..].iter().any(|p| !p.is_finite()) {
                return Err(format!("{}: node {nname}: a vertex with a NaN or infinite coordinate", self.name));
            }
            let mat = self.material(prim.material(), materials);
            for t in tris {
                out.triangles.push(t);
                out.materials.push(mat);
            }
        }
        Ok(())
    }

    fn camera(&mut self, cam: &gltf::Camera, world: Mat4) -> (Camera, Option<f32>) {
        let position = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(-Vec3::Z).try_normalize().unwrap_or(-Vec3::Z);
        let up = world.transform_vector3(Vec3::Y).try_normalize().unwrap_or(Vec3::Y);
        let (fov, aspect) = match cam.projection() {
            gltf::camera::Projection::Perspective(p) => (p.yfov().to_degrees(), p.aspect_ratio()),
            gltf::camera::Projection::Orthographic(o) => {
                self.warnings.push(format!(
                    "{}: camera {} is orthographic; illum's camera is a pinhole: rendered as a perspective camera of fov {AUTO_FOV}°",
                    self.name,
                    cam.index()
                ));
                (AUTO_FOV, Some(o.xmag() / o.ymag()).filter(|a| a.is_finite() && *a > 0.0))
            }
        };
        let fov = if fov > 0.0 && fov < 179.0 { fov } else { AUTO_FOV };
        (Camera { position, look_at: position + forward, up, fov_deg: fov }, aspect)
    }

    fn light(&mut self, l: &gltf::khr_lights_punctual::Light, world: Mat4, nname: &str) -> Light {
        use gltf::khr_lights_punctual::Kind;
        let position = world.transform_point3(Vec3::ZERO);
        let direction = world.transform_vector3(-Vec3::Z).try_normalize().unwrap_or(-Vec3::Z);
        let i = l.intensity().max(0.0);
        let power = 4.0 * std::f32::consts::PI * i; // Φ = 4π·I, I in W/sr
        let kind = match l.kind() {
            Kind::Point => LightKind::Point { position, power },
            Kind::Directional => LightKind::Directional { direction, irradiance: i },
            Kind::Spot { inner_cone_angle, outer_cone_angle } => {
                // illum's cone needs 0 < θ < 90° and 0 ≤ θ_inner < θ; the spec allows the limits.
                let max = 89.9f32.to_radians();
                let mut cutoff = outer_cone_angle;
                if !(cutoff > 0.0 && cutoff < max) {
                    let c = cutoff.clamp(1e-3, max);
                    self.warnings.push(format!(
                        "{}: node {nname}: spot outerConeAngle {cutoff} rad is outside illum's 0 < θ < 90°; {c} rad used",
                        self.name
                    ));
                    cutoff = c;
                }
                let inner = if (0.0..cutoff).contains(&inner_cone_angle) { inner_cone_angle } else { 0.999 * cutoff };
                LightKind::Spot {
                    position,
                    direction,
                    cutoff,
                    exponent: 0.0,
                    power,
                    falloff: Falloff::Smooth { inner },
                }
            }
        };
        Light {
            kind,
            color: Vec3::from(l.color()).max(Vec3::ZERO),
            shadows: true,
            range: l.range().filter(|r| *r > 0.0),
        }
    }
}

fn read_contents(
    path: &Path,
    world_from_file: Mat4,
    material_override: Option<u32>,
    materials: &mut Vec<Material>,
    warnings: &mut Vec<String>,
) -> Result<Contents, String> {
    let (doc, buffers) = read_file(path)?;
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let tex = texture_names(&doc);
    if !tex.is_empty() && material_override.is_none() {
        warnings
            .push(format!("{name}: textures are not supported yet, flat factors used instead of {}", tex.join(", ")));
    }
    let mut out = Contents { mesh: Mesh::default(), camera: None, lights: Vec::new(), visits: 0 };
    let mut r = Reader { buffers: &buffers, name: name.clone(), mat_map: Vec::new(), material_override, warnings };
    let scene = doc.default_scene().or_else(|| doc.scenes().next());
    match scene {
        Some(s) => {
            for n in s.nodes() {
                r.node(n, world_from_file, materials, &mut out, 0)?;
            }
        }
        None => {
            // No scene: every root node (a node nobody lists as a child).
            let children: Vec<usize> =
                doc.nodes().flat_map(|n| n.children().map(|c| c.index()).collect::<Vec<_>>()).collect();
            for n in doc.nodes().filter(|n| !children.contains(&n.index())) {
                r.node(n, world_from_file, materials, &mut out, 0)?;
            }
        }
    }
    if out.mesh.triangles.is_empty() {
        warnings.push(format!("{name}: no triangles in the file's scene"));
    }
    Ok(out)
}

/// Loads the triangles of a glTF file for a scene file's `type = "mesh"` object: the default
/// scene's node hierarchy under `opts.world_from_object`. The file's cameras and lights are
/// not used here (a whole-scene import is `illum render model.glb`).
pub fn load(
    path: &Path,
    opts: &obj::MeshOptions,
    materials: &mut Vec<Material>,
    warnings: &mut Vec<String>,
) -> Result<Mesh, String> {
    let mut c = read_contents(path, opts.world_from_object, opts.material_override, materials, warnings)?;
    if !opts.smooth {
        c.mesh.normals.clear();
    }
    Ok(c.mesh)
}

/// A framing camera for a bounding sphere (centre, radius): from +z and a little above, at the
/// distance where the sphere fills the narrower of the two fields of view.
pub fn framing_camera(center: Vec3, radius: f32, aspect: f32) -> Camera {
    let half_v = (AUTO_FOV * 0.5).to_radians();
    let half_h = (half_v.tan() * aspect).atan();
    let half = half_v.min(half_h);
    let dist = radius.max(1e-6) / half.sin();
    let dir = Vec3::new(0.0, 0.25, 1.0).normalize();
    Camera { position: center + dir * dist, look_at: center, up: Vec3::Y, fov_deg: AUTO_FOV }
}

/// `illum render model.glb`: a whole scene from a glTF file, with default render settings,
/// its first camera (or a framing camera) and its lights (or, without any, a directional key
/// light from above the camera's right shoulder, E = 3 W/m², and ambient E_a = 0.3 W/m²).
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let err = |message: String| SceneError { file: file.clone(), line: None, key: String::new(), message };
    let mut materials = Vec::new();
    let mut warnings = Vec::new();
    let c = read_contents(path, Mat4::IDENTITY, None, &mut materials, &mut warnings).map_err(err)?;
    if materials.is_empty() {
        materials.push(Material::default());
    }
    let mut render = RenderSettings::default();
    let (lo, hi) = c
        .mesh
        .positions
        .iter()
        .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let (center, radius) = if lo.x <= hi.x { ((lo + hi) * 0.5, (hi - lo).length() * 0.5) } else { (Vec3::ZERO, 1.0) };
    let camera = match c.camera {
        Some((cam, aspect)) => {
            if let Some(a) = aspect.filter(|a| a.is_finite() && *a > 0.0) {
                render.height = ((render.width as f32 / a).round() as u32).clamp(1, 16384);
            }
            cam
        }
        None => framing_camera(center, radius, render.width as f32 / render.height as f32),
    };
    let mut ambient = Ambient::default();
    let mut lights = c.lights;
    if lights.is_empty() {
        let f = camera.frame(render.width, render.height);
        let towards_light = (f.up * 1.0 + f.right * 0.6 - f.forward * 0.8).normalize();
        lights.push(Light {
            kind: LightKind::Directional { direction: -towards_light, irradiance: 3.0 },
            color: Vec3::ONE,
            shadows: true,
            range: None,
        });
        ambient.irradiance = AmbientIrradiance::Value(0.3);
        warnings.push(format!("{file}: no KHR_lights_punctual lights: a directional key light (E = 3 W/m²) and ambient E_a = 0.3 W/m² are added"));
    }
    let mut objects = Vec::new();
    if !c.mesh.triangles.is_empty() {
        let mut mesh = c.mesh;
        // Saved as a scene file, the model is a mesh object that reloads the same file.
        mesh.source = Some(super::MeshSource {
            file: path.display().to_string(),
            smooth: true,
            translate: Vec3::ZERO,
            rotate: Vec3::ZERO,
            scale: Vec3::ONE,
            material: None,
        });
        objects.push(Object { shape: Shape::Mesh(std::sync::Arc::new(mesh)), material: 0, flip: false });
    }
    // Every material comes from the file (none is a scene file's [[material]]).
    Ok(Scene {
        render,
        camera,
        ambient,
        materials,
        declared_materials: 0,
        objects,
        lights,
        source: Some(path.to_path_buf()),
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Standard base64 (RFC 4648) with padding, for data: URIs written by the tests.
    fn base64(bytes: &[u8]) -> String {
        const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut s = String::new();
        for c in bytes.chunks(3) {
            let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
            for k in 0..4 {
                if k <= c.len() {
                    s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
                } else {
                    s.push('=');
                }
            }
        }
        s
    }

    /// One triangle (0,0,0), (1,0,0), (0,1,0) with normals +z and u16 indices: 80 bytes.
    fn triangle_buffer() -> Vec<u8> {
        let mut b = Vec::new();
        for v in [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
        {
            for x in v {
                b.extend(x.to_le_bytes());
            }
        }
        for i in [0u16, 1, 2, 0] {
            b.extend(i.to_le_bytes()); // the 4th index pads the buffer to 4 bytes
        }
        b
    }

    fn gltf_json(uri: Option<&str>, nodes: &str, scene_nodes: &str, extra: &str) -> String {
        let uri = uri.map(|u| format!(", \"uri\": \"{u}\"")).unwrap_or_default();
        let extra = if extra.contains("\"materials\"") {
            extra.to_string()
        } else {
            format!("{extra},\n  \"materials\": [{{\"name\": \"grey\"}}]")
        };
        format!(
            r#"{{
  "asset": {{"version": "2.0"}},
  "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_specular"],
  "scene": 0,
  "scenes": [{{"nodes": {scene_nodes}}}],
  "nodes": {nodes},
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1}}, "indices": 2, "material": 0}}]}}],
  "buffers": [{{"byteLength": 80{uri}}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 36, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 72, "byteLength": 6}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"}},
    {{"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}}
  ]{extra}
}}"#
        )
    }

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("illum-gltf-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A .glb: 12-byte header, JSON chunk (space-padded), BIN chunk (zero-padded).
    fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
        let mut j = json.as_bytes().to_vec();
        while !j.len().is_multiple_of(4) {
            j.push(b' ');
        }
        let mut b = bin.to_vec();
        while !b.len().is_multiple_of(4) {
            b.push(0);
        }
        let total = 12 + 8 + j.len() + 8 + b.len();
        let mut out = Vec::new();
        out.extend(b"glTF");
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        out.extend((j.len() as u32).to_le_bytes());
        out.extend(b"JSON");
        out.extend(j);
        out.extend((b.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(b);
        out
    }

    const MATERIALS: &str = r#",
  "materials": [
    {"name": "plastic", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.2, 0.1, 1], "metallicFactor": 0, "roughnessFactor": 0.5}},
    {"name": "gold", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.8, 0.3, 1], "metallicFactor": 1, "roughnessFactor": 0.5}},
    {"name": "coated", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0, "roughnessFactor": 1,
      "baseColorTexture": {"index": 0}},
     "extensions": {"KHR_materials_specular": {"specularFactor": 0.5, "specularColorFactor": [1, 0.5, 0.5]}}}
  ],
  "textures": [{"source": 0}],
  "images": [{"uri": "albedo.png"}]"#;

    #[test]
    fn node_hierarchy_transforms_the_mesh() {
        // Parent: translate (1, 0, 0), scale 2. Child: 90° about +y (quaternion [0, sin 45°, 0, cos 45°]).
        // (1, 0, 0) → R: (0, 0, −1) → S: (0, 0, −2) → T: (1, 0, −2); (0, 1, 0) → (1, 2, 0).
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let nodes = format!(
            r#"[{{"translation": [1, 0, 0], "scale": [2, 2, 2], "children": [1]}}, {{"rotation": [0, {s}, 0, {s}], "mesh": 0}}]"#
        );
        let d = tmp("hier");
        let p = d.join("tri.gltf");
        let uri = format!("data:application/octet-stream;base64,{}", base64(&triangle_buffer()));
        std::fs::write(&p, gltf_json(Some(&uri), &nodes, "[0]", MATERIALS)).unwrap();
        let scene = load_scene(&p).unwrap();
        let Shape::Mesh(m) = &scene.objects[0].shape else { panic!() };
        // f32 rotations: 1e-5.
        for (got, want) in
            m.positions.iter().zip([Vec3::new(1.0, 0.0, 0.0), Vec3::new(1.0, 0.0, -2.0), Vec3::new(1.0, 2.0, 0.0)])
        {
            assert!((*got - want).length() < 1e-5, "{got} vs {want}");
        }
        // The normal +z turns with the rotation to +x (scale and translation do not turn it).
        assert!((m.normals[0] - Vec3::X).length() < 1e-5, "{}", m.normals[0]);
        // Textures: one warning that names the image.
        let tex: Vec<_> = scene.warnings.iter().filter(|w| w.contains("textures are not supported")).collect();
        assert_eq!(tex.len(), 1);
        assert!(tex[0].contains("albedo.png"), "{}", tex[0]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn materials_map_metallic_roughness_to_blinn_phong() {
        let d = tmp("mat");
        let p = d.join("m.glb");
        std::fs::write(&p, glb(&gltf_json(None, r#"[{"mesh": 0}]"#, "[0]", MATERIALS), &triangle_buffer())).unwrap();
        let (doc, _) = read_file(&p).unwrap();
        let mats: Vec<Material> = doc.materials().map(|m| convert_material(&m, "m.glb")).collect();
        // roughness 0.5 → α = 0.25 → n = 2/0.0625 − 2 = 30.
        assert_eq!(mats[0].model, Model::BlinnPhong);
        assert!((mats[0].shininess - 30.0).abs() < 1e-4);
        assert_eq!(mats[0].diffuse, Vec3::new(0.5, 0.2, 0.1));
        assert!((mats[0].specular - Vec3::splat(0.04)).length() < 1e-6);
        // A metal: no diffuse, specular = baseColor.
        assert_eq!(mats[1].diffuse, Vec3::ZERO);
        assert!((mats[1].specular - Vec3::new(1.0, 0.8, 0.3)).length() < 1e-6);
        // KHR_materials_specular: 0.04·[1, 0.5, 0.5]·0.5; roughness 1 → n = 0.
        assert!((mats[2].specular - Vec3::new(0.02, 0.01, 0.01)).length() < 1e-6, "{}", mats[2].specular);
        assert_eq!(mats[2].shininess, 0.0);
        assert_eq!(shininess_from_roughness(0.0), MAX_SHININESS);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn the_first_camera_is_used_with_its_fov_and_aspect() {
        let nodes = r#"[{"mesh": 0}, {"translation": [0, 1, 5], "camera": 0}]"#;
        let extra = r#",
  "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 2.0, "znear": 0.1}}]"#;
        let d = tmp("cam");
        let p = d.join("c.glb");
        std::fs::write(&p, glb(&gltf_json(None, nodes, "[0, 1]", extra), &triangle_buffer())).unwrap();
        let s = load_scene(&p).unwrap();
        assert!((s.camera.position - Vec3::new(0.0, 1.0, 5.0)).length() < 1e-6);
        assert!((s.camera.look_at - Vec3::new(0.0, 1.0, 4.0)).length() < 1e-6);
        assert!((s.camera.fov_deg - 0.8f32.to_degrees()).abs() < 1e-4);
        assert_eq!((s.render.width, s.render.height), (960, 480));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn without_a_camera_the_bounding_sphere_is_framed() {
        let d = tmp("auto");
        let p = d.join("a.glb");
        std::fs::write(&p, glb(&gltf_json(None, r#"[{"mesh": 0}]"#, "[0]", ""), &triangle_buffer())).unwrap();
        let s = load_scene(&p).unwrap();
        // Bounds [0,1]×[0,1]×[0,0]: centre (0.5, 0.5, 0), radius √2/2.
        let c = Vec3::new(0.5, 0.5, 0.0);
        assert!((s.camera.look_at - c).length() < 1e-6);
        // The sphere fills the vertical field of view (the narrower at 960×540): r/d = sin(fov/2).
        let dist = (s.camera.position - c).length();
        let r = std::f32::consts::FRAC_1_SQRT_2;
        assert!((r / dist - (AUTO_FOV / 2.0).to_radians().sin()).abs() < 1e-5);
        // No lights in the file: the default key light is added, with a warning.
        assert_eq!(s.lights.len(), 1);
        assert!(s.warnings.iter().any(|w| w.contains("no KHR_lights_punctual")));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn punctual_lights_map_candela_to_watts_and_cones_to_smooth_falloff() {
        // A node rotated −90° about x turns −z into −y (pointing down).
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let nodes = format!(
            r#"[{{"mesh": 0}},
  {{"translation": [0, 3, 0], "extensions": {{"KHR_lights_punctual": {{"light": 0}}}}}},
  {{"translation": [0, 4, 0], "rotation": [{ns}, 0, 0, {s}], "extensions": {{"KHR_lights_punctual": {{"light": 1}}}}}},
  {{"rotation": [{ns}, 0, 0, {s}], "extensions": {{"KHR_lights_punctual": {{"light": 2}}}}}}]"#,
            ns = -s
        );
        let extra = r#",
  "extensions": {"KHR_lights_punctual": {"lights": [
    {"type": "point", "intensity": 10, "color": [1, 0.5, 0.25], "range": 10},
    {"type": "spot", "intensity": 2, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}},
    {"type": "directional", "intensity": 3}
  ]}}"#;
        let d = tmp("lights");
        let p = d.join("l.glb");
        std::fs::write(&p, glb(&gltf_json(None, &nodes, "[0, 1, 2, 3]", extra), &triangle_buffer())).unwrap();
        let sc = load_scene(&p).unwrap();
        assert_eq!(sc.lights.len(), 3);
        let pi4 = 4.0 * std::f32::consts::PI;
        // Point: Φ = 4π·10 W; colour kept; the range window at d = 5 of r = 10 is 1 − 0.5⁴.
        let l0 = &sc.lights[0];
        match l0.kind {
            LightKind::Point { position, power } => {
                assert!((power - pi4 * 10.0).abs() < 1e-4);
                assert_eq!(position, Vec3::new(0.0, 3.0, 0.0));
            }
            ref k => panic!("{k:?}"),
        }
        assert_eq!(l0.color, Vec3::new(1.0, 0.5, 0.25));
        let e = l0.sample(Vec3::new(0.0, -2.0, 0.0)).unwrap().e;
        let want = pi4 * 10.0 / (pi4 * 25.0) * (1.0 - 0.0625);
        assert!((e - want).abs() / want < 1e-5, "{e} vs {want}");
        assert!(l0.sample(Vec3::new(0.0, -8.0, 0.0)).is_none_or(|s| s.e == 0.0));
        // Spot: Φ = 4π·2, cutoff = outer cone, smooth falloff from the inner cone, axis −y.
        match sc.lights[1].kind {
            LightKind::Spot { direction, cutoff, power, falloff: Falloff::Smooth { inner }, .. } => {
                assert!((power - pi4 * 2.0).abs() < 1e-4);
                assert!((cutoff - 0.5).abs() < 1e-6 && (inner - 0.2).abs() < 1e-6);
                assert!((direction + Vec3::Y).length() < 1e-5, "{direction}");
            }
            ref k => panic!("{k:?}"),
        }
        // Directional: lux → W/m², travelling down −y.
        match sc.lights[2].kind {
            LightKind::Directional { direction, irradiance } => {
                assert_eq!(irradiance, 3.0);
                assert!((direction + Vec3::Y).length() < 1e-5);
            }
            ref k => panic!("{k:?}"),
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// scenes/boxes.glb (the example of docs/gltf.md): a floor and two boxes under a rotated
    /// parent, sharing one vertex accessor, a camera, a spot and a point light.
    #[test]
    fn the_example_glb_loads_with_its_camera_lights_and_materials() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/boxes.glb");
        let s = load_scene(&p).unwrap();
        assert_eq!(s.triangle_count(), 2 * 12 + 2);
        assert_eq!(s.materials.len(), 3);
        assert_eq!(s.lights.iter().map(|l| l.type_name()).collect::<Vec<_>>(), ["spot", "point"]);
        assert!((s.camera.fov_deg - 0.7f32.to_degrees()).abs() < 1e-4);
        assert_eq!((s.render.width, s.render.height), (960, 640));
        // Only used vertices are kept: the bounds are the floor's 8 × 8 and the boxes' height.
        let (lo, hi) = s.finite_bounds().unwrap();
        assert!(
            (lo - Vec3::new(-4.0, 0.0, -4.0)).length() < 1e-5 && (hi.x - 4.0).abs() < 1e-5 && hi.y < 1.5,
            "{lo} {hi}"
        );
    }

    #[test]
    fn a_broken_file_is_an_error_not_a_panic() {
        let d = tmp("bad");
        let p = d.join("bad.glb");
        std::fs::write(&p, b"glTF\x02\0\0\0garbage").unwrap();
        assert!(load_scene(&p).is_err());
        let p2 = d.join("bad.gltf");
        std::fs::write(
            &p2,
            "{\"asset\": {\"version\": \"2.0\"}, \"buffers\": [{\"byteLength\": 8, \"uri\": \"missing.bin\"}]}",
        )
        .unwrap();
        let e = load_scene(&p2).unwrap_err().to_string();
        assert!(e.contains("bad.gltf"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// Found by fuzzing (fuzz/artifacts/gltf): a GLB header length below 12 underflowed in gltf.
    #[test]
    fn glb_with_a_short_header_length_is_an_error() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz-glb-short-length.glb");
        let err = load_scene(&p).unwrap_err().to_string();
        assert!(err.contains("GLB header declares"), "{err}");
    }

    /// Found by fuzzing (fuzz/artifacts/gltf): an attribute naming a missing accessor panicked
    /// inside the gltf crate's validation.
    #[test]
    fn primitive_with_a_missing_accessor_is_an_error() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz-gltf-missing-accessor.glb");
        let err = load_scene(&p).unwrap_err().to_string();
        assert!(err.contains("refers to accessor"), "{err}");
    }

    /// Found by fuzzing (fuzz/artifacts/gltf): accessors of the wrong type or stride panicked in
    /// the gltf crate's readers.
    #[test]
    fn accessors_of_the_wrong_type_are_an_error() {
        for f in ["fuzz-gltf-index-type.glb", "fuzz-gltf-stride.glb", "fuzz-gltf-node-cycle.glb"] {
            let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(f);
            assert!(load_scene(&p).is_err(), "{f}");
        }
    }
}
