//! Binned-SAH BVH over a triangle soup, collapsed to 8-wide nodes, with watertight
//! traversal.
//!
//! Build: triangles whose boxes fit them badly (Sponza's long floor and wall
//! triangles) are first pre-split into several references with tight boxes
//! ([`super::presplit`]); then binned SAH (Wald 2007, "On fast Construction of
//! SAH-based Bounding Volume Hierarchies") with [`BINS`] bins on all three
//! axes per node over the references; where the best object split's sides
//! overlap much (large triangles), also a binned spatial split (Stich et al.
//! 2009, "Spatial Splits in Bounding Volume Hierarchies"): a plane that cuts the
//! references crossing it in two, taken where it costs less, within a budget of
//! extra references ([`SPATIAL_BUDGET`]). The
//! SAH also decides when a node of at most [`MAX_LEAF`] triangles becomes a
//! leaf. Subtrees above [`PAR_MIN`] triangles are built in parallel with
//! `rayon::join`; the result is deterministic (independent of thread count)
//! because each parallel branch builds into its own node chunk and the
//! chunks are stitched together in a fixed order afterwards. The binary tree
//! is then collapsed into 8-wide nodes (Wald et al. 2008, "Getting Rid of
//! Packets"; Embree's BVH8): each wide node takes a binary node's children
//! and repeatedly opens the interior child of largest surface area until it
//! has eight. That cuts the chain of dependent node fetches per ray, which is
//! what bounds single-ray traversal, by about 3x. A kid left over with two
//! leaves of at most [`MAX_LEAF`] triangles together becomes one leaf, not a
//! wide node of two children.
//!
//! Layout ([`super::wide`]): 256-byte nodes with the eight child boxes
//! struct-of-arrays, depth-first; leaf triangles reordered into leaf order in
//! blocks of four, raw vertices struct-of-arrays plus input index.
//!
//! Traversal: one slab test of all eight children (AVX2 where the CPU has it,
//! picked once at build time, else two 4-lane halves; bit-identical), hit
//! children visited nearest first (closest hit) or in slot order (any hit,
//! which stops at the first hit), fixed-size stack, no allocation. Leaves run
//! the watertight test on four triangles at once. Box tests are conservative
//! in the spirit of Ize 2013 ("Robust BVH Ray Traversal"), but instead of
//! only scaling `t_far` every box is padded per ray by an absolute margin
//! proportional to the distance from the origin to the scene. That margin
//! bounds both the slab test's own rounding and the few-ulp perturbation the
//! watertight triangle test applies to vertices when it shears them into ray
//! space: a triangle that test reports as hit is always inside a box the
//! traversal visits, so no ray leaks through a shared edge that happens to
//! lie on a box face.

use std::mem::MaybeUninit;

use super::presplit;
use super::triangle::{self, Axis, Hit, RaySpace, TriVerts};
use super::wide::{watertight4, Candidates, IaBundle, Node8, TravRay, Tri4, WIDTH};
use super::{Ray, RayPacket, TriHit, TriLanes};
use glam::{BVec3A, Vec3, Vec3A, Vec4};
use rayon::prelude::*;

/// SAH bins per axis. Wald 2007 found 16 close to a full sweep; on the
/// 1M-triangle sphere test 32 bins lowered the SAH cost by only 0.25%
/// (47.34 -> 47.22), not worth the extra sweep work per node.
const BINS: usize = 16;
const _: () = assert!(BINS.is_power_of_two());
/// From this many references a node is binned into two sets of bins, alternately (`split_node`).
const DUAL_BINS_MIN: usize = 64;

/// References from which a node is binned into four sets of bins (the 1M-triangle sphere's
/// build −5 %; neutral on the bunny and Sponza).
const QUAD_BINS_MIN: usize = 2048;
/// Extra references the spatial splits may add, as a fraction of the references (after the
/// pre-split). Measured on Sponza (in process, trees alternated frame by frame): 0.1 gave the
/// primary rays as much as 0.3, for less build time and memory.
const SPATIAL_BUDGET: f64 = 0.1;
/// A node tries a spatial split where its best object split's sides overlap by more than this
/// fraction of the root's area (Stich et al. 2009's alpha)...
const SPATIAL_OVERLAP: f32 = 1e-5;
/// ... and by more than this fraction of its own. Nodes of evenly sized triangles (the bunny,
/// the 1M-triangle sphere) overlap less; their spatial sweeps changed neither their trees'
/// SAH cost nor their rays but took build time (the bunny's +57 % at 0, the sphere's +50 % at
/// 0.1 with a [`SPATIAL_MIN`] of 64 and +33 % at 0.2 with 16, nothing measurable at 0.2 with
/// 256).
const SPATIAL_OVERLAP_NODE: f32 = 0.2;
/// Least references of a node that tries a spatial split. Sponza's primary rays gained as
/// much at 256 as at 5 (the cut triangles that matter are large, so cut high in the tree),
/// and the build cost a third of what it did at 5.
const SPATIAL_MIN: usize = 256;
/// A node tries a spatial split only if a reference spans more than this fraction of its
/// longest axis.
const SPATIAL_LARGE: f32 = 0.25;
/// Spatial bins (slabs along the node's longest axis). 32 bins, or all three axes, gave
/// Sponza's rays nothing more (within 1 %) at up to twice the build time.
const SPATIAL_BINS: usize = 16;
/// Largest leaf. The SAH may stop splitting at or below this size; above it
/// splitting is forced. On tessellated meshes the SAH rarely wants more than
/// 4 (a cap of 4 gave the same cost on the 1M sphere); 8 leaves room for
/// clusters of overlapping triangles where splitting does not pay.
const MAX_LEAF: usize = 8;
// A leaf is at most two blocks (`Bvh::leaf` tests two in one 8-lane pass).
const _: () = assert!(MAX_LEAF <= 8);
/// Subtrees smaller than this are built serially: below a few thousand
/// triangles the `rayon::join` overhead outweighs the work.
const PAR_MIN: usize = 4096;
/// Depth after which SAH gives way to object-median splits. Each median
/// split halves the node, so total depth stays below SAH_DEPTH + 32 even on
/// adversarial input (e.g. exponentially spaced triangles), which bounds
/// the traversal stack.
const SAH_DEPTH: u32 = 64;
/// Tree depth bound, SAH_DEPTH + 32 < 128 (a wide node is at least one binary level).
const STACK: usize = 128;
/// Traversal stack entries: a visit pushes at most WIDTH - 1 siblings per level.
const STACK8: usize = (WIDTH - 1) * STACK + WIDTH;
/// SAH cost constants of [`Bvh::sah_cost`]: relative cost of one node visit and one triangle
/// test (the standard 1:1 used for comparison with other builders).
const C_TRAV: f32 = 1.0;
const C_ISECT: f32 = 1.0;
/// The builder's cost of testing a leaf block (four triangles) relative to a node visit
/// (C_TRAV), when it decides whether to split: the block test runs per ray and is about twice
/// a box test's instructions, while packets share node visits. Measured on bench-bunny
/// against 1.0 (same process order, alternated): primary packets +10 %, shadow +7 %, Sponza
/// +2-3 %, 4.0 no better, memory 57.3 → 60.7 bytes per triangle.
const BUILD_C_BLOCK: f32 = 2.0;
/// Box padding in units of `f32::EPSILON * distance`. The triangle test
/// perturbs sheared vertex coordinates by up to ~3 eps * distance and the
/// slab test rounds by up to ~3 eps (relative, i.e. ~3 eps * distance after
/// the scene-distance bound); 16 covers both with margin. (Measured: the
/// watertight tests leak with 0 and pass from 2 up; 16 vs 0 traces within
/// ~2% (noise) on the sphere ray benchmarks, as boxes grow by only ~2e-6 of
/// the origin distance.)
const PAD_ULPS: f32 = 16.0;

/// One binary BVH node, as the builder produces it. `n == 0`: interior,
/// children are `pairs[a]`. `n > 0`: leaf holding `refs[a..a + n]`.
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

/// The box-test instruction set a tree traverses with. Every choice gives bit-identical
/// results (see [`super::wide`]); [`Bvh::build`] picks [`Isa::best`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// 4-lane box tests (SSE2 on x86-64, scalar code elsewhere).
    Baseline,
    /// 8-lane AVX2 box tests (x86-64 only, detected at run time).
    Avx2,
    /// The AVX2 kernels compiled with AVX-512 (F, VL, BW, DQ) enabled: the compiler's lane
    /// loops sixteen lanes an instruction, mask registers for their compares, 32 vector
    /// registers (x86-64 only, detected at run time). The same operations, so the same bits.
    Avx512,
}

impl Isa {
    /// The instruction sets this CPU can run, `Baseline` first, the widest last.
    pub fn available() -> Vec<Isa> {
        [Isa::Baseline, Isa::Avx2, Isa::Avx512].into_iter().filter(|i| i.detected()).collect()
    }

    /// Whether this CPU runs `self` (std caches the detection: a load and a test).
    #[inline(always)]
    pub fn detected(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        return match self {
            Isa::Baseline => true,
            Isa::Avx2 => std::is_x86_feature_detected!("avx2"),
            Isa::Avx512 => {
                std::is_x86_feature_detected!("avx2")
                    && std::is_x86_feature_detected!("avx512f")
                    && std::is_x86_feature_detected!("avx512vl")
                    && std::is_x86_feature_detected!("avx512bw")
                    && std::is_x86_feature_detected!("avx512dq")
            }
        };
        #[cfg(not(target_arch = "x86_64"))]
        return self == Isa::Baseline;
    }

    /// The widest instruction set this CPU has, or a narrower one named by the environment
    /// variable `ILLUM_SIMD` (`baseline`, `avx2` or `avx512`; a wider one than the CPU has
    /// is not taken). Decided once per process. Every choice renders the same bits.
    pub fn best() -> Isa {
        use std::sync::atomic::{AtomicU8, Ordering};
        // 0: not decided yet, else 1 + the index in `available()`'s order.
        static BEST: AtomicU8 = AtomicU8::new(0);
        match BEST.load(Ordering::Relaxed) {
            1 => Isa::Baseline,
            2 => Isa::Avx2,
            3 => Isa::Avx512,
            _ => {
                let have = Isa::available();
                let widest = *have.last().unwrap_or(&Isa::Baseline);
                let asked = std::env::var("ILLUM_SIMD").ok().and_then(|v| Isa::parse(&v));
                let isa = match asked {
                    Some(a) if have.contains(&a) => a,
                    _ => widest,
                };
                BEST.store(isa as u8 + 1, Ordering::Relaxed);
                isa
            }
        }
    }

    /// `baseline`, `avx2` or `avx512` (any case), as `ILLUM_SIMD` names them.
    pub fn parse(name: &str) -> Option<Isa> {
        match name.trim().to_ascii_lowercase().as_str() {
            "baseline" | "sse2" | "scalar" => Some(Isa::Baseline),
            "avx2" => Some(Isa::Avx2),
            "avx512" | "avx-512" => Some(Isa::Avx512),
            _ => None,
        }
    }

    /// The name `ILLUM_SIMD` and `illum bench` use.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }
}

/// Bounding volume hierarchy over triangles; see the module docs.
pub struct Bvh {
    /// `nodes[0]` is the root; its children are the top of the binary tree.
    nodes: Vec<Node8>,
    /// Triangles in leaf order, four per block.
    blocks: Vec<Tri4>,
    /// Box of all stored triangles (sizes the per-ray box padding).
    bounds: ([f32; 3], [f32; 3]),
    isa: Isa,
    input_count: usize,
    tri_count: usize,
    node_count: usize,
}

/// Traversal stack entry: a node or leaf to visit (as in [`Node8`]: `n == 0` an interior
/// node `a`, else a leaf of `n` triangles from block `a`) and its entry distance; `a` and `n`
/// packed into one word (8 bytes an entry, so the stack stays small).
#[derive(Clone, Copy)]
struct Entry {
    r: u32,
    t: f32,
}

/// Rays in a packet ([`Bvh::intersect_packet`]). 64 rather than 32 (session 19, paired
/// against Embree in the same process): camera rays 0.74–0.76 → 0.82–0.84 of Embree's on
/// Sponza and the 1M sphere, Sponza's AO rays 1.05–1.11 → 1.29–1.34, the sphere's AO
/// 0.84–0.88 → 0.90–0.95; shadow rays unchanged. A multiple of 16 (the AVX-512 lane
/// loops).
pub const PACKET: usize = 64;
const _: () = assert!(PACKET.is_multiple_of(16) && PACKET <= Mask::BITS as usize);

/// A set of a packet's rays (bit `i`: lane `i`).
pub type Mask = u64;

/// Per-ray state of a packet ([`Bvh::intersect_packet`], [`Bvh::occluded_packet`]): each
/// ray's own test constants, and the slab-test constants struct-of-arrays (one lane a ray) for
/// testing one child box against all the packet's rays at once. Lanes outside `valid` (and
/// `tr` outside `tr_built`) are uninitialised or hold an earlier packet's rays, and are never
/// read but masked off.
struct Packet {
    /// Each ray's slab-test constants in one place, for the nodes where rays are tested one
    /// by one (read from `lanes` they would cost a load each), written only once some node
    /// tests that ray alone ([`Bvh::children`]): packets whose rays stay together never do.
    tr: std::cell::UnsafeCell<[MaybeUninit<TravRay>; PACKET]>,
    /// The rays whose `tr` is written.
    tr_built: std::cell::Cell<Mask>,
    /// The rays' slab-test constants by lane; for closest hits `lanes.t_max` is each ray's
    /// current `t_hi` (its best hit so far).
    lanes: RayLanes,
    /// The rays in the triangle test's sheared space by lanes (one ray's [`RaySpace`] read
    /// back by [`SpaceLanes::ray`]).
    space: SpaceLanes,
    valid: Mask,
    /// The bundle's interval bound, where its rays share direction signs (and with them
    /// which plane of each axis is near, so that the lanes can be tested together).
    ia: Option<IaBundle>,
    /// Least `t_min` and greatest `t_max` of its rays (as set up; conservative for the bound).
    t_min_lo: f32,
    t_max_hi: f32,
    /// Where the caller keeps each triangle's records ([`RecordHint`]), requested into the
    /// cache as a ray's best hit moves to a triangle.
    hint: RecordHint,
}

/// Two per-triangle arrays of the caller's (e.g. its vertices and shading data: the address
/// of triangle 0's entry and the entry's size in bytes; size 0: none) that a closest-hit
/// packet ([`Bvh::intersect_rays_hinted`]) requests into the cache as soon as a ray's best
/// hit moves to a triangle, so that they have arrived when the caller reads the hits'
/// records. Only prefetched, never read: any value is safe.
#[derive(Clone, Copy, Debug, Default)]
pub struct RecordHint {
    pub addr: [usize; 2],
    pub size: [usize; 2],
}

impl RecordHint {
    /// Requests triangle `prim`'s entries (their first and last bytes' lines).
    #[inline(always)]
    fn prefetch(&self, prim: u32) {
        #[cfg(target_arch = "x86_64")]
        for k in 0..2 {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            if self.size[k] != 0 {
                let a = self.addr[k].wrapping_add(prim as usize * self.size[k]);
                // SAFETY: SSE is in every x86-64 CPU; a prefetch reads nothing and does not
                // fault on any address.
                unsafe {
                    _mm_prefetch::<_MM_HINT_T0>(a as *const i8);
                    _mm_prefetch::<_MM_HINT_T0>(a.wrapping_add(self.size[k] - 1) as *const i8);
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = prim;
    }
}

/// Runs `f` with this thread's packet, emptied ([`Packet::clear`]). A packet is kilobytes:
/// one kept per thread, rather than one written out afresh per packet of rays (a copy that
/// cost 2–4 % of a frame).
#[inline(always)]
fn with_packet<R>(f: impl FnOnce(&mut Packet) -> R) -> R {
    thread_local! {
        static PACKET_STATE: std::cell::RefCell<Box<Packet>> = std::cell::RefCell::new(Box::new(Packet::empty()));
    }
    PACKET_STATE.with(|cell| match cell.try_borrow_mut() {
        Ok(mut p) => {
            p.clear();
            f(&mut p)
        }
        // Not reached (no traversal starts another), but a nested use would get its own.
        Err(_) => f(&mut Box::new(Packet::empty())),
    })
}

/// [`TravRay`]'s slab-test constants for the rays of a packet, struct-of-arrays.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct RayLanes {
    org_near: [[f32; PACKET]; 3],
    org_far: [[f32; PACKET]; 3],
    inv: [[f32; PACKET]; 3],
    t_min: [f32; PACKET],
    t_max: [f32; PACKET],
    /// The direction's sign bits (bit a: axis a negative), [`TravRay::signs`].
    signs: [u32; PACKET],
}

/// The rays of a packet in the watertight test's sheared space, struct-of-arrays: lane `i`
/// holds ray `i`'s [`RaySpace`] origin along its axes `kx, ky, kz` and its shears
/// `sx, sy, sz`; `by_axes[c]` the rays whose axes are combination `c` ([`axes_of`]). A leaf is
/// then tested triangle by triangle against the lanes of the rays that share axes
/// ([`Bvh::leaf_lanes`]), each lane computing exactly its ray's own test.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct SpaceLanes {
    org: [[f32; PACKET]; 3],
    shear: [[f32; PACKET]; 3],
    by_axes: [Mask; 6],
    /// Each ray's axes combination ([`axes_of`]), the index of `by_axes` it is in.
    axes: [u32; PACKET],
}

impl SpaceLanes {
    const EMPTY: SpaceLanes =
        SpaceLanes { org: [[0.0; PACKET]; 3], shear: [[0.0; PACKET]; 3], by_axes: [0; 6], axes: [0; PACKET] };

    /// Lane `i`'s ray as a [`RaySpace`], for the triangle test of one ray: the lane's values
    /// put back in place (copies, so the same bits the scalar constructor gives).
    #[inline(always)]
    fn ray(&self, i: usize) -> RaySpace {
        const AXES: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];
        let k = axes_of(self.axes[i] as usize);
        RaySpace {
            o: [self.org[0][i], self.org[1][i], self.org[2][i]],
            kx: AXES[k[0]],
            ky: AXES[k[1]],
            kz: AXES[k[2]],
            sx: self.shear[0][i],
            sy: self.shear[1][i],
            sz: self.shear[2][i],
        }
    }

    /// Lane `i` := the ray of `rs`.
    #[inline(always)]
    #[cfg(test)]
    fn set(&mut self, i: usize, rs: &RaySpace) {
        let k = [rs.kx as usize, rs.ky as usize, rs.kz as usize];
        let c = 2 * k[2] + usize::from(k[0] != (k[2] + 1) % 3);
        self.by_axes[c] |= 1 << i;
        self.axes[i] = c as u32;
        for (row, &o) in self.org.iter_mut().zip(&rs.o) {
            row[i] = o;
        }
        (self.shear[0][i], self.shear[1][i], self.shear[2][i]) = (rs.sx, rs.sy, rs.sz);
    }
}

/// The watertight test's axes `[kx, ky, kz]` of combination `c`: `kz = c / 2`, and `kx, ky`
/// the next two axes, swapped where `c` is odd (a negative `d_z`).
#[inline(always)]
fn axes_of(c: usize) -> [usize; 3] {
    let z = c / 2;
    let (x, y) = ((z + 1) % 3, (z + 2) % 3);
    if c % 2 == 1 {
        [y, x, z]
    } else {
        [x, y, z]
    }
}

/// The best hit so far of each ray of a closest-hit packet, struct-of-arrays: its prim id,
/// `u`, `v` (the distance is the lane's `t_max`); `found` has a bit per ray with a
/// hit. A lane without a hit holds prim 0, which no tie can beat (see [`Bvh::take`]).
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct BestLanes {
    prim: [u32; PACKET],
    u: [f32; PACKET],
    v: [f32; PACKET],
    found: Mask,
}

impl BestLanes {
    const NONE: BestLanes = BestLanes { prim: [0; PACKET], u: [0.0; PACKET], v: [0.0; PACKET], found: 0 };

    /// Lane `i` as [`Bvh::leaf`] takes it, `t` its `t_max`.
    #[inline(always)]
    fn get(&self, i: usize, t: f32) -> Option<(u32, Hit)> {
        (self.found >> i & 1 != 0).then(|| (self.prim[i], Hit { t, u: self.u[i], v: self.v[i] }))
    }

    #[inline(always)]
    fn put(&mut self, i: usize, b: Option<(u32, Hit)>) {
        if let Some((prim, h)) = b {
            (self.prim[i], self.u[i], self.v[i]) = (prim, h.u, h.v);
            self.found |= 1 << i;
        }
    }
}

/// Whether a leaf of `n` triangles is cheaper tested triangle by triangle against the rays'
/// lanes (a test per triangle and lane group holding a ray: 16 lanes where `Z`, inside the
/// `_avx512` traversals, else 8) than ray by ray (a test per ray). Counting the 16-lane
/// groups under AVX-512 (session 19, in process): camera rays 0.949–0.967 of the time, shadow
/// rays 0.955 (the sphere) and 0.961 (Sponza), the bunny's 1.006.
#[inline(always)]
fn lane_leaf_pays<const Z: bool>(rays: Mask, n: u32) -> bool {
    let groups = if Z {
        (0..PACKET as u32 / 16).filter(|g| (rays >> (16 * g)) & 0xFFFF != 0).count() as u32
    } else {
        (0..PACKET as u32 / 8).filter(|g| (rays >> (8 * g)) & 0xFF != 0).count() as u32
    };
    n * groups * LANE_LEAF_NUM <= rays.count_ones() * LANE_LEAF_DEN
}
const LANE_LEAF_NUM: u32 = 1;
const LANE_LEAF_DEN: u32 = 1;

impl RayLanes {
    /// No rays: every lane misses every box.
    const EMPTY: RayLanes = RayLanes {
        org_near: [[0.0; PACKET]; 3],
        org_far: [[0.0; PACKET]; 3],
        inv: [[1.0; PACKET]; 3],
        t_min: [f32::INFINITY; PACKET],
        t_max: [f32::NEG_INFINITY; PACKET],
        signs: [0; PACKET],
    };

    /// Lane `i`'s ray as a [`TravRay`], for the slab test of one ray: the lane's values (the
    /// same bits `TravRay::with_inv` gives).
    #[inline(always)]
    fn trav(&self, i: usize) -> TravRay {
        let lane = |v: &[[f32; PACKET]; 3]| [v[0][i], v[1][i], v[2][i]];
        let (sg, inv) = (self.signs[i], lane(&self.inv));
        TravRay {
            org_near: lane(&self.org_near),
            org_far: lane(&self.org_far),
            inv,
            near: [sg as usize & 1, (sg as usize >> 1) & 1, (sg as usize >> 2) & 1],
            needs_nan_guard: !inv.iter().all(|v| v.is_finite()),
            signs: sg,
        }
    }

