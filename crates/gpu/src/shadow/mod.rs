//! Shadow maps (shadow.wgsl: the pass; lookup.wgsl: S_i in the forward pass).
//!
//! - spot lights with cutoff ≤ 60°: one perspective view along the axis, half-angle
//!   cutoff + 2°; wider spots and point lights: a cube of six 92° perspective views (2° of
//!   overlap so that PCF taps near a face's edge stay inside that face);
//! - directional lights: cascades — orthographic views fitted to slices of the camera's view
//!   (`cascades`), finest first, then one fitted to the bounding sphere of the finite geometry
//!   (half-width R, depth range 2R), so every finite occluder is inside every box.
//!
//! Depth is reverse Z everywhere (1 at the near plane; 0 at infinity or the far plane).
//! Biases: the receiver is moved along its geometric normal, towards the light, by
//! `SHADOW_NORMAL_OFFSET` texel footprints (a texel's world size at its distance): that clears
//! the depth the map holds for the receiver's own surface over the whole texel at slopes up to
//! ~63° (tan 63° ≈ 2), and a bit more with the PCF taps, while moving contact shadows by
//! less than two texels. `SHADOW_DEPTH_BIAS` (relative, 1e-5) only absorbs the f32 rounding of
//! the two depth computations (map and lookup). The demos show neither acne nor peter-panning
//! at `SHADOW_RES`.

use glam::Vec3;
use illum_core::camera::CameraFrame;
use illum_core::scene::Scene;

use wgpu::util::DeviceExt;

use crate::raster::{module_from, shadow_source, storage, GpuVertex, SceneData, DEPTH_FORMAT, PROXY_VERTICES};
use crate::shading::{v3, GpuLight, LIGHT_POINT, LIGHT_SPOT};

pub const SHADOW_WGSL: &str = include_str!("shadow.wgsl");
pub const LOOKUP_WGSL: &str = include_str!("lookup.wgsl");

/// Texels per side of each shadow-map layer.
pub const SHADOW_RES: u32 = 1024;

crate::gpu_consts! { wgsl_consts;
    /// texel footprints (see the module docs)
    SHADOW_NORMAL_OFFSET: f32 = 2.0;
    /// relative; f32 rounding of the two depth computations
    SHADOW_DEPTH_BIAS: f32 = 1e-5;
}

crate::gpu_struct! {
    /// One layer of the shadow map: a light's view.
    pub struct GpuShadowView {
        /// clip_from_world, reverse Z
        pub clip_from_world: [[f32; 4]; 4],
        /// the light's position (perspective) or the centre of the box's near face (orthographic)
        pub eye: [f32; 3],
        /// 1: orthographic (directional light)
        pub ortho: u32,
        pub forward: [f32; 3],
        /// tan(fov/2) (perspective) or the box's half-width, scene units (orthographic)
        pub extent: f32,
        pub right: [f32; 3],
        /// texels per side
        pub size: f32,
        pub up: [f32; 3],
        /// world size of a texel: at unit distance (perspective) or absolute (orthographic)
        pub texel: f32,
    }
}

/// A frame looking along `forward` (unit), with an up vector not parallel to it.
fn frame_along(eye: Vec3, forward: Vec3, tan_half: f32) -> CameraFrame {
    let helper = if forward.y.abs() > 0.9 { Vec3::Z } else { Vec3::Y };
    let right = forward.cross(helper).normalize();
    let up = right.cross(forward);
    CameraFrame { origin: eye, forward, right, up, tan_half, width: SHADOW_RES, height: SHADOW_RES }
}

fn perspective(f: &CameraFrame, near: f32) -> GpuShadowView {
    GpuShadowView {
        clip_from_world: crate::raster::clip_from_world(f, near).to_cols_array_2d(),
        eye: f.origin.into(),
        ortho: 0,
        forward: f.forward.into(),
        extent: f.tan_half,
        right: f.right.into(),
        size: SHADOW_RES as f32,
        up: f.up.into(),
        texel: 2.0 * f.tan_half / SHADOW_RES as f32,
    }
}

/// The cube faces +X, −X, +Y, −Y, +Z, −Z, each 92° wide.
fn cube(position: Vec3, near: f32) -> Vec<GpuShadowView> {
    let tan_half = 46f32.to_radians().tan();
    [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z]
        .iter()
        .map(|&d| perspective(&frame_along(position, d, tan_half), near))
        .collect()
}

