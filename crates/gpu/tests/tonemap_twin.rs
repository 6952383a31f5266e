//! The GPU tone-mapping pass (the viewer's display) gives the bytes of the PNG pipeline,
//! `illum_core::tonemap::to_srgb8`, for every operator and exposure, on a table of radiances
//! from 0 to 1e6 with NaN and +inf.

use illum_core::tonemap::{to_srgb8, Tonemap};
use illum_gpu::context::gpu_for_test;
use illum_gpu::tonemap::Tonemapper;

#[test]
fn gpu_tone_mapping_gives_the_png_bytes() {
    let Some(gpu) = gpu_for_test("gpu_tone_mapping_gives_the_png_bytes") else { return };
    let (w, h) = (256u32, 16u32);
    // Row-major RGBA f32: a geometric ramp over 8 decades, the last texels NaN, +inf, 0, −1.
    let mut texels = Vec::with_capacity((w * h * 4) as usize);
    for i in 0..w * h {
        let x = if i >= w * h - 4 {
            [f32::NAN, f32::INFINITY, 0.0, -1.0][(i - (w * h - 4)) as usize]
        } else {
            1e-5 * 10f32.powf(11.0 * i as f32 / (w * h) as f32)
        };
        texels.extend_from_slice(&[x, 0.5 * x, 2.0 * x, 1.0]);
    }
    let hdr = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("test hdr"),
        size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: illum_gpu::raster::HDR_FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    gpu.queue.write_texture(
        hdr.as_image_copy(),
        bytemuck::cast_slice(&texels),
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(w * 16), rows_per_image: Some(h) },
        wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
    );
    let tm = Tonemapper::new(&gpu.device, &hdr);
    let (mut worst, mut off) = (0i32, 0usize);
    for op in [Tonemap::Clamp, Tonemap::Reinhard, Tonemap::Aces] {
        for exposure in [-2.0f32, 0.0, 1.5] {
            tm.set(&gpu.queue, exposure, op);
            let mut enc = gpu.device.create_command_encoder(&Default::default());
            tm.record(&mut enc);
            gpu.queue.submit([enc.finish()]);
            let bytes = tm.read_back(&gpu).expect("read back");
            for i in 0..(w * h) as usize {
                let l = glam::Vec3::new(texels[4 * i], texels[4 * i + 1], texels[4 * i + 2]);
                let want = to_srgb8(l, exposure, op);
                for c in 0..3 {
                    let d = (bytes[3 * i + c] as i32 - want[c] as i32).abs();
                    worst = worst.max(d);
                    off += (d != 0) as usize;
                }
            }
        }
    }
    let total = 9 * 3 * (w * h) as usize;
    eprintln!("tone mapping: {off} of {total} bytes differ from the PNG's, by at most {worst}");
    // GPU pow is exp2(y·log2 x): a byte may round the other way at a half step, never more.
    assert!(worst <= 1, "a byte differs by {worst}");
    assert!(off * 100 <= total, "{off} of {total} bytes differ");
}
