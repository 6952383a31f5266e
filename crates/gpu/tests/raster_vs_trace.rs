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

mod common;
use common::{edge_mask, prepare};

/// Renders with both engines and returns (fraction of unmasked pixels within tolerance,
/// worst unmasked difference, masked fraction).
fn compare(name: &str, scene: &Scene, gpu: &illum_gpu::Gpu) -> (f64, f32, f64) {
    let world = World::new(scene);
    let trace = illum_cpu::render(scene, &world, &RenderOptions::default()).expect("trace").image;
    let raster = illum_gpu::Raster::new(gpu, scene).expect("raster").render().expect("render");
    let mask = edge_mask(scene, &world, &trace);
    let (mut ok, mut n, mut worst) = (0usize, 0usize, 0f32);
    let mut diff = Image::new(scene.render.width, scene.render.height);
    for (i, &masked) in mask.iter().enumerate() {
        if masked {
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
        let _ = illum_core::image::save(
            &trace,
            &dir.join(format!("{name}-trace.png")),
            scene.render.exposure,
            scene.render.tonemap,
        );
        let _ = illum_core::image::save(&diff, &dir.join(format!("{name}-diff.png")), 0.0, scene.render.tonemap);
        let _ = illum_core::image::save(
            &raster,
            &dir.join(format!("{name}-raster.png")),
            scene.render.exposure,
            scene.render.tonemap,
        );
    }
    let masked = mask.iter().filter(|&&m| m).count() as f64 / mask.len() as f64;
    let frac = ok as f64 / n.max(1) as f64;
    eprintln!(
        "{name}: {:.3} % of {n} unmasked pixels within 1e-3 (worst {worst:e}); {:.2} % masked",
        100.0 * frac,
        100.0 * masked
    );
    (frac, worst, masked)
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

#[test]
fn raster_matches_trace_with_a_gltf_light_range() {
    // KHR_lights_punctual's range window, E × clamp(1 − (d/range)⁴, 0, 1), on the key light
    // and the spot: the falloff crosses the floor and the spheres.
    let mut s = prepare(illum_core::demo::load("spheres").expect("demo"), 320, 180);
    s.lights[0].range = Some(8.0);
    s.lights[1].range = Some(5.0);
    check("spheres-range", s);
}