    /// The lanes of `mask` whose `t_max` is not below `t` (all of them where `t` is NaN), and
    /// the greatest `t_max` among them (-inf for none).
    #[inline(always)]
    fn reaching<const AVX2: bool>(&self, mask: Mask, t: f32) -> (Mask, f32) {
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            use std::arch::x86_64::*;
            // SAFETY: AVX2 = true only inside the `_avx2` traversals; `RayLanes` is 32-byte
            // aligned and each row PACKET (a multiple of 8) lanes.
            return unsafe {
                let tv = _mm256_set1_ps(t);
                let bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
                let mut m: Mask = 0;
                let mut hi = _mm256_set1_ps(f32::NEG_INFINITY);
                for h in 0..PACKET / 8 {
                    let tm = _mm256_load_ps(self.t_max.as_ptr().add(8 * h));
                    let sel =
                        _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32((mask >> (8 * h)) as i32), bit), bit);
                    let keep = _mm256_and_ps(_mm256_cmp_ps::<_CMP_NLT_UQ>(tm, tv), _mm256_castsi256_ps(sel));
                    m |= (_mm256_movemask_ps(keep) as u8 as Mask) << (8 * h);
                    hi = _mm256_max_ps(hi, _mm256_blendv_ps(_mm256_set1_ps(f32::NEG_INFINITY), tm, keep));
                }
                let q = _mm_max_ps(_mm256_castps256_ps128(hi), _mm256_extractf128_ps::<1>(hi));
                let q = _mm_max_ps(q, _mm_movehl_ps(q, q));
                let q = _mm_max_ss(q, _mm_shuffle_ps::<0b01>(q, q));
                (m, _mm_cvtss_f32(q))
            };
        }
        let (mut out, mut hi) = (0, f32::NEG_INFINITY);
        let mut m = mask;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            if !(self.t_max[i] < t) {
                out |= 1 << i;
                hi = hi.max(self.t_max[i]);
            }
        }
        (out, hi)
    }

    /// The least `t_min` and greatest `t_max` of the lanes in `mask`.
    #[inline(always)]
    fn t_bounds(&self, mask: Mask) -> (f32, f32) {
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let mut m = mask;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            (lo, hi) = (lo.min(self.t_min[i]), hi.max(self.t_max[i]));
        }
        (lo, hi)
    }

    /// Lane `i`: the ray of `tr` on `[t_min, t_max]`.
    #[inline(always)]
    #[cfg(test)]
    fn set(&mut self, i: usize, tr: &TravRay, t_min: f32, t_max: f32) {
        for a in 0..3 {
            (self.org_near[a][i], self.org_far[a][i], self.inv[a][i]) = (tr.org_near[a], tr.org_far[a], tr.inv[a]);
        }
        (self.t_min[i], self.t_max[i]) = (t_min, t_max);
        self.signs[i] = tr.signs;
    }

    /// Which rays of the lanes hit child `k` of `n` (near planes per `near`, shared by every
    /// lane): each lane computes exactly what [`TravRay::test8`] computes for its ray, in the
    /// same order, so the mask is the rays' own single-ray masks for that child. Lane groups
    /// holding none of `rays` are skipped (their bits are 0; with 64-ray packets, any-hit
    /// packets thin out: the sphere's AO rays 0.95–0.97 of the time, Sponza's shadow rays 0.974).
    #[inline(always)]
    fn test_child(&self, n: &Node8, k: usize, near: [usize; 3], rays: Mask) -> Mask {
        let mut mask = 0;
        for q in 0..PACKET / 4 {
            if (rays >> (4 * q)) & 0xF == 0 {
                continue;
            }
            let r = q * 4..q * 4 + 4;
            let mut tn = Vec4::from_slice(&self.t_min[r.clone()]);
            let mut tf = Vec4::from_slice(&self.t_max[r.clone()]);
            for (a, &na) in near.iter().enumerate() {
                let np = Vec4::splat(n.b[a][na & 1][k]);
                let fp = Vec4::splat(n.b[a][(na & 1) ^ 1][k]);
                let inv = Vec4::from_slice(&self.inv[a][r.clone()]);
                let t0 = (np - Vec4::from_slice(&self.org_near[a][r.clone()])) * inv;
                let t1 = (fp - Vec4::from_slice(&self.org_far[a][r.clone()])) * inv;
                tn = Vec4::select(t0.cmpgt(tn), t0, tn);
                tf = Vec4::select(t1.cmplt(tf), t1, tf);
            }
            mask |= Mask::from(tn.cmple(tf).bitmask()) << (q * 4);
        }
        mask
    }

    /// [`RayLanes::test_child`] in 8-lane AVX2 operations; the same mask.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn test_child_avx2(&self, n: &Node8, k: usize, near: [usize; 3], rays: Mask) -> Mask {
        use std::arch::x86_64::*;
        let mut mask = 0;
        for h in 0..PACKET / 8 {
            if (rays >> (8 * h)) & 0xFF == 0 {
                continue;
            }
            // SAFETY: `RayLanes` is 32-byte aligned and every row PACKET (a multiple of 8)
            // lanes, so each 8-lane group starts on a 32-byte boundary.
            unsafe {
                let mut tn = _mm256_load_ps(self.t_min.as_ptr().add(8 * h));
                let mut tf = _mm256_load_ps(self.t_max.as_ptr().add(8 * h));
                for (a, &na) in near.iter().enumerate() {
                    let np = _mm256_set1_ps(n.b[a][na][k]);
                    let fp = _mm256_set1_ps(n.b[a][1 - na][k]);
                    let inv = _mm256_load_ps(self.inv[a].as_ptr().add(8 * h));
                    let t0 =
                        _mm256_mul_ps(_mm256_sub_ps(np, _mm256_load_ps(self.org_near[a].as_ptr().add(8 * h))), inv);
                    let t1 = _mm256_mul_ps(_mm256_sub_ps(fp, _mm256_load_ps(self.org_far[a].as_ptr().add(8 * h))), inv);
                    tn = _mm256_max_ps(t0, tn);
                    tf = _mm256_min_ps(t1, tf);
                }
                mask |= (_mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u8 as Mask) << (8 * h);
            }
        }
        mask
    }

    /// [`RayLanes::test_child_avx2`] for lanes that all have the shifted origins `on`, `of`
    /// (a camera packet): each plane's distance from the origin is formed once, not per lane;
    /// the same operations on the same values, so the same mask.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn test_child_same_org_avx2(
        &self,
        n: &Node8,
        k: usize,
        near: [usize; 3],
        on: [f32; 3],
        of: [f32; 3],
        rays: Mask,
    ) -> Mask {
        use std::arch::x86_64::*;
        // Element by element, not with array `map` (see `Tri4::candidates8_avx2`).
        let dn = |a: usize| _mm256_set1_ps(n.b[a][near[a]][k] - on[a]);
        let df = |a: usize| _mm256_set1_ps(n.b[a][1 - near[a]][k] - of[a]);
        let (dn, df) = ([dn(0), dn(1), dn(2)], [df(0), df(1), df(2)]);
        let mut mask = 0;
        for h in 0..PACKET / 8 {
            if (rays >> (8 * h)) & 0xFF == 0 {
                continue;
            }
            // SAFETY: as in `test_child_avx2`.
            unsafe {
                let mut tn = _mm256_load_ps(self.t_min.as_ptr().add(8 * h));
                let mut tf = _mm256_load_ps(self.t_max.as_ptr().add(8 * h));
                for a in 0..3 {
                    let inv = _mm256_load_ps(self.inv[a].as_ptr().add(8 * h));
                    tn = _mm256_max_ps(_mm256_mul_ps(dn[a], inv), tn);
                    tf = _mm256_min_ps(_mm256_mul_ps(df[a], inv), tf);
                }
                mask |= (_mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u8 as Mask) << (8 * h);
            }
        }
        mask
    }

    /// [`RayLanes::test_child_avx2`] in 16-lane AVX-512 operations; the same mask.
    ///
    /// # Safety
    /// The CPU must support AVX-512 F.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
    #[inline]
    unsafe fn test_child_avx512(&self, n: &Node8, k: usize, near: [usize; 3], rays: Mask) -> Mask {
        use std::arch::x86_64::*;
        let mut mask = 0;
        for h in 0..PACKET / 16 {
            if (rays >> (16 * h)) & 0xFFFF == 0 {
                continue;
            }
            // SAFETY: every row is PACKET (a multiple of 16) lanes, read unaligned.
            unsafe {
                let mut tn = _mm512_loadu_ps(self.t_min.as_ptr().add(16 * h));
                let mut tf = _mm512_loadu_ps(self.t_max.as_ptr().add(16 * h));
                for (a, &na) in near.iter().enumerate() {
                    let np = _mm512_set1_ps(n.b[a][na][k]);
                    let fp = _mm512_set1_ps(n.b[a][1 - na][k]);
                    let inv = _mm512_loadu_ps(self.inv[a].as_ptr().add(16 * h));
                    let t0 =
                        _mm512_mul_ps(_mm512_sub_ps(np, _mm512_loadu_ps(self.org_near[a].as_ptr().add(16 * h))), inv);
                    let t1 =
                        _mm512_mul_ps(_mm512_sub_ps(fp, _mm512_loadu_ps(self.org_far[a].as_ptr().add(16 * h))), inv);
                    tn = _mm512_max_ps(t0, tn);
                    tf = _mm512_min_ps(t1, tf);
                }
                mask |= Mask::from(_mm512_cmp_ps_mask::<_CMP_LE_OQ>(tn, tf)) << (16 * h);
            }
        }
        mask
    }

    /// The per-ray node test ([`TravRay::test8`] of each ray of `rays`, all of one direction
    /// octant and needing no NaN guard: `near` their near planes) two rays an instruction:
    /// lanes 0–7 one ray against the eight children, lanes 8–15 the next (the last ray alone
    /// fills both halves), each lane with exactly `test8`'s operations on the ray's lanes, so
    /// the same hits. Returns the rays hitting each child, and the bits of the children some
    /// ray hits.
    ///
    /// # Safety
    /// The CPU must support AVX-512 F, VL and DQ.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
    #[inline]
    unsafe fn test_pairs_avx512(&self, n: &Node8, near: [usize; 3], rays: Mask) -> ([Mask; WIDTH], u32) {
        use std::arch::x86_64::*;
        // SAFETY: `Node8` is 64-byte aligned, each `[f32; 8]` 32-byte aligned in it.
        let plane = |a: usize, s: usize| unsafe { _mm512_broadcast_f32x8(_mm256_load_ps(n.b[a][s].as_ptr())) };
        let np = [plane(0, near[0]), plane(1, near[1]), plane(2, near[2])];
        let fp = [plane(0, 1 - near[0]), plane(1, 1 - near[1]), plane(2, 1 - near[2])];
        let mut acc = _mm512_setzero_si512();
        let mut m = rays;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            // The next ray, or `i` again in the upper half where `i` is the last.
            let j = if m == 0 { i } else { m.trailing_zeros() as usize };
            m &= !(1 << j);
            let sel = |x: &[f32; PACKET]| _mm512_mask_mov_ps(_mm512_set1_ps(x[i]), 0xFF00, _mm512_set1_ps(x[j]));
            let mut tn = sel(&self.t_min);
            let mut tf = sel(&self.t_max);
            for a in 0..3 {
                let inv = sel(&self.inv[a]);
                let t0 = _mm512_mul_ps(_mm512_sub_ps(np[a], sel(&self.org_near[a])), inv);
                let t1 = _mm512_mul_ps(_mm512_sub_ps(fp[a], sel(&self.org_far[a])), inv);
                tn = _mm512_max_ps(t0, tn);
                tf = _mm512_min_ps(t1, tf);
            }
            let hit = _mm512_cmp_ps_mask::<_CMP_LE_OQ>(tn, tf);
            let (hi, hj) = (hit as u8, (hit >> 8) as u8);
            acc = _mm512_mask_or_epi64(acc, hi, acc, _mm512_set1_epi64((1u64 << i) as i64));
            acc = _mm512_mask_or_epi64(acc, hj, acc, _mm512_set1_epi64((1u64 << j) as i64));
        }
        let mut child_rays = [0 as Mask; WIDTH];
        // SAFETY: eight u64, an unaligned store.
        unsafe { _mm512_storeu_si512(child_rays.as_mut_ptr().cast(), acc) };
        (child_rays, u32::from(_mm512_test_epi64_mask(acc, acc)))
    }

    /// The per-ray node test ([`TravRay::test8`] of each ray of `rays`, all of one direction
    /// octant and needing no NaN guard: `near` their near planes) one ray an 8-lane AVX2
    /// instruction, a lane per child, with the node's planes loaded once for all the rays and
    /// each ray's hits ORed into the children's ray masks in vector registers: each lane with
    /// exactly `test8_avx2`'s operations on the ray's lanes, so the same hits. Returns the rays
    /// hitting each child, and the bits of the children some ray hits.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn test_rays_avx2(&self, n: &Node8, near: [usize; 3], rays: Mask) -> ([Mask; WIDTH], u32) {
        use std::arch::x86_64::*;
        // SAFETY: `Node8` is 64-byte aligned, each `[f32; 8]` 32-byte aligned in it.
        let plane = |a: usize, s: usize| unsafe { _mm256_load_ps(n.b[a][s].as_ptr()) };
        let np = [plane(0, near[0]), plane(1, near[1]), plane(2, near[2])];
        let fp = [plane(0, 1 - near[0]), plane(1, 1 - near[1]), plane(2, 1 - near[2])];
        let (mut lo, mut hi) = (_mm256_setzero_si256(), _mm256_setzero_si256());
        let mut m = rays;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            let b = |x: &[f32; PACKET]| _mm256_set1_ps(x[i]);
            let mut tn = b(&self.t_min);
            let mut tf = b(&self.t_max);
            for a in 0..3 {
                let inv = b(&self.inv[a]);
                let t0 = _mm256_mul_ps(_mm256_sub_ps(np[a], b(&self.org_near[a])), inv);
                let t1 = _mm256_mul_ps(_mm256_sub_ps(fp[a], b(&self.org_far[a])), inv);
                tn = _mm256_max_ps(t0, tn);
                tf = _mm256_min_ps(t1, tf);
            }
            let hit = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf));
            let bit = _mm256_set1_epi64x((1u64 << i) as i64);
            let h0 = _mm256_cvtepi32_epi64(_mm256_castsi256_si128(hit));
            let h1 = _mm256_cvtepi32_epi64(_mm256_extracti128_si256::<1>(hit));
            lo = _mm256_or_si256(lo, _mm256_and_si256(h0, bit));
            hi = _mm256_or_si256(hi, _mm256_and_si256(h1, bit));
        }
        let mut child_rays = [0 as Mask; WIDTH];
        // SAFETY: eight u64, two unaligned stores of four.
        unsafe {
            _mm256_storeu_si256(child_rays.as_mut_ptr().cast(), lo);
            _mm256_storeu_si256(child_rays.as_mut_ptr().add(4).cast(), hi);
        }
        let zero = _mm256_setzero_si256();
        let none = |v: __m256i| _mm256_movemask_pd(_mm256_castsi256_pd(_mm256_cmpeq_epi64(v, zero))) as u32;
        (child_rays, !(none(lo) | none(hi) << 4) & 0xFF)
    }

    /// [`RayLanes::test_child_same_org_avx2`] in 16-lane AVX-512 operations; the same mask.
    ///
    /// # Safety
    /// The CPU must support AVX-512 F.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
    #[inline]
    unsafe fn test_child_same_org_avx512(
        &self,
        n: &Node8,
        k: usize,
        near: [usize; 3],
        on: [f32; 3],
        of: [f32; 3],
        rays: Mask,
    ) -> Mask {
        use std::arch::x86_64::*;
        let dn = |a: usize| _mm512_set1_ps(n.b[a][near[a]][k] - on[a]);
        let df = |a: usize| _mm512_set1_ps(n.b[a][1 - near[a]][k] - of[a]);
        let (dn, df) = ([dn(0), dn(1), dn(2)], [df(0), df(1), df(2)]);
        let mut mask = 0;
        for h in 0..PACKET / 16 {
            if (rays >> (16 * h)) & 0xFFFF == 0 {
                continue;
            }
            // SAFETY: as in `test_child_avx512`.
            unsafe {
                let mut tn = _mm512_loadu_ps(self.t_min.as_ptr().add(16 * h));
                let mut tf = _mm512_loadu_ps(self.t_max.as_ptr().add(16 * h));
                for a in 0..3 {
                    let inv = _mm512_loadu_ps(self.inv[a].as_ptr().add(16 * h));
                    tn = _mm512_max_ps(_mm512_mul_ps(dn[a], inv), tn);
                    tf = _mm512_min_ps(_mm512_mul_ps(df[a], inv), tf);
                }
                mask |= Mask::from(_mm512_cmp_ps_mask::<_CMP_LE_OQ>(tn, tf)) << (16 * h);
            }
        }
        mask
    }
}

impl Packet {
    /// No rays yet (a function, not a constant: `tr_built` is a `Cell`).
    fn empty() -> Packet {
        Packet {
            tr: std::cell::UnsafeCell::new([const { MaybeUninit::uninit() }; PACKET]),
            tr_built: std::cell::Cell::new(0),
            lanes: RayLanes::EMPTY,
            space: SpaceLanes::EMPTY,
            valid: 0,
            ia: None,
            t_min_lo: f32::INFINITY,
            t_max_hi: f32::NEG_INFINITY,
            hint: RecordHint { addr: [0; 2], size: [0; 2] },
        }
    }

    /// No rays. Lanes keep what earlier packets wrote: every read of a lane is of a ray in
    /// `valid` (set up afresh) or masked by `valid`.
    #[inline(always)]
    fn clear(&mut self) {
        self.valid = 0;
        self.tr_built.set(0);
        self.space.by_axes = [0; 6];
        self.ia = None;
        (self.t_min_lo, self.t_max_hi) = (f32::INFINITY, f32::NEG_INFINITY);
        self.hint = RecordHint::default();
    }

