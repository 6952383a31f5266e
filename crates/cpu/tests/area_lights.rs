//! Area lights in the `trace` engine against closed forms: the irradiance of a rectangle
//! (its form factor) and the half-shadow under an occluder edge.

mod common;

use common::scene;
use glam::Vec3;
use illum_cpu::render::Integrator;
use illum_cpu::sampling::Rng;
use illum_cpu::trace::Tracer;
use illum_cpu::World;
use std::f64::consts::PI;

const RHO: f64 = 0.5;
const LE: f64 = 3.0;

/// A floor (ρ = 0.5) under a downward-facing emissive rectangle a × b at height h centred
/// over the origin; `extra` adds objects. Returns E at `x` on the floor, from the radiance
/// L = ρ/π·E of the ray from above-right that hits x.
fn irradiance_at(a: f64, b: f64, h: f64, extra: &str, x: Vec3, light_samples: u32) -> f64 {
    let toml = format!(
        r#"
[render]
width = 9
height = 9
light_samples = {light_samples}
[camera]
position = [0, 0.5, 3]
look_at = [0, 0, 0]
fov = 10
[[material]]
name = "floor"
diffuse = [{RHO}, {RHO}, {RHO}]
[[material]]
name = "lamp"
diffuse = [0, 0, 0]
emission = [{LE}, {LE}, {LE}]
[[object]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "floor"
[[object]]
type = "quad"      # edge1 × edge2 = (a, 0, 0) × (0, 0, b) points down (−y): the emitting side
corner = [{x0}, {h}, {z0}]
edge1 = [{a}, 0, 0]
edge2 = [0, 0, {b}]
material = "lamp"
{extra}
"#,
        x0 = -a / 2.0,
        z0 = -b / 2.0
    );
    let s = scene(&toml);
    let w = World::new(&s);
    let t = Tracer::new(&s, &w);
    let from = Vec3::new(0.0, 0.5, 3.0) + x;
    let dir = (x - from).normalize();
    let mut rays = 0;
    // One camera ray; `light_samples` stratified shadow rays do the integration.
    let l = t.radiance(from, dir, &mut Rng::new(3, 0, 0), &mut rays);
    l.x as f64 * PI / RHO
}

/// Form factor from a point to a parallel rectangle a × b at height h whose corner lies
/// straight above it (Howell's catalogue, C-11):
/// F = 1/(2π)·[A/√(1+A²)·atan(B/√(1+A²)) + B/√(1+B²)·atan(A/√(1+B²))], A = a/h, B = b/h.
fn form_factor_corner(a: f64, b: f64, h: f64) -> f64 {
    let (x, y) = (a / h, b / h);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

#[test]
fn rectangle_light_irradiance_matches_form_factor() {
    // Small light (0.3 × 0.2 at h = 1) and a large, close one (2 × 1.5 at h = 0.5).
    for (a, b, h) in [(0.3, 0.2, 1.0), (2.0, 1.5, 0.5)] {
        // Centred: four corner rectangles a/2 × b/2. E = π·L_e·F.
        let f = 4.0 * form_factor_corner(a / 2.0, b / 2.0, h);
        let expect = PI * LE * f;
        let e = irradiance_at(a, b, h, "", Vec3::ZERO, 4096);
        // 1 % (the issue's); 4096 stratified samples of a smooth integrand give ~1e-4.
        eprintln!(
            "{a}×{b} at h = {h}: E = {e:.6}, closed form {expect:.6}, relative error {:.2e}",
            (e - expect) / expect
        );
        assert!((e - expect).abs() / expect < 0.01, "{a}×{b} at h = {h}: E = {e}, closed form {expect}");
    }
}

#[test]
fn occluder_edge_under_light_centre_gives_half_shadow() {
    // An opaque quad at half height covering x < 0: from the origin it hides exactly the
    // light's x < 0 half (a segment to (x_l, h) crosses y = h/2 at x_l/2), so E is half the
    // unoccluded value: the middle of the penumbra. At x = −0.5 every segment is blocked
    // (umbra, E = 0); at x = +0.5 none is.
    let occluder = "[[material]]\nname = \"wall\"\n[[object]]\ntype = \"quad\"\ncorner = [-5, 0.5, -5]\nedge1 = [0, 0, 10]\nedge2 = [5, 0, 0]\nmaterial = \"wall\"";
    let (a, b, h) = (0.2, 0.2, 1.0);
    let open = irradiance_at(a, b, h, "", Vec3::ZERO, 4096);
    let half = irradiance_at(a, b, h, occluder, Vec3::ZERO, 4096);
    // 4096 stratified samples: the visible half is a smooth integrand, error ~1e-4; 1 %.
    assert!((half / open - 0.5).abs() < 0.01, "E = {half} vs unoccluded {open}");
    let umbra = irradiance_at(a, b, h, occluder, Vec3::new(-0.5, 0.0, 0.0), 256);
    assert_eq!(umbra, 0.0);
    let lit = irradiance_at(a, b, h, occluder, Vec3::new(0.5, 0.0, 0.0), 4096);
    let lit_open = irradiance_at(a, b, h, "", Vec3::new(0.5, 0.0, 0.0), 4096);
    assert!((lit / lit_open - 1.0).abs() < 1e-3, "{lit} vs {lit_open}");
}

#[test]
fn cornell_box_obj_light_is_a_downward_area_light() {
    // The shared Cornell box: its `light` material has Ke = [17, 12, 4]; the light's triangles
    // become one mesh emitter of flux π·Ke·area, seen emitting from below (its winding faces
    // down). Skipped with a reason when the shared scenes are absent.
    let obj = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes/cornell-box/CornellBox-Original.obj");
    if !obj.exists() {
        eprintln!("skipped: {} not found", obj.display());
        return;
    }
    let toml = format!(
        r#"
[render]
width = 3
height = 3
engine = "path"
max_depth = 0
[camera]
position = [0, 1, 0.03]
look_at = [0, 2, 0.03]
up = [0, 0, -1]
fov = 5
[[object]]
type = "mesh"
file = "{}"
"#,
        obj.display()
    );
    let s = scene(&toml);
    let w = World::new(&s);
    assert_eq!(w.emitters.len(), 1, "one emissive mesh");
    let p = w.emitters[0].power();
    assert!((p.x / p.z - 17.0 / 4.0).abs() < 1e-4 && p.x > 0.0, "power {p}");
    let img = common::render_scene(&s, 1);
    let c = img.get(1, 1);
    assert!(
        (c - Vec3::new(17.0, 12.0, 4.0)).abs().max_element() < 1e-4,
        "centre pixel {c}: the light's emission from below"
    );
}

#[test]
fn sphere_light_irradiance_matches_closed_form() {
    // A Lambertian sphere of radius r and radiance L_e whose centre is at distance d straight
    // above the point (and wholly above its horizon) gives E = π·L_e·(r/d)²: the projected
    // solid angle of its cap. Sampled by the solid angle of the visible cap.
    let (r, d) = (0.3f64, 1.2f64);
    let toml = format!(
        r#"
[render]
light_samples = 1024
[camera]
position = [0, 0.5, 3]
look_at = [0, 0, 0]
fov = 10
[[material]]
name = "floor"
diffuse = [{RHO}, {RHO}, {RHO}]
[[material]]
name = "lamp"
emission = [{LE}, {LE}, {LE}]
[[object]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "floor"
[[object]]
type = "sphere"
center = [0, {d}, 0]
radius = {r}
material = "lamp"
"#
    );
    let s = scene(&toml);
    let w = World::new(&s);
    let t = Tracer::new(&s, &w);
    let from = Vec3::new(0.0, 0.5, 3.0);
    let mut rays = 0;
    let l = t.radiance(from, (-from).normalize(), &mut Rng::new(4, 0, 0), &mut rays);
    let e = l.x as f64 * PI / RHO;
    let expect = PI * LE * (r / d).powi(2);
    eprintln!("sphere light: E = {e:.6}, closed form {expect:.6}, relative error {:.2e}", (e - expect) / expect);
    // 1 %, as for the rectangle; the cone sampling leaves only the cos θ variation (~1e-4).
    assert!((e - expect).abs() / expect < 0.01, "E = {e}, closed form {expect}");
}
