//! The raster engine's layers (`illum render --engine raster --layers`): emission + ambient +
//! diffuse + specular + mirror is the beauty, and each layer is the trace engine's layer of the
//! same name (same criterion as tests/raster_vs_trace.rs: within 1e-3 on ≥ 99.5 % of the
//! pixels outside the edge mask; shadows off, mirrors on).

use glam::Vec3;
use illum_cpu::{RenderOptions, World};

mod common;
use common::edge_mask;

/// The `spheres` demo at 320×180, one sample per pixel, shadows on or off (mirrors kept).
fn spheres(shadows: bool) -> illum_core::scene::Scene {
    let mut scene = illum_core::demo::load("spheres").expect("demo");
    (scene.render.width, scene.render.height, scene.render.samples) = (320, 180, 1);
    for l in &mut scene.lights {
        l.shadows &= shadows;
    }
    scene
}

#[test]
fn raster_layers_sum_to_the_beauty_and_match_the_trace_layers() {
    let Some(gpu) = illum_gpu::context::gpu_for_test("raster_layers_sum_to_the_beauty_and_match_the_trace_layers")
    else {
        return;
    };
    let scene = spheres(false);
    let mut r = illum_gpu::Raster::for_layers(&gpu, &scene).expect("raster");
    let beauty = r.render().expect("render");
    let (sum, layers) = r.render_layers().expect("layers");
    let worst_sum = beauty
        .pixels
        .iter()
        .zip(&sum.pixels)
        .map(|(a, b)| ((*a - *b).abs() / a.abs().max(Vec3::ONE)).max_element())
        .fold(0.0f32, f32::max);
    eprintln!("layers: |sum − beauty| ≤ {worst_sum:e} (relative above 1)");
    assert!(worst_sum <= 1e-5, "the layers do not sum to the beauty: {worst_sum:e}");
    // The frame is restored: the next render is the beauty again.
    let again = r.render().expect("render");
    assert_eq!(again.pixels, beauty.pixels);

    let world = World::new(&scene);
    let trace = illum_cpu::layers::render_layers(&scene, &world, &RenderOptions::default()).expect("trace layers");
    let mask = edge_mask(&scene, &world, &trace.beauty);
    for (name, img) in &layers {
        let t = &trace.layers.iter().find(|l| l.name == *name).expect("the trace engine has the layer").image;
        let (mut n, mut ok, mut worst) = (0usize, 0usize, 0f32);
        for (i, &masked) in mask.iter().enumerate() {
            if masked {
                continue;
            }
            n += 1;
            let (a, b) = (img.pixels[i], t.pixels[i]);
            // Equal values (a depth of +inf where both miss, too) agree exactly.
            let err = if a == b { 0.0 } else { ((a - b).abs() / b.abs().max(Vec3::ONE)).max_element() };
            worst = worst.max(err);
            ok += (err <= 1e-3) as usize;
        }
        let frac = ok as f64 / n.max(1) as f64;
        eprintln!("layer {name}: {:.3} % of {n} pixels within 1e-3 of trace (worst {worst:e})", 100.0 * frac);
        assert!(frac >= 0.995, "layer {name}: only {:.3} % agree", 100.0 * frac);
    }
}

/// The auxiliary `shadow` layer with shadows on: the blocked fraction of the lights facing the
/// surface from the shadow maps agrees with trace's shadow rays except in a band along shadow
/// edges (PCF penumbrae and shadow-map texels); albedo, normal and depth are unaffected.
#[test]
fn raster_shadow_layer_matches_the_traced_one_outside_shadow_edges() {
    let Some(gpu) = illum_gpu::context::gpu_for_test("raster_shadow_layer_matches_the_traced_one_outside_shadow_edges")
    else {
        return;
    };
    let scene = spheres(true);
    let (_, layers) = illum_gpu::Raster::for_layers(&gpu, &scene).expect("raster").render_layers().expect("layers");
    let world = World::new(&scene);
    let trace = illum_cpu::layers::render_layers(&scene, &world, &RenderOptions::default()).expect("trace layers");
    let mask = edge_mask(&scene, &world, &trace.beauty);
    let get = |v: &[(&str, illum_core::image::Image)], n: &str| v.iter().find(|l| l.0 == n).expect("layer").1.clone();
    let r = get(&layers, "shadow");
    let t = &trace.layers.iter().find(|l| l.name == "shadow").expect("trace shadow").image;
    // Counted over the pixels either engine puts in some shadow, so that an all-zero layer
    // cannot pass.
    let (mut n, mut ok) = (0usize, 0usize);
    for (i, &masked) in mask.iter().enumerate() {
        if masked || (r.pixels[i].x == 0.0 && t.pixels[i].x == 0.0) {
            continue;
        }
        n += 1;
        ok += ((r.pixels[i].x - t.pixels[i].x).abs() <= 1e-3) as usize;
    }
    let frac = ok as f64 / n.max(1) as f64;
    eprintln!("shadow layer: {:.3} % of the {n} pixels in some shadow within 1e-3 of trace", 100.0 * frac);
    assert!(n > 500, "the scene must have shadows to compare: {n} pixels");
    assert!(frac >= 0.9, "shadow layer: only {:.3} % agree", 100.0 * frac);
}
