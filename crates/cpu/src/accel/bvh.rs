//! Binned-SAH BVH2 over a triangle soup, with watertight traversal.
//!
//! Build: binned SAH (Wald 2007, "On fast Construction of SAH-based Bounding
//! Volume Hierarchies") with [`BINS`] bins on all three axes per node; the
//! SAH also decides when a node of at most [`MAX_LEAF`] triangles becomes a
//! leaf. Subtrees above [`PAR_MIN`] triangles are built in parallel with
//! `rayon::join`; the result is deterministic (independent of thread count)
//! because each parallel branch builds into its own node chunk and the
//! chunks are stitched together in a fixed order afterwards.
//!
//! Layout: a flat array of 64-byte, cache-line-aligned sibling pairs (two
//! 32-byte nodes; a parent's children are always adjacent and loaded
//! together), stored struct-of-arrays so one 4-lane SIMD operation per axis
//! slab-tests both children. Pairs are in depth-first order. Triangles are
//! reordered into leaf order and stored as raw vertices plus input index
//! (40 bytes), which is what the watertight test in [`super::triangle`]
//! consumes and all a hit needs to touch.
//!
//! Traversal: ordered (nearer child first), fixed-size stack, no allocation.
//! Box tests are conservative in the spirit of Ize 2013 ("Robust BVH Ray
//! Traversal"), but instead of only scaling `t_far` every box is padded per
//! ray by an absolute margin proportional to the distance from the origin to
//! the scene. That margin bounds both the slab test's own rounding and the
//! few-ulp perturbation the watertight triangle test applies to vertices when
//! it shears them into ray space: a triangle that test reports as hit is
//! always inside a box the traversal visits, so no ray leaks through a
//! shared edge that happens to lie on a box face.

use super::triangle::{self, Hit, RaySpace, TriVerts};
use super::{Ray, TriHit};
use glam::{Vec3, Vec3A, Vec4, Vec4Swizzles};
use rayon::prelude::*;

/// SAH bins per axis. Wald 2007 found 16 close to a full sweep; on the
/// 1M-triangle sphere test 32 bins lowered the SAH cost by only 0.25%
/// (47.34 -> 47.22), not worth the extra sweep work per node.
const BINS: usize = 16;
/// Largest leaf. The SAH may stop splitting at or below this size; above it
/// splitting is forced. On tessellated meshes the SAH rarely wants more than
/// 4 (a cap of 4 gave the same cost on the 1M sphere); 8 leaves room for
/// clusters of overlapping triangles where splitting does not pay.
const MAX_LEAF: usize = 8;
/// Subtrees smaller than this are built serially: below a few thousand
/// triangles the `rayon::join` overhead outweighs the work.
const PAR_MIN: usize = 4096;
/// Depth after which SAH gives way to object-median splits. Each median
/// split halves the node, so total depth stays below SAH_DEPTH + 32 even on
/// adversarial input (e.g. exponentially spaced triangles), which bounds
/// the traversal stack.
const SAH_DEPTH: u32 = 64;
/// Traversal stack entries: one per level at most, SAH_DEPTH + 32 < 128.
const STACK: usize = 128;
/// SAH cost constants: relative cost of one node visit and one triangle
/// test (the standard 1:1 used for comparison with other builders).
const C_TRAV: f32 = 1.0;
const C_ISECT: f32 = 1.0;
/// Box padding in units of `f32::EPSILON * distance`. The triangle test
/// perturbs sheared vertex coordinates by up to ~3 eps * distance and the
/// slab test rounds by up to ~3 eps (relative, i.e. ~3 eps * distance after
/// the scene-distance bound); 16 covers both with margin. (Measured: the
/// watertight tests leak with 0 and pass from 2 up; 16 vs 0 traces within
/// ~2% (noise) on the sphere ray benchmarks, as boxes grow by only ~2e-6 of
/// the origin distance.)
const PAD_ULPS: f32 = 16.0;

/// One BVH node in array-of-structs form, as the builder produces it and as
/// [`NodePair::node`] unpacks it. `n == 0`: interior, children are
/// `pairs[a]`. `n > 0`: leaf holding `tris[a..a + n]`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
struct Node {
    min: [f32; 3],
    a: u32,
    max: [f32; 3],
    n: u32,
}

impl Node {
    const EMPTY: Node = Node { min: [f32::INFINITY; 3], a: 0, max: [f32::NEG_INFINITY; 3], n: 0 };

    fn new(b: &Aabb, a: u32, n: u32) -> Self {
        Node { min: b.min.to_array(), a, max: b.max.to_array(), n }
    }

    fn is_leaf(&self) -> bool {
        self.n != 0
    }
}

const _: () = assert!(std::mem::size_of::<Node>() == 32);

/// Sibling pair in the builder's layout.
type BuildPair = [Node; 2];

/// Two sibling nodes (32 bytes each) in the traversal layout: one cache
/// line, struct-of-arrays so a single 4-lane operation computes the slab
/// distances of both boxes on one axis.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
struct NodePair {
    /// Per axis: `[child 0 min, child 1 min, child 0 max, child 1 max]`.
    axes: [Vec4; 3],
    /// `[a, n]` of child 0, then of child 1 (meaning as in [`Node`]).
    meta: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<NodePair>() == 64);

impl NodePair {
    fn pack([c0, c1]: BuildPair) -> Self {
        NodePair {
            axes: std::array::from_fn(|i| Vec4::new(c0.min[i], c1.min[i], c0.max[i], c1.max[i])),
            meta: [c0.a, c0.n, c1.a, c1.n],
        }
    }

    fn node(&self, side: usize) -> Node {
        let lane = |v: Vec4, k: usize| v.to_array()[k];
        Node {
            min: std::array::from_fn(|i| lane(self.axes[i], side)),
            a: self.meta[2 * side],
            max: std::array::from_fn(|i| lane(self.axes[i], 2 + side)),
            n: self.meta[2 * side + 1],
        }
    }
}

/// A triangle in leaf order: raw vertices (what the watertight test needs)
/// plus its input index, so reporting a hit touches no other array.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
struct TriRec {
    v: TriVerts,
    prim: u32,
}

/// Bounding volume hierarchy over triangles; see the module docs.
pub struct Bvh {
    /// `pairs[0]` holds the root as child 0 and an empty box (never hit) as
    /// child 1, so traversal starts like any interior node and the root box
    /// goes through the same pair test as every other box.
    pairs: Vec<NodePair>,
    /// Triangles in leaf order.
    tris: Vec<TriRec>,
    input_count: usize,
    node_count: usize,
}

/// Traversal stack entry: a node to visit and its entry distance.
#[derive(Clone, Copy)]
struct Entry {
    a: u32,
    n: u32,
    t: f32,
}

