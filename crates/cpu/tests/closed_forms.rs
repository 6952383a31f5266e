//! The `trace` engine against closed forms computed independently in the tests.

mod common;

use common::*;
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

#[test]
fn lambert_sphere_matches_closed_form() {
    let s = scene(
        r#"
[render]
width = 96
height = 72
[camera]
position = [0.3, 0.4, 5]
look_at = [0, 0, 0]
fov = 30
[[material]]
name = "m"
diffuse = [0.7, 0.5, 0.2]
[[object]]
type = "sphere"
center = [0, 0, 0]
radius = 1.2
material = "m"
[[light]]
type = "point"
position = [2, 3, 4]
power = 150
"#,
    );
    let img = render_scene(&s, 0);
    let cam = Cam::new([0.3, 0.4, 5.0], [0.0; 3], [0.0, 1.0, 0.0], 30.0, 96, 72);
    let light = DVec3::new(2.0, 3.0, 4.0);
    let rho = DVec3::new(0.7, 0.5, 0.2);
    let (mut checked, mut worst) = (0, 0.0f64);
    for j in 0..72 {
        for i in 0..96 {
            let d = cam.ray(i, j);
            let got = img.get(i, j).as_dvec3();
            let Some((t, disc)) = sphere_hit(cam.pos, d, DVec3::ZERO, 1.2) else {
                assert_eq!(got, DVec3::ZERO, "pixel ({i}, {j}) misses the sphere");
                continue;
            };
            if disc < 1e-3 {
                continue; // silhouette: f32 and f64 may disagree on hit or miss
            }
            let x = cam.pos + t * d;
            let n = x.normalize();
            let to_l = light - x;
            let r = to_l.length();
            let cos = n.dot(to_l / r);
            // L = ρd/π · cosθ · Φ/(4πr²)
            let expect = rho / PI * cos.max(0.0) * 150.0 / (4.0 * PI * r * r);
            if cos <= 0.0 {
                assert_eq!(got, DVec3::ZERO, "({i}, {j}) faces away from the light");
            } else if cos > 0.05 {
                // 1e-4 relative (the issue's bound); f32 gives ~1e-6, the terminator band
                // (cos < 0.05) amplifies f32 normal error and is left out.
                let rel = ((got - expect).abs() / expect).max_element();
                worst = worst.max(rel);
                assert!(rel < 1e-4, "({i}, {j}): got {got}, closed form {expect}, rel {rel}");
                checked += 1;
            }
        }
    }
    assert!(checked > 1000, "only {checked} pixels checked");
    eprintln!("lambert sphere: {checked} pixels, worst relative error {worst:.2e}");
}

