//! Lambert: f_d = ρd/π (1/sr); the lecture's L = ρd/π · cosθ · Φ/(4πr²).
//!
//! Importance sampling: L cosine-weighted around N, pdf(L) = max(N·L, 0)/π (1/sr), so that
//! f_d·(N·L)/pdf = ρd exactly.

use glam::{Vec2, Vec3};

use super::{pdf_cos_power, sample_cos_power};

/// f_d = ρd/π, independent of direction.
#[inline]
pub fn lambert_f(rho_d: Vec3) -> Vec3 {
    rho_d * std::f32::consts::FRAC_1_PI
}

/// L cosine-weighted around N from u ∈ [0, 1)²; its pdf is [`pdf_lambert`].
pub fn sample_lambert(n: Vec3, u: Vec2) -> Vec3 {
    sample_cos_power(n, 1.0, u)
}

/// pdf of [`sample_lambert`]: max(N·L, 0)/π, 1/sr.
pub fn pdf_lambert(n: Vec3, l: Vec3) -> f32 {
    pdf_cos_power(n.dot(l), 1.0)
}

#[cfg(test)]
mod tests {
    use super::super::chi2::{chi2_lobe_test, Window, INCIDENCE_DEG};
    use super::*;

    #[test]
    fn lambert_sampling_matches_its_pdf_chi_squared() {
        // The Lambert lobe does not depend on V; the angles still exercise frames of tilted N
        // (the test's N is rotated by the incidence angle). Threshold: see chi2.rs (Šidák).
        for (k, deg) in INCIDENCE_DEG.iter().enumerate() {
            let t = deg.to_radians();
            let n = Vec3::new(t.sin(), 0.0, t.cos());
            chi2_lobe_test(
                &format!("lambert, N at {deg}°"),
                100 + k as u64,
                n,
                Window::HEMISPHERE,
                |u| Some(sample_lambert(n, u)),
                |l| pdf_lambert(n, l) as f64,
            );
        }
    }
}
