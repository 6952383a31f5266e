//! Scene files, format version 1 (TOML, or JSON with the same schema) → [`Scene`].
//! The format is documented in docs/scene-format.md; every example there is a test fixture.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Mat3, Vec3};

use super::tree::{parse, suggest, Node, Source, Table, Val};
use super::{
    obj, world_from_object, Ambient, AmbientIrradiance, Engine, Mesh, Object, RenderSettings, Scene, SceneError, Shape,
};
use crate::camera::Camera;
use crate::light::{Falloff, Light, LightKind};
use crate::shading::{Convention, Material, Model};
use crate::tonemap::Tonemap;

/// Engines this build can run; the others are refused at load time with a clear message.
pub const IMPLEMENTED_ENGINES: [&str; 3] = ["trace", "path", "raster"];

/// Why `engine = "path"` refuses `convention = "lecture"` (also used by the CLI).
pub const PATH_NEEDS_PHYSICAL: &str = "the \"path\" engine needs convention = \"physical\": a path tracer solves the rendering equation, which needs energy-conserving BRDFs, and the lecture's terms are not one (ρd·(N·L) without 1/π reflects π times the light it receives, and the ambient term is added per light), so every bounce would add energy and the image would not converge";

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Toml,
    Json,
}

/// Loads a scene file; the format follows the extension (.json → JSON, else TOML).
pub fn load_file(path: &Path) -> Result<Scene, SceneError> {
    super::set::SceneText::read(path)?.load(&[])
}

/// Loads a scene from text. `file` names it in errors; relative mesh paths resolve in `base_dir`.
pub fn load_str(text: &str, file: &str, format: Format, base_dir: Option<&Path>) -> Result<Scene, SceneError> {
    let src = Source { file: file.to_string(), text };
    let root = parse(&src, format == Format::Json)?;
    let top = Table::new(&src, "", &root)?;
    let mut warnings = Vec::new();

    let render = match top.get("render") {
        Some(n) => read_render(&Table::new(&src, "render", n)?)?,
        None => RenderSettings::default(),
    };
    let camera = match top.get("camera") {
        Some(n) => read_camera(&Table::new(&src, "camera", n)?)?,
        None => {
            return Err(src.error(Some(0), "camera", "missing [camera] table (position, look_at and fov are required)"))
        }
    };
    let ambient = match top.get("ambient") {
        Some(n) => read_ambient(&Table::new(&src, "ambient", n)?)?,
        None => Ambient::default(),
    };

    let mut materials = Vec::new();
    for (i, n) in top.array_of_tables("material")?.iter().enumerate() {
        let t = Table::new(&src, format!("material[{i}]"), n)?;
        let m = read_material(&t)?;
        if materials.iter().any(|o: &Material| o.name == m.name) {
            return Err(t.err("name", format!("duplicate material name \"{}\"", m.name)));
        }
        materials.push(m);
    }
    let declared = materials.len();

    let base = base_dir.map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."));
    let mut objects = Vec::new();
    for (i, n) in top.array_of_tables("object")?.iter().enumerate() {
        let t = Table::new(&src, format!("object[{i}]"), n)?;
        objects.push(read_object(&t, &mut materials, declared, &base, &mut warnings)?);
    }
    let mut lights = Vec::new();
    for (i, n) in top.array_of_tables("light")?.iter().enumerate() {
        lights.push(read_light(&Table::new(&src, format!("light[{i}]"), n)?)?);
    }
    top.finish()?;

    let scene = Scene {
        render,
        camera,
        ambient,
        materials,
        declared_materials: declared,
        objects,
        lights,
        source: None,
        warnings,
    };
    if scene.ambient.irradiance == AmbientIrradiance::Auto {
        if let Err(msg) = crate::ambient::check_auto(&scene) {
            let off = root_key_offset(&root, "ambient");
            return Err(src.error(off, "ambient.irradiance", msg));
        }
    }
    Ok(scene)
}

