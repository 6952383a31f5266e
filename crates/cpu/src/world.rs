//! The scene's geometry prepared for ray casting: one BVH over every mesh triangle, plus the
//! analytic shapes (spheres, quads, planes) tested exactly.

use glam::Vec3;
use illum_core::scene::{Scene, Shape};

use crate::accel::{Bvh, Ray};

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
}

#[derive(Debug, Clone, Copy)]
struct Sphere {
    center: Vec3,
    radius: f32,
    material: u32,
    /// +1 outward normal, −1 when flipped.
    sign: f32,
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
}

#[derive(Debug, Clone, Copy)]
struct Plane {
    point: Vec3,
    normal: Vec3,
    material: u32,
}

/// Per-triangle data the shading needs, in BVH input order.
#[derive(Debug, Clone, Copy)]
struct TriShading {
    /// Vertex normals (ZERO when flat).
    n: [Vec3; 3],
    material: u32,
    /// ±1: flips the winding normal.
    sign: f32,
}

pub struct World {
    pub bvh: Bvh,
    tris: Vec<[Vec3; 3]>,
    tri_shading: Vec<TriShading>,
    spheres: Vec<Sphere>,
    quads: Vec<Quad>,
    planes: Vec<Plane>,
    /// A length that sizes the scene (bounds radius and camera distance): ray offsets scale with it.
    pub scale: f32,
}

/// Relative size of ray-origin offsets: f32 positions carry ~1e-7 relative error, and a few
/// operations compound it; 1e-5 of the coordinate magnitude stays clear of self-hits while
/// being invisible at any scene scale (the test of scaled scenes checks both).
const OFFSET_REL: f32 = 1e-5;

impl World {
    pub fn new(scene: &Scene) -> World {
        let mut tris = Vec::new();
        let mut tri_shading = Vec::new();
        let (mut spheres, mut quads, mut planes) = (Vec::new(), Vec::new(), Vec::new());
        for o in &scene.objects {
            let sign = if o.flip { -1.0 } else { 1.0 };
            match &o.shape {
                Shape::Sphere { center, radius } => spheres.push(Sphere { center: *center, radius: *radius, material: o.material, sign }),
                Shape::Quad { corner, edge1, edge2 } => {
                    let n = edge1.cross(*edge2);
                    quads.push(Quad {
                        corner: *corner,
                        edge1: *edge1,
                        edge2: *edge2,
                        n_scaled: n / n.length_squared(),
                        normal: n.normalize() * sign,
                        material: o.material,
                    })
                }
                Shape::Plane { point, normal } => planes.push(Plane { point: *point, normal: *normal * sign, material: o.material }),
                Shape::Mesh(m) => {
                    for (i, t) in m.triangles.iter().enumerate() {
                        tris.push(m.triangle(i));
                        let n = if m.normals.is_empty() { [Vec3::ZERO; 3] } else { t.map(|k| m.normals[k as usize]) };
                        tri_shading.push(TriShading { n, material: m.materials[i], sign });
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
        World { bvh, tris, tri_shading, spheres, quads, planes, scale }
    }

    /// A ray origin moved off the surface at `p` (normal `ng`) to the side `dir` leaves to.
    pub fn offset(&self, p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
        let e = OFFSET_REL * (p.abs().max_element() + 1e-2 * self.scale);
        if ng.dot(dir) >= 0.0 {
            p + ng * e
        } else {
            p - ng * e
        }
    }

    /// Closest intersection with t in (t_min, t_max); `dir` must be unit length.
    pub fn intersect(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Option<Hit> {
        let mut best_t = t_max;
        let mut hit: Option<Hit> = None;
        for s in &self.spheres {
            if let Some(t) = intersect_sphere(s.center, s.radius, origin, dir, t_min, best_t) {
                best_t = t;
                let p = origin + dir * t;
                let n = ((p - s.center) / s.radius).normalize() * s.sign;
                hit = Some(Hit { t, p, ng: n, ns: n, material: s.material });
            }
        }
        for q in &self.quads {
            if let Some((t, p)) = intersect_quad(q, origin, dir, t_min, best_t) {
                best_t = t;
                hit = Some(Hit { t, p, ng: q.normal, ns: q.normal, material: q.material });
            }
        }
        for pl in &self.planes {
            let denom = dir.dot(pl.normal);
            if denom != 0.0 {
                let t = (pl.point - origin).dot(pl.normal) / denom;
                if t > t_min && t < best_t {
                    best_t = t;
                    let p = origin + dir * t;
                    hit = Some(Hit { t, p, ng: pl.normal, ns: pl.normal, material: pl.material });
                }
            }
        }
        // The analytic shapes go first: a hit there (a floor, say) shortens the BVH's interval.
        let ray = Ray { origin, dir };
        if let Some(h) = self.bvh.intersect(&ray, t_min, best_t) {
            let v = &self.tris[h.prim as usize];
            let s = &self.tri_shading[h.prim as usize];
            let ng = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero() * s.sign;
            let w = 1.0 - h.u - h.v;
            let ns = (s.n[0] * w + s.n[1] * h.u + s.n[2] * h.v).normalize_or_zero();
            let ns = if ns == Vec3::ZERO { ng } else if ns.dot(ng) < 0.0 { -ns } else { ns };
            let p = v[0] * w + v[1] * h.u + v[2] * h.v;
            hit = Some(Hit { t: h.t, p, ng, ns, material: s.material });
        }
        hit
    }

    /// Whether anything lies on the ray with t in (t_min, t_max); `dir` must be unit length.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
        for s in &self.spheres {
            if intersect_sphere(s.center, s.radius, origin, dir, t_min, t_max).is_some() {
                return true;
            }
        }
        for q in &self.quads {
            if intersect_quad(q, origin, dir, t_min, t_max).is_some() {
                return true;
            }
        }
        for pl in &self.planes {
            let denom = dir.dot(pl.normal);
            if denom != 0.0 {
                let t = (pl.point - origin).dot(pl.normal) / denom;
                if t > t_min && t < t_max {
                    return true;
                }
            }
        }
        self.bvh.occluded(&Ray { origin, dir }, t_min, t_max)
    }
}

/// Ray–sphere roots in a form that keeps precision far from the sphere (Haines et al.,
/// "Precision Improvements for Ray/Sphere Intersection", Ray Tracing Gems 2019): the
/// discriminant is computed from the perpendicular offset, not as b² − c.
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
