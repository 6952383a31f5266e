//! Draws a view's tone-mapped image into the window inside egui's render pass (blit.wgsl).

use std::sync::Arc;

use eframe::egui_wgpu;
use wgpu::util::DeviceExt;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct BlitParams {
    origin: [f32; 2],
    scale: [f32; 2],
    size: [f32; 2],
    _pad: [f32; 2],
}

/// The pipeline, for the window's framebuffer format.
pub(crate) struct BlitPipeline {
    pipeline: Arc<wgpu::RenderPipeline>,
    layout: wgpu::BindGroupLayout,
}

/// One image's bind group and parameters.
pub(crate) struct BlitTarget {
    bind_group: Arc<wgpu::BindGroup>,
    params: wgpu::Buffer,
    size: (u32, u32),
}

impl BlitPipeline {
    pub(crate) fn new(device: &wgpu::Device, target: wgpu::TextureFormat) -> BlitPipeline {
        let layout = crate::fullscreen::texture_and_uniform_layout(device, "blit");
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("blit.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("blit.wgsl").into()),
        });
        let constants = [("SRGB_TARGET", if target.is_srgb() { 1.0 } else { 0.0 })];
        let pipeline = crate::fullscreen::pipeline(device, "blit", &module, &layout, "fs_blit", target, &constants);
        BlitPipeline { pipeline: Arc::new(pipeline), layout }
    }

    /// A target for `texture` (Rgba8Unorm, the tone mapper's output).
    pub(crate) fn target(&self, device: &wgpu::Device, texture: &wgpu::Texture) -> BlitTarget {
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("blit params"),
            contents: bytemuck::bytes_of(&BlitParams::default()),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let view = texture.create_view(&Default::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("blit"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) },
                wgpu::BindGroupEntry { binding: 1, resource: params.as_entire_binding() },
            ],
        });
        BlitTarget { bind_group: Arc::new(bind_group), params, size: (texture.width(), texture.height()) }
    }

    /// The paint callback showing `target` in `rect` (points; `ppp` pixels per point).
    pub(crate) fn callback(
        &self,
        queue: &wgpu::Queue,
        target: &BlitTarget,
        rect: eframe::egui::Rect,
        ppp: f32,
    ) -> eframe::egui::PaintCallback {
        let (w, h) = (target.size.0 as f32, target.size.1 as f32);
        let px = rect.size() * ppp;
        let p = BlitParams {
            origin: [(rect.min.x * ppp).round(), (rect.min.y * ppp).round()],
            scale: [w / px.x.max(1.0), h / px.y.max(1.0)],
            size: [w, h],
            _pad: [0.0; 2],
        };
        queue.write_buffer(&target.params, 0, bytemuck::bytes_of(&p));
        egui_wgpu::Callback::new_paint_callback(
            rect,
            BlitCallback { pipeline: self.pipeline.clone(), bind_group: target.bind_group.clone() },
        )
    }
}

struct BlitCallback {
    pipeline: Arc<wgpu::RenderPipeline>,
    bind_group: Arc<wgpu::BindGroup>,
}

impl egui_wgpu::CallbackTrait for BlitCallback {
    fn paint(
        &self,
        _info: eframe::egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        _resources: &egui_wgpu::CallbackResources,
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, self.bind_group.as_ref(), &[]);
        pass.draw(0..3, 0..1);
    }
}
