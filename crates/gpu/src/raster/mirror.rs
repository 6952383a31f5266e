//! Planar mirrors by a reflected-camera pass: for each mirror-reflecting quad or plane the
//! scene is drawn from the camera reflected in its plane (`reflected_frame`), clipped to the
//! camera's side of the plane, into one layer of an HDR texture array; the forward pass then
//! takes the mirror term of that primitive's pixels from its layer. Meshes thus appear in
//! planar mirrors. Mirrors seen inside a reflection, and mirror spheres, reflect by ray casting
//! the analytic primitives (docs/gpu.md).

use glam::Vec3;

use super::{reflected_frame, GpuFrame, DEPTH_FORMAT, HDR_FORMAT};

/// The reflection images and what draws them.
pub(crate) struct Reflections {
    /// Bind group 3 of the forward pass: the layers, sampled per pixel.
    pub(crate) lookup: wgpu::BindGroup,
    /// Bind group 3 while drawing a layer (a 1×1 stand-in: a texture is never read and
    /// written in one pass).
    pub(crate) dummy: wgpu::BindGroup,
    pub(crate) layers: Vec<wgpu::TextureView>,
    pub(crate) depth: Option<wgpu::TextureView>,
    /// Per mirror: its frame uniform and the scene bind group (group 0) that uses it.
    frames: Vec<wgpu::Buffer>,
    pub(crate) scene_groups: Vec<wgpu::BindGroup>,
    planes: Vec<(Vec3, Vec3)>,
}

pub(crate) fn layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("reflections"),
        entries: &[crate::fullscreen::texture_entry(0, wgpu::TextureViewDimension::D2Array, false)],
    })
}

fn array(device: &wgpu::Device, w: u32, h: u32, n: u32) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some("reflections"),
        size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: n },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: HDR_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    })
}

impl Reflections {
    /// `scene_entries(frame_buffer)`: the group-0 entries with a mirror's own frame buffer.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        scene_layout: &wgpu::BindGroupLayout,
        buffers: [&wgpu::Buffer; 3],
        main: &GpuFrame,
        planes: &[(Vec3, Vec3)],
        (w, h): (u32, u32),
    ) -> Reflections {
        use wgpu::util::DeviceExt;
        let group = |view: &wgpu::TextureView| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("reflections"),
                layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(view) }],
            })
        };
        let array_view = |t: &wgpu::Texture| {
            t.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                ..Default::default()
            })
        };
        let dummy = group(&array_view(&array(device, 1, 1, 1)));
        if planes.is_empty() {
            let lookup = group(&array_view(&array(device, 1, 1, 1)));
            return Reflections {
                lookup,
                dummy,
                layers: Vec::new(),
                depth: None,
                frames: Vec::new(),
                scene_groups: Vec::new(),
                planes: Vec::new(),
            };
        }
        let tex = array(device, w, h, planes.len() as u32);
        let lookup = group(&array_view(&tex));
        let layers = (0..planes.len() as u32)
            .map(|i| {
                tex.create_view(&wgpu::TextureViewDescriptor {
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: i,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let depth = device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("reflection depth"),
                size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: DEPTH_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&Default::default());
        let mut frames = Vec::new();
        let mut scene_groups = Vec::new();
        for &(q, n) in planes {
            let f = reflected_frame(main, q, n).unwrap_or(*main);
            let buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("reflected frame"),
                contents: bytemuck::bytes_of(&f),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            });
            scene_groups.push(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("reflected scene"),
                layout: scene_layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: buf.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: buffers[0].as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 2, resource: buffers[1].as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 3, resource: buffers[2].as_entire_binding() },
                ],
            }));
            frames.push(buf);
        }
        Reflections { lookup, dummy, layers, depth: Some(depth), frames, scene_groups, planes: planes.to_vec() }
    }

    /// The reflected frames for a changed camera frame (same mirrors).
    pub(crate) fn update(&self, queue: &wgpu::Queue, main: &GpuFrame) {
        for (buf, &(q, n)) in self.frames.iter().zip(&self.planes) {
            // An eye on the plane sees the mirror edge-on: its layer keeps the last image.
            if let Some(f) = reflected_frame(main, q, n) {
                queue.write_buffer(buf, 0, bytemuck::bytes_of(&f));
            }
        }
    }

    pub(crate) fn planes(&self) -> &[(Vec3, Vec3)] {
        &self.planes
    }
}

#[cfg(test)]
mod tests {
    use super::super::{clip_from_world, GpuFrame};
    use super::*;
    use illum_core::camera::Camera;

    #[test]
    fn the_reflected_camera_sees_each_pixel_along_the_reflected_ray() {
        let cam = Camera {
            position: Vec3::new(0.3, 1.5, 4.0),
            look_at: Vec3::new(0.0, 0.5, 0.0),
            up: Vec3::Y,
            fov_deg: 45.0,
        };
        let f = cam.frame(64, 48);
        let main = GpuFrame {
            clip_from_world: clip_from_world(&f, 1e-3).to_cols_array_2d(),
            origin: f.origin.into(),
            tan_half: f.tan_half,
            forward: f.forward.into(),
            width: 64.0,
            right: f.right.into(),
            height: 48.0,
            up: f.up.into(),
            near: 1e-3,
            ..Default::default()
        };
        // A mirror in the plane z = −1 facing +z.
        let (q, n) = (Vec3::new(0.0, 0.0, -1.0), Vec3::Z);
        let r = reflected_frame(&main, q, n).expect("a mirror facing the camera");
        let rf = illum_core::camera::CameraFrame {
            origin: Vec3::from(r.origin),
            forward: Vec3::from(r.forward),
            right: Vec3::from(r.right),
            up: Vec3::from(r.up),
            tan_half: r.tan_half,
            width: 64,
            height: 48,
        };
        for (x, y) in [(0.5, 0.5), (31.5, 23.5), (63.5, 10.5)] {
            let d = f.direction(x, y);
            let rd = rf.direction(x, y);
            let want = d - 2.0 * d.dot(n) * n;
            assert!((rd - want).length() < 1e-6, "pixel ({x}, {y}): {rd:?} vs {want:?}");
            // Both rays meet the mirror's plane at the same point.
            let t = (q - f.origin).dot(n) / d.dot(n);
            let tr = (q - rf.origin).dot(n) / rd.dot(n);
            assert!(((f.origin + d * t) - (rf.origin + rd * tr)).length() < 1e-5);
        }
        // The clip plane keeps the camera's side.
        let c = Vec4::from(r.clip);
        assert!(c.truncate().dot(f.origin) + c.w > 0.0);
        assert!(c.truncate().dot(Vec3::from(r.origin)) + c.w < 0.0);
        assert_eq!(r.flags & super::super::FLAG_REFLECTED, super::super::FLAG_REFLECTED);
    }

    use glam::Vec4;
}
