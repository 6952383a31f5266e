//! Spot light (Warn 1983), exactly as the lecture's slide writes it:
//! ```text
//! d = |P − x|,  I = (P − x)/d
//! if acos(−I·D) < θ then E = Φ/(4πd²)·[(−I·D)/cos θ]^n  else E = 0      (falloff "warn")
//! E = Φ/(4πd²)·smoothstep(cos θ, cos θ_inner, −I·D)                     (falloff "smooth")
//! ```
//! D is the unit axis, θ the cutoff half-angle, n the exponent. With "warn" the factor is 1 at
//! the cone edge and (1/cos θ)^n on the axis.

use glam::Vec3;

use super::point::irradiance;
use super::LightSample;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Falloff {
    /// [(−I·D)/cos θ]^n inside the cone, 0 outside.
    Warn,
    /// smoothstep(cos θ, cos θ_inner, −I·D); `inner` is θ_inner in radians (< θ).
    Smooth { inner: f32 },
}

/// smoothstep(e0, e1, x) = t²(3 − 2t), t = clamp((x − e0)/(e1 − e0), 0, 1).
#[inline]
pub fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The spot attenuation factor for cos α = −I·D (dimensionless), 0 outside the cone.
#[inline]
pub fn spot_factor(cos_alpha: f32, cutoff: f32, exponent: f32, falloff: Falloff) -> f32 {
    Cone::new(cutoff, exponent, falloff).factor(cos_alpha)
}

/// A spot's cone with the cosines its factor needs computed once (an engine samples one
/// light at every shading point); [`Cone::factor`] is [`spot_factor`], bit for bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cone {
    /// cos θ.
    pub cos_cutoff: f32,
    pub exponent: f32,
    /// cos θ_inner for the smooth falloff; None for Warn's.
    pub cos_inner: Option<f32>,
}

impl Cone {
    pub fn new(cutoff: f32, exponent: f32, falloff: Falloff) -> Cone {
        let cos_inner = match falloff {
            Falloff::Warn => None,
            Falloff::Smooth { inner } => Some(inner.cos()),
        };
        Cone { cos_cutoff: cutoff.cos(), exponent, cos_inner }
    }

    /// The factor for cos α = −I·D.
    #[inline]
    pub fn factor(&self, cos_alpha: f32) -> f32 {
        let cos_theta = self.cos_cutoff;
        match self.cos_inner {
            None => {
                // acos(−I·D) < θ ⇔ −I·D > cos θ (acos is decreasing).
                if cos_alpha > cos_theta {
                    (cos_alpha / cos_theta).powf(self.exponent)
                } else {
                    0.0
                }
            }
            Some(cos_inner) => smoothstep(cos_theta, cos_inner, cos_alpha),
        }
    }
}

#[inline]
pub fn sample(
    position: Vec3,
    direction: Vec3,
    cutoff: f32,
    exponent: f32,
    power: f32,
    falloff: Falloff,
    x: Vec3,
) -> Option<LightSample> {
    sample_cone(position, direction, &Cone::new(cutoff, exponent, falloff), power, x)
}

/// [`sample`] with the cone's cosines precomputed.
#[inline]
pub fn sample_cone(position: Vec3, direction: Vec3, cone: &Cone, power: f32, x: Vec3) -> Option<LightSample> {
    let to_light = position - x;
    let d = to_light.length();
    if !(d > 0.0) {
        return None;
    }
    let i = to_light / d;
    let k = cone.factor(-i.dot(direction));
    if k <= 0.0 {
        return None;
    }
    Some(LightSample { l: i, distance: d, e: irradiance(power, d) * k })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warn_factor_is_one_at_edge_inverse_cos_n_on_axis_zero_outside() {
        let theta = 30f32.to_radians();
        let n = 7.0;
        // Just inside the edge: factor → 1 (relative 1e-4 covers the 1e-5 rad step).
        let inside = spot_factor((theta - 1e-5).cos(), theta, n, Falloff::Warn);
        assert!((inside - 1.0).abs() < 1e-4, "{inside}");
        let axis = spot_factor(1.0, theta, n, Falloff::Warn);
        let expect = (1.0 / theta.cos()).powf(n);
        assert!((axis - expect).abs() / expect < 1e-6, "{axis} vs {expect}");
        assert_eq!(spot_factor((theta + 1e-4).cos(), theta, n, Falloff::Warn), 0.0);
        assert_eq!(spot_factor(-1.0, theta, n, Falloff::Warn), 0.0);
    }

    #[test]
    fn smooth_factor_is_one_inside_inner_and_zero_outside_cutoff() {
        let (theta, inner) = (30f32.to_radians(), 20f32.to_radians());
        let f = Falloff::Smooth { inner };
        assert_eq!(spot_factor(1.0, theta, 0.0, f), 1.0);
        assert_eq!(spot_factor(19f32.to_radians().cos(), theta, 0.0, f), 1.0);
        assert_eq!(spot_factor(31f32.to_radians().cos(), theta, 0.0, f), 0.0);
        let mid = spot_factor(25f32.to_radians().cos(), theta, 0.0, f);
        assert!(mid > 0.0 && mid < 1.0);
    }

    #[test]
    fn spot_irradiance_is_point_irradiance_times_factor() {
        let p = Vec3::new(0.0, 2.0, 0.0);
        let s = sample(p, -Vec3::Y, 0.5, 2.0, 100.0, Falloff::Warn, Vec3::ZERO).unwrap();
        let expect = 100.0 / (4.0 * std::f32::consts::PI * 4.0) / 0.5f32.cos().powi(2);
        assert!((s.e - expect).abs() / expect < 1e-6);
        assert_eq!(s.l, Vec3::Y);
    }
}