fn root_key_offset(root: &Node, key: &str) -> Option<usize> {
    match &root.val {
        Val::Table(e) => e.iter().find(|(k, _)| k == key).and_then(|(_, n)| match &n.val {
            Val::Table(inner) => inner.iter().find(|(k, _)| k == "irradiance").and_then(|(_, n)| n.offset).or(n.offset),
            _ => n.offset,
        }),
        _ => None,
    }
}

fn read_render(t: &Table) -> Result<RenderSettings, SceneError> {
    let d = RenderSettings::default();
    let engine_name = t.choice("engine", "trace", &Engine::NAMES)?;
    if !IMPLEMENTED_ENGINES.contains(&engine_name.as_str()) {
        let list: Vec<String> = IMPLEMENTED_ENGINES.iter().map(|e| format!("\"{e}\"")).collect();
        return Err(t.err(
            "engine",
            format!(
                "engine \"{engine_name}\" is not available in this version of illum (available: {})",
                list.join(", ")
            ),
        ));
    }
    let r = RenderSettings {
        width: t.int_in("width", d.width as i64, 1, 16384)? as u32,
        height: t.int_in("height", d.height as i64, 1, 16384)? as u32,
        samples: t.int_in("samples", 1, 1, 1 << 20)? as u32,
        engine: Engine::parse(&engine_name).unwrap_or(Engine::Trace),
        convention: Convention::parse(&t.choice("convention", "physical", &Convention::NAMES)?)
            .unwrap_or(Convention::Physical),
        max_depth: t.int_in("max_depth", d.max_depth as i64, 0, 1024)? as u32,
        seed: t.int_in("seed", 0, 0, i64::MAX)? as u64,
        exposure: t.num_in("exposure", Some(0.0), "in -64 ..= 64 (EV)", |x| x.abs() <= 64.0)? as f32,
        tonemap: Tonemap::parse(&t.choice("tonemap", "clamp", &Tonemap::NAMES)?).unwrap_or(Tonemap::Clamp),
        background: t.color("background", Vec3::ZERO)?,
        light_samples: t.int_in("light_samples", d.light_samples as i64, 1, 1 << 16)? as u32,
    };
    t.finish()?;
    if r.engine == Engine::Path && r.convention == Convention::Lecture {
        return Err(t.err("convention", PATH_NEEDS_PHYSICAL));
    }
    Ok(r)
}

fn read_camera(t: &Table) -> Result<Camera, SceneError> {
    let c = Camera {
        position: t.vec3("position", None)?,
        look_at: t.vec3("look_at", None)?,
        up: t.direction("up", Some(Vec3::Y))?,
        fov_deg: t.num_in("fov", None, "in 0 < fov < 180 (degrees)", |x| x > 0.0 && x < 180.0)? as f32,
    };
    t.finish()?;
    let forward = c.look_at - c.position;
    if forward.length() < 1e-12 {
        return Err(t.err("look_at", "must differ from camera.position"));
    }
    if forward.normalize().cross(c.up).length() < 1e-6 {
        return Err(t.err("up", "must not be parallel to the viewing direction (look_at − position)"));
    }
    Ok(c)
}

fn read_ambient(t: &Table) -> Result<Ambient, SceneError> {
    let irradiance = match t.get("irradiance").map(|n| &n.val) {
        None => AmbientIrradiance::Value(0.0),
        Some(Val::Str(s)) if s == "auto" => AmbientIrradiance::Auto,
        Some(Val::Str(s)) => {
            return Err(t.err("irradiance", format!("must be a number (W/m²) or \"auto\", got \"{s}\"")))
        }
        Some(_) => AmbientIrradiance::Value(t.num_in("irradiance", None, "≥ 0 (W/m²)", |x| x >= 0.0)? as f32),
    };
    let occlusion_distance = match t.f64_opt("occlusion_distance")? {
        None => f32::INFINITY,
        Some(a) if a.value > 0.0 => a.value as f32, // +inf (TOML `inf`) means unlimited
        Some(a) => {
            return Err(t.err("occlusion_distance", format!("must be > 0 (or inf for unlimited), got {}", a.value)))
        }
    };
    let a = Ambient {
        irradiance,
        color: t.color("color", Vec3::ONE)?,
        occlusion_samples: t.int_in("occlusion_samples", 0, 0, 1 << 16)? as u32,
        occlusion_distance,
    };
    t.finish()?;
    Ok(a)
}

