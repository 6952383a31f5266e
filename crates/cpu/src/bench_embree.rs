//! Embree 3 baseline for `illum bench` (feature `embree-baseline`, off by default; needs
//! Debian's libembree-dev). The very same triangles and rays as illum's measurement, in the
//! same process: primary rays with rtcIntersect1M-style streams (`intersect_stream_aos`,
//! coherent context, "rays cast in bulk"), shadow and AO rays with `occluded_stream_aos`.

use cgmath::{Vector3, Vector4};
use embree::{Device, Geometry, IntersectContext, Ray, RayHit, Scene, TriangleMesh};
use glam::Vec3;
use rayon::prelude::*;

use crate::bench::{mrays, time, BenchRay, Throughput};

const CHUNK: usize = 1024; // rays per stream call and per rayon task

fn to_ray(r: &BenchRay) -> Ray {
    Ray::segment(
        Vector3::new(r.origin.x, r.origin.y, r.origin.z),
        Vector3::new(r.dir.x, r.dir.y, r.dir.z),
        0.0,
        r.t_max.min(f32::MAX),
    )
}

/// Build time (median of `runs`, Embree's own threads) and throughput on the three ray sets.
pub fn measure(
    tris: &[[Vec3; 3]],
    primary: &[BenchRay],
    shadow: &[BenchRay],
    ao: &[BenchRay],
    runs: usize,
) -> Throughput {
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
    let build_s = time(runs, || {
        let mut scene = Scene::new(&device);
        scene.attach_geometry(make_mesh());
        let c = scene.commit();
        std::hint::black_box(&c);
        1
    });
    let mut scene = Scene::new(&device);
    scene.attach_geometry(make_mesh());
    let committed = scene.commit();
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
    Throughput {
        build_s,
        primary_mrays: mrays(primary.len(), time(runs, || closest(primary))),
        shadow_mrays: mrays(shadow.len(), time(runs, || any(shadow, true))),
        ao_mrays: mrays(ao.len(), time(runs, || any(ao, false))),
    }
}
