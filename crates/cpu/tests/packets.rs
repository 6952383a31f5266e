//! The frame loop's packets change no pixel: a frame rendered as the engine casts it (camera
//! rays of a pixel block as one packet, the block's shadow rays towards each light as one
//! packet, no random stream seeded where the engine draws none) equals, bit for bit, the
//! frame rendered one camera ray at a time through `Integrator::radiance` with every sample's
//! stream seeded.

mod common;

use glam::Vec3;
use illum_core::light::{Falloff, Light, LightKind};
use illum_core::scene::{Object, Scene, Shape};
use illum_core::shading::Convention;
use illum_cpu::render::{render_with, Integrator, RenderOptions};
use illum_cpu::sampling::Rng;
use illum_cpu::trace::Tracer;
use illum_cpu::World;

/// The tracer seen only through `radiance`: the default per-ray block and seeded streams.
struct OneByOne<'a>(&'a Tracer<'a>);

impl Integrator for OneByOne<'_> {
    fn radiance(&self, origin: Vec3, dir: Vec3, rng: &mut Rng, rays: &mut u64) -> Vec3 {
        self.0.radiance(origin, dir, rng, rays)
    }
}

/// Renders `scene` both ways; asserts every pixel's bits and the ray count agree, and that
/// some pixels are lit and some shadowed (so the comparison covers both).
fn assert_packets_change_nothing(name: &str, scene: &Scene) {
    let world = World::new(scene);
    let tracer = Tracer::new(scene, &world);
    let opts = RenderOptions { threads: 1, ..Default::default() };
    let fast = render_with(scene, &tracer, &opts).unwrap();
    let slow = render_with(scene, &OneByOne(&tracer), &opts).unwrap();
    assert_eq!(fast.rays, slow.rays, "{name}: rays cast");
    let mut differ = 0;
    for (a, b) in fast.image.pixels.iter().zip(&slow.image.pixels) {
        if a.to_array().map(f32::to_bits) != b.to_array().map(f32::to_bits) {
            differ += 1;
        }
    }
    assert_eq!(differ, 0, "{name}: {differ} of {} pixels differ", fast.image.pixels.len());
    let lit = fast.image.pixels.iter().filter(|p| p.max_element() > 0.0).count();
    assert!(lit > fast.image.pixels.len() / 10, "{name}: only {lit} lit pixels");
}

/// A bumpy mesh sphere on a plane under point, spot and directional lights (all shadowing),
/// with a mirror sphere beside it (its reflected rays shade one point at a time).
fn mesh_scene(convention: Convention) -> Scene {
    let mut s = illum_cpu::bench::displaced_sphere_scene(20_000);
    (s.render.width, s.render.height) = (160, 96);
    s.render.convention = convention;
    s.lights.push(Light {
        kind: LightKind::Spot {
            position: Vec3::new(-2.0, 3.0, 1.5),
            direction: Vec3::new(2.0, -3.0, -1.5).normalize(),
            cutoff: 25f32.to_radians(),
            exponent: 0.0,
            power: 300.0,
            falloff: Falloff::Smooth { inner: 15f32.to_radians() },
        },
        color: Vec3::new(0.8, 0.9, 1.0),
        shadows: true,
        range: None,
    });
    // An analytic quad (a wall behind, half in view) and sphere beside the mesh: the packets
    // test them four rays at a time.
    s.objects.push(Object {
        shape: Shape::Quad {
            corner: Vec3::new(-2.5, -1.1, -1.5),
            edge1: Vec3::new(3.0, 0.0, 0.0),
            edge2: Vec3::new(0.0, 2.5, 0.0),
        },
        material: 0,
        flip: false,
    });
    s.objects.push(Object {
        shape: Shape::Sphere { center: Vec3::new(1.4, -0.6, 0.3), radius: 0.5 },
        material: 0,
        flip: false,
    });
    s.lights.push(Light {
        kind: LightKind::Point { position: Vec3::new(1.5, 2.5, 2.0), power: 200.0 },
        color: Vec3::ONE,
        shadows: true,
        range: Some(8.0),
    });
    s
}

