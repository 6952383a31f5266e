//! Scale-aware ray offsets: the same scene scaled by 10⁻³ and by 10⁴ renders the same image
//! as the unscaled one (no shadow acne, no light leaking through contacts). Lengths scale by s,
//! point and spot powers by s² (so that E = Φ/(4πr²) is unchanged), irradiances stay.

use glam::Vec3;
use illum_core::light::LightKind;
use illum_core::scene::Shape;
use illum_cpu::{render, RenderOptions, World};

fn scaled(mut s: illum_core::Scene, k: f32) -> illum_core::Scene {
    s.camera.position *= k;
    s.camera.look_at *= k;
    for o in &mut s.objects {
        match &mut o.shape {
            Shape::Sphere { center, radius } => {
                *center *= k;
                *radius *= k;
            }
            Shape::Plane { point, .. } => *point *= k,
            Shape::Quad { corner, edge1, edge2 } => {
                *corner *= k;
                *edge1 *= k;
                *edge2 *= k;
            }
            Shape::Mesh(_) => unreachable!("the test scene has no meshes"),
        }
    }
    for l in &mut s.lights {
        match &mut l.kind {
            LightKind::Point { position, power } | LightKind::Spot { position, power, .. } => {
                *position *= k;
                *power *= k * k;
            }
            LightKind::Directional { .. } => {}
        }
    }
    s.ambient.occlusion_distance *= k;
    s
}

#[test]
fn scenes_scaled_by_1e_minus_3_and_1e4_render_the_same_image() {
    let mut base = illum_core::demo::load("spheres").unwrap();
    base.render.width = 192;
    base.render.height = 108;
    base.render.samples = 1;
    base.ambient.occlusion_samples = 8;
    base.ambient.occlusion_distance = 0.5;
    let img = |s: &illum_core::Scene| render(s, &World::new(s), &RenderOptions::default()).unwrap().image;
    let reference = img(&base);
    for k in [1e-3f32, 1e4] {
        let other = img(&scaled(base.clone(), k));
        let mut off = 0;
        for (a, b) in reference.pixels.iter().zip(&other.pixels) {
            // f32 rounding of scaled positions moves silhouettes and shadow edges by a hair;
            // acne or a leak would change whole regions.
            if (*a - *b).abs().max_element() > 1e-3 * a.max_element().max(1e-2) + 1e-5 {
                off += 1;
            }
        }
        let frac = off as f64 / reference.pixels.len() as f64;
        assert!(frac < 0.005, "scale {k}: {off} pixels ({:.3} %) differ", 100.0 * frac);
        let mean = |i: &illum_core::image::Image| i.mean();
        let (ma, mb): (Vec3, Vec3) = (mean(&reference), mean(&other));
        assert!((ma - mb).abs().max_element() < 1e-3 * ma.max_element(), "scale {k}: mean {ma} vs {mb}");
    }
}
