//! Ray/triangle acceleration for the CPU renderer.
//!
//! A binned-SAH BVH collapsed to 8-wide nodes ([`Bvh`]) over a triangle soup, traversed with a
//! watertight ray/triangle test (Woop, Benthin & Wald 2013) and conservative
//! (padded) box tests, so that rays aimed at shared edges and vertices of a
//! closed mesh never slip through. Everything is `f32`; a double-precision
//! fallback inside the triangle test only runs in the rare exact-edge,
//! overflow or underflow cases.

mod bvh;
pub mod pages;
mod presplit;
mod triangle;
mod wide;

pub use bvh::{Bvh, Isa, Mask, RecordHint, PACKET};

use glam::Vec3;

/// Up to [`PACKET`] rays struct-of-arrays (lane `i`: ray `i`), as the packet traversals
/// read them; lanes from `len` on are empty intervals.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct RayPacket {
    /// `org[axis][i]`, `dir[axis][i]`.
    pub org: [[f32; PACKET]; 3],
    pub dir: [[f32; PACKET]; 3],
    pub t_min: [f32; PACKET],
    pub t_max: [f32; PACKET],
    pub len: usize,
}

impl Default for RayPacket {
    fn default() -> Self {
        RayPacket {
            org: [[0.0; PACKET]; 3],
            dir: [[0.0; PACKET]; 3],
            t_min: [0.0; PACKET],
            t_max: [0.0; PACKET],
            len: 0,
        }
    }
}

impl RayPacket {
    /// Lane `i`: the ray `origin + t·dir`, `t_min < t < t_max`. Lanes are counted by `len`,
    /// which the caller sets (kept apart so that filling a packet is a run of stores).
    #[inline(always)]
    pub fn set(&mut self, i: usize, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) {
        for a in 0..3 {
            (self.org[a][i], self.dir[a][i]) = (origin[a], dir[a]);
        }
        (self.t_min[i], self.t_max[i]) = (t_min, t_max);
    }

    #[inline(always)]
    pub fn origin(&self, i: usize) -> Vec3 {
        Vec3::new(self.org[0][i], self.org[1][i], self.org[2][i])
    }

    #[inline(always)]
    pub fn dir(&self, i: usize) -> Vec3 {
        Vec3::new(self.dir[0][i], self.dir[1][i], self.dir[2][i])
    }

    /// The packet of `rays` with their intervals.
    pub fn from_rays(rays: &[Ray], t_min: &[f32], t_max: &[f32]) -> RayPacket {
        assert!(rays.len() <= PACKET && t_min.len() == rays.len() && t_max.len() == rays.len(), "RayPacket::from_rays");
        let mut p = RayPacket::default();
        for (i, ((r, &lo), &hi)) in rays.iter().zip(t_min).zip(t_max).enumerate() {
            p.set(i, r.origin, r.dir, lo, hi);
        }
        p.len = rays.len();
        p
    }
}

/// A ray `origin + t * dir`. `dir` need not be normalised; `t` is measured in
/// units of `dir`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
}

impl Ray {
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Self { origin, dir }
    }
}

/// Closest-hit record.
///
/// `prim` indexes the triangle slice given to [`Bvh::build`]. Barycentrics
/// follow `p = (1 - u - v) * v0 + u * v1 + v * v2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriHit {
    pub t: f32,
    pub prim: u32,
    pub u: f32,
    pub v: f32,
}

/// The closest hits of a packet's rays in lanes ([`Bvh::intersect_lanes_hinted`]): where bit
/// `i` of `found` is set, lane `i` of the arrays holds the fields of ray `i`'s [`TriHit`].
#[derive(Clone, Copy, Debug)]
pub struct TriLanes {
    pub found: Mask,
    pub t: [f32; PACKET],
    pub prim: [u32; PACKET],
    pub u: [f32; PACKET],
    pub v: [f32; PACKET],
}

impl Default for TriLanes {
    fn default() -> Self {
        TriLanes { found: 0, t: [0.0; PACKET], prim: [0; PACKET], u: [0.0; PACKET], v: [0.0; PACKET] }
    }
}
