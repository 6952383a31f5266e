//! Screen-space ambient occlusion (ssao.wgsl: the SSAO and blur passes; lookup.wgsl: A(x) in
//! the forward pass). The hemisphere method of Crytek (Mittring 2007) as LearnOpenGL writes it:
//! a G-buffer prepass (reverse-Z depth, world normal turned to the viewer, one sample per
//! pixel), K kernel points in the normal-oriented hemisphere, each occluded where the visible
//! surface through its pixel lies in front of it (range-checked), a fixed 4×4 tile of kernel
//! rotations, then a depth-aware 4×4 blur that does not mix surfaces at different depths.
//!
//! The CPU engine's A(x) is the unoccluded fraction of *cosine-weighted* rays within
//! `occlusion_distance`; to estimate the same quantity the kernel's directions are
//! cosine-distributed, and R = occlusion_distance. SSAO only sees what the depth buffer holds
//! (nothing behind the visible surfaces or off screen), so it is an estimate, not a twin: the
//! test compares means. With `occlusion_distance` unlimited, R = 10 % of the scene's size.

use crate::raster::{module_from, storage, DEPTH_FORMAT};

pub const SSAO_WGSL: &str = include_str!("ssao.wgsl");
pub const LOOKUP_WGSL: &str = include_str!("lookup.wgsl");

/// Format of the G-buffer normals: 16-bit float is ample for a direction.
const NORMAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Format of the AO textures (renderable and loadable everywhere).
const AO_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// Fixed seed of the kernel (reproducible images).
const KERNEL_SEED: u32 = 0x5EED_A0A0;

crate::gpu_struct! {
    /// SSAO parameters.
    pub struct GpuSsao {
        /// R, world units
        pub radius: f32,
        /// world units
        pub bias: f32,
        /// K
        pub samples: u32,
        pub _pad0: u32,
    }
}

/// The kernel: K points in the unit hemisphere around +z, directions cosine-distributed,
/// lengths lerp(0.1, 1, (k/K)²) so that more samples lie near p (LearnOpenGL).
pub fn kernel(k: u32) -> Vec<[f32; 4]> {
    let mut state = KERNEL_SEED;
    let mut next = || {
        // xorshift32 (Marsaglia 2003)
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / 4_294_967_296.0
    };
    (0..k)
        .map(|i| {
            let (u1, u2) = (next(), next());
            let r = u1.sqrt();
            let phi = 2.0 * std::f32::consts::PI * u2;
            let t = i as f32 / k as f32;
            let len = 0.1 + 0.9 * t * t;
            [r * phi.cos() * len, r * phi.sin() * len, (1.0 - u1).max(0.0).sqrt() * len, 0.0]
        })
        .collect()
}

/// The SSAO parameters of a scene, or None where SSAO is off.
pub fn params(scene: &illum_core::Scene, scale: f32) -> Option<GpuSsao> {
    let a = &scene.ambient;
    if a.occlusion_samples == 0 || illum_core::ambient::irradiance(scene) == glam::Vec3::ZERO {
        return None;
    }
    let radius = if a.occlusion_distance.is_finite() { a.occlusion_distance } else { 0.1 * scale };
    // 5 % of R (LearnOpenGL: 0.025 at R = 0.5): clears the depth buffer's own rounding and
    // the flat surface under samples that lie almost in its tangent plane.
    Some(GpuSsao { radius, bias: 0.05 * radius, samples: a.occlusion_samples.clamp(4, 64), _pad0: 0 })
}

/// The G-buffer, SSAO and blur passes, and the forward pass's lookup bind group.
pub(crate) struct SsaoPass {
    pub(crate) enabled: bool,
    gbuffer_proxy: wgpu::RenderPipeline,
    gbuffer_mesh: wgpu::RenderPipeline,
    normal: wgpu::TextureView,
    depth: wgpu::TextureView,
    ssao_pipeline: wgpu::RenderPipeline,
    blur_pipeline: wgpu::RenderPipeline,
    ssao_bind_group: wgpu::BindGroup,
    blur_bind_group: wgpu::BindGroup,
    ao_raw: wgpu::TextureView,
    ao_blur: wgpu::TextureView,
    pub(crate) lookup_bind_group: wgpu::BindGroup,
}

fn tex(device: &wgpu::Device, label: &str, format: wgpu::TextureFormat, w: u32, h: u32) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

