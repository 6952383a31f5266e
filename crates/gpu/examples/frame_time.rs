//! Frame times of the raster engine: `cargo run --release -p illum-gpu --example frame_time --
//! [scene.toml|demo-name] [width height] [frames] [ssao-samples [ssao-radius]]`. Prints the
//! mean and best time of a frame (draw + GPU finish, no read-back), of a headless render (draw
//! and read-back to the CPU), of a frame that keeps its shadow maps (the viewer's, while the
//! camera moves) and of a frame without shadows.

use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let which = args.first().map(String::as_str).unwrap_or("spheres");
    let mut scene = if which.ends_with(".toml") || which.ends_with(".json") {
        illum_core::scene::load_file(std::path::Path::new(which))?
    } else {
        illum_core::demo::load(which)?
    };
    if let (Some(w), Some(h)) = (args.get(1), args.get(2)) {
        scene.render.width = w.parse()?;
        scene.render.height = h.parse()?;
    }
    let frames: usize = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(20);
    // [ssao-samples [radius]]: turn on SSAO (needs a non-zero ambient irradiance in the scene).
    if let Some(k) = args.get(4) {
        scene.ambient.occlusion_samples = k.parse()?;
        scene.ambient.occlusion_distance = args.get(5).map(|s| s.parse()).transpose()?.unwrap_or(0.5);
    }
    let gpu = illum_gpu::Gpu::new()?;
    let t0 = Instant::now();
    let mut raster = illum_gpu::Raster::new(&gpu, &scene)?;
    let setup = t0.elapsed().as_secs_f64();
    raster.draw();
    raster.wait()?; // warm-up: shader compilation on first use
    let mut times = Vec::new();
    for _ in 0..frames {
        let t = Instant::now();
        raster.invalidate_shadows();
        raster.draw();
        raster.wait()?;
        times.push(t.elapsed().as_secs_f64());
    }
    let t = Instant::now();
    let _img = raster.render()?;
    let with_readback = t.elapsed().as_secs_f64();
    // Frames as the viewer draws them while the camera moves: shadow maps kept.
    let mut cached = Vec::new();
    for _ in 0..frames.min(5) {
        let t = Instant::now();
        raster.draw();
        raster.wait()?;
        cached.push(t.elapsed().as_secs_f64());
    }
    let cached = cached.iter().sum::<f64>() / cached.len().max(1) as f64;
    // The same frames without the shadow passes (and lookups), to show their share.
    let mut frame = raster.frame;
    frame.flags &= !illum_gpu::raster::FLAG_SHADOWS;
    raster.update_frame(frame);
    let mut no_shadow = Vec::new();
    for _ in 0..frames.min(5) {
        let t = Instant::now();
        raster.draw();
        raster.wait()?;
        no_shadow.push(t.elapsed().as_secs_f64());
    }
    let no_shadow = no_shadow.iter().sum::<f64>() / no_shadow.len().max(1) as f64;
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    let best = times.iter().cloned().fold(f64::INFINITY, f64::min);
    println!(
        "{which}: {}×{} samples {} on {}: setup {:.1} ms; frame mean {:.2} ms (best {:.2} ms, {:.1} fps) over {frames}; with read-back {:.1} ms; shadow maps kept {:.2} ms; without shadows {:.2} ms; {} triangles",
        scene.render.width,
        scene.render.height,
        scene.render.samples,
        gpu.adapter_name,
        setup * 1e3,
        mean * 1e3,
        best * 1e3,
        1.0 / mean,
        with_readback * 1e3,
        cached * 1e3,
        no_shadow * 1e3,
        scene.triangle_count()
    );
    Ok(())
}
