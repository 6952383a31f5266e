//! The traversal layout of the BVH: 8-wide nodes and 4-wide triangle blocks, and their SIMD
//! tests.
//!
//! A [`Node8`] holds the boxes of up to eight children struct-of-arrays (`b[axis][lo/hi]`
//! is eight `f32`, one per child), so one slab test covers all children: on CPUs with AVX2
//! as one 8-lane operation per plane, elsewhere as two 4-lane halves (SSE2 on x86-64, scalar
//! on other targets). Both use only IEEE subtract, multiply, compare, min and max, never a
//! fused multiply-add, and no NaN reaches a min or max, so every ISA computes bit-identical
//! masks and distances: traversal order, and with it the result, never depends on the CPU.
//!
//! A [`Tri4`] holds four triangles' vertices struct-of-arrays, verbatim (see
//! [`super::triangle`] for why vertices and not edges). [`Tri4::candidates`] runs the
//! watertight test on all four at once, with exactly the scalar test's operations in the same
//! order, so a lane's `t, u, v` equal what [`super::triangle::intersect`] returns for it; the
//! lanes that need the scalar test's `f64` fallback (an edge function exactly 0, or an
//! overflow) are handed back to be run through the scalar test itself.

use glam::{BVec4A, Vec3A, Vec4};

use super::triangle::{RaySpace, TriVerts};

/// Children per node.
pub(crate) const WIDTH: usize = 8;

/// Eight child boxes and what each child is. Empty slots have the empty box (`+inf` min,
/// `-inf` max), which no ray hits, and `count == 0, child == 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Node8 {
    /// `b[axis][0]`: min planes of the children, `b[axis][1]`: max planes.
    pub b: [[[f32; WIDTH]; 2]; 3],
    /// Interior child (`count == 0`): index of its node. Leaf: index of its first [`Tri4`].
    pub child: [u32; WIDTH],
    /// 0 for an interior child; a leaf's triangle count (its blocks are full but the last).
    pub count: [u32; WIDTH],
}

const _: () = assert!(std::mem::size_of::<Node8>() == 256);

impl Node8 {
    pub const EMPTY: Node8 =
        Node8 { b: [[[f32::INFINITY; WIDTH], [f32::NEG_INFINITY; WIDTH]]; 3], child: [0; WIDTH], count: [0; WIDTH] };

    /// Child `k`'s box as `(min, max)`.
    pub fn child_box(&self, k: usize) -> ([f32; 3], [f32; 3]) {
        (std::array::from_fn(|a| self.b[a][0][k]), std::array::from_fn(|a| self.b[a][1][k]))
    }

    pub fn set_child(&mut self, k: usize, min: [f32; 3], max: [f32; 3], child: u32, count: u32) {
        for a in 0..3 {
            self.b[a][0][k] = min[a];
            self.b[a][1][k] = max[a];
        }
        self.child[k] = child;
        self.count[k] = count;
    }
}

/// Four triangles struct-of-arrays; lanes past a leaf's count repeat a real triangle of the
/// leaf (never reported: the leaf's count masks them) so that they compute nothing unusual.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub(crate) struct Tri4 {
    /// `v[vertex][axis]`, one lane per triangle.
    pub v: [[Vec4; 3]; 3],
    /// Input index of each lane's triangle.
    pub prim: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<Tri4>() == 160);

/// Per-ray constants of the padded slab test, splatted for the SIMD lanes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TravRay {
    /// Per axis: the origin moved so that near planes come `pad` closer to the ray and far
    /// planes go `pad` further away, i.e. every box is grown by `pad`.
    pub org_near: [f32; 3],
    pub org_far: [f32; 3],
    /// `1/d` per axis (`±inf` for a `±0` component).
    pub inv: [f32; 3],
    /// Per axis, which of `b[axis]` holds the near planes: 1 (max) for a negative direction.
    pub near: [usize; 3],
    /// Some `1/d` is infinite, so `0 * inf = NaN` can occur in the slab test.
    #[cfg_attr(not(test), allow(dead_code))] // the packet set-up forms it lane by lane
    pub needs_nan_guard: bool,
    /// Sign bits of `d` (bit i: axis i), i.e. `near` as a mask.
    #[cfg_attr(not(test), allow(dead_code))] // the packet set-up forms it lane by lane
    pub signs: u32,
}

