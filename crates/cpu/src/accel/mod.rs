//! Ray/triangle acceleration for the CPU renderer.
//!
//! A binned-SAH BVH collapsed to 8-wide nodes ([`Bvh`]) over a triangle soup, traversed with a
//! watertight ray/triangle test (Woop, Benthin & Wald 2013) and conservative
//! (padded) box tests, so that rays aimed at shared edges and vertices of a
//! closed mesh never slip through. Everything is `f32`; a double-precision
//! fallback inside the triangle test only runs in the rare exact-edge,
//! overflow or underflow cases.

mod bvh;
mod triangle;
mod wide;

pub use bvh::{Bvh, Isa, PACKET};

use glam::Vec3;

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
