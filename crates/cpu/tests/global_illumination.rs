//! The `path` engine (and `trace` with the "auto" ambient term) against closed forms of
//! global illumination, plus statistical comparisons and a NaN/Inf guard.

mod common;

use common::*;
use glam::DVec3;
use illum_cpu::path::PathTracer;
use illum_cpu::trace::Tracer;
use illum_cpu::World;
use std::f64::consts::PI;

/// Camera and point light Φ at the centre of a closed sphere of radius R, Lambert ρ inside.
fn integrating_sphere(engine: &str, ambient: &str, size: u32) -> String {
    format!(
        r#"
[render]
width = {size}
height = {size}
engine = "{engine}"
max_depth = 40
seed = 5
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov = 90
[ambient]
irradiance = {ambient}
[[material]]
name = "wall"
diffuse = [0.5, 0.5, 0.5]
[[object]]
type = "sphere"
center = [0, 0, 0]
radius = 2
material = "wall"
[[light]]
type = "point"
position = [0, 0, 0]
power = 100
"#
    )
}

/// L = (ρ/π)·Φ/(4πR²)/(1 − ρ) with ρ = 0.5, Φ = 100 W, R = 2.
fn integrating_sphere_radiance() -> f64 {
    let (rho, phi, r) = (0.5, 100.0, 2.0);
    rho / PI * phi / (4.0 * PI * r * r) / (1.0 - rho)
}

#[test]
fn path_integrating_sphere_matches_closed_form() {
    let s = scene(&integrating_sphere("path", "0", 12));
    let w = World::new(&s);
    let stats = pixel_stats(&s, &PathTracer::new(&s, &w), 2048);
    let expect = integrating_sphere_radiance();
    let mean = stats.iter().map(|p| p.0.x).sum::<f64>() / stats.len() as f64;
    let rel = (mean - expect) / expect;
    eprintln!("integrating sphere, path: image mean {mean:.6}, closed form {expect:.6}, relative error {rel:+.2e}");
    // Image mean within 1 % (the issue's bound).
    assert!(rel.abs() < 0.01, "mean {mean} vs {expect}");
    // Per pixel: z-test of each pixel's mean against its own standard error, all pixels at
    // family-wise level 1 % (Bonferroni), and each pixel within 1 % too.
    let zc = z_critical(stats.len());
    for (k, (m, v)) in stats.iter().enumerate() {
        let z = (m.x - expect) / v.x.sqrt();
        assert!(z.abs() < zc, "pixel {k}: {} ± {}, z = {z:.2} beyond {zc:.2}", m.x, v.x.sqrt());
    }
}

#[test]
fn trace_auto_ambient_integrating_sphere_matches_closed_form() {
    // Direct ρ/π·E + ambient (ρa/π)·E_a with E_a = (Φ/A)·ρ/(1 − ρ): exact for this enclosure.
    let s = scene(&integrating_sphere("trace", "\"auto\"", 16));
    let img = render_scene(&s, 0);
    let expect = integrating_sphere_radiance();
    let mut worst = 0.0f64;
    for j in 0..16 {
        for i in 0..16 {
            let rel = ((img.get(i, j).x as f64 - expect) / expect).abs();
            worst = worst.max(rel);
        }
    }
    eprintln!("integrating sphere, trace + auto: worst pixel relative error {worst:.2e}");
    assert!(worst < 0.005, "worst relative error {worst}");
}

