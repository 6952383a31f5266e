//! Materials and BRDFs: the lecture's illumination models in both conventions.
//!
//! # Conventions (stated once, here)
//! All direction vectors are unit length and point **away** from the surface: N the shading
//! normal (turned to face the viewer: surfaces are two-sided), V towards the eye, L towards the
//! light. `*_f()` functions are BRDF values f (1/sr) and **exclude** the cosine; the engine
//! multiplies by max(N·L, 0). R = 2(N·L)N − L is the lecture's R = I − 2N(I·N) with I = −L;
//! H = (V + L)/|V + L|.
//!
//! At a shading point, light i delivers irradiance E_i (W/m²) on a surface facing it
//! (see `light/`), colour C_light,i and visibility S_i ∈ {0, 1}.
//!
//! **physical** (default; energy-normalised, the light colour scales every term it lights):
//! ```text
//! L_o = emission + (ρa/π)·E_a·C_a·A(x) + Σ_i S_i·C_light,i·E_i·max(N·L_i, 0)·[ρd/π + f_s]
//!       + mirror·L(x, reflect(−V, N))
//! lambert:     f_s = 0
//! phong:       f_s = ρs·(n+2)/(2π)·max(V·R, 0)^n
//! blinn-phong: f_s = ρs·(n+2)(n+4)/(8π(2^(−n/2) + n))·max(N·H, 0)^n
//! ```
//! **lecture** (the "Incorporating Colour" slide, term by term, unnormalised):
//! ```text
//! L_o = emission + Σ_i E_i·[C_amb·ρa + S_i·(C_diff·ρd·max(N·L_i, 0) + C_spec·C_light,i·ρs·spec_i)]
//!       + C_a·C_amb·ρa·E_a·A(x) + mirror·L(x, reflect(−V, N))
//! spec_i = max(V·R, 0)^n (phong) or max(N·H, 0)^n (blinn-phong), and 0 where N·L_i ≤ 0.
//! ```
//! A scene's material stores the products ρd·C_diff (`diffuse`), ρs·C_spec (`specular`) and
//! ρa·C_amb (`ambient`), as RGB triples. A(x) is the ambient-occlusion factor (1 without AO).

pub mod blinn_phong;
#[cfg(test)]
pub(crate) mod chi2;
pub mod lambert;
mod lanes;
pub mod phong;
mod pow;

use glam::{Vec2, Vec3};

pub use lanes::{add_light_terms_lanes, MaterialLanes, TermLanes};
pub use pow::pow_lobe;
use pow::{pow_lobe_lanes, pow_lobe_one};

/// Which of the two sets of equations above is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Convention {
    Physical,
    Lecture,
}

impl Convention {
    pub const NAMES: [&'static str; 2] = ["physical", "lecture"];
    pub fn parse(s: &str) -> Option<Convention> {
        match s {
            "physical" => Some(Convention::Physical),
            "lecture" => Some(Convention::Lecture),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Convention::Physical => "physical",
            Convention::Lecture => "lecture",
        }
    }
}

/// The specular model of a material.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    Lambert,
    Phong,
    BlinnPhong,
}

impl Model {
    pub const NAMES: [&'static str; 3] = ["lambert", "phong", "blinn-phong"];
    pub fn parse(s: &str) -> Option<Model> {
        match s {
            "lambert" => Some(Model::Lambert),
            "phong" => Some(Model::Phong),
            "blinn-phong" => Some(Model::BlinnPhong),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Model::Lambert => "lambert",
            Model::Phong => "phong",
            Model::BlinnPhong => "blinn-phong",
        }
    }
}

/// Surface data (the lecture's ρa, ρd, ρs, n), each reflectance already times its colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub name: String,
    pub model: Model,
    /// ρd·C_diff, diffuse reflectance (dimensionless).
    pub diffuse: Vec3,
    /// ρs·C_spec, specular reflectance (dimensionless).
    pub specular: Vec3,
    /// n, the Phong exponent (≥ 0).
    pub shininess: f32,
    /// ρa·C_amb, ambient reflectance (dimensionless).
    pub ambient: Vec3,
    /// Reflectance of ideal mirror reflection (recursive rays).
    pub mirror: Vec3,
    /// Emitted radiance, W/(m²·sr), from the front face.
    pub emission: Vec3,
}