/// A floor under a downward spot light, seen from straight above: the lit disc has radius
/// h·tan θ, and its edge in the image lies within one pixel of the projected closed form.
#[test]
fn spot_disc_radius_matches_h_tan_theta() {
    for (cutoff, exponent) in [(20.0f64, 0.0), (35.0, 4.0)] {
        let h = 2.0;
        let toml = format!(
            r#"
[render]
width = 201
height = 201
[camera]
position = [0, 6, 0]
look_at = [0, 0, 0]
up = [0, 0, -1]
fov = 50
[[material]]
name = "floor"
[[object]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "floor"
[[light]]
type = "spot"
position = [0, {h}, 0]
direction = [0, -1, 0]
cutoff = {cutoff}
exponent = {exponent}
power = 100
"#
        );
        let img = render_scene(&scene(&toml), 0);
        let cam = Cam::new([0.0, 6.0, 0.0], [0.0; 3], [0.0, 0.0, -1.0], 50.0, 201, 201);
        let radius = h * cutoff.to_radians().tan();
        let (edge_x, _) = cam.project(DVec3::new(radius, 0.0, 0.0));
        let row = 100;
        let lit_right = (0..201u32).filter(|&i| img.get(i, row).x > 0.0).max().unwrap();
        let lit_left = (0..201u32).filter(|&i| img.get(i, row).x > 0.0).min().unwrap();
        // The last lit pixel centre lies inside the disc, within one pixel of its edge.
        let measured = lit_right as f64 + 0.5;
        assert!((measured - edge_x).abs() <= 1.0, "θ = {cutoff}: edge at {measured}, closed form {edge_x}");
        let (left_x, _) = cam.project(DVec3::new(-radius, 0.0, 0.0));
        assert!((lit_left as f64 + 0.5 - left_x).abs() <= 1.0);
        // Centre: E = Φ/(4πh²)·(1/cos θ)^n, L = ρ/π·E (floor ρ = 0.8).
        let e = 100.0 / (4.0 * PI * h * h) / cutoff.to_radians().cos().powf(exponent);
        let centre = img.get(100, 100).x as f64;
        let expect = 0.8 / PI * e;
        assert!((centre - expect).abs() / expect < 1e-4, "{centre} vs {expect}");
    }
}

/// The shadow of a sphere on a plane under a point light: every pixel classified lit/shadowed
/// as the analytic shadow says, except within one pixel of the analytic outline.
#[test]
fn sphere_shadow_matches_analytic_outline() {
    let (w, h) = (160u32, 120u32);
    let s = scene(
        r#"
[render]
width = 160
height = 120
[camera]
position = [0, 8, 3]
look_at = [0.5, 0, 0]
fov = 45
[[material]]
name = "floor"
diffuse = [0.5, 0.5, 0.5]
[[material]]
name = "ball"
[[object]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "floor"
[[object]]
type = "sphere"
center = [0, 1.2, 0]
radius = 0.7
material = "ball"
[[light]]
type = "point"
position = [-1.5, 4, -0.5]
power = 300
"#,
    );
    let img = render_scene(&s, 0);
    let cam = Cam::new([0.0, 8.0, 3.0], [0.5, 0.0, 0.0], [0.0, 1.0, 0.0], 45.0, w, h);
    let (c, r, light) = (DVec3::new(0.0, 1.2, 0.0), 0.7, DVec3::new(-1.5, 4.0, -0.5));
    // Classification of a floor pixel: None = not floor, Some(true) = in shadow.
    let classify = |i: i64, j: i64| -> Option<bool> {
        if i < 0 || j < 0 || i >= w as i64 || j >= h as i64 {
            return None;
        }
        let d = cam.ray(i as u32, j as u32);
        if sphere_hit(cam.pos, d, c, r).is_some() {
            return None;
        }
        let t = plane_hit(cam.pos, d, DVec3::ZERO, DVec3::Y)?;
        let x = cam.pos + t * d;
        let to_l = light - x;
        let dist = to_l.length();
        Some(sphere_hit(x, to_l / dist, c, r).is_some_and(|(t, _)| t < dist))
    };
    let (mut shadowed, mut mismatches) = (0, 0);
    for j in 0..h as i64 {
        for i in 0..w as i64 {
            let Some(expect) = classify(i, j) else { continue };
            let got = img.get(i as u32, j as u32).x == 0.0;
            shadowed += expect as i32;
            if got != expect {
                let near_outline =
                    (-1..=1).any(|dj| (-1..=1).any(|di| classify(i + di, j + dj).is_some_and(|e| e != expect)));
                assert!(near_outline, "pixel ({i}, {j}) is {} but the analytic shadow says {}", got, expect);
                mismatches += 1;
            }
        }
    }
    assert!(shadowed > 300, "the shadow is too small to test ({shadowed} px)");
    eprintln!("shadow: {shadowed} shadowed pixels, {mismatches} on the outline band");
}

/// The lecture's "Incorporating Colour" slide, computed term by term in the test:
/// L = Σ_i E_i·[C_amb·ρa + C_diff·ρd·(N·L) + C_spec·C_light·ρs·(V·R)^n] + C_a·C_amb·ρa·E_a.
#[test]
fn lecture_convention_pixel_equals_slide_equation() {
    for model in ["phong", "blinn-phong"] {
        let toml = format!(
            r#"
[render]
width = 41
height = 41
convention = "lecture"
[camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
fov = 40
[ambient]
irradiance = 0.3
color = [0.9, 1.0, 0.8]
[[material]]
name = "m"
model = "{model}"
diffuse = [0.5, 0.3, 0.2]
specular = [0.4, 0.4, 0.3]
ambient = [0.1, 0.2, 0.3]
shininess = 20
[[object]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "m"
[[light]]
type = "point"
position = [1, 2, 3]
power = 40
color = [1.0, 0.5, 0.25]
[[light]]
type = "directional"
direction = [1, -1, -1]
irradiance = 0.7
color = [0.2, 0.4, 1.0]
"#
        );
        let img = render_scene(&scene(&toml), 1);
        let cam = Cam::new([0.0, 0.0, 4.0], [0.0; 3], [0.0, 1.0, 0.0], 40.0, 41, 41);
        for (i, j) in [(20u32, 20u32), (14, 17), (25, 12), (22, 27)] {
            let d = cam.ray(i, j);
            let (t, _) = sphere_hit(cam.pos, d, DVec3::ZERO, 1.0).unwrap();
            let x = cam.pos + t * d;
            let n = x.normalize();
            let v = -d;
            let (ka, kd, ks) = (DVec3::new(0.1, 0.2, 0.3), DVec3::new(0.5, 0.3, 0.2), DVec3::new(0.4, 0.4, 0.3));
            let mut expect = DVec3::new(0.9, 1.0, 0.8) * ka * 0.3;
            let p = DVec3::new(1.0, 2.0, 3.0);
            let lights = [
                ((p - x).normalize(), 40.0 / (4.0 * PI * (p - x).length_squared()), DVec3::new(1.0, 0.5, 0.25)),
                (-DVec3::new(1.0, -1.0, -1.0).normalize(), 0.7, DVec3::new(0.2, 0.4, 1.0)),
            ];
            for (l, e, c_light) in lights {
                let ndl = n.dot(l);
                let spec = if ndl <= 0.0 {
                    0.0
                } else if model == "phong" {
                    let r = 2.0 * ndl * n - l;
                    v.dot(r).max(0.0).powf(20.0)
                } else {
                    let hv = (v + l).normalize();
                    n.dot(hv).max(0.0).powf(20.0)
                };
                expect += e * (ka + kd * ndl.max(0.0) + ks * c_light * spec);
            }
            let got = img.get(i, j).as_dvec3();
            let rel = ((got - expect).abs() / expect).max_element();
            assert!(rel < 1e-4, "{model} ({i}, {j}): got {got}, slide {expect}");
        }
    }
}

/// The physical convention at a pixel: L = (ρa/π)E_a·C_a + C_light·E·(N·L)·[ρd/π + f_s].
#[test]
fn physical_convention_pixel_equals_normalised_equation() {
    for model in ["phong", "blinn-phong"] {
        let toml = format!(
            r#"
[render]
width = 41
height = 41
[camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
fov = 40
[ambient]
irradiance = 0.5
[[material]]
name = "m"
model = "{model}"
diffuse = [0.5, 0.3, 0.2]
specular = [0.4, 0.4, 0.3]
shininess = 30
[[object]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "m"
[[light]]
type = "point"
position = [1, 1, 4]
power = 60
color = [1.0, 0.8, 0.6]
"#
        );
        let img = render_scene(&scene(&toml), 1);
        let cam = Cam::new([0.0, 0.0, 4.0], [0.0; 3], [0.0, 1.0, 0.0], 40.0, 41, 41);
        for (i, j) in [(20u32, 20u32), (22, 18), (24, 16), (15, 25)] {
            let d = cam.ray(i, j);
            let (t, _) = sphere_hit(cam.pos, d, DVec3::ZERO, 1.0).unwrap();
            let x = cam.pos + t * d;
            let (n, v) = (x.normalize(), -d);
            let p = DVec3::new(1.0, 1.0, 4.0);
            let l = (p - x).normalize();
            let e = 60.0 / (4.0 * PI * (p - x).length_squared());
            let ndl = n.dot(l).max(0.0);
            let nn = 30.0f64;
            let fs = if model == "phong" {
                (nn + 2.0) / (2.0 * PI) * v.dot(2.0 * n.dot(l) * n - l).max(0.0).powf(nn)
            } else {
                let hv = (v + l).normalize();
                (nn + 2.0) * (nn + 4.0) / (8.0 * PI * (2f64.powf(-nn / 2.0) + nn)) * n.dot(hv).max(0.0).powf(nn)
            };
            let kd = DVec3::new(0.5, 0.3, 0.2);
            let ks = DVec3::new(0.4, 0.4, 0.3);
            let expect = kd / PI * 0.5 + DVec3::new(1.0, 0.8, 0.6) * e * ndl * (kd / PI + ks * fs);
            let got = img.get(i, j).as_dvec3();
            let rel = ((got - expect).abs() / expect).max_element();
            assert!(rel < 1e-4, "{model} ({i}, {j}): got {got}, equation {expect}");
        }
    }
}

/// A mirror quad shows what it reflects times its reflectance: an emitting sphere (radiance
/// independent of view) and the background.
#[test]
fn mirror_quad_shows_reflection_times_reflectance() {
    let s = scene(
        r#"
[render]
width = 64
height = 64
background = [0.1, 0.2, 0.3]
[camera]
position = [0, 1, 4]
look_at = [0, 0, 0]
fov = 50
[[material]]
name = "mirror"
diffuse = [0, 0, 0]
mirror = [0.5, 0.7, 0.9]
[[material]]
name = "glow"
diffuse = [0, 0, 0]
emission = [2, 3, 4]
[[object]]
type = "quad"
corner = [-3, 0, -3]
edge1 = [0, 0, 6]
edge2 = [6, 0, 0]
material = "mirror"
[[object]]
type = "sphere"
center = [0, 0.8, -0.5]
radius = 0.5
material = "glow"
"#,
    );
    let img = render_scene(&s, 0);
    let cam = Cam::new([0.0, 1.0, 4.0], [0.0; 3], [0.0, 1.0, 0.0], 50.0, 64, 64);
    let (mut in_reflection, mut bg) = (0, 0);
    for j in 0..64 {
        for i in 0..64 {
            let d = cam.ray(i, j);
            if sphere_hit(cam.pos, d, DVec3::new(0.0, 0.8, -0.5), 0.5).is_some() {
                continue;
            }
            let Some(t) = plane_hit(cam.pos, d, DVec3::ZERO, DVec3::Y) else { continue };
            let x = cam.pos + t * d;
            if x.x.abs() > 2.9 || x.z.abs() > 2.9 {
                continue;
            }
            let r = d - 2.0 * d.dot(DVec3::Y) * DVec3::Y;
            let got = img.get(i, j);
            let expect = match sphere_hit(x, r, DVec3::new(0.0, 0.8, -0.5), 0.5) {
                Some((_, disc)) if disc > 1e-3 => {
                    in_reflection += 1;
                    Vec3::new(0.5 * 2.0, 0.7 * 3.0, 0.9 * 4.0)
                }
                Some(_) => continue,
                None => {
                    bg += 1;
                    Vec3::new(0.05, 0.14, 0.27)
                }
            };
            assert!((got - expect).abs().max_element() < 1e-5, "({i}, {j}): {got} vs {expect}");
        }
    }
    assert!(in_reflection > 20 && bg > 100, "{in_reflection} {bg}");
}

#[test]
fn one_thread_and_all_threads_give_identical_bytes() {
    let mut s = illum_core::demo::load("spheres").unwrap();
    s.render.width = 160;
    s.render.height = 90;
    s.ambient.occlusion_samples = 4;
    s.ambient.occlusion_distance = 1.0;
    let a = render_scene(&s, 1);
    let b = render_scene(&s, 0);
    let c = render_scene(&s, 3);
    assert!(a
        .pixels
        .iter()
        .zip(&b.pixels)
        .all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits)));
    assert_eq!(b, c);
}