impl Bvh {
    /// Builds the tree. Degenerate triangles (zero area, or any non-finite
    /// coordinate) can never be hit and are left out, so they cost nothing
    /// at trace time; [`Bvh::triangle_count`] counts only the kept ones.
    ///
    /// # Panics
    /// If `tris.len()` does not fit in `u32` (prim ids are `u32`).
    pub fn build(tris: &[[Vec3; 3]]) -> Bvh {
        assert!(u32::try_from(tris.len()).is_ok(), "Bvh::build: more than u32::MAX triangles");
        let mut refs: Vec<PrimRef> = tris
            .par_iter()
            .enumerate()
            .filter_map(|(i, t)| {
                let v = verts(t);
                (!triangle::is_degenerate(&v)).then(|| PrimRef::new(&v, i as u32))
            })
            .collect();

        if refs.is_empty() {
            return Bvh {
                pairs: vec![NodePair::pack([Node::EMPTY; 2])],
                tris: Vec::new(),
                input_count: tris.len(),
                node_count: 0,
            };
        }

        let (bounds, cbounds) = refs
            .par_iter()
            .fold(
                || (Aabb::EMPTY, Aabb::EMPTY),
                |(mut b, mut c), r| {
                    b.grow(r.lo(), r.hi());
                    c.grow_point(r.centroid2());
                    (b, c)
                },
            )
            .reduce(|| (Aabb::EMPTY, Aabb::EMPTY), |a, b| (a.0.union(&b.0), a.1.union(&b.1)));

        // SAH areas are computed on extents scaled to the scene, so huge
        // scenes (1e30) don't overflow and tiny ones (1e-30) don't underflow.
        let ext = (bounds.max - bounds.min).max_element();
        let area_scale = if ext > 0.0 && ext.is_finite() && (1.0 / ext).is_finite() { 1.0 / ext } else { 1.0 };
        let ctx = Ctx { area_scale };

        let (root, sub) = build_par(&mut refs, 0, &bounds, &cbounds, 0, &ctx);
        let mut build_pairs = vec![[Node::EMPTY; 2]];
        let root = flatten(root, sub, &mut build_pairs);
        build_pairs[0][0] = root;
        let node_count = 1 + 2 * (build_pairs.len() - 1);

        let pairs = build_pairs.par_iter().map(|&p| NodePair::pack(p)).collect();
        let leaf_tris = refs.par_iter().map(|r| TriRec { v: verts(&tris[r.idx() as usize]), prim: r.idx() }).collect();
        Bvh { pairs, tris: leaf_tris, input_count: tris.len(), node_count }
    }

    /// Closest hit with `t_min < t < t_max` (in units of `ray.dir`).
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<TriHit> {
        let (slot, h) = self.dispatch::<false>(ray, t_min, t_max)?;
        Some(TriHit { t: h.t, prim: self.tris[slot as usize].prim, u: h.u, v: h.v })
    }

    /// Whether anything is hit with `t_min < t < t_max`; stops at the first
    /// hit found.
    pub fn occluded(&self, ray: &Ray, t_min: f32, t_max: f32) -> bool {
        self.dispatch::<true>(ray, t_min, t_max).is_some()
    }

    /// SAH cost with traversal and intersection cost 1, relative to the root
    /// surface area: sum over interior nodes of `A/A_root * C_TRAV` plus over
    /// leaves of `A/A_root * n * C_ISECT`. Computed in f64 so tiny and huge
    /// scenes give the same number. 0 for an empty tree.
    pub fn sah_cost(&self) -> f32 {
        if self.tris.is_empty() {
            return 0.0;
        }
        let root = self.pairs[0].node(0);
        let root_area = half_area_f64(&root);
        if root_area <= 0.0 {
            // Unreachable for non-degenerate triangles, which always span a
            // box of positive area; kept so this never divides by zero.
            return self.tris.len() as f32 * C_ISECT;
        }
        let mut cost = 0.0f64;
        let mut stack = vec![root];
        while let Some(node) = stack.pop() {
            let rel = half_area_f64(&node) / root_area;
            if node.is_leaf() {
                cost += rel * f64::from(node.n) * f64::from(C_ISECT);
            } else {
                cost += rel * f64::from(C_TRAV);
                let p = &self.pairs[node.a as usize];
                stack.extend([p.node(0), p.node(1)]);
            }
        }
        cost as f32
    }

    /// Number of tree nodes (interior + leaves); 0 for an empty tree.
    pub fn node_count(&self) -> usize {
        self.node_count
    }

    /// Bytes held by nodes (including the root pair's empty slot) and the
    /// leaf-ordered triangle records (vertices + prim id).
    pub fn bytes(&self) -> usize {
        self.pairs.len() * std::mem::size_of::<NodePair>() + self.tris.len() * std::mem::size_of::<TriRec>()
    }

    /// Triangles stored in the tree (input minus degenerate ones).
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Checks structural invariants: every stored triangle is reachable
    /// exactly once and its prim id is a distinct input index; every node
    /// pair is referenced exactly once; boxes are finite and ordered; every
    /// child box lies inside its parent box; every triangle lies inside its
    /// leaf box; leaf sizes and depth stay within the traversal's limits.
    pub fn validate(&self) -> Result<(), String> {
        let n_tris = self.tris.len();
        if self.pairs[0].node(1) != Node::EMPTY {
            return Err("root pair's spare slot is not an empty box".into());
        }
        if n_tris == 0 {
            return if self.pairs.len() == 1 && self.node_count == 0 {
                Ok(())
            } else {
                Err("empty tree with nodes".into())
            };
        }
        let mut slot_seen = vec![false; n_tris];
        let mut prim_seen = vec![false; self.input_count];
        let mut pair_seen = vec![false; self.pairs.len()];
        let mut visited = 0usize;
        let mut stack = vec![(self.pairs[0].node(0), 1usize)];
        while let Some((node, depth)) = stack.pop() {
            visited += 1;
            if depth > STACK {
                return Err(format!("depth {depth} exceeds traversal stack {STACK}"));
            }
            for i in 0..3 {
                if !(node.min[i].is_finite() && node.max[i].is_finite() && node.min[i] <= node.max[i]) {
                    return Err(format!("bad box {node:?}"));
                }
            }
            if node.is_leaf() {
                let (a, n) = (node.a as usize, node.n as usize);
                if n > MAX_LEAF || a + n > n_tris {
                    return Err(format!("bad leaf range {a}+{n} of {n_tris}"));
                }
                let leaf = slot_seen[a..a + n].iter_mut().zip(&self.tris[a..a + n]);
                for (k, (seen, rec)) in leaf.enumerate() {
                    if std::mem::replace(seen, true) {
                        return Err(format!("triangle slot {} reachable twice", a + k));
                    }
                    let prim = rec.prim as usize;
                    if prim >= self.input_count || std::mem::replace(&mut prim_seen[prim], true) {
                        return Err(format!("prim {prim} out of range or stored twice"));
                    }
                    for p in &rec.v {
                        if (0..3).any(|i| p[i] < node.min[i] || p[i] > node.max[i]) {
                            return Err(format!("triangle {prim} vertex {p:?} outside leaf {node:?}"));
                        }
                    }
                }
            } else {
                let p = node.a as usize;
                if p == 0 || p >= self.pairs.len() {
                    return Err(format!("child pair index {p} out of range"));
                }
                if std::mem::replace(&mut pair_seen[p], true) {
                    return Err(format!("pair {p} referenced twice"));
                }
                for child in [self.pairs[p].node(0), self.pairs[p].node(1)] {
                    if (0..3).any(|i| child.min[i] < node.min[i] || child.max[i] > node.max[i]) {
                        return Err(format!("child {child:?} outside parent {node:?}"));
                    }
                    stack.push((child, depth + 1));
                }
            }
        }
        if let Some(slot) = slot_seen.iter().position(|s| !s) {
            return Err(format!("triangle slot {slot} unreachable"));
        }
        if let Some(p) = pair_seen.iter().skip(1).position(|s| !s) {
            return Err(format!("pair {} unreachable", p + 1));
        }
        if visited != self.node_count {
            return Err(format!("visited {visited} nodes, node_count {}", self.node_count));
        }
        Ok(())
    }

