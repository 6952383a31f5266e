//! Property tests (proptest): shading is finite and non-negative for any unit vectors and
//! exponents, tone mapping is monotonic into [0, 1], and random valid scenes round-trip
//! through TOML.

use glam::Vec3;
use proptest::prelude::*;

use crate::light::spot::spot_factor;
use crate::light::Falloff;
use crate::scene::{load_str, to_toml, Format};
use crate::shading::{blinn_phong, light_terms, phong, Convention, Material, Model};
use crate::tonemap::Tonemap;

/// A unit vector from two uniforms, plus the exact special directions (poles, grazing).
fn unit() -> impl Strategy<Value = Vec3> {
    prop_oneof![
        (0.0f32..1.0, 0.0f32..1.0).prop_map(|(a, b)| {
            let z = 1.0 - 2.0 * a;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let p = std::f32::consts::TAU * b;
            Vec3::new(r * p.cos(), r * p.sin(), z).normalize()
        }),
        Just(Vec3::Z),
        Just(-Vec3::Z),
        Just(Vec3::X),
        Just(-Vec3::X),
        Just(Vec3::Y),
    ]
}

fn exponent() -> impl Strategy<Value = f32> {
    prop_oneof![0.0f32..1e6, Just(0.0), Just(1.0), Just(1e4), Just(1e6)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn shading_is_finite_and_non_negative(n in unit(), l in unit(), v in unit(), e in exponent()) {
        for x in [phong::phong_f(n, l, v, e), phong::phong_lobe(n, l, v, e), blinn_phong::blinn_phong_f(n, l, v, e), blinn_phong::blinn_phong_lobe(n, l, v, e)] {
            prop_assert!(x.is_finite() && x >= 0.0, "{x} for n={n} l={l} v={v} e={e}");
        }
        for model in [Model::Lambert, Model::Phong, Model::BlinnPhong] {
            let m = Material { model, shininess: e, specular: Vec3::splat(0.5), ..Material::default() };
            for conv in [Convention::Physical, Convention::Lecture] {
                let t = light_terms(&m, conv, n, v, l, 3.0, Vec3::ONE, 1.0).total();
                prop_assert!(t.is_finite() && t.min_element() >= 0.0, "{t}");
            }
        }
    }

    #[test]
    fn spot_factor_is_finite_and_non_negative(c in -1.0f32..=1.0, cut in 0.001f32..1.57, e in exponent()) {
        for f in [Falloff::Warn, Falloff::Smooth { inner: cut * 0.75 }] {
            let k = spot_factor(c, cut, e, f);
            prop_assert!(k >= 0.0 && !k.is_nan(), "{k}");
        }
    }

    #[test]
    fn tonemap_is_monotonic_into_unit_interval(a in 0.0f32..1e30, b in 0.0f32..1e30) {
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        for t in [Tonemap::Clamp, Tonemap::Reinhard, Tonemap::Aces] {
            let (x, y) = (t.apply(lo), t.apply(hi));
            prop_assert!((0.0..=1.0).contains(&x) && (0.0..=1.0).contains(&y) && x <= y, "{t:?}: {lo}→{x}, {hi}→{y}");
        }
    }
}

fn num(lo: f32, hi: f32) -> impl Strategy<Value = f32> {
    lo..hi
}

fn v3(lo: f32, hi: f32) -> impl Strategy<Value = [f32; 3]> {
    [num(lo, hi), num(lo, hi), num(lo, hi)]
}

fn arr(a: [f32; 3]) -> String {
    format!("[{:?}, {:?}, {:?}]", a[0], a[1], a[2])
}

prop_compose! {
    fn scene_text()(
        w in 1u32..2000, h in 1u32..2000, spp in 1u32..64, conv in 0usize..2, tm in 0usize..3,
        fov in 1.0f32..170.0, pos in v3(-10.0, 10.0),
        ea in 0.0f32..5.0, auto in any::<bool>(),
        mats in proptest::collection::vec((0usize..3, v3(0.0, 0.99), v3(0.0, 1.0), 0.0f32..5000.0, v3(0.0, 1.0)), 1..4),
        spheres in proptest::collection::vec((v3(-5.0, 5.0), 0.01f32..3.0, any::<bool>()), 0..4),
        quads in proptest::collection::vec((v3(-5.0, 5.0), v3(0.5, 2.0), v3(0.5, 2.0), v3(-90.0, 90.0)), 1..3),
        lights in proptest::collection::vec((0usize..3, v3(-5.0, 5.0), v3(0.1, 1.0), 0.0f32..1000.0, 1.0f32..89.0, 0.0f32..50.0, any::<bool>(), any::<bool>()), 0..4),
    ) -> String {
        let models = ["lambert", "phong", "blinn-phong"];
        let mut s = format!(
            "[render]\nwidth = {w}\nheight = {h}\nsamples = {spp}\nconvention = \"{}\"\ntonemap = \"{}\"\n[camera]\nposition = {}\nlook_at = [0.0, 0.0, 100.0]\nfov = {fov:?}\n[ambient]\nirradiance = {}\n",
            ["physical", "lecture"][conv], ["clamp", "reinhard", "aces"][tm], arr(pos), if auto { "\"auto\"".to_string() } else { format!("{ea:?}") }
        );
        for (i, (m, d, sp, n, mir)) in mats.iter().enumerate() {
            s += &format!("[[material]]\nname = \"m{i}\"\nmodel = \"{}\"\ndiffuse = {}\nspecular = {}\nshininess = {n:?}\nmirror = {}\n", models[*m], arr(*d), arr(*sp), arr(*mir));
        }
        let nm = mats.len();
        for (k, (c, r, flip)) in spheres.iter().enumerate() {
            s += &format!("[[object]]\ntype = \"sphere\"\ncenter = {}\nradius = {r:?}\nmaterial = \"m{}\"\nflip = {flip}\n", arr(*c), k % nm);
        }
        for (k, (c, e1, e2, rot)) in quads.iter().enumerate() {
            s += &format!("[[object]]\ntype = \"quad\"\ncorner = {}\nedge1 = [{:?}, 0.0, 0.0]\nedge2 = [0.0, {:?}, {:?}]\nrotate = {}\nmaterial = \"m{}\"\n", arr(*c), e1[0], e2[1], e2[2], arr(*rot), k % nm);
        }
        for (t, p, d, pw, cut, ex, smooth, sh) in &lights {
            s += &match t {
                0 => format!("[[light]]\ntype = \"point\"\nposition = {}\npower = {pw:?}\nshadows = {sh}\n", arr(*p)),
                1 => format!("[[light]]\ntype = \"directional\"\ndirection = {}\nirradiance = {pw:?}\n", arr(*d)),
                _ => format!("[[light]]\ntype = \"spot\"\nposition = {}\ndirection = {}\ncutoff = {cut:?}\nexponent = {ex:?}\npower = {pw:?}\nfalloff = \"{}\"\n", arr(*p), arr(*d), if *smooth { "smooth" } else { "warn" }),
            };
        }
        s
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn random_valid_scenes_round_trip_through_toml(text in scene_text()) {
        let a = load_str(&text, "gen.toml", Format::Toml, None).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        let saved = to_toml(&a);
        let b = load_str(&saved, "saved.toml", Format::Toml, None).map_err(|e| TestCaseError::fail(format!("{e}\n{saved}")))?;
        prop_assert_eq!(&a.render, &b.render);
        prop_assert_eq!(&a.camera, &b.camera);
        prop_assert_eq!(&a.ambient, &b.ambient);
        prop_assert_eq!(&a.materials, &b.materials);
        prop_assert_eq!(&a.lights, &b.lights);
        prop_assert_eq!(a.objects.len(), b.objects.len());
        prop_assert_eq!(saved, to_toml(&b));
    }
}
