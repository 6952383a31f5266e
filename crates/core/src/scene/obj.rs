//! Wavefront OBJ + MTL meshes, through tobj.
//!
//! Faces take the material of the `usemtl` in force where they stand (whatever the `g`/`o`
//! lines say); polygons are split as fans. MTL → illum material:
//! Ka → ambient (Kd when absent), Kd → diffuse, Ks → specular, Ns → shininess, Ke → emission;
//! illum 0, 1 → lambert; 2 → blinn-phong (MTL's highlight is (N·H)^Ns); 3 → blinn-phong with
//! mirror = Ks; 4–10 → as 3, with one warning that transparency and refraction are not
//! modelled. Missing MTL and texture files are warnings, not errors.

use std::path::Path;

use glam::{Mat3, Mat4, Vec3};

use super::Mesh;
use crate::shading::{Material, Model};

pub struct MeshOptions {
    /// Interpolate vertex normals (the file's, or area-weighted ones when it has none).
    pub smooth: bool,
    pub world_from_object: Mat4,
    /// Use this scene material for every face instead of the MTL's.
    pub material_override: Option<u32>,
}

fn mtl_to_material(m: &tobj::Material, prefix: &str, warnings: &mut Vec<String>) -> Material {
    let v = |o: Option<[f32; 3]>, d: Vec3| o.map(Vec3::from).unwrap_or(d).max(Vec3::ZERO);
    let diffuse = v(m.diffuse, Vec3::splat(0.8));
    let specular = v(m.specular, Vec3::ZERO);
    let (model, mirror) = match m.illumination_model {
        Some(0 | 1) => (Model::Lambert, Vec3::ZERO),
        Some(2) => (Model::BlinnPhong, Vec3::ZERO),
        Some(3) => (Model::BlinnPhong, specular),
        Some(k @ 4..=10) => {
            warnings.push(format!(
                "{prefix}: material \"{}\" has illum {k}: transparency and refraction are not modelled; rendered as illum 3 (Blinn-Phong + mirror = Ks)",
                m.name
            ));
            (Model::BlinnPhong, specular)
        }
        Some(k) => {
            warnings.push(format!("{prefix}: material \"{}\" has unknown illum {k}; rendered as illum 2", m.name));
            (Model::BlinnPhong, Vec3::ZERO)
        }
        None if specular.max_element() > 0.0 => (Model::BlinnPhong, Vec3::ZERO),
        None => (Model::Lambert, Vec3::ZERO),
    };
    let textures =
        [&m.ambient_texture, &m.diffuse_texture, &m.specular_texture, &m.normal_texture, &m.shininess_texture];
    if let Some(tex) = textures.iter().find_map(|t| t.as_ref()) {
        warnings.push(format!(
            "{prefix}: material \"{}\" uses texture \"{tex}\": textures are not supported yet, flat colours used",
            m.name
        ));
    }
    Material {
        name: format!("{prefix}:{}", m.name),
        model,
        diffuse,
        specular,
        shininess: m.shininess.filter(|s| s.is_finite()).unwrap_or(32.0).max(0.0),
        ambient: v(m.ambient, diffuse),
        mirror,
        emission: v(m.emissive, Vec3::ZERO),
    }
}

/// The 1-based line of the first `v` line with a non-finite coordinate.
fn first_bad_vertex_line(path: &Path) -> Option<usize> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines()
        .position(|l| {
            let mut w = l.split_whitespace();
            w.next() == Some("v") && w.take(3).any(|x| x.parse::<f32>().map_or(true, |f| !f.is_finite()))
        })
        .map(|i| i + 1)
}

