//! Light sources. Each gives, at a shading point x, the unit vector L towards it, the distance
//! to it, and E: the irradiance (W/m²) on a surface at x facing the light. The engines
//! multiply by max(N·L, 0) (physical) or use E as the lecture does.

pub mod directional;
mod lanes;
pub mod point;
pub mod spot;

use glam::Vec3;

pub use lanes::SampleLanes;
pub use spot::Falloff;

#[derive(Debug, Clone, PartialEq)]
pub enum LightKind {
    /// Isotropic point light: position, power Φ (W).
    Point { position: Vec3, power: f32 },
    /// Light from infinity: `direction` is the unit direction the light travels;
    /// `irradiance` E (W/m²) on a surface facing it.
    Directional { direction: Vec3, irradiance: f32 },
    /// Warn's spot light: position, unit axis `direction`, half-angle `cutoff` θ (radians),
    /// exponent n, power Φ (W) of the isotropic point light it restricts, falloff.
    Spot { position: Vec3, direction: Vec3, cutoff: f32, exponent: f32, power: f32, falloff: Falloff },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Light {
    pub kind: LightKind,
    /// C_light (linear RGB).
    pub color: Vec3,
    /// Whether shadow rays are traced (S_i = 1 when false).
    pub shadows: bool,
    /// glTF's `range` (scene units): E is multiplied by clamp(1 − (d/range)⁴, 0, 1) for point
    /// and spot lights. None (scene files) = unlimited.
    pub range: Option<f32>,
}

/// What a light delivers at a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightSample {
    /// Unit vector from the point towards the light.
    pub l: Vec3,
    /// Distance to the light (scene units); +inf for directional lights.
    pub distance: f32,
    /// E, irradiance on a surface facing the light, W/m².
    pub e: f32,
}

impl Light {
    /// L, distance and E at point `x`. None where the light delivers nothing (outside a spot
    /// cone, or at the light's own position).
    #[inline]
    pub fn sample(&self, x: Vec3) -> Option<LightSample> {
        self.prepare().sample(x)
    }

    /// The light with what its samples need computed once (a spot's cone cosines), for an
    /// engine that samples it at every shading point.
    pub fn prepare(&self) -> PreparedLight<'_> {
        let cone = match self.kind {
            LightKind::Spot { cutoff, exponent, falloff, .. } => Some(spot::Cone::new(cutoff, exponent, falloff)),
            _ => None,
        };
        PreparedLight { light: self, cone }
    }
}

/// A [`Light`] prepared for sampling ([`Light::prepare`]); [`PreparedLight::sample`] is
/// [`Light::sample`], bit for bit.
#[derive(Debug, Clone, Copy)]
pub struct PreparedLight<'a> {
    pub light: &'a Light,
    cone: Option<spot::Cone>,
}

impl PreparedLight<'_> {
    /// [`Light::sample`]. Always inlined: engines call it per light per shading point, and
    /// a call returns the sample through memory.
    #[inline(always)]
    pub fn sample(&self, x: Vec3) -> Option<LightSample> {
        let s = self.sample_unlimited(x)?;
        match self.light.range {
            Some(r) if s.distance.is_finite() => {
                let w = (1.0 - (s.distance / r).powi(4)).clamp(0.0, 1.0);
                (w > 0.0).then_some(LightSample { e: s.e * w, ..s })
            }
            _ => Some(s),
        }
    }

    #[inline(always)]
    fn sample_unlimited(&self, x: Vec3) -> Option<LightSample> {
        match (&self.light.kind, &self.cone) {
            (LightKind::Point { position, power }, _) => point::sample(*position, *power, x),
            (LightKind::Directional { direction, irradiance }, _) => Some(directional::sample(*direction, *irradiance)),
            (LightKind::Spot { position, direction, cutoff, exponent, power, falloff }, cone) => {
                let cone = cone.unwrap_or_else(|| spot::Cone::new(*cutoff, *exponent, *falloff));
                spot::sample_cone(*position, *direction, &cone, *power, x)
            }
        }
    }
}

impl Light {
    pub fn type_name(&self) -> &'static str {
        match self.kind {
            LightKind::Point { .. } => "point",
            LightKind::Directional { .. } => "directional",
            LightKind::Spot { .. } => "spot",
        }
    }
}
