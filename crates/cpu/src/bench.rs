//! `illum bench`: BVH build time and size, and ray throughput of the scene's own rays —
//! primary (one per pixel centre), shadow (one per primary hit and light that faces it) and
//! ambient-occlusion rays (16 cosine-distributed per primary hit) — each timed over whole
//! frames (median of `runs` after a warm-up), plus the full render. The BVH crate `obvhs`
//! (CWBVH, 8-wide) traces the very same rays in the same process as a baseline.

use std::time::Instant;

use glam::{Vec3, Vec3A};
use illum_core::scene::{Scene, Shape};
use rayon::prelude::*;

use crate::accel::Bvh;
use crate::render::{render, RenderOptions, BLOCK_H, BLOCK_W};
use crate::sampling::{cosine_hemisphere, Rng};
use crate::world::World;

/// A ray with its interval, as the engines cast them.
#[derive(Debug, Clone, Copy)]
pub struct BenchRay {
    pub origin: Vec3,
    pub dir: Vec3,
    pub t_max: f32,
    /// The packet the frame loop casts it in: for shadow rays one pixel block's rays towards
    /// one light, for AO rays a pixel block's rays of one direction octant (packets of up to
    /// `PACKET`); consecutive rays of a packet share it. 0 for primary rays.
    pub packet: u32,
}

#[derive(Debug, Clone, Copy)]
pub struct BenchOptions {
    /// Worker threads; 0 = all cores.
    pub threads: usize,
    /// Timed runs per measurement (the median is reported); at least 5.
    pub runs: usize,
    /// Occlusion rays per primary hit.
    pub ao_rays: u32,
    /// Also measure the obvhs baseline.
    pub baseline: bool,
    /// Also time the rays that enter the mesh's bounding box apart from those that pass it by
    /// ([`Split`]).
    pub split: bool,
    /// Build Embree's tree at `RTC_BUILD_QUALITY_HIGH` (its spatial-split builder, as illum's
    /// build splits spatially) instead of its default `MEDIUM` (plain binned SAH): feature
    /// `embree-baseline`.
    pub embree_high_quality: bool,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions { threads: 0, runs: 5, ao_rays: 16, baseline: true, split: false, embree_high_quality: false }
    }
}

/// Throughputs in millions of rays per second.
#[derive(Debug, Clone, Copy, Default)]
pub struct Throughput {
    pub build_s: f64,
    /// illum: every kind of ray in packets of up to [`crate::accel::PACKET`] rays, as the
    /// frame loop casts them.
    pub primary_mrays: f64,
    pub shadow_mrays: f64,
    pub ao_mrays: f64,
}

#[derive(Debug, Clone)]
pub struct BenchReport {
    pub triangles: usize,
    pub bvh_bytes_per_tri: f64,
    pub sah_cost: f64,
    pub illum: Throughput,
    pub obvhs: Option<Throughput>,
    /// Embree 3 on the same triangles and rays (feature `embree-baseline`).
    pub embree: Option<Throughput>,
    pub render_s: f64,
    /// illum's primary rays one at a time (`World::intersect`), for comparison with packets.
    pub primary_single_mrays: f64,
    /// illum's shadow rays one at a time (`World::occluded`), for comparison with packets.
    pub shadow_single_mrays: f64,
    /// illum's AO rays one at a time.
    pub ao_single_mrays: f64,
    pub threads: usize,
    /// illum/Embree rate ratios with the two timed frame by frame in turn ([`paired`]):
    /// steadier than `illum` over `embree`, whose figures are timed one after the other
    /// (feature `embree-baseline`).
    pub embree_paired: Option<Paired>,
    /// illum's primary rays in packets, their distances and geometric normals alone
    /// ([`World::geometry_lanes`], what Embree's query returns): without the shading records
    /// (hit point, interpolated shading normal, material) that `illum.primary_mrays` includes
    /// and Embree's figure does not.
    pub primary_hits_only_mrays: f64,
    /// The instruction set illum's rays and frame ran on ([`crate::accel::Isa::best`]).
    pub isa: crate::accel::Isa,
    pub rays: (usize, usize, usize),
    pub split: Option<Split>,
}

