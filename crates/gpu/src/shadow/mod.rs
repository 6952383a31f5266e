//! Shadow maps (shadow.wgsl: the pass; lookup.wgsl: S_i in the forward pass).
//!
//! - spot lights with cutoff ≤ 60°: one perspective view along the axis, half-angle
//!   cutoff + 2°; wider spots and point lights: a cube of six 92° perspective views (2° of
//!   overlap so that PCF taps near a face's edge stay inside that face);
//! - directional lights: one orthographic view fitted to the bounding sphere of the finite
//!   geometry (half-width R, depth range 2R), so every finite occluder is inside it.
//!
//! Depth is reverse Z everywhere (1 at the near plane; 0 at infinity or the far plane).
//! Biases: the receiver is moved along its geometric normal, towards the light, by
//! `SHADOW_NORMAL_OFFSET` texel footprints (a texel's world size at its distance): that clears
//! the depth the map holds for the receiver's own surface over the whole texel at slopes up to
//! ~63° (tan 63° ≈ 2), and a bit more with PCF's 3×3 taps, while moving contact shadows by
//! less than two texels. `SHADOW_DEPTH_BIAS` (relative, 1e-5) only absorbs the f32 rounding of
//! the two depth computations (map and lookup). The demos show neither acne nor peter-panning
//! at `SHADOW_RES`.

use glam::Vec3;
use illum_core::camera::CameraFrame;
use illum_core::light::LightKind;
use illum_core::scene::Scene;

use crate::shading::GpuLight;

pub const SHADOW_WGSL: &str = include_str!("shadow.wgsl");
pub const LOOKUP_WGSL: &str = include_str!("lookup.wgsl");

/// Texels per side of each shadow-map layer.
pub const SHADOW_RES: u32 = 2048;

crate::gpu_consts! { wgsl_consts;
    /// texel footprints (see the module docs)
    SHADOW_NORMAL_OFFSET: f32 = 2.0;
    /// relative; f32 rounding of the two depth computations
    SHADOW_DEPTH_BIAS: f32 = 1e-5;
}

crate::gpu_struct! {
    /// One layer of the shadow map: a light's view.
    pub struct GpuShadowView {
        /// clip_from_world, reverse Z
        pub clip_from_world: [[f32; 4]; 4],
        /// the light's position (perspective) or the centre of the box's near face (orthographic)
        pub eye: [f32; 3],
        /// 1: orthographic (directional light)
        pub ortho: u32,
        pub forward: [f32; 3],
        /// tan(fov/2) (perspective) or the box's half-width, scene units (orthographic)
        pub extent: f32,
        pub right: [f32; 3],
        /// texels per side
        pub size: f32,
        pub up: [f32; 3],
        /// world size of a texel: at unit distance (perspective) or absolute (orthographic)
        pub texel: f32,
    }
}

/// A frame looking along `forward` (unit), with an up vector not parallel to it.
fn frame_along(eye: Vec3, forward: Vec3, tan_half: f32) -> CameraFrame {
    let helper = if forward.y.abs() > 0.9 { Vec3::Z } else { Vec3::Y };
    let right = forward.cross(helper).normalize();
    let up = right.cross(forward);
    CameraFrame { origin: eye, forward, right, up, tan_half, width: SHADOW_RES, height: SHADOW_RES }
}

fn perspective(f: &CameraFrame, near: f32) -> GpuShadowView {
    GpuShadowView {
        clip_from_world: crate::raster::clip_from_world(f, near).to_cols_array_2d(),
        eye: f.origin.into(),
        ortho: 0,
        forward: f.forward.into(),
        extent: f.tan_half,
        right: f.right.into(),
        size: SHADOW_RES as f32,
        up: f.up.into(),
        texel: 2.0 * f.tan_half / SHADOW_RES as f32,
    }
}

