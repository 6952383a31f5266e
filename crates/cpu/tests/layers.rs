//! `--layers`: the additive layers sum to the beauty image per pixel, and that beauty is the
//! image the engine renders without layers (so no term is lost or counted twice).

use illum_core::scene::Engine;
use illum_cpu::layers::{render_layers, ADDITIVE};
use illum_cpu::{render, RenderOptions, World};

fn check(mut s: illum_core::Scene, what: &str) {
    s.render.width = 96;
    s.render.height = 54;
    let w = World::new(&s);
    let opts = RenderOptions::default();
    let plain = render(&s, &w, &opts).unwrap().image;
    let lo = render_layers(&s, &w, &opts).unwrap();
    let get = |n: &str| lo.layers.iter().find(|l| l.name == n);
    for (i, (b, p)) in lo.beauty.pixels.iter().zip(&plain.pixels).enumerate() {
        let sum = ADDITIVE
            .iter()
            .filter_map(|n| get(n))
            .map(|l| l.image.pixels[i])
            .fold(illum_core::glam::Vec3::ZERO, |a, x| a + x);
        // The beauty with layers is their sum (f32 rounding of the summation order only).
        assert!(
            (sum - *b).abs().max_element() <= 1e-6 * b.abs().max_element().max(1.0),
            "{what} pixel {i}: {sum} vs {b}"
        );
        // …and equals the image rendered without layers: same samples, same terms.
        let tol = 1e-4 * p.abs().max_element() + 1e-6;
        assert!((*b - *p).abs().max_element() <= tol, "{what} pixel {i}: layers {b} vs plain {p}");
    }
    for l in &lo.layers {
        assert!(l.image.pixels.iter().all(|p| p.x.is_finite() || l.name == "depth"), "{what}: {} has NaN/Inf", l.name);
    }
}

#[test]
fn trace_layers_sum_to_the_beauty_image() {
    let mut s = illum_core::demo::load("spheres").unwrap();
    s.ambient.occlusion_samples = 4;
    s.ambient.occlusion_distance = 1.0;
    s.render.samples = 2;
    check(s, "spheres/trace");
    let mut g = illum_core::demo::load("global").unwrap();
    g.render.samples = 1;
    g.render.light_samples = 4;
    check(g, "global/trace");
}

#[test]
fn path_layers_sum_to_the_beauty_image() {
    let mut s = illum_core::demo::load("global").unwrap();
    s.render.engine = Engine::Path;
    s.render.samples = 4;
    check(s, "global/path");
    let mut m = illum_core::demo::load("spheres").unwrap();
    m.render.engine = Engine::Path;
    m.render.convention = illum_core::shading::Convention::Physical;
    m.ambient.irradiance = illum_core::scene::AmbientIrradiance::Value(0.0);
    m.render.samples = 2;
    check(m, "spheres/path");
}
