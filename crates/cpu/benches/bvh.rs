//! `cargo bench -p illum-cpu`: BVH build and traversal (closest hit on primary rays, any hit
//! on shadow rays) on the bench-bunny scene (../shared/scenes/bunny), or on a procedural
//! 100k-triangle sphere when the shared mesh is absent. illum's BVH and obvhs side by side.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::Vec3;
use illum_cpu::accel::{Bvh, Ray};
use illum_cpu::bench::{displaced_sphere_scene, frame_rays};
use illum_cpu::World;

fn scene() -> illum_core::Scene {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/bench-bunny.toml");
    match illum_core::scene::load_file(&p) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("SKIP bunny ({e}): using a procedural 100k-triangle sphere");
            displaced_sphere_scene(100_000)
        }
    }
}

fn benches(c: &mut Criterion) {
    let mut s = scene();
    s.render.width = 320;
    s.render.height = 180;
    let tris: Vec<[Vec3; 3]> = s.mesh_triangles();
    let mut g = c.benchmark_group("build");
    g.sample_size(10);
    g.bench_function("illum", |b| b.iter(|| Bvh::build(&tris)));
    let otris: Vec<obvhs::triangle::Triangle> =
        tris.iter().map(|t| obvhs::triangle::Triangle { v0: t[0].into(), v1: t[1].into(), v2: t[2].into() }).collect();
    g.bench_function("obvhs", |b| {
        b.iter(|| {
            obvhs::cwbvh::builder::build_cwbvh_from_tris(
                &otris,
                obvhs::BvhBuildParams::medium_build(),
                &mut Default::default(),
            )
        })
    });
    g.finish();

    let world = World::new(&s);
    let bvh = Bvh::build(&tris);
    let (primary, shadow, _) = frame_rays(&s, &world, 0);
    let mut g = c.benchmark_group("traverse");
    g.bench_function("illum closest (primary)", |b| {
        b.iter(|| {
            primary
                .iter()
                .filter(|r| bvh.intersect(&Ray { origin: r.origin, dir: r.dir }, 0.0, r.t_max).is_some())
                .count()
        })
    });
    g.bench_function("illum closest (primary, 16-ray packets)", |b| {
        let mut out = [None; illum_cpu::accel::PACKET];
        b.iter(|| {
            let mut hits = 0;
            for p in primary.chunks(illum_cpu::accel::PACKET) {
                let rays: Vec<Ray> = p.iter().map(|r| Ray { origin: r.origin, dir: r.dir }).collect();
                let t_min = vec![0.0; p.len()];
                let t_max: Vec<f32> = p.iter().map(|r| r.t_max).collect();
                bvh.intersect_packet(&rays, &t_min, &t_max, &mut out[..p.len()]);
                hits += out[..p.len()].iter().filter(|h| h.is_some()).count();
            }
            hits
        })
    });
    g.bench_function("illum any (shadow)", |b| {
        b.iter(|| shadow.iter().filter(|r| bvh.occluded(&Ray { origin: r.origin, dir: r.dir }, 0.0, r.t_max)).count())
    });
    g.finish();
}

criterion_group!(bvh, benches);
criterion_main!(bvh);