impl TravRay {
    #[cfg(test)]
    pub fn with_pad(o: [f32; 3], d: [f32; 3], pad: f32) -> Self {
        let d = Vec3A::from_array(d);
        Self::with_inv(Vec3A::from_array(o), d, Vec3A::ONE / d, pad)
    }

    /// [`TravRay::with_pad`] given `inv = 1 / d`.
    #[inline(always)]
    pub fn with_inv(o: Vec3A, d: Vec3A, inv: Vec3A, pad: f32) -> Self {
        let s = Vec3A::splat(pad).copysign(d);
        let neg = d.is_negative_bitmask();
        TravRay {
            org_near: (o + s).to_array(),
            org_far: (o - s).to_array(),
            inv: inv.to_array(),
            near: [neg as usize & 1, (neg as usize >> 1) & 1, (neg as usize >> 2) & 1],
            needs_nan_guard: !inv.is_finite(),
            signs: neg,
        }
    }

    /// Slab test of all eight children against `[t_min, t_max]`, four lanes at a time.
    /// Returns the hit mask (bit k: child k) and the entry distances.
    #[inline(always)]
    pub fn test8<const GUARD: bool>(&self, n: &Node8, t_min: f32, t_max: f32) -> (u32, [f32; WIDTH]) {
        let mut mask = 0;
        let mut t_near = [0.0f32; WIDTH];
        for half in 0..2 {
            let r = half * 4..half * 4 + 4;
            let mut tn = Vec4::splat(t_min);
            let mut tf = Vec4::splat(t_max);
            for a in 0..3 {
                let near = Vec4::from_slice(&n.b[a][self.near[a] & 1][r.clone()]);
                let far = Vec4::from_slice(&n.b[a][(self.near[a] & 1) ^ 1][r.clone()]);
                let inv = Vec4::splat(self.inv[a]);
                let mut t0 = (near - Vec4::splat(self.org_near[a])) * inv;
                let mut t1 = (far - Vec4::splat(self.org_far[a])) * inv;
                if GUARD {
                    // 0 * inf = NaN: the ray is parallel to this axis with its origin exactly
                    // on a (padded) plane. Counting the boundary as inside (conservative)
                    // means this axis must not constrain the interval. Done explicitly
                    // because SIMD min/max NaN rules differ by ISA.
                    t0 = Vec4::select(t0.cmpeq(t0), t0, Vec4::NEG_INFINITY);
                    t1 = Vec4::select(t1.cmpeq(t1), t1, Vec4::INFINITY);
                }
                tn = max4(tn, t0);
                tf = min4(tf, t1);
            }
            mask |= (tn.cmple(tf).bitmask()) << (half * 4);
            t_near[r].copy_from_slice(&tn.to_array());
        }
        (mask, t_near)
    }

