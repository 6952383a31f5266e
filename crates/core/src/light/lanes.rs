//! Light samples at `N` shading points at once, struct of arrays: lane j is
//! [`PreparedLight::sample`] at point j, bit for bit. The equations are those of the light's
//! own file (`point.rs`, `spot.rs`, `directional.rs`), written lane by lane in the same
//! operation order, with branches turned into lane masks, so that a compiler can run them
//! several points to an instruction (square roots and divisions are most of a sample's cost,
//! and their vector forms round exactly as the scalar ones do).

// Lane loops index several arrays by the same lane (the form a compiler vectorises).
#![allow(clippy::needless_range_loop)]

use super::{point, spot, LightKind, PreparedLight};

/// `N` light samples, struct of arrays. Lanes where `has` is false (the scalar sample is
/// `None`: outside a spot's cone, beyond a range, or at the light itself) hold unspecified
/// values.
#[derive(Debug, Clone, Copy)]
pub struct SampleLanes<const N: usize> {
    /// L per axis: the unit vector from the point towards the light.
    pub l: [[f32; N]; 3],
    /// Distance to the light (scene units); +inf for directional lights.
    pub distance: [f32; N],
    /// E, irradiance on a surface facing the light, W/m².
    pub e: [f32; N],
    pub has: [bool; N],
}

impl PreparedLight<'_> {
    /// [`PreparedLight::sample`] at the points `x[axis][j]`, lane by lane.
    #[inline(always)]
    pub fn sample_lanes<const N: usize>(&self, x: &[[f32; N]; 3]) -> SampleLanes<N> {
        let mut s = SampleLanes { l: [[0.0; N]; 3], distance: [0.0; N], e: [0.0; N], has: [false; N] };
        match (&self.light.kind, &self.cone) {
            (LightKind::Point { position, power }, _) => {
                for j in 0..N {
                    // d = P − x, r = |d|, L = d/r, E = Φ/(4πr²): `point::sample`.
                    let d = [position.x - x[0][j], position.y - x[1][j], position.z - x[2][j]];
                    let r = ((d[0] * d[0] + d[1] * d[1]) + d[2] * d[2]).sqrt();
                    for a in 0..3 {
                        s.l[a][j] = d[a] / r;
                    }
                    s.distance[j] = r;
                    s.e[j] = point::irradiance(*power, r);
                    s.has[j] = r > 0.0;
                }
            }
            (LightKind::Directional { direction, irradiance }, _) => {
                let l = -*direction;
                for j in 0..N {
                    for a in 0..3 {
                        s.l[a][j] = l[a];
                    }
                    s.distance[j] = f32::INFINITY;
                    s.e[j] = *irradiance;
                    s.has[j] = true;
                }
            }
            (LightKind::Spot { position, direction, cutoff, exponent, power, falloff }, cone) => {
                let cone = cone.unwrap_or_else(|| spot::Cone::new(*cutoff, *exponent, *falloff));
                // −I·D per lane, then the cone factor k, then E = Φ/(4πd²)·k: `spot::sample_cone`.
                let mut cos_alpha = [0.0f32; N];
                for j in 0..N {
                    let t = [position.x - x[0][j], position.y - x[1][j], position.z - x[2][j]];
                    let d = ((t[0] * t[0] + t[1] * t[1]) + t[2] * t[2]).sqrt();
                    for a in 0..3 {
                        s.l[a][j] = t[a] / d;
                    }
                    s.distance[j] = d;
                    cos_alpha[j] = -((s.l[0][j] * direction.x + s.l[1][j] * direction.y) + s.l[2][j] * direction.z);
                }
                let mut k = [0.0f32; N];
                match cone.cos_inner {
                    Some(cos_inner) => {
                        for j in 0..N {
                            k[j] = spot::smoothstep(cone.cos_cutoff, cos_inner, cos_alpha[j]);
                        }
                    }
                    // (−I·D / cos θ)^n: a libm call, lane by lane.
                    None => {
                        for j in 0..N {
                            k[j] = cone.factor(cos_alpha[j]);
                        }
                    }
                }
                for j in 0..N {
                    s.e[j] = point::irradiance(*power, s.distance[j]) * k[j];
                    s.has[j] = s.distance[j] > 0.0 && !(k[j] <= 0.0);
                }
            }
        }
        if let Some(r) = self.light.range {
            for j in 0..N {
                if s.distance[j].is_finite() {
                    let w = (1.0 - (s.distance[j] / r).powi(4)).clamp(0.0, 1.0);
                    s.e[j] *= w;
                    s.has[j] &= w > 0.0;
                }
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::light::{Falloff, Light};

    fn lights() -> Vec<Light> {
        let spot = |falloff| LightKind::Spot {
            position: Vec3::new(0.3, 2.0, -0.4),
            direction: Vec3::new(0.1, -1.0, 0.2).normalize(),
            cutoff: 0.6,
            exponent: 7.0,
            power: 90.0,
            falloff,
        };
        let kinds = [
            LightKind::Point { position: Vec3::new(0.5, 1.5, 0.25), power: 100.0 },
            LightKind::Directional { direction: Vec3::new(0.4, -1.0, -0.6).normalize(), irradiance: 2.5 },
            spot(Falloff::Warn),
            spot(Falloff::Smooth { inner: 0.4 }),
        ];
        let mut out = Vec::new();
        for kind in kinds {
            for range in [None, Some(1.7)] {
                out.push(Light { kind: kind.clone(), color: Vec3::ONE, shadows: true, range });
            }
        }
        out
    }

    /// Bit for bit the scalar sample at every lane, over points near and far, inside and
    /// outside the cones and ranges, and at a light's own position.
    #[test]
    fn lanes_are_the_scalar_samples_bit_for_bit() {
        const N: usize = 32;
        let mut seed = 0x9e37_79b9u32;
        let mut rand = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed as f32 / u32::MAX as f32
        };
        for light in lights() {
            let prepared = light.prepare();
            let mut lit = 0;
            for round in 0..64 {
                let mut x = [[0.0f32; N]; 3];
                for j in 0..N {
                    for a in 0..3 {
                        x[a][j] = (rand() - 0.5) * 6.0;
                    }
                }
                if round == 0 {
                    if let LightKind::Point { position, .. } | LightKind::Spot { position, .. } = light.kind {
                        (x[0][3], x[1][3], x[2][3]) = (position.x, position.y, position.z);
                    }
                }
                let lanes = prepared.sample_lanes(&x);
                for j in 0..N {
                    let p = Vec3::new(x[0][j], x[1][j], x[2][j]);
                    let scalar = light.sample(p);
                    assert_eq!(lanes.has[j], scalar.is_some(), "{:?} at {p}", light.kind);
                    if let Some(s) = scalar {
                        lit += 1;
                        let l = Vec3::new(lanes.l[0][j], lanes.l[1][j], lanes.l[2][j]);
                        assert_eq!(l.to_array().map(f32::to_bits), s.l.to_array().map(f32::to_bits));
                        assert_eq!(lanes.distance[j].to_bits(), s.distance.to_bits());
                        assert_eq!(lanes.e[j].to_bits(), s.e.to_bits(), "{:?} at {p}", light.kind);
                    }
                }
            }
            // Both sides of every cone and range edge are exercised.
            let edged = matches!(light.kind, LightKind::Spot { .. })
                || light.range.is_some() && !matches!(light.kind, LightKind::Directional { .. });
            assert!(lit > 5 && (lit < 64 * N || !edged), "{:?}: {lit} lanes lit", light.kind);
        }
    }
}
