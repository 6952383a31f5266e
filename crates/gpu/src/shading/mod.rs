//! The WGSL twins of `illum_core::shading` and `illum_core::light` (shading.wgsl, beside this
//! file): the same function names, the same argument order, the same equations (see
//! `illum_core::shading` for both conventions, stated once). Materials and lights reach the GPU
//! as the `#[repr(C)]` structs below, whose WGSL text is generated (`crate::layout`).
//!
//! Where WGSL cannot take the Rust argument, the twin flattens it in place:
//! `spot_factor(cos_alpha, cutoff, exponent, falloff, inner)` for Rust's
//! `spot_factor(cos_alpha, cutoff, exponent, Falloff::Smooth { inner })`, and materials and
//! conventions become `GpuMaterial` and a `CONV_*` constant.

use glam::Vec3;
use illum_core::light::{Falloff, Light, LightKind};
use illum_core::shading::{Convention, Material, Model};

/// The WGSL source of the shading twins (without the generated prelude).
pub const SHADING_WGSL: &str = include_str!("shading.wgsl");

crate::gpu_consts! { wgsl_consts;
    /// π
    PI: f32 = std::f32::consts::PI;
    /// 1/π
    FRAC_1_PI: f32 = std::f32::consts::FRAC_1_PI;
    /// log2(e)
    LOG2_E: f32 = std::f32::consts::LOG2_E;
    MODEL_LAMBERT: u32 = 0;
    MODEL_PHONG: u32 = 1;
    MODEL_BLINN_PHONG: u32 = 2;
    CONV_PHYSICAL: u32 = 0;
    CONV_LECTURE: u32 = 1;
    LIGHT_POINT: u32 = 0;
    LIGHT_DIRECTIONAL: u32 = 1;
    LIGHT_SPOT: u32 = 2;
    FALLOFF_WARN: u32 = 0;
    FALLOFF_SMOOTH: u32 = 1;
}

crate::gpu_struct! {
    /// A material (see `illum_core::shading::Material`); reflectances already times colour.
    pub struct GpuMaterial {
        /// ρd·C_diff (dimensionless)
        pub diffuse: [f32; 3],
        /// n, the Phong exponent
        pub shininess: f32,
        /// ρs·C_spec (dimensionless)
        pub specular: [f32; 3],
        /// MODEL_*
        pub model: u32,
        /// ρa·C_amb (dimensionless)
        pub ambient: [f32; 3],
        pub _pad0: f32,
        /// mirror reflectance (dimensionless)
        pub mirror: [f32; 3],
        pub _pad1: f32,
        /// emitted radiance, W/(m²·sr)
        pub emission: [f32; 3],
        pub _pad2: f32,
    }
}

crate::gpu_struct! {
    /// A light (see `illum_core::light`).
    pub struct GpuLight {
        /// P (scene units); unused by directional lights
        pub position: [f32; 3],
        /// LIGHT_*
        pub kind: u32,
        /// unit direction the light travels (directional) or the spot axis D
        pub direction: [f32; 3],
        /// Φ, watts (point, spot) or E, W/m² (directional)
        pub power: f32,
        /// C_light (linear RGB)
        pub color: [f32; 3],
        /// half-angle θ, radians (spot)
        pub cutoff: f32,
        /// Warn exponent n (spot)
        pub exponent: f32,
        /// FALLOFF_*
        pub falloff: u32,
        /// θ_inner, radians (spot, falloff smooth)
        pub inner: f32,
        /// 1: shadows are cast towards this light; 0: S = 1
        pub shadows: u32,
        /// first layer of its shadow views in the shadow-map array
        pub shadow_layer: u32,
        /// 0 (no shadow map), 1 (one view), 6 (a cube) or CASCADES (a directional light's)
        pub shadow_count: u32,
        /// glTF's range (scene units): E × clamp(1 − (d/range)⁴, 0, 1); 0 = unlimited
        pub range: f32,
        pub _pad1: u32,
    }
}

pub fn model_id(m: Model) -> u32 {
    match m {
        Model::Lambert => MODEL_LAMBERT,
        Model::Phong => MODEL_PHONG,
        Model::BlinnPhong => MODEL_BLINN_PHONG,
    }
}

pub fn convention_id(c: Convention) -> u32 {
    match c {
        Convention::Physical => CONV_PHYSICAL,
        Convention::Lecture => CONV_LECTURE,
    }
}

impl From<&Material> for GpuMaterial {
    fn from(m: &Material) -> Self {
        GpuMaterial {
            diffuse: m.diffuse.into(),
            shininess: m.shininess,
            specular: m.specular.into(),
            model: model_id(m.model),
            ambient: m.ambient.into(),
            mirror: m.mirror.into(),
            emission: m.emission.into(),
            ..Default::default()
        }
    }
}

impl From<&Light> for GpuLight {
    fn from(l: &Light) -> Self {
        let mut g = GpuLight {
            color: l.color.into(),
            shadows: l.shadows as u32,
            range: l.range.unwrap_or(0.0),
            ..Default::default()
        };
        match &l.kind {
            LightKind::Point { position, power } => {
                g.kind = LIGHT_POINT;
                g.position = (*position).into();
                g.power = *power;
            }
            LightKind::Directional { direction, irradiance } => {
                g.kind = LIGHT_DIRECTIONAL;
                g.direction = (*direction).into();
                g.power = *irradiance;
            }
            LightKind::Spot { position, direction, cutoff, exponent, power, falloff } => {
                g.kind = LIGHT_SPOT;
                g.position = (*position).into();
                g.direction = (*direction).into();
                g.cutoff = *cutoff;
                g.exponent = *exponent;
                g.power = *power;
                (g.falloff, g.inner) = match falloff {
                    Falloff::Warn => (FALLOFF_WARN, 0.0),
                    Falloff::Smooth { inner } => (FALLOFF_SMOOTH, *inner),
                };
            }
        }
        g
    }
}

/// `Vec3` from a shared struct's field.
pub fn v3(a: [f32; 3]) -> Vec3 {
    Vec3::from_array(a)
}

#[cfg(test)]
mod kernel_test;
