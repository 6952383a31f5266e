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

use glam::Vec3;
use illum_core::light::PreparedLight;
use illum_core::scene::Scene;
use illum_core::shading::{
    add_light_terms_lanes, ambient_term, light_terms, Convention, Material, MaterialLanes, TermLanes, Terms,
};

use crate::accel::RayPacket;
use crate::layers::Layers;
use crate::render::Integrator;
use crate::sampling::{cosine_hemisphere, stratified_2d, Rng};
use crate::world::{EmitterShape, Hit, HitLanes, World};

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

/// The shading points of a block struct of arrays (`[axis][lane]`), as [`Point`] holds them:
/// position, normals turned to the viewer, V and material; `live` marks lanes with a point.
struct PointLanes<const N: usize> {
    live: [bool; N],
    p: [[f32; N]; 3],
    n: [[f32; N]; 3],
    ng: [[f32; N]; 3],
    v: [[f32; N]; 3],
    mat: MaterialLanes<N>,
}

impl<const N: usize> Default for PointLanes<N> {
    fn default() -> Self {
        let lanes = [[0.0f32; N]; 3];
        PointLanes { live: [false; N], p: lanes, n: lanes, ng: lanes, v: lanes, mat: MaterialLanes::default() }
    }
}

/// The lanes of one block's shading ([`Tracer::shade_block`]) that it writes before it reads
/// them: kept per thread ([`with_block_lanes`]) rather than zeroed afresh for every block
/// (kilobytes a block).
struct BlockLanes {
    hits: HitLanes,
    pl: PointLanes<{ crate::accel::PACKET }>,
    emission: [[f32; crate::accel::PACKET]; 3],
    dir: [[f32; crate::accel::PACKET]; 3],
    /// The camera rays ([`World::intersect_lanes`]), the shadow rays of one light
    /// ([`Tracer::direct_soa`]) and the occlusion rays by octant ([`Tracer::occlusion_block`]).
    camera: RayPacket,
    shadow: RayPacket,
    buckets: [RayPacket; 8],
}

impl Default for BlockLanes {
    fn default() -> Self {
        let lanes = [[0.0f32; crate::accel::PACKET]; 3];
        let packet = RayPacket::default();
        BlockLanes {
            hits: HitLanes::default(),
            pl: PointLanes::default(),
            emission: lanes,
            dir: lanes,
            camera: packet,
            shadow: packet,
            buckets: [packet; 8],
        }
    }
}

/// Runs `f` with this thread's [`BlockLanes`], as the last block left them.
#[inline(always)]
fn with_block_lanes<R>(f: impl FnOnce(&mut BlockLanes) -> R) -> R {
    thread_local! {
        static BLOCK: std::cell::RefCell<Box<BlockLanes>> = std::cell::RefCell::new(Box::default());
    }
    BLOCK.with(|cell| match cell.try_borrow_mut() {
        Ok(mut b) => f(&mut b),
        // Not reached (no block shading starts another), but a nested use would get its own.
        Err(_) => f(&mut Box::default()),
    })
}