    /// [`TravRay::test8`] as one 8-lane AVX2 operation per plane; bit-identical to it.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn test8_avx2<const GUARD: bool>(&self, n: &Node8, t_min: f32, t_max: f32) -> (u32, [f32; WIDTH]) {
        use std::arch::x86_64::*;
        let mut tn = _mm256_set1_ps(t_min);
        let mut tf = _mm256_set1_ps(t_max);
        for a in 0..3 {
            // SAFETY: `Node8` is 64-byte aligned and each `[f32; 8]` starts at a multiple of
            // 32 bytes in it, as the aligned load requires.
            let near = unsafe { _mm256_load_ps(n.b[a][self.near[a]].as_ptr()) };
            let far = unsafe { _mm256_load_ps(n.b[a][1 - self.near[a]].as_ptr()) };
            let inv = _mm256_set1_ps(self.inv[a]);
            let mut t0 = _mm256_mul_ps(_mm256_sub_ps(near, _mm256_set1_ps(self.org_near[a])), inv);
            let mut t1 = _mm256_mul_ps(_mm256_sub_ps(far, _mm256_set1_ps(self.org_far[a])), inv);
            if GUARD {
                let ord0 = _mm256_cmp_ps::<_CMP_EQ_OQ>(t0, t0);
                let ord1 = _mm256_cmp_ps::<_CMP_EQ_OQ>(t1, t1);
                t0 = _mm256_blendv_ps(_mm256_set1_ps(f32::NEG_INFINITY), t0, ord0);
                t1 = _mm256_blendv_ps(_mm256_set1_ps(f32::INFINITY), t1, ord1);
            }
            // Same argument order as `max4`/`min4` (irrelevant without NaN, kept anyway).
            tn = _mm256_max_ps(t0, tn);
            tf = _mm256_min_ps(t1, tf);
        }
        let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u32;
        let mut t_near = [0.0f32; WIDTH];
        // SAFETY: `t_near` holds eight f32; the unaligned store has no alignment need.
        unsafe { _mm256_storeu_ps(t_near.as_mut_ptr(), tn) };
        (mask, t_near)
    }
}

/// A bundle of rays from different origins whose direction components share their signs
/// (and that need no NaN guard), bounded by interval arithmetic over both the shifted origins
/// and `1/d`: per axis the rays' `org_near` lie in `[near_lo, near_hi]`, their `org_far` in
/// `[far_lo, far_hi]` and their `1/d` in `[inv_lo, inv_hi]` (one sign). [`IaBundle::test8`]
/// is conservative for every ray of the bundle *as computed*: a ray's near distance is the
/// rounded `(plane - org_near) * inv`, rounding is monotonic in each operand, and the exact
/// product over a box of operands takes its extremes at the corners, so the least of the
/// four rounded corner products bounds it from below (the greatest bounds far distances from
/// above); a child any ray of the bundle hits (by [`TravRay::test8`]) is hit by the bundle.
/// Shadow rays of a pixel block towards one light are such a bundle, and so are camera rays
/// of a block (one origin: its intervals are points).
#[derive(Clone, Copy, Debug)]
pub(crate) struct IaBundle {
    pub near_lo: [f32; 3],
    pub near_hi: [f32; 3],
    pub far_lo: [f32; 3],
    pub far_hi: [f32; 3],
    pub inv_lo: [f32; 3],
    pub inv_hi: [f32; 3],
    pub near: [usize; 3],
    /// Every ray has the same shifted origins (`near_lo == near_hi`, `far_lo == far_hi`): a
    /// camera packet.
    pub same_org: bool,
}

impl IaBundle {
    /// The bundle of the given bounds of its rays' shifted origins and inverse directions,
    /// whose near planes are `near`.
    #[inline(always)]
    pub fn new(bounds: [[f32; 3]; 6], near: [usize; 3]) -> IaBundle {
        let [near_lo, near_hi, far_lo, far_hi, inv_lo, inv_hi] = bounds;
        let same_org = near_lo == near_hi && far_lo == far_hi;
        IaBundle { near_lo, near_hi, far_lo, far_hi, inv_lo, inv_hi, near, same_org }
    }