fn read_material(t: &Table) -> Result<Material, SceneError> {
    let name = t
        .string("name")?
        .ok_or_else(|| t.missing_msg("name", "missing (required): objects refer to materials by name"))?;
    let d = Material::default();
    let diffuse = t.color("diffuse", d.diffuse)?;
    let model = Model::parse(&t.choice("model", "lambert", &Model::NAMES)?).unwrap_or(Model::Lambert);
    let mut shininess = t.num_in("shininess", Some(d.shininess as f64), "≥ 0", |x| x >= 0.0)? as f32;
    // exponent_from = "phong": `shininess` is a Phong exponent, converted by the least-squares
    // lobe fit at normal incidence (crate::fit, cached).
    if t.string("exponent_from")?.is_some() {
        t.choice("exponent_from", "phong", &["phong"])?;
        if model != Model::BlinnPhong {
            return Err(t.err("exponent_from", "applies only to model = \"blinn-phong\""));
        }
        shininess = crate::fit::blinn_from_phong(shininess).map_err(|e| t.err("shininess", e))?;
    }
    let m = Material {
        name,
        model,
        diffuse,
        specular: t.color("specular", d.specular)?,
        shininess,
        ambient: t.color("ambient", diffuse)?,
        mirror: t.color("mirror", Vec3::ZERO)?,
        emission: t.color("emission", Vec3::ZERO)?,
    };
    t.finish()?;
    Ok(m)
}

/// The scale factor(s): a number or three numbers, none zero.
fn read_scale(t: &Table) -> Result<Vec3, SceneError> {
    let s = match t.get("scale").map(|n| &n.val) {
        None => Vec3::ONE,
        Some(Val::Array(_)) => t.vec3("scale", None)?,
        Some(_) => Vec3::splat(t.num("scale", None)? as f32),
    };
    if s.abs().min_element() < 1e-30 {
        return Err(t.err("scale", "must not be zero"));
    }
    Ok(s)
}

fn material_index(
    t: &Table,
    materials: &[Material],
    declared: usize,
    required: bool,
) -> Result<Option<u32>, SceneError> {
    match t.string("material")? {
        Some(name) => match materials[..declared].iter().position(|m| m.name == name) {
            Some(i) => Ok(Some(i as u32)),
            None => {
                let hint = suggest(&name, materials[..declared].iter().map(|m| m.name.as_str()))
                    .map(|s| format!(" (did you mean \"{s}\"?)"))
                    .unwrap_or_default();
                Err(t.err("material", format!("no [[material]] is named \"{name}\"{hint}")))
            }
        },
        None if required => Err(t.missing_msg("material", "missing (required): the name of a [[material]]")),
        None => Ok(None),
    }
}

