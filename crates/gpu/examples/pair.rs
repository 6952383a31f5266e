//! Renders a scene with `raster` and `trace` side by side: `cargo run --release -p illum-gpu
//! --example pair -- [scene.toml|demo-name] out-prefix [width height]` writes
//! out-prefix-raster.png and out-prefix-trace.png and prints both times.

use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let which = args.first().map(String::as_str).unwrap_or("spheres");
    let prefix = args.get(1).map(String::as_str).unwrap_or("pair");
    let mut scene = if which.ends_with(".toml") || which.ends_with(".json") {
        illum_core::scene::load_file(std::path::Path::new(which))?
    } else {
        illum_core::demo::load(which)?
    };
    if let (Some(w), Some(h)) = (args.get(2), args.get(3)) {
        scene.render.width = w.parse()?;
        scene.render.height = h.parse()?;
    }
    let r = &scene.render;
    let t = Instant::now();
    let raster = illum_gpu::render(&scene)?;
    let tr = t.elapsed().as_secs_f64();
    illum_core::image::save(
        &raster.image,
        std::path::Path::new(&format!("{prefix}-raster.png")),
        r.exposure,
        r.tonemap,
    )?;
    let t = Instant::now();
    let world = illum_cpu::World::new(&scene);
    let trace = illum_cpu::render(&scene, &world, &Default::default())?;
    let tt = t.elapsed().as_secs_f64();
    illum_core::image::save(&trace.image, std::path::Path::new(&format!("{prefix}-trace.png")), r.exposure, r.tonemap)?;
    println!(
        "{which} {}×{} {} spp: raster {tr:.3} s on {}, trace {tt:.3} s",
        r.width, r.height, r.samples, raster.adapter
    );
    Ok(())
}
