//! The `path` engine: unidirectional path tracing of the rendering equation
//!
//! ```text
//! L_o(x, V) = L_e(x, V) + ∫ f(x, L, V)·L_i(x, L)·max(N·L, 0) dω_L,
//! f = ρd/π + ρs·f_s (+ mirror·δ(L − R_v)),
//! ```
//!
//! the global-illumination reference for the `trace` engine's ambient approximations.
//! Physical convention only (the lecture's terms are not a BRDF; `load.rs` refuses the pair).
//!
//! At every vertex:
//! - emission is added where the path hits the front face of an emitter;
//! - next-event estimation: one shadow ray to each point, spot and directional light (exact:
//!   they are delta lights), and one sample of each area light, weighted against BRDF
//!   sampling by the power heuristic w = p_a²/(p_a² + p_b²) (Veach 1997);
//! - the next direction is drawn from a one-sample mixture of the lobes, each chosen with
//!   probability proportional to its albedo (mean over RGB of ρd, ρs, mirror): cosine for
//!   Lambert, the cos^n lobe around R_v for Phong, the half-vector distribution for
//!   Blinn-Phong, the mirror direction for `mirror` (a delta lobe: no MIS after it);
//! - after 3 bounces Russian roulette continues with probability q = min(1, max β), β the
//!   path throughput, and divides β by q (unbiased).
//!
//! `max_depth` is the maximum number of bounces: max_depth = 1 is direct light only (emission
//! seen directly plus light that reaches the visible point straight from a light).
//! `[ambient]` is ignored (the path tracer computes what ambient approximates); the
//! background radiance lights the scene as a uniform environment.
//! Every random number comes from the pixel sample's stream, so images are reproducible from
//! `seed` on any thread count; a sample that is not finite is never produced (each division
//! is guarded), and the frame loop would drop one if it were.

use glam::Vec3;
use illum_core::scene::Scene;
use illum_core::shading::blinn_phong::{pdf_blinn_phong, sample_blinn_phong};
use illum_core::shading::lambert::{pdf_lambert, sample_lambert};
use illum_core::shading::phong::{pdf_phong, sample_phong};
use illum_core::shading::{brdf, lambert::lambert_f, reflect, specular_f, Material, Model};

use crate::layers::Layers;
use crate::render::Integrator;
use crate::sampling::Rng;
use crate::world::{EmitterShape, World, NO_LIGHT};

/// Bounces after which Russian roulette starts (the issue's 3).
const RR_START: u32 = 3;

pub struct PathTracer<'a> {
    pub scene: &'a Scene,
    pub world: &'a World,
}

/// Lobe selection probabilities of a material (sum 1, or all 0 for a black surface).
#[derive(Debug, Clone, Copy)]
struct Lobes {
    diffuse: f32,
    specular: f32,
    mirror: f32,
}

impl Lobes {
    fn of(m: &Material) -> Lobes {
        let mean = |c: Vec3| (c.x + c.y + c.z).max(0.0) / 3.0;
        let d = mean(m.diffuse);
        let s = if m.model == Model::Lambert { 0.0 } else { mean(m.specular) };
        let r = mean(m.mirror);
        let total = d + s + r;
        if !(total > 0.0) {
            return Lobes { diffuse: 0.0, specular: 0.0, mirror: 0.0 };
        }
        Lobes { diffuse: d / total, specular: s / total, mirror: r / total }
    }
}

/// The density (1/sr) of the mixture's non-delta part: p_d·pdf_lambert + p_s·pdf_spec.
fn bsdf_pdf(m: &Material, lobes: &Lobes, n: Vec3, l: Vec3, v: Vec3) -> f32 {
    let mut p = lobes.diffuse * pdf_lambert(n, l);
    if lobes.specular > 0.0 {
        p += lobes.specular
            * match m.model {
                Model::Lambert => 0.0,
                // n = 0: max(V·R, 0)^0 is 1 on the whole hemisphere, also where V·R < 0,
                // which the lobe around R_v never reaches; the cosine pdf covers it.
                Model::Phong if m.shininess == 0.0 => pdf_lambert(n, l),
                Model::Phong => pdf_phong(n, l, v, m.shininess),
                Model::BlinnPhong => pdf_blinn_phong(n, l, v, m.shininess),
            };
    }
    p
}

/// The power heuristic with exponent 2 for the strategy of density `a` against `b`.
fn power_heuristic(a: f32, b: f32) -> f32 {
    if a.is_infinite() {
        return 1.0;
    }
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 {
        a2 / (a2 + b2)
    } else {
        0.0
    }
}

