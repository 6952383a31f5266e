//! The `raster` engine: a headless wgpu rasteriser of the scene (raster.wgsl beside this file).
//!
//! Spheres, planes and quads are ray-cast impostors: proxy geometry covers their pixels and the
//! fragment shader intersects the camera ray with the exact primitive, writes its depth and
//! shades its exact normal. Meshes are triangles whose vertex normals are interpolated
//! perspective-correctly, i.e. with the barycentrics of the camera ray's hit — the normal the
//! CPU engine interpolates. The projection `clip_from_world` maps every world point to the pixel
//! position `CameraFrame::project` gives, and each fragment's ray is `CameraFrame::direction`
//! at its pixel centre, so with `samples = 1` both engines shade the same points.
//!
//! The target is HDR (`HDR_FORMAT`, f32 linear radiance W/(m²·sr)). With `samples` = 4 the
//! analytic primitives' coverage is ray-cast at each standard sample location and shaded once
//! per pixel (other counts: shaded per sample); `resolve.wgsl` averages the samples.
//! Depth is reverse Z with an infinite far plane (depth = near/z_view), which keeps f32 depth
//! precise at any distance and lets infinite planes reach the horizon.

use std::time::Instant;

use glam::{Mat4, Vec3, Vec4};
use illum_core::camera::CameraFrame;
use illum_core::image::Image;
use illum_core::scene::{Scene, Shape};
use wgpu::util::DeviceExt;

use crate::context::{Gpu, GpuError};
use crate::shading::{convention_id, GpuLight, GpuMaterial};

mod mirror;

pub const RASTER_WGSL: &str = include_str!("raster.wgsl");
pub const SCENE_WGSL: &str = include_str!("scene.wgsl");
pub const RESOLVE_WGSL: &str = include_str!("resolve.wgsl");

/// The offscreen colour target: linear radiance in f32 (no quantisation before tone mapping).
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Vertices per analytic primitive instance: the 12 triangles of a sphere's bounding cube.
pub(crate) const PROXY_VERTICES: u32 = 36;

crate::gpu_consts! { wgsl_consts;
    PRIM_SPHERE: u32 = 0;
    PRIM_PLANE: u32 = 1;
    PRIM_QUAD: u32 = 2;
    /// GpuFrame.flags: which terms of the first hit are drawn (the viewer's toggles and the
    /// layers; all set for renders)
    FLAG_AMBIENT: u32 = 1;
    FLAG_DIFFUSE: u32 = 2;
    FLAG_SPECULAR: u32 = 4;
    FLAG_SHADOWS: u32 = 8;
    /// set where the scene asks for ambient occlusion (SSAO passes run, A(x) is read)
    FLAG_SSAO: u32 = 16;
    /// the frame of a planar mirror's reflected camera (A = 1, mirrors by ray casting)
    FLAG_REFLECTED: u32 = 32;
    /// GpuPrimitive.reflection of a primitive without a reflection pass
    NO_REFLECTION: u32 = 0xffffffff;
    /// emitted radiance seen directly, and the background where the camera ray misses
    FLAG_EMISSION: u32 = 64;
    /// everything seen in mirrors (mirror reflectance × the reflected radiance, every term)
    FLAG_MIRROR: u32 = 128;
    /// the additive terms: emission, ambient, diffuse, specular, mirror
    FLAGS_TERMS: u32 = 199;
    /// every term and shadows (SSAO is added where the scene has it)
    FLAGS_ALL: u32 = 207;
    /// GpuFrame.flags bits 8–10: an auxiliary layer of the first hit instead of radiance
    /// (1 albedo, 2 normal, 3 depth, 4 shadow, 5 ao; 0: radiance)
    AUX_SHIFT: u32 = 8;
    AUX_MASK: u32 = 1792;
    AUX_ALBEDO: u32 = 1;
    AUX_NORMAL: u32 = 2;
    AUX_DEPTH: u32 = 3;
    AUX_SHADOW: u32 = 4;
    AUX_AO: u32 = 5;
}

crate::gpu_struct! {
    /// Per-frame constants: the camera, the ambient light, counts.
    pub struct GpuFrame {
        /// clip_from_world: reverse-Z, infinite far plane, pixel centres as camera.rs
        pub clip_from_world: [[f32; 4]; 4],
        /// A reflected camera's clip plane (n, w): only points with n·p + w > 0 are seen;
        /// zero for the camera itself
        pub clip: [f32; 4],
        /// eye position (scene units)
        pub origin: [f32; 3],
        /// tan(fov/2)
        pub tan_half: f32,
        pub forward: [f32; 3],
        /// image width, pixels
        pub width: f32,
        pub right: [f32; 3],
        /// image height, pixels
        pub height: f32,
        pub up: [f32; 3],
        /// near-plane distance (scene units)
        pub near: f32,
        /// E_a per RGB channel, W/m²
        pub e_a: [f32; 3],
        /// CONV_*
        pub convention: u32,
        /// C_a, colour of the ambient light
        pub c_a: [f32; 3],
        pub n_lights: u32,
        /// radiance of rays that hit nothing, W/(m²·sr)
        pub background: [f32; 3],
        pub n_prims: u32,
        /// mirror recursion depth
        pub max_depth: u32,
        /// a length that sizes the scene (World::scale), for ray-origin offsets
        pub scale: f32,
        /// FLAG_*
        pub flags: u32,
        pub _pad0: u32,
    }
}

crate::gpu_struct! {
    /// An analytic primitive. Sphere: a = centre, b.x = radius. Plane: a = point, b = unit
    /// normal. Quad: a = corner, b = edge1, c = edge2 (front face b × c).
    pub struct GpuPrimitive {
        pub a: [f32; 3],
        /// PRIM_*
        pub kind: u32,
        pub b: [f32; 3],
        /// index into the materials
        pub material: u32,
        pub c: [f32; 3],
        /// +1, or −1 where the object's normal is flipped
        pub sign: f32,
        /// layer of its reflected-camera image (a planar mirror), or NO_REFLECTION
        pub reflection: u32,
        pub _pad0: u32,
        pub _pad1: u32,
        pub _pad2: u32,
    }
}