/// The orthographic box along `direction` around the sphere (c, r): depth 1 at the near face.
fn ortho(direction: Vec3, c: Vec3, r: f32) -> GpuShadowView {
    let r = r * 1.01 + 1e-4; // margin so the silhouettes of the outermost objects fit
    ortho_box(direction, c, r, r, r)
}

/// The orthographic box along `direction` of half-width `half` around `c`, reaching `back`
/// towards the light and `front` away from it (depth 1 at the near face).
fn ortho_box(direction: Vec3, c: Vec3, half: f32, back: f32, front: f32) -> GpuShadowView {
    let r = half;
    let eye = c - direction * back;
    let f = frame_along(eye, direction, r);
    let depth = back + front;
    // rows: x = right·(p − eye)/r, y = up·(p − eye)/r, z = 1 − forward·(p − eye)/depth, w = 1.
    let rows = [
        (f.right / r).extend(-f.right.dot(eye) / r),
        (f.up / r).extend(-f.up.dot(eye) / r),
        (-f.forward / depth).extend(1.0 + f.forward.dot(eye) / depth),
        glam::Vec4::W,
    ];
    let m = glam::Mat4::from_cols(rows[0], rows[1], rows[2], rows[3]).transpose();
    GpuShadowView {
        clip_from_world: m.to_cols_array_2d(),
        eye: eye.into(),
        ortho: 1,
        forward: f.forward.into(),
        extent: r,
        right: f.right.into(),
        size: SHADOW_RES as f32,
        up: f.up.into(),
        texel: 2.0 * r / SHADOW_RES as f32,
    }
}

/// Cascades of a directional light: `CASCADES − 1` boxes fitted to slices of the camera's view
/// of the scene (split by the practical scheme, λ = 0.75, between the nearest and farthest
/// depth of the scene's bounds), finest first, then the box of the whole scene. The lookup
/// takes the first box that holds the shading point. Each slice box is the bounding sphere of
/// the slice's frustum corners (no larger than the scene's), its centre snapped to whole texels
/// in the light's frame so the maps do not shimmer as the camera moves, and it reaches back
/// over the whole scene towards the light, so every occluder is drawn.
fn cascades(direction: Vec3, scene: (Vec3, f32), cam: &CameraFrame) -> Vec<GpuShadowView> {
    let (sc, sr0) = scene;
    let sr = sr0 * 1.01 + 1e-4;
    // Depth range of the scene's bounding sphere along the view.
    let zc = (sc - cam.origin).dot(cam.forward);
    let z_far = zc + sr;
    let z_near = (zc - sr).max(1e-3 * z_far);
    let mut out = Vec::new();
    if z_far.is_nan() || z_far <= 0.0 || !z_near.is_finite() {
        return vec![ortho(direction, sc, sr0); CASCADES];
    }
    let n = CASCADES - 1;
    let split = |i: usize| {
        let t = i as f32 / n as f32;
        0.75 * z_near * (z_far / z_near).powf(t) + 0.25 * (z_near + (z_far - z_near) * t)
    };
    let aspect = cam.width as f32 / cam.height as f32;
    let frame = frame_along(Vec3::ZERO, direction, 1.0);
    for i in 0..n {
        let (z0, z1) = (split(i), split(i + 1));
        let mut corners = Vec::with_capacity(8);
        for z in [z0, z1] {
            let (hx, hy) = (z * cam.tan_half * aspect, z * cam.tan_half);
            for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                corners.push(cam.origin + cam.forward * z + cam.right * (sx * hx) + cam.up * (sy * hy));
            }
        }
        let c = corners.iter().fold(Vec3::ZERO, |a, &p| a + p) / 8.0;
        let r = corners.iter().map(|p| (*p - c).length()).fold(0.0f32, f32::max) * 1.01;
        if r >= sr {
            // The slice is no smaller than the scene: its box is the scene's (the count of
            // views stays CASCADES, so a moving camera only rewrites them).
            out.push(ortho(direction, sc, sr0));
            continue;
        }
        // Snap the centre to the texel grid of the light's frame.
        let texel = 2.0 * r / SHADOW_RES as f32;
        let snap = |v: Vec3| (c.dot(v) / texel).round() * texel;
        let c = frame.right * snap(frame.right) + frame.up * snap(frame.up) + frame.forward * c.dot(frame.forward);
        // Towards the light far enough to hold the whole scene; away from it, the slice.
        let back = (c - sc).dot(direction) + sr;
        out.push(ortho_box(direction, c, r, back.max(r), r));
    }
    out.push(ortho(direction, sc, sr0));
    out
}