    /// The bundle bound of the rays in `valid`, which share the direction signs `sign` (bit
    /// a: axis a negative) and need no NaN guard, and their interval bounds.
    #[inline(always)]
    fn set_bundle(&mut self, sign: u32) {
        let l = &self.lanes;
        let (mut near_lo, mut near_hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        let (mut far_lo, mut far_hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        let (mut inv_lo, mut inv_hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        let mut m = self.valid;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            for a in 0..3 {
                (near_lo[a], near_hi[a]) = (near_lo[a].min(l.org_near[a][i]), near_hi[a].max(l.org_near[a][i]));
                (far_lo[a], far_hi[a]) = (far_lo[a].min(l.org_far[a][i]), far_hi[a].max(l.org_far[a][i]));
                (inv_lo[a], inv_hi[a]) = (inv_lo[a].min(l.inv[a][i]), inv_hi[a].max(l.inv[a][i]));
            }
        }
        let near = [sign as usize & 1, (sign as usize >> 1) & 1, (sign as usize >> 2) & 1];
        self.ia = Some(IaBundle::new([near_lo, near_hi, far_lo, far_hi, inv_lo, inv_hi], near));
        (self.t_min_lo, self.t_max_hi) = self.lanes.t_bounds(self.valid);
    }
}

/// Active rays from which a packet tests a node once for all of them
/// ([`IaBundle::test8`], about three single-ray tests' work) rather than ray by ray.
const IA_MIN_RAYS: u32 = 3;

/// [`IA_MIN_RAYS`] at a node of an any-hit packet. Its rays spread more (ambient-occlusion
/// rays from a block's points): the bound is loose, and the children it lets through are each
/// tested on all the lanes; ray by ray pays below more rays (AO rays +5 % on the bunny and
/// the 1M-triangle sphere at 9 against 3, primary rays 4–8 % slower at 9: kept at 3 for them).
const IA_MIN_RAYS_ANY: u32 = 9;

/// [`IA_MIN_RAYS_ANY`] for the spread rays of an AO packet (not a coherent shadow packet)
/// under AVX2 alone, where the rays below it test a node one an instruction with the node's
/// planes held in registers ([`RayLanes::test_rays_avx2`]). Measured in process (one thread,
/// Zen 3) against 9: AO rays 0.95 of the time on the 1M sphere (23 of 30 rounds faster),
/// 0.97 on Sponza, 1.00 on the bunny; on the sphere 17 measured 0.98 and 1.02 against 9, and
/// 21, 33 and 41 within 3 % of 25. Shadow packets keep 9 (25 measured 0.97 on the sphere, 1.04
/// on Sponza).
const IA_MIN_RAYS_SPREAD_AVX2: u32 = 25;

/// Bits of [`Entry::r`] for `a`; `n <= MAX_LEAF < 16` takes the top four.
const REF_BITS: u32 = 28;

impl Entry {
    #[inline(always)]
    fn new(a: u32, n: u32, t: f32) -> Self {
        Entry { r: a | n << REF_BITS, t }
    }

    #[inline(always)]
    fn a(self) -> u32 {
        self.r & ((1 << REF_BITS) - 1)
    }

    #[inline(always)]
    fn n(self) -> u32 {
        self.r >> REF_BITS
    }
}

impl Bvh {
    /// Builds the tree. Degenerate triangles (zero area, or any non-finite
    /// coordinate) can never be hit and are left out, so they cost nothing
    /// at trace time; [`Bvh::triangle_count`] counts only the kept ones.
    ///
    /// # Panics
    /// If `tris.len()` is 2^31 or more (prim ids break ties as signed 32-bit lanes).
    pub fn build(tris: &[[Vec3; 3]]) -> Bvh {
        // Prim ids are compared as signed 32-bit lanes on ties (`lanes_tri_avx2`).
        assert!(tris.len() <= i32::MAX as usize, "Bvh::build: more than 2^31 - 1 triangles");
        let isa = Isa::best();
        // Every triangle's reference written in place (a known length: no pieces to join), a
        // degenerate one marked by an empty box and dropped after.
        // Room from the start for the spatial splits' references (below), so that it never
        // moves (and leaves its huge pages).
        let room = |n: usize| n + (SPATIAL_BUDGET * n as f64) as usize;
        let mut refs: Vec<PrimRef> = super::pages::huge_vec(room(tris.len()));
        tris.par_iter()
            .enumerate()
            .map(|(i, t)| {
                let v = verts(t);
                if triangle::is_degenerate(&v) {
                    PrimRef::from_box([f32::INFINITY; 3], [f32::NEG_INFINITY; 3], 0)
                } else {
                    PrimRef::new(&v, i as u32)
                }
            })
            .collect_into_vec(&mut refs);
        // Kept triangles have finite coordinates, so a finite `lo`.
        refs.retain(|r| r.lo.x != f32::INFINITY);

        if refs.is_empty() {
            return Bvh {
                nodes: vec![Node8::EMPTY],
                blocks: Vec::new(),
                bounds: ([0.0; 3], [0.0; 3]),
                isa,
                input_count: tris.len(),
                tri_count: 0,
                node_count: 0,
            };
        }

        let scan_par = |refs: &[PrimRef]| {
            refs.par_iter()
                .fold(
                    || (Aabb::EMPTY, Aabb::EMPTY),
                    |(mut b, mut c), r| {
                        b.grow(r.lo(), r.hi());
                        c.grow_point(r.centroid2());
                        (b, c)
                    },
                )
                .reduce(|| (Aabb::EMPTY, Aabb::EMPTY), |a, b| (a.0.union(&b.0), a.1.union(&b.1)))
        };
        let (bounds, mut cbounds) = scan_par(&refs);

        // Badly boxed triangles become several references (`presplit`); `tri_count` counts
        // triangles, not references.
        let tri_count = refs.len();
        let grid = presplit::Grid::new(bounds.min.to_array(), bounds.max.to_array());
        let ref_box = |r: &PrimRef| (r.lo().to_array(), r.hi().to_array());
        let ref_tri = |r: &PrimRef| verts(&tris[r.idx() as usize]);
        let splits = presplit::plan(&grid, refs.len(), |i| ref_box(&refs[i]), |i| ref_tri(&refs[i]));
        if splits.iter().any(|&s| s > 0) {
            // Few triangles are cut (a fraction of the mesh): one sequential pass.
            let extra: usize = splits.iter().map(|&s| s as usize).sum();
            let mut cut = super::pages::huge_vec(room(refs.len() + extra));
            let mut boxes = Vec::new();
            for (r, &s) in refs.iter().zip(&splits) {
                if s == 0 {
                    cut.push(*r);
                    continue;
                }
                boxes.clear();
                presplit::cut(&grid, &ref_tri(r), ref_box(r), s, &mut boxes);
                cut.extend(boxes.iter().map(|&(lo, hi)| PrimRef::from_box(lo, hi, r.idx())));
            }
            refs = cut;
            // The pieces' boxes lie in the triangles' (`bounds` holds); their centres moved.
            cbounds = scan_par(&refs).1;
        }

        // SAH areas are computed on extents scaled to the scene, so huge
        // scenes (1e30) don't overflow and tiny ones (1e-30) don't underflow.
        let ext = (bounds.max - bounds.min).max_element();
        let area_scale = if ext > 0.0 && ext.is_finite() && (1.0 / ext).is_finite() { 1.0 / ext } else { 1.0 };
        // Room for the spatial splits' extra references (`SPATIAL_BUDGET`): the tree is built
        // over `refs[..n]` with the rest free; a subtree's slice ends in its share of the
        // free room, and leaves refer to where their references lie (the free slots between
        // are never read).
        let n = refs.len();
        let cap = room(n);
        refs.resize(cap, refs[0]);
        let ctx = Ctx { area_scale, tris, spatial_area: SPATIAL_OVERLAP * bounds.half_area(area_scale) };

        let (root, sub) = build_par(&mut refs, &Span { n, base: 0, bounds, cb: cbounds, depth: 0 }, &ctx);
        let mut build_pairs = vec![[Node::EMPTY; 2]];
        let root = flatten(root, sub, &mut build_pairs);

        // The blocks' count is at most the leaves' ceil(n / 4) (less where a leaf held pieces of one
        // triangle); the nodes' capacity is a guess (a wide node opens up to seven binary ones).
        let leaf_blocks = |n: &Node| if n.is_leaf() { n.n.div_ceil(4) as usize } else { 0 };
        let max_blocks = leaf_blocks(&root) + build_pairs[1..].iter().flatten().map(leaf_blocks).sum::<usize>();
        let mut c = Collapse {
            pairs: &build_pairs,
            refs: &refs,
            tris,
            nodes: super::pages::huge_vec(build_pairs.len() / 2 + 1),
            blocks: super::pages::huge_vec(max_blocks),
            leaves: 0,
        };
        c.node(&[root]);
        let (mut nodes, mut blocks, leaves) = (c.nodes, c.blocks, c.leaves);
        super::pages::shrink(&mut nodes);
        super::pages::shrink(&mut blocks);
        // Stack entries pack node and block indices into REF_BITS bits (2^28 blocks: 1G
        // triangles).
        assert!(nodes.len().max(blocks.len()) < 1 << REF_BITS, "Bvh::build: too many triangles for 28-bit refs");
        let node_count = nodes.len() + leaves;
        Bvh {
            nodes,
            blocks,
            bounds: (bounds.min.to_array(), bounds.max.to_array()),
            isa,
            input_count: tris.len(),
            tri_count,
            node_count,
        }
    }

    /// The instruction set traversal uses.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Traverses with `isa` from now on (for tests and measurements: results are identical).
    ///
    /// # Panics
    /// If the CPU lacks `isa`.
    pub fn set_isa(&mut self, isa: Isa) {
        assert!(Isa::available().contains(&isa), "{isa:?} is not available on this CPU");
        self.isa = isa;
    }

    /// Closest hit with `t_min < t < t_max` (in units of `ray.dir`).
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<TriHit> {
        self.intersect_isa(self.isa, ray, t_min, t_max)
    }

    /// [`Bvh::intersect`] on the instruction set `isa` (for tests: every ISA agrees).
    #[doc(hidden)]
    #[inline]
    pub fn intersect_isa(&self, isa: Isa, ray: &Ray, t_min: f32, t_max: f32) -> Option<TriHit> {
        let (prim, h) = self.dispatch::<false>(isa, ray, t_min, t_max)?;
        Some(TriHit { t: h.t, prim, u: h.u, v: h.v })
    }

    /// Whether anything is hit with `t_min < t < t_max`; stops at the first
    /// hit found.
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_min: f32, t_max: f32) -> bool {
        self.occluded_isa(self.isa, ray, t_min, t_max)
    }

    /// [`Bvh::occluded`] on the instruction set `isa`.
    #[doc(hidden)]
    #[inline]
    pub fn occluded_isa(&self, isa: Isa, ray: &Ray, t_min: f32, t_max: f32) -> bool {
        self.dispatch::<true>(isa, ray, t_min, t_max).is_some()
    }

    /// Closest hits of up to [`PACKET`] rays traced together: `out[i]` is exactly what
    /// [`Bvh::intersect`] returns for `rays[i]` on `(t_min[i], t_max[i])` (the traversal is
    /// shared, the tests per ray; see [`Bvh::intersect`] for why the order of visits cannot
    /// change a result). Worth it for coherent rays (camera rays of a pixel block), whose
    /// shared node fetches it amortises.
    ///
    /// # Panics
    /// If the slices' lengths differ or exceed [`PACKET`].
    pub fn intersect_packet(&self, rays: &[Ray], t_min: &[f32], t_max: &[f32], out: &mut [Option<TriHit>]) {
        self.intersect_packet_isa(self.isa, rays, t_min, t_max, out)
    }

    /// [`Bvh::intersect_packet`] on the instruction set `isa`.
    #[doc(hidden)]
    pub fn intersect_packet_isa(
        &self,
        isa: Isa,
        rays: &[Ray],
        t_min: &[f32],
        t_max: &[f32],
        out: &mut [Option<TriHit>],
    ) {
        let n = rays.len();
        assert!(n <= PACKET && t_min.len() == n && t_max.len() == n && out.len() == n, "Bvh::intersect_packet");
        self.intersect_rays_isa(isa, &RayPacket::from_rays(rays, t_min, t_max), out, RecordHint::default())
    }

    /// [`Bvh::intersect_packet`] of the rays of a [`RayPacket`]: `out[i]` for lane `i`.
    ///
    /// # Panics
    /// If `out` is shorter than the packet.
    pub fn intersect_rays(&self, rays: &RayPacket, out: &mut [Option<TriHit>]) {
        self.intersect_rays_isa(self.isa, rays, out, RecordHint::default())
    }

    /// [`Bvh::intersect_rays`], requesting the hit triangles' entries of `hint` into the cache
    /// during the traversal: the same hits.
    pub fn intersect_rays_hinted(&self, rays: &RayPacket, out: &mut [Option<TriHit>], hint: RecordHint) {
        self.intersect_rays_isa(self.isa, rays, out, hint)
    }

    /// [`Bvh::intersect_rays_hinted`] with the hits in lanes: bit `i` of `out.found` set where
    /// ray `i` hits, and then lane `i` of `t`, `prim`, `u` and `v` holds exactly the fields of
    /// its [`TriHit`]; other lanes hold anything.
    pub fn intersect_lanes_hinted(&self, rays: &RayPacket, out: &mut TriLanes, hint: RecordHint) {
        self.intersect_lanes_isa(self.isa, rays, out, hint)
    }

    fn intersect_lanes_isa(&self, isa: Isa, rays: &RayPacket, out: &mut TriLanes, hint: RecordHint) {
        out.found = 0;
        self.intersect_best(isa, rays, hint, |best, t_max| {
            (out.found, out.prim, out.u, out.v, out.t) = (best.found, best.prim, best.u, best.v, *t_max);
        });
    }

    fn intersect_rays_isa(&self, isa: Isa, rays: &RayPacket, out: &mut [Option<TriHit>], hint: RecordHint) {
        let out = &mut out[..rays.len];
        out.fill(None);
        self.intersect_best(isa, rays, hint, |best, t_max| {
            for (i, o) in out.iter_mut().enumerate() {
                *o = best.get(i, t_max[i]).map(|(prim, h)| TriHit { t: h.t, prim, u: h.u, v: h.v });
            }
        });
    }

    /// The closest-hit packet traversal: `f` is given the rays' best hits and their `t_max`
    /// lanes (a found lane's `t`); it is not called where no ray can hit anything.
    #[inline(always)]
    fn intersect_best(&self, isa: Isa, rays: &RayPacket, hint: RecordHint, f: impl FnOnce(&BestLanes, &[f32; PACKET])) {
        if self.tri_count == 0 {
            return;
        }
        // Only the rays that can hit anything (see `cull_packet`) are set up.
        let enter = self.cull_packet(isa, rays);
        if enter == 0 {
            return;
        }
        // Camera rays of a block share their origin and mostly their signs: one bundle.
        with_packet(|p| {
            let (guard, _) = self.set_up_packet(isa, rays, enter, p);
            if p.valid == 0 {
                return;
            }
            p.hint = hint;
            // The NaN guard is a no-op on rays that don't need it, so one packet-wide choice
            // changes no result.
            let mut best = BestLanes::NONE;
            match (isa, guard) {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: the CPU has AVX-512 (F, VL, BW, DQ) and AVX2: checked here.
                (Isa::Avx512, false) if Isa::Avx512.detected() => unsafe { self.packet_avx512::<false>(p, &mut best) },
                #[cfg(target_arch = "x86_64")]
                (Isa::Avx512, true) if Isa::Avx512.detected() => unsafe { self.packet_avx512::<true>(p, &mut best) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: the CPU has AVX2: checked here, once per process (std caches it).
                (Isa::Avx2, false) if std::is_x86_feature_detected!("avx2") => unsafe {
                    self.packet_avx2::<false>(p, &mut best)
                },
                #[cfg(target_arch = "x86_64")]
                (Isa::Avx2, true) if std::is_x86_feature_detected!("avx2") => unsafe {
                    self.packet_avx2::<true>(p, &mut best)
                },
                (_, false) => self.packet_baseline::<false>(p, &mut best),
                (_, true) => self.packet_baseline::<true>(p, &mut best),
            }
            f(&best, &p.lanes.t_max);
        })
    }

    /// Occlusion of the rays of `rays` in `active` (bit `i`: lane `i`) traced together: bit
    /// `i` of the result is exactly what [`Bvh::occluded`] returns for ray `i` on its interval.
    /// The rays may start anywhere; where their direction components share signs (shadow
    /// rays of a pixel block towards one light) interior nodes are tested once for the whole
    /// packet, conservatively ([`IaBundle`]), each child it hits against all the rays' lanes
    /// at once (each lane exactly its ray's own box test), and each ray runs its own triangle
    /// tests, so that it finds a hit exactly when it would alone (any hit in the interval:
    /// the order of visits cannot change the answer).
    pub fn occluded_packet(&self, rays: &RayPacket, active: Mask) -> Mask {
        self.occluded_packet_isa(self.isa, rays, active, false)
    }

    /// [`Bvh::occluded_packet`] for rays that converge (shadow rays of a pixel block towards
    /// one light; Embree's "coherent" context): the same answers, bit for bit, but a leaf that
    /// many of the rays reach is tested triangle by triangle against their lanes, as closest-hit
    /// camera packets test theirs ([`Bvh::leaf_lanes`]). Rays that spread (ambient occlusion)
    /// reach leaves a few at a time, where that costs more than it saves (measured: Sponza's
    /// shadow rays +6–8 %, its AO rays −3 %).
    pub fn occluded_packet_coherent(&self, rays: &RayPacket, active: Mask) -> Mask {
        self.occluded_packet_isa(self.isa, rays, active, true)
    }

    /// [`Bvh::occluded_packet`] (or `_coherent`) on the instruction set `isa`.
    #[doc(hidden)]
    pub fn occluded_packet_isa(&self, isa: Isa, rays: &RayPacket, active: Mask, coherent: bool) -> Mask {
        if coherent {
            self.occluded_packet_with::<true>(isa, rays, active)
        } else {
            self.occluded_packet_with::<false>(isa, rays, active)
        }
    }

    #[inline(always)]
    fn occluded_packet_with<const COHERENT: bool>(&self, isa: Isa, rays: &RayPacket, active: Mask) -> Mask {
        if self.tri_count == 0 {
            return 0;
        }
        let enter = self.cull_packet(isa, rays) & active;
        if enter == 0 {
            return 0;
        }
        with_packet(|p| {
            let (guard, by_sign) = self.set_up_packet(isa, rays, enter, p);
            if p.valid == 0 {
                return 0;
            }
            if p.ia.is_some() {
                return self.occ_dispatch::<COHERENT>(isa, guard, p);
            }
            // Rays of mixed direction signs: each group that shares signs goes down the tree as one
            // packet with its bundle bound (ambient-occlusion rays of one point fall into the
            // octants of their hemisphere); rays of groups too small for the bound, and every ray
            // where some needs the NaN guard, go together with per-ray tests.
            let all = p.valid;
            let (mut rest, mut hit): (Mask, Mask) = (0, 0);
            for (sign, &group) in by_sign.iter().enumerate() {
                if group.count_ones() < IA_MIN_RAYS || guard {
                    rest |= group;
                    continue;
                }
                p.valid = group;
                p.set_bundle(sign as u32);
                hit |= self.occ_dispatch::<COHERENT>(isa, guard, p);
            }
            if rest != 0 {
                p.valid = rest;
                p.ia = None;
                let (lo, hi) = p.lanes.t_bounds(rest);
                (p.t_min_lo, p.t_max_hi) = (lo, hi);
                hit |= self.occ_dispatch::<COHERENT>(isa, guard, p);
            }
            hit & all
        })
    }

    /// The per-ray state of the rays `enter` of a packet (those that can hit anything), with
    /// the bundle bound where they all share direction signs and need no NaN guard; also
    /// whether some needs the guard, and the rays by direction signs (bit i of `by_sign[s]`:
    /// ray i has signs s). Written into `p` (an empty packet; set up in place, since a packet
    /// is kilobytes), whose `valid` stays 0 where no ray can be set up.
    #[inline(always)]
    fn set_up_packet(&self, isa: Isa, rays: &RayPacket, enter: Mask, p: &mut Packet) -> (bool, [Mask; 8]) {
        #[cfg(target_arch = "x86_64")]
        if isa == Isa::Avx512 && isa.detected() {
            /// # Safety
            /// The CPU must support AVX2 and AVX-512 F, VL, BW and DQ.
            #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
            unsafe fn avx512(bvh: &Bvh, rays: &RayPacket, enter: Mask, p: &mut Packet) -> (bool, [Mask; 8]) {
                bvh.set_up_lanes(rays, enter, p)
            }
            // SAFETY: the CPU supports them.
            return unsafe { avx512(self, rays, enter, p) };
        }
        #[cfg(target_arch = "x86_64")]
        if isa == Isa::Avx2 && std::is_x86_feature_detected!("avx2") {
            /// # Safety
            /// The CPU must support AVX2.
            #[target_feature(enable = "avx2")]
            unsafe fn avx2(bvh: &Bvh, rays: &RayPacket, enter: Mask, p: &mut Packet) -> (bool, [Mask; 8]) {
                bvh.set_up_lanes(rays, enter, p)
            }
            // SAFETY: the CPU supports AVX2.
            return unsafe { avx2(self, rays, enter, p) };
        }
        let _ = isa;
        self.set_up_lanes(rays, enter, p)
    }

    /// The lane form of [`Bvh::set_up_packet`] (eight lanes an instruction under AVX2).
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // lanes of several arrays in step
    fn set_up_lanes(&self, rays: &RayPacket, enter: Mask, p: &mut Packet) -> (bool, [Mask; 8]) {
        // Every lane's constants at once (lanes outside `enter` too: they are never read),
        // by the operations of `RaySpace::with_inv`, `pad` and `TravRay::with_inv`: 1/d, the
        // pad and the shifted origins straight into the slab-test lanes, the triangle test's
        // axes and shears, the direction signs.
        let (b0, b1) = (self.bounds.0, self.bounds.1);
        let max = |a: f32, b: f32| if a > b { a } else { b };
        let mut dz_ok = [false; PACKET];
        let mut nan = [false; PACKET];
        for j in 0..rays.len.div_ceil(8).min(PACKET / 8) * 8 {
            let o = [rays.org[0][j], rays.org[1][j], rays.org[2][j]];
            let d = [rays.dir[0][j], rays.dir[1][j], rays.dir[2][j]];
            let inv = d.map(|d| 1.0 / d);
            // `pad`: the farthest box plane's distance (any order of the max: the distances
            // are not NaN for the finite origins `enter` holds).
            let m: [f32; 3] = std::array::from_fn(|a| max((b0[a] - o[a]).abs(), (b1[a] - o[a]).abs()));
            let pad = PAD_ULPS * f32::EPSILON * max(max(m[0], m[1]), m[2]);
            for a in 0..3 {
                let s = pad.copysign(d[a]);
                (p.lanes.org_near[a][j], p.lanes.org_far[a][j], p.lanes.inv[a][j]) = (o[a] + s, o[a] - s, inv[a]);
            }
            (p.lanes.t_min[j], p.lanes.t_max[j]) = (rays.t_min[j], rays.t_max[j]);
            p.lanes.signs[j] = u32::from(d[0].is_sign_negative())
                | u32::from(d[1].is_sign_negative()) << 1
                | u32::from(d[2].is_sign_negative()) << 2;
            nan[j] = !(inv[0].is_finite() && inv[1].is_finite() && inv[2].is_finite());
            // `RaySpace::with_inv`: z the dominant axis, x and y the next two (swapped for a
            // negative z, keeping the winding), the shears d_x/d_z and d_y/d_z, 1/d_z.
            let ad = d.map(f32::abs);
            let z: u8 = if ad[0] >= ad[1] && ad[0] >= ad[2] {
                0
            } else if ad[1] >= ad[2] {
                1
            } else {
                2
            };
            let pick = |v: &[f32; 3], k: u8| {
                if k == 0 {
                    v[0]
                } else if k == 1 {
                    v[1]
                } else {
                    v[2]
                }
            };
            let dz = pick(&d, z);
            let (x, y) = ((z + 1) % 3, (z + 2) % 3);
            let (x, y) = if dz < 0.0 { (y, x) } else { (x, y) };
            dz_ok[j] = dz != 0.0;
            p.space.axes[j] = 2 * u32::from(z) + u32::from(dz < 0.0);
            let sp = &mut p.space;
            (sp.org[0][j], sp.org[1][j], sp.org[2][j]) = (pick(&o, x), pick(&o, y), pick(&o, z));
            (sp.shear[0][j], sp.shear[1][j], sp.shear[2][j]) = (pick(&d, x) / dz, pick(&d, y) / dz, pick(&inv, z));
        }
        let mut guard = false;
        // Rays by their direction signs (bit i of `by_sign[s]`: ray i has signs s).
        let mut by_sign: [Mask; 8] = [0; 8];
        // The bundle's bounds over all rays, for the common packet whose rays all share signs,
        // kept in registers (comparing against values just stored stalls on store forwarding).
        let (mut near_lo, mut near_hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        let (mut far_lo, mut far_hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        let (mut inv_lo, mut inv_hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        let (mut t_lo, mut t_hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let mut m = enter;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            // `RaySpace::with_inv` gives None for d_z = 0 (finiteness: `enter` holds).
            if !dz_ok[i] {
                continue;
            }
            // A ray's `RaySpace` and `TravRay` are not written out: where one ray is tested
            // alone, `SpaceLanes::ray` and `RayLanes::trav` read them back from its lanes.
            let lane = |v: &[[f32; PACKET]; 3]| Vec3A::new(v[0][i], v[1][i], v[2][i]);
            guard |= nan[i];
            by_sign[p.lanes.signs[i] as usize] |= 1 << i;
            p.space.by_axes[p.space.axes[i] as usize] |= 1 << i;
            let (on, of, inv) = (lane(&p.lanes.org_near), lane(&p.lanes.org_far), lane(&p.lanes.inv));
            (near_lo, near_hi) = (near_lo.min(on), near_hi.max(on));
            (far_lo, far_hi) = (far_lo.min(of), far_hi.max(of));
            (inv_lo, inv_hi) = (inv_lo.min(inv), inv_hi.max(inv));
            (t_lo, t_hi) = (t_lo.min(rays.t_min[i]), t_hi.max(rays.t_max[i]));
            p.valid |= 1 << i;
        }
        self.bundle_up(p, guard, by_sign, [near_lo, near_hi, far_lo, far_hi, inv_lo, inv_hi], (t_lo, t_hi))
    }

    /// The end of a packet's set-up: the bundle bound where all its rays share direction
    /// signs and need no NaN guard, and its interval bounds.
    #[inline(always)]
    fn bundle_up(
        &self,
        p: &mut Packet,
        guard: bool,
        by_sign: [Mask; 8],
        [near_lo, near_hi, far_lo, far_hi, inv_lo, inv_hi]: [Vec3A; 6],
        (t_lo, t_hi): (f32, f32),
    ) -> (bool, [Mask; 8]) {
        if p.valid == 0 {
            return (guard, by_sign);
        }
        let all = p.valid;
        if let Some(sign) = by_sign.iter().position(|&g| g == all).filter(|_| !guard && all.count_ones() >= IA_MIN_RAYS)
        {
            let near = [sign & 1, (sign >> 1) & 1, (sign >> 2) & 1];
            let b = [near_lo, near_hi, far_lo, far_hi, inv_lo, inv_hi].map(|v| v.to_array());
            p.ia = Some(IaBundle::new(b, near));
        }
        (p.t_min_lo, p.t_max_hi) = (t_lo, t_hi);
        (guard, by_sign)
    }

    /// [`Bvh::set_up_packet`] ray by ray with the scalar constructors: the reference the lane
    /// form is tested against.
    #[cfg(test)]
    fn set_up_packet_scalar(&self, rays: &RayPacket, enter: Mask, p: &mut Packet) -> (bool, [Mask; 8]) {
        let mut guard = false;
        // Rays by their direction signs (bit i of `by_sign[s]`: ray i has signs s).
        let mut by_sign: [Mask; 8] = [0; 8];
        // The bundle's bounds over all rays, for the common packet whose rays all share signs,
        // kept in registers (comparing against values just stored stalls on store forwarding).
        let (mut near_lo, mut near_hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        let (mut far_lo, mut far_hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        let (mut inv_lo, mut inv_hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        let (mut t_lo, mut t_hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let mut m = enter;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            let (o, d) = (Vec3A::from(rays.origin(i)), Vec3A::from(rays.dir(i)));
            let inv = Vec3A::ONE / d;
            let Some(rs) = RaySpace::with_inv(o, d, inv) else { continue };
            let pad = self.pad(o);
            let tr = TravRay::with_inv(o, d, inv, pad);
            guard |= tr.needs_nan_guard;
            by_sign[tr.signs as usize & 7] |= 1 << i;
            // The shifted origins exactly as `TravRay::with_inv` forms them.
            let s = Vec3A::splat(pad).copysign(d);
            let (on, of) = (o + s, o - s);
            (near_lo, near_hi) = (near_lo.min(on), near_hi.max(on));
            (far_lo, far_hi) = (far_lo.min(of), far_hi.max(of));
            (inv_lo, inv_hi) = (inv_lo.min(inv), inv_hi.max(inv));
            (t_lo, t_hi) = (t_lo.min(rays.t_min[i]), t_hi.max(rays.t_max[i]));
            p.lanes.set(i, &tr, rays.t_min[i], rays.t_max[i]);
            p.space.set(i, &rs);
            p.valid |= 1 << i;
        }
        self.bundle_up(p, guard, by_sign, [near_lo, near_hi, far_lo, far_hi, inv_lo, inv_hi], (t_lo, t_hi))
    }

    /// Which of the packet's rays `rays` enter each child of `node`, the children's entry
    /// distances where `NEAR` (for ordering; a lower bound of the rays'), and the bits of the
    /// children some ray enters (those whose `child_rays` are not empty). With a bundle bound
    /// and enough rays (`ia_min`: [`IA_MIN_RAYS`] with `NEAR`, i.e. closest hit; else
    /// [`IA_MIN_RAYS_ANY`] or [`IA_MIN_RAYS_SPREAD_AVX2`]):
    /// one conservative test for the whole packet, then each child it hits against all the
    /// rays' lanes at once (each lane exactly its ray's own test; sixteen lanes an instruction
    /// where `Z`, only inside the `_avx512` traversals); otherwise each ray's own test of the
    /// node. The rays come back in `child_rays`, the caller's array, written in place: returned
    /// by value, the array was written lane by lane and then copied with one 64-byte load,
    /// which waited for those stores to reach the cache (a failed store forward, the any-hit
    /// traversal's hottest instruction; in process the 1M sphere's AO rays 0.943 and 0.949 of
    /// the time, 17 of 20 and 21 of 24 rounds faster, Sponza's 0.933, the bunny's 0.99, the
    /// sphere's shadow rays 0.96, camera rays 0.97 on Sponza and 0.99 on the others).
    #[inline(always)]
    fn children<const GUARD: bool, const AVX2: bool, const Z: bool, const NEAR: bool>(
        &self,
        p: &Packet,
        node: &Node8,
        rays: Mask,
        t_max_hi: f32,
        ia_min: u32,
        child_rays: &mut [Mask; WIDTH],
    ) -> ([f32; WIDTH], u32) {
        *child_rays = [0; WIDTH];
        if let Some(ia) = p.ia.as_ref().filter(|_| rays.count_ones() >= ia_min) {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 = true only inside the `_avx2` traversals (as in `test8`).
            let (mut hit, t_near) = if AVX2 {
                unsafe { ia.test8_avx2::<NEAR>(node, p.t_min_lo, t_max_hi) }
            } else {
                ia.test8::<NEAR>(node, p.t_min_lo, t_max_hi)
            };
            #[cfg(not(target_arch = "x86_64"))]
            let (mut hit, t_near) = ia.test8::<NEAR>(node, p.t_min_lo, t_max_hi);
            let mut live = 0;
            while hit != 0 {
                let k = hit.trailing_zeros() as usize;
                hit &= hit - 1;
                #[cfg(target_arch = "x86_64")]
                // SAFETY: as above; Z = true only inside the `_avx512` traversals.
                let m = if Z && ia.same_org {
                    unsafe { p.lanes.test_child_same_org_avx512(node, k, ia.near, ia.near_lo, ia.far_lo, rays) }
                } else if Z {
                    unsafe { p.lanes.test_child_avx512(node, k, ia.near, rays) }
                } else if AVX2 && ia.same_org {
                    unsafe { p.lanes.test_child_same_org_avx2(node, k, ia.near, ia.near_lo, ia.far_lo, rays) }
                } else if AVX2 {
                    unsafe { p.lanes.test_child_avx2(node, k, ia.near, rays) }
                } else {
                    p.lanes.test_child(node, k, ia.near, rays)
                };
                #[cfg(not(target_arch = "x86_64"))]
                let m = p.lanes.test_child(node, k, ia.near, rays);
                child_rays[k] = m & rays;
                live |= u32::from(child_rays[k] != 0) << k;
            }
            return (t_near, live);
        }
        // Any-hit rays of one octant below the bundle's threshold: two at a time under AVX-512,
        // one at a time with the node's planes in registers under AVX2. The 1M sphere's AO
        // packets are down to a few rays a node within a few levels (four fifths of their node
        // visits have fewer than `IA_MIN_RAYS_ANY`). The AVX-512 pairs (Zen 5): its AO rays 0.95
        // of the time (15 of 20 rounds faster), shadow rays 0.95–0.99, Sponza's and the bunny's
        // AO within 2 %. The AVX2 form (Zen 3), against `test8` ray by ray (each ray's
        // `TravRay`, then the scatter of its eight hit bits): AO rays 0.975 on the sphere and
        // on Sponza, 0.955 on the bunny, shadow rays 0.965–0.985. Closest-hit packets measured
        // 0.98–1.05 with the pairs and keep the per-ray test.
        #[cfg(target_arch = "x86_64")]
        if Z && !GUARD && !NEAR {
            if let Some(ia) = p.ia.as_ref() {
                // SAFETY: Z = true only inside the `_avx512` traversals.
                let live;
                (*child_rays, live) = unsafe { p.lanes.test_pairs_avx512(node, ia.near, rays) };
                return ([f32::INFINITY; WIDTH], live);
            }
        }
        #[cfg(target_arch = "x86_64")]
        if AVX2 && !Z && !GUARD && !NEAR {
            if let Some(ia) = p.ia.as_ref() {
                // SAFETY: AVX2 = true only inside the `_avx2` traversals.
                let live;
                (*child_rays, live) = unsafe { p.lanes.test_rays_avx2(node, ia.near, rays) };
                return ([f32::INFINITY; WIDTH], live);
            }
        }
        let mut t_near = [f32::INFINITY; WIDTH];
        let mut live = 0;
        let mut need = rays & !p.tr_built.get();
        if need != 0 {
            p.tr_built.set(p.tr_built.get() | need);
            while need != 0 {
                let i = need.trailing_zeros() as usize;
                need &= need - 1;
                // SAFETY: no reference into `tr` is held here (those below last one loop).
                unsafe { (*p.tr.get())[i].write(p.lanes.trav(i)) };
            }
        }
        let mut m = rays;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            // SAFETY: every ray in `rays` has its `tr` written (above), and no reference into
            // `tr` outlives this loop.
            let tr = unsafe { (*p.tr.get())[i].assume_init_ref() };
            let (hit, tn) = test8::<GUARD, AVX2>(tr, node, p.lanes.t_min[i], p.lanes.t_max[i]);
            live |= hit;
            for k in 0..WIDTH {
                let h = (hit >> k) & 1;
                child_rays[k] |= Mask::from(h) << i;
                if NEAR {
                    t_near[k] = if h != 0 && tn[k] < t_near[k] { tn[k] } else { t_near[k] };
                }
            }
        }
        (t_near, live)
    }

    /// [`Bvh::occluded_packet_isa`]'s traversal on the instruction set `isa`.
    #[inline(always)]
    fn occ_dispatch<const COHERENT: bool>(&self, isa: Isa, guard: bool, p: &Packet) -> Mask {
        match (isa, guard) {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has AVX-512 (F, VL, BW, DQ) and AVX2: checked here.
            (Isa::Avx512, false) if Isa::Avx512.detected() => unsafe { self.occ_packet_avx512::<false, COHERENT>(p) },
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx512, true) if Isa::Avx512.detected() => unsafe { self.occ_packet_avx512::<true, COHERENT>(p) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has AVX2: checked here, once per process (std caches it).
            (Isa::Avx2, false) if std::is_x86_feature_detected!("avx2") => unsafe {
                self.occ_packet_avx2::<false, COHERENT>(p)
            },
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx2, true) if std::is_x86_feature_detected!("avx2") => unsafe {
                self.occ_packet_avx2::<true, COHERENT>(p)
            },
            (_, false) => self.occ_packet_baseline::<false, COHERENT>(p),
            (_, true) => self.occ_packet_baseline::<true, COHERENT>(p),
        }
    }

    /// SAH cost with traversal and intersection cost 1, relative to the root
    /// surface area: sum over wide nodes of `A/A_root * C_TRAV` plus over
    /// leaves of `A/A_root * n * C_ISECT`. Computed in f64 so tiny and huge
    /// scenes give the same number. 0 for an empty tree.
    pub fn sah_cost(&self) -> f32 {
        if self.tri_count == 0 {
            return 0.0;
        }
        let root_area = half_area_f64(self.bounds);
        if root_area <= 0.0 {
            // Unreachable for non-degenerate triangles, which always span a
            // box of positive area; kept so this never divides by zero.
            return self.tri_count as f32 * C_ISECT;
        }
        let mut cost = f64::from(C_TRAV);
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let node = &self.nodes[i];
            for k in (0..WIDTH).filter(|&k| node.b[0][0][k] != f32::INFINITY) {
                let rel = half_area_f64(node.child_box(k)) / root_area;
                match node.count[k] {
                    0 => {
                        cost += rel * f64::from(C_TRAV);
                        stack.push(node.child[k] as usize);
                    }
                    n => cost += rel * f64::from(n) * f64::from(C_ISECT),
                }
            }
        }
        cost as f32
    }

    /// Number of tree nodes (wide interior nodes + leaves); 0 for an empty tree.
    pub fn node_count(&self) -> usize {
        self.node_count
    }

    /// Bytes held by nodes and the leaf-ordered triangle blocks (vertices + prim ids).
    pub fn bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node8>() + self.blocks.len() * std::mem::size_of::<Tri4>()
    }

    /// Triangles stored in the tree (input minus degenerate ones).
    pub fn triangle_count(&self) -> usize {
        self.tri_count
    }

    /// Checks structural invariants: every stored triangle is reachable, at most once per
    /// leaf (in several leaves where it was pre-split, [`super::presplit`]), and its prim id
    /// is an input index; every node and block is referenced exactly once; used child slots
    /// come first and have finite, ordered boxes, unused ones are empty; every child box lies
    /// inside its parent box; the boxes of the leaves holding a triangle together cover it
    /// (its vertices and a lattice of 45 points on it each lie in one of them); leaf sizes
    /// and depth stay within the traversal's limits.
    pub fn validate(&self) -> Result<(), String> {
        if self.tri_count == 0 {
            return if self.nodes == [Node8::EMPTY] && self.blocks.is_empty() && self.node_count == 0 {
                Ok(())
            } else {
                Err("empty tree with nodes".into())
            };
        }
        // (prim, leaf) for every stored triangle, and each leaf's box.
        let (mut stored_in, mut leaf_box) = (Vec::new(), Vec::new());
        let mut block_seen = vec![false; self.blocks.len()];
        let mut node_seen = vec![false; self.nodes.len()];
        node_seen[0] = true;
        let mut leaves = 0usize;
        // (node, its box as its parent stores it, depth)
        let mut stack = vec![(0usize, self.bounds, 1usize)];
        while let Some((i, (pmin, pmax), depth)) = stack.pop() {
            if depth > STACK {
                return Err(format!("depth {depth} exceeds traversal stack bound {STACK}"));
            }
            let node = &self.nodes[i];
            let used = (0..WIDTH).take_while(|&k| node.b[0][0][k] != f32::INFINITY).count();
            if used == 0 {
                return Err(format!("node {i} has no children"));
            }
            for k in used..WIDTH {
                let (mn, mx) = node.child_box(k);
                if mn != [f32::INFINITY; 3] || mx != [f32::NEG_INFINITY; 3] || node.child[k] != 0 || node.count[k] != 0
                {
                    return Err(format!("node {i} slot {k}: unused slot not empty"));
                }
            }
            for k in 0..used {
                let (mn, mx) = node.child_box(k);
                if !(0..3).all(|a| mn[a].is_finite() && mx[a].is_finite() && mn[a] <= mx[a]) {
                    return Err(format!("node {i} slot {k}: bad box {mn:?} {mx:?}"));
                }
                if (0..3).any(|a| mn[a] < pmin[a] || mx[a] > pmax[a]) {
                    return Err(format!("node {i} slot {k}: box outside parent"));
                }
                let (a, n) = (node.child[k] as usize, node.count[k] as usize);
                if n == 0 {
                    if a == 0 || a >= self.nodes.len() || std::mem::replace(&mut node_seen[a], true) {
                        return Err(format!("node {i} slot {k}: child node {a} out of range or shared"));
                    }
                    stack.push((a, (mn, mx), depth + 1));
                    continue;
                }
                leaves += 1;
                leaf_box.push((mn, mx));
                let nb = n.div_ceil(4);
                if n > MAX_LEAF || a + nb > self.blocks.len() {
                    return Err(format!("bad leaf: {n} triangles from block {a} of {}", self.blocks.len()));
                }
                for (b, seen) in block_seen[a..a + nb].iter_mut().enumerate() {
                    if std::mem::replace(seen, true) {
                        return Err(format!("block {} reachable twice", a + b));
                    }
                }
                for s in 0..n {
                    let prim = self.blocks[a + s / 4].prim[s % 4];
                    if prim as usize >= self.input_count {
                        return Err(format!("prim {prim} out of range"));
                    }
                    stored_in.push((prim, leaf_box.len() as u32 - 1, (a + s / 4) as u32, (s % 4) as u8));
                }
            }
        }
        if let Some(b) = block_seen.iter().position(|s| !s) {
            return Err(format!("block {b} unreachable"));
        }
        if let Some(n) = node_seen.iter().position(|s| !s) {
            return Err(format!("node {n} unreachable"));
        }
        stored_in.sort_unstable();
        let mut stored = 0usize;
        for run in stored_in.chunk_by(|x, y| x.0 == y.0) {
            stored += 1;
            let prim = run[0].0;
            if run.windows(2).any(|w| w[0].1 == w[1].1) {
                return Err(format!("prim {prim} stored twice in one leaf"));
            }
            let tri = self.blocks[run[0].2 as usize].lane(run[0].3 as usize);
            if run.iter().any(|&(_, _, b, l)| self.blocks[b as usize].lane(l as usize) != tri) {
                return Err(format!("prim {prim} stored with different vertices"));
            }
            let [va, vb, vc] = tri.map(|p| p.map(f64::from));
            let scale = tri.iter().flatten().fold(0.0f64, |m, &c| m.max(f64::from(c).abs()));
            let tol = 1e-9 * scale;
            const N: u32 = 8;
            for i in 0..=N {
                for j in 0..=N - i {
                    let (wa, wb) = (f64::from(i) / f64::from(N), f64::from(j) / f64::from(N));
                    let wc = 1.0 - wa - wb;
                    let p: [f64; 3] = std::array::from_fn(|k| wa * va[k] + wb * vb[k] + wc * vc[k]);
                    let inside = run.iter().any(|&(_, leaf, _, _)| {
                        let (mn, mx) = leaf_box[leaf as usize];
                        (0..3).all(|k| p[k] >= f64::from(mn[k]) - tol && p[k] <= f64::from(mx[k]) + tol)
                    });
                    if !inside {
                        return Err(format!("triangle {prim}: point {p:?} outside its leaves' boxes"));
                    }
                }
            }
        }
        if stored != self.tri_count || leaves + self.nodes.len() != self.node_count {
            return Err(format!("{stored} triangles / {leaves} leaves reachable, counts say {}", self.tri_count));
        }
        Ok(())
    }

    /// Picks the traversal instance: rays with an infinite `1/dir`
    /// component (a zero or denormal direction component) need the NaN
    /// guard in the slab test; all other rays skip it.
    #[inline(always)]
    fn dispatch<const ANY: bool>(&self, isa: Isa, ray: &Ray, t_min: f32, t_max: f32) -> Option<(u32, Hit)> {
        if self.tri_count == 0 || t_min.is_nan() || t_max.is_nan() || t_min >= t_max {
            return None;
        }
        let (o, d) = (Vec3A::from(ray.origin), Vec3A::from(ray.dir));
        if !(o.is_finite() && d.is_finite()) {
            return None;
        }
        let inv = Vec3A::ONE / d;
        if !self.hits_bounds(o, d, inv, t_min, t_max) {
            return None;
        }
        // The ray goes to the traversal in registers and its constants are built there:
        // built here and passed by reference, they cost up to 25% on shadow rays (measured),
        // depending on how the caller happened to store them (store forwarding).
        match (isa, !inv.is_finite()) {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has AVX-512 (F, VL, BW, DQ) and AVX2: checked here.
            (Isa::Avx512, false) if Isa::Avx512.detected() => unsafe {
                self.traverse_avx512::<ANY, false>(o, d, inv, t_min, t_max)
            },
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx512, true) if Isa::Avx512.detected() => unsafe {
                self.traverse_avx512::<ANY, true>(o, d, inv, t_min, t_max)
            },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has AVX2: checked here, once per process (std caches it).
            (Isa::Avx2, false) if std::is_x86_feature_detected!("avx2") => unsafe {
                self.traverse_avx2::<ANY, false>(o, d, inv, t_min, t_max)
            },
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx2, true) if std::is_x86_feature_detected!("avx2") => unsafe {
                self.traverse_avx2::<ANY, true>(o, d, inv, t_min, t_max)
            },
            (_, false) => self.traverse_baseline::<ANY, false>(o, d, inv, t_min, t_max),
            (_, true) => self.traverse_baseline::<ANY, true>(o, d, inv, t_min, t_max),
        }
    }

    /// The traversal compiled for the target's baseline ISA; not inlined, so that the
    /// setup above inlines into callers without the whole traversal.
    #[inline(never)]
    fn traverse_baseline<const ANY: bool, const GUARD: bool>(
        &self,
        o: Vec3A,
        d: Vec3A,
        inv: Vec3A,
        t_min: f32,
        t_max: f32,
    ) -> Option<(u32, Hit)> {
        self.set_up_and_traverse::<ANY, GUARD, false>(o, d, inv, t_min, t_max)
    }

    /// The per-ray constants of the triangle and box tests, built where the traversal runs
    /// (see `dispatch`), then the traversal.
    #[inline(always)]
    fn set_up_and_traverse<const ANY: bool, const GUARD: bool, const AVX2: bool>(
        &self,
        o: Vec3A,
        d: Vec3A,
        inv: Vec3A,
        t_min: f32,
        t_max: f32,
    ) -> Option<(u32, Hit)> {
        let rs = RaySpace::with_inv(o, d, inv)?;
        let tr = TravRay::with_inv(o, d, inv, self.pad(o));
        self.traverse::<ANY, GUARD, AVX2>(&rs, &tr, t_min, t_max)
    }

    /// The traversal's padded slab test on the box of the whole tree: a ray that misses it
    /// misses every child of the root (their boxes lie inside it, and the slab distances are
    /// monotonic in the planes), so skipping the traversal changes no result; it saves the
    /// setup for the many rays that pass the mesh by (most shadow rays of a floor).
    #[inline(always)]
    fn hits_bounds(&self, o: Vec3A, d: Vec3A, inv: Vec3A, t_min: f32, t_max: f32) -> bool {
        if inv.is_finite() {
            // The common case, in fewer operations: no NaN can arise (finite times finite),
            // and the box grown by twice the traversal's pad on both sides needs no choice of
            // near and far planes by direction sign (min/max does it). Twice: the traversal
            // forms `plane - (o ± pad)`, this `(plane - o) ∓ 2·pad`; the extra pad (≥ 16 ulps
            // of the distances involved) covers the difference in rounding, so this box
            // contains every box the traversal tests at the root.
            let (lo, hi) = (Vec3A::from_array(self.bounds.0) - o, Vec3A::from_array(self.bounds.1) - o);
            let pad = Vec3A::splat(2.0 * PAD_ULPS * f32::EPSILON * max3(lo.abs().max(hi.abs())));
            let (ta, tb) = ((lo - pad) * inv, (hi + pad) * inv);
            let (tn, tf) = (max3(ta.min(tb)), min3(ta.max(tb)));
            let tn = if tn > t_min { tn } else { t_min };
            let tf = if tf < t_max { tf } else { t_max };
            return tn <= tf;
        }
        let pad = Vec3A::splat(self.pad(o)).copysign(d);
        let (lo, hi) = (Vec3A::from_array(self.bounds.0), Vec3A::from_array(self.bounds.1));
        // Near planes by the sign bit, as `TravRay` picks them (-0 counts as negative).
        let m = d.is_negative_bitmask();
        let neg = glam::BVec3A::new(m & 1 != 0, m & 2 != 0, m & 4 != 0);
        let (near, far) = (Vec3A::select(neg, hi, lo), Vec3A::select(neg, lo, hi));
        let t0 = (near - (o + pad)) * inv;
        let t1 = (far - (o - pad)) * inv;
        // 0 * inf = NaN (parallel ray, origin on a plane): that axis does not constrain.
        let t0 = Vec3A::select(t0.cmpeq(t0), t0, Vec3A::NEG_INFINITY);
        let t1 = Vec3A::select(t1.cmpeq(t1), t1, Vec3A::INFINITY);
        t_min.max(t0.max_element()) <= t_max.min(t1.min_element())
    }

    /// The rays of a packet that can hit anything: a valid interval, finite origin and
    /// direction, and the root box by [`Bvh::hits_bounds`]'s test, all lanes in one loop
    /// (the same operations lane by lane, so the same answer; eight lanes an instruction
    /// where `isa` is AVX2; rays with an infinite `1/d` component take the scalar test).
    /// Packets of a floor's shadow rays are often mixed, which the branch-free form does not
    /// mind.
    #[inline(always)]
    fn cull_packet(&self, isa: Isa, p: &RayPacket) -> Mask {
        #[cfg(target_arch = "x86_64")]
        let (fast, slow) = if isa == Isa::Avx512 && isa.detected() {
            /// # Safety
            /// The CPU must support AVX2 and AVX-512 F, VL, BW and DQ.
            #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
            unsafe fn avx512(bvh: &Bvh, p: &RayPacket) -> (Mask, Mask) {
                bvh.cull_lanes(p)
            }
            // SAFETY: the CPU supports them.
            unsafe { avx512(self, p) }
        } else if isa == Isa::Avx2 && std::is_x86_feature_detected!("avx2") {
            /// # Safety
            /// The CPU must support AVX2.
            #[target_feature(enable = "avx2")]
            unsafe fn avx2(bvh: &Bvh, p: &RayPacket) -> (Mask, Mask) {
                bvh.cull_lanes(p)
            }
            // SAFETY: the CPU supports AVX2.
            unsafe { avx2(self, p) }
        } else {
            self.cull_lanes(p)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let (fast, slow) = {
            let _ = isa;
            self.cull_lanes(p)
        };
        let live = if p.len == 0 { 0 } else { Mask::MAX >> (PACKET - p.len) };
        let mut enter = fast;
        let mut m = slow & live;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            let (o, d) = (Vec3A::from(p.origin(i)), Vec3A::from(p.dir(i)));
            enter |= Mask::from(self.hits_bounds(o, d, Vec3A::ONE / d, p.t_min[i], p.t_max[i])) << i;
        }
        enter & live
    }

    /// The lane loop of [`Bvh::cull_packet`]: the lanes that enter the root box by
    /// `hits_bounds`'s fast test, and those that need its scalar test.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // lanes of several arrays in step
    fn cull_lanes(&self, p: &RayPacket) -> (Mask, Mask) {
        let (b0, b1) = (self.bounds.0, self.bounds.1);
        // SSE `maxps`/`minps` order (`a > b ? a : b`), as `hits_bounds` computes with them.
        let max = |a: f32, b: f32| if a > b { a } else { b };
        let min = |a: f32, b: f32| if a < b { a } else { b };
        let finite = |v: f32| v.abs() < f32::INFINITY;
        let (mut fast, mut slow) = ([false; PACKET], [false; PACKET]);
        // Whole groups of eight lanes up to the packet's length (later ones are masked off).
        for j in 0..p.len.div_ceil(8).min(PACKET / 8) * 8 {
            let o = [p.org[0][j], p.org[1][j], p.org[2][j]];
            let d = [p.dir[0][j], p.dir[1][j], p.dir[2][j]];
            let (lo_t, hi_t) = (p.t_min[j], p.t_max[j]);
            let inv = d.map(|d| 1.0 / d);
            let ok = lo_t < hi_t && finite(o[0]) && finite(o[1]) && finite(o[2]);
            let ok = ok && finite(d[0]) && finite(d[1]) && finite(d[2]);
            let inv_ok = finite(inv[0]) && finite(inv[1]) && finite(inv[2]);
            let lo: [f32; 3] = std::array::from_fn(|a| b0[a] - o[a]);
            let hi: [f32; 3] = std::array::from_fn(|a| b1[a] - o[a]);
            let m: [f32; 3] = std::array::from_fn(|a| max(lo[a].abs(), hi[a].abs()));
            // `max3`: y > x ? y : x, then z > m ? z : m.
            let pad = 2.0 * PAD_ULPS * f32::EPSILON * max(m[2], max(m[1], m[0]));
            let ta: [f32; 3] = std::array::from_fn(|a| (lo[a] - pad) * inv[a]);
            let tb: [f32; 3] = std::array::from_fn(|a| (hi[a] + pad) * inv[a]);
            let near: [f32; 3] = std::array::from_fn(|a| min(ta[a], tb[a]));
            let far: [f32; 3] = std::array::from_fn(|a| max(ta[a], tb[a]));
            let tn = max(max(near[2], max(near[1], near[0])), lo_t);
            let tf = min(min(far[2], min(far[1], far[0])), hi_t);
            fast[j] = ok && inv_ok && tn <= tf;
            slow[j] = ok && !inv_ok;
        }
        let (mut f, mut s): (Mask, Mask) = (0, 0);
        for j in 0..PACKET {
            f |= Mask::from(fast[j]) << j;
            s |= Mask::from(slow[j]) << j;
        }
        (f, s)
    }

    /// Box padding for rays from `o` (see [`PAD_ULPS`]).
    #[inline(always)]
    fn pad(&self, o: Vec3A) -> f32 {
        // Upper bound on |x - o| per axis for every vertex and box plane.
        let (lo, hi) = (Vec3A::from_array(self.bounds.0), Vec3A::from_array(self.bounds.1));
        let dist = (lo - o).abs().max((hi - o).abs()).max_element();
        PAD_ULPS * f32::EPSILON * dist
    }

    /// The packet traversal compiled for AVX2.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    unsafe fn packet_avx2<const GUARD: bool>(&self, p: &mut Packet, best: &mut BestLanes) {
        self.traverse_packet::<GUARD, true, false>(p, best)
    }

    /// The packet traversal compiled for AVX-512 ([`Isa::Avx512`]).
    ///
    /// # Safety
    /// The CPU must support AVX2 and AVX-512 F, VL, BW and DQ.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
    #[inline(never)]
    unsafe fn packet_avx512<const GUARD: bool>(&self, p: &mut Packet, best: &mut BestLanes) {
        self.traverse_packet::<GUARD, true, true>(p, best)
    }

    #[inline(never)]
    fn packet_baseline<const GUARD: bool>(&self, p: &mut Packet, best: &mut BestLanes) {
        self.traverse_packet::<GUARD, false, false>(p, best)
    }

    /// Closest-hit traversal of a packet: one walk of the tree for all its rays, each node's
    /// children tested per ray (the single-ray slab test), a child visited with the set of
    /// rays that hit it, nearest (by the least entry distance of those rays) first.
    #[inline(always)]
    fn traverse_packet<const GUARD: bool, const AVX2: bool, const Z: bool>(
        &self,
        p: &mut Packet,
        best: &mut BestLanes,
    ) {
        let mut stack = [MaybeUninit::<(Entry, Mask)>::uninit(); STACK8];
        let mut sp = 0usize;
        let mut cur = (Entry::new(0, 0, 0.0), p.valid);
        loop {
            let (e, pushed) = cur;
            // The rays that found a hit nearer than the entry's distance (a lower bound of each
            // one's own entry distance) since the push would miss it in their own test. Only a
            // ray with a hit has a `t_max` lower than at the push.
            // The bundle's test then takes the greatest `t_max` of the rays left.
            let (rays, t_hi) =
                if pushed & best.found != 0 { p.lanes.reaching::<AVX2>(pushed, e.t) } else { (pushed, p.t_max_hi) };
            if rays != 0 && e.n() == 0 {
                let node = &self.nodes[e.a() as usize];
                let mut child_rays = [0; WIDTH];
                let (t_near, _) =
                    self.children::<GUARD, AVX2, Z, true>(p, node, rays, t_hi, IA_MIN_RAYS, &mut child_rays);
                let base = sp;
                for k in 0..WIDTH {
                    if child_rays[k] == 0 {
                        continue;
                    }
                    // Every child some ray enters is visited (closest hits stop no earlier than
                    // a nearer hit): its node or triangles requested now (the 1M sphere's
                    // primary rays +7 %, the bunny's +3–4 %).
                    self.prefetch(node.child[k], node.count[k]);
                    let entry = (Entry::new(node.child[k], node.count[k], t_near[k]), child_rays[k]);
                    // Insertion into stack[base..sp], kept in decreasing entry distance.
                    let mut j = sp;
                    // SAFETY: entries base..sp were written above.
                    while j > base && unsafe { stack[j - 1].assume_init() }.0.t < entry.0.t {
                        stack[j] = stack[j - 1];
                        j -= 1;
                    }
                    stack[j].write(entry);
                    sp += 1;
                }
            } else if rays != 0 {
                // The rays not better tested by lanes, one by one.
                let mut m =
                    if lane_leaf_pays::<Z>(rays, e.n()) { self.leaf_lanes::<AVX2, Z>(e, p, rays, best) } else { rays };
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let rs = &p.space.ray(i);
                    let mut b = best.get(i, p.lanes.t_max[i]);
                    let before = b.map(|(prim, _)| prim);
                    self.leaf::<false, AVX2>(e, rs, p.lanes.t_min[i], &mut p.lanes.t_max[i], &mut b);
                    if let Some((prim, _)) = b {
                        if before != Some(prim) {
                            p.hint.prefetch(prim);
                        }
                    }
                    best.put(i, b);
                }
            }
            if sp == 0 {
                return;
            }
            sp -= 1;
            // SAFETY: every entry below sp was written before sp passed it.
            cur = unsafe { stack[sp].assume_init() };
        }
    }

