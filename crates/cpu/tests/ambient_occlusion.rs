//! Ray-traced ambient occlusion A(x) against closed forms. A(x) is the unoccluded fraction of
//! the cosine-weighted hemisphere; each estimate is the mean of M calls of
//! `Tracer::occlusion` (k stratified rays each) and must lie within 3 standard errors of the
//! closed form, the standard error measured from the spread of the M calls.
//!
//! With k = 16 the 4 × 4 jittered grid can line up with the closed form's boundary (the
//! half-space of the wall, cos²θ = 1/4 for h/D = 1/2), and then every call returns the exact
//! value (standard error 0); the bound is 3·SE + 1e-9 so that such exact estimates pass, and
//! each case is also run with k = 7 (a Latin hypercube, which does not line up).

mod common;

use common::scene;
use glam::Vec3;
use illum_cpu::sampling::Rng;
use illum_cpu::trace::Tracer;
use illum_cpu::World;

const CALLS: u64 = 4000;

/// Mean and standard error of A at point p (normal +y) over CALLS calls.
fn occlusion_at(toml: &str, p: Vec3) -> (f64, f64) {
    let s = scene(toml);
    let w = World::new(&s);
    let t = Tracer::new(&s, &w);
    let (mut sum, mut sum2, mut rays) = (0.0f64, 0.0f64, 0u64);
    for i in 0..CALLS {
        let mut rng = Rng::new(11, i, 0);
        let a = t.occlusion(p, Vec3::Y, Vec3::Y, &mut rng, &mut rays) as f64;
        sum += a;
        sum2 += a * a;
    }
    let n = CALLS as f64;
    let mean = sum / n;
    let var = (sum2 / n - mean * mean).max(0.0) * n / (n - 1.0);
    (mean, (var / n).sqrt())
}

fn planes(k: u32, distance: &str, extra: &str) -> String {
    format!(
        r#"
[camera]
position = [0, 1, 5]
look_at = [0, 0, 0]
fov = 40
[ambient]
irradiance = 1
occlusion_samples = {k}
occlusion_distance = {distance}
[[material]]
name = "m"
[[object]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "m"
{extra}
"#
    )
}

#[test]
fn open_plane_is_unoccluded_exactly() {
    for k in [16, 7] {
        let (a, se) = occlusion_at(&planes(k, "inf", ""), Vec3::ZERO);
        assert_eq!(a, 1.0, "k = {k}: A = {a} ± {se}");
    }
}

#[test]
fn floor_before_infinite_wall_is_half_occluded() {
    // Wall x = 0; the point 0.7 from it. With unlimited distance every direction towards
    // the wall (x < 0, y > 0) hits it: by symmetry half the cosine-weighted hemisphere.
    let wall = "[[object]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [1, 0, 0]\nmaterial = \"m\"";
    for k in [16, 7] {
        let (a, se) = occlusion_at(&planes(k, "inf", wall), Vec3::new(0.7, 0.0, 0.0));
        assert!((a - 0.5).abs() <= 3.0 * se + 1e-9, "k = {k}: A = {a} ± {se}, closed form 1/2");
    }
}

#[test]
fn floor_under_infinite_ceiling_is_h_over_d_squared() {
    // Ceiling at height h: a ray at polar angle θ meets it at h/cos θ, inside the distance
    // limit D when cos θ > h/D. Under pdf cos θ/π, P(cos θ < c) = c², so A = min(1, (h/D)²).
    let h = 0.5f64;
    let ceiling = format!("[[object]]\ntype = \"plane\"\npoint = [0, {h}, 0]\nnormal = [0, -1, 0]\nmaterial = \"m\"");
    for k in [16, 7] {
        for d in [0.8f64, 1.0, 2.5] {
            let (a, se) = occlusion_at(&planes(k, &d.to_string(), &ceiling), Vec3::ZERO);
            let expect = (h / d).powi(2).min(1.0);
            assert!((a - expect).abs() <= 3.0 * se + 1e-9, "k = {k}, D = {d}: A = {a} ± {se}, closed form {expect}");
        }
        // D < h: nothing within reach, A = 1 exactly.
        let (a, _) = occlusion_at(&planes(k, "0.4", &ceiling), Vec3::ZERO);
        assert_eq!(a, 1.0);
    }
}
