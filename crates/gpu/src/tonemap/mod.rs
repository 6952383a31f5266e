//! Tone mapping on the GPU (tonemap.wgsl beside this file): the raster engine's HDR target to
//! the 8-bit sRGB bytes `illum_core::tonemap::to_srgb8` gives, for the viewer's display.
//!
//! The output texture is `Rgba8Unorm` holding the encoded bytes: a UI that works in gamma
//! space (egui) shows them as they are; its `Rgba8UnormSrgb` view (`display_view`) decodes
//! them when sampled, for a renderer that works in linear space.

use illum_core::tonemap::Tonemap;
use wgpu::util::DeviceExt;

use crate::context::{Gpu, GpuError};

pub const TONEMAP_WGSL: &str = include_str!("tonemap.wgsl");

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    s: f32,
    op: u32,
    _pad: [u32; 2],
}

fn op_id(t: Tonemap) -> u32 {
    match t {
        Tonemap::Clamp => 0,
        Tonemap::Reinhard => 1,
        Tonemap::Aces => 2,
    }
}

/// A tone-mapping pass from one HDR texture into an 8-bit texture of the same size.
pub struct Tonemapper {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    params: wgpu::Buffer,
    pub output: wgpu::Texture,
    pub width: u32,
    pub height: u32,
}

impl Tonemapper {
    /// `hdr`: a `TEXTURE_BINDING` texture of `raster::HDR_FORMAT`.
    pub fn new(device: &wgpu::Device, hdr: &wgpu::Texture) -> Tonemapper {
        let (width, height) = (hdr.width(), hdr.height());
        let output = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("tone-mapped"),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[wgpu::TextureFormat::Rgba8UnormSrgb],
        });
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("tonemap params"),
            contents: bytemuck::bytes_of(&Params { s: 1.0, op: 0, _pad: [0; 2] }),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let layout = crate::fullscreen::texture_and_uniform_layout(device, "tonemap");
        let hdr_view = hdr.create_view(&Default::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tonemap"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&hdr_view) },
                wgpu::BindGroupEntry { binding: 1, resource: params.as_entire_binding() },
            ],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("tonemap.wgsl"),
            source: wgpu::ShaderSource::Wgsl(TONEMAP_WGSL.into()),
        });
        let pipeline = crate::fullscreen::pipeline(
            device,
            "tonemap",
            &module,
            &layout,
            "fs_tonemap",
            wgpu::TextureFormat::Rgba8Unorm,
            &[],
        );
        Tonemapper { pipeline, bind_group, params, output, width, height }
    }

    /// Sets the exposure (EV) and operator for the next `record`.
    pub fn set(&self, queue: &wgpu::Queue, exposure: f32, tonemap: Tonemap) {
        let p = Params { s: exposure.exp2(), op: op_id(tonemap), _pad: [0; 2] };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&p));
    }

    /// Records the pass (after the raster frame in the same or an earlier submission).
    pub fn record(&self, enc: &mut wgpu::CommandEncoder) {
        let view = self.output.create_view(&Default::default());
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("tonemap"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.draw(0..3, 0..1);
    }

    /// The output as sRGB for sampling: texels decode to the display's linear values.
    pub fn display_view(&self) -> wgpu::TextureView {
        self.output.create_view(&wgpu::TextureViewDescriptor {
            format: Some(wgpu::TextureFormat::Rgba8UnormSrgb),
            ..Default::default()
        })
    }

    /// The output bytes, RGB, rows top to bottom (waits for the GPU).
    pub fn read_back(&self, gpu: &Gpu) -> Result<Vec<u8>, GpuError> {
        let rgba = crate::fullscreen::read_texture(gpu, &self.output, 4)?;
        Ok(rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect())
    }
}