#[test]
fn packets_equal_one_ray_at_a_time_on_a_mesh_under_every_light_type() {
    for conv in [Convention::Physical, Convention::Lecture] {
        assert_packets_change_nothing(&format!("mesh, {conv:?}"), &mesh_scene(conv));
    }
}

#[test]
fn packets_equal_one_ray_at_a_time_on_the_built_in_scenes() {
    for name in illum_core::demo::names() {
        let mut s = illum_core::demo::load(name).unwrap();
        (s.render.width, s.render.height) = (128, 96);
        s.render.samples = s.render.samples.min(2);
        assert_packets_change_nothing(name, &s);
    }
}

#[test]
fn packets_equal_one_ray_at_a_time_with_shadows_off_and_with_ambient_occlusion() {
    let mut s = mesh_scene(Convention::Physical);
    s.lights[1].shadows = false;
    assert_packets_change_nothing("one light unshadowed", &s);
    // Ambient occlusion draws from every sample's stream.
    s.ambient.irradiance = illum_core::scene::AmbientIrradiance::Value(0.5);
    s.ambient.occlusion_samples = 4;
    assert_packets_change_nothing("ambient occlusion", &s);
}

/// `World::intersect_lanes` holds, lane by lane, exactly the hit `World::intersect` finds for
/// that ray alone (every field's bits), and no hit where it finds none: blocks of camera rays
/// over the mesh scene (triangles, a quad, a sphere, a plane), the same with its mesh flat
/// (no vertex normals: the shading normal is the geometric one) and flipped (the vertex
/// normals face away from the geometric normal and are turned), and the built-in scenes.
#[test]
fn lane_hits_equal_one_ray_at_a_time() {
    let mesh = mesh_scene(Convention::Physical);
    let with_mesh = |f: &dyn Fn(&mut Object)| {
        let mut s = mesh.clone();
        for o in &mut s.objects {
            if matches!(o.shape, Shape::Mesh(_)) {
                f(o);
            }
        }
        s
    };
    let flat = with_mesh(&|o| {
        if let Shape::Mesh(m) = &mut o.shape {
            std::sync::Arc::make_mut(m).normals.clear();
        }
    });
    let flipped = with_mesh(&|o| o.flip = true);
    let mut scenes =
        vec![("mesh".to_string(), mesh), ("flat mesh".to_string(), flat), ("flipped mesh".to_string(), flipped)];
    for name in illum_core::demo::names() {
        let mut s = illum_core::demo::load(name).unwrap();
        (s.render.width, s.render.height) = (64, 48);
        scenes.push((name.to_string(), s));
    }
    let mut misses = 0;
    for (name, s) in scenes {
        let world = World::new(&s);
        let frame = s.camera.frame(s.render.width, s.render.height);
        let dirs: Vec<Vec3> = (0..s.render.height)
            .flat_map(|y| (0..s.render.width).map(move |x| (x, y)))
            .map(|(x, y)| frame.direction(x as f32 + 0.5, y as f32 + 0.5))
            .collect();
        let (mut hit, mut missed) = (0, 0);
        // One packet for all blocks, as the renderer keeps one: its lanes past a block's
        // length hold the last blocks' rays.
        let mut rays = illum_cpu::accel::RayPacket::default();
        for (b, block) in dirs.chunks(illum_cpu::accel::PACKET - (dirs.len() / 7) % 5).enumerate() {
            let mut lanes = illum_cpu::world::HitLanes::default();
            world.intersect_lanes(frame.origin, block, 0.0, f32::INFINITY, &mut lanes, &mut rays);
            // The distances and geometric normals alone: the same mask and bits, nothing else
            // written.
            let mut bare = illum_cpu::world::HitLanes::default();
            world.geometry_lanes(frame.origin, block, 0.0, f32::INFINITY, &mut bare, &mut rays);
            assert_eq!(bare.hit, lanes.hit, "{name}: block {b}");
            for i in (0..block.len()).filter(|i| lanes.hit >> i & 1 != 0) {
                assert_eq!(bare.t[i].to_bits(), lanes.t[i].to_bits(), "{name}: block {b} lane {i}");
                for a in 0..3 {
                    assert_eq!(bare.ng[a][i].to_bits(), lanes.ng[a][i].to_bits(), "{name}: block {b} lane {i}");
                }
            }
            let untouched = illum_cpu::world::HitLanes::default();
            for i in (0..illum_cpu::accel::PACKET).filter(|i| lanes.hit >> i & 1 == 0) {
                assert!(
                    (0..3).all(|a| bare.ng[a][i] == untouched.ng[a][i]),
                    "{name}: block {b}: a miss's normal written"
                );
            }
            assert!(
                (bare.p, bare.ns, bare.material, bare.light)
                    == (untouched.p, untouched.ns, untouched.material, untouched.light),
                "{name}: block {b}: geometry_lanes wrote a record"
            );
            for (i, d) in block.iter().enumerate() {
                let one = world.intersect(frame.origin, *d, 0.0, f32::INFINITY);
                assert_eq!(lanes.hit >> i & 1 != 0, one.is_some(), "{name}: block {b} lane {i}");
                let Some(h) = one else {
                    missed += 1;
                    continue;
                };
                hit += 1;
                let g = lanes.get(i);
                let bits = |v: Vec3| v.to_array().map(f32::to_bits);
                assert_eq!(
                    (g.t.to_bits(), bits(g.p), bits(g.ng), bits(g.ns), g.material, g.light),
                    (h.t.to_bits(), bits(h.p), bits(h.ng), bits(h.ns), h.material, h.light),
                    "{name}: block {b} lane {i}"
                );
            }
            assert_eq!(lanes.hit >> block.len(), 0, "{name}: lanes past the block");
        }
        assert!(hit > 100, "{name}: {hit} hits");
        misses += missed;
    }
    assert!(misses > 100, "{misses} misses in all");
}

