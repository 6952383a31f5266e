//! Directional light: the source is at infinity; L = −direction, E = the given irradiance.

use glam::Vec3;

use super::LightSample;

#[inline]
pub fn sample(direction: Vec3, irradiance: f32) -> LightSample {
    LightSample { l: -direction, distance: f32::INFINITY, e: irradiance }
}
