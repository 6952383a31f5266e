//! The scene's geometry prepared for ray casting: one BVH over every mesh triangle, plus the
//! analytic shapes (spheres, quads, planes) tested exactly; and the area lights (emitters):
//! every sphere, quad or mesh whose material has emission > 0.

use glam::{Vec2, Vec3, Vec3A};
use illum_core::scene::{Scene, Shape};

use crate::accel::{Bvh, Mask, Ray, RayPacket, TriHit, TriLanes, PACKET};

/// `Hit::light` of a surface that is not an area light.
pub const NO_LIGHT: u32 = u32::MAX;

/// A ray-surface intersection.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Ray parameter (distance for unit directions).
    pub t: f32,
    pub p: Vec3,
    /// Geometric normal of the front face (after `flip`), unit.
    pub ng: Vec3,
    /// Shading normal on the same side as `ng`, unit.
    pub ns: Vec3,
    pub material: u32,
    /// Index into [`World::emitters`] of the area light this surface belongs to, or [`NO_LIGHT`].
    pub light: u32,
}

#[derive(Debug, Clone, Copy)]
struct Sphere {
    center: Vec3,
    radius: f32,
    material: u32,
    /// +1 outward normal, −1 when flipped.
    sign: f32,
    light: u32,
}

#[derive(Debug, Clone, Copy)]
struct Quad {
    corner: Vec3,
    edge1: Vec3,
    edge2: Vec3,
    /// (edge1 × edge2)/|edge1 × edge2|², to solve for (s, t).
    n_scaled: Vec3,
    normal: Vec3,
    material: u32,
    light: u32,
}

#[derive(Debug, Clone, Copy)]
struct Plane {
    point: Vec3,
    normal: Vec3,
    material: u32,
}

/// The hits of a packet of rays struct of arrays ([`World::intersect_lanes`]): lane `i` holds
/// the fields of a [`Hit`] where bit `i` of `hit` is set.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
pub struct HitLanes {
    pub hit: Mask,
    pub t: [f32; PACKET],
    pub p: [[f32; PACKET]; 3],
    pub ng: [[f32; PACKET]; 3],
    pub ns: [[f32; PACKET]; 3],
    pub material: [u32; PACKET],
    pub light: [u32; PACKET],
}

impl Default for HitLanes {
    fn default() -> Self {
        HitLanes {
            hit: 0,
            t: [0.0; PACKET],
            p: [[0.0; PACKET]; 3],
            ng: [[0.0; PACKET]; 3],
            ns: [[0.0; PACKET]; 3],
            material: [0; PACKET],
            light: [NO_LIGHT; PACKET],
        }
    }
}

impl HitLanes {
    /// Lane `i` := `h`.
    #[inline(always)]
    fn set(&mut self, i: usize, h: &Hit) {
        self.set_t(i, h.t);
        for a in 0..3 {
            (self.p[a][i], self.ng[a][i], self.ns[a][i]) = (h.p[a], h.ng[a], h.ns[a]);
        }
        (self.material[i], self.light[i]) = (h.material, h.light);
    }

    /// The lanes `m` := hits on a flat surface (a quad or a plane): each lane `j` exactly
    /// `set(j, &Hit { t: t[j], p: p[·][j], ng: n, ns: n, material, light })`, all lanes at
    /// once; where not `RECORDS`, only `set_t(j, t[j])` and `ng` ([`World::geometry_lanes`]).
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // lanes of several arrays in step
    fn set_flat<const RECORDS: bool>(
        &mut self,
        m: Mask,
        t: &[f32; PACKET],
        p: &[[f32; PACKET]; 3],
        n: Vec3,
        material: u32,
        light: u32,
    ) {
        self.set_ts(m, t);
        if !RECORDS {
            for a in 0..3 {
                select_lanes(&mut self.ng[a], &[n[a]; PACKET], m);
            }
            return;
        }
        for j in 0..PACKET {
            let take = m >> j & 1 != 0;
            for a in 0..3 {
                self.p[a][j] = if take { p[a][j] } else { self.p[a][j] };
                self.ng[a][j] = if take { n[a] } else { self.ng[a][j] };
                self.ns[a][j] = if take { n[a] } else { self.ns[a][j] };
            }
            self.material[j] = if take { material } else { self.material[j] };
            self.light[j] = if take { light } else { self.light[j] };
        }
    }

    /// The lanes `m` hit at `t[j]`, their records left as they were, all lanes at once.
    #[inline(always)]
    fn set_ts(&mut self, m: Mask, t: &[f32; PACKET]) {
        self.hit |= m;
        select_lanes(&mut self.t, t, m);
    }

    /// Lane `i` hit at `t`, its record left as it was.
    #[inline(always)]
    fn set_t(&mut self, i: usize, t: f32) {
        self.hit |= 1 << i;
        self.t[i] = t;
    }

    /// The hit in lane `i` (set in `hit`).
    #[inline(always)]
    pub fn get(&self, i: usize) -> Hit {
        let v = |x: &[[f32; PACKET]; 3]| Vec3::new(x[0][i], x[1][i], x[2][i]);
        Hit {
            t: self.t[i],
            p: v(&self.p),
            ng: v(&self.ng),
            ns: v(&self.ns),
            material: self.material[i],
            light: self.light[i],
        }
    }
}

/// Per-triangle data the shading needs, in BVH input order.
#[derive(Debug, Clone, Copy)]
struct TriShading {
    /// Vertex normals (ZERO when flat).
    n: [Vec3; 3],
    material: u32,
    /// The unit geometric normal: the winding normal, flipped where the object says so
    /// (formed once here rather than at every hit).
    ng: Vec3,
    light: u32,
}

