//! Scene → TOML text (format version 1), such that loading the text gives the same scene.
//! Floats are written in Rust's shortest round-trip form; angles stored in radians are written
//! in degrees from f64, which the loader converts back in f64, so they round-trip exactly.

use std::fmt::Write;

use glam::Vec3;

use super::{AmbientIrradiance, Scene, Shape};
use crate::light::{Falloff, LightKind};

fn f(x: f32) -> String {
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    format!("{x:?}")
}

fn v(x: Vec3) -> String {
    format!("[{}, {}, {}]", f(x.x), f(x.y), f(x.z))
}

fn deg(rad: f32) -> String {
    format!("{:?}", (rad as f64).to_degrees())
}

fn q(s: &str) -> String {
    // TOML basic string: escape backslashes and quotes.
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

/// The scene as a TOML scene file.
pub fn to_toml(s: &Scene) -> String {
    let mut o = String::new();
    let r = &s.render;
    let _ = writeln!(o, "[render]\nwidth = {}\nheight = {}\nsamples = {}", r.width, r.height, r.samples);
    let _ = writeln!(
        o,
        "engine = {}\nconvention = {}\nmax_depth = {}\nseed = {}",
        q(r.engine.name()),
        q(r.convention.name()),
        r.max_depth,
        r.seed
    );
    let _ = writeln!(
        o,
        "exposure = {}\ntonemap = {}\nbackground = {}\nlight_samples = {}",
        f(r.exposure),
        q(r.tonemap.name()),
        v(r.background),
        r.light_samples
    );
    let c = &s.camera;
    let _ = writeln!(
        o,
        "\n[camera]\nposition = {}\nlook_at = {}\nup = {}\nfov = {}",
        v(c.position),
        v(c.look_at),
        v(c.up),
        f(c.fov_deg)
    );
    let a = &s.ambient;
    let irr = match a.irradiance {
        AmbientIrradiance::Value(e) => f(e),
        AmbientIrradiance::Auto => q("auto"),
    };
    let _ = writeln!(
        o,
        "\n[ambient]\nirradiance = {irr}\ncolor = {}\nocclusion_samples = {}",
        v(a.color),
        a.occlusion_samples
    );
    let _ = writeln!(o, "occlusion_distance = {}", f(a.occlusion_distance));
    for m in &s.materials[..s.declared_materials.min(s.materials.len())] {
        let _ = writeln!(o, "\n[[material]]\nname = {}\nmodel = {}", q(&m.name), q(m.model.name()));
        let _ = writeln!(o, "diffuse = {}\nspecular = {}\nshininess = {}", v(m.diffuse), v(m.specular), f(m.shininess));
        let _ = writeln!(o, "ambient = {}\nmirror = {}\nemission = {}", v(m.ambient), v(m.mirror), v(m.emission));
    }
    let name = |i: u32| q(&s.materials[i as usize].name);
    for ob in &s.objects {
        if let Shape::Mesh(m) = &ob.shape {
            if m.source.is_none() {
                o.push_str("\n# (a mesh built in code, with no file, is not saved)\n");
                continue;
            }
        }
        o.push_str("\n[[object]]\n");
        match &ob.shape {
            Shape::Sphere { center, radius } => {
                let _ = writeln!(
                    o,
                    "type = \"sphere\"\ncenter = {}\nradius = {}\nmaterial = {}",
                    v(*center),
                    f(*radius),
                    name(ob.material)
                );
            }
            Shape::Plane { point, normal } => {
                let _ = writeln!(
                    o,
                    "type = \"plane\"\npoint = {}\nnormal = {}\nmaterial = {}",
                    v(*point),
                    v(*normal),
                    name(ob.material)
                );
            }
            Shape::Quad { corner, edge1, edge2 } => {
                let _ = writeln!(
                    o,
                    "type = \"quad\"\ncorner = {}\nedge1 = {}\nedge2 = {}\nmaterial = {}",
                    v(*corner),
                    v(*edge1),
                    v(*edge2),
                    name(ob.material)
                );
            }
            Shape::Mesh(m) => {
                if let Some(src) = &m.source {
                    let _ = writeln!(o, "type = \"mesh\"\nfile = {}\nsmooth = {}", q(&src.file), src.smooth);
                    let _ = writeln!(
                        o,
                        "translate = {}\nrotate = {}\nscale = {}",
                        v(src.translate),
                        v(src.rotate),
                        v(src.scale)
                    );
                    if let Some(mat) = &src.material {
                        let _ = writeln!(o, "material = {}", q(mat));
                    }
                }
            }
        }
        if ob.flip {
            o.push_str("flip = true\n");
        }
    }
    for l in &s.lights {
        o.push_str("\n[[light]]\n");
        match &l.kind {
            LightKind::Point { position, power } => {
                let _ = writeln!(o, "type = \"point\"\nposition = {}\npower = {}", v(*position), f(*power));
            }
            LightKind::Directional { direction, irradiance } => {
                let _ = writeln!(
                    o,
                    "type = \"directional\"\ndirection = {}\nirradiance = {}",
                    v(*direction),
                    f(*irradiance)
                );
            }
            LightKind::Spot { position, direction, cutoff, exponent, power, falloff } => {
                let _ = writeln!(
                    o,
                    "type = \"spot\"\nposition = {}\ndirection = {}\ncutoff = {}",
                    v(*position),
                    v(*direction),
                    deg(*cutoff)
                );
                let _ = writeln!(o, "exponent = {}\npower = {}", f(*exponent), f(*power));
                match falloff {
                    Falloff::Warn => o.push_str("falloff = \"warn\"\n"),
                    Falloff::Smooth { inner } => {
                        let _ = writeln!(o, "falloff = \"smooth\"\ninner = {}", deg(*inner));
                    }
                }
            }
        }
        let _ = writeln!(o, "color = {}\nshadows = {}", v(l.color), l.shadows);
        if let Some(r) = l.range {
            let _ = writeln!(o, "range = {}", f(r));
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use crate::scene::{load_str, Format};

    #[test]
    fn every_demo_round_trips_through_toml() {
        for name in crate::demo::names() {
            let a = crate::demo::load(name).unwrap();
            let text = super::to_toml(&a);
            let b = load_str(&text, "saved.toml", Format::Toml, None).unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
            assert_eq!(a.render, b.render);
            assert_eq!(a.camera, b.camera);
            assert_eq!(a.ambient, b.ambient);
            assert_eq!(a.materials, b.materials);
            assert_eq!(a.lights, b.lights);
            assert_eq!(text, super::to_toml(&b), "{name}: not a fixed point");
        }
    }

    #[test]
    fn a_light_range_round_trips_and_directional_lights_refuse_it() {
        let mut a = crate::demo::load("spheres").unwrap();
        a.lights[0].range = Some(7.25);
        let text = super::to_toml(&a);
        assert!(text.contains("range = 7.25"), "{text}");
        let b = load_str(&text, "saved.toml", Format::Toml, None).unwrap();
        assert_eq!(a.lights, b.lights);
        let cam = "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n";
        let bad =
            format!("{cam}[[light]]\ntype = \"directional\"\ndirection = [0, -1, 0]\nirradiance = 1\nrange = 3\n");
        let e = load_str(&bad, "bad.toml", Format::Toml, None).unwrap_err().to_string();
        assert!(e.contains("range") && e.contains("point and spot"), "{e}");
        let bad = format!("{cam}[[light]]\ntype = \"point\"\nposition = [0, 1, 0]\npower = 1\nrange = 0\n");
        let e = load_str(&bad, "bad.toml", Format::Toml, None).unwrap_err().to_string();
        assert!(e.contains("range") && e.contains("> 0"), "{e}");
    }
}