/// The cube faces +X, −X, +Y, −Y, +Z, −Z, each 92° wide.
fn cube(position: Vec3, near: f32) -> Vec<GpuShadowView> {
    let tan_half = 46f32.to_radians().tan();
    [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z].iter().map(|&d| perspective(&frame_along(position, d, tan_half), near)).collect()
}

/// The orthographic box along `direction` around the sphere (c, r): depth 1 at the near face.
fn ortho(direction: Vec3, c: Vec3, r: f32) -> GpuShadowView {
    let r = r * 1.01 + 1e-4; // margin so the silhouettes of the outermost objects fit
    let eye = c - direction * r;
    let f = frame_along(eye, direction, r);
    let depth = 2.0 * r;
    // rows: x = right·(p − eye)/r, y = up·(p − eye)/r, z = 1 − forward·(p − eye)/depth, w = 1.
    let rows = [
        (f.right / r).extend(-f.right.dot(eye) / r),
        (f.up / r).extend(-f.up.dot(eye) / r),
        (-f.forward / depth).extend(1.0 + f.forward.dot(eye) / depth),
        glam::Vec4::W,
    ];
    let m = glam::Mat4::from_cols(rows[0], rows[1], rows[2], rows[3]).transpose();
    GpuShadowView {
        clip_from_world: m.to_cols_array_2d(),
        eye: eye.into(),
        ortho: 1,
        forward: f.forward.into(),
        extent: r,
        right: f.right.into(),
        size: SHADOW_RES as f32,
        up: f.up.into(),
        texel: 2.0 * r / SHADOW_RES as f32,
    }
}

/// The shadow views of all lights; sets each light's `shadow_layer` and `shadow_count`.
pub fn shadow_views(scene: &Scene, lights: &mut [GpuLight]) -> Vec<GpuShadowView> {
    let bounds = scene.finite_bounds().map(|(lo, hi)| (0.5 * (lo + hi), 0.5 * (hi - lo).length()));
    // 1e-4 of the scene's size: occluders nearer a light than that cast no shadow.
    let near = bounds.map(|(_, r)| 1e-4 * r.max(1e-3)).unwrap_or(1e-4);
    let mut views = Vec::new();
    for (gl, l) in lights.iter_mut().zip(&scene.lights) {
        if !l.shadows {
            continue;
        }
        let start = views.len() as u32;
        match &l.kind {
            LightKind::Point { position, .. } => views.extend(cube(*position, near)),
            LightKind::Spot { position, direction, cutoff, .. } => {
                // Both falloffs are zero beyond the cutoff, so the cone is the view.
                let outer = *cutoff;
                if outer <= 60f32.to_radians() {
                    let f = frame_along(*position, direction.normalize(), (outer + 2f32.to_radians()).tan());
                    views.push(perspective(&f, near));
                } else {
                    views.extend(cube(*position, near));
                }
            }
            LightKind::Directional { direction, .. } => match bounds {
                Some((c, r)) => views.push(ortho(direction.normalize(), c, r)),
                None => continue, // only infinite planes: nothing finite casts a shadow
            },
        }
        gl.shadow_layer = start;
        gl.shadow_count = views.len() as u32 - start;
    }
    views
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ortho_view_maps_the_bounding_sphere_into_the_unit_box() {
        let v = ortho(Vec3::new(0.3, -1.0, 0.2).normalize(), Vec3::new(1.0, 2.0, 3.0), 5.0);
        let m = glam::Mat4::from_cols_array_2d(&v.clip_from_world);
        let d = Vec3::from_array(v.forward);
        let near = m * (Vec3::new(1.0, 2.0, 3.0) - d * 5.0).extend(1.0);
        let far = m * (Vec3::new(1.0, 2.0, 3.0) + d * 5.0).extend(1.0);
        // Depth 1 at the near face (reverse Z), 0 at the far face; within the 1 % margin.
        assert!(near.z > 0.99 && near.z <= 1.0 && far.z >= 0.0 && far.z < 0.01, "{near} {far}");
    }
}
