//! Property tests: the BVH's closest hit and any-hit equal a brute-force loop over random
//! triangle soups, including degenerate (zero-area, collinear, repeated-vertex) triangles and
//! huge and tiny coordinates.

use glam::Vec3;
use illum_cpu::accel::{Bvh, Isa, Ray, PACKET};
use proptest::prelude::*;

/// Brute force with the same watertight test the BVH uses, via a one-triangle BVH.
fn brute(tris: &[[Vec3; 3]], ray: &Ray, t_max: f32) -> Option<f32> {
    let mut best: Option<f32> = None;
    for t in tris {
        let one = Bvh::build(std::slice::from_ref(t));
        if let Some(h) = one.intersect(ray, 0.0, best.unwrap_or(t_max)) {
            best = Some(h.t);
        }
    }
    best
}

fn tri(scale: f32) -> impl Strategy<Value = [Vec3; 3]> {
    let p = move || (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0).prop_map(move |(x, y, z)| Vec3::new(x, y, z) * scale);
    prop_oneof![
        4 => [p(), p(), p()],
        1 => p().prop_map(|a| [a, a, a]),                               // a point
        1 => (p(), p()).prop_map(|(a, b)| [a, b, a]),                   // repeated vertex
        1 => (p(), p()).prop_map(|(a, b)| [a, b, (a + b) * 0.5]),       // collinear
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn closest_and_any_hit_equal_brute_force(
        scale in prop_oneof![Just(1.0f32), Just(1e-4), Just(1e5)],
        tris in proptest::collection::vec(tri(1.0), 1..120),
        rays in proptest::collection::vec(((-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0), (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), 0.1f32..4.0), 1..40),
    ) {
        let tris: Vec<[Vec3; 3]> = tris.into_iter().map(|t| t.map(|v| v * scale)).collect();
        let bvh = Bvh::build(&tris);
        prop_assert!(bvh.validate().is_ok());
        let mut cast = Vec::new();
        for ((ox, oy, oz), (dx, dy, dz), tm) in rays {
            let d = Vec3::new(dx, dy, dz);
            if d.length() < 1e-3 { continue; }
            let ray = Ray { origin: Vec3::new(ox, oy, oz) * scale, dir: d.normalize() };
            let t_max = tm * scale;
            let want = brute(&tris, &ray, t_max);
            let got = bvh.intersect(&ray, 0.0, t_max).map(|h| h.t);
            prop_assert_eq!(got, want);
            prop_assert_eq!(bvh.occluded(&ray, 0.0, t_max), want.is_some());
            cast.push((ray, t_max));
        }
        // Packets: the same rays (mixed origins), and the same directions from the first
        // ray's origin (one origin: the interval-arithmetic packet test); every lane equals
        // the single ray, on every ISA.
        let shared: Vec<(Ray, f32)> = cast.iter().map(|&(r, t)| (Ray { origin: cast[0].0.origin, ..r }, t)).collect();
        for set in [&cast, &shared] {
            for chunk in set.chunks(PACKET) {
                let rays: Vec<Ray> = chunk.iter().map(|c| c.0).collect();
                let t_max: Vec<f32> = chunk.iter().map(|c| c.1).collect();
                for isa in Isa::available() {
                    let mut out = vec![None; chunk.len()];
                    bvh.intersect_packet_isa(isa, &rays, &vec![0.0; chunk.len()], &t_max, &mut out);
                    for (i, o) in out.iter().enumerate() {
                        prop_assert_eq!(*o, bvh.intersect(&rays[i], 0.0, t_max[i]));
                    }
                }
            }
        }
    }
}