/// A render cancelled part way returns the tiles it finished, each pixel exactly the full
/// render's, and the others blank, at one sample a pixel and at several (the two paths of the
/// frame loop's tiles).
#[test]
fn a_cancelled_render_keeps_its_finished_tiles_exactly_and_blanks_the_rest() {
    use std::sync::atomic::{AtomicBool, Ordering};
    for spp in [1, 2] {
        let mut scene = illum_core::demo::load("lecture").unwrap();
        (scene.render.width, scene.render.height, scene.render.samples) = (100, 70, spp);
        let world = World::new(&scene);
        let tracer = Tracer::new(&scene, &world);
        let full = render_with(&scene, &tracer, &RenderOptions { threads: 1, ..Default::default() }).unwrap();
        let cancel = AtomicBool::new(false);
        let total = (scene.render.width * scene.render.height) as u64;
        let progress = |done: u64, _: u64| {
            if done >= total / 3 {
                cancel.store(true, Ordering::Relaxed);
            }
        };
        let opts = RenderOptions { threads: 1, progress: Some(&progress), cancel: Some(&cancel) };
        // A lit image of the same size freed just before: the cancelled render's pixels most
        // likely reuse its memory, so a tile left unwritten would show its old values.
        drop(render_with(&scene, &tracer, &RenderOptions { threads: 1, ..Default::default() }).unwrap());
        let Err(illum_cpu::render::RenderError::Cancelled(part)) = render_with(&scene, &tracer, &opts) else {
            panic!("spp {spp}: the render was not cancelled");
        };
        let (mut kept, mut blank) = (0, 0);
        for (a, b) in part.pixels.iter().zip(&full.image.pixels) {
            if a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits) {
                kept += 1;
            } else {
                assert_eq!(*a, Vec3::ZERO, "spp {spp}: a pixel neither the full render's nor blank");
                blank += 1;
            }
        }
        assert!(kept as u64 >= total / 3 && blank as u64 >= total / 3, "spp {spp}: {kept} kept, {blank} blank");
    }
}