    /// Conservative slab test of all eight children for the bundle against `[t_min, t_max]`
    /// (the least `t_min` and greatest `t_max` of its rays): the hit mask, and where `NEAR`
    /// the entry distances (a lower bound of every ray's; zeros otherwise).
    #[inline(always)]
    pub fn test8<const NEAR: bool>(&self, n: &Node8, t_min: f32, t_max: f32) -> (u32, [f32; WIDTH]) {
        let mut mask = 0;
        let mut t_near = [0.0f32; WIDTH];
        for half in 0..2 {
            let r = half * 4..half * 4 + 4;
            let mut tn = Vec4::splat(t_min);
            let mut tf = Vec4::splat(t_max);
            for a in 0..3 {
                let near = Vec4::from_slice(&n.b[a][self.near[a] & 1][r.clone()]);
                let far = Vec4::from_slice(&n.b[a][(self.near[a] & 1) ^ 1][r.clone()]);
                let (lo, hi) = (Vec4::splat(self.inv_lo[a]), Vec4::splat(self.inv_hi[a]));
                let (x0, x1) = (near - Vec4::splat(self.near_hi[a]), near - Vec4::splat(self.near_lo[a]));
                let (y0, y1) = (far - Vec4::splat(self.far_hi[a]), far - Vec4::splat(self.far_lo[a]));
                tn = max4(tn, min4(min4(x0 * lo, x0 * hi), min4(x1 * lo, x1 * hi)));
                tf = min4(tf, max4(max4(y0 * lo, y0 * hi), max4(y1 * lo, y1 * hi)));
            }
            mask |= (tn.cmple(tf).bitmask()) << (half * 4);
            if NEAR {
                t_near[r].copy_from_slice(&tn.to_array());
            }
        }
        (mask, t_near)
    }

    /// [`IaBundle::test8`] as 8-lane AVX2 operations; the same mask.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn test8_avx2<const NEAR: bool>(&self, n: &Node8, t_min: f32, t_max: f32) -> (u32, [f32; WIDTH]) {
        use std::arch::x86_64::*;
        let mut tn = _mm256_set1_ps(t_min);
        let mut tf = _mm256_set1_ps(t_max);
        for a in 0..3 {
            // SAFETY: as in `TravRay::test8_avx2`.
            let near = unsafe { _mm256_load_ps(n.b[a][self.near[a]].as_ptr()) };
            let far = unsafe { _mm256_load_ps(n.b[a][1 - self.near[a]].as_ptr()) };
            let (lo, hi) = (_mm256_set1_ps(self.inv_lo[a]), _mm256_set1_ps(self.inv_hi[a]));
            let x0 = _mm256_sub_ps(near, _mm256_set1_ps(self.near_hi[a]));
            let x1 = _mm256_sub_ps(near, _mm256_set1_ps(self.near_lo[a]));
            let y0 = _mm256_sub_ps(far, _mm256_set1_ps(self.far_hi[a]));
            let y1 = _mm256_sub_ps(far, _mm256_set1_ps(self.far_lo[a]));
            let t0 = _mm256_min_ps(
                _mm256_min_ps(_mm256_mul_ps(x0, lo), _mm256_mul_ps(x0, hi)),
                _mm256_min_ps(_mm256_mul_ps(x1, lo), _mm256_mul_ps(x1, hi)),
            );
            let t1 = _mm256_max_ps(
                _mm256_max_ps(_mm256_mul_ps(y0, lo), _mm256_mul_ps(y0, hi)),
                _mm256_max_ps(_mm256_mul_ps(y1, lo), _mm256_mul_ps(y1, hi)),
            );
            tn = _mm256_max_ps(t0, tn);
            tf = _mm256_min_ps(t1, tf);
        }
        let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u32;
        let mut t_near = [0.0f32; WIDTH];
        if NEAR {
            // SAFETY: `t_near` holds eight f32; the unaligned store has no alignment need.
            unsafe { _mm256_storeu_ps(t_near.as_mut_ptr(), tn) };
        }
        (mask, t_near)
    }
}

/// All bits set in every lane.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn all_ones() -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    _mm256_castsi256_ps(_mm256_set1_epi32(-1))
}

/// `max(acc, t)` lane-wise with SSE `maxps` semantics (`t > acc ? t : acc`) on every target,
/// so that the portable build agrees with the x86 ones bit for bit.
#[inline(always)]
fn max4(acc: Vec4, t: Vec4) -> Vec4 {
    Vec4::select(t.cmpgt(acc), t, acc)
}