impl Default for Material {
    fn default() -> Self {
        let diffuse = Vec3::splat(0.8);
        Material {
            name: String::new(),
            model: Model::Lambert,
            diffuse,
            specular: Vec3::ZERO,
            shininess: 32.0,
            ambient: diffuse,
            mirror: Vec3::ZERO,
            emission: Vec3::ZERO,
        }
    }
}

/// Reflected radiance split by term, W/(m²·sr).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Terms {
    pub ambient: Vec3,
    pub diffuse: Vec3,
    pub specular: Vec3,
}

impl Terms {
    pub fn total(&self) -> Vec3 {
        self.ambient + self.diffuse + self.specular
    }
}

impl std::ops::AddAssign for Terms {
    fn add_assign(&mut self, o: Terms) {
        self.ambient += o.ambient;
        self.diffuse += o.diffuse;
        self.specular += o.specular;
    }
}

/// The physical specular BRDF value f_s without ρs (1/sr), for the material's model.
#[inline]
pub fn specular_f(model: Model, n: Vec3, l: Vec3, v: Vec3, shininess: f32) -> f32 {
    match model {
        Model::Lambert => 0.0,
        Model::Phong => phong::phong_f(n, l, v, shininess),
        Model::BlinnPhong => blinn_phong::blinn_phong_f(n, l, v, shininess),
    }
}

/// The normalisation of the model's physical lobe (1/sr): [`specular_f`] is it times the
/// lecture's lobe, for every model (0 for Lambert).
#[inline]
pub fn specular_norm(model: Model, shininess: f32) -> f32 {
    match model {
        Model::Lambert => 0.0,
        Model::Phong => phong::phong_norm(shininess),
        Model::BlinnPhong => blinn_phong::blinn_phong_norm(shininess),
    }
}

/// The lecture's unnormalised specular lobe spec_i (dimensionless), 0 where N·L ≤ 0.
#[inline]
pub fn specular_lobe(model: Model, n: Vec3, l: Vec3, v: Vec3, shininess: f32) -> f32 {
    if n.dot(l) <= 0.0 {
        return 0.0;
    }
    match model {
        Model::Lambert => 0.0,
        Model::Phong => phong::phong_lobe(n, l, v, shininess),
        Model::BlinnPhong => blinn_phong::blinn_phong_lobe(n, l, v, shininess),
    }
}

/// The full physical BRDF f = ρd/π + ρs·f_s (1/sr), per channel; excludes the cosine.
#[inline]
pub fn brdf(m: &Material, n: Vec3, l: Vec3, v: Vec3) -> Vec3 {
    lambert::lambert_f(m.diffuse) + m.specular * specular_f(m.model, n, l, v, m.shininess)
}

/// What light i adds at a shading point: E = irradiance on a surface facing the light (W/m²),
/// `c_light` its colour, `s` the visibility S_i ∈ [0, 1].
///
/// Always inlined: called per light per shading point, and called it stalls on its vector
/// arguments (stored piecewise by the caller, loaded whole: no store forwarding), measured
/// at a third of its cost.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn light_terms(m: &Material, conv: Convention, n: Vec3, v: Vec3, l: Vec3, e: f32, c_light: Vec3, s: f32) -> Terms {
    let n_dot_l = n.dot(l).max(0.0);
    match conv {
        Convention::Physical => {
            if n_dot_l <= 0.0 || e <= 0.0 || s <= 0.0 {
                return Terms::default();
            }
            let k = c_light * (s * e * n_dot_l);
            Terms {
                ambient: Vec3::ZERO,
                diffuse: k * lambert::lambert_f(m.diffuse),
                specular: k * m.specular * specular_f(m.model, n, l, v, m.shininess),
            }
        }
        Convention::Lecture => Terms {
            ambient: m.ambient * e,
            diffuse: m.diffuse * (e * s * n_dot_l),
            specular: m.specular * c_light * (e * s * specular_lobe(m.model, n, l, v, m.shininess)),
        },
    }
}