crate::gpu_struct! {
    /// A mesh vertex, one per triangle corner (materials and flips are per triangle).
    pub struct GpuVertex {
        /// world space
        pub position: [f32; 3],
        pub material: u32,
        /// vertex shading normal (world space), zero for flat shading
        pub normal: [f32; 3],
        pub _pad0: f32,
        /// the triangle's unit geometric normal (winding, times the flip sign)
        pub ng: [f32; 3],
        pub _pad1: f32,
    }
}

/// clip_from_world for the CPU camera: x_ndc = u/(tan_half·W/H), y_ndc = v/tan_half with
/// (u, v) = (x_view, y_view)/z_view, and depth = near/z_view (reverse Z, infinite far plane).
/// wgpu maps x_ndc ∈ [−1, 1] to x ∈ [0, W] and y_ndc = 1 to the top row, so a point projects
/// to exactly `CameraFrame::project`'s pixel position.
pub fn clip_from_world(f: &CameraFrame, near: f32) -> Mat4 {
    let sx = 1.0 / (f.tan_half * f.width as f32 / f.height as f32);
    let sy = 1.0 / f.tan_half;
    let o = f.origin;
    let rows = [
        (f.right * sx).extend(-f.right.dot(o) * sx),
        (f.up * sy).extend(-f.up.dot(o) * sy),
        Vec4::new(0.0, 0.0, 0.0, near),
        f.forward.extend(-f.forward.dot(o)),
    ];
    Mat4::from_cols(rows[0], rows[1], rows[2], rows[3]).transpose()
}

/// What the forward pipelines are specialised to: raster.wgsl's override constants. A scene
/// without shadowed lights, SSAO or mirrors gets pipelines without that code (software
/// rasterisers pay for untaken branches), and the convention is fixed per pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Specialisation {
    pub shadows: bool,
    pub ssao: bool,
    pub mirrors: bool,
    pub convention: u32,
    /// The auxiliary layers' code (`GpuFrame.flags` aux bits): only in [`Raster::for_layers`].
    pub aux: bool,
}

impl Specialisation {
    pub fn of(scene: &Scene, data: &SceneData) -> Specialisation {
        Specialisation {
            shadows: data.lights.iter().any(|l| l.shadows != 0 && l.shadow_count > 0),
            ssao: data.ssao.is_some(),
            mirrors: scene.render.max_depth > 0 && scene.materials.iter().any(|m| m.mirror != Vec3::ZERO),
            convention: convention_id(scene.render.convention),
            aux: false,
        }
    }