/// Checks every face index against the vertex, texture-coordinate and normal counts seen so
/// far (OBJ indices are 1-based, negative ones relative to the end), naming the OBJ line of
/// the first bad one. tobj trusts them (an out-of-range relative index overflows inside it),
/// so they are checked before it runs.
fn check_face_indices(path: &Path, text: &str) -> Result<(), String> {
    let (mut nv, mut nt, mut nn) = (0i64, 0i64, 0i64);
    for (i, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => nv += 1,
            Some("vt") => nt += 1,
            Some("vn") => nn += 1,
            Some("f") | Some("l") => {
                for vert in w {
                    for (k, part) in vert.split('/').enumerate() {
                        if part.is_empty() {
                            continue;
                        }
                        let count = [nv, nt, nn].get(k).copied().unwrap_or(0);
                        let what = ["vertex", "texture coordinate", "normal"].get(k).copied().unwrap_or("index");
                        let ok = match part.parse::<i64>() {
                            Ok(x) => (x >= 1 && x <= count) || (x < 0 && x >= -count),
                            Err(_) => false,
                        };
                        if !ok {
                            return Err(format!(
                                "{}:{}: face {what} index {part} is out of range ({count} defined before this line)",
                                path.display(),
                                i + 1
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Loads an OBJ into world space. New materials from its MTL are appended to `materials`.
pub fn load(
    path: &Path,
    opts: &MeshOptions,
    materials: &mut Vec<Material>,
    warnings: &mut Vec<String>,
) -> Result<Mesh, String> {
    if !path.is_file() {
        return Err(format!("mesh file not found: {}", path.display()));
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "obj" {
        return Err(format!("unsupported mesh format \".{ext}\" (supported: .obj, .gltf, .glb)"));
    }
    let text = std::fs::read(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    check_face_indices(path, &String::from_utf8_lossy(&text))?;
    let lo = tobj::LoadOptions { triangulate: true, single_index: true, ignore_points: true, ignore_lines: true };
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    // tobj indexes its arrays with the file's face indices; a malformed file must not take
    // the process down, so a panic inside it becomes an error naming the file.
    let result = std::panic::catch_unwind(|| tobj::load_obj(path, &lo));
    let (models, mtls) = match result {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => return Err(format!("{}: cannot parse OBJ: {e}", path.display())),
        Err(_) => return Err(format!("{}: malformed OBJ (face indices out of range?)", path.display())),
    };
    let mtls = match mtls {
        Ok(m) => m,
        Err(e) => {
            warnings.push(format!("{}: materials not loaded ({e}); using the default material", path.display()));
            Vec::new()
        }
    };
    let first_new = materials.len() as u32;
    if opts.material_override.is_none() {
        for m in &mtls {
            let mat = mtl_to_material(m, &name, warnings);
            materials.push(mat);
        }
    }
    let mut default_mat: Option<u32> = None;

    let mut mesh = Mesh::default();
    let normal_m = Mat3::from_mat4(opts.world_from_object).inverse().transpose();
    let mut have_normals = true;
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u32;
        let nv = m.positions.len() / 3;
        for p in m.positions.chunks_exact(3) {
            mesh.positions.push(opts.world_from_object.transform_point3(Vec3::new(p[0], p[1], p[2])));
        }
        if m.normals.len() == m.positions.len() && !m.normals.is_empty() {
            for n in m.normals.chunks_exact(3) {
                let n = normal_m * Vec3::new(n[0], n[1], n[2]);
                // Missing or zero-length normals fall back to the geometric normal (ZERO marks it).
                mesh.normals.push(n.try_normalize().unwrap_or(Vec3::ZERO));
            }
        } else {
            have_normals = false;
            mesh.normals.extend(std::iter::repeat_n(Vec3::ZERO, nv));
        }
        let mat = match (opts.material_override, m.material_id) {
            (Some(o), _) => o,
            (None, Some(id)) if id < mtls.len() => first_new + id as u32,
            _ => *default_mat.get_or_insert_with(|| {
                materials.push(Material { name: format!("{name}:default"), ..Material::default() });
                materials.len() as u32 - 1
            }),
        };
        for tri in m.indices.chunks_exact(3) {
            if tri.iter().any(|&i| i as usize >= nv) {
                return Err(format!("{}: face index out of range in object \"{}\"", path.display(), model.name));
            }
            mesh.triangles.push([base + tri[0], base + tri[1], base + tri[2]]);
            mesh.materials.push(mat);
        }
    }
    if mesh.positions.iter().any(|p| !p.is_finite()) {
        let at = first_bad_vertex_line(path).map(|l| format!(":{l}")).unwrap_or_default();
        return Err(format!("{}{at}: vertex with a NaN or infinite coordinate", path.display()));
    }
    if mesh.triangles.is_empty() {
        warnings.push(format!("{}: the mesh has no faces", path.display()));
    }
    if !opts.smooth {
        mesh.normals.clear();
    } else if !have_normals {
        compute_vertex_normals(&mut mesh);
    }
    Ok(mesh)
}

/// Area-weighted vertex normals (the cross product's length is twice the area), for meshes
/// without normals that ask for smooth shading. Vertices of zero-area fans keep ZERO, which the
/// engines read as "use the geometric normal".
pub fn compute_vertex_normals(mesh: &mut Mesh) {
    let mut acc = vec![Vec3::ZERO; mesh.positions.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        let n = (b - a).cross(c - a);
        if n.is_finite() {
            for &i in t {
                acc[i as usize] += n;
            }
        }
    }
    mesh.normals = acc.into_iter().map(|n| n.try_normalize().unwrap_or(Vec3::ZERO)).collect();
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cornell() -> Option<std::path::PathBuf> {
        let p =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes/cornell-box/CornellBox-Original.obj");
        if p.is_file() {
            Some(p)
        } else {
            eprintln!("SKIP: {} is absent", p.display());
            None
        }
    }

    /// Found by fuzzing (fuzz/artifacts/obj): a relative normal index that overflowed in tobj.
    #[test]
    fn out_of_range_face_indices_are_an_error_naming_the_line() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz-obj-index-overflow.obj");
        let opts = MeshOptions { smooth: true, world_from_object: Mat4::IDENTITY, material_override: None };
        let err = load(&p, &opts, &mut Vec::new(), &mut Vec::new()).unwrap_err();
        assert!(err.contains("fuzz-obj-index-overflow.obj:7: face normal index -3 is out of range"), "{err}");
        let dir = std::env::temp_dir().join(format!("illum-obj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (text, want) in [
            ("v 0 0 0\nv 1 0 0\nf 1 2 3\n", ":3: face vertex index 3"),
            ("v 0 0 0\nf 1 -2 1\n", ":2: face vertex index -2"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2 3\n", "texture coordinate index 1"),
            ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", ":2: vertex with a NaN"),
        ] {
            let f = dir.join("t.obj");
            std::fs::write(&f, text).unwrap();
            let err = load(&f, &opts, &mut Vec::new(), &mut Vec::new()).unwrap_err();
            assert!(err.contains(want), "{text:?}: {err}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn cornell_box_loads_with_its_materials() {
        let Some(path) = cornell() else { return };
        let mut mats = Vec::new();
        let mut warn = Vec::new();
        let opts = MeshOptions { smooth: false, world_from_object: Mat4::IDENTITY, material_override: None };
        let mesh = load(&path, &opts, &mut mats, &mut warn).unwrap();
        assert!(mesh.triangles.len() >= 30, "{} triangles", mesh.triangles.len());
        let by_name = |n: &str| mats.iter().position(|m| m.name.ends_with(n)).unwrap() as u32;
        let light = &mats[by_name(":light") as usize];
        assert_eq!(light.emission, Vec3::new(17.0, 12.0, 4.0));
        let left = &mats[by_name(":leftWall") as usize];
        assert_eq!(left.diffuse, Vec3::new(0.63, 0.065, 0.05));
        assert_eq!(left.model, Model::BlinnPhong);
        // Every face of the red wall lies in the plane x ≈ −1 (the box is not a perfect cube).
        let red = by_name(":leftWall");
        let mut n_red = 0;
        for (i, &m) in mesh.materials.iter().enumerate() {
            if m == red {
                n_red += 1;
                for p in mesh.triangle(i) {
                    assert!((p.x + 1.0).abs() < 0.03, "{p}");
                }
            }
        }
        assert_eq!(n_red, 2);
        // The emitter is the small quad just under the ceiling (y ≈ 1.98).
        let lm = by_name(":light");
        let light_tris: Vec<usize> = (0..mesh.triangles.len()).filter(|&i| mesh.materials[i] == lm).collect();
        assert_eq!(light_tris.len(), 2);
        for i in light_tris {
            for p in mesh.triangle(i) {
                assert!(p.y > 1.9, "{p}");
            }
        }
    }
}
