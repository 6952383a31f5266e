//! Blinn-Phong (normalised): f_s = ρs · (n+2)(n+4)/(8π(2^(−n/2) + n)) · max(N·H, 0)^n,
//! H = (V + L)/|V + L|.  Lecture (unnormalised): spec = max(N·H, 0)^n.
//!
//! The factor (n+2)(n+4)/(8π(2^(−n/2) + n)) is the exact normalisation of ∫ (N·H)^n (N·L) dω_L
//! at normal incidence (V = N): the directional albedo there is exactly ρs. The common
//! approximation (n+8)/(8π) overshoots by up to 7 %, so it is not used.
//!
//! Importance sampling: the half vector H from the cos^n lobe around N,
//! p_H(H) = (n+1)/(2π)·(N·H)^n, then L = 2(V·H)H − V; the change of variables from H to L
//! has Jacobian dω_H/dω_L = 1/(4 V·H), so pdf(L) = (n+1)/(2π)·(N·H)^n/(4 V·H) (1/sr).
//! Samples with V·H ≤ 0 or under the surface are rejected (None).

use glam::{Vec2, Vec3};

use super::{pdf_cos_power, sample_cos_power};

/// max(N·H, 0)^n, the lecture's half-vector lobe. Zero when V + L = 0 (H undefined).
#[inline]
pub fn blinn_phong_lobe(n: Vec3, l: Vec3, v: Vec3, shininess: f32) -> f32 {
    let h = v + l;
    let len = h.length();
    if !(len > 1e-12) {
        return 0.0;
    }
    let n_dot_h = (n.dot(h) / len).clamp(0.0, 1.0);
    super::pow_lobe_one(n_dot_h, shininess)
}

/// The normalisation (n+2)(n+4)/(8π(2^(−n/2) + n)), 1/sr.
#[inline]
pub fn blinn_phong_norm(shininess: f32) -> f32 {
    let n = shininess;
    (n + 2.0) * (n + 4.0) / (8.0 * std::f32::consts::PI * ((-n / 2.0).exp2() + n))
}

/// (n+2)(n+4)/(8π(2^(−n/2) + n)) · max(N·H, 0)^n (1/sr): the normalised lobe without ρs.
#[inline]
pub fn blinn_phong_f(n: Vec3, l: Vec3, v: Vec3, shininess: f32) -> f32 {
    blinn_phong_norm(shininess) * blinn_phong_lobe(n, l, v, shininess)
}

/// L through a half vector H drawn from the cos^n lobe around N, from u ∈ [0, 1)²; None when
/// V·H ≤ 0 or L falls under the surface. Its pdf is [`pdf_blinn_phong`].
pub fn sample_blinn_phong(n: Vec3, v: Vec3, shininess: f32, u: Vec2) -> Option<Vec3> {
    let h = sample_cos_power(n, shininess, u);
    let v_dot_h = v.dot(h);
    if v_dot_h <= 0.0 {
        return None;
    }
    let l = (2.0 * v_dot_h * h - v).normalize();
    (n.dot(l) > 0.0).then_some(l)
}

/// pdf of [`sample_blinn_phong`]: (n+1)/(2π)·(N·H)^n/(4 V·H) where N·L > 0, else 0; 1/sr.
pub fn pdf_blinn_phong(n: Vec3, l: Vec3, v: Vec3, shininess: f32) -> f32 {
    if n.dot(l) <= 0.0 {
        return 0.0;
    }
    let h = v + l;
    let len = h.length();
    if !(len > 1e-12) {
        return 0.0;
    }
    let h = h / len;
    let v_dot_h = v.dot(h);
    if v_dot_h <= 0.0 {
        return 0.0;
    }
    pdf_cos_power(n.dot(h), shininess) / (4.0 * v_dot_h)
}

#[cfg(test)]
mod tests {
    use super::super::albedo::{alpha_max, integrate_around};
    use super::super::chi2::{chi2_lobe_test, lobe_radius, Window, INCIDENCE_DEG, LOBE_EXPONENTS};
    use super::*;

    #[test]
    fn blinn_phong_sampling_matches_its_pdf_chi_squared() {
        // Histogram over a window around R_v (the L-lobe is about twice as wide as the
        // H-lobe); threshold and Šidák correction: see chi2.rs.
        let n = Vec3::Z;
        for (i, &e) in LOBE_EXPONENTS.iter().enumerate() {
            for (k, deg) in INCIDENCE_DEG.iter().enumerate() {
                let t = deg.to_radians();
                let v = Vec3::new(t.sin(), 0.0, t.cos());
                let seed = 300 + (i * 10 + k) as u64;
                chi2_lobe_test(
                    &format!("blinn-phong n = {e}, θ_v = {deg}°"),
                    seed,
                    n,
                    Window::around(t as f64, lobe_radius(e, 2.5)),
                    |u| sample_blinn_phong(n, v, e, u),
                    |l| pdf_blinn_phong(n, l, v, e) as f64,
                );
            }
        }
    }

    const EXPONENTS: [f32; 7] = [1.0, 4.0, 16.0, 64.0, 256.0, 1024.0, 10000.0];

    /// Directional albedo ∫ f·max(N·L,0) dω_L, integrated over half vectors H around N
    /// (dω_L = 4(V·H) dω_H), so that narrow lobes are resolved.
    fn albedo(shininess: f32, theta_v: f32) -> f64 {
        let n = Vec3::Z;
        let v = Vec3::new(theta_v.sin(), 0.0, theta_v.cos());
        let amax = alpha_max(shininess as f64).min(std::f64::consts::FRAC_PI_2);
        integrate_around(n, amax, 4000, 256, |h, _| {
            let v_dot_h = v.dot(h);
            if v_dot_h <= 0.0 {
                return 0.0;
            }
            let l = (2.0 * v_dot_h * h - v).normalize();
            let c = n.dot(l) as f64;
            if c <= 0.0 {
                return 0.0;
            }
            blinn_phong_f(n, l, v, shininess) as f64 * c * 4.0 * v_dot_h as f64
        })
    }

    #[test]
    fn blinn_phong_albedo_is_one_at_normal_incidence() {
        // Tolerance 0.5 % (the issue's); the quadrature itself is good to ~1e-5.
        for n in EXPONENTS {
            let a = albedo(n, 0.0);
            assert!((a - 1.0).abs() < 5e-3, "n = {n}: albedo {a}");
        }
        // n = 0 is the uniform lobe 1/π: albedo 1 too.
        assert!((albedo(0.0, 0.0) - 1.0).abs() < 5e-3);
    }

    #[test]
    fn blinn_phong_albedo_never_exceeds_one() {
        for n in EXPONENTS {
            for deg in [10.0f32, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0] {
                let a = albedo(n, deg.to_radians());
                assert!(a <= 1.005, "n = {n}, θ = {deg}: albedo {a}");
            }
        }
    }

    #[test]
    fn common_approximation_overshoots_so_it_is_not_ours() {
        // (n+8)/(8π) vs the exact factor: the approximation is larger by up to ~7 % near n ≈ 5.
        let ratio = (5.0 + 8.0) / (8.0 * std::f32::consts::PI) / blinn_phong_norm(5.0);
        assert!(ratio > 1.05, "{ratio}");
    }
}