#[inline(always)]
fn min4(acc: Vec4, t: Vec4) -> Vec4 {
    Vec4::select(t.cmplt(acc), t, acc)
}

/// The outcome of the 4-wide triangle test on a block: lanes hit in `(t_min, t_hi]` by the
/// `f32` path with their `t, u, v`, and lanes that need the full scalar test.
pub(crate) struct Candidates {
    pub fast: u32,
    pub slow: u32,
    /// Per lane (four, or eight for [`Tri4::candidates8_avx2`]).
    pub t: [f32; 8],
    pub u: [f32; 8],
    pub v: [f32; 8],
}

impl Candidates {
    const NONE: Candidates = Candidates { fast: 0, slow: 0, t: [0.0; 8], u: [0.0; 8], v: [0.0; 8] };
}

impl Tri4 {
    /// Lane `l`'s vertices along the axes `k` (the watertight test's sheared-space order).
    #[inline(always)]
    pub fn sheared(&self, l: usize, k: [usize; 3]) -> [[f32; 3]; 3] {
        let vert = |j: usize| [self.v[j][k[0]][l], self.v[j][k[1]][l], self.v[j][k[2]][l]];
        [vert(0), vert(1), vert(2)]
    }

    pub fn lane(&self, k: usize) -> TriVerts {
        std::array::from_fn(|j| std::array::from_fn(|a| self.v[j][a].to_array()[k]))
    }

    /// The watertight test ([`super::triangle::intersect`]) on all four lanes, lanes
    /// outside `valid` ignored.
    #[inline(always)]
    pub fn candidates(&self, rs: &RaySpace, valid: u32, t_min: f32, t_hi: f32) -> Candidates {
        let (kx, ky, kz) = (rs.kx as usize, rs.ky as usize, rs.kz as usize);
        let v: [[Vec4; 3]; 3] = std::array::from_fn(|j| [self.v[j][kx], self.v[j][ky], self.v[j][kz]]);
        let o = [Vec4::splat(rs.o[0]), Vec4::splat(rs.o[1]), Vec4::splat(rs.o[2])];
        let s = [Vec4::splat(rs.sx), Vec4::splat(rs.sy), Vec4::splat(rs.sz)];
        let Some(h) = watertight4(&v, o, s, Vec4::splat(t_min), Vec4::splat(t_hi), valid) else {
            return Candidates::NONE;
        };
        let wide = |x: Vec4| {
            let a = x.to_array();
            [a[0], a[1], a[2], a[3], 0.0, 0.0, 0.0, 0.0]
        };
        Candidates { fast: h.fast, slow: h.slow, t: wide(h.t), u: wide(h.u), v: wide(h.v) }
    }

    /// [`Tri4::candidates`] of this block (lanes 0–3) and `next` (lanes 4–7) in one 8-lane
    /// AVX2 pass, with exactly its operations lane by lane (the same `t, u, v` and masks);
    /// `valid` has a bit per lane of the two.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn candidates8_avx2(&self, next: &Tri4, rs: &RaySpace, valid: u32, t_min: f32, t_hi: f32) -> Candidates {
        use std::arch::x86_64::*;
        let k = [rs.kx as usize, rs.ky as usize, rs.kz as usize];
        let both = |j: usize, a: usize| {
            let lo = _mm_loadu_ps(self.v[j][a].as_ref().as_ptr());
            let hi = _mm_loadu_ps(next.v[j][a].as_ref().as_ptr());
            _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo), hi)
        };
        // Written out element by element, not with array `map`: LLVM does not always inline
        // `map` into a `target_feature` function, and a call per triangle test costs 5-10 %.
        let row = |j: usize| [both(j, k[0]), both(j, k[1]), both(j, k[2])];
        let v: [[__m256; 3]; 3] = [row(0), row(1), row(2)];
        let o = [_mm256_set1_ps(rs.o[0]), _mm256_set1_ps(rs.o[1]), _mm256_set1_ps(rs.o[2])];
        let s = [_mm256_set1_ps(rs.sx), _mm256_set1_ps(rs.sy), _mm256_set1_ps(rs.sz)];
        let (lo, hi) = (_mm256_set1_ps(t_min), _mm256_set1_ps(t_hi));
        // SAFETY: the CPU supports AVX2 (this function's contract).
        let Some(h) = (unsafe { watertight8_avx2(&v, o, s, lo, hi, valid) }) else {
            return Candidates::NONE;
        };
        let mut c = Candidates {
            fast: _mm256_movemask_ps(h.fast) as u32 & valid,
            slow: h.slow,
            t: [0.0; 8],
            u: [0.0; 8],
            v: [0.0; 8],
        };
        // SAFETY: each array holds eight f32; unaligned stores.
        unsafe {
            _mm256_storeu_ps(c.t.as_mut_ptr(), h.t);
            _mm256_storeu_ps(c.u.as_mut_ptr(), h.u);
            _mm256_storeu_ps(c.v.as_mut_ptr(), h.v);
        }
        c
    }
}