    /// Picks the traversal instance: rays with an infinite `1/dir`
    /// component (a zero or denormal direction component) need the NaN
    /// guard in the slab test; all other rays skip it.
    #[inline(always)]
    fn dispatch<const ANY: bool>(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<(u32, Hit)> {
        if self.tris.is_empty() || t_min.is_nan() || t_max.is_nan() || t_min >= t_max {
            return None;
        }
        let o = ray.origin.to_array();
        let d = ray.dir.to_array();
        let rs = RaySpace::new(o, d)?;
        let tr = TravRay::new(o, d, &self.pairs[0].node(0));
        if tr.needs_nan_guard {
            self.traverse::<ANY, true>(&rs, &tr, t_min, t_max)
        } else {
            self.traverse::<ANY, false>(&rs, &tr, t_min, t_max)
        }
    }

    /// Shared closest-hit / any-hit traversal. Returns the leaf-order slot
    /// of the hit triangle.
    #[inline(always)]
    fn traverse<const ANY: bool, const GUARD: bool>(
        &self,
        rs: &RaySpace,
        tr: &TravRay,
        t_min: f32,
        t_max: f32,
    ) -> Option<(u32, Hit)> {
        let mut best = None;
        let mut t_hi = t_max;
        let mut stack = [Entry { a: 0, n: 0, t: 0.0 }; STACK];
        let mut sp = 0usize;
        // Start as an interior node whose children are pair 0 (the root and
        // an empty box), so the root box is tested like any other.
        let (mut a, mut n) = (0u32, 0u32);
        loop {
            if n == 0 {
                let p = &self.pairs[a as usize];
                let (mask, tn0, tn1) = tr.test_pair::<GUARD>(p, t_min, t_hi);
                match mask {
                    0 => {}
                    1 => {
                        (a, n) = (p.meta[0], p.meta[1]);
                        continue;
                    }
                    2 => {
                        (a, n) = (p.meta[2], p.meta[3]);
                        continue;
                    }
                    _ => {
                        let (near, far, t_far) = if tn0 <= tn1 { (0, 2, tn1) } else { (2, 0, tn0) };
                        stack[sp] = Entry { a: p.meta[far], n: p.meta[far + 1], t: t_far };
                        sp += 1;
                        (a, n) = (p.meta[near], p.meta[near + 1]);
                        continue;
                    }
                }
            } else {
                let first = a as usize;
                let leaf = &self.tris[first..first + n as usize];
                for (k, tri) in leaf.iter().enumerate() {
                    if let Some(h) = triangle::intersect(rs, &tri.v, t_min, t_hi) {
                        let slot = (first + k) as u32;
                        if ANY {
                            return Some((slot, h));
                        }
                        t_hi = h.t;
                        best = Some((slot, h));
                    }
                }
            }
            // Pop the next far child that can still hold a closer hit.
            loop {
                if sp == 0 {
                    return best;
                }
                sp -= 1;
                let e = stack[sp];
                if e.t <= t_hi {
                    (a, n) = (e.a, e.n);
                    break;
                }
            }
        }
    }
}

fn verts(t: &[Vec3; 3]) -> TriVerts {
    t.map(|p| p.to_array())
}

fn half_area_f64(n: &Node) -> f64 {
    let e: [f64; 3] = std::array::from_fn(|i| f64::from(n.max[i]) - f64::from(n.min[i]));
    e[0] * e[1] + e[1] * e[2] + e[2] * e[0]
}

/// Per-ray constants for the padded two-box slab test.
struct TravRay {
    /// Per axis `[o_near, o_near, o_far, o_far]`: the origin shifted so near
    /// planes move `pad` towards the ray and far planes `pad` away from it,
    /// i.e. every box is grown by `pad`.
    org: [Vec4; 3],
    /// Per axis `[1/d, 1/d, -1/d, -1/d]` (`±inf` for a `±0` component). The
    /// far lanes come out negated, so one running `max` accumulates the
    /// near distances (max over axes) and the far ones (min over axes).
    inv: [Vec4; 3],
    /// Direction sign per axis: whether the max plane is the near one.
    neg: [bool; 3],
    /// Some `1/d` is infinite, so `0 * inf = NaN` can occur.
    needs_nan_guard: bool,
}

impl TravRay {
    fn new(o: [f32; 3], d: [f32; 3], scene: &Node) -> Self {
        // Upper bound on |x - o| per axis for every vertex and box plane.
        let dist = (0..3).fold(0.0f32, |m, i| m.max((scene.min[i] - o[i]).abs()).max((scene.max[i] - o[i]).abs()));
        Self::with_pad(o, d, PAD_ULPS * f32::EPSILON * dist)
    }

    fn with_pad(o: [f32; 3], d: [f32; 3], pad: f32) -> Self {
        let neg = d.map(|c| c.is_sign_negative());
        let inv = d.map(|c| 1.0 / c);
        TravRay {
            org: std::array::from_fn(|i| {
                let s = if neg[i] { -pad } else { pad };
                let (near, far) = (o[i] + s, o[i] - s);
                Vec4::new(near, near, far, far)
            }),
            inv: inv.map(|v| Vec4::new(v, v, -v, -v)),
            neg,
            needs_nan_guard: inv.iter().any(|v| v.is_infinite()),
        }
    }

    /// Slab test of both children of `p` against `[t_min, t_max]`. Returns
    /// the hit mask (bit 0: child 0, bit 1: child 1) and both entry
    /// distances.
    #[inline(always)]
    fn test_pair<const GUARD: bool>(&self, p: &NodePair, t_min: f32, t_max: f32) -> (u32, f32, f32) {
        // Lanes: [near 0, near 1, -far 0, -far 1], accumulated by max.
        let mut r = Vec4::new(t_min, t_min, -t_max, -t_max);
        for i in 0..3 {
            // Put the near planes in lanes 0-1 for this ray's direction.
            let b = if self.neg[i] { p.axes[i].zwxy() } else { p.axes[i] };
            let mut t = (b - self.org[i]) * self.inv[i];
            if GUARD {
                // 0 * inf = NaN: the ray is parallel to this axis with its
                // origin exactly on a (padded) plane. Counting the boundary
                // as inside (conservative) means this axis must not
                // constrain the interval: -inf is neutral for the max. Done
                // explicitly because SIMD max NaN rules differ by ISA.
                t = Vec4::select(t.cmpeq(t), t, Vec4::NEG_INFINITY);
            }
            r = t.max(r);
        }
        // Hit iff near <= far, i.e. r[k] <= -r[k + 2].
        let mask = r.cmple(-r.zwxy()).bitmask() & 0b11;
        (mask, r.x, r.y)
    }
}

// ---------------------------------------------------------------- build --

struct Ctx {
    area_scale: f32,
}

#[derive(Clone, Copy, Debug)]
struct Aabb {
    min: Vec3A,
    max: Vec3A,
}

impl Aabb {
    const EMPTY: Aabb = Aabb { min: Vec3A::INFINITY, max: Vec3A::NEG_INFINITY };

