//! Helpers shared by the integration tests: load a scene from TOML text, render it, and an
//! independent f64 camera (written from the format's text, not from illum's code).
#![allow(dead_code)]

use glam::DVec3;
use illum_core::image::Image;
use illum_core::scene::{load_str, Format, Scene};
use illum_cpu::{render, RenderOptions, World};

pub fn scene(toml: &str) -> Scene {
    load_str(toml, "test.toml", Format::Toml, None).unwrap_or_else(|e| panic!("{e}"))
}

pub fn render_scene(s: &Scene, threads: usize) -> Image {
    let w = World::new(s);
    render(s, &w, &RenderOptions { threads, ..Default::default() }).unwrap().image
}

/// The camera as docs/scene-format.md defines it, in f64.
pub struct Cam {
    pub pos: DVec3,
    pub fwd: DVec3,
    pub right: DVec3,
    pub up: DVec3,
    pub tan_half: f64,
    pub w: f64,
    pub h: f64,
}

impl Cam {
    pub fn new(pos: [f64; 3], look: [f64; 3], up: [f64; 3], fov_deg: f64, w: u32, h: u32) -> Cam {
        let pos = DVec3::from(pos);
        let fwd = (DVec3::from(look) - pos).normalize();
        let right = fwd.cross(DVec3::from(up)).normalize();
        let up = right.cross(fwd);
        Cam { pos, fwd, right, up, tan_half: (fov_deg.to_radians() / 2.0).tan(), w: w as f64, h: h as f64 }
    }
    /// Ray through the centre of pixel (i, j).
    pub fn ray(&self, i: u32, j: u32) -> DVec3 {
        let u = ((i as f64 + 0.5) / self.w * 2.0 - 1.0) * self.tan_half * self.w / self.h;
        let v = (1.0 - (j as f64 + 0.5) / self.h * 2.0) * self.tan_half;
        (self.fwd + u * self.right + v * self.up).normalize()
    }
    /// Continuous pixel x coordinate of a world point.
    pub fn project(&self, p: DVec3) -> (f64, f64) {
        let d = p - self.pos;
        let z = d.dot(self.fwd);
        let u = d.dot(self.right) / z;
        let v = d.dot(self.up) / z;
        ((u / (self.tan_half * self.w / self.h) + 1.0) * 0.5 * self.w, (1.0 - v / self.tan_half) * 0.5 * self.h)
    }
}

/// Nearest ray–sphere hit distance in f64, with the discriminant (small near silhouettes).
pub fn sphere_hit(o: DVec3, d: DVec3, c: DVec3, r: f64) -> Option<(f64, f64)> {
    let f = o - c;
    let b = f.dot(d);
    let disc = b * b - (f.dot(f) - r * r);
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    let t = if t > 1e-9 { t } else { -b + disc.sqrt() };
    (t > 1e-9).then_some((t, disc))
}

pub fn plane_hit(o: DVec3, d: DVec3, p: DVec3, n: DVec3) -> Option<f64> {
    let den = d.dot(n);
    if den.abs() < 1e-12 {
        return None;
    }
    let t = (p - o).dot(n) / den;
    (t > 0.0).then_some(t)
}

/// Per-pixel mean and variance of the mean of `spp` independent samples of the pixel-centre
/// ray, each from its own (seed, pixel, sample) stream, in f64 (rows top to bottom).
pub fn pixel_stats(s: &Scene, integrator: &dyn illum_cpu::render::Integrator, spp: u32) -> Vec<(DVec3, DVec3)> {
    use rayon::prelude::*;
    let (w, h) = (s.render.width, s.render.height);
    let frame = s.camera.frame(w, h);
    (0..w * h)
        .into_par_iter()
        .map(|k| {
            let (x, y) = (k % w, k / w);
            let dir = frame.direction(x as f32 + 0.5, y as f32 + 0.5);
            let (mut sum, mut sum2) = (DVec3::ZERO, DVec3::ZERO);
            let mut rays = 0u64;
            for i in 0..spp {
                let mut rng = illum_cpu::sampling::Rng::new(s.render.seed, k as u64, i as u64);
                let l = integrator.radiance(frame.origin, dir, &mut rng, &mut rays);
                assert!(l.is_finite(), "pixel ({x}, {y}) sample {i}: radiance {l} is not finite");
                let l = l.as_dvec3();
                sum += l;
                sum2 += l * l;
            }
            let n = spp as f64;
            let mean = sum / n;
            let var = ((sum2 / n - mean * mean) * (n / (n - 1.0))).max(DVec3::ZERO);
            (mean, var / n)
        })
        .collect()
}

/// Two-sided critical z for `tests` simultaneous z-tests at family-wise level 1 %
/// (Bonferroni: each at 0.01/tests), by bisection on the normal tail (erfc from
/// Numerical Recipes' Chebyshev fit, |error| < 1.2e-7).
pub fn z_critical(tests: usize) -> f64 {
    fn erfc(x: f64) -> f64 {
        let z = x.abs();
        let t = 1.0 / (1.0 + 0.5 * z);
        let r = t
            * (-z * z - 1.265_512_23
                + t * (1.000_023_68
                    + t * (0.374_091_96
                        + t * (0.096_784_18
                            + t * (-0.186_288_06
                                + t * (0.278_868_07
                                    + t * (-1.135_203_98
                                        + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
                .exp();
        if x >= 0.0 {
            r
        } else {
            2.0 - r
        }
    }
    let alpha = 0.01 / tests as f64;
    let (mut lo, mut hi) = (0.0f64, 40.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        // P(|Z| > z) = erfc(z/√2)
        if erfc(mid / std::f64::consts::SQRT_2) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}