/// The watertight test's `f32` arithmetic on four lanes, each lane one ray against one
/// triangle: `v[j]` is vertex `j` along the ray's axes `kx, ky, kz`, `o` the ray's origin
/// along them, `s` its shears `sx, sy, sz` (either side splatted or per lane: a block of
/// triangles against one ray, or one triangle against a packet's rays). Exactly the
/// operations of [`super::triangle::intersect`] in its order, lane by lane. `None` where no
/// lane of `lanes` passes the edge-sign test (then nothing more is computed, the division
/// included: most lanes miss); else the lanes' `t, u, v` and the lanes of `lanes` hit by the
/// `f32` path within `(t_min, t_hi]` (`fast`) or needing the scalar test's fallback (`slow`:
/// an edge function exactly 0, an overflow, or a depth that overflowed).
#[inline(always)]
pub(crate) fn watertight4(
    v: &[[Vec4; 3]; 3],
    o: [Vec4; 3],
    s: [Vec4; 3],
    t_min: Vec4,
    t_hi: Vec4,
    lanes: u32,
) -> Option<Lanes4> {
    let sheared = |j: usize| {
        let z = v[j][2] - o[2];
        ((v[j][0] - o[0]) - s[0] * z, (v[j][1] - o[1]) - s[1] * z, z)
    };
    let (ax, ay, az) = sheared(0);
    let (bx, by, bz) = sheared(1);
    let (cx, cy, cz) = sheared(2);
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    let zero = Vec4::ZERO;
    let neg = u.cmplt(zero) | v.cmplt(zero) | w.cmplt(zero);
    let pos = u.cmpgt(zero) | v.cmpgt(zero) | w.cmpgt(zero);
    let keep = !(neg & pos);
    if keep.bitmask() & lanes == 0 {
        return None;
    }
    let det = u + v + w;
    let finite = |x: Vec4| x.abs().cmplt(Vec4::INFINITY);
    let exact = u.cmpeq(zero) | v.cmpeq(zero) | w.cmpeq(zero) | !finite(det);
    let inv_det = Vec4::ONE / det;
    let t = (u * az + v * bz + w * cz) * s[2] * inv_det;
    // Inclusive at t_hi: an exact tie with the best hit so far is resolved by the caller.
    let in_range = t.cmpgt(t_min) & t.cmple(t_hi);
    let bits = |m: BVec4A| m.bitmask() & lanes;
    let (fast, slow) = (bits(keep & !exact & in_range), bits(keep & (exact | (!in_range & !finite(t)))));
    Some(Lanes4 { t, u: v * inv_det, v: w * inv_det, fast, slow })
}

/// [`watertight4`]'s outcome.
pub(crate) struct Lanes4 {
    pub t: Vec4,
    pub u: Vec4,
    pub v: Vec4,
    pub fast: u32,
    pub slow: u32,
}