/// illum/Embree rate ratios of [`paired`] frames, per kind of ray.
#[derive(Debug, Clone, Copy)]
pub struct Paired {
    pub primary: f64,
    pub shadow: f64,
    pub ao: f64,
    /// illum's primary rays with their distances and geometric normals alone
    /// (`primary_hits_only_mrays`, what Embree's query returns) against Embree's primary rays.
    pub primary_hits_only: f64,
}

/// illum's frames of each kind of ray, for [`paired`] timing beside a baseline's.
pub struct Frames<'a> {
    pub primary: &'a dyn Fn() -> usize,
    pub shadow: &'a dyn Fn() -> usize,
    pub ao: &'a dyn Fn() -> usize,
    pub primary_hits_only: &'a dyn Fn() -> usize,
}

/// The frame's rays in two classes, each timed on its own: those that *enter* the bounding box
/// of the mesh triangles (they traverse the tree) and those that *pass* it by (for illum a
/// root-box test; the analytic ground quad is not in the tree). Shows where per-ray cost goes:
/// fixed cost on the many cheap rays, or traversal on the few expensive ones. Primary rays
/// are timed one at a time here (not in packets); Embree sees the same subsets, with the
/// ground as triangles.
#[derive(Debug, Clone)]
pub struct Split {
    /// Rays that enter the box: primary, shadow, AO.
    pub enter: (usize, usize, usize),
    pub pass: (usize, usize, usize),
    pub illum_enter: Throughput,
    pub illum_pass: Throughput,
    pub embree_enter: Option<Throughput>,
    pub embree_pass: Option<Throughput>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Median seconds of `runs` timed calls after one warm-up.
pub(crate) fn time(runs: usize, mut f: impl FnMut() -> usize) -> f64 {
    std::hint::black_box(f());
    median(
        (0..runs)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(f());
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

/// `a` and `b` timed in turn, `runs` rounds, in an order drawn afresh each round (a fixed-seed
/// generator); each timed call comes right after an untimed one of its own, so that it finds
/// the caches as a run of its own calls leaves them (as the separate figures find them), not
/// as the other side left them. Returns the median seconds of each, and the median over the
/// rounds of `b`'s time over `a`'s in that round — `a`'s rate over `b`'s. On a machine whose
/// speed drifts (a shared VM), the two sides of a round see the same phase, so that ratio is
/// steadier than the ratio of two medians taken one after the other.
pub fn paired(runs: usize, mut a: impl FnMut() -> usize, mut b: impl FnMut() -> usize) -> (f64, f64, f64) {
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let (mut ta, mut tb, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..runs {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let a_first = seed >> 63 == 0;
        let one = |f: &mut dyn FnMut() -> usize| {
            std::hint::black_box(f());
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64()
        };
        let (x, y) = if a_first {
            let x = one(&mut a);
            (x, one(&mut b))
        } else {
            let y = one(&mut b);
            (one(&mut a), y)
        };
        ta.push(x);
        tb.push(y);
        ratio.push(y / x);
    }
    (median(ta), median(tb), median(ratio))
}

/// The rays of one frame: primary, and the shadow and AO rays spawned at primary hits.
pub fn frame_rays(scene: &Scene, world: &World, ao_rays: u32) -> (Vec<BenchRay>, Vec<BenchRay>, Vec<BenchRay>) {
    let (w, h) = (scene.render.width, scene.render.height);
    let frame = scene.camera.frame(w, h);
    // In pixel blocks (BLOCK_W×BLOCK_H), the order (and the packets) in which the frame loop
    // casts them.
    let mut primary = Vec::with_capacity((w * h) as usize);
    for by in (0..h).step_by(BLOCK_H as usize) {
        for bx in (0..w).step_by(BLOCK_W as usize) {
            for y in by..(by + BLOCK_H).min(h) {
                for x in bx..(bx + BLOCK_W).min(w) {
                    primary.push(BenchRay {
                        origin: frame.origin,
                        dir: frame.direction(x as f32 + 0.5, y as f32 + 0.5),
                        t_max: f32::INFINITY,
                        packet: 0,
                    });
                }
            }
        }
    }
    let ao_dist = if scene.ambient.occlusion_distance.is_finite() { scene.ambient.occlusion_distance } else { 1.0 };
    let (mut shadow, mut ao) = (Vec::new(), Vec::new());
    let mut packet = 0u32;
    for (b, block) in primary.chunks(crate::accel::PACKET).enumerate() {
        let hits: Vec<_> = block
            .iter()
            .map(|r| {
                let hit = world.intersect(r.origin, r.dir, 0.0, f32::INFINITY)?;
                let front = hit.ng.dot(-r.dir) > 0.0;
                Some(if front { (hit, hit.ng, hit.ns) } else { (hit, -hit.ng, -hit.ns) })
            })
            .collect();
        // Light by light over the block, as `Tracer::direct` casts them.
        for light in &scene.lights {
            packet += 1;
            for (hit, ng, n) in hits.iter().flatten() {
                let Some(ls) = light.sample(hit.p) else { continue };
                if n.dot(ls.l) <= 0.0 {
                    continue;
                }
                let o = world.offset(hit.p, *ng, ls.l);
                let t_max = if ls.distance.is_finite() {
                    (hit.p + ls.l * ls.distance - o).length() * (1.0 - 1e-6)
                } else {
                    f32::INFINITY
                };
                shadow.push(BenchRay { origin: o, dir: ls.l, t_max, packet });
            }
        }
        // AO rays as `Tracer::occlusion_block` casts them: the block's rays of one direction
        // octant together, in packets of up to PACKET.
        let mut octants: [Vec<BenchRay>; 8] = Default::default();
        for (j, h) in hits.iter().enumerate() {
            let Some((hit, ng, n)) = h else { continue };
            let mut rng = Rng::new(scene.render.seed, (b * crate::accel::PACKET + j) as u64, 0);
            for _ in 0..ao_rays {
                let d = cosine_hemisphere(*n, rng.next_2d());
                let oct =
                    d.to_array().iter().enumerate().fold(0, |o, (a, c)| o | usize::from(c.is_sign_negative()) << a);
                octants[oct].push(BenchRay { origin: world.offset(hit.p, *ng, d), dir: d, t_max: ao_dist, packet: 0 });
            }
        }
        for rays in octants {
            for c in rays.chunks(crate::accel::PACKET) {
                packet += 1;
                ao.extend(c.iter().map(|r| BenchRay { packet, ..*r }));
            }
        }
    }
    (primary, shadow, ao)
}

/// The hits of `rays` cast in packets of [`crate::accel::PACKET`] from their first ray's
/// origin with [`World::intersect_lanes`] (`records`: the renderer's query) or
/// [`World::geometry_lanes`] (distances and geometric normals, as Embree's query returns
/// them), compiled as the trace engine compiles its call (inside its AVX2 block shading where
/// the CPU has AVX2), so that the figure is the renderer's own.
fn primary_packets(world: &World, rays: &[BenchRay], records: bool) -> usize {
    #[inline(always)]
    fn cast(world: &World, rays: &[BenchRay], records: bool) -> usize {
        let mut hits = 0;
        let mut out = crate::world::HitLanes::default();
        let mut dirs = [Vec3::ZERO; crate::accel::PACKET];
        // One packet for all, as the trace engine keeps one per thread.
        let mut packet = crate::accel::RayPacket::default();
        for p in rays.chunks(crate::accel::PACKET) {
            for (d, r) in dirs.iter_mut().zip(p) {
                *d = r.dir;
            }
            let (o, d) = (p[0].origin, &dirs[..p.len()]);
            if records {
                world.intersect_lanes(o, d, 0.0, f32::INFINITY, &mut out, &mut packet);
            } else {
                world.geometry_lanes(o, d, 0.0, f32::INFINITY, &mut out, &mut packet);
            }
            hits += out.hit.count_ones() as usize;
        }
        hits
    }
    #[cfg(target_arch = "x86_64")]
    {
        /// # Safety
        /// The CPU must support AVX2.
        #[target_feature(enable = "avx2")]
        unsafe fn avx2(world: &World, rays: &[BenchRay], records: bool) -> usize {
            cast(world, rays, records)
        }
        /// # Safety
        /// The CPU must support AVX2 and AVX-512 F, VL, BW and DQ.
        #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
        unsafe fn avx512(world: &World, rays: &[BenchRay], records: bool) -> usize {
            cast(world, rays, records)
        }
        match crate::accel::Isa::best() {
            // SAFETY: `Isa::best` names only what the CPU has.
            crate::accel::Isa::Avx512 => return unsafe { avx512(world, rays, records) },
            crate::accel::Isa::Avx2 => return unsafe { avx2(world, rays, records) },
            crate::accel::Isa::Baseline => {}
        }
    }
    cast(world, rays, records)
}

/// The occluded rays of `rays` cast in their packets (runs of one `packet` id, at most
/// [`crate::accel::PACKET`] rays) with [`World::occluded_lanes`] (`coherent`: shadow rays,
/// [`World::occluded_lanes_coherent`], as the trace engine casts them), compiled as the trace
/// engine compiles its shadow and occlusion rays (inside its AVX2 block shading where the CPU
/// has AVX2).
fn occluded_packets(world: &World, rays: &[BenchRay], coherent: bool) -> usize {
    #[inline(always)]
    fn cast(world: &World, rays: &[BenchRay], coherent: bool) -> usize {
        let mut hits = 0;
        // One packet for all, as the trace engine keeps one per thread (its lanes past a
        // packet's length hold earlier rays: never read).
        let mut packet = crate::accel::RayPacket::default();
        for run in rays.chunk_by(|a, b| a.packet == b.packet) {
            for p in run.chunks(crate::accel::PACKET) {
                for (i, r) in p.iter().enumerate() {
                    packet.set(i, r.origin, r.dir, 0.0, r.t_max);
                }
                packet.len = p.len();
                let all = crate::accel::Mask::MAX >> (crate::accel::PACKET - p.len());
                let hit = if coherent {
                    world.occluded_lanes_coherent(&packet, all)
                } else {
                    world.occluded_lanes(&packet, all)
                };
                hits += hit.count_ones() as usize;
            }
        }
        hits
    }
    #[cfg(target_arch = "x86_64")]
    {
        /// # Safety
        /// The CPU must support AVX2.
        #[target_feature(enable = "avx2")]
        unsafe fn avx2(world: &World, rays: &[BenchRay], coherent: bool) -> usize {
            cast(world, rays, coherent)
        }
        /// # Safety
        /// The CPU must support AVX2 and AVX-512 F, VL, BW and DQ.
        #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
        unsafe fn avx512(world: &World, rays: &[BenchRay], coherent: bool) -> usize {
            cast(world, rays, coherent)
        }
        match crate::accel::Isa::best() {
            // SAFETY: `Isa::best` names only what the CPU has.
            crate::accel::Isa::Avx512 => return unsafe { avx512(world, rays, coherent) },
            crate::accel::Isa::Avx2 => return unsafe { avx2(world, rays, coherent) },
            crate::accel::Isa::Baseline => {}
        }
    }
    cast(world, rays, coherent)
}

/// The scene's finite surfaces as triangles (quads split in two), for the triangle-only baseline.
fn scene_triangles(scene: &Scene) -> Vec<[Vec3; 3]> {
    let mut tris = Vec::new();
    for o in &scene.objects {
        match &o.shape {
            Shape::Mesh(m) => tris.extend((0..m.triangles.len()).map(|i| m.triangle(i))),
            Shape::Quad { corner, edge1, edge2 } => {
                let (a, b, c, d) = (*corner, *corner + *edge1, *corner + *edge1 + *edge2, *corner + *edge2);
                tris.push([a, b, c]);
                tris.push([a, c, d]);
            }
            _ => {}
        }
    }
    tris
}

/// Millions of rays per second; NaN for no rays.
pub(crate) fn mrays(n: usize, s: f64) -> f64 {
    if n == 0 {
        return f64::NAN;
    }
    n as f64 / s / 1e6
}

/// The box of the triangles' vertices.
fn mesh_box(tris: &[[Vec3; 3]]) -> (Vec3, Vec3) {
    tris.iter().flatten().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v)))
}

/// Whether the ray's segment meets the box `(lo, hi)` grown by a relative 1e-5 (a
/// classification for [`Split`], not the traversal's exact test).
fn enters(lo: Vec3, hi: Vec3, r: &BenchRay) -> bool {
    let pad = Vec3::splat(1e-5 * (hi - lo).max_element().max(lo.abs().max(hi.abs()).max_element()));
    let (lo, hi) = (lo - pad, hi + pad);
    let inv = r.dir.recip();
    let (t0, t1) = ((lo - r.origin) * inv, (hi - r.origin) * inv);
    // NaN (0·∞: parallel, on a plane) counts as inside: max/min ignore it.
    let tn = t0.min(t1).max_element().max(0.0);
    let tf = t0.max(t1).min_element().min(r.t_max);
    tn <= tf
}

/// Runs the benchmark on `scene`.
pub fn run(scene: &Scene, opts: &BenchOptions) -> Result<BenchReport, String> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(opts.threads).build().map_err(|e| e.to_string())?;
    let threads = pool.current_num_threads();
    let runs = opts.runs.max(5);
    pool.install(|| {
        let world = World::new(scene);
        let mesh_tris: Vec<[Vec3; 3]> = scene.mesh_triangles();
        let build_s = time(runs, || Bvh::build(&mesh_tris).node_count());
        let bvh = &world.bvh;
        let n_tri = mesh_tris.len().max(1);
        let (primary, shadow, ao) = frame_rays(scene, &world, opts.ao_rays);
        const CHUNK: usize = 1024; // rays per rayon task: coarse enough to amortise scheduling
        let closest = |rays: &[BenchRay]| {
            rays.par_chunks(CHUNK)
                .map(|c| c.iter().filter(|r| world.intersect(r.origin, r.dir, 0.0, r.t_max).is_some()).count())
                .sum::<usize>()
        };
        let any = |rays: &[BenchRay]| {
            rays.par_chunks(CHUNK)
                .map(|c| c.iter().filter(|r| world.occluded(r.origin, r.dir, 0.0, r.t_max)).count())
                .sum::<usize>()
        };
        // Runs of PACKET rays from one origin (every primary ray starts at the camera).
        let closest_packets =
            |rays: &[BenchRay]| rays.par_chunks(CHUNK).map(|c| primary_packets(&world, c, true)).sum::<usize>();
        let geometry_packets =
            |rays: &[BenchRay]| rays.par_chunks(CHUNK).map(|c| primary_packets(&world, c, false)).sum::<usize>();
        // Shadow and AO rays in their packets (runs of one `packet` id, at most PACKET rays),
        // as the frame casts them; chunks for the threads start at packet boundaries.
        let chunks = |rays: &[BenchRay]| -> Vec<std::ops::Range<usize>> {
            let mut v = Vec::new();
            let mut start = 0;
            for i in 1..=rays.len() {
                if i == rays.len() || (i - start >= CHUNK && rays[i].packet != rays[i - 1].packet) {
                    v.push(start..i);
                    start = i;
                }
            }
            v
        };
        let (shadow_chunks, ao_chunks) = (chunks(&shadow), chunks(&ao));
        let any_packets = |rays: &[BenchRay], chunks: &[std::ops::Range<usize>], coherent: bool| {
            chunks.par_iter().map(|c| occluded_packets(&world, &rays[c.clone()], coherent)).sum::<usize>()
        };
        let primary_single_mrays = mrays(primary.len(), time(runs, || closest(&primary)));
        let primary_hits_only_mrays = mrays(primary.len(), time(runs, || geometry_packets(&primary)));
        let shadow_single_mrays = mrays(shadow.len(), time(runs, || any(&shadow)));
        let ao_single_mrays = mrays(ao.len(), time(runs, || any(&ao)));
        let illum = Throughput {
            build_s,
            primary_mrays: mrays(primary.len(), time(runs, || closest_packets(&primary))),
            shadow_mrays: mrays(shadow.len(), time(runs, || any_packets(&shadow, &shadow_chunks, true))),
            ao_mrays: mrays(ao.len(), time(runs, || any_packets(&ao, &ao_chunks, false))),
        };
        // The frame before the baselines run: Embree's worker threads outlive its calls and keep
        // spinning for a while, which cost the frame up to 20 % when it came after them.
        let render_s = median(
            (0..runs)
                .map(|_| {
                    render(scene, &world, &RenderOptions { threads, ..Default::default() })
                        .map(|o| o.seconds)
                        .unwrap_or(f64::NAN)
                })
                .collect(),
        );

        let split = opts.split.then(|| {
            let (lo, hi) = mesh_box(&mesh_tris);
            let part = |v: &[BenchRay]| -> (Vec<BenchRay>, Vec<BenchRay>) { v.iter().partition(|r| enters(lo, hi, r)) };
            let ((p_in, p_out), (s_in, s_out), (a_in, a_out)) = (part(&primary), part(&shadow), part(&ao));
            let illum = |p: &[BenchRay], s: &[BenchRay], a: &[BenchRay]| Throughput {
                build_s: f64::NAN,
                primary_mrays: mrays(p.len(), time(runs, || closest(p))),
                shadow_mrays: mrays(s.len(), time(runs, || any(s))),
                ao_mrays: mrays(a.len(), time(runs, || any(a))),
            };
            #[cfg(feature = "embree-baseline")]
            let embree = |p: &[BenchRay], s: &[BenchRay], a: &[BenchRay]| {
                opts.baseline.then(|| {
                    crate::bench_embree::measure(
                        &scene_triangles(scene),
                        p,
                        s,
                        a,
                        runs,
                        threads,
                        opts.embree_high_quality,
                        None,
                    )
                    .0
                })
            };
            #[cfg(not(feature = "embree-baseline"))]
            let embree = |_: &[BenchRay], _: &[BenchRay], _: &[BenchRay]| None;
            Split {
                enter: (p_in.len(), s_in.len(), a_in.len()),
                pass: (p_out.len(), s_out.len(), a_out.len()),
                illum_enter: illum(&p_in, &s_in, &a_in),
                illum_pass: illum(&p_out, &s_out, &a_out),
                embree_enter: embree(&p_in, &s_in, &a_in),
                embree_pass: embree(&p_out, &s_out, &a_out),
            }
        });

        let obvhs = opts.baseline.then(|| {
            use obvhs::cwbvh::builder::build_cwbvh_from_tris;
            use obvhs::ray::{Ray, RayHit};
            use obvhs::triangle::Triangle;
            let tris: Vec<Triangle> = scene_triangles(scene)
                .into_iter()
                .map(|t| Triangle { v0: t[0].into(), v1: t[1].into(), v2: t[2].into() })
                .collect();
            let params = obvhs::BvhBuildParams::medium_build();
            let mesh_only: Vec<Triangle> =
                mesh_tris.iter().map(|t| Triangle { v0: t[0].into(), v1: t[1].into(), v2: t[2].into() }).collect();
            let build_s = time(runs, || build_cwbvh_from_tris(&mesh_only, params, &mut Default::default()).nodes.len());
            let cw = build_cwbvh_from_tris(&tris, params, &mut Default::default());
            // Triangles in BVH order, as the obvhs examples do, so the callback indexes directly.
            let ordered: Vec<Triangle> = cw.primitive_indices.iter().map(|&i| tris[i as usize]).collect();
            let to_ray = |r: &BenchRay| Ray::new(Vec3A::from(r.origin), Vec3A::from(r.dir), 0.0, r.t_max.min(f32::MAX));
            let closest = |rays: &[BenchRay]| {
                rays.par_chunks(CHUNK)
                    .map(|c| {
                        c.iter()
                            .filter(|r| {
                                let mut hit = RayHit::none();
                                cw.ray_traverse(to_ray(r), &mut hit, |ray, id| ordered[id].intersect(ray))
                            })
                            .count()
                    })
                    .sum::<usize>()
            };
            let any = |rays: &[BenchRay]| {
                rays.par_chunks(CHUNK)
                    .map(|c| {
                        c.iter()
                            .filter(|r| !cw.ray_traverse_miss(to_ray(r), |ray, id| ordered[id].intersect(ray)))
                            .count()
                    })
                    .sum::<usize>()
            };
            Throughput {
                build_s,
                primary_mrays: mrays(primary.len(), time(runs, || closest(&primary))),
                shadow_mrays: mrays(shadow.len(), time(runs, || any(&shadow))),
                ao_mrays: mrays(ao.len(), time(runs, || any(&ao))),
            }
        });

        // Embree's rays are timed in turn with illum's, frame by frame (`paired`).
        #[cfg(feature = "embree-baseline")]
        let (embree, embree_paired) = {
            let frames = Frames {
                primary: &|| closest_packets(&primary),
                shadow: &|| any_packets(&shadow, &shadow_chunks, true),
                ao: &|| any_packets(&ao, &ao_chunks, false),
                primary_hits_only: &|| geometry_packets(&primary),
            };
            match opts.baseline.then(|| {
                crate::bench_embree::measure(
                    &scene_triangles(scene),
                    &primary,
                    &shadow,
                    &ao,
                    runs,
                    threads,
                    opts.embree_high_quality,
                    Some(&frames),
                )
            }) {
                Some((e, p)) => (Some(e), p),
                None => (None, None),
            }
        };
        #[cfg(not(feature = "embree-baseline"))]
        let (embree, embree_paired) = (None, None);
        Ok(BenchReport {
            triangles: mesh_tris.len(),
            bvh_bytes_per_tri: bvh.bytes() as f64 / n_tri as f64,
            sah_cost: bvh.sah_cost() as f64,
            illum,
            obvhs,
            embree,
            render_s,
            primary_single_mrays,
            shadow_single_mrays,
            ao_single_mrays,
            threads,
            embree_paired,
            primary_hits_only_mrays,
            isa: crate::accel::Isa::best(),
            rays: (primary.len(), shadow.len(), ao.len()),
            split,
        })
    })
}

