//! The `trace` engine: Whitted-style ray tracing of the lecture's local illumination models.
//! Primary rays, one shadow ray per point, spot or directional light (S_i), `light_samples`
//! stratified shadow rays per area light (soft shadows), mirror recursion to `max_depth`,
//! and ray-traced ambient occlusion A(x) on the global ambient term. The equations are those
//! of `illum_core::shading` (physical and lecture conventions).
//!
//! # Area lights in both conventions
//! An area light of radiance L_e is sampled at k = `light_samples` stratified points y_j
//! with solid-angle density p(ω_j) (see [`crate::world::Emitter::sample`]). Each sample acts
//! as a point light in direction L_j = ω_j with irradiance (on a surface facing it)
//!
//! ```text
//! E_j = L_e / (k · p(ω_j))        [W/m²; L_e·dω is the irradiance of a patch of solid angle dω]
//! ```
//!
//! and visibility S_j from its own shadow ray. With these, the per-light equations of
//! `illum_core::shading` apply unchanged:
//! - physical: Σ_j S_j·E_j·max(N·L_j, 0)·f = (1/k)·Σ_j L_e·f·cos θ_j·S_j / p(ω_j), the
//!   Monte Carlo estimate of ∫ L_e·f·cos θ dω over the light: exact in expectation, the
//!   penumbra is the partial visibility of the light;
//! - lecture: the light is "E from the sampled estimate": the slide's terms with
//!   E_i = Σ_j E_j, L_i = L_j and S_i = S_j, summed over the samples. L_e's colour enters as
//!   C_light (E_j is its largest channel), so as for any coloured light the lecture's diffuse
//!   term is not tinted by it, its specular term is.

use std::mem::MaybeUninit;

use glam::Vec3;
use illum_core::light::{LightSample, PreparedLight};
use illum_core::scene::Scene;
use illum_core::shading::{ambient_term, light_terms, Convention, Material, Terms};

use crate::accel::RayPacket;
use crate::layers::Layers;
use crate::render::Integrator;
use crate::sampling::{cosine_hemisphere, stratified_2d, Rng};
use crate::world::{EmitterShape, Hit, World};

pub struct Tracer<'a> {
    pub scene: &'a Scene,
    pub world: &'a World,
    /// E_a per RGB channel, W/m² (resolved "auto").
    pub e_a: Vec3,
    convention: Convention,
    /// The scene's point, spot and directional lights, prepared for sampling.
    lights: Vec<PreparedLight<'a>>,
}

/// Everything a shading point produced, by term (the sum is the radiance).
#[derive(Debug, Clone, Copy, Default)]
pub struct Shaded {
    pub emission: Vec3,
    pub terms: Terms,
    pub mirror: Vec3,
    /// Shadow rays towards lights facing the surface, and how many were blocked.
    pub shadow_rays: u32,
    pub shadow_blocked: u32,
    /// A(x), when the ambient term computed it.
    pub ao: Option<f32>,
}

/// A shading point in progress: the hit, its normals turned to the viewer, the direction
/// to the viewer, and what it has gathered so far.
#[derive(Clone, Copy)]
struct Point<'h> {
    hit: &'h Hit,
    ng: Vec3,
    n: Vec3,
    v: Vec3,
    out: Shaded,
}

impl Shaded {
    pub fn total(&self) -> Vec3 {
        self.emission + self.terms.total() + self.mirror
    }
}