#[test]
fn path_furnace_converges_to_le_over_one_minus_rho() {
    // Inside a closed sphere (flip: emitting inwards) of L_e = 0.5 and ρ = 0.8 every path
    // sees L = L_e·(1 + ρ + ρ² + …) = L_e/(1 − ρ) = 2.5. Up to 3 bounces every path carries
    // exactly that series (MIS of two exact strategies); the noise is Russian roulette's, and
    // 2^18 paths per pixel keep its standard error near 0.15 % (measured), so 1 % is > 6
    // standard errors even for the worst of 16 pixels.
    let s = scene(
        r#"
[render]
width = 4
height = 4
engine = "path"
max_depth = 200
seed = 9
[camera]
position = [0.3, -0.2, 0.1]
look_at = [0, 0, -1]
fov = 120
[[material]]
name = "glow"
diffuse = [0.8, 0.8, 0.8]
emission = [0.5, 0.5, 0.5]
[[object]]
type = "sphere"
center = [0, 0, 0]
radius = 1
flip = true
material = "glow"
"#,
    );
    let w = World::new(&s);
    let stats = pixel_stats(&s, &PathTracer::new(&s, &w), 262_144);
    let expect = 0.5 / (1.0 - 0.8);
    let mut worst = 0.0f64;
    let zc = z_critical(stats.len());
    for (k, (m, v)) in stats.iter().enumerate() {
        let rel = (m.x - expect) / expect;
        worst = worst.max(rel.abs());
        // Every pixel within 1 % (the issue's bound), and consistent with its own noise.
        assert!(rel.abs() < 0.01, "pixel {k}: {} vs {expect} (relative {rel:+.4})", m.x);
        let z = (m.x - expect) / v.x.sqrt();
        assert!(z.abs() < zc, "pixel {k}: z = {z:.2} beyond {zc:.2}");
    }
    eprintln!("furnace: worst pixel relative error {worst:.2e}");
}

/// Point, spot and directional lights and two area lights (a quad, a sphere) over Lambert,
/// Phong and Blinn-Phong surfaces.
const DIRECT_SCENE: &str = r#"
[render]
width = 20
height = 14
max_depth = 1
light_samples = 4
seed = 3
[camera]
position = [0, 1.6, 4.5]
look_at = [0, 0.5, 0]
fov = 45
[[material]]
name = "floor"
diffuse = [0.6, 0.6, 0.6]
[[material]]
name = "phong"
model = "phong"
diffuse = [0.3, 0.1, 0.1]
specular = [0.5, 0.5, 0.5]
shininess = 20
[[material]]
name = "blinn"
model = "blinn-phong"
diffuse = [0.1, 0.3, 0.1]
specular = [0.6, 0.6, 0.6]
shininess = 60
[[material]]
name = "lamp"
diffuse = [0, 0, 0]
emission = [4, 4, 4]
[[object]]
type = "quad"
corner = [-3, 0, 3]
edge1 = [6, 0, 0]
edge2 = [0, 0, -6]
material = "floor"
[[object]]
type = "sphere"
center = [-0.7, 0.6, 0]
radius = 0.6
material = "phong"
[[object]]
type = "sphere"
center = [0.7, 0.6, 0]
radius = 0.6
material = "blinn"
[[object]]
type = "quad"
corner = [-0.8, 1.7, -0.6]
edge1 = [1.6, 0, 0]
edge2 = [0, 0, 0.8]
material = "lamp"
[[object]]
type = "sphere"
center = [1.5, 0.35, 0.9]
radius = 0.35
material = "lamp"
[[light]]
type = "point"
position = [1.5, 2.5, 2]
power = 40
[[light]]
type = "spot"
position = [-1.5, 2.5, 1]
direction = [0.5, -1, -0.3]
cutoff = 30
exponent = 2
power = 60
[[light]]
type = "directional"
direction = [-0.3, -1, -0.4]
irradiance = 0.8
color = [0.9, 0.9, 1.0]
"#;

#[test]
fn path_direct_only_equals_trace_z_test() {
    let mut s = scene(DIRECT_SCENE);
    let w = World::new(&s);
    let t = pixel_stats(&s, &Tracer::new(&s, &w), 1024);
    s.render.engine = illum_core::scene::Engine::Path;
    let p = pixel_stats(&s, &PathTracer::new(&s, &w), 8192);
    let zc = z_critical(3 * t.len());
    let (mut worst, mut lit) = (0.0f64, 0);
    for (k, ((mt, vt), (mp, vp))) in t.iter().zip(&p).enumerate() {
        for c in 0..3 {
            // Where only delta lights reach, both are deterministic and agree to f32 rounding
            // (relative 1e-5 of the value, added to the variance as a floor).
            let var = vt[c] + vp[c] + (1e-5 * mt[c].abs()).powi(2);
            let d = mp[c] - mt[c];
            if var == 0.0 {
                assert_eq!(d, 0.0, "pixel {k} channel {c}");
                continue;
            }
            let z = d / var.sqrt();
            if vt[c] + vp[c] > (1e-4 * mt[c].abs()).powi(2) {
                lit += 1;
            }
            worst = worst.max(z.abs());
            if z.abs() > 3.0 {
                eprintln!(
                    "  |z| > 3: pixel {k} channel {c}: path {:.5} ± {:.5} vs trace {:.5} ± {:.5}, z = {z:.2}",
                    mp[c],
                    vp[c].sqrt(),
                    mt[c],
                    vt[c].sqrt()
                );
            }
            assert!(
                z.abs() < zc,
                "pixel {k} channel {c}: path {} ± {} vs trace {} ± {}: z = {z:.2} beyond {zc:.2}",
                mp[c],
                vp[c].sqrt(),
                mt[c],
                vt[c].sqrt()
            );
        }
    }
    eprintln!("path (max_depth 1) vs trace: {lit} noisy pixel channels, worst |z| {worst:.2} (critical {zc:.2})");
    assert!(lit > 100, "only {lit} pixel channels had noise: the area light is not being sampled");
}

