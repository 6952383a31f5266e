//! Embree 3 baseline for `illum bench` (feature `embree-baseline`, off by default; needs
//! Debian's libembree-dev). The very same triangles and rays as illum's measurement, in the
//! same process: primary rays with rtcIntersect1M-style streams (`intersect_stream_aos`,
//! coherent context, "rays cast in bulk"), shadow and AO rays with `occluded_stream_aos`.

use cgmath::{Vector3, Vector4};
use embree::{Device, Geometry, IntersectContext, Ray, RayHit, Scene, TriangleMesh};
use glam::Vec3;
use rayon::prelude::*;

use crate::bench::{mrays, paired, time, BenchRay, Frames, Paired, Throughput};

const CHUNK: usize = 1024; // rays per stream call and per rayon task

fn to_ray(r: &BenchRay) -> Ray {
    Ray::segment(
        Vector3::new(r.origin.x, r.origin.y, r.origin.z),
        Vector3::new(r.dir.x, r.dir.y, r.dir.z),
        0.0,
        r.t_max.min(f32::MAX),
    )
}

/// Restricts the calling thread, and the threads it starts from now on, to the first `n`
/// CPUs it may run on (no change when it may run on `n` or fewer); dropping it restores the
/// mask. Embree builds with its own TBB threads, which start from this thread and inherit the
/// mask: so Embree's build runs on as many cores as illum's (`--threads`).
struct Pin(Option<libc::cpu_set_t>);

impl Pin {
    fn first_cpus(n: usize) -> Pin {
        // SAFETY: plain calls on a zeroed, correctly sized cpu_set_t for the calling thread.
        unsafe {
            let mut old: libc::cpu_set_t = std::mem::zeroed();
            let size = std::mem::size_of::<libc::cpu_set_t>();
            if libc::sched_getaffinity(0, size, &mut old) != 0 {
                return Pin(None);
            }
            let cpus: Vec<usize> = (0..libc::CPU_SETSIZE as usize).filter(|&c| libc::CPU_ISSET(c, &old)).collect();
            if cpus.len() <= n {
                return Pin(None);
            }
            let mut new: libc::cpu_set_t = std::mem::zeroed();
            for &c in &cpus[..n.max(1)] {
                libc::CPU_SET(c, &mut new);
            }
            if libc::sched_setaffinity(0, size, &new) != 0 {
                return Pin(None);
            }
            Pin(Some(old))
        }
    }
}

impl Drop for Pin {
    fn drop(&mut self) {
        if let Some(old) = &self.0 {
            // SAFETY: restores the mask read in `first_cpus`.
            unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), old) };
        }
    }
}

/// Build time (median of `runs`, Embree's own TBB threads confined to `threads` cores, see
/// [`Pin`]; at `RTC_BUILD_QUALITY_HIGH` where `high_quality`, else at the default `MEDIUM`) and
/// throughput on the three ray sets (traced on the calling rayon pool). With
/// illum's frames, Embree's frames of each kind are timed in turn with illum's ([`paired`]),
/// and the illum/Embree rate ratios come back too (illum's primary rays with distances and
/// geometric normals alone against Embree's primary rays again).
#[allow(clippy::too_many_arguments)] // the bench's own inputs, passed through
pub fn measure(
    tris: &[[Vec3; 3]],
    primary: &[BenchRay],
    shadow: &[BenchRay],
    ao: &[BenchRay],
    runs: usize,
    threads: usize,
    high_quality: bool,
    illum: Option<&Frames>,
) -> (Throughput, Option<Paired>) {
    let pin = Pin::first_cpus(threads);
    let device = Device::new();
    let make_mesh = || {
        let mut mesh = TriangleMesh::unanimated(&device, tris.len(), tris.len() * 3);
        {
            let mut v = mesh.vertex_buffer.map();
            for (i, t) in tris.iter().enumerate() {
                for k in 0..3 {
                    v[3 * i + k] = Vector4::new(t[k].x, t[k].y, t[k].z, 0.0);
                }
            }
        }
        {
            let mut idx = mesh.index_buffer.map();
            for i in 0..tris.len() {
                let b = 3 * i as u32;
                idx[i] = Vector3::new(b, b + 1, b + 2);
            }
        }
        let mut g = Geometry::Triangle(mesh);
        g.commit();
        g
    };
    // Embree 3's default (`MEDIUM`) static builder is binned SAH without splits; `HIGH` is its
    // spatial-split builder (`BVH8Triangle4SceneBuilderFastSpatialSAH`).
    let new_scene = || {
        let mut scene = Scene::new(&device);
        if high_quality {
            // SAFETY: the scene's own live handle, before its commit.
            unsafe { embree::sys::rtcSetSceneBuildQuality(scene.handle(), embree::BuildQuality::HIGH) };
        }
        scene.attach_geometry(make_mesh());
        scene
    };
    let build_s = time(runs, || {
        let scene = new_scene();
        let c = scene.commit();
        std::hint::black_box(&c);
        1
    });
    let scene = new_scene();
    let committed = scene.commit();
    drop(pin);
    let closest = |rays: &[BenchRay]| {
        rays.par_chunks(CHUNK)
            .map(|c| {
                let mut ctx = IntersectContext::coherent();
                let mut rh: Vec<RayHit> = c.iter().map(|r| RayHit::new(to_ray(r))).collect();
                committed.intersect_stream_aos(&mut ctx, &mut rh);
                rh.iter().filter(|h| h.hit.hit()).count()
            })
            .sum::<usize>()
    };
    let any = |rays: &[BenchRay], coherent: bool| {
        rays.par_chunks(CHUNK)
            .map(|c| {
                let mut ctx = if coherent { IntersectContext::coherent() } else { IntersectContext::incoherent() };
                let mut rs: Vec<Ray> = c.iter().map(to_ray).collect();
                committed.occluded_stream_aos(&mut ctx, &mut rs);
                rs.iter().filter(|r| r.tfar < 0.0).count() // Embree sets tfar = −inf when occluded
            })
            .sum::<usize>()
    };
    let Some(illum) = illum else {
        let t = Throughput {
            build_s,
            primary_mrays: mrays(primary.len(), time(runs, || closest(primary))),
            shadow_mrays: mrays(shadow.len(), time(runs, || any(shadow, true))),
            ao_mrays: mrays(ao.len(), time(runs, || any(ao, false))),
        };
        return (t, None);
    };
    // Embree's TBB workers spin for a while after its builds, on the cores illum's frames
    // use: let them go to sleep first.
    std::thread::sleep(std::time::Duration::from_millis(300));
    let (_, p_s, p_r) = paired(runs, illum.primary, || closest(primary));
    let (_, s_s, s_r) = paired(runs, illum.shadow, || any(shadow, true));
    let (_, a_s, a_r) = paired(runs, illum.ao, || any(ao, false));
    let (_, _, h_r) = paired(runs, illum.primary_hits_only, || closest(primary));
    let t = Throughput {
        build_s,
        primary_mrays: mrays(primary.len(), p_s),
        shadow_mrays: mrays(shadow.len(), s_s),
        ao_mrays: mrays(ao.len(), a_s),
    };
    (t, Some(Paired { primary: p_r, shadow: s_r, ao: a_r, primary_hits_only: h_r }))
}
