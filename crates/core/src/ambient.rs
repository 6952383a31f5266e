//! `ambient.irradiance = "auto"`: the ambient term estimated from the lights and the geometry.
//!
//! Flux balance of an enclosure: light of total flux Φ enters a closed set of surfaces of total
//! area A and mean reflectance ρ̄. After the first bounce the surfaces reflect ρ̄Φ, after the
//! second ρ̄²Φ, …; spread evenly over A, the irradiance of all bounces but the first (direct)
//! one is E_a = (Φ/A)·(ρ̄ + ρ̄² + …) = (Φ/A)·ρ̄/(1 − ρ̄). This is exact for an integrating
//! sphere (where every point sees every other equally) and an estimate elsewhere.
//! Per RGB channel: Φ_total = Σ Φ_i·C_light,i, with
//! - point: Φ;  directional: E·π·R², R the radius of the bounding sphere of the finite geometry;
//! - spot: the flux emitted into its cone under its falloff,
//!   warn: Φ/2·(1 − cos^(n+1) θ)/((n+1) cos^n θ);  smooth: Φ/2·((1 − cos θ_i) + (cos θ_i − cos θ)/2);
//! - area light (emissive surface): π·emission·area (one-sided Lambertian emitter).

use glam::Vec3;

use crate::light::{Falloff, LightKind};
use crate::scene::{AmbientIrradiance, Scene, Shape};

/// Area of each triangle of a mesh, m².
pub fn triangle_area(p: [Vec3; 3]) -> f32 {
    0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length()
}

/// Flux (W) that a spot of power Φ emits into its cone: Φ/(4π)·∫ factor dω.
pub fn spot_flux(power: f32, cutoff: f32, exponent: f32, falloff: Falloff) -> f32 {
    let c = cutoff.cos() as f64;
    let p = power as f64;
    let f = match falloff {
        Falloff::Warn => {
            let n = exponent as f64;
            p / 2.0 * (1.0 - c.powf(n + 1.0)) / ((n + 1.0) * c.powf(n))
        }
        // ∫_{cos θ}^{1} smoothstep(cos θ, cos θ_i, μ) dμ = (1 − cos θ_i) + (cos θ_i − cos θ)/2.
        Falloff::Smooth { inner } => {
            let ci = (inner as f64).cos();
            p / 2.0 * ((1.0 - ci) + (ci - c) / 2.0)
        }
    };
    f as f32
}

/// The parts of the estimate, as `illum check` prints them.
#[derive(Debug, Clone, Copy)]
pub struct AutoAmbient {
    /// Φ_total per channel, W.
    pub flux: Vec3,
    /// A_total, total area of the finite surfaces.
    pub area: f32,
    /// ρ̄, area-weighted mean diffuse reflectance per channel.
    pub rho: Vec3,
    /// E_a per channel, W/m².
    pub irradiance: Vec3,
}

/// Why "auto" cannot be used with this scene, if it cannot.
pub fn check_auto(scene: &Scene) -> Result<(), String> {
    estimate(scene).map(|_| ())
}

/// E_a = (Φ_total / A_total)·ρ̄/(1 − ρ̄), per RGB channel.
pub fn estimate(scene: &Scene) -> Result<AutoAmbient, String> {
    if scene.objects.iter().any(|o| matches!(o.shape, Shape::Plane { .. })) {
        return Err("\"auto\" needs finite geometry: an infinite plane has infinite area; use a quad instead".into());
    }
    let mut area = 0.0f64;
    let mut rho_area = glam::DVec3::ZERO;
    let mut flux = glam::DVec3::ZERO;
    let mut add = |a: f64, mat: u32| {
        let m = &scene.materials[mat as usize];
        area += a;
        rho_area += m.diffuse.as_dvec3() * a;
        flux += std::f64::consts::PI * m.emission.as_dvec3() * a;
    };
    for o in &scene.objects {
        match &o.shape {
            Shape::Sphere { radius, .. } => add(4.0 * std::f64::consts::PI * (*radius as f64).powi(2), o.material),
            Shape::Quad { edge1, edge2, .. } => add(edge1.cross(*edge2).length() as f64, o.material),
            Shape::Mesh(m) => {
                for i in 0..m.triangles.len() {
                    add(triangle_area(m.triangle(i)) as f64, m.materials[i]);
                }
            }
            Shape::Plane { .. } => {}
        }
    }
    if !(area > 0.0) {
        return Err("\"auto\" needs finite surfaces with area (spheres, quads or meshes)".into());
    }
    let bounds_radius = scene.finite_bounds().map(|(lo, hi)| 0.5 * (hi - lo).length()).unwrap_or(0.0) as f64;
    for l in &scene.lights {
        let phi = match &l.kind {
            LightKind::Point { power, .. } => *power as f64,
            LightKind::Spot { cutoff, exponent, power, falloff, .. } => {
                spot_flux(*power, *cutoff, *exponent, *falloff) as f64
            }
            LightKind::Directional { irradiance, .. } => {
                *irradiance as f64 * std::f64::consts::PI * bounds_radius * bounds_radius
            }
        };
        flux += phi * l.color.as_dvec3();
    }
    let rho = rho_area / area;
    if rho.max_element() >= 1.0 {
        return Err(format!(
            "\"auto\" needs a mean diffuse reflectance below 1 (got [{:.3}, {:.3}, {:.3}]): light would never die out",
            rho.x, rho.y, rho.z
        ));
    }
    let e = flux / area * rho / (glam::DVec3::ONE - rho);
    Ok(AutoAmbient { flux: flux.as_vec3(), area: area as f32, rho: rho.as_vec3(), irradiance: e.as_vec3() })
}

/// E_a per RGB channel (W/m²): the number in the file times [1, 1, 1], or the auto estimate.
pub fn irradiance(scene: &Scene) -> Vec3 {
    match scene.ambient.irradiance {
        AmbientIrradiance::Value(e) => Vec3::splat(e),
        AmbientIrradiance::Auto => estimate(scene).map(|a| a.irradiance).unwrap_or(Vec3::ZERO),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ factor dω by quadrature over μ = cos α (midpoint, 1e6 cells: error ≪ 1e-6).
    fn quad_flux(power: f64, cutoff: f32, exponent: f32, falloff: Falloff) -> f64 {
        let n = 1_000_000;
        let mut s = 0.0;
        for i in 0..n {
            let mu = -1.0 + 2.0 * (i as f64 + 0.5) / n as f64;
            s += crate::light::spot::spot_factor(mu as f32, cutoff, exponent, falloff) as f64 * 2.0 / n as f64;
        }
        power / (4.0 * std::f64::consts::PI) * 2.0 * std::f64::consts::PI * s
    }

    #[test]
    fn spot_flux_closed_forms_match_quadrature() {
        for (cut, n) in [(30f32, 0.0f32), (45.0, 3.0), (10.0, 50.0), (80.0, 1.0)] {
            let c = cut.to_radians();
            let a = spot_flux(100.0, c, n, Falloff::Warn) as f64;
            let b = quad_flux(100.0, c, n, Falloff::Warn);
            assert!((a - b).abs() / b < 1e-4, "warn {cut} {n}: {a} vs {b}");
            let f = Falloff::Smooth { inner: 0.75 * c };
            let a = spot_flux(100.0, c, 0.0, f) as f64;
            let b = quad_flux(100.0, c, 0.0, f);
            assert!((a - b).abs() / b < 1e-4, "smooth {cut}: {a} vs {b}");
        }
    }
}