pub struct World {
    pub bvh: Bvh,
    tris: Vec<[Vec3; 3]>,
    tri_shading: Vec<TriShading>,
    spheres: Vec<Sphere>,
    quads: Vec<Quad>,
    planes: Vec<Plane>,
    /// The area lights, in scene object order.
    pub emitters: Vec<Emitter>,
    /// A length that sizes the scene (bounds radius and camera distance): ray offsets scale with it.
    pub scale: f32,
}

/// Relative size of ray-origin offsets: f32 positions carry ~1e-7 relative error, and a few
/// operations compound it; 1e-5 of the coordinate magnitude stays clear of self-hits while
/// being invisible at any scene scale (the test of scaled scenes checks both).
pub(crate) const OFFSET_REL: f32 = 1e-5;

impl World {
    pub fn new(scene: &Scene) -> World {
        let n_tris: usize =
            scene.objects.iter().map(|o| if let Shape::Mesh(m) = &o.shape { m.triangles.len() } else { 0 }).sum();
        let mut tris = crate::accel::pages::huge_vec(n_tris);
        let mut tri_shading = crate::accel::pages::huge_vec(n_tris);
        let (mut spheres, mut quads, mut planes) = (Vec::new(), Vec::new(), Vec::new());
        let mut emitters = Vec::new();
        let emission = |mat: u32| scene.materials.get(mat as usize).map(|m| m.emission).unwrap_or(Vec3::ZERO);
        let emits = |mat: u32| emission(mat).max_element() > 0.0;
        for o in &scene.objects {
            let sign = if o.flip { -1.0 } else { 1.0 };
            let next_light = emitters.len() as u32;
            match &o.shape {
                Shape::Sphere { center, radius } => {
                    let light = if emits(o.material) {
                        emitters.push(Emitter {
                            shape: EmitterShape::Sphere { center: *center, radius: *radius, sign },
                            emission: emission(o.material),
                        });
                        next_light
                    } else {
                        NO_LIGHT
                    };
                    spheres.push(Sphere { center: *center, radius: *radius, material: o.material, sign, light })
                }
                Shape::Quad { corner, edge1, edge2 } => {
                    let n = edge1.cross(*edge2);
                    let normal = n.normalize() * sign;
                    let light = if emits(o.material) {
                        let shape = EmitterShape::Quad {
                            corner: *corner,
                            edge1: *edge1,
                            edge2: *edge2,
                            normal,
                            area: n.length(),
                        };
                        emitters.push(Emitter { shape, emission: emission(o.material) });
                        next_light
                    } else {
                        NO_LIGHT
                    };
                    quads.push(Quad {
                        corner: *corner,
                        edge1: *edge1,
                        edge2: *edge2,
                        n_scaled: n / n.length_squared(),
                        normal,
                        material: o.material,
                        light,
                    })
                }
                Shape::Plane { point, normal } => {
                    planes.push(Plane { point: *point, normal: *normal * sign, material: o.material })
                }
                Shape::Mesh(m) => {
                    let (mut etris, mut elist, mut cdf) = (Vec::new(), Vec::new(), Vec::new());
                    let mut area = 0.0f64;
                    for i in 0..m.triangles.len() {
                        if emits(m.materials[i]) {
                            let v = m.triangle(i);
                            let a = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length() as f64;
                            if a > 0.0 {
                                area += a;
                                etris.push(v);
                                elist.push(emission(m.materials[i]));
                                cdf.push(area);
                            }
                        }
                    }
                    let light = if etris.is_empty() {
                        NO_LIGHT
                    } else {
                        let cdf = cdf.iter().map(|c| (c / area) as f32).collect();
                        emitters.push(Emitter {
                            shape: EmitterShape::Mesh { tris: etris, emission: elist, cdf, area: area as f32, sign },
                            emission: Vec3::ZERO,
                        });
                        next_light
                    };
                    for (i, t) in m.triangles.iter().enumerate() {
                        let v = m.triangle(i);
                        tris.push(v);
                        let n = if m.normals.is_empty() { [Vec3::ZERO; 3] } else { t.map(|k| m.normals[k as usize]) };
                        let l = if emits(m.materials[i]) { light } else { NO_LIGHT };
                        let ng = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero() * sign;
                        tri_shading.push(TriShading { n, material: m.materials[i], ng, light: l });
                    }
                }
            }
        }
        let bvh = Bvh::build(&tris);
        let mut scale = 1.0f32;
        if let Some((lo, hi)) = scene.finite_bounds() {
            let c = 0.5 * (lo + hi);
            scale = (0.5 * (hi - lo).length()).max((scene.camera.position - c).length());
        }
        if !(scale.is_finite() && scale > 0.0) {
            scale = 1.0;
        }
        World { bvh, tris, tri_shading, spheres, quads, planes, emitters, scale }
    }

    /// A ray origin moved off the surface at `p` (normal `ng`) to the side `dir` leaves to.
    #[inline(always)]
    pub fn offset(&self, p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
        let e = self.offset_size(p);
        if ng.dot(dir) >= 0.0 {
            p + ng * e
        } else {
            p - ng * e
        }
    }

    /// How far [`World::offset`] moves a point at `p` along its normal (scene units).
    #[inline(always)]
    pub fn offset_size(&self, p: Vec3) -> f32 {
        OFFSET_REL * (p.abs().max_element() + self.offset_floor())
    }

