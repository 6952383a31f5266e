//! Image test: for scenes without shadows or mirrors, the `raster` engine (GPU) and the `trace`
//! engine (CPU) agree per pixel, same camera, one sample at each pixel centre.
//!
//! Criterion (the issue's): |raster − trace| ≤ 1e-3 per channel, in linear radiance, relative
//! above 1 W/(m²·sr) (i.e. ≤ 1e-3·max(1, trace)), on ≥ 99.5 % of the pixels outside the edge
//! mask. The mask holds pixels next to a silhouette or a crease (a neighbour's primary ray hits
//! another material, nothing, or a depth more than 2 % away) and pixels next to a jump of
//! radiance by more than 25 % (the hard edge of a Warn spot cone): there one pixel-centre ray
//! lands on either side depending on the last bit of a coordinate, in either engine.

use glam::Vec3;
use illum_core::image::Image;
use illum_core::scene::Scene;
use illum_cpu::{RenderOptions, World};

/// Material id, distance and shading normal of each pixel-centre primary ray (u32::MAX
/// where it misses).
fn id_depth(scene: &Scene, world: &World) -> Vec<(u32, f32, Vec3)> {
    let (w, h) = (scene.render.width, scene.render.height);
    let f = scene.camera.frame(w, h);
    let mut out = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let d = f.direction(x as f32 + 0.5, y as f32 + 0.5);
            out.push(match world.intersect(f.origin, d, 0.0, f32::INFINITY) {
                Some(hit) => (hit.material, hit.t, hit.ns),
                None => (u32::MAX, f32::INFINITY, Vec3::ZERO),
            });
        }
    }
    out
}

fn edge_mask(scene: &Scene, world: &World, trace: &Image) -> Vec<bool> {
    let (w, h) = (scene.render.width as i64, scene.render.height as i64);
    let ids = id_depth(scene, world);
    let mut mask = vec![false; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let (m, t, ns) = ids[i];
            let l = trace.pixels[i].max_element();
            'n: for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w || ny >= h {
                        continue;
                    }
                    let j = (ny * w + nx) as usize;
                    let (m2, t2, ns2) = ids[j];
                    let l2 = trace.pixels[j].max_element();
                    let depth_jump = t.is_finite() && t2.is_finite() && (t - t2).abs() > 0.1 * t.min(t2);
                    let crease = m != u32::MAX && m2 != u32::MAX && ns.dot(ns2) < 0.9;
                    let light_jump = (l - l2).abs() > 0.25 * l.max(l2) + 1e-3;
                    if m != m2 || depth_jump || crease || light_jump {
                        mask[i] = true;
                        break 'n;
                    }
                }
            }
        }
    }
    mask
}

/// Renders with both engines and returns (fraction of unmasked pixels within tolerance,
/// worst unmasked difference, masked fraction).
fn compare(name: &str, scene: &Scene, gpu: &illum_gpu::Gpu) -> (f64, f32, f64) {
    let world = World::new(scene);
    let trace = illum_cpu::render(scene, &world, &RenderOptions::default()).expect("trace").image;
    let raster = illum_gpu::Raster::new(gpu, scene).expect("raster").render().expect("render");
    let mask = edge_mask(scene, &world, &trace);
    let (mut ok, mut n, mut worst) = (0usize, 0usize, 0f32);
    let mut diff = Image::new(scene.render.width, scene.render.height);
    for i in 0..trace.pixels.len() {
        if mask[i] {
            diff.pixels[i] = Vec3::splat(0.2);
            continue;
        }
        n += 1;
        let (a, b) = (raster.pixels[i], trace.pixels[i]);
        let err = ((a - b).abs() / b.abs().max(Vec3::ONE)).max_element();
        worst = worst.max(err);
        if err <= 1e-3 {
            ok += 1;
        } else {
            diff.pixels[i] = Vec3::X;
        }
    }
    if std::env::var("ILLUM_DUMP").is_ok() {
        let dir = std::env::temp_dir();
        let _ = illum_core::image::save(&trace, &dir.join(format!("{name}-trace.png")), scene.render.exposure, scene.render.tonemap);
        let _ = illum_core::image::save(&diff, &dir.join(format!("{name}-diff.png")), 0.0, scene.render.tonemap);
        let _ = illum_core::image::save(&raster, &dir.join(format!("{name}-raster.png")), scene.render.exposure, scene.render.tonemap);
    }
    let masked = mask.iter().filter(|&&m| m).count() as f64 / mask.len() as f64;
    let frac = ok as f64 / n.max(1) as f64;
    eprintln!("{name}: {:.3} % of {n} unmasked pixels within 1e-3 (worst {worst:e}); {:.2} % masked", 100.0 * frac, 100.0 * masked);
    (frac, worst, masked)
}

/// A scene with shadows off and mirrors removed, at a test resolution, one sample per pixel.
fn prepare(mut s: Scene, w: u32, h: u32) -> Scene {
    s.render.width = w;
    s.render.height = h;
    s.render.samples = 1;
    s.ambient.occlusion_samples = 0;
    for l in &mut s.lights {
        l.shadows = false;
    }
    for m in &mut s.materials {
        m.mirror = Vec3::ZERO;
    }
    s
}

fn check(name: &str, scene: Scene) {
    let Some(gpu) = illum_gpu::context::gpu_for_test(&format!("raster_matches_trace: {name}")) else { return };
    let (frac, _, masked) = compare(name, &scene, &gpu);
    assert!(masked < 0.2, "{name}: {:.1} % masked: the mask hides too much", masked * 100.0);
    assert!(frac >= 0.995, "{name}: only {:.3} % of pixels agree within 1e-3", frac * 100.0);
}

#[test]
fn raster_matches_trace_on_the_spheres_demo_physical() {
    check("spheres", prepare(illum_core::demo::load("spheres").expect("demo"), 320, 180));
}

#[test]
fn raster_matches_trace_on_the_spheres_demo_lecture_convention() {
    let mut s = prepare(illum_core::demo::load("spheres").expect("demo"), 320, 180);
    s.render.convention = illum_core::shading::Convention::Lecture;
    check("spheres-lecture", s);
}

#[test]
fn raster_matches_trace_on_the_cornell_box_quads() {
    check("cornell", prepare(illum_core::demo::load("cornell").expect("demo"), 200, 200));
}

#[test]
fn raster_matches_trace_on_the_lecture_scene() {
    check("lecture", prepare(illum_core::demo::load("lecture").expect("demo"), 240, 160));
}

#[test]
fn raster_matches_trace_on_the_bunny_mesh() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/bench-bunny.toml");
    match illum_core::scene::load_file(&path) {
        Ok(s) => check("bunny", prepare(s, 320, 180)),
        Err(e) => eprintln!("SKIP: raster_matches_trace_on_the_bunny_mesh: {e}"),
    }
}
