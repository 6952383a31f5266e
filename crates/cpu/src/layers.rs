//! Per-term output layers (`illum render --layers`): the beauty image split into the terms
//! that make it, plus auxiliary layers at the primary hit.
//!
//! beauty = emission + ambient + diffuse + specular + mirror + indirect, per pixel, exactly:
//! the beauty written with layers is computed as that sum of the (sample-averaged) layers.
//! - `emission`: emitted radiance seen directly, and the background where the ray misses;
//! - `ambient`, `diffuse`, `specular`: the terms of the lecture's equations at the primary hit
//!   (for `path`: the direct light of its first vertex, split by BRDF lobe; no ambient);
//! - `mirror`: mirror reflectance × the radiance of the reflected ray (all of it, recursively);
//! - `indirect` (`path` only): everything the path tracer adds after its first vertex's direct
//!   light, i.e. global illumination;
//! - scalars and auxiliaries (not part of the sum): `albedo` (ρd at the hit), `normal` (shading
//!   normal facing the viewer, world space), `depth` (distance from the camera along the ray;
//!   +inf where it misses), `shadow` (fraction of the shadow rays of lights facing the surface
//!   that were blocked; `trace`), `ao` (A(x); `trace`, 1 when occlusion is off).

use glam::Vec3;
use illum_core::image::Image;
use illum_core::scene::{Engine, Scene};

use crate::path::PathTracer;
use crate::render::{frame_loop, per_ray, Frame, RenderError, RenderOptions};
use crate::trace::Tracer;
use crate::world::World;

/// One sample's (or one pixel's mean) layers.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Layers {
    pub emission: Vec3,
    pub ambient: Vec3,
    pub diffuse: Vec3,
    pub specular: Vec3,
    pub mirror: Vec3,
    pub indirect: Vec3,
    pub albedo: Vec3,
    pub normal: Vec3,
    pub depth: f32,
    pub shadow: f32,
    pub ao: f32,
}

impl Layers {
    /// The beauty radiance: the sum of the additive layers.
    pub fn beauty(&self) -> Vec3 {
        self.emission + self.ambient + self.diffuse + self.specular + self.mirror + self.indirect
    }
    fn finite(mut self) -> Layers {
        // A NaN or Inf never reaches a pixel (depth may be +inf for a miss, by definition).
        for v in [
            &mut self.emission,
            &mut self.ambient,
            &mut self.diffuse,
            &mut self.specular,
            &mut self.mirror,
            &mut self.indirect,
            &mut self.albedo,
            &mut self.normal,
        ] {
            if !v.is_finite() {
                *v = Vec3::ZERO;
            }
        }
        for s in [&mut self.shadow, &mut self.ao] {
            if !s.is_finite() {
                *s = 0.0;
            }
        }
        if self.depth.is_nan() {
            self.depth = f32::INFINITY;
        }
        self
    }
}

impl std::ops::AddAssign for Layers {
    fn add_assign(&mut self, o: Layers) {
        self.emission += o.emission;
        self.ambient += o.ambient;
        self.diffuse += o.diffuse;
        self.specular += o.specular;
        self.mirror += o.mirror;
        self.indirect += o.indirect;
        self.albedo += o.albedo;
        self.normal += o.normal;
        self.depth += o.depth;
        self.shadow += o.shadow;
        self.ao += o.ao;
    }
}

impl std::ops::Mul<f32> for Layers {
    type Output = Layers;
    fn mul(self, k: f32) -> Layers {
        Layers {
            emission: self.emission * k,
            ambient: self.ambient * k,
            diffuse: self.diffuse * k,
            specular: self.specular * k,
            mirror: self.mirror * k,
            indirect: self.indirect * k,
            albedo: self.albedo * k,
            normal: self.normal * k,
            depth: self.depth * k,
            shadow: self.shadow * k,
            ao: self.ao * k,
        }
    }
}

/// A layer image: RGB, or a scalar (written as `<name>.Y`).
#[derive(Debug, Clone)]
pub struct LayerImage {
    pub name: &'static str,
    pub scalar: bool,
    pub image: Image,
}

#[derive(Debug, Clone)]
pub struct LayeredOutput {
    /// The sum of the additive layers.
    pub beauty: Image,
    pub layers: Vec<LayerImage>,
    pub rays: u64,
    pub seconds: f64,
    pub threads: usize,
}

/// The additive layers, in the order they sum to the beauty.
pub const ADDITIVE: [&str; 6] = ["emission", "ambient", "diffuse", "specular", "mirror", "indirect"];

/// Renders the scene split into layers (trace or path engine).
pub fn render_layers(scene: &Scene, world: &World, opts: &RenderOptions) -> Result<LayeredOutput, RenderError> {
    let start = std::time::Instant::now();
    let frame = match scene.render.engine {
        Engine::Trace => {
            let t = Tracer::new(scene, world);
            let f = per_ray(|o, d, rng, rays| t.trace_layers(o, d, rng, rays).finite());
            frame_loop(scene, opts, &f, true)?
        }
        Engine::Path => {
            let t = PathTracer::new(scene, world);
            let f = per_ray(|o, d, rng, rays| t.path_layers(o, d, rng, rays).finite());
            frame_loop(scene, opts, &f, true)?
        }
        e => {
            return Err(RenderError::Unsupported(format!("--layers: engine \"{}\" has no layers on the CPU", e.name())))
        }
    };
    let (pixels, rays, threads) = match frame {
        Frame::Done { pixels, rays, threads } => (pixels, rays, threads),
        Frame::Cancelled(pixels) => {
            let (w, h) = (scene.render.width, scene.render.height);
            return Err(RenderError::Cancelled(Box::new(Image {
                width: w,
                height: h,
                pixels: pixels.iter().map(Layers::beauty).collect(),
            })));
        }
    };
    let (w, h) = (scene.render.width, scene.render.height);
    let img = |f: &dyn Fn(&Layers) -> Vec3| Image { width: w, height: h, pixels: pixels.iter().map(f).collect() };
    let mut layers = vec![
        LayerImage { name: "emission", scalar: false, image: img(&|p| p.emission) },
        LayerImage { name: "ambient", scalar: false, image: img(&|p| p.ambient) },
        LayerImage { name: "diffuse", scalar: false, image: img(&|p| p.diffuse) },
        LayerImage { name: "specular", scalar: false, image: img(&|p| p.specular) },
        LayerImage { name: "mirror", scalar: false, image: img(&|p| p.mirror) },
    ];
    if scene.render.engine == Engine::Path {
        layers.push(LayerImage { name: "indirect", scalar: false, image: img(&|p| p.indirect) });
    }
    layers.push(LayerImage { name: "albedo", scalar: false, image: img(&|p| p.albedo) });
    layers.push(LayerImage { name: "normal", scalar: false, image: img(&|p| p.normal) });
    layers.push(LayerImage { name: "depth", scalar: true, image: img(&|p| Vec3::splat(p.depth)) });
    if scene.render.engine == Engine::Trace {
        layers.push(LayerImage { name: "shadow", scalar: true, image: img(&|p| Vec3::splat(p.shadow)) });
        layers.push(LayerImage { name: "ao", scalar: true, image: img(&|p| Vec3::splat(p.ao)) });
    }
    Ok(LayeredOutput { beauty: img(&|p| p.beauty()), layers, rays, seconds: start.elapsed().as_secs_f64(), threads })
}
