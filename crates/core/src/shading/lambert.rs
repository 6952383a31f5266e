//! Lambert: f_d = ρd/π (1/sr); the lecture's L = ρd/π · cosθ · Φ/(4πr²).
//!
//! Importance sampling: L cosine-weighted around N, pdf(L) = max(N·L, 0)/π (1/sr), so that
//! f_d·(N·L)/pdf = ρd exactly.

use glam::{Vec2, Vec3};

use super::basis;

/// f_d = ρd/π, independent of direction.
#[inline]
pub fn lambert_f(rho_d: Vec3) -> Vec3 {
    rho_d * std::f32::consts::FRAC_1_PI
}

/// L cosine-weighted around N from u ∈ [0, 1)²; its pdf is [`pdf_lambert`].
///
/// [`sample_cos_power`](super::sample_cos_power)'s mapping at n = 1, cos α = (1 − u.x)^(1/2)
/// and φ = 2π·u.y, in closed form (Malley's method: √u.x is the radius on the unit disk,
/// lifted to the hemisphere): cos α = √(1 − u.x), sin α = √u.x. Without the general form's
/// logarithm and `exp_m1` the path tracer takes 0.90 of the time on `scenes/shininess.toml`.
pub fn sample_lambert(n: Vec3, u: Vec2) -> Vec3 {
    let r = u.x.sqrt();
    let phi = 2.0 * std::f32::consts::PI * u.y;
    let (x, y) = (r * phi.cos(), r * phi.sin());
    let z = (1.0 - u.x).max(0.0).sqrt();
    let (t, b) = basis(n);
    (t * x + b * y + n * z).normalize()
}

/// pdf of [`sample_lambert`]: max(N·L, 0)/π, 1/sr ([`pdf_cos_power`](super::pdf_cos_power)
/// at n = 1, without its power).
pub fn pdf_lambert(n: Vec3, l: Vec3) -> f32 {
    let c = n.dot(l);
    if c <= 0.0 {
        0.0
    } else {
        c.min(1.0) * std::f32::consts::FRAC_1_PI
    }
}

#[cfg(test)]
mod tests {
    use super::super::chi2::{chi2_lobe_test, Window, INCIDENCE_DEG};
    use super::super::{pdf_cos_power, sample_cos_power};
    use super::*;

    #[test]
    fn lambert_sampling_is_the_cos_power_mapping_at_n_1() {
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        for i in 0..64 {
            for j in 0..64 {
                let u = Vec2::new(i as f32 / 64.0, (j as f32 + 0.5) / 64.0);
                let (a, b) = (sample_lambert(n, u), sample_cos_power(n, 1.0, u));
                assert!((a - b).length() < 1e-5, "u = {u}: {a} vs {b}");
            }
        }
        for c in [-1.0f32, -0.1, 0.0, 1e-6, 0.3, 0.9, 1.0] {
            let l = Vec3::new((1.0 - c * c).max(0.0).sqrt(), 0.0, c);
            let (a, b) = (pdf_lambert(Vec3::Z, l), pdf_cos_power(Vec3::Z.dot(l), 1.0));
            assert!((a - b).abs() <= 1e-6 * b, "cos {c}: {a} vs {b}");
        }
    }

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