/// Orthographic views per directional light: `CASCADES` (the last covers the whole scene).
pub const CASCADES: usize = 4;

/// The shadow views of all lights; sets each light's `shadow_layer` and `shadow_count`.
/// Directional lights get cascades fitted to the camera's view where `cascaded`, else one box.
pub fn shadow_views(scene: &Scene, lights: &mut [GpuLight], cascaded: bool) -> Vec<GpuShadowView> {
    let cam = cascaded.then(|| scene.camera.frame(scene.render.width, scene.render.height));
    shadow_views_in(scene.finite_bounds(), cam.as_ref(), lights)
}

/// `shadow_views` from the scene's finite bounds and (for cascades) the camera frame.
pub fn shadow_views_in(
    finite_bounds: Option<(Vec3, Vec3)>,
    cam: Option<&CameraFrame>,
    lights: &mut [GpuLight],
) -> Vec<GpuShadowView> {
    let bounds = finite_bounds.map(|(lo, hi)| (0.5 * (lo + hi), 0.5 * (hi - lo).length()));
    // 1e-4 of the scene's size: occluders nearer a light than that cast no shadow.
    let near = bounds.map(|(_, r)| 1e-4 * r.max(1e-3)).unwrap_or(1e-4);
    let mut views = Vec::new();
    // Over the GPU lights, so that the point lights standing in for area lights get maps too.
    for gl in lights.iter_mut() {
        if gl.shadows == 0 {
            continue;
        }
        let (position, direction) = (v3(gl.position), v3(gl.direction));
        let start = views.len() as u32;
        match gl.kind {
            LIGHT_POINT => views.extend(cube(position, near)),
            LIGHT_SPOT => {
                // Both falloffs are zero beyond the cutoff, so the cone is the view.
                let outer = gl.cutoff;
                if outer <= 60f32.to_radians() {
                    let f = frame_along(position, direction.normalize(), (outer + 2f32.to_radians()).tan());
                    views.push(perspective(&f, near));
                } else {
                    views.extend(cube(position, near));
                }
            }
            _ => match (bounds, cam) {
                (Some(b), Some(cam)) => views.extend(cascades(direction.normalize(), b, cam)),
                (Some((c, r)), None) => views.push(ortho(direction.normalize(), c, r)),
                (None, _) => continue, // only infinite planes: nothing finite casts a shadow
            },
        }
        gl.shadow_layer = start;
        gl.shadow_count = views.len() as u32 - start;
    }
    views
}

/// The shadow-map array, its per-layer views and pipelines, and the lookup's bind group.
pub(crate) struct ShadowPass {
    layers: Vec<wgpu::TextureView>,
    view_bind_group: wgpu::BindGroup,
    /// Byte stride of the per-layer GpuShadowView uniforms (the dynamic-offset alignment).
    stride: u32,
    /// The per-layer views: a storage buffer for the lookup, a uniform buffer for the passes.
    views_buf: wgpu::Buffer,
    view_buf: wgpu::Buffer,
    mesh_pipeline: wgpu::RenderPipeline,
    proxy_pipeline: wgpu::RenderPipeline,
    pub(crate) lookup_layout: wgpu::BindGroupLayout,
    pub(crate) lookup_bind_group: wgpu::BindGroup,
}