    /// The part of [`World::offset_size`] that does not depend on the point: 1e-2·scale.
    #[inline(always)]
    pub fn offset_floor(&self) -> f32 {
        1e-2 * self.scale
    }

    /// Closest intersection with t in (t_min, t_max); `dir` must be unit length.
    pub fn intersect(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Option<Hit> {
        let (best_t, hit) = self.intersect_analytic(origin, dir, t_min, t_max);
        // The analytic shapes go first: a hit there (a floor, say) shortens the BVH's interval.
        let ray = Ray { origin, dir };
        match self.bvh.intersect(&ray, t_min, best_t) {
            Some(h) => Some(self.triangle_hit(&h)),
            None => hit,
        }
    }

    /// [`World::intersect`] for up to [`crate::accel::PACKET`] rays from one origin (camera
    /// rays of a pixel block), traced through the BVH together, the hits struct of arrays:
    /// lane `i` holds exactly the fields of `intersect(origin, dirs[i], t_min, t_max)`'s hit,
    /// where bit `i` of `hits.hit` is set. For an engine that shades a block's hits lane by
    /// lane. The rays are set up in `rays`, whatever it holds (lanes past `dirs.len()` are
    /// never read), so that a caller can keep one packet from block to block rather than
    /// have a fresh one zeroed for each.
    #[inline(always)]
    pub fn intersect_lanes(
        &self,
        origin: Vec3,
        dirs: &[Vec3],
        t_min: f32,
        t_max: f32,
        hits: &mut HitLanes,
        rays: &mut RayPacket,
    ) {
        self.lanes_with::<true>(origin, dirs, t_min, t_max, hits, rays)
    }

    /// [`World::intersect_lanes`] with only `hits.hit`, `hits.t` and `hits.ng` written (the
    /// same bits): where each ray hits and the unit geometric normal there. Embree's
    /// closest-hit query returns as much (its normal not unit, with the hit's triangle and
    /// barycentrics, which the traversal here finds too): the like-for-like comparison of
    /// `illum bench`.
    #[inline(always)]
    pub fn geometry_lanes(
        &self,
        origin: Vec3,
        dirs: &[Vec3],
        t_min: f32,
        t_max: f32,
        hits: &mut HitLanes,
        rays: &mut RayPacket,
    ) {
        self.lanes_with::<false>(origin, dirs, t_min, t_max, hits, rays)
    }

    #[allow(clippy::needless_range_loop)] // lanes indexed in step with the ray packet's
    #[inline(always)]
    fn lanes_with<const RECORDS: bool>(
        &self,
        origin: Vec3,
        dirs: &[Vec3],
        t_min: f32,
        t_max: f32,
        hits: &mut HitLanes,
        rays: &mut RayPacket,
    ) {
        assert!(dirs.len() <= PACKET, "World::intersect_lanes");
        // Lanes from `dirs.len()` on may hold anything: every use below is of lanes below it.
        for (i, d) in dirs.iter().enumerate() {
            rays.set(i, origin, *d, t_min, t_max);
        }
        rays.len = dirs.len();
        hits.hit = 0;
        let mut t_hi = [t_max; PACKET];
        // The analytic shapes in `intersect_analytic`'s order, each closer hit replacing the
        // lane's; spheres and planes ray by ray, quads four rays at a time.
        if !self.spheres.is_empty() {
            for i in 0..rays.len {
                let mut h = None;
                self.closest_sphere(rays.origin(i), rays.dir(i), t_min, &mut t_hi[i], &mut h);
                match h {
                    Some(h) if RECORDS => hits.set(i, &h),
                    Some(h) => {
                        hits.set_t(i, h.t);
                        for a in 0..3 {
                            hits.ng[a][i] = h.ng[a];
                        }
                    }
                    None => {}
                }
            }
        }
        let (mut t, mut pt) = ([0.0f32; PACKET], [[0.0f32; PACKET]; 3]);
        // Quads and planes: each hit lane's fields written for all lanes at once (rather than a
        // `Hit` lane by lane: session 21, in process 0.89 of the bunny's camera-ray time, whose
        // ground quad most rays hit, and 0.95 of the sphere's, whose ground plane most hit).
        for q in &self.quads {
            let m = quad_all(q, rays, &t_hi, &mut t, &mut pt);
            if m != 0 {
                select_lanes(&mut t_hi, &t, m);
                hits.set_flat::<RECORDS>(m, &t, &pt, q.normal, q.material, q.light);
            }
        }
        for pl in &self.planes {
            let m = plane_all(pl, rays, &t_hi, &mut t);
            if m != 0 {
                select_lanes(&mut t_hi, &t, m);
                if RECORDS {
                    // `origin + dir·t`, glam's operations lane by lane.
                    for a in 0..3 {
                        for j in 0..PACKET {
                            pt[a][j] = rays.org[a][j] + rays.dir[a][j] * t[j];
                        }
                    }
                }
                hits.set_flat::<RECORDS>(m, &t, &pt, pl.normal, pl.material, NO_LIGHT);
            }
        }
        rays.t_max = t_hi;
        let mut tri = TriLanes::default();
        if !RECORDS {
            // The geometric normals from the triangles' shading entries, requested as the
            // traversal finds each hit (the hint's two lines: the normal's, and the one 55 bytes
            // on, which is mostly the next entry's).
            let hint = crate::accel::RecordHint {
                addr: [self.tri_shading.as_ptr() as usize + std::mem::offset_of!(TriShading, ng), 0],
                size: [std::mem::size_of::<TriShading>(), 0],
            };
            self.bvh.intersect_lanes_hinted(rays, &mut tri, hint);
            hits.set_ts(tri.found, &tri.t);
            let mut m = tri.found;
            while m != 0 {
                let i = m.trailing_zeros() as usize;
                m &= m - 1;
                let ng = self.tri_shading[tri.prim[i] as usize].ng;
                for a in 0..3 {
                    hits.ng[a][i] = ng[a];
                }
            }
            return;
        }
        // The records' entries requested as soon as the traversal finds each hit (and again
        // below: both pay, the bunny's and the 1M sphere's camera rays +3–5 %).
        let hint = crate::accel::RecordHint {
            addr: [self.tri_shading.as_ptr() as usize, self.tris.as_ptr() as usize],
            size: [std::mem::size_of::<TriShading>(), std::mem::size_of::<[Vec3; 3]>()],
        };
        // The hits in lanes rather than as one `Option<TriHit>` a ray (session 21, in process:
        // 0.958 of the camera rays' time on Sponza and on the 1M sphere), and their records
        // interpolated three lanes at a time and written straight into the lanes
        // (`triangle_records`; in process 0.95 of the camera rays' time on Sponza, 0.98 on the
        // sphere, 0.99 on the bunny).
        self.bvh.intersect_lanes_hinted(rays, &mut tri, hint);
        // The hits' shading records and vertices requested all at once before any is read:
        // they lie in mesh order, mostly not in cache, and the records below would otherwise
        // wait for them a few at a time.
        #[cfg(target_arch = "x86_64")]
        {
            let mut m = tri.found;
            while m != 0 {
                let i = m.trailing_zeros() as usize;
                m &= m - 1;
                let k = tri.prim[i] as usize;
                if let (Some(s), Some(v)) = (self.tri_shading.get(k), self.tris.get(k)) {
                    use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
                    // SAFETY: SSE is in every x86-64 CPU; a prefetch reads nothing.
                    unsafe {
                        _mm_prefetch::<_MM_HINT_T0>((s as *const TriShading).cast());
                        _mm_prefetch::<_MM_HINT_T0>((v as *const [Vec3; 3]).cast());
                    }
                }
            }
        }
        // `triangle_hit` for every hit lane up to the shading normal's interpolation; its
        // normalisation and turn towards `ng` then for all lanes at once (ray by ray, a square
        // root and a division each took a tenth of Sponza's camera-ray time).
        if tri.found != 0 {
            self.triangle_records(&tri, hits);
            turn_normals(hits, tri.found);
        }
    }

    /// [`World::triangle_record`] of each hit lane of `tl` into `hits` (other lanes left as
    /// they were), each lane's fields written straight from its interpolation. (Sixteen
    /// lanes at a time under AVX-512, the records' rows turned into lanes by a 16×16
    /// transpose, measured no faster: 0.99–1.00 of the time this takes, session 21.)
    #[inline(always)]
    fn triangle_records(&self, tl: &TriLanes, hits: &mut HitLanes) {
        hits.set_ts(tl.found, &tl.t);
        let mut m = tl.found;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            let k = tl.prim[i] as usize;
            let (s, p, ns) = self.interpolate(k, tl.u[i], tl.v[i]);
            for a in 0..3 {
                (hits.p[a][i], hits.ng[a][i], hits.ns[a][i]) = (p[a], s.ng[a], ns[a]);
            }
            (hits.material[i], hits.light[i]) = (s.material, s.light);
        }
    }