    fn constants(&self) -> [(&'static str, f64); 5] {
        let b = |x: bool| if x { 1.0 } else { 0.0 };
        [
            ("SHADOWS_ON", b(self.shadows)),
            ("SSAO_ON", b(self.ssao)),
            ("MIRRORS_ON", b(self.mirrors)),
            ("CONVENTION", self.convention as f64),
            ("AUX_ON", b(self.aux)),
        ]
    }
}

/// The scene's data in GPU layout.
pub struct SceneData {
    pub frame: GpuFrame,
    pub materials: Vec<GpuMaterial>,
    pub lights: Vec<GpuLight>,
    pub prims: Vec<GpuPrimitive>,
    pub vertices: Vec<GpuVertex>,
    pub shadow_views: Vec<crate::shadow::GpuShadowView>,
    pub ssao: Option<crate::ssao::GpuSsao>,
    /// The planar mirrors that get a reflected-camera pass: (point, unit normal) of each
    /// one's plane, in the order of their `GpuPrimitive.reflection` layers.
    pub mirrors: Vec<(Vec3, Vec3)>,
}

/// At most this many planar mirrors get a reflected-camera pass (the others, and mirror
/// spheres, reflect by ray casting the analytic primitives).
pub const MAX_REFLECTIONS: usize = 4;

/// The reflection of the camera frame `f` in the plane (q, n): the frame that sees through
/// the mirror what the mirror shows, ray for ray (its ray through a pixel is the reflection
/// of the camera's), with the clip plane that keeps only what lies on the camera's side.
pub fn reflected_frame(main: &GpuFrame, q: Vec3, n: Vec3) -> Option<GpuFrame> {
    let v3 = |a: [f32; 3]| Vec3::from(a);
    let o = v3(main.origin);
    let side = (o - q).dot(n);
    let tiny = 1e-6 * (1.0 + o.abs().max_element() + q.abs().max_element());
    if side.is_nan() || side.abs() <= tiny {
        return None; // the eye on the mirror's plane sees it edge-on
    }
    let nc = if side > 0.0 { n } else { -n };
    let mv = |v: Vec3| v - 2.0 * v.dot(n) * n;
    let f = CameraFrame {
        origin: o - 2.0 * side * n,
        forward: mv(v3(main.forward)),
        right: mv(v3(main.right)),
        up: mv(v3(main.up)),
        tan_half: main.tan_half,
        width: main.width as u32,
        height: main.height as u32,
    };
    let mut r = *main;
    r.clip_from_world = clip_from_world(&f, main.near).to_cols_array_2d();
    r.clip = [nc.x, nc.y, nc.z, -nc.dot(q)];
    r.origin = f.origin.into();
    r.forward = f.forward.into();
    r.right = f.right.into();
    r.up = f.up.into();
    r.max_depth = main.max_depth.saturating_sub(1);
    // The whole reflected image is the mirror term: every term of what it shows.
    r.flags |= FLAG_REFLECTED | FLAGS_TERMS;
    r.flags &= !FLAG_SSAO;
    Some(r)
}

/// The near-plane distance: 1e-5 of the scene's size (reverse-Z f32 depth keeps ~2^-23
/// relative precision everywhere, so a tiny near plane costs nothing).
fn near_plane(scene: &Scene) -> f32 {
    near_from(scene.finite_bounds(), scene.camera.position)
}

fn near_from(bounds: Option<(Vec3, Vec3)>, eye: Vec3) -> f32 {
    let mut size = 1.0f32;
    if let Some((lo, hi)) = bounds {
        size = (hi - lo).length() + (eye - 0.5 * (lo + hi)).length();
    }
    if size.is_finite() && size > 0.0 {
        1e-5 * size
    } else {
        1e-5
    }
}

/// Emissive objects as point lights of the same flux (docs/gpu.md): soft shadows from area
/// lights are a later step. A one-sided Lambertian emitter of radiance L_e and area A emits
/// Φ = π·L_e·A (W, per channel). A quad becomes a point at its centre, just in front of it,
/// with shadows: the quad itself then blocks the back half-space, so the point carries 2Φ to
/// put Φ into the front one. Spheres and meshes become a point at the (area-weighted)
/// centroid with Φ, without shadows (their own surface would enclose it).
pub fn area_lights(scene: &Scene) -> Vec<GpuLight> {
    use std::f32::consts::PI;
    let mut out = Vec::new();
    let mut push = |position: Vec3, flux: Vec3, shadows: bool| {
        let p = flux.max_element();
        if p > 0.0 {
            out.push(GpuLight {
                position: position.into(),
                kind: crate::shading::LIGHT_POINT,
                power: p,
                color: (flux / p).into(),
                shadows: shadows as u32,
                ..Default::default()
            });
        }
    };
    for o in &scene.objects {
        let sign = if o.flip { -1.0 } else { 1.0 };
        match &o.shape {
            Shape::Quad { corner, edge1, edge2 } => {
                let e = scene.materials[o.material as usize].emission;
                let n = edge1.cross(*edge2);
                let area = n.length();
                if e.max_element() > 0.0 && area > 0.0 {
                    let size = edge1.length().max(edge2.length());
                    let centre = *corner + 0.5 * (*edge1 + *edge2) + n / area * sign * (1e-3 * size);
                    push(centre, 2.0 * PI * e * area, true);
                }
            }
            Shape::Sphere { center, radius } => {
                let e = scene.materials[o.material as usize].emission;
                push(*center, PI * e * 4.0 * PI * radius * radius, false);
            }
            Shape::Mesh(m) => {
                let (mut flux, mut centroid, mut weight) = (Vec3::ZERO, Vec3::ZERO, 0.0f32);
                for i in 0..m.triangles.len() {
                    let e = scene.materials[m.materials[i] as usize].emission;
                    if e.max_element() > 0.0 {
                        let v = m.triangle(i);
                        let a = illum_core::ambient::triangle_area(v);
                        flux += PI * e * a;
                        centroid += (v[0] + v[1] + v[2]) / 3.0 * (a * e.max_element());
                        weight += a * e.max_element();
                    }
                }
                if weight > 0.0 {
                    push(centroid / weight, flux, false);
                }
            }
            Shape::Plane { .. } => {} // infinite area: no finite flux to place
        }
    }
    out
}

/// World::scale of the CPU engine: the larger of the bounds' radius and the camera's distance
/// from their centre (1 without finite geometry).
fn world_scale(scene: &Scene) -> f32 {
    scale_from(scene.finite_bounds(), scene.camera.position)
}

fn scale_from(bounds: Option<(Vec3, Vec3)>, eye: Vec3) -> f32 {
    let mut scale = 1.0f32;
    if let Some((lo, hi)) = bounds {
        let c = 0.5 * (lo + hi);
        scale = (0.5 * (hi - lo).length()).max((eye - c).length());
    }
    if scale.is_finite() && scale > 0.0 {
        scale
    } else {
        1.0
    }
}

impl SceneData {
    /// The scene's data, directional lights with shadow cascades fitted to its camera.
    pub fn new(scene: &Scene) -> SceneData {
        SceneData::build(scene, true)
    }