/// Occlusion ray `s` of `k` around shading normal `n` (geometric normal `ng`): stratified,
/// cosine-distributed, drawn from `rng` with the point's `key`.
#[inline(always)]
fn ao_direction(ng: Vec3, n: Vec3, s: u32, k: u32, key: u32, rng: &mut Rng) -> Vec3 {
    let d = cosine_hemisphere(n, stratified_2d(s, k, key, rng));
    if d.dot(ng) <= 0.0 {
        // A shading normal can tilt the hemisphere below the surface: those rays are blocked
        // by the surface itself.
        d - 2.0 * d.dot(ng) * ng
    } else {
        d
    }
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
            let d = ao_direction(ng, n, s, k, key, rng);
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

    /// [`Tracer::occlusion`] at every point of a block in `need`: each point's rays drawn from
    /// its own stream in sample order as `occlusion` draws them, but cast in packets of rays of
    /// one direction octant from all the block's points (up to PACKET rays; a point's 16 rays
    /// alone fall into ~4 octants of ~4 rays). Each ray's answer does not depend on its packet,
    /// so A(x) is the same, bit for bit.
    fn occlusion_block(
        &self,
        pl: &PointLanes<{ crate::accel::PACKET }>,
        need: crate::accel::Mask,
        rngs: &mut [Rng],
        rays: &mut u64,
        buckets: &mut [RayPacket; 8],
    ) -> [f32; crate::accel::PACKET] {
        const P: usize = crate::accel::PACKET;
        let mut a = [1.0f32; P];
        let k = self.scene.ambient.occlusion_samples;
        if k == 0 || need == 0 {
            return a;
        }
        let dist = self.scene.ambient.occlusion_distance;
        let mut blocked = [0u32; P];
        // The buckets may hold anything past their lengths (every lane below is written first).
        for b in buckets.iter_mut() {
            b.len = 0;
        }
        let mut owner = [[0u8; P]; 8];
        let cast = |b: &mut RayPacket, owner: &[u8; P], blocked: &mut [u32; P], rays: &mut u64| {
            *rays += b.len as u64;
            let mut hit = self.world.occluded_packet(b);
            while hit != 0 {
                let r = hit.trailing_zeros() as usize;
                hit &= hit - 1;
                blocked[owner[r] as usize] += 1;
            }
            b.len = 0;
        };
        let mut m = need;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            let v = |x: &[[f32; P]; 3]| Vec3::new(x[0][i], x[1][i], x[2][i]);
            let (p, ng, n) = (v(&pl.p), v(&pl.ng), v(&pl.n));
            let rng = &mut rngs[i];
            let key = rng.next_u32();
            for s in 0..k {
                let d = ao_direction(ng, n, s, k, key, rng);
                let oct =
                    d.to_array().iter().enumerate().fold(0, |o, (a, c)| o | usize::from(c.is_sign_negative()) << a);
                let b = &mut buckets[oct];
                b.set(b.len, self.world.offset(p, ng, d), d, 0.0, dist);
                owner[oct][b.len] = i as u8;
                b.len += 1;
                if b.len == P {
                    cast(b, &owner[oct], &mut blocked, rays);
                }
            }
        }
        for (b, owner) in buckets.iter_mut().zip(&owner) {
            if b.len > 0 {
                cast(b, owner, &mut blocked, rays);
            }
        }
        let mut m = need;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            a[i] = (k - blocked[i]) as f32 / k as f32;
        }
        a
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

    /// The point, spot and directional lights at every point of `pts` (at most `N`), light by
    /// light: the light's samples at all points at once ([`PreparedLight::sample_lanes`]),
    /// their shadow rays as one packet ([`World::occluded_lanes`]), and the terms added lane
    /// by lane ([`add_light_terms_lanes`]). Every lane is bit for bit what the scalar
    /// equations (`Light::sample`, `World::offset`, `light_terms`) give for that point alone,
    /// summed in light order, so the result does not depend on the grouping.
    #[inline(always)]
    fn direct<const N: usize>(&self, pts: &mut [Point], rays: &mut u64) {
        #[cfg(target_arch = "x86_64")]
        if N > 1 {
            match crate::accel::Isa::best() {
                // SAFETY: `Isa::best` names only what the CPU has.
                crate::accel::Isa::Avx512 => return unsafe { self.direct_avx512::<N>(pts, rays) },
                crate::accel::Isa::Avx2 => return unsafe { self.direct_avx2::<N>(pts, rays) },
                crate::accel::Isa::Baseline => {}
            }
        }
        self.direct_lanes::<N>(pts, rays)
    }

    /// [`Tracer::direct`] compiled for AVX2: eight lanes to an instruction. The operations
    /// are the same (the compiler never fuses or reorders them), so are the bits.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn direct_avx2<const N: usize>(&self, pts: &mut [Point], rays: &mut u64) {
        self.direct_lanes::<N>(pts, rays)
    }

    /// [`Tracer::direct`] compiled for AVX-512 ([`crate::accel::Isa::Avx512`]), sixteen lanes an
    /// instruction; the same operations, so the same bits.
    ///
    /// # Safety
    /// The CPU must support AVX2 and AVX-512 F, VL, BW and DQ.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
    unsafe fn direct_avx512<const N: usize>(&self, pts: &mut [Point], rays: &mut u64) {
        self.direct_lanes::<N>(pts, rays)
    }

    #[inline(always)]
    fn direct_lanes<const N: usize>(&self, pts: &mut [Point], rays: &mut u64) {
        assert!(pts.len() <= N && N <= crate::accel::PACKET, "Tracer::direct");
        if self.lights.is_empty() {
            return;
        }
        // The points struct of arrays, and the terms so far.
        let mut pl = PointLanes::<N>::default();
        let mut acc = TermLanes::<N>::default();
        for (j, pt) in pts.iter().enumerate() {
            pl.live[j] = true;
            for a in 0..3 {
                (pl.p[a][j], pl.n[a][j], pl.ng[a][j], pl.v[a][j]) = (pt.hit.p[a], pt.n[a], pt.ng[a], pt.v[a]);
                acc.ambient[a][j] = pt.out.terms.ambient[a];
                acc.diffuse[a][j] = pt.out.terms.diffuse[a];
                acc.specular[a][j] = pt.out.terms.specular[a];
            }
            pl.mat.set(j, &self.scene.materials[pt.hit.material as usize]);
        }
        let (mut lit_rays, mut blocked_rays) = ([0u32; N], [0u32; N]);
        self.direct_soa(&pl, &mut acc, &mut lit_rays, &mut blocked_rays, rays, &mut RayPacket::default());
        let lane = |x: &[[f32; N]; 3], j: usize| Vec3::new(x[0][j], x[1][j], x[2][j]);
        for (j, pt) in pts.iter_mut().enumerate() {
            pt.out.terms = Terms {
                ambient: lane(&acc.ambient, j),
                diffuse: lane(&acc.diffuse, j),
                specular: lane(&acc.specular, j),
            };
            pt.out.shadow_rays += lit_rays[j];
            pt.out.shadow_blocked += blocked_rays[j];
        }
    }

    /// The lane work of [`Tracer::direct`]: every light's terms added to `acc` at the points
    /// of `pl` where `pl.live`, with each lane's count of lights it faces (`lit_rays`) and of
    /// those whose shadow ray is blocked.
    #[inline(always)]
    fn direct_soa<const N: usize>(
        &self,
        pl: &PointLanes<N>,
        acc: &mut TermLanes<N>,
        lit_rays: &mut [u32; N],
        blocked_rays: &mut [u32; N],
        rays: &mut u64,
        packet: &mut RayPacket,
    ) {
        let (p, n, ng, v) = (&pl.p, &pl.n, &pl.ng, &pl.v);
        let mut step = [0.0f32; N];
        let floor = self.world.offset_floor();
        for j in 0..N {
            // `World::offset_size`: OFFSET_REL·(max |p_a| + 1e-2·scale), max as glam's.
            let big = |a: f32, b: f32| if a > b { a } else { b };
            step[j] = crate::world::OFFSET_REL * (big(big(p[0][j].abs(), p[1][j].abs()), p[2][j].abs()) + floor);
        }
        // Lane j of the packet is point j's shadow ray (`packet` may hold anything: every lane
        // below N is written before the packet is cast).
        packet.len = N;
        packet.t_min[..N].fill(0.0);
        for light in &self.lights {
            let mut ls = light.sample_lanes(p);
            // Facing the light: N·L > 0 and E > 0 (S_i is then 1 unless a shadow ray is blocked).
            let mut faces = [false; N];
            for j in 0..N {
                ls.has[j] &= pl.live[j];
                let n_dot_l = (n[0][j] * ls.l[0][j] + n[1][j] * ls.l[1][j]) + n[2][j] * ls.l[2][j];
                faces[j] = ls.has[j] && n_dot_l > 0.0 && ls.e[j] > 0.0;
            }
            let blocked = if light.light.shadows {
                for j in 0..N {
                    // `Tracer::shadow_ray`: the origin moved off the surface to the light's side
                    // (p ± ng·step, `World::offset`), t_max just short of a light at finite
                    // distance.
                    let ng_dot_l = (ng[0][j] * ls.l[0][j] + ng[1][j] * ls.l[1][j]) + ng[2][j] * ls.l[2][j];
                    let signed = if ng_dot_l >= 0.0 { step[j] } else { -step[j] };
                    let dist = ls.distance[j];
                    let mut w = [0.0f32; 3];
                    for a in 0..3 {
                        let o = p[a][j] + ng[a][j] * signed;
                        (packet.org[a][j], packet.dir[a][j]) = (o, ls.l[a][j]);
                        w[a] = o - (p[a][j] + ls.l[a][j] * dist);
                    }
                    packet.t_max[j] = if dist.is_finite() {
                        ((w[0] * w[0] + w[1] * w[1]) + w[2] * w[2]).sqrt() * (1.0 - 1e-6)
                    } else {
                        f32::INFINITY
                    };
                }
                let mut cast: crate::accel::Mask = 0;
                for (j, &f) in faces.iter().enumerate() {
                    cast |= crate::accel::Mask::from(f) << j;
                }
                *rays += cast.count_ones() as u64;
                match cast.count_ones() {
                    0 => 0,
                    1 => {
                        let i = cast.trailing_zeros() as usize;
                        let hit = self.world.occluded(packet.origin(i), packet.dir(i), 0.0, packet.t_max[i]);
                        crate::accel::Mask::from(hit) << i
                    }
                    _ => self.world.occluded_lanes_coherent(packet, cast),
                }
            } else {
                0
            };
            let mut s = [0.0f32; N];
            for j in 0..N {
                let seen = faces[j] && blocked >> j & 1 == 0;
                s[j] = if seen { 1.0 } else { 0.0 };
                lit_rays[j] += u32::from(faces[j]);
                blocked_rays[j] += u32::from(faces[j] && !seen);
            }
            add_light_terms_lanes(&pl.mat, self.convention, n, v, &ls, light.light.color, &s, acc);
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

    /// The block's camera rays as one packet ([`World::intersect_lanes`], which finds
    /// exactly the hits of ray-by-ray tracing), then every hit shaded in lanes
    /// ([`Tracer::shade_block`]), each pixel bit for bit what `radiance` gives for it.
    fn radiance_block(&self, origin: Vec3, dirs: &[Vec3], rngs: &mut [Rng], rays: &mut u64, out: &mut [Vec3]) {
        // The thread's lanes are fetched here, outside the functions compiled for the vector
        // instruction sets: a closure does not inherit a function's target features.
        with_block_lanes(|b| {
            #[cfg(target_arch = "x86_64")]
            {
                /// # Safety
                /// The CPU must support AVX2.
                #[target_feature(enable = "avx2")]
                unsafe fn avx2(
                    t: &Tracer,
                    origin: Vec3,
                    dirs: &[Vec3],
                    rngs: &mut [Rng],
                    rays: &mut u64,
                    out: &mut [Vec3],
                    b: &mut BlockLanes,
                ) {
                    t.shade_block(origin, dirs, rngs, rays, out, b)
                }
                /// # Safety
                /// The CPU must support AVX2 and AVX-512 F, VL, BW and DQ.
                #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
                unsafe fn avx512(
                    t: &Tracer,
                    origin: Vec3,
                    dirs: &[Vec3],
                    rngs: &mut [Rng],
                    rays: &mut u64,
                    out: &mut [Vec3],
                    b: &mut BlockLanes,
                ) {
                    t.shade_block(origin, dirs, rngs, rays, out, b)
                }
                match crate::accel::Isa::best() {
                    // SAFETY: `Isa::best` names only what the CPU has.
                    crate::accel::Isa::Avx512 => return unsafe { avx512(self, origin, dirs, rngs, rays, out, b) },
                    crate::accel::Isa::Avx2 => return unsafe { avx2(self, origin, dirs, rngs, rays, out, b) },
                    crate::accel::Isa::Baseline => {}
                }
            }
            self.shade_block(origin, dirs, rngs, rays, out, b)
        })
    }
}

impl Tracer<'_> {
    /// [`Integrator::radiance_block`] in lanes: `shade_begin`, `direct` and `shade_end` of
    /// every hit of the block at once, with the same operations lane by lane; the ambient
    /// term's occlusion rays, area lights and mirrors (which draw from a pixel's stream or
    /// recurse) point by point, as `shade` does them.
    ///
    /// The lanes of `b` may hold anything (the last block's values): each lane read is
    /// written first, or belongs to no point and goes nowhere.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // lane loops index several arrays by one lane
    fn shade_block(
        &self,
        origin: Vec3,
        dirs: &[Vec3],
        rngs: &mut [Rng],
        rays: &mut u64,
        out: &mut [Vec3],
        b: &mut BlockLanes,
    ) {
        const P: usize = crate::accel::PACKET;
        let k = dirs.len();
        let BlockLanes { hits, pl, emission, dir, camera, shadow, buckets } = b;
        self.world.intersect_lanes(origin, dirs, 0.0, f32::INFINITY, hits, camera);
        let mut acc = TermLanes::<P>::default();
        let mut mirror = [[0.0f32; P]; 3];
        for (i, d) in dirs.iter().enumerate() {
            for a in 0..3 {
                dir[a][i] = d[a];
            }
        }
        // The materials: emission, and for the lights the material lanes; which points take
        // the area-light and mirror path of `shade_end`.
        let ends = |mat: &Material| {
            !self.world.emitters.is_empty() || (mat.mirror != Vec3::ZERO && 0 < self.scene.render.max_depth)
        };
        let mut end: crate::accel::Mask = 0;
        let first = hits.material[(hits.hit.trailing_zeros() as usize).min(P - 1)];
        let mut uniform = true;
        for i in 0..P {
            pl.live[i] = hits.hit >> i & 1 != 0;
            uniform &= !pl.live[i] || hits.material[i] == first;
        }
        if hits.hit == 0 {
        } else if uniform {
            // One material for the whole block (a floor, or within one object): its values in
            // every lane at once rather than lane by lane.
            let mat = &self.scene.materials[first as usize];
            if !self.lights.is_empty() {
                pl.mat.fill(mat);
            }
            for a in 0..3 {
                emission[a] = [mat.emission[a]; P];
            }
            end = if ends(mat) { hits.hit } else { 0 };
        } else {
            let mut m = hits.hit;
            while m != 0 {
                let i = m.trailing_zeros() as usize;
                m &= m - 1;
                let mat = &self.scene.materials[hits.material[i] as usize];
                if !self.lights.is_empty() {
                    pl.mat.set(i, mat);
                }
                for a in 0..3 {
                    emission[a][i] = mat.emission[a];
                }
                end |= crate::accel::Mask::from(ends(mat)) << i;
            }
        }
        // `shade_begin`: V = −dir, both normals turned to the viewer, emission from the front.
        // Axis by axis, so that each loop is one vector operation over the lanes.
        let mut front = [false; P];
        for i in 0..P {
            let v = [-dir[0][i], -dir[1][i], -dir[2][i]];
            front[i] = (hits.ng[0][i] * v[0] + hits.ng[1][i] * v[1]) + hits.ng[2][i] * v[2] > 0.0;
        }
        for a in 0..3 {
            for i in 0..P {
                pl.v[a][i] = -dir[a][i];
                pl.p[a][i] = hits.p[a][i];
                pl.ng[a][i] = if front[i] { hits.ng[a][i] } else { -hits.ng[a][i] };
                pl.n[a][i] = if front[i] { hits.ns[a][i] } else { -hits.ns[a][i] };
                emission[a][i] = if front[i] { emission[a][i] } else { 0.0 };
            }
        }
        let lane = |x: &[[f32; P]; 3], i: usize| Vec3::new(x[0][i], x[1][i], x[2][i]);
        if self.e_a != Vec3::ZERO {
            let mut need: crate::accel::Mask = 0;
            let mut m = hits.hit;
            while m != 0 {
                let i = m.trailing_zeros() as usize;
                m &= m - 1;
                need |= crate::accel::Mask::from(self.scene.materials[hits.material[i] as usize].ambient != Vec3::ZERO)
                    << i;
            }
            let a = self.occlusion_block(pl, need, rngs, rays, buckets);
            let mut m = need;
            while m != 0 {
                let i = m.trailing_zeros() as usize;
                m &= m - 1;
                let mat = &self.scene.materials[hits.material[i] as usize];
                let term = Vec3::ZERO + ambient_term(mat, self.convention, self.e_a, self.scene.ambient.color, a[i]);
                for c in 0..3 {
                    acc.ambient[c][i] = term[c];
                }
            }
        }
        if !self.lights.is_empty() {
            let (mut lit, mut blocked) = ([0u32; P], [0u32; P]);
            self.direct_soa(pl, &mut acc, &mut lit, &mut blocked, rays, shadow);
        }
        // `shade_end`: area lights and mirrors point by point.
        let mut m = end;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            let mat = &self.scene.materials[hits.material[i] as usize];
            {
                let hit = hits.get(i);
                let terms = Terms {
                    ambient: lane(&acc.ambient, i),
                    diffuse: lane(&acc.diffuse, i),
                    specular: lane(&acc.specular, i),
                };
                let mut pt = Point {
                    hit: &hit,
                    ng: lane(&pl.ng, i),
                    n: lane(&pl.n, i),
                    v: lane(&pl.v, i),
                    out: Shaded { terms, ..Default::default() },
                };
                self.area_and_mirror(&mut pt, mat, 0, &mut rngs[i], rays);
                for a in 0..3 {
                    (acc.ambient[a][i], acc.diffuse[a][i], acc.specular[a][i]) =
                        (pt.out.terms.ambient[a], pt.out.terms.diffuse[a], pt.out.terms.specular[a]);
                    mirror[a][i] = pt.out.mirror[a];
                }
            }
        }
        // `Shaded::total`: emission + ((ambient + diffuse) + specular) + mirror.
        // Axis by axis over the lanes (vector operations), then point by point into `out`.
        let bg = self.scene.render.background;
        let mut total = [[0.0f32; P]; 3];
        for a in 0..3 {
            for i in 0..P {
                let c = emission[a][i] + (acc.ambient[a][i] + acc.diffuse[a][i] + acc.specular[a][i]) + mirror[a][i];
                total[a][i] = if pl.live[i] { c } else { bg[a] };
            }
        }
        for (i, o) in out[..k].iter_mut().enumerate() {
            *o = Vec3::new(total[0][i], total[1][i], total[2][i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;
    use illum_core::light::{Falloff, Light, LightKind};
    use illum_core::scene::Scene;
    use illum_core::shading::{light_terms, Convention, Model, Terms};

    use super::{Point, Tracer};
    use crate::world::{Hit, World};

    /// The direct light at one point as the scalar equations give it, light by light: the
    /// sample (`Light::sample`), the shadow ray (`World::offset`, t_max just short of the
    /// light) cast alone (`World::occluded`), and `light_terms`.
    fn scalar_direct(t: &Tracer, pt: &Point) -> (Terms, u32, u32) {
        let (mut terms, mut lit, mut blocked) = (pt.out.terms, 0, 0);
        let m = &t.scene.materials[pt.hit.material as usize];
        for light in &t.scene.lights {
            let Some(ls) = light.sample(pt.hit.p) else { continue };
            let faces = pt.n.dot(ls.l) > 0.0 && ls.e > 0.0;
            let mut seen = faces;
            if faces && light.shadows {
                let o = t.world.offset(pt.hit.p, pt.ng, ls.l);
                let t_max = if ls.distance.is_finite() {
                    (o - (pt.hit.p + ls.l * ls.distance)).length() * (1.0 - 1e-6)
                } else {
                    f32::INFINITY
                };
                seen = !t.world.occluded(o, ls.l, 0.0, t_max);
            }
            lit += u32::from(faces);
            blocked += u32::from(faces && !seen);
            let s = if seen { 1.0 } else { 0.0 };
            terms += light_terms(m, t.convention, pt.n, pt.v, ls.l, ls.e, light.color, s);
        }
        (terms, lit, blocked)
    }

    /// A bumpy sphere on a plane, Blinn-Phong, under every kind of light: a Warn spot and a
    /// smooth one, a point light with a range, a directional light without shadows.
    fn scene(convention: Convention) -> Scene {
        let mut s = crate::bench::displaced_sphere_scene(5_000);
        (s.render.width, s.render.height) = (64, 48);
        s.render.convention = convention;
        s.materials[0].model = Model::BlinnPhong;
        (s.materials[0].specular, s.materials[0].shininess) = (Vec3::splat(0.3), 40.0);
        let spot = |falloff, position: Vec3| Light {
            kind: LightKind::Spot {
                position,
                direction: (-position).normalize(),
                cutoff: 25f32.to_radians(),
                exponent: 5.0,
                power: 300.0,
                falloff,
            },
            color: Vec3::new(0.8, 0.9, 1.0),
            shadows: true,
            range: None,
        };
        s.lights.push(spot(Falloff::Warn, Vec3::new(-2.0, 3.0, 1.5)));
        s.lights.push(spot(Falloff::Smooth { inner: 0.2 }, Vec3::new(2.0, 2.5, -1.0)));
        s.lights.push(Light {
            kind: LightKind::Point { position: Vec3::new(1.5, 2.5, 2.0), power: 200.0 },
            color: Vec3::ONE,
            shadows: true,
            range: Some(4.0),
        });
        s.lights.push(Light {
            kind: LightKind::Directional { direction: Vec3::new(0.3, -1.0, 0.2).normalize(), irradiance: 0.7 },
            color: Vec3::new(1.0, 0.5, 0.25),
            shadows: false,
            range: None,
        });
        s
    }

    /// Every point of a block shaded together gets exactly the scalar equations' terms and
    /// shadow counts (bit for bit), in blocks of 64 (a full packet), of 32, of 7 and one point at
    /// a time.
    #[test]
    fn direct_in_lanes_is_the_scalar_equations_bit_for_bit() {
        for conv in [Convention::Physical, Convention::Lecture] {
            let s = scene(conv);
            let world = World::new(&s);
            let t = Tracer::new(&s, &world);
            let frame = s.camera.frame(s.render.width, s.render.height);
            let mut hits: Vec<(Hit, Vec3)> = Vec::new();
            for y in 0..s.render.height {
                for x in 0..s.render.width {
                    let d = frame.direction(x as f32 + 0.5, y as f32 + 0.5);
                    hits.extend(world.intersect(frame.origin, d, 0.0, f32::INFINITY).map(|h| (h, d)));
                }
            }
            assert!(hits.len() > 1000, "{} hits", hits.len());
            let (mut lit, mut blocked) = (0, 0);
            for block in [64, 32, 7, 1] {
                for chunk in hits.chunks(block) {
                    let (mut rng, mut rays) = (crate::sampling::Rng::new(0, 0, 0), 0);
                    let mut pts: Vec<Point> =
                        chunk.iter().map(|(h, d)| t.shade_begin(h, *d, &mut rng, &mut rays)).collect();
                    let expect: Vec<_> = pts.iter().map(|pt| scalar_direct(&t, pt)).collect();
                    match block {
                        64 => t.direct::<64>(&mut pts, &mut rays),
                        32 => t.direct::<32>(&mut pts, &mut rays),
                        7 => t.direct::<7>(&mut pts, &mut rays),
                        _ => t.direct::<1>(&mut pts, &mut rays),
                    }
                    for (pt, (terms, l, b)) in pts.iter().zip(expect) {
                        let bits = |v: Vec3| v.to_array().map(f32::to_bits);
                        let got = pt.out.terms;
                        assert_eq!(bits(got.ambient), bits(terms.ambient), "{conv:?} at {}", pt.hit.p);
                        assert_eq!(bits(got.diffuse), bits(terms.diffuse), "{conv:?} at {}", pt.hit.p);
                        assert_eq!(bits(got.specular), bits(terms.specular), "{conv:?} at {}", pt.hit.p);
                        assert_eq!((pt.out.shadow_rays, pt.out.shadow_blocked), (l, b));
                        (lit, blocked) = (lit + l, blocked + b);
                    }
                }
            }
            // The comparison covers lit and shadowed points.
            assert!(blocked > 100 && lit > blocked + 1000, "{conv:?}: {lit} lit, {blocked} blocked");
        }
    }
}