    /// Requests child `a` (a node where `n == 0`, else a leaf of `n` triangles from block
    /// `a`) into the cache ahead of its visit.
    #[inline(always)]
    fn prefetch(&self, a: u32, n: u32) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let (ptr, bytes) = if n == 0 {
                (self.nodes.as_ptr().wrapping_add(a as usize).cast::<i8>(), std::mem::size_of::<Node8>())
            } else {
                // A leaf's first two blocks (eight triangles) at most.
                let blocks = (n as usize).div_ceil(4).min(2);
                (self.blocks.as_ptr().wrapping_add(a as usize).cast::<i8>(), std::mem::size_of::<Tri4>() * blocks)
            };
            for off in (0..bytes).step_by(64) {
                // SAFETY: SSE is in every x86-64 CPU; a prefetch reads nothing (and does not
                // fault on any address).
                unsafe { _mm_prefetch::<_MM_HINT_T0>(ptr.wrapping_add(off)) };
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (a, n);
    }

    /// The part of a closest-hit packet's visit of leaf `e` with the rays `rays` that is
    /// cheaper triangle by triangle against the rays' lanes: for each group of rays sharing
    /// their axes where that pays ([`lane_leaf_pays`]), each lane computes exactly
    /// [`Tri4::candidates`] of its ray and keeps the least `(t, prim)` as [`Bvh::take`] does
    /// (the best hit does not depend on the order in which a ray meets the candidates); lanes
    /// that need the scalar test's fallback get it. Returns the rays left to test one by one.
    /// (Coherent any-hit packets have their own form, [`Bvh::leaf_lanes_any`].)
    #[inline(always)]
    fn leaf_lanes<const AVX2: bool, const Z: bool>(
        &self,
        e: Entry,
        p: &mut Packet,
        rays: Mask,
        best: &mut BestLanes,
    ) -> Mask {
        let Packet { space, lanes, hint, .. } = p;
        let (first, n) = (e.a() as usize, e.n() as usize);
        let mut rest = rays;
        for (c, &group) in space.by_axes.iter().enumerate() {
            let g = rays & group;
            if g == 0 || !lane_leaf_pays::<Z>(g, n as u32) {
                continue;
            }
            rest &= !g;
            let k = axes_of(c);
            for s in 0..n {
                let (blk, l) = (&self.blocks[first + s / 4], s % 4);
                let prim = blk.prim[l];
                let (slow, better) =
                    lanes_tri::<AVX2, Z>(space, &blk.sheared(l, k), prim, g, &lanes.t_min, &mut lanes.t_max, best);
                if better != 0 {
                    hint.prefetch(prim);
                }
                let mut m = slow;
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let rs = &space.ray(i);
                    let t_hi = &mut lanes.t_max[i];
                    let found = best.found >> i & 1 != 0;
                    // Up to and including t_hi (ties), as the fast lanes.
                    let hi = if found { t_hi.next_up() } else { *t_hi };
                    if let Some(h) = triangle::intersect(rs, &blk.lane(l), lanes.t_min[i], hi) {
                        if beats(h.t, prim, *t_hi, found.then_some(best.prim[i])) {
                            *t_hi = h.t;
                            best.put(i, Some((prim, h)));
                            hint.prefetch(prim);
                        }
                    }
                }
            }
        }
        rest
    }

    /// [`Bvh::leaf_lanes`] for a coherent any-hit packet ([`Bvh::occluded_packet_coherent`]):
    /// the rays `rays` that share axes, where that pays, are tested triangle by triangle in
    /// lanes, each lane exactly what [`Bvh::take`] (`ANY`) computes for its ray (a fast lane
    /// hits where `t < t_max`; a lane that needs the scalar fallback gets it). AO packets, whose
    /// rays spread, gain nothing from it (measured). Returns the rays that hit and the rays
    /// left to test one by one.
    #[inline(always)]
    fn leaf_lanes_any<const AVX2: bool, const Z: bool>(&self, e: Entry, p: &Packet, rays: Mask) -> (Mask, Mask) {
        let Packet { space, lanes, .. } = p;
        // The lane test lowers a lane's `t_max` to its hit; an any-hit ray stops there, so a copy
        // takes it (the packet's lanes stay as set up).
        let mut t_max = lanes.t_max;
        let (first, n) = (e.a() as usize, e.n() as usize);
        let (mut rest, mut hit): (Mask, Mask) = (rays, 0);
        for (c, &group) in space.by_axes.iter().enumerate() {
            let g = rays & group;
            if g == 0 || !lane_leaf_pays::<Z>(g, n as u32) {
                continue;
            }
            rest &= !g;
            let k = axes_of(c);
            // No lane has a hit: each fast hit is taken where t < t_max, as `take` does.
            let mut best = BestLanes::NONE;
            for s in 0..n {
                let open = g & !hit;
                if open == 0 {
                    break;
                }
                let (blk, l) = (&self.blocks[first + s / 4], s % 4);
                let prim = blk.prim[l];
                best.found = 0;
                let tri = blk.sheared(l, k);
                let (slow, _) = lanes_tri::<AVX2, Z>(space, &tri, prim, open, &lanes.t_min, &mut t_max, &mut best);
                hit |= best.found & open;
                let mut m = slow & open & !hit;
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let rs = &space.ray(i);
                    if triangle::intersect(rs, &blk.lane(l), lanes.t_min[i], t_max[i]).is_some() {
                        hit |= 1 << i;
                    }
                }
            }
        }
        (hit, rest)
    }

    /// Any-hit test of the leaf `e` against the rays `rays` of a packet, several rays an
    /// instruction: 16 lanes hold four rays against the leaf's one block (four lanes a ray),
    /// or two rays against its two blocks (eight a ray), each lane one ray against one
    /// triangle with exactly the scalar test's operations
    /// ([`super::wide::watertight16_avx512`]), so a ray is hit exactly when its own leaf test
    /// ([`Bvh::leaf`]) finds a hit. Rays are grouped by their triangle-test axes
    /// ([`SpaceLanes::by_axes`]), which the vertices' order follows. Returns the rays hit.
    ///
    /// # Safety
    /// The CPU must support AVX2 and AVX-512 F, VL, BW and DQ.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
    #[inline]
    unsafe fn leaf_rays_any_avx512(&self, e: Entry, p: &Packet, rays: Mask) -> Mask {
        use super::wide::watertight16_avx512;
        use std::arch::x86_64::*;
        let Packet { space, lanes, .. } = p;
        let (first, n) = (e.a() as usize, e.n() as usize);
        let two = n > 4;
        // Lanes a ray, and rays an instruction.
        let (width, per) = if two { (8, 2) } else { (4, 4) };
        let slots: u32 = (1 << n) - 1;
        let mut hit: Mask = 0;
        for (c, &group) in space.by_axes.iter().enumerate() {
            let mut g = rays & group;
            if g == 0 {
                continue;
            }
            let k = axes_of(c);
            let b0 = &self.blocks[first];
            let vert = |j: usize, a: usize| -> __m512 {
                // SAFETY: Vec4 is four f32 (unaligned loads); a two-block leaf has `first + 1`.
                unsafe {
                    let lo = _mm_loadu_ps(b0.v[j][k[a]].as_ref().as_ptr());
                    if two {
                        let hi = _mm_loadu_ps(self.blocks[first + 1].v[j][k[a]].as_ref().as_ptr());
                        _mm512_broadcast_f32x8(_mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo), hi))
                    } else {
                        _mm512_broadcast_f32x4(lo)
                    }
                }
            };
            let v = [
                [vert(0, 0), vert(0, 1), vert(0, 2)],
                [vert(1, 0), vert(1, 1), vert(1, 2)],
                [vert(2, 0), vert(2, 1), vert(2, 2)],
            ];
            while g != 0 {
                // Up to `per` rays, ray r in lanes r*width..(r+1)*width.
                let mut ids = [0usize; 4];
                let mut cnt = 0;
                let mut lane_mask: u32 = 0;
                let zero = _mm512_setzero_ps();
                let (mut o, mut s) = ([zero; 3], [zero; 3]);
                let (mut lo, mut hi) = (zero, zero);
                while g != 0 && cnt < per {
                    let i = g.trailing_zeros() as usize;
                    g &= g - 1;
                    ids[cnt] = i;
                    let m = (((1u32 << width) - 1) << (cnt * width)) as u16;
                    lane_mask |= slots << (cnt * width);
                    for a in 0..3 {
                        o[a] = _mm512_mask_mov_ps(o[a], m, _mm512_set1_ps(space.org[a][i]));
                        s[a] = _mm512_mask_mov_ps(s[a], m, _mm512_set1_ps(space.shear[a][i]));
                    }
                    lo = _mm512_mask_mov_ps(lo, m, _mm512_set1_ps(lanes.t_min[i]));
                    hi = _mm512_mask_mov_ps(hi, m, _mm512_set1_ps(lanes.t_max[i]));
                    cnt += 1;
                }
                // SAFETY: the CPU supports AVX-512 (this function's contract).
                let Some(h) = (unsafe { watertight16_avx512(&v, o, s, lo, hi, lane_mask) }) else { continue };
                // Any hit in (t_min, t_max) will do: fast lanes are hits unless they tie with
                // t_max itself (as `take`).
                let fast = u32::from(h.fast & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(h.t, hi)) & lane_mask;
                hit |= self.settle_any(p, first, width, &ids[..cnt], fast, h.slow & lane_mask);
            }
        }
        hit
    }

    /// The rays hit, out of a multi-ray leaf test's lanes ([`Bvh::leaf_rays_any_avx512`],
    /// [`Bvh::leaf_rays_any_avx2`]): ray `ids[r]` in lanes `r*width..(r+1)*width`, lane
    /// `r*width + s` its test of leaf slot `s` (from block `first`). A ray with a `fast` lane
    /// is hit; its `slow` lanes (the `f32` path could not settle them) get the scalar test in
    /// turn, up to its first hit.
    #[inline(always)]
    fn settle_any(&self, p: &Packet, first: usize, width: usize, ids: &[usize], fast: u32, mut slow: u32) -> Mask {
        let Packet { space, lanes, .. } = p;
        let mut hit: Mask = 0;
        for (r, &i) in ids.iter().enumerate() {
            let own = ((1u32 << width) - 1) << (r * width);
            if fast & own != 0 {
                hit |= 1 << i;
                slow &= !own;
            }
        }
        while slow != 0 {
            let l = slow.trailing_zeros() as usize;
            let r = l / width;
            let i = ids[r];
            let slot = l % width;
            let blk = &self.blocks[first + slot / 4];
            if triangle::intersect(&space.ray(i), &blk.lane(slot % 4), lanes.t_min[i], lanes.t_max[i]).is_some() {
                hit |= 1 << i;
                slow &= !(((1u32 << width) - 1) << (r * width));
            } else {
                slow &= slow - 1;
            }
        }
        hit
    }

    /// [`Bvh::leaf_rays_any_avx512`] in eight AVX2 lanes: two rays against the leaf's one
    /// block (four lanes a ray), or one ray against its two blocks, each lane one ray against
    /// one triangle with exactly the scalar test's operations
    /// ([`super::wide::watertight8_avx2`]), so a ray is hit exactly when its own leaf test
    /// ([`Bvh::leaf`]) finds a hit. Returns the rays hit.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn leaf_rays_any_avx2(&self, e: Entry, p: &Packet, rays: Mask) -> Mask {
        use super::wide::watertight8_avx2;
        use std::arch::x86_64::*;
        let Packet { space, lanes, .. } = p;
        let (first, n) = (e.a() as usize, e.n() as usize);
        let two = n > 4;
        // Lanes a ray.
        let width = if two { 8 } else { 4 };
        let slots: u32 = (1 << n) - 1;
        let mut hit: Mask = 0;
        for (c, &group) in space.by_axes.iter().enumerate() {
            let mut g = rays & group;
            if g == 0 {
                continue;
            }
            let k = axes_of(c);
            let b0 = &self.blocks[first];
            let vert = |j: usize, a: usize| -> __m256 {
                // SAFETY: Vec4 is four f32 (unaligned loads); a two-block leaf has `first + 1`.
                unsafe {
                    let lo = _mm_loadu_ps(b0.v[j][k[a]].as_ref().as_ptr());
                    let hi = if two { _mm_loadu_ps(self.blocks[first + 1].v[j][k[a]].as_ref().as_ptr()) } else { lo };
                    _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo), hi)
                }
            };
            let v = [
                [vert(0, 0), vert(0, 1), vert(0, 2)],
                [vert(1, 0), vert(1, 1), vert(1, 2)],
                [vert(2, 0), vert(2, 1), vert(2, 2)],
            ];
            while g != 0 {
                // One ray (two blocks), or up to two (one block): ray r in lanes 4r..4r+4.
                let i0 = g.trailing_zeros() as usize;
                g &= g - 1;
                let i1 = if two || g == 0 {
                    i0
                } else {
                    let i = g.trailing_zeros() as usize;
                    g &= g - 1;
                    i
                };
                let lane_mask = if two || i1 == i0 { slots } else { slots | slots << 4 };
                let pair = |x: &[f32; PACKET]| -> __m256 {
                    _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(_mm_set1_ps(x[i0])), _mm_set1_ps(x[i1]))
                };
                let o = [pair(&space.org[0]), pair(&space.org[1]), pair(&space.org[2])];
                let s = [pair(&space.shear[0]), pair(&space.shear[1]), pair(&space.shear[2])];
                let (lo, hi) = (pair(&lanes.t_min), pair(&lanes.t_max));
                // SAFETY: the CPU supports AVX2 (this function's contract).
                let Some(h) = (unsafe { watertight8_avx2(&v, o, s, lo, hi, lane_mask) }) else { continue };
                // Any hit in (t_min, t_max) will do: fast lanes are hits unless they tie with
                // t_max itself (as `take`).
                let fast =
                    _mm256_movemask_ps(_mm256_and_ps(h.fast, _mm256_cmp_ps::<_CMP_LT_OQ>(h.t, hi))) as u32 & lane_mask;
                // Lanes 4–7 of a lone ray are outside `lane_mask`, so its duplicate never counts.
                hit |= self.settle_any(p, first, width, &[i0, i1], fast, h.slow & lane_mask);
            }
        }
        hit
    }

    /// The any-hit packet traversal compiled for AVX2.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    unsafe fn occ_packet_avx2<const GUARD: bool, const COHERENT: bool>(&self, p: &Packet) -> Mask {
        self.traverse_occ::<GUARD, true, false, COHERENT>(p)
    }

    /// The any-hit packet traversal compiled for AVX-512 ([`Isa::Avx512`]).
    ///
    /// # Safety
    /// The CPU must support AVX2 and AVX-512 F, VL, BW and DQ.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
    #[inline(never)]
    unsafe fn occ_packet_avx512<const GUARD: bool, const COHERENT: bool>(&self, p: &Packet) -> Mask {
        self.traverse_occ::<GUARD, true, true, COHERENT>(p)
    }

    #[inline(never)]
    fn occ_packet_baseline<const GUARD: bool, const COHERENT: bool>(&self, p: &Packet) -> Mask {
        self.traverse_occ::<GUARD, false, false, COHERENT>(p)
    }

    /// Any-hit traversal of a packet: one walk of the tree, each visit carrying the set of
    /// rays that may hit it; rays leave every set once they hit something. Where the packet
    /// has a bundle bound, a node's children are culled for all its rays at once and each
    /// child the bundle hits is tested against the rays' lanes together; otherwise each ray
    /// tests the node alone. Returns the mask of occluded rays.
    #[inline(always)]
    fn traverse_occ<const GUARD: bool, const AVX2: bool, const Z: bool, const COHERENT: bool>(
        &self,
        p: &Packet,
    ) -> Mask {
        let mut stack = [MaybeUninit::<(Entry, Mask)>::uninit(); STACK8];
        let mut sp = 0usize;
        let mut done: Mask = 0;
        let mut cur = (Entry::new(0, 0, 0.0), p.valid);
        let ia_min = if AVX2 && !Z && !COHERENT { IA_MIN_RAYS_SPREAD_AVX2 } else { IA_MIN_RAYS_ANY };
        loop {
            let (e, rays) = (cur.0, cur.1 & !done);
            if rays != 0 && e.n() == 0 {
                let node = &self.nodes[e.a() as usize];
                let mut child_rays = [0; WIDTH];
                // The children some ray enters, last first (so the first is visited next), by
                // their bits rather than a test of all eight (a branch each, which mispredicted:
                // AO rays 0.97 of the time on the 1M sphere, 0.96 on the bunny).
                let (_, mut live) =
                    self.children::<GUARD, AVX2, Z, false>(p, node, rays, p.t_max_hi, ia_min, &mut child_rays);
                while live != 0 {
                    let k = 31 - live.leading_zeros() as usize;
                    live &= !(1 << k);
                    debug_assert!(child_rays[k] != 0, "a live child has rays");
                    // As in `traverse_packet` (the 1M sphere's AO rays +6 %, the bunny and
                    // Sponza within noise).
                    self.prefetch(node.child[k], node.count[k]);
                    stack[sp].write((Entry::new(node.child[k], node.count[k], 0.0), child_rays[k]));
                    sp += 1;
                }
            } else if rays != 0 {
                let mut m = rays;
                if COHERENT && lane_leaf_pays::<Z>(rays, e.n()) {
                    let (hit, rest) = self.leaf_lanes_any::<AVX2, Z>(e, p, rays);
                    done |= hit;
                    m = rest & !hit;
                }
                // Several rays at once where there are several (AO rays: Sponza 0.74 of the
                // time, the 1M sphere 0.92, the bunny 0.90; shadow rays 0.90–0.99).
                #[cfg(target_arch = "x86_64")]
                if Z && m.count_ones() > 1 {
                    // SAFETY: Z = true only inside the `_avx512` traversals.
                    done |= unsafe { self.leaf_rays_any_avx512(e, p, m) };
                    m = 0;
                }
                // Two rays an instruction under AVX2 (one where the leaf has two blocks): AO
                // rays on Sponza 0.77 of the time, the bunny 0.95, the 1M sphere 0.97; shadow
                // rays 0.86 (sphere) and 0.95 (Sponza). A lone ray keeps the per-ray test
                // below (through this one too, the sphere's AO rays took 1.02 of the time).
                #[cfg(target_arch = "x86_64")]
                if AVX2 && !Z && m.count_ones() > 1 {
                    // SAFETY: AVX2 = true only inside the `_avx2` traversals.
                    done |= unsafe { self.leaf_rays_any_avx2(e, p, m) };
                    m = 0;
                }
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let (mut t_hi, mut best) = (p.lanes.t_max[i], None);
                    let rs = &p.space.ray(i);
                    if self.leaf::<true, AVX2>(e, rs, p.lanes.t_min[i], &mut t_hi, &mut best) {
                        done |= 1 << i;
                    }
                }
                if done == p.valid {
                    return done;
                }
            }
            if sp == 0 {
                return done;
            }
            sp -= 1;
            // SAFETY: every entry below sp was written before sp passed it.
            cur = unsafe { stack[sp].assume_init() };
        }
    }

    /// The traversal compiled for AVX2.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    unsafe fn traverse_avx2<const ANY: bool, const GUARD: bool>(
        &self,
        o: Vec3A,
        d: Vec3A,
        inv: Vec3A,
        t_min: f32,
        t_max: f32,
    ) -> Option<(u32, Hit)> {
        self.set_up_and_traverse::<ANY, GUARD, true>(o, d, inv, t_min, t_max)
    }

    /// The traversal compiled for AVX-512 ([`Isa::Avx512`]).
    ///
    /// # Safety
    /// The CPU must support AVX2 and AVX-512 F, VL, BW and DQ.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
    #[inline(never)]
    unsafe fn traverse_avx512<const ANY: bool, const GUARD: bool>(
        &self,
        o: Vec3A,
        d: Vec3A,
        inv: Vec3A,
        t_min: f32,
        t_max: f32,
    ) -> Option<(u32, Hit)> {
        self.set_up_and_traverse::<ANY, GUARD, true>(o, d, inv, t_min, t_max)
    }

    /// Shared closest-hit / any-hit traversal. Returns the prim id of the hit triangle.
    #[inline(always)]
    fn traverse<const ANY: bool, const GUARD: bool, const AVX2: bool>(
        &self,
        rs: &RaySpace,
        tr: &TravRay,
        t_min: f32,
        t_max: f32,
    ) -> Option<(u32, Hit)> {
        let mut best = None;
        let mut t_hi = t_max;
        let mut stack = [MaybeUninit::<Entry>::uninit(); STACK8];
        let mut sp = 0usize;
        let mut cur = Entry::new(0, 0, t_min);
        loop {
            if cur.n() == 0 {
                let node = &self.nodes[cur.a() as usize];
                let (mask, tn) = test8::<GUARD, AVX2>(tr, node, t_min, t_hi);
                if mask != 0 {
                    let k = mask.trailing_zeros() as usize;
                    if mask & (mask - 1) == 0 {
                        cur = Entry::new(node.child[k], node.count[k], tn[k]);
                        continue;
                    }
                    // Several children: push them all, nearest on top (closest hit), and
                    // continue with the top one.
                    let base = sp;
                    let mut m = mask;
                    while m != 0 {
                        let k = m.trailing_zeros() as usize;
                        m &= m - 1;
                        let e = Entry::new(node.child[k], node.count[k], tn[k]);
                        if ANY {
                            stack[sp].write(e);
                        } else {
                            // Insertion into stack[base..sp], kept in decreasing t.
                            let mut j = sp;
                            // SAFETY: entries base..sp were written above.
                            while j > base && unsafe { stack[j - 1].assume_init() }.t < e.t {
                                stack[j] = stack[j - 1];
                                j -= 1;
                            }
                            stack[j].write(e);
                        }
                        sp += 1;
                    }
                    sp -= 1;
                    // SAFETY: sp < the number of entries written.
                    cur = unsafe { stack[sp].assume_init() };
                    continue;
                }
            } else if self.leaf::<ANY, AVX2>(cur, rs, t_min, &mut t_hi, &mut best) && ANY {
                return best;
            }
            // Pop the next child that can still hold a closer hit.
            loop {
                if sp == 0 {
                    return best;
                }
                sp -= 1;
                // SAFETY: every entry below sp was written before sp passed it.
                let e = unsafe { stack[sp].assume_init() };
                if e.t <= t_hi {
                    cur = e;
                    break;
                }
            }
        }
    }
    /// Tests the leaf `e` (a [`Tri4`] run) and records a better hit in `best` / `t_hi`;
    /// returns whether it found one (any hit: the first found, and the caller stops). The best
    /// hit is the least `(t, prim)`: on an exact tie in `t` the lower prim id (input index)
    /// wins, so the result does not depend on the order in which nodes are visited (ISA,
    /// packet or single ray, thread), nor on which of a pre-split triangle's leaves it is met
    /// in, nor on the tree at all: it is the brute-force answer. A two-block leaf is tested in
    /// one 8-lane pass where `AVX2`.
    #[inline(always)]
    fn leaf<const ANY: bool, const AVX2: bool>(
        &self,
        e: Entry,
        rs: &RaySpace,
        t_min: f32,
        t_hi: &mut f32,
        best: &mut Option<(u32, Hit)>,
    ) -> bool {
        let (first, n) = (e.a() as usize, e.n() as usize);
        #[cfg(target_arch = "x86_64")]
        if AVX2 && n > 4 {
            // SAFETY: AVX2 = true only inside the `_avx2` traversals (as in `test8`); a leaf of
            // more than four triangles has two blocks (MAX_LEAF = 8).
            let c = unsafe {
                self.blocks[first].candidates8_avx2(&self.blocks[first + 1], rs, (1u32 << n) - 1, t_min, *t_hi)
            };
            return self.take::<ANY>(&c, first * 4, rs, t_min, t_hi, best);
        }
        let mut found = false;
        for b in 0..n.div_ceil(4) {
            let blk = &self.blocks[first + b];
            let valid = if n - 4 * b >= 4 { 0xF } else { (1u32 << (n - 4 * b)) - 1 };
            let c = blk.candidates(rs, valid, t_min, *t_hi);
            if self.take::<ANY>(&c, (first + b) * 4, rs, t_min, t_hi, best) {
                if ANY {
                    return true;
                }
                found = true;
            }
        }
        found
    }

    /// The hits among a block test's candidate lanes (lane k is leaf-order slot `slot0 + k`),
    /// in lane order, as [`Bvh::leaf`] describes.
    #[inline(always)]
    fn take<const ANY: bool>(
        &self,
        c: &Candidates,
        slot0: usize,
        rs: &RaySpace,
        t_min: f32,
        t_hi: &mut f32,
        best: &mut Option<(u32, Hit)>,
    ) -> bool {
        let mut found = false;
        let mut m = c.fast | c.slow;
        while m != 0 {
            let k = m.trailing_zeros() as usize;
            m &= m - 1;
            let slot = slot0 + k;
            let blk = &self.blocks[slot / 4];
            let (prim, tri) = (blk.prim[slot % 4], || blk.lane(slot % 4));
            if ANY {
                // Any hit in (t_min, t_max) will do: fast lanes are hits unless they tie
                // with t_max itself.
                let h = if c.fast & (1 << k) != 0 {
                    (c.t[k] < *t_hi).then_some(Hit { t: c.t[k], u: c.u[k], v: c.v[k] })
                } else {
                    triangle::intersect(rs, &tri(), t_min, *t_hi)
                };
                if let Some(h) = h {
                    *best = Some((prim, h));
                    return true;
                }
                continue;
            }
            let h = if c.fast & (1 << k) != 0 {
                Some(Hit { t: c.t[k], u: c.u[k], v: c.v[k] })
            } else {
                // Up to and including t_hi (ties), as the fast lanes.
                let hi = if best.is_some() { t_hi.next_up() } else { *t_hi };
                triangle::intersect(rs, &tri(), t_min, hi)
            };
            if let Some(h) = h.filter(|h| beats(h.t, prim, *t_hi, best.map(|b| b.0))) {
                *t_hi = h.t;
                *best = Some((prim, h));
                found = true;
            }
        }
        found
    }
}