impl ShadowPass {
    pub(crate) fn new(device: &wgpu::Device, scene_layout: &wgpu::BindGroupLayout, data: &SceneData) -> ShadowPass {
        let n = data.shadow_views.len() as u32;
        let tex = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadow maps"),
            size: wgpu::Extent3d { width: SHADOW_RES, height: SHADOW_RES, depth_or_array_layers: n.max(1) },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let layers = (0..n)
            .map(|i| {
                tex.create_view(&wgpu::TextureViewDescriptor {
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: i,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let array_view = tex.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        // GreaterEqual: with reverse Z a receiver is lit where its depth ≥ the nearest occluder's.
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow compare"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::GreaterEqual),
            ..Default::default()
        });
        let views_buf = storage(device, "shadow views", &data.shadow_views);
        let lookup_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow lookup"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let lookup_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow lookup"),
            layout: &lookup_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&array_view) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&sampler) },
                wgpu::BindGroupEntry { binding: 2, resource: views_buf.as_entire_binding() },
            ],
        });

        // One GpuShadowView per layer in a uniform buffer, bound at a dynamic offset.
        let view_size = std::mem::size_of::<GpuShadowView>() as u32;
        let stride = view_size.div_ceil(device.limits().min_uniform_buffer_offset_alignment)
            * device.limits().min_uniform_buffer_offset_alignment;
        let mut bytes = vec![0u8; (stride * n.max(1)) as usize];
        for (i, v) in data.shadow_views.iter().enumerate() {
            let o = i * stride as usize;
            bytes[o..o + view_size as usize].copy_from_slice(bytemuck::bytes_of(v));
        }
        let view_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("shadow view"),
            contents: &bytes,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let view_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow view"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(view_size as u64),
                },
                count: None,
            }],
        });
        let view_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow view"),
            layout: &view_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &view_buf,
                    offset: 0,
                    size: wgpu::BufferSize::new(view_size as u64),
                }),
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("shadow"),
            bind_group_layouts: &[Some(scene_layout), Some(&view_layout)],
            immediate_size: 0,
        });
        let module = module_from(device, "shadow.wgsl", shadow_source());
        let depth_stencil = Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Greater),
            stencil: Default::default(),
            bias: Default::default(),
        });
        let primitive = wgpu::PrimitiveState { cull_mode: None, ..Default::default() };
        let position = [wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x3,
            offset: std::mem::offset_of!(GpuVertex, position) as u64,
            shader_location: 0,
        }];
        let mesh_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("shadow mesh"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_shadow_mesh"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<GpuVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &position,
                })],
            },
            primitive,
            depth_stencil: depth_stencil.clone(),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
        let proxy_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("shadow proxy"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_shadow_proxy"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive,
            depth_stencil,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_shadow_proxy"),
                compilation_options: Default::default(),
                targets: &[],
            }),
            multiview_mask: None,
            cache: None,
        });
        ShadowPass {
            layers,
            view_bind_group,
            stride,
            views_buf,
            view_buf,
            mesh_pipeline,
            proxy_pipeline,
            lookup_layout,
            lookup_bind_group,
        }
    }

    /// Number of shadow-map layers.
    pub(crate) fn layer_count(&self) -> usize {
        self.layers.len()
    }

    /// Replaces the views (same number of layers) after a light moved; the maps must then be
    /// drawn again.
    pub(crate) fn update_views(&self, queue: &wgpu::Queue, views: &[GpuShadowView]) {
        assert_eq!(views.len(), self.layers.len(), "shadow layer count changed");
        if views.is_empty() {
            return;
        }
        queue.write_buffer(&self.views_buf, 0, bytemuck::cast_slice(views));
        let view_size = std::mem::size_of::<GpuShadowView>();
        let mut bytes = vec![0u8; self.stride as usize * views.len()];
        for (i, v) in views.iter().enumerate() {
            let o = i * self.stride as usize;
            bytes[o..o + view_size].copy_from_slice(bytemuck::bytes_of(v));
        }
        queue.write_buffer(&self.view_buf, 0, &bytes);
    }

    /// Renders every shadow-map layer.
    pub(crate) fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        scene: &wgpu::BindGroup,
        vertices: Option<&(wgpu::Buffer, u32)>,
        n_prims: u32,
    ) {
        for (i, layer) in self.layers.iter().enumerate() {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: layer,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, scene, &[]);
            pass.set_bind_group(1, &self.view_bind_group, &[i as u32 * self.stride]);
            if let Some((vb, n)) = vertices {
                pass.set_pipeline(&self.mesh_pipeline);
                pass.set_vertex_buffer(0, vb.slice(..));
                pass.draw(0..*n, 0..1);
            }
            if n_prims > 0 {
                pass.set_pipeline(&self.proxy_pipeline);
                pass.draw(0..PROXY_VERTICES, 0..n_prims);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ortho_view_maps_the_bounding_sphere_into_the_unit_box() {
        let v = ortho(Vec3::new(0.3, -1.0, 0.2).normalize(), Vec3::new(1.0, 2.0, 3.0), 5.0);
        let m = glam::Mat4::from_cols_array_2d(&v.clip_from_world);
        let d = Vec3::from_array(v.forward);
        let near = m * (Vec3::new(1.0, 2.0, 3.0) - d * 5.0).extend(1.0);
        let far = m * (Vec3::new(1.0, 2.0, 3.0) + d * 5.0).extend(1.0);
        // Depth 1 at the near face (reverse Z), 0 at the far face; within the 1 % margin.
        assert!(near.z > 0.99 && near.z <= 1.0 && far.z >= 0.0 && far.z < 0.01, "{near} {far}");
    }
}
