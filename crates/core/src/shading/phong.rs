//! Phong (normalised): f_s = ρs · (n+2)/(2π) · max(V·R, 0)^n,  R = 2(N·L)N − L.
//! Lecture (unnormalised): spec = max(V·R, 0)^n.
//!
//! (n+2)/(2π) makes the directional albedo ∫ f_s cosθ_L dω exactly ρs when V = N (then
//! V·R = cosθ_L and ∫ cos^(n+1) θ dω = 2π/(n+2)); at other incidences part of the lobe falls
//! below the horizon and the albedo is less than ρs.
//!
//! Importance sampling: L from the cos^n lobe around R_v = 2(N·V)N − V (V·R_L = L·R_v, so
//! this is the lobe of f_s itself): pdf(L) = (n+1)/(2π)·max(L·R_v, 0)^n (1/sr) where N·L > 0;
//! samples under the surface are rejected (None), so the pdf integrates to ≤ 1.

use glam::{Vec2, Vec3};

use super::{pdf_cos_power, reflect, sample_cos_power};

/// max(V·R, 0)^n, the lecture's cosine lobe.
#[inline]
pub fn phong_lobe(n: Vec3, l: Vec3, v: Vec3, shininess: f32) -> f32 {
    let r = reflect(l, n);
    let v_dot_r = v.dot(r).clamp(0.0, 1.0);
    super::pow_lobe_one(v_dot_r, shininess)
}

/// The normalisation (n+2)/(2π), 1/sr.
#[inline]
pub fn phong_norm(shininess: f32) -> f32 {
    (shininess + 2.0) / (2.0 * std::f32::consts::PI)
}

/// (n+2)/(2π) · max(V·R, 0)^n (1/sr): the normalised lobe without ρs.
#[inline]
pub fn phong_f(n: Vec3, l: Vec3, v: Vec3, shininess: f32) -> f32 {
    phong_norm(shininess) * phong_lobe(n, l, v, shininess)
}

/// L from the cos^n lobe around R_v, from u ∈ [0, 1)²; None when L falls under the surface.
/// Its pdf is [`pdf_phong`].
pub fn sample_phong(n: Vec3, v: Vec3, shininess: f32, u: Vec2) -> Option<Vec3> {
    let r_v = reflect(v, n);
    let l = sample_cos_power(r_v, shininess, u);
    (n.dot(l) > 0.0).then_some(l)
}

/// pdf of [`sample_phong`]: (n+1)/(2π)·max(L·R_v, 0)^n where N·L > 0, else 0; 1/sr.
pub fn pdf_phong(n: Vec3, l: Vec3, v: Vec3, shininess: f32) -> f32 {
    if n.dot(l) <= 0.0 {
        return 0.0;
    }
    pdf_cos_power(l.dot(reflect(v, n)), shininess)
}

#[cfg(test)]
mod tests {
    use super::super::albedo::{alpha_max, integrate_around};
    use super::super::chi2::{chi2_lobe_test, lobe_radius, Window, INCIDENCE_DEG, LOBE_EXPONENTS};
    use super::*;

    #[test]
    fn phong_sampling_matches_its_pdf_chi_squared() {
        // Histogram around R_v; threshold and Šidák correction: see chi2.rs.
        let n = Vec3::Z;
        for (i, &e) in LOBE_EXPONENTS.iter().enumerate() {
            for (k, deg) in INCIDENCE_DEG.iter().enumerate() {
                let t = deg.to_radians();
                let v = Vec3::new(t.sin(), 0.0, t.cos());
                let seed = 200 + (i * 10 + k) as u64;
                chi2_lobe_test(
                    &format!("phong n = {e}, θ_v = {deg}°"),
                    seed,
                    n,
                    Window::around(t as f64, lobe_radius(e, 1.2)),
                    |u| sample_phong(n, v, e, u),
                    |l| pdf_phong(n, l, v, e) as f64,
                );
            }
        }
    }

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