    /// Triangle `k`'s shading entry, and its point and shading normal (not unit) at
    /// barycentrics `(u, v)`: `(1 − u − v)·x0 + u·x1 + v·x2`, three lanes at a time (each lane
    /// the scalar operations, in that order).
    #[inline(always)]
    fn interpolate(&self, k: usize, u: f32, v: f32) -> (&TriShading, Vec3A, Vec3A) {
        let (x, s) = (&self.tris[k], &self.tri_shading[k]);
        let (w, u, v) = (Vec3A::splat(1.0 - u - v), Vec3A::splat(u), Vec3A::splat(v));
        // By reference: a copy of the three vectors went through the stack in overlapping
        // pieces whose reloads missed store forwarding (0.82 of Sponza's camera-ray speed).
        let lerp = |a: &[Vec3; 3]| Vec3A::from(a[0]) * w + Vec3A::from(a[1]) * u + Vec3A::from(a[2]) * v;
        (s, lerp(x), lerp(&s.n))
    }

    /// [`World::occluded`] for the rays of a packet at once (shadow rays of a pixel block):
    /// bit `i` of the result is exactly `occluded` of ray `i` on its interval. The analytic
    /// shapes are tested ray by ray, the BVH with the rays they leave open as one packet
    /// ([`Bvh::occluded_packet`]).
    pub fn occluded_packet(&self, rays: &RayPacket) -> Mask {
        self.occluded_lanes(rays, if rays.len == 0 { 0 } else { Mask::MAX >> (PACKET - rays.len) })
    }

    /// [`World::occluded_packet`] of the lanes in `active` (all below `rays.len`); other
    /// lanes' bits are 0.
    #[inline(always)]
    pub fn occluded_lanes(&self, rays: &RayPacket, active: Mask) -> Mask {
        self.occluded_lanes_with::<false>(rays, active)
    }

    /// [`World::occluded_lanes`] for rays that converge (shadow rays of a block towards one
    /// light, [`Bvh::occluded_packet_coherent`]): the same answers.
    #[inline(always)]
    pub fn occluded_lanes_coherent(&self, rays: &RayPacket, active: Mask) -> Mask {
        self.occluded_lanes_with::<true>(rays, active)
    }