/// One triangle (`tri[j]`: vertex j along the sheared space's axes, prim id `prim`) against
/// the rays `rays` of a packet's lanes ([`watertight4`]): a fast hit that beats the
/// lane's best (`t < t_max`, or a tie with a lower prim) becomes it. Returns the lanes
/// that need the scalar test's fallback, and the lanes whose best it became.
/// Sixteen lanes an instruction ([`lanes_tri_avx512`]) where `Z` (inside the `_avx512`
/// traversals; camera rays 0.98–0.99 of the time with [`lanes_tri_avx2`] there, Sponza's shadow
/// rays 0.976), eight ([`lanes_tri_avx2`]) where `AVX2` (inside the `_avx2` traversals), else
/// four.
#[inline(always)]
fn lanes_tri<const AVX2: bool, const Z: bool>(
    space: &SpaceLanes,
    tri: &[[f32; 3]; 3],
    prim: u32,
    rays: Mask,
    t_min: &[f32; PACKET],
    t_max: &mut [f32; PACKET],
    best: &mut BestLanes,
) -> (Mask, Mask) {
    #[cfg(target_arch = "x86_64")]
    if Z {
        // SAFETY: Z = true only inside the `_avx512` traversals.
        return unsafe { lanes_tri_avx512(space, tri, prim, rays, t_min, t_max, best) };
    }
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        // SAFETY: AVX2 = true only inside the `_avx2` traversals (as in `test8`).
        return unsafe { lanes_tri_avx2(space, tri, prim, rays, t_min, t_max, best) };
    }
    let (mut slow_all, mut better_all) = (0, 0);
    for q in 0..PACKET / 4 {
        let qm = ((rays >> (4 * q)) & 0xF) as u32;
        if qm == 0 {
            continue;
        }
        let ld = |x: &[f32; PACKET]| Vec4::from_slice(&x[4 * q..4 * q + 4]);
        let v = tri.map(|vj| vj.map(Vec4::splat));
        let (o, s) = (space.org.each_ref().map(ld), space.shear.each_ref().map(ld));
        let Some(h) = watertight4(&v, o, s, ld(t_min), ld(t_max), qm) else { continue };
        slow_all |= Mask::from(h.slow) << (4 * q);
        let fast = h.fast;
        if fast == 0 {
            continue;
        }
        let (ta, ua, va) = (h.t.to_array(), h.u.to_array(), h.v.to_array());
        for l in 0..4 {
            let i = 4 * q + l;
            let found = best.found >> i & 1 != 0;
            if fast >> l & 1 != 0 && beats(ta[l], prim, t_max[i], found.then_some(best.prim[i])) {
                t_max[i] = ta[l];
                (best.prim[i], best.u[i], best.v[i]) = (prim, ua[l], va[l]);
                best.found |= 1 << i;
                better_all |= 1 << i;
            }
        }
    }
    (slow_all, better_all)
}