/// The global ambient term: (ρa/π)·E_a·C_a·A (physical) or C_a·C_amb·ρa·E_a·A (lecture).
/// `e_a` is E_a per RGB channel (W/m²), `c_a` the ambient colour, `a` the occlusion factor A(x).
#[inline]
pub fn ambient_term(m: &Material, conv: Convention, e_a: Vec3, c_a: Vec3, a: f32) -> Vec3 {
    match conv {
        Convention::Physical => m.ambient * std::f32::consts::FRAC_1_PI * e_a * c_a * a,
        Convention::Lecture => c_a * m.ambient * e_a * a,
    }
}

/// R = 2(N·L)N − L, the mirror direction of L about N.
#[inline]
pub fn reflect(l: Vec3, n: Vec3) -> Vec3 {
    2.0 * n.dot(l) * n - l
}

/// An orthonormal basis (t, b) with t × b = n, for unit n (Duff et al. 2017, "Building an
/// Orthonormal Basis, Revisited": branchless and exact).
#[inline]
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// A direction of the cos^n lobe around unit `axis`, pdf (n+1)/(2π)·cos^n α per steradian
/// (α the angle to the axis), from u ∈ [0, 1)²: cos α = (1 − u.x)^(1/(n+1)), φ = 2π·u.y.
/// n = 1 is the cosine-weighted hemisphere. 1 − cos α is formed with `exp_m1` so that narrow
/// lobes (n = 10⁴) keep their shape in f32.
pub fn sample_cos_power(axis: Vec3, exponent: f32, u: Vec2) -> Vec3 {
    let one_minus_cos = -((1.0 - u.x).ln() / (exponent + 1.0)).exp_m1();
    let cos_a = 1.0 - one_minus_cos;
    let sin_a = (one_minus_cos * (2.0 - one_minus_cos)).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * u.y;
    let (t, b) = basis(axis);
    (t * (sin_a * phi.cos()) + b * (sin_a * phi.sin()) + axis * cos_a).normalize()
}

/// The pdf of [`sample_cos_power`]: (n+1)/(2π)·max(cos α, 0)^n, 1/sr.
pub fn pdf_cos_power(cos_a: f32, exponent: f32) -> f32 {
    if cos_a <= 0.0 {
        return 0.0;
    }
    (exponent + 1.0) / (2.0 * std::f32::consts::PI) * cos_a.min(1.0).powf(exponent)
}

#[cfg(test)]
pub(crate) mod albedo {
    //! Numerical directional albedo ∫ f_s(L)·max(N·L, 0) dω_L, for the lobe tests.
    use glam::Vec3;
    use std::f64::consts::PI;

    /// An orthonormal frame (t, b) around unit `z`.
    pub fn frame(z: Vec3) -> (Vec3, Vec3) {
        let a = if z.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
        let t = a.cross(z).normalize();
        (t, z.cross(t))
    }

    /// ∫ g(ω) dω over the sphere, in coordinates (α, φ) around `axis`, integrating α only over
    /// [0, α_max] where the lobe is not negligible. Midpoint rule: `na` × `nphi` cells.
    pub fn integrate_around(axis: Vec3, alpha_max: f64, na: usize, nphi: usize, g: impl Fn(Vec3, f64) -> f64) -> f64 {
        let (t, b) = frame(axis);
        let (da, dp) = (alpha_max / na as f64, 2.0 * PI / nphi as f64);
        let mut sum = 0.0;
        for i in 0..na {
            let a = (i as f64 + 0.5) * da;
            let (sa, ca) = a.sin_cos();
            let mut ring = 0.0;
            for j in 0..nphi {
                let p = (j as f64 + 0.5) * dp;
                let w = (t * (sa * p.cos()) as f32 + b * (sa * p.sin()) as f32 + axis * ca as f32).normalize();
                ring += g(w, ca);
            }
            sum += ring * sa * da * dp;
        }
        sum
    }

    /// α beyond which cos^n α < 1e-14 (the lobe has no weight left there).
    pub fn alpha_max(n: f64) -> f64 {
        if n < 1.0 {
            return PI;
        }
        let c = (1e-14f64.ln() / n).exp();
        (c.acos() * 1.1).min(PI)
    }
}
