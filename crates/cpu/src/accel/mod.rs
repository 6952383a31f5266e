//! TEMPORARY brute-force stand-in with the BVH's API, replaced by the real BVH.
use glam::Vec3;
pub struct Ray { pub origin: Vec3, pub dir: Vec3 }
#[derive(Debug, Clone, Copy)]
pub struct TriHit { pub t: f32, pub prim: u32, pub u: f32, pub v: f32 }
pub struct Bvh { tris: Vec<[Vec3; 3]> }
impl Bvh {
    pub fn build(tris: &[[Vec3; 3]]) -> Bvh { Bvh { tris: tris.to_vec() } }
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<TriHit> {
        let mut best: Option<TriHit> = None;
        let mut tmax = t_max;
        for (i, t) in self.tris.iter().enumerate() {
            let e1 = t[1] - t[0]; let e2 = t[2] - t[0];
            let p = ray.dir.cross(e2); let det = e1.dot(p);
            if det.abs() < 1e-20 { continue; }
            let inv = 1.0 / det; let s = ray.origin - t[0];
            let u = s.dot(p) * inv; if !(0.0..=1.0).contains(&u) { continue; }
            let q = s.cross(e1); let v = ray.dir.dot(q) * inv; if v < 0.0 || u + v > 1.0 { continue; }
            let tt = e2.dot(q) * inv;
            if tt > t_min && tt < tmax { tmax = tt; best = Some(TriHit { t: tt, prim: i as u32, u, v }); }
        }
        best
    }
    pub fn occluded(&self, ray: &Ray, t_min: f32, t_max: f32) -> bool { self.intersect(ray, t_min, t_max).is_some() }
    pub fn triangle_count(&self) -> usize { self.tris.len() }
}