/// [`watertight4`] on eight lanes in AVX2 operations, the same results lane by lane; `fast` is
/// the lane mask (all lanes, not only those of `lanes`), `slow` the bits of `lanes`.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn watertight8_avx2(
    v: &[[std::arch::x86_64::__m256; 3]; 3],
    o: [std::arch::x86_64::__m256; 3],
    s: [std::arch::x86_64::__m256; 3],
    t_min: std::arch::x86_64::__m256,
    t_hi: std::arch::x86_64::__m256,
    lanes: u32,
) -> Option<Lanes8> {
    use std::arch::x86_64::*;
    let sheared = |j: usize| {
        let z = _mm256_sub_ps(v[j][2], o[2]);
        let x = _mm256_sub_ps(_mm256_sub_ps(v[j][0], o[0]), _mm256_mul_ps(s[0], z));
        let y = _mm256_sub_ps(_mm256_sub_ps(v[j][1], o[1]), _mm256_mul_ps(s[1], z));
        (x, y, z)
    };
    let (ax, ay, az) = sheared(0);
    let (bx, by, bz) = sheared(1);
    let (cx, cy, cz) = sheared(2);
    let u = _mm256_sub_ps(_mm256_mul_ps(cx, by), _mm256_mul_ps(cy, bx));
    let v = _mm256_sub_ps(_mm256_mul_ps(ax, cy), _mm256_mul_ps(ay, cx));
    let w = _mm256_sub_ps(_mm256_mul_ps(bx, ay), _mm256_mul_ps(by, ax));
    let zero = _mm256_setzero_ps();
    let lt = |a: __m256| _mm256_cmp_ps::<_CMP_LT_OQ>(a, zero);
    let gt = |a: __m256| _mm256_cmp_ps::<_CMP_GT_OQ>(a, zero);
    let eq = |a: __m256| _mm256_cmp_ps::<_CMP_EQ_OQ>(a, zero);
    let neg = _mm256_or_ps(_mm256_or_ps(lt(u), lt(v)), lt(w));
    let pos = _mm256_or_ps(_mm256_or_ps(gt(u), gt(v)), gt(w));
    let keep = _mm256_andnot_ps(_mm256_and_ps(neg, pos), all_ones());
    if _mm256_movemask_ps(keep) as u32 & lanes == 0 {
        return None;
    }
    let det = _mm256_add_ps(_mm256_add_ps(u, v), w);
    let abs = |a: __m256| _mm256_and_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff)));
    let finite = |a: __m256| _mm256_cmp_ps::<_CMP_LT_OQ>(abs(a), _mm256_set1_ps(f32::INFINITY));
    let exact = _mm256_or_ps(_mm256_or_ps(_mm256_or_ps(eq(u), eq(v)), eq(w)), _mm256_xor_ps(finite(det), all_ones()));
    let inv_det = _mm256_div_ps(_mm256_set1_ps(1.0), det);
    let num = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(u, az), _mm256_mul_ps(v, bz)), _mm256_mul_ps(w, cz));
    let t = _mm256_mul_ps(_mm256_mul_ps(num, s[2]), inv_det);
    let in_range = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(t, t_min), _mm256_cmp_ps::<_CMP_LE_OQ>(t, t_hi));
    // fast = keep & !exact & in_range; slow = keep & (exact | (!in_range & !finite(t))).
    let fast = _mm256_and_ps(_mm256_andnot_ps(exact, keep), in_range);
    let slow =
        _mm256_and_ps(keep, _mm256_or_ps(exact, _mm256_andnot_ps(_mm256_or_ps(in_range, finite(t)), all_ones())));
    let slow = _mm256_movemask_ps(slow) as u32 & lanes;
    Some(Lanes8 { t, u: _mm256_mul_ps(v, inv_det), v: _mm256_mul_ps(w, inv_det), fast, slow })
}