    #[inline(always)]
    fn grow(&mut self, lo: Vec3A, hi: Vec3A) {
        self.min = self.min.min(lo);
        self.max = self.max.max(hi);
    }

    #[inline(always)]
    fn grow_point(&mut self, p: Vec3A) {
        self.grow(p, p);
    }

    #[inline(always)]
    fn union(&self, o: &Aabb) -> Aabb {
        Aabb { min: self.min.min(o.min), max: self.max.max(o.max) }
    }

    /// Half surface area of the box scaled by `s`; 0 for an empty box.
    #[inline(always)]
    fn half_area(&self, s: f32) -> f32 {
        let e = ((self.max - self.min) * s).max(Vec3A::ZERO);
        e.x * e.y + e.y * e.z + e.z * e.x
    }
}

/// Build-time triangle reference: its box, with the input index split into
/// 16-bit halves stored as small float *values* in `lo.w` / `hi.w`, so a
/// reference is 32 bytes and moves as two SIMD loads. Not as raw bits: an
/// index below 2^23 is a denormal float, and the SIMD arithmetic that also
/// runs on the w lane would take a microcode assist on every operation
/// (measured: 1M-triangle build 2.6 s with raw bits vs 0.7-1.0 s now).
#[derive(Clone, Copy)]
#[repr(C)]
struct PrimRef {
    lo: Vec4,
    hi: Vec4,
}

impl PrimRef {
    fn new(t: &TriVerts, idx: u32) -> Self {
        let [a, b, c] = t.map(Vec3A::from_array);
        let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
        PrimRef { lo: lo.extend((idx & 0xFFFF) as f32), hi: hi.extend((idx >> 16) as f32) }
    }

    #[inline(always)]
    fn lo(&self) -> Vec3A {
        Vec3A::from_vec4(self.lo)
    }

    #[inline(always)]
    fn hi(&self) -> Vec3A {
        Vec3A::from_vec4(self.hi)
    }

    /// Twice the box centre; the factor 2 cancels everywhere it is used.
    #[inline(always)]
    fn centroid2(&self) -> Vec3A {
        self.lo() + self.hi()
    }

    #[inline(always)]
    fn idx(&self) -> u32 {
        self.lo.w as u32 | (self.hi.w as u32) << 16
    }
}

/// Outcome of splitting a node: `refs[..mid]` / `refs[mid..]` with their
/// boxes and centroid boxes.
struct Split {
    mid: usize,
    bounds: [Aabb; 2],
    cbounds: [Aabb; 2],
}

/// Nodes hanging below a node returned by [`build_par`].
enum Sub {
    Leaf,
    /// A serially built subtree: its pairs, interior `a` relative to it.
    Serial(Vec<BuildPair>),
    /// A parallel split: both children and what hangs below them.
    Par(Box<(Node, Sub, Node, Sub)>),
}

fn build_par(refs: &mut [PrimRef], base: usize, bounds: &Aabb, cb: &Aabb, depth: u32, ctx: &Ctx) -> (Node, Sub) {
    if refs.len() < PAR_MIN {
        let mut out = Vec::new();
        let node = build_serial(refs, base, bounds, cb, depth, ctx, &mut out);
        let sub = if node.is_leaf() { Sub::Leaf } else { Sub::Serial(out) };
        return (node, sub);
    }
    match split_node(refs, bounds, cb, depth, ctx) {
        None => (Node::new(bounds, base as u32, refs.len() as u32), Sub::Leaf),
        Some(s) => {
            let (l, r) = refs.split_at_mut(s.mid);
            let ((ln, ls), (rn, rs)) = rayon::join(
                || build_par(l, base, &s.bounds[0], &s.cbounds[0], depth + 1, ctx),
                || build_par(r, base + s.mid, &s.bounds[1], &s.cbounds[1], depth + 1, ctx),
            );
            (Node::new(bounds, 0, 0), Sub::Par(Box::new((ln, ls, rn, rs))))
        }
    }
}

/// Depth-first build into `out`; returns the subtree root (which the caller
/// places). Children pairs are pushed before their subtrees, so a pair is
/// followed in memory by its left child's subtree.
fn build_serial(
    refs: &mut [PrimRef],
    base: usize,
    bounds: &Aabb,
    cb: &Aabb,
    depth: u32,
    ctx: &Ctx,
    out: &mut Vec<BuildPair>,
) -> Node {
    match split_node(refs, bounds, cb, depth, ctx) {
        None => Node::new(bounds, base as u32, refs.len() as u32),
        Some(s) => {
            let p = out.len();
            out.push([Node::EMPTY; 2]);
            let (l, r) = refs.split_at_mut(s.mid);
            let ln = build_serial(l, base, &s.bounds[0], &s.cbounds[0], depth + 1, ctx, out);
            let rn = build_serial(r, base + s.mid, &s.bounds[1], &s.cbounds[1], depth + 1, ctx, out);
            out[p] = [ln, rn];
            Node::new(bounds, p as u32, 0)
        }
    }
}

/// Appends the subtree below `node` to `pairs` and returns `node` with its
/// child index made absolute.
fn flatten(mut node: Node, sub: Sub, pairs: &mut Vec<BuildPair>) -> Node {
    match sub {
        Sub::Leaf => {}
        Sub::Serial(chunk) => {
            let base = pairs.len() as u32;
            pairs.extend(chunk.into_iter().map(|mut p| {
                for c in &mut p {
                    if !c.is_leaf() {
                        c.a += base;
                    }
                }
                p
            }));
            node.a += base;
        }
        Sub::Par(b) => {
            let (ln, ls, rn, rs) = *b;
            let p = pairs.len();
            pairs.push([Node::EMPTY; 2]);
            let l = flatten(ln, ls, pairs);
            let r = flatten(rn, rs, pairs);
            pairs[p] = [l, r];
            node.a = p as u32;
        }
    }
    node
}

#[inline(always)]
fn bin_of(f: f32) -> usize {
    // `as` saturates (NaN -> 0), so this is always a valid bin.
    (f as usize).min(BINS - 1)
}

/// Chooses and performs a split, or returns `None` for a leaf.
fn split_node(refs: &mut [PrimRef], bounds: &Aabb, cb: &Aabb, depth: u32, ctx: &Ctx) -> Option<Split> {
    let n = refs.len();
    if n <= 1 {
        return None;
    }
    let cext = cb.max - cb.min;
    if cext.max_element() <= 0.0 {
        // All centroids coincide: no plane separates them, so split by
        // count only when the leaf would be too large.
        return (n > MAX_LEAF).then(|| split_at(refs, n / 2));
    }
    if depth >= SAH_DEPTH {
        return (n > MAX_LEAF).then(|| median_split(refs, cb));
    }

    // Bin all three axes in one pass over the references.
    let scale = Vec3A::select(cext.cmpgt(Vec3A::ZERO), Vec3A::splat(BINS as f32) / cext, Vec3A::ZERO);
    let cmin = cb.min;
    let mut bins = [[Aabb::EMPTY; BINS]; 3];
    let mut counts = [[0u32; BINS]; 3];
    for r in refs.iter() {
        let (lo, hi) = (r.lo(), r.hi());
        let f = ((lo + hi) - cmin) * scale;
        for (axis, fa) in f.to_array().into_iter().enumerate() {
            let b = bin_of(fa);
            bins[axis][b].grow(lo, hi);
            counts[axis][b] += 1;
        }
    }

    // Sweep: cost of "left = bins[..i]" is A_L * N_L + A_R * N_R (the
    // node-area and traversal terms are added for the leaf decision below).
    let s = ctx.area_scale;
    let scale_arr = scale.to_array();
    let mut best = (f32::INFINITY, 0usize, 0usize);
    for axis in 0..3 {
        if scale_arr[axis] == 0.0 {
            continue;
        }
        let mut right_area = [0.0f32; BINS];
        let mut right_count = [0u32; BINS];
        let (mut acc, mut cnt) = (Aabb::EMPTY, 0u32);
        for i in (1..BINS).rev() {
            acc = acc.union(&bins[axis][i]);
            cnt += counts[axis][i];
            right_area[i] = acc.half_area(s);
            right_count[i] = cnt;
        }
        let (mut acc, mut cnt) = (Aabb::EMPTY, 0u32);
        for i in 1..BINS {
            acc = acc.union(&bins[axis][i - 1]);
            cnt += counts[axis][i - 1];
            if cnt == 0 || right_count[i] == 0 {
                continue;
            }
            let cost = acc.half_area(s) * cnt as f32 + right_area[i] * right_count[i] as f32;
            if cost < best.0 {
                best = (cost, axis, i);
            }
        }
    }
    let (cost, axis, split) = best;
    if !cost.is_finite() {
        return (n > MAX_LEAF).then(|| median_split(refs, cb));
    }
    let area = bounds.half_area(s);
    if n <= MAX_LEAF && n as f32 * C_ISECT * area <= C_TRAV * area + C_ISECT * cost {
        return None;
    }

    // Partition with exactly the binning arithmetic, tracking the children's
    // centroid boxes on the way; their boxes come from the bins.
    let (mut i, mut j) = (0usize, n);
    let (mut lcb, mut rcb) = (Aabb::EMPTY, Aabb::EMPTY);
    while i < j {
        let c = refs[i].centroid2();
        if bin_of(((c - cmin) * scale).to_array()[axis]) < split {
            lcb.grow_point(c);
            i += 1;
        } else {
            rcb.grow_point(c);
            j -= 1;
            refs.swap(i, j);
        }
    }
    debug_assert_eq!(i as u32, counts[axis][..split].iter().sum::<u32>());
    let lb = bins[axis][..split].iter().fold(Aabb::EMPTY, |a, b| a.union(b));
    let rb = bins[axis][split..].iter().fold(Aabb::EMPTY, |a, b| a.union(b));
    Some(Split { mid: i, bounds: [lb, rb], cbounds: [lcb, rcb] })
}

fn scan(refs: &[PrimRef]) -> (Aabb, Aabb) {
    refs.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(mut b, mut c), r| {
        b.grow(r.lo(), r.hi());
        c.grow_point(r.centroid2());
        (b, c)
    })
}