    /// `cascaded = false`: one shadow box per directional light, independent of the camera.
    pub fn build(scene: &Scene, cascaded: bool) -> SceneData {
        let (w, h) = (scene.render.width, scene.render.height);
        let f = scene.camera.frame(w, h);
        let near = near_plane(scene);
        let e_a = illum_core::ambient::irradiance(scene);
        let materials: Vec<GpuMaterial> = scene.materials.iter().map(GpuMaterial::from).collect();
        let mut lights: Vec<GpuLight> = scene.lights.iter().map(GpuLight::from).collect();
        lights.extend(area_lights(scene));
        let shadow_views = crate::shadow::shadow_views(scene, &mut lights, cascaded);
        let ssao = crate::ssao::params(scene, world_scale(scene));
        let mut prims = Vec::new();
        let mut vertices = Vec::new();
        for o in &scene.objects {
            let sign = if o.flip { -1.0 } else { 1.0 };
            let mut p = GpuPrimitive { material: o.material, sign, reflection: NO_REFLECTION, ..Default::default() };
            match &o.shape {
                Shape::Sphere { center, radius } => {
                    p.kind = PRIM_SPHERE;
                    p.a = (*center).into();
                    p.b = [*radius, 0.0, 0.0];
                    prims.push(p);
                }
                Shape::Plane { point, normal } => {
                    p.kind = PRIM_PLANE;
                    p.a = (*point).into();
                    p.b = (*normal).into();
                    prims.push(p);
                }
                Shape::Quad { corner, edge1, edge2 } => {
                    p.kind = PRIM_QUAD;
                    p.a = (*corner).into();
                    p.b = (*edge1).into();
                    p.c = (*edge2).into();
                    prims.push(p);
                }
                Shape::Mesh(m) => {
                    for (i, t) in m.triangles.iter().enumerate() {
                        let v = m.triangle(i);
                        let ng = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero() * sign;
                        for (k, &idx) in t.iter().enumerate() {
                            let normal = if m.normals.is_empty() { Vec3::ZERO } else { m.normals[idx as usize] };
                            vertices.push(GpuVertex {
                                position: v[k].into(),
                                material: m.materials[i],
                                normal: normal.into(),
                                ng: ng.into(),
                                ..Default::default()
                            });
                        }
                    }
                }
            }
        }
        let frame = GpuFrame {
            clip_from_world: clip_from_world(&f, near).to_cols_array_2d(),
            clip: [0.0; 4],
            origin: f.origin.into(),
            tan_half: f.tan_half,
            forward: f.forward.into(),
            width: w as f32,
            right: f.right.into(),
            height: h as f32,
            up: f.up.into(),
            near,
            e_a: e_a.into(),
            convention: convention_id(scene.render.convention),
            c_a: scene.ambient.color.into(),
            n_lights: lights.len() as u32,
            background: scene.render.background.into(),
            n_prims: prims.len() as u32,
            max_depth: scene.render.max_depth,
            scale: world_scale(scene),
            flags: FLAGS_ALL | if ssao.is_some() { FLAG_SSAO } else { 0 },
            _pad0: 0,
        };
        // Planar mirrors (mirror-reflecting quads and planes) get reflected-camera passes.
        let mut mirrors = Vec::new();
        if scene.render.max_depth > 0 {
            for p in prims.iter_mut() {
                let m = &scene.materials[p.material as usize];
                if p.kind == PRIM_SPHERE || m.mirror == Vec3::ZERO || mirrors.len() >= MAX_REFLECTIONS {
                    continue;
                }
                let (q, n) = if p.kind == PRIM_PLANE {
                    (Vec3::from(p.a), Vec3::from(p.b).normalize_or_zero())
                } else {
                    (Vec3::from(p.a), Vec3::from(p.b).cross(Vec3::from(p.c)).normalize_or_zero())
                };
                if n != Vec3::ZERO && reflected_frame(&frame, q, n).is_some() {
                    p.reflection = mirrors.len() as u32;
                    mirrors.push((q, n));
                }
            }
        }
        SceneData { frame, materials, lights, prims, vertices, shadow_views, ssao, mirrors }
    }
}

/// A storage buffer of `items`, never empty (wgpu rejects zero-sized bindings).
pub(crate) fn storage<T: bytemuck::Pod + Default>(device: &wgpu::Device, label: &str, items: &[T]) -> wgpu::Buffer {
    let one = [T::default()];
    let data: &[T] = if items.is_empty() { &one } else { items };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytemuck::cast_slice(data),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
    })
}

/// The WGSL text of the forward pass: prelude, shading twins, scene, shadow lookup, raster.
pub fn raster_source() -> String {
    [
        crate::layout::prelude().as_str(),
        crate::shading::SHADING_WGSL,
        SCENE_WGSL,
        crate::shadow::LOOKUP_WGSL,
        crate::ssao::LOOKUP_WGSL,
        RASTER_WGSL,
    ]
    .join("\n")
}

/// The WGSL text of the shadow pass: prelude, shading twins, scene, shadow pass.
pub fn shadow_source() -> String {
    [crate::layout::prelude().as_str(), crate::shading::SHADING_WGSL, SCENE_WGSL, crate::shadow::SHADOW_WGSL].join("\n")
}

/// Compiles `prelude + shading.wgsl + source` into a module.
pub fn shader_module(device: &wgpu::Device, label: &str, source: &str) -> wgpu::ShaderModule {
    let text = format!("{}\n{}\n{}", crate::layout::prelude(), crate::shading::SHADING_WGSL, source);
    module_from(device, label, text)
}

pub(crate) fn module_from(device: &wgpu::Device, label: &str, text: String) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(text.into()),
    })
}

/// The mesh vertex attributes, at the Rust struct's offsets (it has padding, so
/// `vertex_attr_array!`'s tight packing would be wrong).
pub(crate) fn mesh_attributes() -> [wgpu::VertexAttribute; 4] {
    let attr = |shader_location, format, offset: usize| wgpu::VertexAttribute {
        format,
        offset: offset as u64,
        shader_location,
    };
    [
        attr(0, wgpu::VertexFormat::Float32x3, std::mem::offset_of!(GpuVertex, position)),
        attr(1, wgpu::VertexFormat::Uint32, std::mem::offset_of!(GpuVertex, material)),
        attr(2, wgpu::VertexFormat::Float32x3, std::mem::offset_of!(GpuVertex, normal)),
        attr(3, wgpu::VertexFormat::Float32x3, std::mem::offset_of!(GpuVertex, ng)),
    ]
}

/// A scene uploaded to the GPU with its pipelines, ready to draw frames.
pub struct Raster<'g> {
    gpu: &'g Gpu,
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    background: Vec3,
    bind_group: wgpu::BindGroup,
    frame_buf: wgpu::Buffer,
    materials_buf: wgpu::Buffer,
    lights_buf: wgpu::Buffer,
    n_lights: usize,
    ssao_params: Option<crate::ssao::GpuSsao>,
    spec: Specialisation,
    /// The scene's finite bounds (near plane and offsets follow the camera).
    bounds: Option<(Vec3, Vec3)>,
    /// Directional lights have cascades fitted to the camera: redrawn when it moves.
    cascaded: bool,
    /// The GPU lights (for the cascades of a moved camera).
    shadow_lights: Vec<GpuLight>,
    /// The shadow maps depend on the lights and the geometry, not on the camera: they are
    /// drawn again only after a change (`update_scene`, `invalidate_shadows`).
    shadows_dirty: std::cell::Cell<bool>,
    pub frame: GpuFrame,
    shadows: crate::shadow::ShadowPass,
    ssao: crate::ssao::SsaoPass,
    proxy_pipeline: wgpu::RenderPipeline,
    mesh_pipeline: wgpu::RenderPipeline,
    reflections: mirror::Reflections,
    /// Single-sample pipelines for the reflection passes (None: the main ones are).
    refl_pipelines: Option<(wgpu::RenderPipeline, wgpu::RenderPipeline)>,
    resolve: Option<(wgpu::RenderPipeline, wgpu::BindGroup)>,
    vertex_buffer: Option<(wgpu::Buffer, u32)>,
    n_prims: u32,
    ms_color: wgpu::TextureView,
    depth: wgpu::TextureView,
    resolved: wgpu::Texture,
}

