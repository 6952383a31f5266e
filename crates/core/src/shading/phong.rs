//! Phong (normalised): f_s = ρs · (n+2)/(2π) · max(V·R, 0)^n,  R = 2(N·L)N − L.
//! Lecture (unnormalised): spec = max(V·R, 0)^n.
//!
//! (n+2)/(2π) makes the directional albedo ∫ f_s cosθ_L dω exactly ρs when V = N (then
//! V·R = cosθ_L and ∫ cos^(n+1) θ dω = 2π/(n+2)); at other incidences part of the lobe falls
//! below the horizon and the albedo is less than ρs.

use glam::Vec3;

use super::reflect;

/// max(V·R, 0)^n, the lecture's cosine lobe.
pub fn phong_lobe(n: Vec3, l: Vec3, v: Vec3, shininess: f32) -> f32 {
    let r = reflect(l, n);
    let v_dot_r = v.dot(r).clamp(0.0, 1.0);
    v_dot_r.powf(shininess)
}

/// (n+2)/(2π) · max(V·R, 0)^n (1/sr): the normalised lobe without ρs.
pub fn phong_f(n: Vec3, l: Vec3, v: Vec3, shininess: f32) -> f32 {
    (shininess + 2.0) / (2.0 * std::f32::consts::PI) * phong_lobe(n, l, v, shininess)
}

#[cfg(test)]
mod tests {
    use super::super::albedo::{alpha_max, integrate_around};
    use super::*;

    const EXPONENTS: [f32; 7] = [1.0, 4.0, 16.0, 64.0, 256.0, 1024.0, 10000.0];

    /// Directional albedo for view angle θ_v: ∫ f·max(N·L,0) dω over L, integrated around R_v.
    fn albedo(shininess: f32, theta_v: f32) -> f64 {
        let n = Vec3::Z;
        let v = Vec3::new(theta_v.sin(), 0.0, theta_v.cos());
        let axis = reflect(v, n); // the lobe in L is centred on V's mirror direction
        integrate_around(axis, alpha_max(shininess as f64), 4000, 256, |l, _| {
            let c = n.dot(l) as f64;
            if c <= 0.0 {
                0.0
            } else {
                phong_f(n, l, v, shininess) as f64 * c
            }
        })
    }

    #[test]
    fn phong_albedo_is_one_at_normal_incidence() {
        // Tolerance 0.5 % (the issue's); the quadrature itself is good to ~1e-5.
        for n in EXPONENTS {
            let a = albedo(n, 0.0);
            assert!((a - 1.0).abs() < 5e-3, "n = {n}: albedo {a}");
        }
    }

    #[test]
    fn phong_albedo_never_exceeds_one() {
        for n in EXPONENTS {
            for deg in [10.0f32, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0] {
                let a = albedo(n, deg.to_radians());
                assert!(a <= 1.005, "n = {n}, θ = {deg}: albedo {a}");
            }
        }
    }

    #[test]
    fn phong_lobe_is_cos_n_of_the_angle_to_r() {
        let n = Vec3::Z;
        let l = Vec3::new(0.6, 0.0, 0.8);
        let v = Vec3::new(-0.6, 0.0, 0.8); // exactly R
        assert!((phong_lobe(n, l, v, 50.0) - 1.0).abs() < 1e-6);
        let v2 = Vec3::new(0.0, 0.0, 1.0); // V·R = 0.8
        assert!((phong_lobe(n, l, v2, 3.0) - 0.512).abs() < 1e-5);
    }
}