fn read_object(
    t: &Table,
    materials: &mut Vec<Material>,
    declared: usize,
    base: &Path,
    warnings: &mut Vec<String>,
) -> Result<Object, SceneError> {
    const TYPES: [&str; 4] = ["sphere", "plane", "quad", "mesh"];
    if !t.has("type") {
        return Err(t.missing_msg("type", "missing (required): one of \"sphere\", \"plane\", \"quad\", \"mesh\""));
    }
    let ty = t.choice("type", "sphere", &TYPES)?;
    let translate = t.vec3("translate", Some(Vec3::ZERO))?;
    let rotate = t.vec3("rotate", Some(Vec3::ZERO))?;
    let scale = read_scale(t)?;
    let flip = t.bool("flip", false)?;
    let m = world_from_object(translate, rotate, scale);
    let linear = Mat3::from_mat4(m);
    let normal_m = linear.inverse().transpose();
    let (shape, material) = match ty.as_str() {
        "sphere" => {
            let mat = material_index(t, materials, declared, true)?.unwrap_or(0);
            let center = t.vec3("center", Some(Vec3::ZERO))?;
            let radius = t.num_in("radius", Some(1.0), "> 0", |x| x > 0.0)? as f32;
            let a = scale.abs();
            if (a.max_element() - a.min_element()) > 1e-6 * a.max_element() {
                return Err(t.err("scale", "a sphere takes a uniform scale (one number)"));
            }
            (Shape::Sphere { center: m.transform_point3(center), radius: radius * a.x }, mat)
        }
        "plane" => {
            let mat = material_index(t, materials, declared, true)?.unwrap_or(0);
            let point = t.vec3("point", Some(Vec3::ZERO))?;
            let normal = t.direction("normal", None)?;
            let n = normal_m * normal;
            // Keep an already-unit normal bit for bit (saved scenes round-trip exactly).
            let n = if (n.length() - 1.0).abs() < 1e-6 { n } else { n.normalize() };
            (Shape::Plane { point: m.transform_point3(point), normal: n }, mat)
        }
        "quad" => {
            let mat = material_index(t, materials, declared, true)?.unwrap_or(0);
            let corner = t.vec3("corner", None)?;
            let edge1 = t.vec3("edge1", None)?;
            let edge2 = t.vec3("edge2", None)?;
            let (e1, e2) = (linear * edge1, linear * edge2);
            if !(e1.cross(e2).length() > 1e-12 * e1.length().max(e2.length()).powi(2)) || e1.length() == 0.0 {
                return Err(t.err("edge2", "edge1 and edge2 must be non-zero and not parallel (the quad has no area)"));
            }
            (Shape::Quad { corner: m.transform_point3(corner), edge1: e1, edge2: e2 }, mat)
        }
        _ => {
            let over = material_index(t, materials, declared, false)?;
            let file = t
                .string("file")?
                .ok_or_else(|| t.missing_msg("file", "missing (required): path of an .obj, .gltf or .glb file"))?;
            let smooth = t.bool("smooth", true)?;
            let path = base.join(&file);
            let opts = obj::MeshOptions { smooth, world_from_object: m, material_override: over };
            let mut mesh: Mesh = if super::gltf::is_gltf(&path) {
                super::gltf::load(&path, &opts, materials, warnings)
            } else {
                obj::load(&path, &opts, materials, warnings)
            }
            .map_err(|e| t.err("file", e))?;
            mesh.source = Some(super::MeshSource {
                file,
                smooth,
                translate,
                rotate,
                scale,
                material: over.map(|i| materials[i as usize].name.clone()),
            });
            (Shape::Mesh(Arc::new(mesh)), over.unwrap_or(0))
        }
    };
    t.finish()?;
    Ok(Object { shape, material, flip })
}

