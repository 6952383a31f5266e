//! Point light: E = Φ/(4πr²), r = |P − x|, L = (P − x)/r (the lecture's light source irradiance).

use glam::Vec3;

use super::LightSample;

/// Irradiance Φ/(4πr²) (W/m²) at distance r from an isotropic source of power Φ (W).
#[inline]
pub fn irradiance(power: f32, r: f32) -> f32 {
    power / (4.0 * std::f32::consts::PI * r * r)
}

#[inline]
pub fn sample(position: Vec3, power: f32, x: Vec3) -> Option<LightSample> {
    let d = position - x;
    let r = d.length();
    if !(r > 0.0) {
        return None;
    }
    Some(LightSample { l: d / r, distance: r, e: irradiance(power, r) })
}