fn split_at(refs: &[PrimRef], mid: usize) -> Split {
    let (l, r) = (scan(&refs[..mid]), scan(&refs[mid..]));
    Split { mid, bounds: [l.0, r.0], cbounds: [l.1, r.1] }
}

/// Object-median split on the widest centroid axis (depth-limit fallback).
fn median_split(refs: &mut [PrimRef], cb: &Aabb) -> Split {
    let e = (cb.max - cb.min).to_array();
    let axis = (0..3).fold(0, |m, i| if e[i] > e[m] { i } else { m });
    let mid = refs.len() / 2;
    refs.select_nth_unstable_by(mid, |a, b| a.centroid2().to_array()[axis].total_cmp(&b.centroid2().to_array()[axis]));
    split_at(refs, mid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;
    use std::time::Instant;

    /// SplitMix64: tiny deterministic PRNG so tests need no dependency.
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [0, 1).
        fn f(&mut self) -> f32 {
            (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
        }
        fn range(&mut self, lo: f32, hi: f32) -> f32 {
            lo + (hi - lo) * self.f()
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next_u64() % n as u64) as usize
        }
        fn vec(&mut self, lo: f32, hi: f32) -> Vec3 {
            Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
        }
        fn unit(&mut self) -> Vec3 {
            loop {
                let v = self.vec(-1.0, 1.0);
                let l = v.length_squared();
                if l > 1e-4 && l <= 1.0 {
                    return v / l.sqrt();
                }
            }
        }
    }

    /// Random soup: mostly small triangles, some large, clusters of
    /// identical triangles, and ~10% degenerate ones of every kind.
    fn soup(rng: &mut Rng, n: usize) -> Vec<[Vec3; 3]> {
        let mut tris = Vec::with_capacity(n);
        while tris.len() < n {
            let c = rng.vec(-10.0, 10.0);
            let size = if rng.below(10) == 0 { 5.0 } else { 0.8 };
            let t = [c + rng.vec(-size, size), c + rng.vec(-size, size), c + rng.vec(-size, size)];
            let t = match rng.below(20) {
                0 => [t[0]; 3],                                                       // point
                1 => [t[0], t[0], t[1]],                                              // repeated vertex
                2 => [t[0], t[1], t[0] + (t[1] - t[0]) * 2.0],                        // (nearly) collinear
                3 => [c, c + Vec3::X, c + Vec3::X * 2.0],                             // exactly collinear
                4 => [c, c + Vec3::new(1.0, 0.0, 0.0), c + Vec3::new(0.0, 0.0, 1.0)], // axis-aligned
                _ => t,
            };
            let copies = if rng.below(50) == 0 { 20 } else { 1 };
            for _ in 0..copies {
                tris.push(t);
            }
        }
        tris.truncate(n);
        tris
    }

    /// Reference: the same triangle test over every non-degenerate triangle.
    fn brute(tris: &[[Vec3; 3]], ray: &Ray, t_min: f32, t_max: f32) -> Option<TriHit> {
        let rs = RaySpace::new(ray.origin.to_array(), ray.dir.to_array())?;
        let mut best: Option<TriHit> = None;
        let mut t_hi = t_max;
        for (i, t) in tris.iter().enumerate() {
            let v = verts(t);
            if triangle::is_degenerate(&v) {
                continue;
            }
            if let Some(h) = triangle::intersect(&rs, &v, t_min, t_hi) {
                t_hi = h.t;
                best = Some(TriHit { t: h.t, prim: i as u32, u: h.u, v: h.v });
            }
        }
        best
    }

    /// Random ray with a mix of special cases: axis-parallel directions
    /// (zero components), origins on vertex coordinates (box planes), and
    /// tiny / huge direction scales.
    fn random_ray(rng: &mut Rng, tris: &[[Vec3; 3]]) -> Ray {
        let mut o = rng.vec(-15.0, 15.0);
        let target = if rng.below(2) == 0 && !tris.is_empty() {
            let t = tris[rng.below(tris.len())];
            let (a, b) = (rng.f(), rng.f());
            let (a, b) = if a + b > 1.0 { (1.0 - a, 1.0 - b) } else { (a, b) };
            t[0] + (t[1] - t[0]) * a + (t[2] - t[0]) * b
        } else {
            rng.vec(-12.0, 12.0)
        };
        let mut d = target - o;
        match rng.below(8) {
            0 => d.x = 0.0,
            1 => {
                d.y = 0.0;
                d.z = -0.0;
            }
            2 => {
                // origin on a vertex's plane, direction along an axis
                if !tris.is_empty() {
                    let p = tris[rng.below(tris.len())][rng.below(3)];
                    o.x = p.x;
                    o.y = p.y;
                }
                d = Vec3::new(0.0, 0.0, if rng.below(2) == 0 { 1.0 } else { -1.0 });
            }
            3 => d *= 1e-6,
            4 => d *= 1e6,
            _ => {}
        }
        Ray::new(o, d)
    }

    fn assert_matches_brute(bvh: &Bvh, tris: &[[Vec3; 3]], rng: &mut Rng, rays: usize) -> usize {
        let mut hits = 0;
        for k in 0..rays {
            let ray = random_ray(rng, tris);
            let (t_min, t_max) = match k % 4 {
                0 => (0.0, f32::INFINITY),
                1 => (1e-3, f32::INFINITY),
                2 => (0.0, rng.range(0.0, 1.5)),
                _ => (rng.range(0.0, 0.6), rng.range(0.6, 1.2)),
            };
            let got = bvh.intersect(&ray, t_min, t_max);
            let want = brute(tris, &ray, t_min, t_max);
            assert_eq!(got.is_some(), want.is_some(), "ray {k} {ray:?} [{t_min}, {t_max}]: bvh {got:?} brute {want:?}");
            assert_eq!(bvh.occluded(&ray, t_min, t_max), want.is_some(), "occluded, ray {k} {ray:?}");
            if let (Some(g), Some(w)) = (got, want) {
                hits += 1;
                assert!(!g.t.is_nan() && !g.u.is_nan() && !g.v.is_nan());
                assert!(g.t > t_min && g.t < t_max);
                // Same triangle test on both sides, so the closest t is
                // bit-identical; only exact ties may pick another triangle.
                assert_eq!(g.t, w.t, "ray {k} {ray:?}: bvh {g:?} brute {w:?}");
                if g.prim != w.prim {
                    let rs = RaySpace::new(ray.origin.to_array(), ray.dir.to_array()).unwrap();
                    let h = triangle::intersect(&rs, &verts(&tris[g.prim as usize]), t_min, t_max).unwrap();
                    assert_eq!(h.t, g.t, "tie must be an exact tie");
                }
            }
        }
        hits
    }

    #[test]
    fn empty_input_builds_validates_and_never_hits() {
        let bvh = Bvh::build(&[]);
        bvh.validate().unwrap();
        assert_eq!((bvh.triangle_count(), bvh.node_count(), bvh.sah_cost()), (0, 0, 0.0));
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        assert!(bvh.intersect(&ray, 0.0, f32::INFINITY).is_none());
        assert!(!bvh.occluded(&ray, 0.0, f32::INFINITY));
    }

    #[test]
    fn degenerate_only_input_is_dropped_and_never_hits() {
        let p = Vec3::new(1.0, 2.0, 3.0);
        let tris = vec![
            [p; 3],
            [p, p, Vec3::ZERO],
            [Vec3::ZERO, Vec3::X, Vec3::X * 2.0],
            [Vec3::ZERO, Vec3::ONE * 0.5, Vec3::ONE * 2.0],
            [Vec3::ZERO, Vec3::X, Vec3::new(f32::NAN, 0.0, 0.0)],
            [Vec3::ZERO, Vec3::X, Vec3::new(0.0, f32::INFINITY, 0.0)],
        ];
        let bvh = Bvh::build(&tris);
        bvh.validate().unwrap();
        assert_eq!(bvh.triangle_count(), 0);
        let mut rng = Rng(7);
        for _ in 0..1000 {
            let ray = Ray::new(rng.vec(-5.0, 5.0), rng.unit());
            assert!(bvh.intersect(&ray, f32::NEG_INFINITY, f32::INFINITY).is_none());
        }
    }

    #[test]
    fn closest_hit_and_occluded_match_brute_force_on_random_soups() {
        // Exact agreement: hit/miss identical, closest t bit-identical.
        let mut rng = Rng(0xB0B);
        let mut total_hits = 0;
        for &(n, rays) in &[(1usize, 500usize), (2, 500), (9, 1000), (300, 3000), (5000, 3000)] {
            let tris = soup(&mut rng, n);
            let bvh = Bvh::build(&tris);
            bvh.validate().unwrap();
            total_hits += assert_matches_brute(&bvh, &tris, &mut rng, rays);
        }
        assert!(total_hits > 1000, "test should exercise hits, got {total_hits}");
    }

    #[test]
    fn closest_hit_and_occluded_match_brute_force_at_huge_and_tiny_scales() {
        // Soups and rays scaled by exact powers of two (2^-90 ~ 1e-27,
        // 2^90 ~ 1e27): f32 edge-function products underflow / overflow
        // there, so this drives the f64 fallback. Exact agreement as above.
        let mut rng = Rng(0x5CA1E);
        for e in [-90, 90] {
            let s = 2f32.powi(e);
            let tris: Vec<[Vec3; 3]> = soup(&mut rng, 2000).iter().map(|t| t.map(|p| p * s)).collect();
            let bvh = Bvh::build(&tris);
            bvh.validate().unwrap();
            // Rays are drawn at unit scale (aimed at these) and then scaled.
            let unscaled: Vec<[Vec3; 3]> = tris.iter().map(|t| t.map(|p| p / s)).collect();
            let mut hits = 0;
            for k in 0..3000 {
                let r = random_ray(&mut rng, &unscaled);
                let ray = Ray::new(r.origin * s, r.dir * s);
                let (t_min, t_max) = if k % 2 == 0 { (0.0, f32::INFINITY) } else { (0.1, 1.0) };
                let got = bvh.intersect(&ray, t_min, t_max);
                let want = brute(&tris, &ray, t_min, t_max);
                assert_eq!(got.map(|h| h.t), want.map(|h| h.t), "2^{e} ray {k} {ray:?}");
                assert_eq!(bvh.occluded(&ray, t_min, t_max), want.is_some());
                hits += usize::from(want.is_some());
            }
            assert!(hits > 300, "2^{e}: only {hits} hits");
        }
    }

    #[test]
    fn slab_test_counts_origin_on_plane_of_parallel_axis_as_inside() {
        // No padding, origin exactly on the box's min-x plane, direction
        // with x = +0 or -0: (min.x - o.x) * inf = 0 * inf = NaN, which must
        // leave the x interval unconstrained (the boundary is inside).
        let b = Aabb { min: Vec3A::new(1.0, -1.0, 2.0), max: Vec3A::new(3.0, 1.0, 4.0) };
        let pair = NodePair::pack([Node::new(&b, 0, 1), Node::EMPTY]);
        for dx in [0.0, -0.0] {
            for ox in [1.0, 3.0, 2.0] {
                let tr = TravRay::with_pad([ox, 0.0, 0.0], [dx, 0.0, 1.0], 0.0);
                assert!(tr.needs_nan_guard);
                let (mask, tn, _) = tr.test_pair::<true>(&pair, 0.0, f32::INFINITY);
                assert_eq!((mask, tn), (1, 2.0), "ox {ox} dx {dx}");
            }
            // Outside by one ulp: a parallel ray misses.
            let tr = TravRay::with_pad([1.0 - f32::EPSILON, 0.0, 0.0], [dx, 0.0, 1.0], 0.0);
            assert_eq!(tr.test_pair::<true>(&pair, 0.0, f32::INFINITY).0, 0);
        }
    }

    #[test]
    fn invalid_rays_and_limits_return_no_hit_without_panicking() {
        let mut rng = Rng(3);
        let tris = soup(&mut rng, 200);
        let bvh = Bvh::build(&tris);
        let good = Ray::new(Vec3::new(0.0, 0.0, -30.0), Vec3::Z);
        for (ray, t0, t1) in [
            (Ray::new(Vec3::ZERO, Vec3::ZERO), 0.0, f32::INFINITY),
            (Ray::new(Vec3::NAN, Vec3::X), 0.0, f32::INFINITY),
            (Ray::new(Vec3::ZERO, Vec3::new(f32::NAN, 1.0, 0.0)), 0.0, f32::INFINITY),
            (good, f32::NAN, f32::INFINITY),
            (good, 0.0, f32::NAN),
            (good, 5.0, 5.0),
            (good, 5.0, 1.0),
        ] {
            assert!(bvh.intersect(&ray, t0, t1).is_none());
            assert!(!bvh.occluded(&ray, t0, t1));
        }
    }

    #[test]
    fn validate_passes_and_sah_cost_is_finite_and_positive() {
        let mut rng = Rng(11);
        let mut meshes = vec![icosphere(4).0, cube_mesh(16, 1.0).0, uv_sphere(100, 200)];
        for n in [1, 10, 1000, 20_000] {
            meshes.push(soup(&mut rng, n));
        }
        // Adversarial: exponentially spaced triangles (deep SAH trees) and
        // many copies of one triangle (identical centroids).
        meshes.push(
            (0..3000)
                .map(|i| {
                    let x = 2f32.powi(-(i % 120)) * if i % 2 == 0 { 1.0 } else { -1.0 };
                    let s = x.abs() * 0.25;
                    [Vec3::new(x, 0.0, 0.0), Vec3::new(x + s, s, 0.0), Vec3::new(x, s, s)]
                })
                .collect(),
        );
        meshes.push(vec![[Vec3::ZERO, Vec3::X, Vec3::Y]; 5000]);
        for tris in &meshes {
            let bvh = Bvh::build(tris);
            bvh.validate().unwrap_or_else(|e| panic!("{} tris: {e}", tris.len()));
            let c = bvh.sah_cost();
            assert!(c.is_finite() && c > 0.0, "sah {c}");
            assert!(bvh.node_count() >= 1 && bvh.bytes() > 0);
        }
    }

    #[test]
    fn parallel_build_is_identical_to_single_thread_build() {
        let tris = uv_sphere(120, 240);
        assert!(tris.len() > 4 * PAR_MIN);
        let par = Bvh::build(&tris);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let ser = pool.install(|| Bvh::build(&tris));
        assert!(par.pairs == ser.pairs && par.tris == ser.tris);
    }

    // ------------------------------------------------------ watertight --

    /// Icosphere with shared (bit-identical) vertices; returns triangles and
    /// the unique edges as vertex pairs.
    fn icosphere(level: u32) -> (Vec<[Vec3; 3]>, Vec<(Vec3, Vec3)>) {
        let p = (1.0 + 5f32.sqrt()) / 2.0;
        let mut v: Vec<Vec3> = [
            (-1.0, p, 0.0),
            (1.0, p, 0.0),
            (-1.0, -p, 0.0),
            (1.0, -p, 0.0),
            (0.0, -1.0, p),
            (0.0, 1.0, p),
            (0.0, -1.0, -p),
            (0.0, 1.0, -p),
            (p, 0.0, -1.0),
            (p, 0.0, 1.0),
            (-p, 0.0, -1.0),
            (-p, 0.0, 1.0),
        ]
        .iter()
        .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
        .collect();
        let mut f: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..level {
            let mut mid = HashMap::new();
            let mut m = |a: u32, b: u32, v: &mut Vec<Vec3>| {
                *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                    v.len() as u32 - 1
                })
            };
            f = f
                .iter()
                .flat_map(|&[a, b, c]| {
                    let (ab, bc, ca) = (m(a, b, &mut v), m(b, c, &mut v), m(c, a, &mut v));
                    [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
                })
                .collect();
        }
        let tris = f.iter().map(|t| t.map(|i| v[i as usize])).collect();
        let mut edges: Vec<(u32, u32)> =
            f.iter().flat_map(|&[a, b, c]| [(a, b), (b, c), (c, a)]).map(|(a, b)| (a.min(b), a.max(b))).collect();
        edges.sort_unstable();
        edges.dedup();
        (tris, edges.iter().map(|&(a, b)| (v[a as usize], v[b as usize])).collect())
    }

    /// Axis-aligned cube [-s, s]^3, each face an n x n grid of quads (n a
    /// power of two, so every vertex is exact), two triangles per quad with
    /// alternating diagonals. Returns triangles and the grid spacing.
    fn cube_mesh(n: u32, s: f32) -> (Vec<[Vec3; 3]>, f32) {
        let h = 2.0 / n as f32;
        let coord = |k: u32| (k as f32 * h - 1.0) * s;
        let mut tris = Vec::new();
        for axis in 0..3 {
            for side in [0, n] {
                for i in 0..n {
                    for j in 0..n {
                        let p = |a: u32, b: u32| {
                            let mut c = [0.0; 3];
                            c[axis] = coord(side);
                            c[(axis + 1) % 3] = coord(a);
                            c[(axis + 2) % 3] = coord(b);
                            Vec3::from_array(c)
                        };
                        let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
                        if (i + j) % 2 == 0 {
                            tris.push([a, b, c]);
                            tris.push([a, c, d]);
                        } else {
                            tris.push([a, b, d]);
                            tris.push([b, c, d]);
                        }
                    }
                }
            }
        }
        (tris, h * s)
    }

    #[test]
    fn watertight_icosphere_rays_at_shared_edges_and_vertices_never_miss() {
        // 120k rays from random outside origins aimed at vertices, edge
        // midpoints and random points on edges; each must hit the front
        // surface at t = 1 (dir = target - origin), tolerance 1e-4.
        let (tris, edges) = icosphere(5);
        let bvh = Bvh::build(&tris);
        bvh.validate().unwrap();
        let mut rng = Rng(42);
        let mut n = 0;
        while n < 120_000 {
            let (a, b) = edges[rng.below(edges.len())];
            let target = match rng.below(3) {
                0 => a,
                1 => a + (b - a) * 0.5,
                _ => a + (b - a) * rng.f(),
            };
            let o = rng.unit() * rng.range(1.2, 8.0);
            let d = target - o;
            // Non-grazing: at least ~17 degrees above the tangent plane, so
            // the ray truly enters at the target.
            if (-d.normalize()).dot(target.normalize()) < 0.3 {
                continue;
            }
            n += 1;
            let ray = Ray::new(o, d);
            let h = bvh.intersect(&ray, 0.0, f32::INFINITY).unwrap_or_else(|| panic!("leak: {ray:?}"));
            assert!((h.t - 1.0).abs() < 1e-4, "{ray:?} hit at t = {}", h.t);
            assert!(bvh.occluded(&ray, 0.0, f32::INFINITY));
        }
    }

    #[test]
    fn watertight_cube_exact_edge_and_vertex_rays_never_miss_at_huge_and_tiny_scales() {
        // Per scale 2^-100, 1, 2^100 (exact scaling; the extremes force the
        // f64 fallback): 25k rays at random outside origins aimed at grid
        // vertices / edge midpoints / quad centres (diagonals) / cube edges
        // and corners, 10k rays passing *exactly* through such points with
        // axis-parallel or dyadic directions, and rays lying exactly in a
        // face plane. Every one must hit; t tolerance 1e-4 relative.
        for e in [-100, 0, 100] {
            let s = 2f32.powi(e);
            let n = 32;
            let (tris, _) = cube_mesh(n, s);
            let bvh = Bvh::build(&tris);
            bvh.validate().unwrap();
            let mut rng = Rng((1000 + e) as u64);
            let grid = |k: f32| (k * 2.0 / n as f32 - 1.0) * s;
            let surface_point = |rng: &mut Rng| {
                let axis = rng.below(3);
                let side = if rng.below(2) == 0 { -s } else { s };
                // half-integer grid coordinates: vertices, edge midpoints,
                // quad centres; 0 and n are the cube's edges and corners.
                let mut uv = [0.0; 2];
                for c in &mut uv {
                    *c = grid(rng.below(2 * n as usize + 1) as f32 * 0.5);
                }
                let mut p = [0.0; 3];
                p[axis] = side;
                p[(axis + 1) % 3] = uv[0];
                p[(axis + 2) % 3] = uv[1];
                Vec3::from_array(p)
            };
            let check = |ray: Ray, t: f32| {
                let hit = bvh.intersect(&ray, 0.0, f32::INFINITY).unwrap_or_else(|| panic!("2^{e} leak: {ray:?}"));
                assert!((hit.t - t).abs() <= 1e-4 * t, "2^{e}: {ray:?} t = {} want {t}", hit.t);
                assert!(bvh.occluded(&ray, 0.0, f32::INFINITY));
            };
            for _ in 0..25_000 {
                let p = surface_point(&mut rng);
                // Outside every face plane through p by a margin, so the ray
                // enters at p at a non-grazing angle to all adjacent faces.
                let off = Vec3::from_array(std::array::from_fn(|i| {
                    if p[i].abs() == s {
                        p[i].signum() * rng.range(0.3, 3.0) * s
                    } else {
                        rng.range(-2.0, 2.0) * s
                    }
                }));
                check(Ray::new(p + off, -off), 1.0);
            }
            for _ in 0..10_000 {
                let p = surface_point(&mut rng);
                let steps = [0.0, 0.0, 0.25, -0.25, 0.5, -0.5];
                let d = Vec3::from_array(std::array::from_fn(|i| {
                    if p[i].abs() == s {
                        -p[i].signum() * [1.0, 0.5, 0.25][rng.below(3)] * s
                    } else {
                        steps[rng.below(steps.len())] * s
                    }
                }));
                // o = p - 2 d is exact, so the ray passes exactly through p.
                check(Ray::new(p - d * 2.0, d), 2.0);
            }
            // Rays in the face plane z = +-s (and along cube edges): they
            // enter through the x = -s face's boundary edge at t = 2.
            for k in 0..=2 * n {
                for z in [-s, s] {
                    let y = grid(k as f32 * 0.5);
                    check(Ray::new(Vec3::new(-3.0 * s, y, z), Vec3::X * s), 2.0);
                }
            }
        }
    }

    // ----------------------------------------------------------- scale --

    /// UV sphere of radius 1 with 2 * rings * segs triangles (those at the
    /// poles are degenerate and dropped by the build).
    fn uv_sphere(rings: u32, segs: u32) -> Vec<[Vec3; 3]> {
        let p = |i: u32, j: u32| {
            let th = std::f32::consts::PI * i as f32 / rings as f32;
            let ph = std::f32::consts::TAU * (j % segs) as f32 / segs as f32;
            Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin())
        };
        let mut tris = Vec::with_capacity((2 * rings * segs) as usize);
        for i in 0..rings {
            for j in 0..segs {
                let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
                tris.push([a, b, c]);
                tris.push([a, c, d]);
            }
        }
        tris
    }

    #[test]
    fn build_1m_triangle_sphere_completes_and_validates() {
        let tris = uv_sphere(500, 1000);
        assert_eq!(tris.len(), 1_000_000);
        let t = Instant::now();
        let bvh = Bvh::build(&tris);
        let par_s = t.elapsed().as_secs_f64();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let t = Instant::now();
        let ser = pool.install(|| Bvh::build(&tris));
        let ser_s = t.elapsed().as_secs_f64();
        println!(
            "1M-tri sphere: build {par_s:.3} s ({} threads), {ser_s:.3} s (1 thread); \
             {} tris kept, {} nodes, {:.1} MB, SAH {:.2}",
            rayon::current_num_threads(),
            bvh.triangle_count(),
            bvh.node_count(),
            bvh.bytes() as f64 / 1e6,
            bvh.sah_cost()
        );
        bvh.validate().unwrap();
        assert!(ser.pairs == bvh.pairs);
    }

    /// Single-thread throughput; run with
    /// `cargo test --release -- --ignored --nocapture rays_per_second`.
    #[test]
    #[ignore]
    fn rays_per_second_1m_sphere_single_thread() {
        // The 5k sphere (~0.35 MB) fits in L2, so it shows compute cost
        // alone; the 1M sphere (~70 MB) adds the cache misses of incoherent
        // rays.
        for (rings, segs) in [(500, 1000), (100, 250), (50, 50)] {
            rays_per_second(&uv_sphere(rings, segs));
        }
    }

    fn rays_per_second(tris: &[[Vec3; 3]]) {
        let bvh = Bvh::build(tris);
        println!("{} tris:", tris.len());
        let mut rng = Rng(5);
        let n = 1_000_000;
        // (a) from outside, aimed at random points inside the sphere: ~all hit.
        let aimed: Vec<Ray> = (0..n)
            .map(|_| {
                let o = rng.unit() * rng.range(1.5, 4.0);
                Ray::new(o, rng.unit() * rng.f().cbrt() * 0.95 - o)
            })
            .collect();
        // (b) random origins near the sphere, uniformly random directions.
        let random: Vec<Ray> = (0..n).map(|_| Ray::new(rng.unit() * rng.range(1.2, 3.0), rng.unit())).collect();
        for (name, rays) in [("aimed", &aimed), ("random-dir", &random)] {
            let t = Instant::now();
            let hits = rays.iter().filter(|r| bvh.intersect(r, 0.0, f32::INFINITY).is_some()).count();
            let closest = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let occ = rays.iter().filter(|r| bvh.occluded(r, 0.0, f32::INFINITY)).count();
            let any = t.elapsed().as_secs_f64();
            assert_eq!(hits, occ);
            println!(
                "{name}: {:.2} Mrays/s closest, {:.2} Mrays/s occluded, {:.1}% hit",
                n as f64 / closest / 1e6,
                n as f64 / any / 1e6,
                100.0 * hits as f64 / n as f64
            );
        }
    }
}