#[test]
fn path_never_returns_nan_or_inf_on_degenerate_geometry() {
    // Grazing camera along the floor, a light on the floor and one inside a sphere, a tiny
    // emissive sphere, a sliver quad, exponents 0 and 10⁴, a mirror, an emitter seen edge-on,
    // a point light at the camera, a spot on the floor with an 89° cone. pixel_stats asserts
    // every sample is finite. (The spot's exponent stays moderate: Warn's on-axis factor
    // (1/cos θ)^n is 57^n at θ = 89°, beyond f32 for n ≳ 22: that is the model, not a bug.)
    let s = scene(
        r#"
[render]
width = 24
height = 16
engine = "path"
max_depth = 8
background = [0.2, 0.2, 0.2]
[camera]
position = [0, 0.0001, 4]
look_at = [0, 0.0001, 0]
fov = 60
[[material]]
name = "floor"
model = "phong"
diffuse = [0.5, 0.5, 0.5]
specular = [0.5, 0.5, 0.5]
shininess = 0
[[material]]
name = "sharp"
model = "blinn-phong"
diffuse = [0.0, 0.0, 0.0]
specular = [1, 1, 1]
shininess = 10000
[[material]]
name = "mirror"
diffuse = [0, 0, 0]
mirror = [1, 1, 1]
[[material]]
name = "lamp"
emission = [5, 5, 5]
[[object]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "floor"
[[object]]
type = "sphere"
center = [0.5, 0.3, 0]
radius = 0.3
material = "sharp"
[[object]]
type = "sphere"
center = [-0.2, 0.00001, 1]
radius = 0.00001
material = "lamp"
[[object]]
type = "quad"
corner = [-1, 0, -1]
edge1 = [2, 0.000001, 0]
edge2 = [0, 0.5, 0.000001]
material = "mirror"
[[object]]
type = "quad"
corner = [-0.5, 0.2, 0.5]
edge1 = [1, 0, 0]
edge2 = [0, 0.0001, 0]
material = "lamp"
[[light]]
type = "point"
position = [0, 0, 0.5]
power = 10
[[light]]
type = "point"
position = [0.5, 0.3, 0]
power = 10
[[light]]
type = "point"
position = [0, 0.0001, 4]
power = 10
[[light]]
type = "spot"
position = [0.3, 0, 0.2]
direction = [0, 1, 0]
cutoff = 89
exponent = 5
power = 10
[[light]]
type = "directional"
direction = [1, -0.00001, 0]
irradiance = 1
"#,
    );
    let w = World::new(&s);
    let stats = pixel_stats(&s, &PathTracer::new(&s, &w), 64);
    assert!(stats.iter().all(|(m, v)| m.is_finite() && v.is_finite()));
    let t = pixel_stats(&s, &Tracer::new(&s, &w), 4);
    assert!(t.iter().all(|(m, _)| m.is_finite()));
    let _ = DVec3::ZERO;
}

#[test]
fn path_image_is_identical_on_one_and_two_threads() {
    // Reproducible from the seed: every random number comes from (seed, pixel, sample).
    let mut s = scene(DIRECT_SCENE);
    s.render.engine = illum_core::scene::Engine::Path;
    s.render.max_depth = 6;
    s.render.samples = 4;
    let a = render_scene(&s, 1);
    let b = render_scene(&s, 2);
    for y in 0..s.render.height {
        for x in 0..s.render.width {
            assert_eq!(
                a.get(x, y).to_array().map(f32::to_bits),
                b.get(x, y).to_array().map(f32::to_bits),
                "({x}, {y})"
            );
        }
    }
}
