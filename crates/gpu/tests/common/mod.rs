//! Helpers shared by the GPU image tests.
#![allow(dead_code)]

use glam::Vec3;
use illum_core::image::Image;
use illum_core::scene::Scene;
use illum_cpu::World;

/// Material id, distance and shading normal of each pixel-centre primary ray (u32::MAX
/// where it misses).
pub fn id_depth(scene: &Scene, world: &World) -> Vec<(u32, f32, Vec3)> {
    let (w, h) = (scene.render.width, scene.render.height);
    let f = scene.camera.frame(w, h);
    let mut out = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let d = f.direction(x as f32 + 0.5, y as f32 + 0.5);
            out.push(match world.intersect(f.origin, d, 0.0, f32::INFINITY) {
                Some(hit) => (hit.material, hit.t, hit.ns),
                None => (u32::MAX, f32::INFINITY, Vec3::ZERO),
            });
        }
    }
    out
}

pub fn edge_mask(scene: &Scene, world: &World, trace: &Image) -> Vec<bool> {
    let (w, h) = (scene.render.width as i64, scene.render.height as i64);
    let ids = id_depth(scene, world);
    let mut mask = vec![false; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let (m, t, ns) = ids[i];
            let l = trace.pixels[i].max_element();
            'n: for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w || ny >= h {
                        continue;
                    }
                    let j = (ny * w + nx) as usize;
                    let (m2, t2, ns2) = ids[j];
                    let l2 = trace.pixels[j].max_element();
                    let depth_jump = t.is_finite() && t2.is_finite() && (t - t2).abs() > 0.1 * t.min(t2);
                    let crease = m != u32::MAX && m2 != u32::MAX && ns.dot(ns2) < 0.9;
                    let light_jump = (l - l2).abs() > 0.25 * l.max(l2) + 1e-3;
                    if m != m2 || depth_jump || crease || light_jump {
                        mask[i] = true;
                        break 'n;
                    }
                }
            }
        }
    }
    mask
}

/// A scene with shadows off and mirrors removed, at a test resolution, one sample per pixel.
pub fn prepare(mut s: Scene, w: u32, h: u32) -> Scene {
    s.render.width = w;
    s.render.height = h;
    s.render.samples = 1;
    s.ambient.occlusion_samples = 0;
    for l in &mut s.lights {
        l.shadows = false;
    }
    for m in &mut s.materials {
        m.mirror = Vec3::ZERO;
    }
    s
}