impl<'a> Tracer<'a> {
    pub fn new(scene: &'a Scene, world: &'a World) -> Tracer<'a> {
        Tracer {
            scene,
            world,
            e_a: illum_core::ambient::irradiance(scene),
            convention: scene.render.convention,
            lights: scene.lights.iter().map(|l| l.prepare()).collect(),
        }
    }

    /// The shadow ray for S_i of a light seen from the hit along unit `l` at distance `dist`:
    /// its origin (moved off the surface) and `t_max`.
    #[inline(always)]
    fn shadow_ray(&self, hit: &Hit, ng: Vec3, l: Vec3, dist: f32) -> (Vec3, f32) {
        let o = self.world.offset(hit.p, ng, l);
        // Stop just short of a light at finite distance: nothing lies beyond it that matters.
        let t_max = if dist.is_finite() { (o - (hit.p + l * dist)).length() * (1.0 - 1e-6) } else { f32::INFINITY };
        (o, t_max)
    }

    /// Whether the segment from the hit (moved off the surface along `l`) to the point
    /// `target` on a light is clear.
    fn segment_clear(&self, hit: &Hit, ng: Vec3, l: Vec3, target: Vec3, rays: &mut u64) -> bool {
        *rays += 1;
        let o = self.world.offset(hit.p, ng, l);
        let d = target - o;
        let len = d.length();
        if !(len > 0.0) {
            return false;
        }
        // Aimed at the sampled point itself (not along l from the moved origin, which would
        // meet a curved light at a slightly different depth), stopping short of it by a
        // relative 1e-4: the point lies on the light's surface, which must not count.
        !self.world.occluded(o, d / len, 0.0, len * (1.0 - 1e-4))
    }

    /// Direct light from every area light: `light_samples` stratified samples each, terms as
    /// in the module documentation.
    #[allow(clippy::too_many_arguments)]
    fn area_lights(
        &self,
        m: &Material,
        hit: &Hit,
        ng: Vec3,
        n: Vec3,
        v: Vec3,
        rng: &mut Rng,
        rays: &mut u64,
        out: &mut Shaded,
    ) {
        let mut terms = Terms::default();
        let k = self.scene.render.light_samples.max(1);
        for (li, em) in self.world.emitters.iter().enumerate() {
            if li as u32 == hit.light && matches!(em.shape, EmitterShape::Quad { .. }) {
                continue; // a flat emitter never lights itself (a flipped sphere does)
            }
            let key = rng.next_u32();
            for s in 0..k {
                let u = stratified_2d(s, k, key, rng);
                let Some(es) = em.sample(hit.p, u) else { continue };
                let e_rgb = es.le / (es.pdf * k as f32);
                let e = e_rgb.max_element();
                if !(e > 0.0 && e.is_finite()) {
                    continue;
                }
                let lit = n.dot(es.wi) > 0.0 && ng.dot(es.wi) > 0.0;
                let vis = if lit && self.segment_clear(hit, ng, es.wi, es.p, rays) { 1.0 } else { 0.0 };
                if lit {
                    out.shadow_rays += 1;
                    out.shadow_blocked += (vis == 0.0) as u32;
                }
                terms += light_terms(m, self.convention, n, v, es.wi, e, e_rgb / e, vis);
            }
        }
        out.terms += terms;
    }

    /// A(x): the unoccluded fraction of the cosine-weighted hemisphere around `n`, with
    /// occluders counted up to `occlusion_distance`.
    pub fn occlusion(&self, p: Vec3, ng: Vec3, n: Vec3, rng: &mut Rng, rays: &mut u64) -> f32 {
        let k = self.scene.ambient.occlusion_samples;
        if k == 0 {
            return 1.0;
        }
        let dist = self.scene.ambient.occlusion_distance;
        let key = rng.next_u32();
        let mut open = 0u32;
        // The rays in packets of up to PACKET from the one point ([`World::occluded_packet`]
        // groups them by octant); the draws from `rng` come in sample order as ever.
        let mut packet = RayPacket::default();
        for s in 0..k {
            let u = stratified_2d(s, k, key, rng);
            let mut d = cosine_hemisphere(n, u);
            if d.dot(ng) <= 0.0 {
                // A shading normal can tilt the hemisphere below the surface: those rays are
                // blocked by the surface itself.
                d = d - 2.0 * d.dot(ng) * ng;
            }
            packet.set(packet.len, self.world.offset(p, ng, d), d, 0.0, dist);
            packet.len += 1;
            if packet.len == crate::accel::PACKET || s + 1 == k {
                *rays += packet.len as u64;
                open += packet.len as u32 - self.world.occluded_packet(&packet).count_ones();
                packet.len = 0;
            }
        }
        open as f32 / k as f32
    }

    /// Shades a hit seen along unit `dir` at recursion depth `depth`.
    pub fn shade(&self, hit: &Hit, dir: Vec3, depth: u32, rng: &mut Rng, rays: &mut u64) -> Shaded {
        let mut pt = self.shade_begin(hit, dir, rng, rays);
        self.direct::<1>(std::slice::from_mut(&mut pt), rays);
        self.shade_end(&mut pt, depth, rng, rays);
        pt.out
    }

    /// The first part of [`Tracer::shade`]: the point's frame, emission and the ambient term
    /// (with its occlusion rays, the first draws from `rng`).
    #[inline(always)]
    fn shade_begin<'h>(&self, hit: &'h Hit, dir: Vec3, rng: &mut Rng, rays: &mut u64) -> Point<'h> {
        let m: &Material = &self.scene.materials[hit.material as usize];
        let v = -dir;
        // Emission leaves the front face only.
        let front = hit.ng.dot(v) > 0.0;
        // Two-sided reflection: both normals turned to the viewer's side.
        let (ng, n) = if front { (hit.ng, hit.ns) } else { (-hit.ng, -hit.ns) };
        let mut out = Shaded { emission: if front { m.emission } else { Vec3::ZERO }, ..Default::default() };
        if self.e_a != Vec3::ZERO && m.ambient != Vec3::ZERO {
            let a = self.occlusion(hit.p, ng, n, rng, rays);
            out.ao = Some(a);
            out.terms.ambient += ambient_term(m, self.convention, self.e_a, self.scene.ambient.color, a);
        }
        Point { hit, ng, n, v, out }
    }

    /// The point, spot and directional lights at every point of `pts` (at most `N`): the
    /// lights' samples and shadow rays light by light, so that the shadow rays of a pixel
    /// block towards one light go out as one packet ([`World::occluded_packet`]), then each
    /// point's terms summed in light order, as [`Tracer::shade`] of that point alone sums
    /// them, so the result does not depend on the grouping.
    #[inline(always)]
    fn direct<const N: usize>(&self, pts: &mut [Point], rays: &mut u64) {
        /// Lights sampled per pass (their samples are held for all points at once).
        const L: usize = 4;
        assert!(pts.len() <= N && N <= crate::accel::PACKET, "Tracer::direct");
        for lights in self.lights.chunks(L) {
            // Per light: each point's sample (where `has` has its bit), whether it faces the
            // light (`lit`) and whether it sees it (`vis`). Uninitialised storage: a pixel
            // block's worth, zeroed per block, cost as much as a light's shading.
            let mut eval = [[MaybeUninit::<LightSample>::uninit(); N]; L];
            let (mut has, mut lit, mut vis) = ([0u32; L], [0u32; L], [0u32; L]);
            for (li, light) in lights.iter().enumerate() {
                let mut packet = RayPacket::default();
                let mut ray_of = [0u8; N];
                let mut k = 0;
                for (j, pt) in pts.iter().enumerate() {
                    let Some(ls) = light.sample(pt.hit.p) else { continue };
                    let faces = pt.n.dot(ls.l) > 0.0 && ls.e > 0.0;
                    if faces && light.light.shadows {
                        let (o, t) = self.shadow_ray(pt.hit, pt.ng, ls.l, ls.distance);
                        packet.set(k, o, ls.l, 0.0, t);
                        ray_of[k] = j as u8;
                        k += 1;
                    }
                    eval[li][j].write(ls);
                    has[li] |= 1 << j;
                    lit[li] |= u32::from(faces) << j;
                }
                vis[li] = lit[li];
                packet.len = k;
                *rays += k as u64;
                let blocked = match k {
                    0 => 0,
                    1 => u32::from(self.world.occluded(packet.origin(0), packet.dir(0), 0.0, packet.t_max[0])),
                    _ => self.world.occluded_packet(&packet),
                };
                for (r, &j) in ray_of[..k].iter().enumerate() {
                    vis[li] &= !((blocked >> r & 1) << j);
                }
            }
            for (j, pt) in pts.iter_mut().enumerate() {
                let m = &self.scene.materials[pt.hit.material as usize];
                let mut terms = pt.out.terms;
                for (li, light) in lights.iter().enumerate() {
                    if has[li] >> j & 1 == 0 {
                        continue;
                    }
                    // SAFETY: `has` marks the samples written.
                    let ls = unsafe { eval[li][j].assume_init() };
                    let s = if vis[li] >> j & 1 != 0 { 1.0 } else { 0.0 };
                    if lit[li] >> j & 1 != 0 {
                        pt.out.shadow_rays += 1;
                        pt.out.shadow_blocked += (s == 0.0) as u32;
                    }
                    terms += light_terms(m, self.convention, pt.n, pt.v, ls.l, ls.e, light.light.color, s);
                }
                pt.out.terms = terms;
            }
        }
    }

    /// The last part of [`Tracer::shade`]: area lights and the mirror term (their rays draw
    /// from `rng` after the ambient term's).
    #[inline(always)]
    fn shade_end(&self, pt: &mut Point, depth: u32, rng: &mut Rng, rays: &mut u64) {
        let m: &Material = &self.scene.materials[pt.hit.material as usize];
        if !self.world.emitters.is_empty() || (m.mirror != Vec3::ZERO && depth < self.scene.render.max_depth) {
            self.area_and_mirror(pt, m, depth, rng, rays);
        }
    }

    /// The area lights and the mirror term of [`Tracer::shade_end`].
    fn area_and_mirror(&self, pt: &mut Point, m: &Material, depth: u32, rng: &mut Rng, rays: &mut u64) {
        let (hit, ng, n, v) = (pt.hit, pt.ng, pt.n, pt.v);
        if !self.world.emitters.is_empty() {
            self.area_lights(m, hit, ng, n, v, rng, rays, &mut pt.out);
        }
        if m.mirror != Vec3::ZERO && depth < self.scene.render.max_depth {
            let r = illum_core::shading::reflect(v, n);
            let o = self.world.offset(hit.p, ng, r);
            *rays += 1;
            pt.out.mirror = m.mirror * self.trace(o, r, depth + 1, rng, rays);
        }
    }

    /// A camera ray split into layers (see [`crate::layers`]).
    pub fn trace_layers(&self, origin: Vec3, dir: Vec3, rng: &mut Rng, rays: &mut u64) -> Layers {
        let Some(hit) = self.world.intersect(origin, dir, 0.0, f32::INFINITY) else {
            return Layers {
                emission: self.scene.render.background,
                depth: f32::INFINITY,
                ao: 1.0,
                ..Default::default()
            };
        };
        let sh = self.shade(&hit, dir, 0, rng, rays);
        let m = &self.scene.materials[hit.material as usize];
        let front = hit.ng.dot(-dir) > 0.0;
        let (ng, n) = if front { (hit.ng, hit.ns) } else { (-hit.ng, -hit.ns) };
        let ao = sh.ao.unwrap_or_else(|| self.occlusion(hit.p, ng, n, rng, rays));
        Layers {
            emission: sh.emission,
            ambient: sh.terms.ambient,
            diffuse: sh.terms.diffuse,
            specular: sh.terms.specular,
            mirror: sh.mirror,
            indirect: Vec3::ZERO,
            albedo: m.diffuse,
            normal: n,
            depth: hit.t,
            shadow: if sh.shadow_rays > 0 { sh.shadow_blocked as f32 / sh.shadow_rays as f32 } else { 0.0 },
            ao,
        }
    }

    /// Radiance along a ray at recursion depth `depth`.
    pub fn trace(&self, origin: Vec3, dir: Vec3, depth: u32, rng: &mut Rng, rays: &mut u64) -> Vec3 {
        match self.world.intersect(origin, dir, 0.0, f32::INFINITY) {
            Some(hit) => self.shade(&hit, dir, depth, rng, rays).total(),
            None => self.scene.render.background,
        }
    }
}