impl<'g> Raster<'g> {
    /// The raster engine for `scene` (directional lights with cascaded shadow maps).
    pub fn new(gpu: &'g Gpu, scene: &Scene) -> Result<Raster<'g>, GpuError> {
        Raster::with_cascades(gpu, scene, true)
    }

    /// `cascaded = false`: one shadow box per directional light, so that the shadow maps need
    /// not be drawn again when the camera moves (the viewer's interactive view).
    pub fn with_cascades(gpu: &'g Gpu, scene: &Scene, cascaded: bool) -> Result<Raster<'g>, GpuError> {
        Raster::build_with(gpu, scene, cascaded, false)
    }

    /// The engine for [`Raster::render_layers`] with the auxiliary layers too: its pipelines
    /// carry the code of [`AUX_LAYERS`] (left out elsewhere: software rasterisers pay for it on
    /// every fragment, measured 8–11 % of a spheres frame on lavapipe).
    pub fn for_layers(gpu: &'g Gpu, scene: &Scene) -> Result<Raster<'g>, GpuError> {
        Raster::build_with(gpu, scene, true, true)
    }

    fn build_with(gpu: &'g Gpu, scene: &Scene, cascaded: bool, aux: bool) -> Result<Raster<'g>, GpuError> {
        let device = &gpu.device;
        let (width, height) = (scene.render.width, scene.render.height);
        let max_dim = device.limits().max_texture_dimension_2d;
        if width > max_dim || height > max_dim {
            return Err(GpuError::Unsupported(format!(
                "{width}×{height}: the raster engine's adapter ({}) renders at most {max_dim}×{max_dim}",
                gpu.adapter_name
            )));
        }
        let samples = scene.render.samples;
        if !gpu.msaa_counts.contains(&samples) {
            return Err(GpuError::Unsupported(format!(
                "samples = {samples}: the raster engine multisamples with {:?} samples on this adapter ({})",
                gpu.msaa_counts, gpu.adapter_name
            )));
        }
        let data = SceneData::build(scene, cascaded);
        let max_layers = device.limits().max_texture_array_layers as usize;
        if data.shadow_views.len() > max_layers {
            return Err(GpuError::Unsupported(format!(
                "{} shadow-map views (6 per point light, 1 per spot or directional light with shadows) exceed \
                 this adapter's {max_layers} texture layers ({}); turn shadows off for some lights",
                data.shadow_views.len(),
                gpu.adapter_name
            )));
        }
        let frame_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("frame"),
            contents: bytemuck::bytes_of(&data.frame),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let materials = storage(device, "materials", &data.materials);
        let lights = storage(device, "lights", &data.lights);
        let prims = storage(device, "prims", &data.prims);

        let vis = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
        let storage_entry = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: vis,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: vis,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage_entry(1),
                storage_entry(2),
                storage_entry(3),
            ],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: frame_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: materials.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: lights.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: prims.as_entire_binding() },
            ],
        });
        let shadows = crate::shadow::ShadowPass::new(device, &layout, &data);
        let ssao_lookup = crate::ssao::SsaoPass::lookup_layout(device);
        let refl_layout = mirror::layout(device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&layout), Some(&shadows.lookup_layout), Some(&ssao_lookup), Some(&refl_layout)],
            immediate_size: 0,
        });
        let module = module_from(device, "raster.wgsl", raster_source());
        let spec = Specialisation { aux, ..Specialisation::of(scene, &data) };
        let constants = spec.constants();
        let attrs = mesh_attributes();
        // The proxy and mesh pipelines at a sample count (the reflection passes use 1).
        let pipelines = |count: u32| {
            let specialised = || wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() };
            let depth_stencil = Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Greater), // reverse Z
                stencil: Default::default(),
                bias: Default::default(),
            });
            let multisample = wgpu::MultisampleState { count, ..Default::default() };
            let targets =
                [Some(wgpu::ColorTargetState { format: HDR_FORMAT, blend: None, write_mask: wgpu::ColorWrites::ALL })];
            let primitive = wgpu::PrimitiveState { cull_mode: None, ..Default::default() };
            let proxy = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("proxy"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_proxy"),
                    compilation_options: specialised(),
                    buffers: &[],
                },
                primitive,
                depth_stencil: depth_stencil.clone(),
                multisample,
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(match count {
                        1 => "fs_proxy",
                        4 => "fs_proxy_ms",
                        _ => "fs_proxy_per_sample",
                    }),
                    compilation_options: specialised(),
                    targets: &targets,
                }),
                multiview_mask: None,
                cache: None,
            });
            let mesh = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("mesh"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_mesh"),
                    compilation_options: specialised(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<GpuVertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attrs,
                    })],
                },
                primitive,
                depth_stencil,
                multisample,
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_mesh"),
                    compilation_options: specialised(),
                    targets: &targets,
                }),
                multiview_mask: None,
                cache: None,
            });
            (proxy, mesh)
        };
        let (proxy_pipeline, mesh_pipeline) = pipelines(samples);
        let refl_pipelines = (!data.mirrors.is_empty() && samples != 1).then(|| pipelines(1));
        let reflections = mirror::Reflections::new(
            device,
            &refl_layout,
            &layout,
            [&materials, &lights, &prims],
            &data.frame,
            &data.mirrors,
            (width, height),
        );
        let ssao = crate::ssao::SsaoPass::new(
            device,
            &module,
            &pipeline_layout,
            ssao_lookup,
            &frame_buf,
            data.ssao,
            (width, height),
        );
        let vertex_buffer = (!data.vertices.is_empty()).then(|| {
            let b = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("mesh vertices"),
                contents: bytemuck::cast_slice(&data.vertices),
                usage: wgpu::BufferUsages::VERTEX,
            });
            (b, data.vertices.len() as u32)
        });

        let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
        let texture = |label, format, sample_count, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let att = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let ms_color_tex = texture(
            "hdr",
            HDR_FORMAT,
            samples,
            att | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC,
        );
        let depth = texture("depth", DEPTH_FORMAT, samples, att).create_view(&Default::default());
        let ms_color = ms_color_tex.create_view(&Default::default());
        let (resolved, resolve) = if samples > 1 {
            let resolved = texture(
                "resolved",
                HDR_FORMAT,
                1,
                att | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::TEXTURE_BINDING,
            );
            let rmod = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("resolve.wgsl"),
                source: wgpu::ShaderSource::Wgsl(RESOLVE_WGSL.into()),
            });
            let rlayout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("resolve"),
                entries: &[crate::fullscreen::texture_entry(0, wgpu::TextureViewDimension::D2, true)],
            });
            let rbg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("resolve"),
                layout: &rlayout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&ms_color),
                }],
            });
            let pipe = crate::fullscreen::pipeline(device, "resolve", &rmod, &rlayout, "fs_resolve", HDR_FORMAT, &[]);
            (resolved, Some((pipe, rbg)))
        } else {
            (ms_color_tex, None)
        };
        Ok(Raster {
            gpu,
            width,
            height,
            samples,
            background: scene.render.background,
            bind_group,
            frame_buf,
            materials_buf: materials,
            lights_buf: lights,
            n_lights: data.lights.len(),
            ssao_params: data.ssao,
            spec,
            bounds: scene.finite_bounds(),
            cascaded,
            shadow_lights: data.lights.clone(),
            shadows_dirty: std::cell::Cell::new(true),
            frame: data.frame,
            shadows,
            ssao,
            proxy_pipeline,
            mesh_pipeline,
            reflections,
            refl_pipelines,
            resolve,
            vertex_buffer,
            n_prims: data.prims.len() as u32,
            ms_color,
            depth,
            resolved,
        })
    }

    /// The reflected-camera passes of the planar mirrors, one texture layer each.
    fn record_reflections(&self, enc: &mut wgpu::CommandEncoder) {
        let Some(depth) = &self.reflections.depth else { return };
        let (proxy, mesh) = match &self.refl_pipelines {
            Some((p, m)) => (p, m),
            None => (&self.proxy_pipeline, &self.mesh_pipeline),
        };
        let bg = self.background;
        for (layer, group) in self.reflections.layers.iter().zip(&self.reflections.scene_groups) {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("reflection"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: layer,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: bg.x as f64,
                            g: bg.y as f64,
                            b: bg.z as f64,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: depth,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, group, &[]);
            pass.set_bind_group(1, &self.shadows.lookup_bind_group, &[]);
            pass.set_bind_group(2, &self.ssao.lookup_bind_group, &[]);
            pass.set_bind_group(3, &self.reflections.dummy, &[]);
            if let Some((vb, n)) = &self.vertex_buffer {
                pass.set_pipeline(mesh);
                pass.set_vertex_buffer(0, vb.slice(..));
                pass.draw(0..*n, 0..1);
            }
            if self.n_prims > 0 {
                pass.set_pipeline(proxy);
                pass.draw(0..PROXY_VERTICES, 0..self.n_prims);
            }
        }
    }

    /// Records and submits one frame into the HDR target; returns at once.
    pub fn draw(&self) -> wgpu::SubmissionIndex {
        let mut enc = self.gpu.device.create_command_encoder(&Default::default());
        if self.frame.flags & FLAG_SHADOWS != 0 && self.shadows_dirty.get() {
            self.shadows.record(&mut enc, &self.bind_group, self.vertex_buffer.as_ref(), self.n_prims);
            self.shadows_dirty.set(false);
        }
        self.record_reflections(&mut enc);
        if self.frame.flags & FLAG_SSAO != 0 {
            let groups = [
                &self.bind_group,
                &self.shadows.lookup_bind_group,
                &self.ssao.lookup_bind_group,
                &self.reflections.lookup,
            ];
            self.ssao.record(&mut enc, &groups, self.vertex_buffer.as_ref(), self.n_prims);
        }
        {
            // Where the camera ray misses: the background, part of the emission layer; an
            // auxiliary layer's value for a miss (as trace's: depth +inf, ao 1, else 0).
            let aux = (self.frame.flags & AUX_MASK) >> AUX_SHIFT;
            let bg = if aux != 0 {
                aux_miss(aux)
            } else if self.frame.flags & FLAG_EMISSION != 0 {
                self.background
            } else {
                Vec3::ZERO
            };
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("forward"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.ms_color,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: bg.x as f64,
                            g: bg.y as f64,
                            b: bg.z as f64,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_bind_group(1, &self.shadows.lookup_bind_group, &[]);
            pass.set_bind_group(2, &self.ssao.lookup_bind_group, &[]);
            pass.set_bind_group(3, &self.reflections.lookup, &[]);
            if let Some((vb, n)) = &self.vertex_buffer {
                pass.set_pipeline(&self.mesh_pipeline);
                pass.set_vertex_buffer(0, vb.slice(..));
                pass.draw(0..*n, 0..1);
            }
            if self.n_prims > 0 {
                pass.set_pipeline(&self.proxy_pipeline);
                pass.draw(0..PROXY_VERTICES, 0..self.n_prims);
            }
        }
        if let Some((pipe, bg)) = &self.resolve {
            let view = self.resolved.create_view(&Default::default());
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("resolve"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(pipe);
            pass.set_bind_group(0, bg, &[]);
            pass.draw(0..3, 0..1);
        }
        self.gpu.queue.submit([enc.finish()])
    }

    /// The resolved HDR target (linear radiance, `HDR_FORMAT`), e.g. for a tone-mapping pass.
    pub fn hdr_texture(&self) -> &wgpu::Texture {
        &self.resolved
    }

    /// Makes the next `draw` render the shadow maps again.
    pub fn invalidate_shadows(&self) {
        self.shadows_dirty.set(true);
    }

    /// Moves the camera (same image size): only the per-frame constants change.
    pub fn set_camera(&mut self, camera: &illum_core::camera::Camera) {
        let f = camera.frame(self.width, self.height);
        let mut frame = self.frame;
        // As a new engine would: the near plane and the ray offsets' scale follow the eye.
        frame.near = near_from(self.bounds, camera.position);
        frame.scale = scale_from(self.bounds, camera.position);
        frame.clip_from_world = clip_from_world(&f, frame.near).to_cols_array_2d();
        if self.cascaded
            && self.shadow_lights.iter().any(|l| l.kind == crate::shading::LIGHT_DIRECTIONAL && l.shadow_count > 1)
        {
            let mut lights = self.shadow_lights.clone();
            let views = crate::shadow::shadow_views_in(self.bounds, Some(&f), &mut lights);
            self.shadows.update_views(&self.gpu.queue, &views);
            self.shadows_dirty.set(true);
        }
        frame.origin = f.origin.into();
        frame.tan_half = f.tan_half;
        frame.forward = f.forward.into();
        frame.right = f.right.into();
        frame.up = f.up.into();
        self.update_frame(frame);
    }

    /// Takes the edited materials, lights, ambient light, convention, background and camera of
    /// `scene` (same objects, same image size) without rebuilding the pipelines. Returns false
    /// where the change needs a new `Raster` (a different number of lights or shadow-map
    /// layers, different SSAO parameters or another `Specialisation`); nothing changes then.
    pub fn update_scene(&mut self, scene: &Scene) -> bool {
        let data = SceneData::build(scene, self.cascaded);
        if data.lights.len() != self.n_lights
            || data.shadow_views.len() != self.shadows.layer_count()
            || data.ssao != self.ssao_params
            || data.prims.len() as u32 != self.n_prims
            || (Specialisation { aux: self.spec.aux, ..Specialisation::of(scene, &data) }) != self.spec
            || data.mirrors != self.reflections.planes()
            || (scene.render.width, scene.render.height) != (self.width, self.height)
        {
            return false;
        }
        let queue = &self.gpu.queue;
        if !data.materials.is_empty() {
            queue.write_buffer(&self.materials_buf, 0, bytemuck::cast_slice(&data.materials));
        }
        if !data.lights.is_empty() {
            queue.write_buffer(&self.lights_buf, 0, bytemuck::cast_slice(&data.lights));
        }
        self.shadows.update_views(queue, &data.shadow_views);
        self.shadows_dirty.set(true);
        self.shadow_lights = data.lights.clone();
        self.background = scene.render.background;
        let mut frame = data.frame;
        // The viewer's term toggles stay as they are.
        frame.flags = self.frame.flags;
        self.update_frame(frame);
        true
    }

    /// Uploads a changed `frame` (e.g. its term `flags`) for the next draw.
    pub fn update_frame(&mut self, frame: GpuFrame) {
        self.frame = frame;
        self.gpu.queue.write_buffer(&self.frame_buf, 0, bytemuck::bytes_of(&frame));
        self.reflections.update(&self.gpu.queue, &frame);
    }

    /// Waits until the GPU has finished all submitted work.
    pub fn wait(&self) -> Result<(), GpuError> {
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Device(e.to_string()))
    }

    /// The additive layers (as `illum render --layers` names them: emission, ambient, diffuse,
    /// specular, mirror), one frame each, and the beauty as their sum; then, for an engine
    /// made by [`Raster::for_layers`], the auxiliary layers of [`AUX_LAYERS`] (not part of the
    /// sum).
    pub fn render_layers(&mut self) -> Result<(Image, NamedImages), GpuError> {
        let base = self.frame;
        let keep = base.flags & !FLAGS_TERMS & !AUX_MASK;
        let aux = if self.spec.aux { &AUX_LAYERS[..] } else { &[] };
        let passes = LAYERS
            .iter()
            .map(|&(name, bit)| (name, keep | bit))
            .chain(aux.iter().map(|&(name, aux, _)| (name, keep | FLAGS_TERMS | aux << AUX_SHIFT)));
        let mut layers = Vec::new();
        for (name, flags) in passes {
            let mut f = base;
            f.flags = flags;
            self.update_frame(f);
            let img = self.render();
            if img.is_err() {
                self.update_frame(base);
            }
            layers.push((name, img?));
        }
        self.update_frame(base);
        let mut beauty = Image::new(self.width, self.height);
        for (_, l) in layers.iter().take(LAYERS.len()) {
            for (b, p) in beauty.pixels.iter_mut().zip(&l.pixels) {
                *b += *p;
            }
        }
        Ok((beauty, layers))
    }

    /// Draws one frame and reads it back as linear radiance.
    pub fn render(&self) -> Result<Image, GpuError> {
        self.draw();
        self.read_back()
    }

    /// Copies the HDR target to the CPU.
    pub fn read_back(&self) -> Result<Image, GpuError> {
        let bytes = crate::fullscreen::read_texture(self.gpu, &self.resolved, 16)?; // Rgba32Float
                                                                                    // A Vec<u8> need not be 4-byte aligned: decode each f32 from its bytes.
        let f = |b: &[u8]| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]);
        let pixels = bytes.chunks_exact(16).map(|p| Vec3::new(f(&p[0..4]), f(&p[4..8]), f(&p[8..12]))).collect();
        Ok(Image { width: self.width, height: self.height, pixels })
    }
}