impl<'a> PathTracer<'a> {
    pub fn new(scene: &'a Scene, world: &'a World) -> PathTracer<'a> {
        PathTracer { scene, world }
    }

    /// Whether the segment from `p` (geometric normal `ng`) along unit `l` is clear for
    /// `dist` (short of the end by a relative 1e-4), or to infinity: for delta lights.
    fn clear(&self, p: Vec3, ng: Vec3, l: Vec3, dist: f32, rays: &mut u64) -> bool {
        *rays += 1;
        let o = self.world.offset(p, ng, l);
        let t_max = if dist.is_finite() { (o - (p + l * dist)).length() * (1.0 - 1e-4) } else { f32::INFINITY };
        !self.world.occluded(o, l, 0.0, t_max)
    }

    /// Whether the segment from `p` (moved off the surface along `l`) to the point `target`
    /// on a light is clear; aimed at the point itself and stopping short by a relative 1e-4
    /// (the point lies on the light's surface, which must not count).
    fn clear_to(&self, p: Vec3, ng: Vec3, l: Vec3, target: Vec3, rays: &mut u64) -> bool {
        *rays += 1;
        let o = self.world.offset(p, ng, l);
        let d = target - o;
        let len = d.length();
        len > 0.0 && !self.world.occluded(o, d / len, 0.0, len * (1.0 - 1e-4))
    }

    /// Next-event estimation at a vertex: β-free radiance reflected towards V from every
    /// light (delta lights exactly, area lights by one MIS-weighted sample each).
    #[allow(clippy::too_many_arguments)]
    fn direct(
        &self,
        m: &Material,
        lobes: &Lobes,
        p: Vec3,
        own_light: u32,
        ng: Vec3,
        n: Vec3,
        v: Vec3,
        rng: &mut Rng,
        rays: &mut u64,
    ) -> [Vec3; 2] {
        // [diffuse, specular]: the two lobes of f = ρd/π + ρs·f_s, kept apart for the layers.
        let mut sum = [Vec3::ZERO; 2];
        let split = |l: Vec3| [lambert_f(m.diffuse), m.specular * specular_f(m.model, n, l, v, m.shininess)];
        for light in &self.scene.lights {
            let Some(ls) = light.sample(p) else { continue };
            let cos = n.dot(ls.l);
            if !(cos > 0.0 && ng.dot(ls.l) > 0.0 && ls.e > 0.0) {
                continue;
            }
            if light.shadows && !self.clear(p, ng, ls.l, ls.distance, rays) {
                continue;
            }
            let [fd, fs] = split(ls.l);
            let k = light.color * (ls.e * cos);
            sum[0] += k * fd;
            sum[1] += k * fs;
        }
        for (li, em) in self.world.emitters.iter().enumerate() {
            let u = rng.next_2d();
            if li as u32 == own_light && matches!(em.shape, EmitterShape::Quad { .. }) {
                continue; // a flat emitter never lights itself
            }
            let Some(es) = em.sample(p, u) else { continue };
            let cos = n.dot(es.wi);
            if !(cos > 0.0 && ng.dot(es.wi) > 0.0) {
                continue;
            }
            let [fd, fs] = split(es.wi);
            if fd + fs == Vec3::ZERO || !self.clear_to(p, ng, es.wi, es.p, rays) {
                continue;
            }
            let w = power_heuristic(es.pdf, bsdf_pdf(m, lobes, n, es.wi, v));
            let k = es.le * (cos * w / es.pdf);
            sum[0] += k * fd;
            sum[1] += k * fs;
        }
        sum
    }

    /// Radiance along a camera ray, W/(m²·sr).
    pub fn trace_path(&self, origin: Vec3, dir: Vec3, rng: &mut Rng, rays: &mut u64) -> Vec3 {
        self.walk(origin, dir, rng, rays, None)
    }

    /// The same path, split into layers (see [`crate::layers`]): emission and the direct
    /// diffuse/specular light at the first vertex; what follows a first mirror bounce is
    /// `mirror`, what follows any other first bounce is `indirect`.
    pub fn path_layers(&self, origin: Vec3, dir: Vec3, rng: &mut Rng, rays: &mut u64) -> Layers {
        let mut layers = Layers { depth: f32::INFINITY, ao: 1.0, ..Default::default() };
        let total = self.walk(origin, dir, rng, rays, Some(&mut layers));
        // The remainder after the first vertex's own terms, assigned by its first bounce.
        let rest = total - layers.emission - layers.diffuse - layers.specular;
        if layers.mirror == Vec3::ONE {
            layers.mirror = rest;
        } else {
            layers.mirror = Vec3::ZERO;
            layers.indirect = rest;
        }
        layers
    }

    /// One path; with `layers`, the first vertex's terms are recorded there (and
    /// `layers.mirror` is set to ONE as a flag when the first bounce is the mirror lobe).
    fn walk(&self, origin: Vec3, dir: Vec3, rng: &mut Rng, rays: &mut u64, mut layers: Option<&mut Layers>) -> Vec3 {
        let max_depth = self.scene.render.max_depth;
        let mut beta = Vec3::ONE;
        let mut sum = Vec3::ZERO;
        let (mut o, mut d) = (origin, dir);
        // The previous vertex and the mixture density of the direction it chose; None after
        // the camera or a mirror bounce (the emission found then is not weighted).
        let mut prev: Option<(Vec3, f32)> = None;
        let mut bounce = 0u32;
        loop {
            if bounce > 0 {
                *rays += 1;
            }
            let Some(hit) = self.world.intersect(o, d, 0.0, f32::INFINITY) else {
                sum += beta * self.scene.render.background;
                if bounce == 0 {
                    if let Some(ly) = layers.as_deref_mut() {
                        ly.emission = sum;
                    }
                }
                break;
            };
            let m = &self.scene.materials[hit.material as usize];
            let v = -d;
            let front = hit.ng.dot(v) > 0.0;
            if front && m.emission != Vec3::ZERO {
                let w = match prev {
                    Some((xp, pdf_b)) if hit.light != NO_LIGHT => {
                        let pl = self.world.emitters[hit.light as usize].pdf(xp, hit.p, hit.ng);
                        power_heuristic(pdf_b, pl)
                    }
                    _ => 1.0,
                };
                sum += beta * m.emission * w;
            }
            let (ng, n) = if front { (hit.ng, hit.ns) } else { (-hit.ng, -hit.ns) };
            if bounce == 0 {
                if let Some(ly) = layers.as_deref_mut() {
                    ly.emission = sum;
                    ly.albedo = m.diffuse;
                    ly.normal = n;
                    ly.depth = hit.t;
                }
            }
            if bounce >= max_depth {
                break;
            }
            let lobes = Lobes::of(m);
            let [dd, ds] = self.direct(m, &lobes, hit.p, hit.light, ng, n, v, rng, rays);
            sum += beta * (dd + ds);
            if bounce == 0 {
                if let Some(ly) = layers.as_deref_mut() {
                    ly.diffuse = dd;
                    ly.specular = ds;
                }
            }

            // Choose a lobe, then a direction from it.
            let pick = rng.next_f32();
            let u = rng.next_2d();
            let wi;
            if pick < lobes.mirror {
                if bounce == 0 {
                    if let Some(ly) = layers.as_deref_mut() {
                        ly.mirror = Vec3::ONE; // flag: the first bounce is the mirror lobe
                    }
                }
                wi = reflect(v, n);
                if !(ng.dot(wi) > 0.0) {
                    break;
                }
                beta *= m.mirror / lobes.mirror;
                prev = None;
            } else {
                let sampled = if pick < lobes.mirror + lobes.diffuse {
                    Some(sample_lambert(n, u))
                } else if lobes.specular > 0.0 {
                    match m.model {
                        Model::Lambert => None,
                        Model::Phong if m.shininess == 0.0 => Some(sample_lambert(n, u)),
                        Model::Phong => sample_phong(n, v, m.shininess, u),
                        Model::BlinnPhong => sample_blinn_phong(n, v, m.shininess, u),
                    }
                } else {
                    None
                };
                let Some(l) = sampled else { break };
                let cos = n.dot(l);
                if !(cos > 0.0 && ng.dot(l) > 0.0) {
                    break;
                }
                let pdf = bsdf_pdf(m, &lobes, n, l, v);
                if !(pdf > 0.0 && pdf.is_finite()) {
                    break;
                }
                beta *= brdf(m, n, l, v) * (cos / pdf);
                prev = Some((hit.p, pdf));
                wi = l;
            }
            bounce += 1;
            if bounce >= RR_START {
                let q = beta.max_element().min(1.0);
                if !(q > 0.0) || rng.next_f32() >= q {
                    break;
                }
                beta /= q;
            }
            if !beta.is_finite() || beta == Vec3::ZERO {
                break;
            }
            o = self.world.offset(hit.p, ng, wi);
            d = wi;
        }
        sum
    }
}

impl Integrator for PathTracer<'_> {
    fn radiance(&self, origin: Vec3, dir: Vec3, rng: &mut Rng, rays: &mut u64) -> Vec3 {
        self.trace_path(origin, dir, rng, rays)
    }
}