fn read_light(t: &Table) -> Result<Light, SceneError> {
    const TYPES: [&str; 3] = ["point", "directional", "spot"];
    if !t.has("type") {
        return Err(t.missing_msg("type", "missing (required): one of \"point\", \"directional\", \"spot\""));
    }
    let ty = t.choice("type", "point", &TYPES)?;
    let power = |t: &Table| t.num_in("power", None, "≥ 0 (watts)", |x| x >= 0.0).map(|x| x as f32);
    let kind = match ty.as_str() {
        "point" => LightKind::Point { position: t.vec3("position", None)?, power: power(t)? },
        "directional" => LightKind::Directional {
            direction: t.direction("direction", None)?,
            irradiance: t.num_in("irradiance", None, "≥ 0 (W/m²)", |x| x >= 0.0)? as f32,
        },
        _ => {
            let cutoff =
                t.num_in("cutoff", None, "in 0 < cutoff < 90 (degrees, half-angle)", |x| x > 0.0 && x < 90.0)?;
            let falloff_name = t.choice("falloff", "warn", &["warn", "smooth"])?;
            let falloff = if falloff_name == "smooth" {
                let inner =
                    t.num_in("inner", Some(0.75 * cutoff), &format!("in 0 ..< cutoff = {cutoff} (degrees)"), |x| {
                        (0.0..cutoff).contains(&x)
                    })?;
                Falloff::Smooth { inner: inner.to_radians() as f32 } // f64 first: exact round trip
            } else {
                if t.has("inner") {
                    return Err(t.err("inner", "applies only with falloff = \"smooth\""));
                }
                Falloff::Warn
            };
            LightKind::Spot {
                position: t.vec3("position", None)?,
                direction: t.direction("direction", None)?,
                cutoff: cutoff.to_radians() as f32,
                exponent: t.num_in("exponent", Some(0.0), "≥ 0", |x| x >= 0.0)? as f32,
                power: power(t)?,
                falloff,
            }
        }
    };
    // glTF's KHR_lights_punctual range, for point and spot lights (docs/scene-format.md).
    let range = if t.has("range") {
        if matches!(kind, LightKind::Directional { .. }) {
            return Err(t.err("range", "applies only to point and spot lights"));
        }
        Some(t.num_in("range", None, "> 0 (scene units)", |x| x > 0.0 && x.is_finite())? as f32)
    } else {
        None
    };
    let l = Light { kind, color: t.color("color", Vec3::ONE)?, shadows: t.bool("shadows", true)?, range };
    t.finish()?;
    Ok(l)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every ```toml block of docs/scene-format.md is a complete scene that loads.
    #[test]
    fn docs_examples_parse() {
        let doc = include_str!("../../../../docs/scene-format.md");
        let mut n = 0;
        for (k, block) in doc.split("```toml\n").skip(1).enumerate() {
            let text = block.split("```").next().unwrap_or("");
            load_str(text, &format!("docs/scene-format.md[block {k}]"), Format::Toml, None)
                .unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
        assert!(n >= 2, "only {n} examples found");
    }

    #[test]
    fn defaults_follow_the_spec_notes() {
        let s = load_str(
            "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n[[material]]\nname = \"m\"\n[[light]]\ntype = \"spot\"\nposition = [0, 1, 0]\ndirection = [0, -1, 0]\ncutoff = 40\nfalloff = \"smooth\"\npower = 1\n[ambient]\nocclusion_distance = inf\n",
            "t.toml",
            Format::Toml,
            None,
        )
        .unwrap();
        let m = &s.materials[0];
        assert_eq!(m.model, Model::Lambert);
        assert_eq!(m.ambient, m.diffuse);
        assert_eq!(s.camera.up, Vec3::Y);
        assert_eq!(s.ambient.color, Vec3::ONE);
        assert_eq!(s.ambient.occlusion_distance, f32::INFINITY);
        match s.lights[0].kind {
            LightKind::Spot { falloff: Falloff::Smooth { inner }, exponent, .. } => {
                assert!((inner - 30f32.to_radians()).abs() < 1e-6);
                assert_eq!(exponent, 0.0);
            }
            ref k => panic!("{k:?}"),
        }
    }

    #[test]
    fn exponent_from_phong_converts_shininess_with_the_fit() {
        let base = "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n[[material]]\nname = \"m\"\nshininess = 32\nexponent_from = \"phong\"\n";
        let s = load_str(&format!("{base}model = \"blinn-phong\"\n"), "t.toml", Format::Toml, None).unwrap();
        let want = crate::fit::fit(32.0, 0.0).unwrap().blinn as f32;
        assert_eq!(s.materials[0].shininess, want);
        let e = load_str(&format!("{base}model = \"phong\"\n"), "t.toml", Format::Toml, None).unwrap_err().to_string();
        assert!(e.contains("t.toml:8: material[0].exponent_from: applies only to model = \"blinn-phong\""), "{e}");
    }

    #[test]
    fn transforms_apply_scale_then_rotations_xyz_then_translation() {
        let s = load_str(
            "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n[[material]]\nname = \"m\"\n[[object]]\ntype = \"sphere\"\ncenter = [1, 0, 0]\nradius = 1\nscale = 2\nrotate = [0, 90, 0]\ntranslate = [0, 1, 0]\nmaterial = \"m\"\n",
            "t.toml",
            Format::Toml,
            None,
        )
        .unwrap();
        match s.objects[0].shape {
            Shape::Sphere { center, radius } => {
                // (1,0,0) ·2 → (2,0,0), 90° about Y → (0,0,−2), +Y → (0,1,−2)
                assert!((center - Vec3::new(0.0, 1.0, -2.0)).length() < 1e-5, "{center}");
                assert_eq!(radius, 2.0);
            }
            ref o => panic!("{o:?}"),
        }
    }
}