/// [`lanes_tri`] in eight-lane AVX2 operations; the same results lane by lane.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn lanes_tri_avx2(
    space: &SpaceLanes,
    tri: &[[f32; 3]; 3],
    prim: u32,
    rays: Mask,
    t_min: &[f32; PACKET],
    t_max: &mut [f32; PACKET],
    best: &mut BestLanes,
) -> (Mask, Mask) {
    use super::wide::watertight8_avx2;
    use std::arch::x86_64::*;
    let (mut slow_all, mut better_all) = (0, 0);
    let prim_v = _mm256_set1_epi32(prim as i32);
    for g in 0..PACKET / 8 {
        let gm = ((rays >> (8 * g)) & 0xFF) as u32;
        if gm == 0 {
            continue;
        }
        // SAFETY: every array is 32-byte aligned (the structs are) and PACKET lanes long, so each
        // 8-lane group starts on a 32-byte boundary; `t_min`/`t_max` are `RayLanes` rows.
        unsafe {
            let ld = |x: &[f32; PACKET]| _mm256_load_ps(x.as_ptr().add(8 * g));
            // Element by element, not with array `map` (see `Tri4::candidates8_avx2`).
            let row = |j: usize| [_mm256_set1_ps(tri[j][0]), _mm256_set1_ps(tri[j][1]), _mm256_set1_ps(tri[j][2])];
            let v = [row(0), row(1), row(2)];
            let o = [ld(&space.org[0]), ld(&space.org[1]), ld(&space.org[2])];
            let s = [ld(&space.shear[0]), ld(&space.shear[1]), ld(&space.shear[2])];
            let t_hi = ld(t_max);
            let Some(h) = watertight8_avx2(&v, o, s, ld(t_min), t_hi, gm) else { continue };
            slow_all |= Mask::from(h.slow) << (8 * g);
            let (t, fast) = (h.t, h.fast);
            let before = _mm256_cmp_ps::<_CMP_LT_OQ>(t, t_hi);
            // better = t < t_hi || (t == t_hi && prim < best prim): prims are below 2^31
            // (`Bvh::build`).
            let best_prim = _mm256_load_si256(best.prim.as_ptr().add(8 * g) as *const __m256i);
            let tie = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_EQ_OQ>(t, t_hi),
                _mm256_castsi256_ps(_mm256_cmpgt_epi32(best_prim, prim_v)),
            );
            let better = _mm256_and_ps(fast, _mm256_or_ps(before, tie));
            let tm = _mm256_movemask_ps(better) as u32 & gm;
            if tm == 0 {
                continue;
            }
            let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
            let active = _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(tm as i32), bits), bits);
            let take = _mm256_castsi256_ps(active);
            let keep_t = |old: __m256, new: __m256| _mm256_blendv_ps(old, new, take);
            _mm256_store_ps(t_max.as_mut_ptr().add(8 * g), keep_t(t_hi, t));
            let (bu, bv) = (ld(&best.u), ld(&best.v));
            _mm256_store_ps(best.u.as_mut_ptr().add(8 * g), keep_t(bu, h.u));
            _mm256_store_ps(best.v.as_mut_ptr().add(8 * g), keep_t(bv, h.v));
            let ns = _mm256_blendv_epi8(best_prim, prim_v, active);
            _mm256_store_si256(best.prim.as_mut_ptr().add(8 * g) as *mut __m256i, ns);
            best.found |= Mask::from(tm) << (8 * g);
            better_all |= Mask::from(tm) << (8 * g);
        }
    }
    (slow_all, better_all)
}

/// [`lanes_tri`] in sixteen-lane AVX-512 operations; the same results lane by lane.
///
/// # Safety
/// The CPU must support AVX-512 F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
#[inline]
unsafe fn lanes_tri_avx512(
    space: &SpaceLanes,
    tri: &[[f32; 3]; 3],
    prim: u32,
    rays: Mask,
    t_min: &[f32; PACKET],
    t_max: &mut [f32; PACKET],
    best: &mut BestLanes,
) -> (Mask, Mask) {
    use super::wide::watertight16_avx512;
    use std::arch::x86_64::*;
    let (mut slow_all, mut better_all): (Mask, Mask) = (0, 0);
    let prim_v = _mm512_set1_epi32(prim as i32);
    for g in 0..PACKET / 16 {
        let gm = ((rays >> (16 * g)) & 0xFFFF) as u32;
        if gm == 0 {
            continue;
        }
        // SAFETY: every array is PACKET (a multiple of 16) lanes long, read unaligned.
        unsafe {
            let ld = |x: &[f32; PACKET]| _mm512_loadu_ps(x.as_ptr().add(16 * g));
            let row = |j: usize| [_mm512_set1_ps(tri[j][0]), _mm512_set1_ps(tri[j][1]), _mm512_set1_ps(tri[j][2])];
            let v = [row(0), row(1), row(2)];
            let o = [ld(&space.org[0]), ld(&space.org[1]), ld(&space.org[2])];
            let s = [ld(&space.shear[0]), ld(&space.shear[1]), ld(&space.shear[2])];
            let t_hi = ld(t_max);
            let Some(h) = watertight16_avx512(&v, o, s, ld(t_min), t_hi, gm) else { continue };
            slow_all |= Mask::from(h.slow) << (16 * g);
            // better = t < t_hi || (t == t_hi && prim < best prim), as `lanes_tri_avx2`.
            let best_prim = _mm512_loadu_epi32(best.prim.as_ptr().add(16 * g) as *const i32);
            let before = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(h.t, t_hi);
            let tie = _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(h.t, t_hi) & _mm512_cmpgt_epi32_mask(best_prim, prim_v);
            let tm = u32::from(h.fast & (before | tie)) & gm;
            if tm == 0 {
                continue;
            }
            let k = tm as u16;
            _mm512_storeu_ps(t_max.as_mut_ptr().add(16 * g), _mm512_mask_blend_ps(k, t_hi, h.t));
            let (bu, bv) = (ld(&best.u), ld(&best.v));
            _mm512_storeu_ps(best.u.as_mut_ptr().add(16 * g), _mm512_mask_blend_ps(k, bu, h.u));
            _mm512_storeu_ps(best.v.as_mut_ptr().add(16 * g), _mm512_mask_blend_ps(k, bv, h.v));
            let ns = _mm512_mask_blend_epi32(k, best_prim, prim_v);
            _mm512_storeu_epi32(best.prim.as_mut_ptr().add(16 * g) as *mut i32, ns);
            best.found |= Mask::from(tm) << (16 * g);
            better_all |= Mask::from(tm) << (16 * g);
        }
    }
    (slow_all, better_all)
}

/// Whether a hit at `t` on triangle `prim` beats the best so far, at `t_hi` on `best_prim`
/// (`None`: no hit yet, `t_hi` the ray's `t_max`): the least `(t, prim)` wins, so the best hit
/// does not depend on the order in which a ray meets its candidates ([`Bvh::take`]).
#[inline(always)]
fn beats(t: f32, prim: u32, t_hi: f32, best_prim: Option<u32>) -> bool {
    t < t_hi || best_prim.is_some_and(|p| t == t_hi && prim < p)
}

/// Largest component (no NaN handling: callers pass none).
#[inline(always)]
fn max3(v: Vec3A) -> f32 {
    let (x, y, z) = (v.x, v.y, v.z);
    let m = if y > x { y } else { x };
    if z > m {
        z
    } else {
        m
    }
}

#[inline(always)]
fn min3(v: Vec3A) -> f32 {
    let (x, y, z) = (v.x, v.y, v.z);
    let m = if y < x { y } else { x };
    if z < m {
        z
    } else {
        m
    }
}

/// The eight-child slab test on the instruction set `AVX2` names.
#[inline(always)]
fn test8<const GUARD: bool, const AVX2: bool>(tr: &TravRay, n: &Node8, t_min: f32, t_max: f32) -> (u32, [f32; WIDTH]) {
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        // SAFETY: AVX2 = true is only instantiated inside `traverse_avx2`, which runs only
        // where the CPU has AVX2.
        return unsafe { tr.test8_avx2::<GUARD>(n, t_min, t_max) };
    }
    tr.test8::<GUARD>(n, t_min, t_max)
}

/// Collapses the binary tree into wide nodes and leaf blocks, depth first.
struct Collapse<'a> {
    pairs: &'a [BuildPair],
    refs: &'a [PrimRef],
    tris: &'a [[Vec3; 3]],
    nodes: Vec<Node8>,
    blocks: Vec<Tri4>,
    leaves: usize,
}

impl Collapse<'_> {
    /// Emits a wide node over `kids` (binary nodes), first opening the interior kid of
    /// largest area until there are [`WIDTH`]; returns its index.
    fn node(&mut self, first: &[Node]) -> u32 {
        let mut kids = [Node::EMPTY; WIDTH];
        kids[..first.len()].copy_from_slice(first);
        let mut len = first.len();
        while len < WIDTH {
            let open = (0..len).filter(|&k| !kids[k].is_leaf()).max_by(|&a, &b| {
                half_area_f64((kids[a].min, kids[a].max)).total_cmp(&half_area_f64((kids[b].min, kids[b].max)))
            });
            let Some(k) = open else { break };
            let [l, r] = self.pairs[kids[k].a as usize];
            kids[k] = l;
            kids[len] = r;
            len += 1;
        }
        let idx = self.nodes.len();
        self.nodes.push(Node8::EMPTY);
        let mut out = Node8::EMPTY;
        for (k, c) in kids[..len].iter().enumerate() {
            let (child, n) = if c.is_leaf() {
                self.leaf(&[*c])
            } else {
                let [l, r] = self.pairs[c.a as usize];
                if l.is_leaf() && r.is_leaf() && (l.n + r.n) as usize <= MAX_LEAF {
                    // A kid of two small leaves, left over once this node is full, would be
                    // a wide node of two children: a fetch of its own on the way to them. It
                    // is one leaf instead, its box the kid's (two blocks are one 8-lane test).
                    // A third of the 1M sphere's and Sponza's wide nodes were such; the tree
                    // is 11–12 % smaller and single rays 2–5 % faster there (docs/performance.md).
                    self.leaf(&[l, r])
                } else {
                    (self.node(&[l, r]), 0)
                }
            };
            out.set_child(k, c.min, c.max, child, n);
        }
        self.nodes[idx] = out;
        idx as u32
    }

    /// Emits the blocks of one leaf holding the references of the binary leaves `parts` (at
    /// most [`MAX_LEAF`] in all); returns the first block's index and the number of distinct
    /// triangles stored.
    fn leaf(&mut self, parts: &[Node]) -> (u32, u32) {
        self.leaves += 1;
        let first = self.blocks.len();
        // A pre-split triangle's pieces may share a leaf: it is stored once (no allocation:
        // a leaf holds at most MAX_LEAF references).
        let mut buf = [0u32; MAX_LEAF];
        let mut m = 0;
        for p in parts {
            for r in &self.refs[p.a as usize..(p.a + p.n) as usize] {
                buf[m] = r.idx();
                m += 1;
            }
        }
        let all = &mut buf[..m];
        all.sort_unstable();
        let mut len = 0;
        for i in 0..all.len() {
            if len == 0 || all[len - 1] != all[i] {
                all[len] = all[i];
                len += 1;
            }
        }
        let ids = &all[..len];
        for chunk in ids.chunks(4) {
            let lane = |k: usize| chunk[k.min(chunk.len() - 1)];
            let t: [TriVerts; 4] = std::array::from_fn(|k| verts(&self.tris[lane(k) as usize]));
            self.blocks.push(Tri4 {
                v: std::array::from_fn(|j| std::array::from_fn(|a| Vec4::from_array(t.map(|tri| tri[j][a])))),
                prim: std::array::from_fn(lane),
            });
        }
        (first as u32, ids.len() as u32)
    }
}

fn verts(t: &[Vec3; 3]) -> TriVerts {
    t.map(|p| p.to_array())
}

fn half_area_f64((min, max): ([f32; 3], [f32; 3])) -> f64 {
    let e: [f64; 3] = std::array::from_fn(|i| f64::from(max[i]) - f64::from(min[i]));
    e[0] * e[1] + e[1] * e[2] + e[2] * e[0]
}

// ---------------------------------------------------------------- build --

