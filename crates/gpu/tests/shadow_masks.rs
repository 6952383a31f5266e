//! Shadow test: with shadows on, the pixels each engine shadows agree except within a 2-pixel
//! band around the trace engine's shadow outlines (and at silhouettes, as in the image test;
//! within 2 pixels of the image border the band is counted as reaching outside the image).
//!
//! For each light alone (no ambient, no mirrors), a pixel is "shadowed" where the radiance with
//! shadows is below half the radiance without (S < 0.5; the trace engine's S is 0 or 1, the
//! raster engine's PCF gives fractions across a ~2-texel penumbra).

use illum_core::image::Image;
use illum_core::scene::Scene;
use illum_cpu::{RenderOptions, World};

mod common;
use common::{edge_mask, prepare};

fn shadowed(on: &Image, off: &Image) -> Vec<bool> {
    on.pixels
        .iter()
        .zip(&off.pixels)
        .map(|(a, b)| b.max_element() > 1e-6 && a.max_element() < 0.5 * b.max_element())
        .collect()
}

fn raster(gpu: &illum_gpu::Gpu, s: &Scene) -> Image {
    illum_gpu::Raster::new(gpu, s).expect("raster").render().expect("render")
}

fn trace(s: &Scene) -> Image {
    illum_cpu::render(s, &World::new(s), &RenderOptions::default()).expect("trace").image
}

fn check(name: &str, base: Scene) {
    let Some(gpu) = illum_gpu::context::gpu_for_test(&format!("shadow masks: {name}")) else { return };
    let base = prepare(base, 320, 180);
    let (w, h) = (base.render.width as i64, base.render.height as i64);
    for i in 0..base.lights.len() {
        let mut off = base.clone();
        off.ambient.irradiance = illum_core::scene::AmbientIrradiance::Value(0.0);
        off.lights = vec![base.lights[i].clone()];
        let mut on = off.clone();
        on.lights[0].shadows = true;
        let trace_on = trace(&on);
        let (t_mask, r_mask) = (shadowed(&trace_on, &trace(&off)), shadowed(&raster(&gpu, &on), &raster(&gpu, &off)));
        let edges = edge_mask(&on, &World::new(&on), &trace_on);
        let (mut bad, mut band, mut shadowed_px) = (0usize, 0usize, 0usize);
        for y in 0..h {
            for x in 0..w {
                let k = (y * w + x) as usize;
                shadowed_px += t_mask[k] as usize;
                if t_mask[k] == r_mask[k] {
                    continue;
                }
                // Within 2 pixels of the trace mask's outline, or of a silhouette?
                let mut near_outline = false;
                for dy in -2..=2 {
                    for dx in -2..=2 {
                        let (nx, ny) = (x + dx, y + dy);
                        if nx >= 0 && ny >= 0 && nx < w && ny < h {
                            let j = (ny * w + nx) as usize;
                            near_outline |= t_mask[j] != t_mask[k] || edges[j];
                        } else {
                            // The outline may pass just outside the image: unknown, so in the band.
                            near_outline = true;
                        }
                    }
                }
                if near_outline {
                    band += 1;
                } else {
                    bad += 1;
                    eprintln!("  {name} light {i} ({x}, {y}): trace shadowed {} raster {}", t_mask[k], r_mask[k]);
                }
            }
        }
        eprintln!(
            "{name} light {i} ({}): {shadowed_px} shadowed pixels; {band} differ within the band, {bad} outside",
            base.lights[i].type_name()
        );
        assert_eq!(bad, 0, "{name} light {i}: {bad} pixels disagree outside the 2-pixel band");
    }
}

#[test]
fn shadow_masks_agree_with_trace_on_the_spheres_demo() {
    check("spheres", illum_core::demo::load("spheres").expect("demo"));
}

#[test]
fn shadow_masks_agree_with_trace_on_the_cornell_box() {
    check("cornell", illum_core::demo::load("cornell").expect("demo"));
}

#[test]
fn shadow_masks_agree_with_trace_on_the_bunny() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/bench-bunny.toml");
    match illum_core::scene::load_file(&path) {
        Ok(s) => check("bunny", s),
        Err(e) => eprintln!("SKIP: shadow_masks_agree_with_trace_on_the_bunny: {e}"),
    }
}