impl Integrator for Tracer<'_> {
    /// Only occlusion rays (where some ambient term is lit and A(x) is sampled) and area
    /// lights draw random numbers; point, spot and directional lights and mirrors do not.
    fn draws_random(&self) -> bool {
        let ao = self.e_a != Vec3::ZERO
            && self.scene.ambient.occlusion_samples > 0
            && self.scene.materials.iter().any(|m| m.ambient != Vec3::ZERO);
        ao || !self.world.emitters.is_empty()
    }

    fn radiance(&self, origin: Vec3, dir: Vec3, rng: &mut Rng, rays: &mut u64) -> Vec3 {
        self.trace(origin, dir, 0, rng, rays)
    }

    /// The block's camera rays as one packet ([`World::intersect_packet`], which finds
    /// exactly the hits of ray-by-ray tracing), then each hit shaded as in `radiance`.
    fn radiance_block(&self, origin: Vec3, dirs: &[Vec3], rngs: &mut [Rng], rays: &mut u64, out: &mut [Vec3]) {
        const P: usize = crate::accel::PACKET;
        let mut hits = [None; P];
        let hits = &mut hits[..dirs.len()];
        self.world.intersect_packet(origin, dirs, 0.0, f32::INFINITY, hits);
        // The hits shaded together (their shadow rays in packets), each in the order of
        // `shade`, so every pixel is what `radiance` gives for it.
        let mut pts: [MaybeUninit<Point>; P] = [const { MaybeUninit::uninit() }; P];
        let mut of = [usize::MAX; P];
        let mut k = 0;
        for (i, hit) in hits.iter().enumerate() {
            out[i] = self.scene.render.background;
            if let Some(hit) = hit {
                pts[k].write(self.shade_begin(hit, dirs[i], &mut rngs[i], rays));
                of[k] = i;
                k += 1;
            }
        }
        // SAFETY: the first k points were written above.
        let pts = unsafe { &mut *(&mut pts[..k] as *mut [MaybeUninit<Point>] as *mut [Point]) };
        self.direct::<P>(pts, rays);
        for (pt, &i) in pts.iter_mut().zip(&of) {
            self.shade_end(pt, 0, &mut rngs[i], rays);
            out[i] = pt.out.total();
        }
    }
}