impl SsaoPass {
    /// The lookup layout alone (the forward pipeline layout needs it before the pass exists).
    pub(crate) fn lookup_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssao lookup"),
            entries: &[crate::fullscreen::texture_entry(0, wgpu::TextureViewDimension::D2, false)],
        })
    }

    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        device: &wgpu::Device,
        raster_module: &wgpu::ShaderModule,
        forward_layout: &wgpu::PipelineLayout,
        lookup_layout: wgpu::BindGroupLayout,
        frame_buf: &wgpu::Buffer,
        params: Option<GpuSsao>,
        (w, h): (u32, u32),
    ) -> SsaoPass {
        let enabled = params.is_some();
        // Without SSAO the textures are 1×1: the forward pass then never reads them.
        let (tw, th) = if enabled { (w, h) } else { (1, 1) };
        let normal = tex(device, "gbuffer normal", NORMAL_FORMAT, tw, th);
        let depth = tex(device, "gbuffer depth", DEPTH_FORMAT, tw, th);
        let ao_raw = tex(device, "ao", AO_FORMAT, tw, th);
        let ao_blur = tex(device, "ao blurred", AO_FORMAT, tw, th);
        let p = params.unwrap_or_default();
        let ssao_buf = wgpu::util::DeviceExt::create_buffer_init(
            device,
            &wgpu::util::BufferInitDescriptor {
                label: Some("ssao"),
                contents: bytemuck::bytes_of(&p),
                usage: wgpu::BufferUsages::UNIFORM,
            },
        );
        let kernel_buf = storage(device, "ssao kernel", &kernel(p.samples.max(1)));

        let depth_stencil = Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Greater),
            stencil: Default::default(),
            bias: Default::default(),
        });
        let primitive = wgpu::PrimitiveState { cull_mode: None, ..Default::default() };
        let normal_target =
            [Some(wgpu::ColorTargetState { format: NORMAL_FORMAT, blend: None, write_mask: wgpu::ColorWrites::ALL })];
        let gbuffer_proxy = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("gbuffer proxy"),
            layout: Some(forward_layout),
            vertex: wgpu::VertexState {
                module: raster_module,
                entry_point: Some("vs_proxy"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive,
            depth_stencil: depth_stencil.clone(),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: raster_module,
                entry_point: Some("fs_proxy_gbuffer"),
                compilation_options: Default::default(),
                targets: &normal_target,
            }),
            multiview_mask: None,
            cache: None,
        });
        let attrs = crate::raster::mesh_attributes();
        let gbuffer_mesh = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("gbuffer mesh"),
            layout: Some(forward_layout),
            vertex: wgpu::VertexState {
                module: raster_module,
                entry_point: Some("vs_mesh"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<crate::raster::GpuVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attrs,
                })],
            },
            primitive,
            depth_stencil,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: raster_module,
                entry_point: Some("fs_mesh_gbuffer"),
                compilation_options: Default::default(),
                targets: &normal_target,
            }),
            multiview_mask: None,
            cache: None,
        });

        let unfilterable = |binding| crate::fullscreen::texture_entry(binding, wgpu::TextureViewDimension::D2, false);
        let uniform = crate::fullscreen::uniform_entry;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ssao"),
            entries: &[
                uniform(0),
                uniform(1),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                unfilterable(3),
                wgpu::BindGroupLayoutEntry {
                    binding: 4,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                unfilterable(5),
            ],
        });
        let group = |label, ao_in: &wgpu::TextureView| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(label),
                layout: &layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: frame_buf.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: ssao_buf.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&depth) },
                    wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::TextureView(&normal) },
                    wgpu::BindGroupEntry { binding: 4, resource: kernel_buf.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 5, resource: wgpu::BindingResource::TextureView(ao_in) },
                ],
            })
        };
        // The SSAO pass writes ao_raw (its ao_in is unused: bound to ao_blur, not its target).
        let ssao_bind_group = group("ssao", &ao_blur);
        let blur_bind_group = group("ssao blur", &ao_raw);
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ssao"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = module_from(device, "ssao.wgsl", format!("{}\n{}", crate::layout::prelude(), SSAO_WGSL));
        let ao_target =
            [Some(wgpu::ColorTargetState { format: AO_FORMAT, blend: None, write_mask: wgpu::ColorWrites::ALL })];
        let fullscreen = |label, entry| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pl),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_fullscreen"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: Default::default(),
                depth_stencil: None,
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    targets: &ao_target,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let ssao_pipeline = fullscreen("ssao", "fs_ssao");
        let blur_pipeline = fullscreen("ssao blur", "fs_blur");
        let lookup_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ssao lookup"),
            layout: &lookup_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&ao_blur) }],
        });
        SsaoPass {
            enabled,
            gbuffer_proxy,
            gbuffer_mesh,
            normal,
            depth,
            ssao_pipeline,
            blur_pipeline,
            ssao_bind_group,
            blur_bind_group,
            ao_raw,
            ao_blur,
            lookup_bind_group,
        }
    }

    /// G-buffer, SSAO, blur. `groups` are the forward pass's bind groups 0 and 1.
    pub(crate) fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        groups: &[&wgpu::BindGroup],
        vertices: Option<&(wgpu::Buffer, u32)>,
        n_prims: u32,
    ) {
        if !self.enabled {
            return;
        }
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("gbuffer"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.normal,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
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
            for (i, g) in groups.iter().enumerate() {
                pass.set_bind_group(i as u32, *g, &[]);
            }
            if let Some((vb, n)) = vertices {
                pass.set_pipeline(&self.gbuffer_mesh);
                pass.set_vertex_buffer(0, vb.slice(..));
                pass.draw(0..*n, 0..1);
            }
            if n_prims > 0 {
                pass.set_pipeline(&self.gbuffer_proxy);
                pass.draw(0..crate::raster::PROXY_VERTICES, 0..n_prims);
            }
        }
        for (target, pipeline, bg) in [
            (&self.ao_raw, &self.ssao_pipeline, &self.ssao_bind_group),
            (&self.ao_blur, &self.blur_pipeline, &self.blur_bind_group),
        ] {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("ssao"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_lies_in_the_unit_hemisphere_and_is_reproducible() {
        let k = kernel(32);
        assert_eq!(k, kernel(32));
        for s in &k {
            let len = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
            // Directions are unit before scaling by lerp(0.1, 1, t²) ∈ [0.1, 1].
            assert!(s[2] >= 0.0 && (0.099..=1.0001).contains(&len), "{s:?}");
        }
    }
}