struct Ctx<'a> {
    area_scale: f32,
    /// The input triangles (spatial splits cut references to them).
    tris: &'a [[Vec3; 3]],
    /// Least overlap (scaled half area) of an object split's sides for which a spatial split
    /// is tried ([`SPATIAL_OVERLAP`] of the root's); infinite: never.
    spatial_area: f32,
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

    fn from_box(lo: [f32; 3], hi: [f32; 3], idx: u32) -> Self {
        PrimRef {
            lo: Vec3A::from_array(lo).extend((idx & 0xFFFF) as f32),
            hi: Vec3A::from_array(hi).extend((idx >> 16) as f32),
        }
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

/// Outcome of splitting a node: the left child's `mid` references at `refs[..mid]`, its slice
/// `refs[..rstart]` (its references and its share of the free room), the right child's `nr`
/// at `refs[rstart..]`, with their boxes and centroid boxes.
struct Split {
    mid: usize,
    rstart: usize,
    nr: usize,
    bounds: [Aabb; 2],
    cbounds: [Aabb; 2],
}

/// A subtree to build: the `n` references at the front of its slice of the build's array
/// (the rest of the slice: free room for the spatial splits' extra references), the slice's
/// start `base` in that array, the references' box and centroid box, and the depth.
struct Span {
    n: usize,
    base: usize,
    bounds: Aabb,
    cb: Aabb,
    depth: u32,
}

impl Split {
    /// The children of the split of `parent`: the left at the front of its slice, the right
    /// from `rstart` on.
    fn children(&self, parent: &Span) -> [Span; 2] {
        let depth = parent.depth + 1;
        [
            Span { n: self.mid, base: parent.base, bounds: self.bounds[0], cb: self.cbounds[0], depth },
            Span { n: self.nr, base: parent.base + self.rstart, bounds: self.bounds[1], cb: self.cbounds[1], depth },
        ]
    }
}

/// Nodes hanging below a node returned by [`build_par`].
enum Sub {
    Leaf,
    /// A serially built subtree: its pairs, interior `a` relative to it.
    Serial(Vec<BuildPair>),
    /// A parallel split: both children and what hangs below them.
    Par(Box<(Node, Sub, Node, Sub)>),
}

/// The subtree of `t` over `refs`, `t`'s slice.
fn build_par(refs: &mut [PrimRef], t: &Span, ctx: &Ctx) -> (Node, Sub) {
    if t.n < PAR_MIN {
        let mut out = Vec::new();
        let node = build_serial(refs, t, ctx, &mut out);
        let sub = if node.is_leaf() { Sub::Leaf } else { Sub::Serial(out) };
        return (node, sub);
    }
    match split_node(refs, t, ctx) {
        None => (Node::new(&t.bounds, t.base as u32, t.n as u32), Sub::Leaf),
        Some(s) => {
            let (l, r) = refs.split_at_mut(s.rstart);
            let [lt, rt] = s.children(t);
            let ((ln, ls), (rn, rs)) = rayon::join(|| build_par(l, &lt, ctx), || build_par(r, &rt, ctx));
            (Node::new(&t.bounds, 0, 0), Sub::Par(Box::new((ln, ls, rn, rs))))
        }
    }
}

/// Depth-first build into `out`; returns the subtree root (which the caller
/// places). Children pairs are pushed before their subtrees, so a pair is
/// followed in memory by its left child's subtree.
fn build_serial(refs: &mut [PrimRef], t: &Span, ctx: &Ctx, out: &mut Vec<BuildPair>) -> Node {
    match split_node(refs, t, ctx) {
        None => Node::new(&t.bounds, t.base as u32, t.n as u32),
        Some(s) => {
            let p = out.len();
            out.push([Node::EMPTY; 2]);
            let (l, r) = refs.split_at_mut(s.rstart);
            let [lt, rt] = s.children(t);
            let ln = build_serial(l, &lt, ctx, out);
            let rn = build_serial(r, &rt, ctx, out);
            out[p] = [ln, rn];
            Node::new(&t.bounds, p as u32, 0)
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

/// Intersection cost of `n` triangles in units of one 4-wide block test: leaves are tested
/// four triangles at a time, so 1-4 cost the same.
#[inline(always)]
fn blocks(n: u32) -> f32 {
    n.div_ceil(4) as f32
}

#[cfg(any(test, not(target_arch = "x86_64")))]
#[inline(always)]
fn bin_of(f: f32) -> usize {
    // `as` saturates (NaN -> 0), so this is always a valid bin.
    (f as usize).min(BINS - 1)
}

/// [`bin_of`] of the three axes at once: the same bins (NaN and negatives to 0, at most
/// `BINS - 1`), clamped as floats and truncated in one instruction where SSE2 has it.
#[inline(always)]
fn bins3(f: Vec3A) -> [usize; 3] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86_64. `_mm_max_ps(x, 0)` gives 0 where x is NaN (the
        // second operand), so the lanes truncated are finite and in [0, BINS - 1].
        let i: [i32; 4] = unsafe {
            let v = _mm_min_ps(_mm_max_ps(__m128::from(f), _mm_setzero_ps()), _mm_set1_ps((BINS - 1) as f32));
            std::mem::transmute(_mm_cvttps_epi32(v))
        };
        [i[0] as usize, i[1] as usize, i[2] as usize]
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        f.to_array().map(bin_of)
    }
}

/// Chooses and performs a split, or returns `None` for a leaf.
#[inline(always)]
fn split_node(refs: &mut [PrimRef], t: &Span, ctx: &Ctx) -> Option<Split> {
    split_node_with::<true>(refs, t, ctx)
}

/// [`split_node`]; `BOUND`: nodes of one block that a lower bound of every split's cost
/// already makes leaves skip the bins (the same choice, see [`small_leaf_by_bound`]).
/// The node's references are `all[..t.n]`; the rest of `all` is free room, which the children
/// share (and a spatial split's extra references take).
fn split_node_with<const BOUND: bool>(all: &mut [PrimRef], t: &Span, ctx: &Ctx) -> Option<Split> {
    let (n, bounds, cb, depth) = (t.n, &t.bounds, &t.cb, t.depth);
    let free = all.len() - n;
    let refs = &mut all[..n];
    if n <= 1 {
        return None;
    }
    let cext = cb.max - cb.min;
    if cext.max_element() <= 0.0 {
        // All centroids coincide: no plane separates them, so split by
        // count only when the leaf would be too large.
        return (n > MAX_LEAF).then(|| {
            let sp = split_at(&all[..n], n / 2);
            spread(all, sp)
        });
    }
    if depth >= SAH_DEPTH {
        return (n > MAX_LEAF).then(|| {
            let sp = median_split(&mut all[..n], cb);
            spread(all, sp)
        });
    }
    // Half the nodes the build visits hold at most four references, and nearly all of them
    // become leaves: this spares them the bins' set-up and sweep (the build −4 to −10 %).
    if BOUND && small_leaf_by_bound(refs, bounds, ctx.area_scale) {
        return None;
    }

    // Bin all three axes in one pass over the references.
    let scale = Vec3A::select(cext.cmpgt(Vec3A::ZERO), Vec3A::splat(BINS as f32) / cext, Vec3A::ZERO);
    let cmin = cb.min;
    let mut bins = [[Aabb::EMPTY; BINS]; 3];
    let mut counts = [[0u32; BINS]; 3];
    if n >= QUAD_BINS_MIN {
        bin_in_turn::<3>(refs, cmin, scale, &mut bins, &mut counts);
    } else if n >= DUAL_BINS_MIN {
        bin_in_turn::<1>(refs, cmin, scale, &mut bins, &mut counts);
    } else {
        bin_in_turn::<0>(refs, cmin, scale, &mut bins, &mut counts);
    }

    // Sweep: cost of "left = bins[..i]" is A_L * B_L + A_R * B_R, B the 4-triangle blocks (the
    // node-area and traversal terms are added for the leaf decision below). Only the non-empty
    // bins are visited: a split just after an empty bin has the same two sides, so the same
    // cost, as the split just before it, and the first of equal costs wins either way (the
    // choice is that of the sweep over every bin). Small nodes, most of the tree, have few.
    let s = ctx.area_scale;
    let scale_arr = scale.to_array();
    let mut best = (f32::INFINITY, 0usize, 0usize);
    for axis in 0..3 {
        if scale_arr[axis] == 0.0 {
            continue;
        }
        let mut idx = [0u8; BINS];
        let mut m = 0;
        for (i, &c) in counts[axis].iter().enumerate() {
            idx[m] = i as u8;
            m += (c != 0) as usize;
        }
        if m < 2 {
            continue;
        }
        // right_area[t] / right_count[t]: the bins idx[t..m].
        let mut right_area = [0.0f32; BINS];
        let mut right_count = [0u32; BINS];
        let (mut acc, mut cnt) = (Aabb::EMPTY, 0u32);
        for t in (1..m).rev() {
            let b = idx[t] as usize;
            acc = acc.union(&bins[axis][b]);
            cnt += counts[axis][b];
            right_area[t] = acc.half_area(s);
            right_count[t] = cnt;
        }
        let (mut acc, mut cnt) = (Aabb::EMPTY, 0u32);
        for t in 0..m - 1 {
            let b = idx[t] as usize;
            acc = acc.union(&bins[axis][b]);
            cnt += counts[axis][b];
            let cost = acc.half_area(s) * blocks(cnt) + right_area[t + 1] * blocks(right_count[t + 1]);
            if cost < best.0 {
                best = (cost, axis, b + 1);
            }
        }
    }
    let (cost, axis, split) = best;
    if !cost.is_finite() {
        return (n > MAX_LEAF).then(|| {
            let sp = median_split(&mut all[..n], cb);
            spread(all, sp)
        });
    }
    let lb = bins[axis][..split].iter().fold(Aabb::EMPTY, |a, b| a.union(b));
    let rb = bins[axis][split..].iter().fold(Aabb::EMPTY, |a, b| a.union(b));

    // A spatial split where the object split's sides overlap (Stich et al. 2009), if it costs
    // less and its extra references fit the free room.
    let mut spatial = None;
    if free > 0 && n >= SPATIAL_MIN {
        let overlap = Aabb { min: lb.min.max(rb.min), max: lb.max.min(rb.max) };
        let a = overlap.half_area(s);
        if overlap.min.cmple(overlap.max).all()
            && a > ctx.spatial_area
            && a > SPATIAL_OVERLAP_NODE * bounds.half_area(s)
        {
            spatial = spatial_sweep(refs, bounds, free, ctx).filter(|sp| sp.0 < cost);
        }
    }
    let cost = spatial.map_or(cost, |sp| sp.0);
    if n <= MAX_LEAF && leaf_pays(n, bounds.half_area(s), cost) {
        return None;
    }
    if let Some((_, saxis, pos)) = spatial {
        if let Some(sp) = spatial_split(all, n, saxis, pos, ctx) {
            return Some(sp);
        }
    }
    let refs = &mut all[..n];

    // Partition with exactly the binning arithmetic, tracking the children's
    // centroid boxes on the way; their boxes come from the bins.
    let left = |c: Vec3A| bins3((c - cmin) * scale)[axis] < split;
    let n_left = counts[axis][..split].iter().sum::<u32>() as usize;
    if (32..=PAR_MIN).contains(&n) {
        // The right side written straight to where `spread` would move it.
        let rstart = n_left + share(free, n_left, n - n_left);
        let (lcb, rcb) = partition_stable(all, n, n_left, rstart, left);
        return Some(Split { mid: n_left, rstart, nr: n - n_left, bounds: [lb, rb], cbounds: [lcb, rcb] });
    }
    let (i, lcb, rcb) = partition_swap(refs, left);
    debug_assert_eq!(i, n_left);
    Some(spread(all, Split { mid: i, rstart: i, nr: n - i, bounds: [lb, rb], cbounds: [lcb, rcb] }))
}

/// The left child's share of `free` slots, in proportion to the children's references.
#[inline(always)]
fn share(free: usize, nl: usize, nr: usize) -> usize {
    (free as u128 * nl as u128 / (nl + nr) as u128) as usize
}

/// The split `s` of `all`'s first `s.mid + s.nr` references (the right child's right after the
/// left's) with the free room after them shared in proportion to the children's references:
/// the right child's move up by the left child's share.
fn spread(all: &mut [PrimRef], mut s: Split) -> Split {
    let (nl, nr) = (s.mid, s.nr);
    let k = share(all.len() - nl - nr, nl, nr);
    if k > 0 {
        all.copy_within(nl..nl + nr, nl + k);
    }
    s.rstart = nl + k;
    s
}

/// The cheapest spatial split of the node `refs` (box `bounds`) that adds at most `free`
/// references: `(cost, axis, plane)`, the cost as the object sweep's (sides' areas times
/// their blocks). The box's longest axis is cut into [`SPATIAL_BINS`] slabs, each reference
/// into a piece in every slab its box spans; a plane's left side holds the references entering
/// a slab before it, its right side those leaving one after it.
fn spatial_sweep(refs: &[PrimRef], bounds: &Aabb, free: usize, ctx: &Ctx) -> Option<(f32, usize, f32)> {
    let s = ctx.area_scale;
    let n = refs.len();
    let ext = (bounds.max - bounds.min).to_array();
    let axis = (0..3).fold(0, |m, i| if ext[i] > ext[m] { i } else { m });
    let (lo, hi) = (bounds.min.to_array()[axis], bounds.max.to_array()[axis]);
    let nb = SPATIAL_BINS;
    let w = (hi - lo) / nb as f32;
    if !(w > 0.0) || !w.is_finite() {
        return None;
    }
    // Only large references gain from cuts: none where every one is below a quarter of the
    // axis (on the bunny, whose nodes overlap as much, the sweeps found nothing but took a
    // fifth of the build; a pass over the boxes alone costs a fraction of that).
    if !refs.iter().any(|r| r.hi().to_array()[axis] - r.lo().to_array()[axis] > SPATIAL_LARGE * (hi - lo)) {
        return None;
    }
    let plane = |k: usize| lo + w * k as f32;
    let bin = |x: f32| (((x - lo) / w) as usize).min(nb - 1);
    let mut bins = [Aabb::EMPTY; SPATIAL_BINS];
    let mut entry = [0u32; SPATIAL_BINS];
    let mut exit = [0u32; SPATIAL_BINS];
    for r in refs {
        let (rlo, rhi) = (r.lo(), r.hi());
        let (b0, b1) = (bin(rlo.to_array()[axis]), bin(rhi.to_array()[axis]));
        entry[b0] += 1;
        exit[b1] += 1;
        if b0 == b1 {
            bins[b0].grow(rlo, rhi);
            continue;
        }
        // The slabs' boxes only estimate the cost (the split itself cuts conservatively):
        // each is the box of the triangle's vertices in the slab and its edges' crossings
        // of the slab's two planes, clamped to the reference's box, in plain f32.
        let t = ctx.tris[r.idx() as usize].map(Vec3A::from);
        let ta = t.map(|p| p.to_array()[axis]);
        let crossings = |p: f32, b: &mut Aabb| {
            for i in 0..3 {
                let j = (i + 1) % 3;
                if (ta[i] < p) != (ta[j] < p) {
                    let x = t[i] + (t[j] - t[i]) * ((p - ta[i]) / (ta[j] - ta[i]));
                    b.grow_point(x);
                }
            }
        };
        let (rl, rh) = (rlo.to_array()[axis], rhi.to_array()[axis]);
        // A slab's upper plane is the next one's lower plane: its crossings are taken once.
        let (mut p0, mut at_p0) = (plane(b0).max(rl), Aabb::EMPTY);
        crossings(p0, &mut at_p0);
        for (b, slab) in bins.iter_mut().enumerate().take(b1 + 1).skip(b0) {
            let p1 = plane(b + 1).min(rh);
            let mut at_p1 = Aabb::EMPTY;
            crossings(p1, &mut at_p1);
            let mut bx = at_p0.union(&at_p1);
            for (k, &a) in ta.iter().enumerate() {
                if a >= p0 && a <= p1 {
                    bx.grow_point(t[k]);
                }
            }
            // The next slab's lower plane (the same plane unless this reference starts past it).
            let next = plane(b + 1).max(rl);
            if next == p1 {
                at_p0 = at_p1;
            } else {
                at_p0 = Aabb::EMPTY;
                crossings(next, &mut at_p0);
            }
            p0 = next;
            let c = Aabb { min: bx.min.max(rlo), max: bx.max.min(rhi) };
            if c.min.cmple(c.max).all() {
                slab.grow(c.min, c.max);
            }
        }
    }
    let mut right_area = [0.0f32; SPATIAL_BINS];
    let mut right_count = [0u32; SPATIAL_BINS];
    let (mut acc, mut cnt) = (Aabb::EMPTY, 0u32);
    for k in (1..nb).rev() {
        acc = acc.union(&bins[k]);
        cnt += exit[k];
        right_area[k] = acc.half_area(s);
        right_count[k] = cnt;
    }
    let mut best: Option<(f32, usize, f32)> = None;
    let (mut acc, mut cnt) = (Aabb::EMPTY, 0u32);
    for k in 1..nb {
        acc = acc.union(&bins[k - 1]);
        cnt += entry[k - 1];
        let (nl, nr) = (cnt as usize, right_count[k] as usize);
        if nl == 0 || nr == 0 || nl + nr > n + free {
            continue;
        }
        let cost = acc.half_area(s) * blocks(nl as u32) + right_area[k] * blocks(nr as u32);
        if best.is_none_or(|b| cost < b.0) {
            best = Some((cost, axis, plane(k)));
        }
    }
    best
}

/// Splits `all[..n]` at the plane `x[axis] = pos`: references on one side go there, those
/// crossing it are cut in two ([`presplit::split_at_plane`]) while the free room lasts, and
/// then go whole to the side of their centre; the children share the free room left
/// ([`spread`]). `None` (nothing moved) where one side would be empty.
fn spatial_split(all: &mut [PrimRef], n: usize, axis: usize, pos: f32, ctx: &Ctx) -> Option<Split> {
    let mut free = all.len() - n;
    let (mut left, mut right) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for r in &all[..n] {
        let (lo, hi) = (r.lo().to_array()[axis], r.hi().to_array()[axis]);
        if hi <= pos {
            left.push(*r);
        } else if lo >= pos {
            right.push(*r);
        } else if free == 0 {
            if lo + hi < 2.0 * pos {
                left.push(*r)
            } else {
                right.push(*r)
            }
        } else {
            let t = ctx.tris[r.idx() as usize].map(|p| p.to_array().map(f64::from));
            match presplit::split_at_plane(&t, &(r.lo().to_array(), r.hi().to_array()), axis, pos) {
                [Some(l), Some(h)] => {
                    free -= 1;
                    left.push(PrimRef::from_box(l.0, l.1, r.idx()));
                    right.push(PrimRef::from_box(h.0, h.1, r.idx()));
                }
                [Some(l), None] => left.push(PrimRef::from_box(l.0, l.1, r.idx())),
                [None, Some(h)] => right.push(PrimRef::from_box(h.0, h.1, r.idx())),
                [None, None] => left.push(*r),
            }
        }
    }
    if left.is_empty() || right.is_empty() {
        return None;
    }
    let (nl, nr) = (left.len(), right.len());
    all[..nl].copy_from_slice(&left);
    all[nl..nl + nr].copy_from_slice(&right);
    let (l, r) = (scan(&left), scan(&right));
    Some(spread(all, Split { mid: nl, rstart: nl, nr, bounds: [l.0, r.0], cbounds: [l.1, r.1] }))
}

/// A reference into the bins of its centroid, on all three axes.
#[inline(always)]
fn bin(r: &PrimRef, cmin: Vec3A, scale: Vec3A, bins: &mut [[Aabb; BINS]; 3], counts: &mut [[u32; BINS]; 3]) {
    let (lo, hi) = (r.lo(), r.hi());
    let f = ((lo + hi) - cmin) * scale;
    for (axis, b) in bins3(f).into_iter().enumerate() {
        // `bins3` is below BINS already: the mask only spares the bounds check.
        let b = b & (BINS - 1);
        bins[axis][b].grow(lo, hi);
        counts[axis][b] += 1;
    }
}

/// The references binned into `bins` and `counts` (empty), by way of `1 + EXTRA` sets of bins
/// taking the references in turn: consecutive references often fall in the same bins, and
/// each would wait for the previous one's box to be stored and loaded again. Minima, maxima
/// and sums are exact, so the merged bins are those of one set.
#[inline(always)]
fn bin_in_turn<const EXTRA: usize>(
    refs: &[PrimRef],
    cmin: Vec3A,
    scale: Vec3A,
    bins: &mut [[Aabb; BINS]; 3],
    counts: &mut [[u32; BINS]; 3],
) {
    if EXTRA == 0 {
        for r in refs {
            bin(r, cmin, scale, bins, counts);
        }
        return;
    }
    let mut more_bins = [[[Aabb::EMPTY; BINS]; 3]; EXTRA];
    let mut more_counts = [[[0u32; BINS]; 3]; EXTRA];
    let groups = refs.chunks_exact(EXTRA + 1);
    let rest = groups.remainder();
    for g in groups {
        bin(&g[0], cmin, scale, bins, counts);
        for k in 0..EXTRA {
            bin(&g[k + 1], cmin, scale, &mut more_bins[k], &mut more_counts[k]);
        }
    }
    for r in rest {
        bin(r, cmin, scale, bins, counts);
    }
    for (mb, mc) in more_bins.iter().zip(&more_counts) {
        for axis in 0..3 {
            for b in 0..BINS {
                bins[axis][b] = bins[axis][b].union(&mb[axis][b]);
                counts[axis][b] += mc[axis][b];
            }
        }
    }
}

/// Whether a node of at most four references (one block) is a leaf by a lower bound of every
/// split's cost: each side's box holds some reference's box, so each side's half area is at
/// least that reference box's (the extents and the area's products and sums round
/// monotonically), and a side costs its area times one block; the cost of any split is then
/// at least the sum of the two least reference box areas, and where that bound already makes
/// the leaf pay ([`leaf_pays`] is monotonic in the cost), so does the sweep's least cost.
#[inline(always)]
fn small_leaf_by_bound(refs: &[PrimRef], bounds: &Aabb, s: f32) -> bool {
    if refs.len() > 4 {
        return false;
    }
    let (mut a1, mut a2) = (f32::INFINITY, f32::INFINITY);
    for r in refs {
        let a = Aabb { min: r.lo(), max: r.hi() }.half_area(s);
        (a1, a2) = if a < a1 { (a, a1) } else { (a1, a2.min(a)) };
    }
    leaf_pays(refs.len(), bounds.half_area(s), a1 + a2)
}

/// Whether a leaf of `n` references in a box of half area `area` costs no more than a split
/// of cost `cost` (its sides' areas times their blocks) and a node visit.
#[inline(always)]
fn leaf_pays(n: usize, area: f32, cost: f32) -> bool {
    blocks(n as u32) * BUILD_C_BLOCK * area <= C_TRAV * area + BUILD_C_BLOCK * cost
}

/// In-place partition by `left` (of a reference's doubled centroid) with the sides' centroid
/// boxes: returns the left count and the two boxes.
fn partition_swap(refs: &mut [PrimRef], left: impl Fn(Vec3A) -> bool) -> (usize, Aabb, Aabb) {
    let (mut i, mut j) = (0usize, refs.len());
    let (mut lcb, mut rcb) = (Aabb::EMPTY, Aabb::EMPTY);
    while i < j {
        let c = refs[i].centroid2();
        if left(c) {
            lcb.grow_point(c);
            i += 1;
        } else {
            rcb.grow_point(c);
            j -= 1;
            refs.swap(i, j);
        }
    }
    (i, lcb, rcb)
}

/// [`partition_swap`]'s sides of `all[..n]` (`n_left` known from the bins) with the right side
/// at `all[rstart..]`, order kept within each side, by way of a per-thread buffer and without a
/// branch per reference (the side of each is unpredictable: most of a swap partition's time
/// went to mispredictions). Returns the sides' centroid boxes.
fn partition_stable(
    all: &mut [PrimRef],
    n: usize,
    n_left: usize,
    rstart: usize,
    left: impl Fn(Vec3A) -> bool,
) -> (Aabb, Aabb) {
    thread_local! {
        static SCRATCH: std::cell::RefCell<Vec<PrimRef>> = const { std::cell::RefCell::new(Vec::new()) };
    }
    SCRATCH.with_borrow_mut(|tmp| {
        tmp.clear();
        tmp.extend_from_slice(&all[..n]);
        let (mut li, mut ri) = (0usize, rstart);
        let (mut lmin, mut lmax) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        let (mut rmin, mut rmax) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        for r in tmp.iter() {
            let c = r.centroid2();
            let is_l = left(c);
            let k = BVec3A::splat(is_l);
            lmin = lmin.min(Vec3A::select(k, c, Vec3A::INFINITY));
            lmax = lmax.max(Vec3A::select(k, c, Vec3A::NEG_INFINITY));
            rmin = rmin.min(Vec3A::select(k, Vec3A::INFINITY, c));
            rmax = rmax.max(Vec3A::select(k, Vec3A::NEG_INFINITY, c));
            let dst = if is_l { li } else { ri };
            all[dst] = *r;
            li += is_l as usize;
            ri += !is_l as usize;
        }
        debug_assert_eq!((li, ri), (n_left, rstart + n - n_left));
        (Aabb { min: lmin, max: lmax }, Aabb { min: rmin, max: rmax })
    })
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
    Split { mid, rstart: mid, nr: refs.len() - mid, bounds: [l.0, r.0], cbounds: [l.1, r.1] }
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

    /// Closest hit on every instruction set the CPU has; asserts they agree bit for bit.
    fn isect(bvh: &Bvh, ray: &Ray, t_min: f32, t_max: f32) -> Option<TriHit> {
        let base = bvh.intersect_isa(Isa::Baseline, ray, t_min, t_max);
        for isa in Isa::available() {
            let h = bvh.intersect_isa(isa, ray, t_min, t_max);
            assert_eq!(hit_bits(h), hit_bits(base), "{isa:?} vs Baseline, {ray:?}");
        }
        packet_agrees(bvh, ray, t_min, t_max);
        base
    }

    fn hit_bits(h: Option<TriHit>) -> Option<(u32, u32, u32, u32)> {
        h.map(|h| (h.t.to_bits(), h.prim, h.u.to_bits(), h.v.to_bits()))
    }

    /// Traces `ray` in a packet of coherent neighbours (jittered origins and directions, some
    /// with other intervals, packets of 1 to PACKET rays) on every ISA; asserts every lane
    /// equals the single-ray closest hit bit for bit.
    fn packet_agrees(bvh: &Bvh, ray: &Ray, t_min: f32, t_max: f32) {
        let h = ray.origin.x.to_bits() ^ ray.dir.y.to_bits().rotate_left(7) ^ ray.dir.z.to_bits().rotate_left(13);
        let len = 1 + (h as usize % PACKET);
        let lane = (h as usize / PACKET) % len;
        let scale = ray.dir.length();
        let mut rays = [*ray; PACKET];
        let (mut lo, mut hi) = ([t_min; PACKET], [t_max; PACKET]);
        for i in (0..len).filter(|&i| i != lane) {
            let j = (i as f32 - 7.5) * 2e-3;
            // Half the packets share the origin (the interval-arithmetic packet test).
            let o = if h & (1 << 20) != 0 { ray.origin + Vec3::new(j, -j, 0.5 * j) * scale } else { ray.origin };
            rays[i] = Ray::new(o, ray.dir + Vec3::new(-j, 0.3 * j, j) * scale);
            if i % 5 == 0 {
                hi[i] = t_max * 0.5;
            }
            if i % 7 == 0 {
                lo[i] = t_min + 0.1;
            }
        }
        for isa in Isa::available() {
            let mut out = [None; PACKET];
            bvh.intersect_packet_isa(isa, &rays[..len], &lo[..len], &hi[..len], &mut out[..len]);
            for i in 0..len {
                let want = bvh.intersect_isa(Isa::Baseline, &rays[i], lo[i], hi[i]);
                assert_eq!(hit_bits(out[i]), hit_bits(want), "{isa:?} packet lane {i}/{len}: {:?}", rays[i]);
            }
            // With record hints (prefetches only, here of wild addresses): the same hits.
            if h & 1 != 0 {
                let hint = RecordHint { addr: [0, usize::MAX - 4000], size: [56, 4096] };
                let mut hinted = [None; PACKET];
                let packet = RayPacket::from_rays(&rays[..len], &lo[..len], &hi[..len]);
                bvh.intersect_rays_isa(isa, &packet, &mut hinted[..len], hint);
                for i in 0..len {
                    assert_eq!(hit_bits(hinted[i]), hit_bits(out[i]), "{isa:?} hinted packet lane {i}/{len}");
                }
            }
            // In lanes (`TriLanes`), hinted or not: the same hits, and no lane past the rays.
            let packet = RayPacket::from_rays(&rays[..len], &lo[..len], &hi[..len]);
            let hint = if h & 2 != 0 {
                RecordHint { addr: [0, usize::MAX - 4000], size: [56, 4096] }
            } else {
                RecordHint::default()
            };
            let mut lanes = TriLanes { found: Mask::MAX, ..TriLanes::default() };
            bvh.intersect_lanes_isa(isa, &packet, &mut lanes, hint);
            assert_eq!(lanes.found.checked_shr(len as u32).unwrap_or(0), 0, "{isa:?} lanes past the packet");
            for (i, want) in out.iter().enumerate().take(len) {
                let got = (lanes.found >> i & 1 != 0).then(|| TriHit {
                    t: lanes.t[i],
                    prim: lanes.prim[i],
                    u: lanes.u[i],
                    v: lanes.v[i],
                });
                assert_eq!(hit_bits(got), hit_bits(*want), "{isa:?} packet lane {i}/{len} in lanes");
            }
        }
    }

    /// Any hit on every instruction set the CPU has; asserts they agree.
    fn occl(bvh: &Bvh, ray: &Ray, t_min: f32, t_max: f32) -> bool {
        let base = bvh.occluded_isa(Isa::Baseline, ray, t_min, t_max);
        for isa in Isa::available() {
            assert_eq!(bvh.occluded_isa(isa, ray, t_min, t_max), base, "{isa:?} vs Baseline, {ray:?}");
        }
        occl_packet_agrees(bvh, ray, t_min, t_max);
        base
    }

    /// Traces `ray` in an any-hit packet of neighbours from other origins (shadow rays of a
    /// pixel block: origins spread, directions towards one point or parallel, some with
    /// other intervals, a few with another direction sign, packets of 1 to PACKET rays) on
    /// every ISA; asserts every lane equals the single-ray answer.
    fn occl_packet_agrees(bvh: &Bvh, ray: &Ray, t_min: f32, t_max: f32) {
        let h = ray.origin.y.to_bits() ^ ray.dir.x.to_bits().rotate_left(9) ^ ray.dir.z.to_bits().rotate_left(17);
        let len = 1 + (h as usize % PACKET);
        let lane = (h as usize / PACKET) % len;
        let scale = ray.dir.length();
        // Spread of the origins: a pixel block on a near surface, or a wide one.
        let spread = if h & (1 << 21) != 0 { 0.02 } else { 0.5 };
        let target = ray.origin + ray.dir * 3.0;
        let mut rays = [*ray; PACKET];
        let (mut lo, mut hi) = ([t_min; PACKET], [t_max; PACKET]);
        for i in (0..len).filter(|&i| i != lane) {
            let j = (i as f32 - 7.5) * spread / 8.0;
            let o = ray.origin + Vec3::new(j, 0.7 * j, -0.4 * j) * scale;
            // Towards one point (a point light) or parallel (a directional light), or (AO) from
            // the one origin in directions spread over the hemisphere around the ray's, of
            // every sign combination there.
            let d = if h & (1 << 22) != 0 { target - o } else { ray.dir };
            if h & (1 << 23) != 0 {
                let k = (i as f32 + 0.5) * 0.39;
                let d = ray.dir + Vec3::new(k.cos(), (2.3 * k).sin(), (1.7 * k).cos()) * (0.9 * scale);
                rays[i] = Ray::new(ray.origin, d);
                continue;
            }
            rays[i] = Ray::new(o, if i == 11 { -d } else { d });
            if i % 5 == 0 {
                hi[i] = t_max * 0.5;
            }
            if i % 7 == 0 {
                lo[i] = t_min + 0.1;
            }
        }
        for isa in Isa::available() {
            let packet = RayPacket::from_rays(&rays[..len], &lo[..len], &hi[..len]);
            // All lanes, and every other lane (the `active` mask).
            for active in [Mask::MAX, 0x5555_5555_5555_5555] {
                set_up_agrees(bvh, isa, &packet, active);
                for coherent in [false, true] {
                    let out = bvh.occluded_packet_isa(isa, &packet, active, coherent);
                    for i in 0..len {
                        let want = active >> i & 1 != 0 && bvh.occluded_isa(Isa::Baseline, &rays[i], lo[i], hi[i]);
                        assert_eq!(
                            out >> i & 1 != 0,
                            want,
                            "{isa:?} any-hit packet (coherent: {coherent}) lane {i}/{len}: {:?}",
                            rays[i]
                        );
                    }
                    assert_eq!(out.checked_shr(len as u32).unwrap_or(0), 0, "{isa:?}: lanes past the packet");
                }
            }
        }
    }

    /// The lane set-up of a packet ([`Bvh::set_up_packet`]) leaves it in exactly the state
    /// the scalar constructors do ray by ray: the same rays, sign groups, guard and bound, and
    /// every ray's constants and slab-test lanes with the same bits.
    fn set_up_agrees(bvh: &Bvh, isa: Isa, rays: &RayPacket, active: Mask) {
        let enter = bvh.cull_packet(isa, rays) & active;
        let (mut a, mut b) = (Packet::empty(), Packet::empty());
        let got = bvh.set_up_packet(isa, rays, enter, &mut a);
        let want = bvh.set_up_packet_scalar(rays, enter, &mut b);
        assert_eq!((got, a.valid), (want, b.valid), "{isa:?}: set-up of {rays:?}");
        if a.valid == 0 {
            return;
        }
        assert_eq!(format!("{:?}", a.ia), format!("{:?}", b.ia), "{isa:?}: bundle");
        assert_eq!(a.space.by_axes, b.space.by_axes, "{isa:?}: rays by the triangle test's axes");
        assert_eq!((a.t_min_lo.to_bits(), a.t_max_hi.to_bits()), (b.t_min_lo.to_bits(), b.t_max_hi.to_bits()));
        let mut m = a.valid;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            let lane = |l: &RayLanes| {
                let v = [l.org_near, l.org_far, l.inv].map(|x| [x[0][i], x[1][i], x[2][i]].map(f32::to_bits));
                (v, l.t_min[i].to_bits(), l.t_max[i].to_bits())
            };
            assert_eq!(lane(&a.lanes), lane(&b.lanes), "{isa:?}: lanes of ray {i}");
            let space = |s: &SpaceLanes| [s.org, s.shear].map(|x| [x[0][i], x[1][i], x[2][i]].map(f32::to_bits));
            assert_eq!(space(&a.space), space(&b.space), "{isa:?}: sheared-space lanes of ray {i}");
            // The ray read back from its lanes is what the scalar constructors give it.
            let (o, d) = (Vec3A::from(rays.origin(i)), Vec3A::from(rays.dir(i)));
            let inv = Vec3A::ONE / d;
            let rs = RaySpace::with_inv(o, d, inv).expect("a valid lane has a ray space");
            let tr = TravRay::with_inv(o, d, inv, bvh.pad(o));
            let want = format!("{rs:?} {tr:?}");
            assert_eq!(format!("{:?} {:?}", a.space.ray(i), a.lanes.trav(i)), want, "{isa:?}: ray {i}");
            assert_eq!(format!("{:?} {:?}", b.space.ray(i), b.lanes.trav(i)), want, "scalar set-up: ray {i}");
        }
        // The per-ray node test of the packet's rays one an instruction is each ray's own
        // `test8` (`children` takes it only with a bundle, so with one octant and no guard).
        #[cfg(target_arch = "x86_64")]
        if let Some(ia) = a.ia.as_ref().filter(|_| isa == Isa::Avx2 && Isa::Avx2.detected()) {
            for (ni, node) in bvh.nodes.iter().enumerate().take(16) {
                // SAFETY: AVX2 is detected (above).
                let got = unsafe { a.lanes.test_rays_avx2(node, ia.near, a.valid) };
                let mut want = [0 as Mask; WIDTH];
                let mut m = a.valid;
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let (hit, _) = a.lanes.trav(i).test8::<false>(node, a.lanes.t_min[i], a.lanes.t_max[i]);
                    for (k, w) in want.iter_mut().enumerate() {
                        *w |= Mask::from((hit >> k) & 1) << i;
                    }
                }
                let live = want.iter().enumerate().fold(0, |l, (k, w)| l | u32::from(*w != 0) << k);
                assert_eq!(got, (want, live), "{isa:?}: rays one an instruction against node {ni}");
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
            let got = isect(bvh, &ray, t_min, t_max);
            let want = brute(tris, &ray, t_min, t_max);
            assert_eq!(got.is_some(), want.is_some(), "ray {k} {ray:?} [{t_min}, {t_max}]: bvh {got:?} brute {want:?}");
            assert_eq!(occl(bvh, &ray, t_min, t_max), want.is_some(), "occluded, ray {k} {ray:?}");
            if let (Some(g), Some(w)) = (got, want) {
                hits += 1;
                assert!(!g.t.is_nan() && !g.u.is_nan() && !g.v.is_nan());
                assert!(g.t > t_min && g.t < t_max);
                // Same triangle test on both sides, and exact ties go to the lower input
                // index on both (the brute force keeps the first of equal hits): the very
                // same hit, bit for bit.
                assert_eq!(hit_bits(got), hit_bits(want), "ray {k} {ray:?}: bvh {g:?} brute {w:?}");
            }
        }
        hits
    }

    #[test]
    fn presplit_long_slivers_among_small_triangles_match_brute_force() {
        // Long diagonal slivers across a cloud of small triangles: they are pre-split, and
        // every ray must still find exactly the brute-force closest hit and occlusion.
        let mut rng = Rng(77);
        let mut tris = Vec::new();
        for _ in 0..3000 {
            let c = rng.vec(-10.0, 10.0);
            tris.push([c + rng.vec(-0.3, 0.3), c + rng.vec(-0.3, 0.3), c + rng.vec(-0.3, 0.3)]);
        }
        for _ in 0..60 {
            let (a, b) = (rng.vec(-10.0, 10.0), rng.vec(-10.0, 10.0));
            tris.push([a, b, b + rng.vec(-0.5, 0.5)]);
        }
        let bvh = Bvh::build(&tris);
        bvh.validate().unwrap();
        assert!(refs_stored(&bvh) > bvh.triangle_count() + 100, "the slivers were not pre-split");
        assert!(assert_matches_brute(&bvh, &tris, &mut rng, 30_000) > 3000);
    }

    /// Two clusters of small triangles far apart and long triangles across both: the object
    /// split's sides overlap over the whole node, a plane between the clusters with the long
    /// triangles cut in two costs far less.
    fn clusters_and_bridges(rng: &mut Rng) -> Vec<[Vec3; 3]> {
        let mut tris = Vec::new();
        for k in 0..600 {
            let x = if k % 2 == 0 { -9.5 } else { 9.5 };
            let c = Vec3::new(x, 0.0, 0.0) + rng.vec(-0.5, 0.5);
            tris.push([c + rng.vec(-0.1, 0.1), c + rng.vec(-0.1, 0.1), c + rng.vec(-0.1, 0.1)]);
        }
        for _ in 0..40 {
            let (y, z) = (rng.range(-0.5, 0.5), rng.range(-0.5, 0.5));
            let (a, b) = (Vec3::new(-10.0, y, z), Vec3::new(10.0, y + rng.range(-0.5, 0.5), z));
            tris.push([a, b, b + rng.vec(-0.2, 0.2)]);
        }
        tris
    }

    #[test]
    fn a_spatial_split_cuts_the_crossing_triangles_into_covering_pieces_within_the_room() {
        let mut rng = Rng(4242);
        let tris = clusters_and_bridges(&mut rng);
        let n = tris.len();
        let mut refs: Vec<PrimRef> = tris.iter().enumerate().map(|(i, t)| PrimRef::new(&verts(t), i as u32)).collect();
        let (bounds, _) = scan(&refs);
        let free = 50;
        refs.resize(n + free, refs[0]);
        let area_scale = 1.0 / (bounds.max - bounds.min).max_element();
        let ctx = Ctx { area_scale, tris: &tris, spatial_area: SPATIAL_OVERLAP * bounds.half_area(area_scale) };
        // The cheapest plane lies between the clusters, on x, and only planes whose extra
        // references fit the room are taken: none with 30 free slots (all 40 long ones cross).
        assert!(spatial_sweep(&refs[..n], &bounds, 30, &ctx).is_none());
        let (_, axis, pos) = spatial_sweep(&refs[..n], &bounds, free, &ctx).expect("a plane");
        assert!(axis == 0 && pos > -9.0 && pos < 9.0, "{axis} {pos}");
        let sp = spatial_split(&mut refs, n, axis, pos, &ctx).expect("a split");
        // The 40 long triangles cut in two, the right side inside the node's slice.
        assert_eq!(sp.mid + sp.nr, n + 40, "mid {} nr {}", sp.mid, sp.nr);
        assert!(sp.rstart >= sp.mid && sp.rstart + sp.nr <= refs.len());
        let sides = [&refs[..sp.mid], &refs[sp.rstart..sp.rstart + sp.nr]];
        // The clusters end up on opposite sides.
        let side_of = |i: u32| sides.iter().position(|s| s.iter().any(|r| r.idx() == i)).unwrap();
        assert_ne!(side_of(0), side_of(1));
        // Each side's box is its references' box; every reference's box lies in its triangle's;
        // the pieces of each triangle cover it (a lattice of points on it).
        for (k, side) in sides.iter().enumerate() {
            let (b, _) = scan(side);
            assert_eq!((b.min, b.max), (sp.bounds[k].min, sp.bounds[k].max));
        }
        let all: Vec<&PrimRef> = sides.iter().flat_map(|s| s.iter()).collect();
        for (i, t) in tris.iter().enumerate() {
            let mine: Vec<&&PrimRef> = all.iter().filter(|r| r.idx() == i as u32).collect();
            assert!(!mine.is_empty(), "triangle {i} lost");
            let (tlo, thi) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
            for r in &mine {
                assert!(r.lo().cmpge(tlo.into()).all() && r.hi().cmple(thi.into()).all(), "triangle {i}");
            }
            for a in 0..=8u32 {
                for b in 0..=8 - a {
                    let (wa, wb) = (a as f32 / 8.0, b as f32 / 8.0);
                    let p = Vec3A::from(t[0] * wa + t[1] * wb + t[2] * (1.0 - wa - wb));
                    // f32 barycentric points round within a few ulps of the triangle.
                    let eps = Vec3A::splat(1e-5);
                    assert!(
                        mine.iter().any(|r| (p + eps).cmpge(r.lo()).all() && (p - eps).cmple(r.hi()).all()),
                        "triangle {i}: {p:?} in none of its pieces"
                    );
                }
            }
        }
    }

    #[test]
    fn spatially_split_trees_validate_and_match_brute_force() {
        let mut rng = Rng(99);
        let mut tris = Vec::new();
        for _ in 0..4 {
            tris.extend(clusters_and_bridges(&mut rng).into_iter().map(|t| t.map(|p| p * rng.range(0.5, 2.0))));
        }
        let bvh = Bvh::build(&tris);
        bvh.validate().unwrap();
        // The pre-split leaves these triangles alone (their boxes fit them): extra references are
        // the spatial splits'.
        let pre: u32 = presplit::plan(
            &presplit::Grid::new(bvh.bounds.0, bvh.bounds.1),
            tris.len(),
            |i| {
                let t = &tris[i];
                (t[0].min(t[1]).min(t[2]).to_array(), t[0].max(t[1]).max(t[2]).to_array())
            },
            |i| verts(&tris[i]),
        )
        .iter()
        .sum();
        assert_eq!(pre, 0);
        assert!(refs_stored(&bvh) > bvh.triangle_count() + 40, "no spatial splits");
        assert!(assert_matches_brute(&bvh, &tris, &mut rng, 30_000) > 3000);
    }

    #[test]
    fn bins3_matches_the_scalar_bin_of_nan_infinities_negatives_and_edges() {
        let special = [f32::NAN, -f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0, 0.0, -1e-30, 1e-45];
        let edges = [14.999999, 15.0, 15.000001, 16.0, 1e30, 0.999_999_9, 1.0, 7.5];
        let mut rng = Rng(7);
        let mut vals: Vec<f32> = special.iter().chain(&edges).copied().collect();
        vals.extend((0..2000).map(|_| (rng.next_u64() as u32 >> 8) as f32 / (1 << 24) as f32 * 40.0 - 10.0));
        for (i, &x) in vals.iter().enumerate() {
            let (y, z) = (vals[(i * 7 + 3) % vals.len()], vals[(i * 13 + 5) % vals.len()]);
            assert_eq!(bins3(Vec3A::new(x, y, z)), [bin_of(x), bin_of(y), bin_of(z)], "{x} {y} {z}");
        }
    }

    #[test]
    fn empty_input_builds_validates_and_never_hits() {
        let bvh = Bvh::build(&[]);
        bvh.validate().unwrap();
        assert_eq!((bvh.triangle_count(), bvh.node_count(), bvh.sah_cost()), (0, 0, 0.0));
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        assert!(isect(&bvh, &ray, 0.0, f32::INFINITY).is_none());
        assert!(!occl(&bvh, &ray, 0.0, f32::INFINITY));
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
            assert!(isect(&bvh, &ray, f32::NEG_INFINITY, f32::INFINITY).is_none());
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
                let got = isect(&bvh, &ray, t_min, t_max);
                let want = brute(&tris, &ray, t_min, t_max);
                assert_eq!(got.map(|h| h.t), want.map(|h| h.t), "2^{e} ray {k} {ray:?}");
                assert_eq!(occl(&bvh, &ray, t_min, t_max), want.is_some());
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
        let mut node = Node8::EMPTY;
        node.set_child(0, [1.0, -1.0, 2.0], [3.0, 1.0, 4.0], 0, 1);
        for dx in [0.0, -0.0] {
            for ox in [1.0, 3.0, 2.0] {
                let tr = TravRay::with_pad([ox, 0.0, 0.0], [dx, 0.0, 1.0], 0.0);
                assert!(tr.needs_nan_guard);
                let (mask, tn) = test8_every_isa(&tr, &node, 0.0, f32::INFINITY);
                assert_eq!((mask, tn[0]), (1, 2.0), "ox {ox} dx {dx}");
            }
            // Outside by one ulp: a parallel ray misses.
            let tr = TravRay::with_pad([1.0 - f32::EPSILON, 0.0, 0.0], [dx, 0.0, 1.0], 0.0);
            assert_eq!(test8_every_isa(&tr, &node, 0.0, f32::INFINITY).0, 0);
        }
    }

    /// The slab test on every instruction set the CPU has; asserts they agree bit for bit.
    fn test8_every_isa(tr: &TravRay, node: &Node8, t_min: f32, t_max: f32) -> (u32, [f32; WIDTH]) {
        let base = tr.test8::<true>(node, t_min, t_max);
        if !tr.needs_nan_guard {
            assert_eq!(base.0, tr.test8::<false>(node, t_min, t_max).0);
        }
        #[cfg(target_arch = "x86_64")]
        if Isa::available().contains(&Isa::Avx2) {
            // SAFETY: AVX2 was detected.
            let avx = unsafe { tr.test8_avx2::<true>(node, t_min, t_max) };
            assert_eq!(base.0, avx.0);
            assert_eq!(base.1.map(f32::to_bits), avx.1.map(f32::to_bits));
        }
        base
    }

    #[test]
    fn isa_names_round_trip_and_the_best_is_available() {
        for isa in [Isa::Baseline, Isa::Avx2, Isa::Avx512] {
            assert_eq!(Isa::parse(isa.name()), Some(isa));
            assert_eq!(Isa::parse(&isa.name().to_uppercase()), Some(isa));
        }
        assert_eq!(Isa::parse("neon"), None);
        let have = Isa::available();
        assert_eq!(have[0], Isa::Baseline);
        assert!(have.iter().all(|i| i.detected()));
        assert!(have.contains(&Isa::best()), "{:?} not in {have:?}", Isa::best());
        // Wider sets need the narrower ones: AVX-512 code calls the AVX2 kernels.
        assert!(!have.contains(&Isa::Avx512) || have.contains(&Isa::Avx2));
        eprintln!("ISAs on this CPU: {have:?}; best {:?}", Isa::best());
    }

    #[test]
    fn slab_test_is_bit_identical_across_isas_on_random_boxes_and_rays() {
        // Random boxes (some empty slots, some flat), random rays with zero, negative-zero
        // and denormal direction components: mask and entry distances agree on every ISA.
        let mut rng = Rng(0x51AB);
        for _ in 0..20_000 {
            let mut node = Node8::EMPTY;
            for k in 0..rng.below(WIDTH + 1) {
                let a = rng.vec(-4.0, 4.0);
                let mut b = a + rng.vec(0.0, 3.0);
                if rng.below(4) == 0 {
                    b.y = a.y; // flat box
                }
                node.set_child(k, a.to_array(), b.to_array(), 0, 1);
            }
            let o = rng.vec(-6.0, 6.0).to_array();
            let mut d = rng.vec(-1.0, 1.0).to_array();
            match rng.below(5) {
                0 => d[rng.below(3)] = 0.0,
                1 => d[rng.below(3)] = -0.0,
                2 => d[rng.below(3)] = 1e-40,
                _ => {}
            }
            let tr = TravRay::with_pad(o, d, rng.range(0.0, 1e-5));
            test8_every_isa(&tr, &node, rng.range(-1.0, 1.0), if rng.below(2) == 0 { f32::INFINITY } else { 5.0 });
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
            assert!(isect(&bvh, &ray, t0, t1).is_none());
            assert!(!occl(&bvh, &ray, t0, t1));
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
    fn no_wide_node_is_just_two_small_leaves_under_a_full_one() {
        // The collapse stores such a kid as one leaf (`Collapse::node`); a full node's
        // interior child never holds only two leaves of at most MAX_LEAF triangles together.
        for tris in [uv_sphere(100, 200), icosphere(5).0] {
            let bvh = Bvh::build(&tris);
            bvh.validate().unwrap();
            let used = |n: &Node8| (0..WIDTH).filter(|&k| n.b[0][0][k] != f32::INFINITY).count();
            let (mut checked, mut stack) = (0, vec![0usize]);
            while let Some(i) = stack.pop() {
                let node = &bvh.nodes[i];
                for k in (0..used(node)).filter(|&k| node.count[k] == 0) {
                    let c = &bvh.nodes[node.child[k] as usize];
                    if used(node) == WIDTH && used(c) == 2 && c.count[..2].iter().all(|&n| n > 0) {
                        let sum = c.count[0] + c.count[1];
                        assert!(sum as usize > MAX_LEAF, "node {}: a two-leaf kid of {sum} triangles", node.child[k]);
                    }
                    checked += 1;
                    stack.push(node.child[k] as usize);
                }
            }
            assert!(checked > 100, "{checked} interior children");
        }
    }

    #[test]
    fn small_node_bound_only_decides_leaves_the_sweep_decides() {
        // Nodes of 2–4 references of every shape: tiny far-apart boxes (the sweep splits
        // them), large overlapping ones (leaves), and in between; the node decided with the
        // bound must be the node decided by the sweep alone, split for split.
        let mut rng = Rng(0x5eed_b00d);
        let (mut by_bound, mut splits) = (0, 0);
        for trial in 0..60_000 {
            let n = 2 + rng.below(3);
            let spread = [0.01, 0.3, 1.0, 10.0][trial % 4];
            let mut refs: Vec<PrimRef> = (0..n)
                .map(|i| {
                    let c = rng.vec(-spread, spread);
                    let h = Vec3::new(rng.range(1e-3, 1.0), rng.range(1e-3, 1.0), rng.range(0.0, 1.0)) * 0.5;
                    let (lo, hi) = (c - h, c + h);
                    PrimRef::from_box(lo.to_array(), hi.to_array(), i as u32)
                })
                .collect();
            let mut copy = refs.clone();
            let (bounds, cb) = scan(&refs);
            let ctx = Ctx {
                area_scale: 1.0 / (bounds.max - bounds.min).max_element(),
                tris: &[],
                spatial_area: f32::INFINITY,
            };
            let node = Span { n, base: 0, bounds, cb, depth: 0 };
            let fast = split_node_with::<true>(&mut refs, &node, &ctx);
            let slow = split_node_with::<false>(&mut copy, &node, &ctx);
            assert_eq!(fast.as_ref().map(|s| s.mid), slow.as_ref().map(|s| s.mid), "trial {trial}");
            by_bound += usize::from(small_leaf_by_bound(&copy, &bounds, ctx.area_scale));
            splits += usize::from(slow.is_some());
        }
        // Both outcomes occur, and the bound decides many nodes (or the test shows nothing).
        assert!(by_bound > 10_000 && splits > 1_000, "by bound {by_bound}, splits {splits}");
    }

    #[test]
    fn parallel_build_is_identical_to_single_thread_build() {
        let tris = uv_sphere(120, 240);
        assert!(tris.len() > 4 * PAR_MIN);
        let par = Bvh::build(&tris);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let ser = pool.install(|| Bvh::build(&tris));
        assert!(par.nodes == ser.nodes && par.blocks == ser.blocks);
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
            let h = isect(&bvh, &ray, 0.0, f32::INFINITY).unwrap_or_else(|| panic!("leak: {ray:?}"));
            assert!((h.t - 1.0).abs() < 1e-4, "{ray:?} hit at t = {}", h.t);
            assert!(occl(&bvh, &ray, 0.0, f32::INFINITY));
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
            cube_edge_rays(&bvh, n, s, e);
        }
    }

    #[test]
    fn watertight_presplit_cube_exact_edge_and_vertex_rays_never_miss() {
        // The same rays at a coarse cube (4x4 quads a face) around a dense little icosphere:
        // the cube's triangles are far larger than the median, so they are pre-split into
        // pieces across several leaves, whose boxes must still let no ray through.
        for e in [-100, 0, 100] {
            let s = 2f32.powi(e);
            let n = 4;
            let (mut tris, _) = cube_mesh(n, s);
            let cube = tris.len();
            tris.extend(icosphere(4).0.iter().map(|t| t.map(|p| p * (0.2 * s))));
            let bvh = Bvh::build(&tris);
            bvh.validate().unwrap();
            assert!(refs_stored(&bvh) > tris.len() + cube / 2, "the cube's triangles were not pre-split");
            cube_edge_rays(&bvh, n, s, e);
        }
    }

    #[test]
    fn any_hit_packets_at_exact_edges_and_vertices_agree_with_single_rays() {
        // Packets of rays from a small patch of origins above a cube's face, aimed at its exact
        // grid vertices and edge midpoints: edge functions exactly 0 (the scalar test's f64
        // fallback decides those lanes), several rays at each leaf, nodes with a few rays left,
        // and `t_max` at, just below and just beyond the hit (t = 1). Each packet's any-hit
        // answer on every ISA, in both forms, is each ray's own.
        for e in [-100, 0, 100] {
            let s = 2f32.powi(e);
            let n = 16;
            let (tris, _) = cube_mesh(n, s);
            let bvh = Bvh::build(&tris);
            let coord = |k: f32| (k * 2.0 / n as f32 - 1.0) * s;
            let mut rng = Rng(0x5eed ^ e as u64);
            for _ in 0..60 {
                let centre = Vec3::new(rng.range(-1.5, 1.5), rng.range(-1.5, 1.5), rng.range(1.5, 3.0)) * s;
                let (a0, b0) = (rng.below(n as usize - 4) as f32, rng.below(n as usize - 4) as f32);
                let len = 2 + rng.below(PACKET - 1);
                let mut rays = Vec::with_capacity(len);
                let (mut lo, mut hi) = (Vec::with_capacity(len), Vec::with_capacity(len));
                for i in 0..len {
                    let o = centre + Vec3::new(rng.range(-0.05, 0.05), rng.range(-0.05, 0.05), 0.0) * s;
                    // A vertex, an edge's midpoint (either axis) or a quad's centre (a diagonal).
                    let (da, db) = [(0.0, 0.0), (0.5, 0.0), (0.0, 0.5), (0.5, 0.5)][rng.below(4)];
                    let a = a0 + rng.below(4) as f32 + da;
                    let b = b0 + rng.below(4) as f32 + db;
                    let target = Vec3::new(coord(a), coord(b), s);
                    rays.push(Ray::new(o, target - o));
                    lo.push(0.0);
                    hi.push([f32::INFINITY, 1.0, 1.0f32.next_down(), 1.0f32.next_up()][i % 4]);
                }
                let packet = RayPacket::from_rays(&rays, &lo, &hi);
                let want: Vec<bool> =
                    (0..len).map(|i| bvh.occluded_isa(Isa::Baseline, &rays[i], lo[i], hi[i])).collect();
                assert!(want.iter().any(|&w| w) && want.iter().any(|&w| !w) || len < 8, "a packet of one outcome");
                for isa in Isa::available() {
                    for coherent in [false, true] {
                        let out = bvh.occluded_packet_isa(isa, &packet, Mask::MAX, coherent);
                        for (i, &w) in want.iter().enumerate() {
                            assert_eq!(
                                out >> i & 1 != 0,
                                w,
                                "{isa:?} (coherent: {coherent}) 2^{e} ray {i}: {:?}",
                                rays[i]
                            );
                        }
                    }
                }
            }
        }
    }

    /// References the tree holds: a pre-split triangle counts once per leaf holding it.
    fn refs_stored(bvh: &Bvh) -> usize {
        bvh.nodes.iter().flat_map(|n| n.count).map(|c| c as usize).sum()
    }

    /// The rays of `watertight_cube_exact_edge_and_vertex_rays_never_miss_at_huge_and_tiny_scales`
    /// against `cube_mesh(n, 2^e)` (and whatever lies inside it).
    fn cube_edge_rays(bvh: &Bvh, n: u32, s: f32, e: i32) {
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
            let hit = isect(bvh, &ray, 0.0, f32::INFINITY).unwrap_or_else(|| panic!("2^{e} leak: {ray:?}"));
            assert!((hit.t - t).abs() <= 1e-4 * t, "2^{e}: {ray:?} t = {} want {t}", hit.t);
            assert!(occl(bvh, &ray, 0.0, f32::INFINITY));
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
        assert!(ser.nodes == bvh.nodes && ser.blocks == bvh.blocks);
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