    #[inline(always)]
    fn occluded_lanes_with<const COHERENT: bool>(&self, rays: &RayPacket, active: Mask) -> Mask {
        let mut blocked: Mask = 0;
        if !self.spheres.is_empty() {
            let mut m = active;
            while m != 0 {
                let i = m.trailing_zeros() as usize;
                m &= m - 1;
                let hit = self.sphere_blocks(rays.origin(i), rays.dir(i), rays.t_min[i], rays.t_max[i]);
                blocked |= Mask::from(hit) << i;
            }
        }
        let (mut t, mut pt) = ([0.0f32; PACKET], [[0.0f32; PACKET]; 3]);
        for q in &self.quads {
            blocked |= quad_all(q, rays, &rays.t_max, &mut t, &mut pt);
        }
        for pl in &self.planes {
            blocked |= plane_all(pl, rays, &rays.t_max, &mut t);
        }
        blocked &= active;
        if blocked == active {
            return blocked;
        }
        blocked
            | if COHERENT {
                self.bvh.occluded_packet_coherent(rays, active & !blocked)
            } else {
                self.bvh.occluded_packet(rays, active & !blocked)
            }
    }

    /// The closest analytic shape (sphere, quad, plane) on the ray: its t (or `t_max`) and hit.
    #[inline(always)]
    fn intersect_analytic(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> (f32, Option<Hit>) {
        let mut best_t = t_max;
        let mut hit: Option<Hit> = None;
        self.closest_sphere(origin, dir, t_min, &mut best_t, &mut hit);
        for q in &self.quads {
            if let Some((t, p)) = intersect_quad(q, origin, dir, t_min, best_t) {
                best_t = t;
                hit = Some(q.hit(t, p));
            }
        }
        self.closest_plane(origin, dir, t_min, &mut best_t, &mut hit);
        (best_t, hit)
    }

    #[inline(always)]
    fn closest_sphere(&self, origin: Vec3, dir: Vec3, t_min: f32, best_t: &mut f32, hit: &mut Option<Hit>) {
        for s in &self.spheres {
            if let Some(t) = intersect_sphere(s.center, s.radius, origin, dir, t_min, *best_t) {
                *best_t = t;
                let p = origin + dir * t;
                let n = ((p - s.center) / s.radius).normalize() * s.sign;
                *hit = Some(Hit { t, p, ng: n, ns: n, material: s.material, light: s.light });
            }
        }
    }

    #[inline(always)]
    fn closest_plane(&self, origin: Vec3, dir: Vec3, t_min: f32, best_t: &mut f32, hit: &mut Option<Hit>) {
        for pl in &self.planes {
            let denom = dir.dot(pl.normal);
            if denom != 0.0 {
                let t = (pl.point - origin).dot(pl.normal) / denom;
                if t > t_min && t < *best_t {
                    *best_t = t;
                    *hit = Some(pl.hit(t, origin + dir * t));
                }
            }
        }
    }

    /// The surface record of a BVH hit.
    #[inline(always)]
    fn triangle_hit(&self, h: &TriHit) -> Hit {
        let mut hit = self.triangle_record(h);
        let ns = hit.ns.normalize_or_zero();
        hit.ns = if ns == Vec3::ZERO {
            hit.ng
        } else if ns.dot(hit.ng) < 0.0 {
            -ns
        } else {
            ns
        };
        hit
    }

    /// [`World::triangle_hit`] up to the shading normal, which is left interpolated (not unit,
    /// not yet turned towards `ng`).
    #[inline(always)]
    fn triangle_record(&self, h: &TriHit) -> Hit {
        let (s, p, ns) = self.interpolate(h.prim as usize, h.u, h.v);
        Hit { t: h.t, p: p.into(), ng: s.ng, ns: ns.into(), material: s.material, light: s.light }
    }

    /// Whether anything lies on the ray with t in (t_min, t_max); `dir` must be unit length.
    /// Always inlined, for the same reason as `illum_core::shading::light_terms`: its vector
    /// arguments would go through memory and stall.
    #[inline(always)]
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
        self.occluded_analytic(origin, dir, t_min, t_max) || self.bvh.occluded(&Ray { origin, dir }, t_min, t_max)
    }

    /// Whether an analytic shape (sphere, quad, plane) is hit with `t_min < t < t_max`.
    #[inline(always)]
    fn occluded_analytic(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
        self.sphere_blocks(origin, dir, t_min, t_max)
            || self.quads.iter().any(|q| intersect_quad(q, origin, dir, t_min, t_max).is_some())
            || self.plane_blocks(origin, dir, t_min, t_max)
    }

    #[inline(always)]
    fn sphere_blocks(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
        self.spheres.iter().any(|s| intersect_sphere(s.center, s.radius, origin, dir, t_min, t_max).is_some())
    }

    #[inline(always)]
    fn plane_blocks(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
        self.planes.iter().any(|pl| {
            let denom = dir.dot(pl.normal);
            denom != 0.0 && {
                let t = (pl.point - origin).dot(pl.normal) / denom;
                t > t_min && t < t_max
            }
        })
    }
}

/// An area light: a surface whose material emits radiance `emission` (W/(m²·sr)) from its
/// front face (the side of the geometric normal after `flip`).
#[derive(Debug, Clone)]
pub struct Emitter {
    pub shape: EmitterShape,
    /// L_e, W/(m²·sr) (meshes: per triangle, in the shape).
    pub emission: Vec3,
}