/// A scene with one procedurally displaced, finely tessellated sphere of about `triangles`
/// triangles (a UV sphere, 4r² triangles for r rings), a point and a directional light, for
/// measuring build time and scale without a mesh file.
pub fn displaced_sphere_scene(triangles: usize) -> Scene {
    use illum_core::light::{Light, LightKind};
    use illum_core::scene::{Mesh, Object};
    use std::sync::Arc;
    let rings = ((triangles as f64 / 4.0).sqrt().ceil() as u32).max(4);
    let segs = 2 * rings;
    let mut mesh = Mesh::default();
    for i in 0..=rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segs {
            let phi = std::f32::consts::TAU * j as f32 / segs as f32;
            // Bumps at several frequencies so the BVH sees real relief, not a smooth ball.
            let r = 1.0
                + 0.04 * (13.0 * theta).sin() * (11.0 * phi).cos()
                + 0.01 * (57.0 * theta).sin() * (61.0 * phi).sin();
            mesh.positions.push(Vec3::new(r * theta.sin() * phi.cos(), r * theta.cos(), r * theta.sin() * phi.sin()));
        }
    }
    let idx = |i: u32, j: u32| i * segs + (j % segs);
    for i in 0..rings {
        for j in 0..segs {
            let (a, b, c, d) = (idx(i, j), idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1));
            mesh.triangles.push([a, c, b]);
            mesh.triangles.push([b, c, d]);
        }
    }
    mesh.materials = vec![0; mesh.triangles.len()];
    illum_core::scene::obj::compute_vertex_normals(&mut mesh);
    let mut scene = illum_core::demo::load("lecture").unwrap_or_else(|e| panic!("built-in scene: {e}"));
    scene.render.width = 1280;
    scene.render.height = 720;
    scene.objects.retain(|o| matches!(o.shape, Shape::Plane { .. }));
    scene.objects.push(Object { shape: Shape::Mesh(Arc::new(mesh)), material: 0, flip: false });
    scene.camera.look_at = Vec3::new(0.0, 0.0, 0.0);
    scene.camera.position = Vec3::new(0.5, 1.2, 3.2);
    for o in &mut scene.objects {
        if let Shape::Plane { point, .. } = &mut o.shape {
            *point = Vec3::new(0.0, -1.1, 0.0);
        }
    }
    scene.lights.push(Light {
        kind: LightKind::Directional { direction: Vec3::new(-0.3, -1.0, -0.4).normalize(), irradiance: 0.8 },
        color: Vec3::ONE,
        shadows: true,
        range: None,
    });
    scene
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paired_calls_each_side_twice_a_round_in_both_orders() {
        // Each round: an untimed and a timed call of each side, the sides' order drawn.
        let log = std::cell::RefCell::new(Vec::new());
        let (ta, tb, r) = paired(
            9,
            || {
                log.borrow_mut().push('a');
                1
            },
            || {
                log.borrow_mut().push('b');
                2
            },
        );
        let log = log.into_inner();
        assert_eq!(log.len(), 9 * 4);
        for round in log.chunks(4) {
            assert!(round == ['a', 'a', 'b', 'b'] || round == ['b', 'b', 'a', 'a'], "{round:?}");
        }
        assert!(log.chunks(4).any(|c| c[0] == 'a') && log.chunks(4).any(|c| c[0] == 'b'), "{log:?}");
        // Calls this short may time as 0 s, so the ratio may be 0/0.
        assert!(ta >= 0.0 && tb >= 0.0 && !(r < 0.0), "{ta} {tb} {r}");
    }

    #[test]
    fn split_classes_partition_the_rays_and_every_mesh_hit_enters_the_box() {
        let mut scene = displaced_sphere_scene(2000);
        (scene.render.width, scene.render.height) = (64, 36);
        let opts = BenchOptions { threads: 1, runs: 5, ao_rays: 4, baseline: false, split: true, ..Default::default() };
        let r = run(&scene, &opts).unwrap();
        let sp = r.split.expect("split requested");
        assert_eq!((sp.enter.0 + sp.pass.0, sp.enter.1 + sp.pass.1, sp.enter.2 + sp.pass.2), r.rays);
        assert!(sp.enter.0 > 0 && sp.pass.0 > 0, "the sphere fills part of the frame: {:?}", sp);
        for (n, x) in [
            (sp.enter.0, sp.illum_enter.primary_mrays),
            (sp.pass.0, sp.illum_pass.primary_mrays),
            (sp.enter.1, sp.illum_enter.shadow_mrays),
            (sp.pass.1, sp.illum_pass.shadow_mrays),
            (sp.enter.2, sp.illum_enter.ao_mrays),
            (sp.pass.2, sp.illum_pass.ao_mrays),
        ] {
            assert_eq!(n > 0, x.is_finite() && x > 0.0, "{n} rays, {x} Mrays/s");
        }
        // The classification is conservative: a ray that hits a mesh triangle enters its box.
        let world = World::new(&scene);
        let (primary, _, _) = frame_rays(&scene, &world, 0);
        let (lo, hi) = mesh_box(&scene.mesh_triangles());
        let mesh_hits = primary
            .iter()
            .filter(|r| {
                world.bvh.intersect(&crate::accel::Ray { origin: r.origin, dir: r.dir }, 0.0, r.t_max).is_some()
            })
            .inspect(|r| assert!(enters(lo, hi, r), "a mesh hit classified as passing: {r:?}"))
            .count();
        assert!(mesh_hits > 0);
    }
}