/// [`watertight4`] on sixteen lanes in AVX-512 operations, the same results lane by lane
/// (the same operations as [`watertight8_avx2`], compares into mask registers); `fast` is the
/// lane mask (all lanes, not only those of `lanes`), `slow` the bits of `lanes`.
///
/// # Safety
/// The CPU must support AVX-512 F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
#[inline]
pub(crate) unsafe fn watertight16_avx512(
    v: &[[std::arch::x86_64::__m512; 3]; 3],
    o: [std::arch::x86_64::__m512; 3],
    s: [std::arch::x86_64::__m512; 3],
    t_min: std::arch::x86_64::__m512,
    t_hi: std::arch::x86_64::__m512,
    lanes: u32,
) -> Option<Lanes16> {
    use std::arch::x86_64::*;
    let sheared = |j: usize| {
        let z = _mm512_sub_ps(v[j][2], o[2]);
        let x = _mm512_sub_ps(_mm512_sub_ps(v[j][0], o[0]), _mm512_mul_ps(s[0], z));
        let y = _mm512_sub_ps(_mm512_sub_ps(v[j][1], o[1]), _mm512_mul_ps(s[1], z));
        (x, y, z)
    };
    let (ax, ay, az) = sheared(0);
    let (bx, by, bz) = sheared(1);
    let (cx, cy, cz) = sheared(2);
    let u = _mm512_sub_ps(_mm512_mul_ps(cx, by), _mm512_mul_ps(cy, bx));
    let v = _mm512_sub_ps(_mm512_mul_ps(ax, cy), _mm512_mul_ps(ay, cx));
    let w = _mm512_sub_ps(_mm512_mul_ps(bx, ay), _mm512_mul_ps(by, ax));
    let zero = _mm512_setzero_ps();
    let lt = |a: __m512| _mm512_cmp_ps_mask::<_CMP_LT_OQ>(a, zero);
    let gt = |a: __m512| _mm512_cmp_ps_mask::<_CMP_GT_OQ>(a, zero);
    let eq = |a: __m512| _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(a, zero);
    let neg = lt(u) | lt(v) | lt(w);
    let pos = gt(u) | gt(v) | gt(w);
    let keep = !(neg & pos);
    if u32::from(keep) & lanes == 0 {
        return None;
    }
    let det = _mm512_add_ps(_mm512_add_ps(u, v), w);
    let finite = |a: __m512| _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(a), _mm512_set1_ps(f32::INFINITY));
    let exact = eq(u) | eq(v) | eq(w) | !finite(det);
    let inv_det = _mm512_div_ps(_mm512_set1_ps(1.0), det);
    let num = _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(u, az), _mm512_mul_ps(v, bz)), _mm512_mul_ps(w, cz));
    let t = _mm512_mul_ps(_mm512_mul_ps(num, s[2]), inv_det);
    let in_range = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(t, t_min) & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(t, t_hi);
    // fast = keep & !exact & in_range; slow = keep & (exact | (!in_range & !finite(t))).
    let fast = keep & !exact & in_range;
    let slow = keep & (exact | !(in_range | finite(t)));
    Some(Lanes16 { t, u: _mm512_mul_ps(v, inv_det), v: _mm512_mul_ps(w, inv_det), fast, slow: u32::from(slow) & lanes })
}

/// [`watertight16_avx512`]'s outcome.
#[cfg(target_arch = "x86_64")]
pub(crate) struct Lanes16 {
    pub t: std::arch::x86_64::__m512,
    pub u: std::arch::x86_64::__m512,
    pub v: std::arch::x86_64::__m512,
    pub fast: u16,
    pub slow: u32,
}

/// [`watertight8_avx2`]'s outcome.
#[cfg(target_arch = "x86_64")]
pub(crate) struct Lanes8 {
    pub t: std::arch::x86_64::__m256,
    pub u: std::arch::x86_64::__m256,
    pub v: std::arch::x86_64::__m256,
    pub fast: std::arch::x86_64::__m256,
    pub slow: u32,
}