#[derive(Debug, Clone)]
pub enum EmitterShape {
    /// `sign` +1: emits outwards; −1 (flipped): emits into the sphere.
    Sphere { center: Vec3, radius: f32, sign: f32 },
    /// `normal` is the unit front normal, `area` |edge1 × edge2|.
    Quad { corner: Vec3, edge1: Vec3, edge2: Vec3, normal: Vec3, area: f32 },
    /// The emissive triangles of one mesh, chosen by area: `cdf[i]` = (area of 0..=i)/`area`.
    Mesh { tris: Vec<[Vec3; 3]>, emission: Vec<Vec3>, cdf: Vec<f32>, area: f32, sign: f32 },
}

/// A point chosen on an area light for a shading point x.
#[derive(Debug, Clone, Copy)]
pub struct EmitterSample {
    /// The point on the light.
    pub p: Vec3,
    /// Unit direction from x to `p`.
    pub wi: Vec3,
    /// |p − x|.
    pub dist: f32,
    /// Density of `wi` per steradian (1/sr) as seen from x.
    pub pdf: f32,
    /// Radiance leaving `p` towards x, W/(m²·sr) (0 is never returned: back faces give None).
    pub le: Vec3,
}

/// Area density 1/A at p with front normal n, turned into a solid-angle density seen from x:
/// p_ω = p_A · d²/cos θ_light. None when p faces away from x (one-sided emission).
fn area_to_solid_angle(x: Vec3, p: Vec3, n: Vec3, inv_area: f32) -> Option<(Vec3, f32, f32)> {
    let d = p - x;
    let dist2 = d.length_squared();
    let dist = dist2.sqrt();
    if !(dist > 0.0) {
        return None;
    }
    let wi = d / dist;
    let cos_l = -wi.dot(n);
    if !(cos_l > 0.0) {
        return None;
    }
    let pdf = inv_area * dist2 / cos_l;
    (pdf.is_finite() && pdf > 0.0).then_some((wi, dist, pdf))
}

impl Emitter {
    /// Total emitted flux Φ = π·L_e·A (one-sided Lambertian emitter), W per channel.
    pub fn power(&self) -> Vec3 {
        let pi = std::f32::consts::PI;
        match &self.shape {
            EmitterShape::Sphere { radius, .. } => self.emission * pi * 4.0 * pi * radius * radius,
            EmitterShape::Quad { area, .. } => self.emission * pi * *area,
            EmitterShape::Mesh { tris, emission, .. } => {
                tris.iter().zip(emission).map(|(v, e)| *e * pi * 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length()).sum()
            }
        }
    }

    /// A point on the light for shading point x, from u ∈ [0, 1)²: spheres seen from outside
    /// by the solid angle of their visible cap (uniform in the cone), from inside by area;
    /// quads and triangles by area. None where the point chosen faces away from x.
    pub fn sample(&self, x: Vec3, u: Vec2) -> Option<EmitterSample> {
        match &self.shape {
            EmitterShape::Sphere { center, radius, sign } => {
                let (c, r) = (*center, *radius);
                let to_c = c - x;
                let d2 = to_c.length_squared();
                if d2 > r * r {
                    if *sign < 0.0 {
                        return None; // the visible cap shows its back faces
                    }
                    let d = d2.sqrt();
                    let axis = to_c / d;
                    let sin2_max = (r * r / d2).min(1.0);
                    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
                    // Uniform in the cone: cos α uniform in [cos θ_max, 1]; 1 − cos α formed
                    // directly so that tiny cones keep precision.
                    let one_minus_cos_max = sin2_max / (1.0 + cos_max);
                    let one_minus_cos = u.x * one_minus_cos_max;
                    let cos_a = 1.0 - one_minus_cos;
                    let sin_a = (one_minus_cos * (2.0 - one_minus_cos)).max(0.0).sqrt();
                    let phi = 2.0 * std::f32::consts::PI * u.y;
                    let (t, b) = illum_core::shading::basis(axis);
                    let wi = (t * (sin_a * phi.cos()) + b * (sin_a * phi.sin()) + axis * cos_a).normalize();
                    // The point is where the ray meets the sphere, by the same robust root the
                    // intersector uses (so that shadow rays agree with it); a direction on the
                    // cone's edge that just misses in f32 takes the point of closest approach.
                    let dist = intersect_sphere(c, r, x, wi, 0.0, f32::INFINITY).unwrap_or_else(|| to_c.dot(wi));
                    let pdf = 1.0 / (2.0 * std::f32::consts::PI * one_minus_cos_max);
                    if !(dist > 0.0 && pdf.is_finite()) {
                        return None;
                    }
                    Some(EmitterSample { p: x + wi * dist, wi, dist, pdf, le: self.emission })
                } else {
                    if *sign > 0.0 {
                        return None; // from inside only the back faces are seen
                    }
                    let z = 1.0 - 2.0 * u.x;
                    let s = (1.0 - z * z).max(0.0).sqrt();
                    let phi = 2.0 * std::f32::consts::PI * u.y;
                    let outward = Vec3::new(s * phi.cos(), s * phi.sin(), z);
                    let p = c + outward * r;
                    let inv_area = 1.0 / (4.0 * std::f32::consts::PI * r * r);
                    let (wi, dist, pdf) = area_to_solid_angle(x, p, -outward, inv_area)?;
                    Some(EmitterSample { p, wi, dist, pdf, le: self.emission })
                }
            }
            EmitterShape::Quad { corner, edge1, edge2, normal, area } => {
                let p = *corner + *edge1 * u.x + *edge2 * u.y;
                let (wi, dist, pdf) = area_to_solid_angle(x, p, *normal, 1.0 / area)?;
                Some(EmitterSample { p, wi, dist, pdf, le: self.emission })
            }
            EmitterShape::Mesh { tris, emission, cdf, area, sign } => {
                // Pick a triangle by area with u.x, then reuse the rest of u.x inside it, so
                // that stratification carries over.
                let i = cdf.partition_point(|&c| c <= u.x).min(tris.len() - 1);
                let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
                let ux = ((u.x - lo) / (cdf[i] - lo).max(1e-30)).clamp(0.0, 1.0 - f32::EPSILON);
                let v = tris[i];
                let su = ux.sqrt();
                let (b1, b2) = (1.0 - su, u.y * su);
                let p = v[0] * (1.0 - b1 - b2) + v[1] * b1 + v[2] * b2;
                let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero() * *sign;
                let (wi, dist, pdf) = area_to_solid_angle(x, p, n, 1.0 / area)?;
                Some(EmitterSample { p, wi, dist, pdf, le: emission[i] })
            }
        }
    }