/// Layers by name.
pub type NamedImages = Vec<(&'static str, Image)>;

/// The raster engine's additive layers and the flag that draws each alone.
pub const LAYERS: [(&str, u32); 5] = [
    ("emission", FLAG_EMISSION),
    ("ambient", FLAG_AMBIENT),
    ("diffuse", FLAG_DIFFUSE),
    ("specular", FLAG_SPECULAR),
    ("mirror", FLAG_MIRROR),
];

/// The raster engine's auxiliary layers at the first hit, as trace names them (see
/// `illum_cpu::layers`): the GpuFrame aux code and whether the layer is a scalar.
/// `albedo` ρd, `normal` the shading normal facing the viewer, `depth` the distance from the
/// camera, `shadow` the fraction of the point, spot and directional lights facing the surface
/// that its shadow maps block (fractional in PCF penumbrae, where trace's is 0 or 1 per
/// light), `ao` A(x) from SSAO (1 without it).
pub const AUX_LAYERS: [(&str, u32, bool); 5] = [
    ("albedo", AUX_ALBEDO, false),
    ("normal", AUX_NORMAL, false),
    ("depth", AUX_DEPTH, true),
    ("shadow", AUX_SHADOW, true),
    ("ao", AUX_AO, true),
];

/// An auxiliary layer's value where the camera ray misses (trace's `Layers` default).
fn aux_miss(aux: u32) -> Vec3 {
    match aux {
        AUX_DEPTH => Vec3::INFINITY,
        AUX_AO => Vec3::ONE,
        _ => Vec3::ZERO,
    }
}

/// What a raster render produced.
#[derive(Debug, Clone)]
pub struct RasterOutput {
    pub image: Image,
    /// Upload, pipelines, draw and read-back, seconds.
    pub seconds: f64,
    pub adapter: String,
}

/// Renders the scene's layers on the default adapter: (beauty = their sum, layers, seconds,
/// adapter).
pub fn render_layers(scene: &Scene) -> Result<(Image, NamedImages, f64, String), GpuError> {
    let t0 = Instant::now();
    let gpu = Gpu::new()?;
    let (beauty, layers) = catching_device_errors(&gpu, || Raster::for_layers(&gpu, scene)?.render_layers())?;
    Ok((beauty, layers, t0.elapsed().as_secs_f64(), gpu.adapter_name.clone()))
}

/// Renders the scene on the default adapter (the `raster` engine, headless).
pub fn render(scene: &Scene) -> Result<RasterOutput, GpuError> {
    let t0 = Instant::now();
    let gpu = Gpu::new()?;
    let image = catching_device_errors(&gpu, || Raster::new(&gpu, scene)?.render())?;
    Ok(RasterOutput { image, seconds: t0.elapsed().as_secs_f64(), adapter: gpu.adapter_name.clone() })
}

/// Runs `f` with wgpu's validation and out-of-memory errors caught: reported through error
/// scopes, uncaught they would panic. A scene too large for the adapter thus becomes an error.
fn catching_device_errors<T>(gpu: &Gpu, f: impl FnOnce() -> Result<T, GpuError>) -> Result<T, GpuError> {
    let oom = gpu.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let out = f();
    let caught = pollster::block_on(validation.pop()).or(pollster::block_on(oom.pop()));
    if let Some(e) = caught {
        return Err(GpuError::Device(e.to_string()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use illum_core::camera::Camera;

    #[test]
    fn an_emissive_quad_becomes_a_point_light_with_its_flux_in_front() {
        let mut scene = illum_core::demo::load("lecture").expect("demo");
        let mut m = scene.materials[0].clone();
        m.emission = Vec3::new(2.0, 1.0, 0.5);
        scene.materials.push(m);
        scene.objects.push(illum_core::scene::Object {
            shape: Shape::Quad {
                corner: Vec3::new(0.0, 3.0, 0.0),
                edge1: Vec3::new(0.0, 0.0, 0.5),
                edge2: Vec3::new(0.4, 0.0, 0.0),
            },
            material: scene.materials.len() as u32 - 1,
            flip: false,
        });
        let l = area_lights(&scene);
        assert_eq!(l.len(), 1);
        // Φ = π·L_e·A per channel, carried as 2Φ (the quad blocks the back half-space).
        let phi = 2.0 * std::f32::consts::PI * 2.0 * 0.2;
        assert!((l[0].power - phi).abs() < 1e-5 * phi);
        assert_eq!(l[0].color, [1.0, 0.5, 0.25]);
        // Centre, nudged along the front normal edge1 × edge2 = +y.
        assert!((Vec3::from_array(l[0].position) - Vec3::new(0.2, 3.0, 0.25)).length() < 1e-3);
        assert!(l[0].position[1] > 3.0);
        // It casts shadows through a cube of six shadow views, as a point light does.
        let data = SceneData::new(&scene);
        let last = data.lights.last().expect("lights");
        assert_eq!((last.shadows, last.shadow_count), (1, 6));
    }

    #[test]
    fn clip_from_world_projects_to_the_cpu_cameras_pixels() {
        let cam = Camera {
            position: Vec3::new(0.3, 1.0, 5.0),
            look_at: Vec3::new(0.1, 0.2, 0.0),
            up: Vec3::Y,
            fov_deg: 40.0,
        };
        let f = cam.frame(320, 180);
        let m = clip_from_world(&f, 0.01);
        for (px, py, t) in [(0.5f32, 0.5f32, 2.0f32), (160.0, 90.0, 7.0), (319.5, 10.5, 30.0), (42.5, 177.5, 0.5)] {
            let p = f.origin + f.direction(px, py) * t;
            let c = m * p.extend(1.0);
            let (x, y) = ((c.x / c.w + 1.0) * 0.5 * 320.0, (1.0 - c.y / c.w) * 0.5 * 180.0);
            // f32 round trip through the matrix: well under 1e-3 pixel.
            assert!((x - px).abs() < 1e-3 && (y - py).abs() < 1e-3, "({px}, {py}) → ({x}, {y})");
            let z = (p - f.origin).dot(f.forward);
            assert!((c.z / c.w - 0.01 / z).abs() < 1e-6);
        }
    }
}