    /// The solid-angle density (1/sr) with which [`Emitter::sample`] from x picks the point p
    /// of this light whose front normal is `n` (for multiple importance sampling).
    pub fn pdf(&self, x: Vec3, p: Vec3, n: Vec3) -> f32 {
        match &self.shape {
            EmitterShape::Sphere { center, radius, sign } => {
                let d2 = (*center - x).length_squared();
                let r2 = radius * radius;
                if d2 > r2 {
                    if *sign < 0.0 {
                        return 0.0;
                    }
                    let sin2_max = (r2 / d2).min(1.0);
                    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
                    1.0 / (2.0 * std::f32::consts::PI * (sin2_max / (1.0 + cos_max)))
                } else {
                    if *sign > 0.0 {
                        return 0.0;
                    }
                    area_to_solid_angle(x, p, n, 1.0 / (4.0 * std::f32::consts::PI * r2)).map_or(0.0, |s| s.2)
                }
            }
            EmitterShape::Quad { area, .. } => area_to_solid_angle(x, p, n, 1.0 / area).map_or(0.0, |s| s.2),
            EmitterShape::Mesh { area, .. } => area_to_solid_angle(x, p, n, 1.0 / area).map_or(0.0, |s| s.2),
        }
    }
}

/// Ray–sphere roots in a form that keeps precision far from the sphere (Haines et al.,
/// "Precision Improvements for Ray/Sphere Intersection", Ray Tracing Gems 2019): the
/// discriminant is computed from the perpendicular offset, not as b² − c.
#[inline(always)]
fn intersect_sphere(c: Vec3, r: f32, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> Option<f32> {
    let f = o - c;
    let b = -f.dot(d);
    let perp = f + b * d;
    let disc = r * r - perp.length_squared();
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let q = if b >= 0.0 { b + sq } else { b - sq };
    let cc = f.length_squared() - r * r;
    let (mut t0, mut t1) = (cc / q, q);
    if q == 0.0 {
        t0 = 0.0;
    }
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    if t0 > t_min && t0 < t_max {
        Some(t0)
    } else if t1 > t_min && t1 < t_max {
        Some(t1)
    } else {
        None
    }
}

/// [`intersect_quad`] for every lane `i` of a packet on `(t_min, t_hi[i])`, in one loop over
/// the lanes that a compiler runs several to an instruction (eight under AVX2): the lanes hit
/// (bit `i`; lanes past `p.len` never), their `t` and hit points (`[axis][i]`), by exactly
/// `intersect_quad`'s operations lane by lane (glam's dot and cross written out in its order).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lanes of several arrays in step
fn quad_all(q: &Quad, p: &RayPacket, t_hi: &[f32; PACKET], t: &mut [f32; PACKET], pt: &mut [[f32; PACKET]; 3]) -> Mask {
    let (n, c, e1, e2) = (q.n_scaled, q.corner, q.edge1, q.edge2);
    // The plane first: where no lane meets it within its interval (shadow rays leaving the
    // quad itself), nothing more is computed.
    let (mut hit, lanes) = plane_lanes(n, c, p, t_hi, t);
    // An OR over all lanes (those past `lanes` are false; those past `p.len` do not count
    // in the result, so testing them changes nothing), which vectorises where `contains`
    // stepped lane by lane.
    if !hit.iter().fold(false, |a, &h| a | h) {
        return 0;
    }
    for j in 0..lanes {
        let o = [p.org[0][j], p.org[1][j], p.org[2][j]];
        let d = [p.dir[0][j], p.dir[1][j], p.dir[2][j]];
        let tj = t[j];
        let x = [o[0] + d[0] * tj, o[1] + d[1] * tj, o[2] + d[2] * tj];
        let w = [x[0] - c.x, x[1] - c.y, x[2] - c.z];
        // s = (w × e2)·n, u = (e1 × w)·n
        let wxe = [w[1] * e2.z - e2.y * w[2], w[2] * e2.x - e2.z * w[0], w[0] * e2.y - e2.x * w[1]];
        let exw = [e1.y * w[2] - w[1] * e1.z, e1.z * w[0] - w[2] * e1.x, e1.x * w[1] - w[0] * e1.y];
        let s = (wxe[0] * n.x + wxe[1] * n.y) + wxe[2] * n.z;
        let u = (exw[0] * n.x + exw[1] * n.y) + exw[2] * n.z;
        hit[j] = hit[j] && (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&u);
        for a in 0..3 {
            pt[a][j] = x[a];
        }
    }
    lane_mask(&hit, p.len)
}

/// `dst[j] := src[j]` for the lanes `j` of `m`, all lanes at once.
#[inline(always)]
fn select_lanes(dst: &mut [f32; PACKET], src: &[f32; PACKET], m: Mask) {
    for j in 0..PACKET {
        dst[j] = if m >> j & 1 != 0 { src[j] } else { dst[j] };
    }
}

/// The shading normals `hits.ns` of the lanes in `lanes` (interpolated, not yet unit)
/// normalised and turned to the side of `hits.ng` exactly as [`World::triangle_hit`] does
/// (`normalize_or_zero`, `ng` where that is zero, negated where it faces away from `ng`), all
/// lanes at once; the other lanes keep theirs.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lanes of several arrays in step
fn turn_normals(hits: &mut HitLanes, lanes: Mask) {
    for j in 0..PACKET {
        let (x, y, z) = (hits.ns[0][j], hits.ns[1][j], hits.ns[2][j]);
        let (gx, gy, gz) = (hits.ng[0][j], hits.ng[1][j], hits.ng[2][j]);
        // glam's `length_recip` and `normalize_or_zero`, written out in its order.
        let rcp = 1.0 / ((x * x + y * y) + z * z).sqrt();
        let unit = rcp.is_finite() && rcp > 0.0;
        let (a, b, c) = if unit { (x * rcp, y * rcp, z * rcp) } else { (0.0, 0.0, 0.0) };
        let zero = a == 0.0 && b == 0.0 && c == 0.0;
        let back = (a * gx + b * gy) + c * gz < 0.0;
        let n = if zero {
            (gx, gy, gz)
        } else if back {
            (-a, -b, -c)
        } else {
            (a, b, c)
        };
        let take = lanes >> j & 1 != 0;
        hits.ns[0][j] = if take { n.0 } else { x };
        hits.ns[1][j] = if take { n.1 } else { y };
        hits.ns[2][j] = if take { n.2 } else { z };
    }
}

/// The lanes of `p` whose ray meets the plane `pl` with `t_min < t < t_hi` (bit `i`; lanes past
/// `p.len` never), and their `t`, by exactly `closest_plane`'s and `plane_blocks`' operations
/// lane by lane ([`plane_lanes`]).
#[inline(always)]
fn plane_all(pl: &Plane, p: &RayPacket, t_hi: &[f32; PACKET], t: &mut [f32; PACKET]) -> Mask {
    lane_mask(&plane_lanes(pl.normal, pl.point, p, t_hi, t).0, p.len)
}

/// The plane through `c` with normal `n` (any length) against every lane of `p`: each lane's
/// `t = ((c − o)·n) / (d·n)` (glam's dot written out in its order) and whether
/// `t_min < t < t_hi` with `d·n ≠ 0` (where it is zero the quotient is computed but the lane is
/// not taken, as the scalar tests take no quotient). Whole groups of eight lanes up to the
/// packet's length are computed (the second value); later ones are false.
#[inline(always)]
fn plane_lanes(
    n: Vec3,
    c: Vec3,
    p: &RayPacket,
    t_hi: &[f32; PACKET],
    t: &mut [f32; PACKET],
) -> ([bool; PACKET], usize) {
    let mut hit = [false; PACKET];
    let lanes = p.len.div_ceil(8).min(PACKET / 8) * 8;
    for j in 0..lanes {
        let d = [p.dir[0][j], p.dir[1][j], p.dir[2][j]];
        let denom = (d[0] * n.x + d[1] * n.y) + d[2] * n.z;
        let to_c = [c.x - p.org[0][j], c.y - p.org[1][j], c.z - p.org[2][j]];
        t[j] = ((to_c[0] * n.x + to_c[1] * n.y) + to_c[2] * n.z) / denom;
        hit[j] = denom != 0.0 && t[j] > p.t_min[j] && t[j] < t_hi[j];
    }
    (hit, lanes)
}

/// Bit `j` for each true `hit[j]` below `len`.
#[inline(always)]
fn lane_mask(hit: &[bool; PACKET], len: usize) -> Mask {
    let mut m: Mask = 0;
    for (j, &h) in hit.iter().enumerate() {
        m |= Mask::from(h) << j;
    }
    m & if len == 0 { 0 } else { Mask::MAX >> (PACKET - len) }
}

impl Plane {
    /// The surface record of a hit at `t`, point `p`.
    #[inline(always)]
    fn hit(&self, t: f32, p: Vec3) -> Hit {
        Hit { t, p, ng: self.normal, ns: self.normal, material: self.material, light: NO_LIGHT }
    }
}

impl Quad {
    /// The surface record of a hit at `t`, point `p`.
    #[inline(always)]
    fn hit(&self, t: f32, p: Vec3) -> Hit {
        Hit { t, p, ng: self.normal, ns: self.normal, material: self.material, light: self.light }
    }
}

#[inline(always)]
fn intersect_quad(q: &Quad, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> Option<(f32, Vec3)> {
    let n = q.n_scaled;
    let denom = d.dot(n);
    if denom == 0.0 {
        return None;
    }
    let t = (q.corner - o).dot(n) / denom;
    if !(t > t_min && t < t_max) {
        return None;
    }
    let p = o + d * t;
    let w = p - q.corner;
    let s = w.cross(q.edge2).dot(n);
    let u = q.edge1.cross(w).dot(n);
    if (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&u) {
        Some((t, p))
    } else {
        None
    }
}
