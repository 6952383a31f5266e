//! The study tools as a user runs them: `fit`, `compare`, `lobe`, `sheet`, `render --set` and
//! `render model.gltf`, through the `illum` binary.

use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::TempDir;

use illum_core::glam::Vec3;
use illum_core::image::{self, Image};
use illum_core::tonemap::Tonemap;

fn illum(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_illum")).args(args).current_dir(dir).output().expect("run illum")
}

fn tmpdir(name: &str) -> TempDir {
    TempDir::new(&format!("tools-{name}"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

const SCENE: &str = r#"[render]
width = 32
height = 24

[camera]
position = [0, 1, 5]
look_at = [0, 0, 0]
fov = 45

[[material]]
name = "m"
model = "phong"
specular = [0.4, 0.4, 0.4]
shininess = 16

[[object]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "m"

[[light]]
type = "point"
position = [2, 3, 4]
power = 100
"#;

/// One triangle with normals, its buffer inline (base64 of 3 positions, 3 normals, u16 indices).
const GLTF: &str = r#"{
  "asset": {"version": "2.0"},
  "scenes": [{"nodes": [0]}],
  "nodes": [{"mesh": 0, "translation": [-0.5, -0.5, 0]}],
  "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2}]}],
  "buffers": [{"byteLength": 80, "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAIA/AAAAAAAAAAAAAIA/AAABAAIAAAA="}],
  "bufferViews": [
    {"buffer": 0, "byteOffset": 0, "byteLength": 36},
    {"buffer": 0, "byteOffset": 36, "byteLength": 36},
    {"buffer": 0, "byteOffset": 72, "byteLength": 6}
  ],
  "accessors": [
    {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
    {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
    {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}
  ]
}"#;

#[test]
fn fit_json_has_exactly_the_issue_keys_in_order() {
    let d = tmpdir("fit");
    let o = illum(&["fit", "--phong", "8", "--incidence", "30", "--json"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    let keys: Vec<&str> =
        ["\"phong\"", "\"incidence\"", "\"blinn\"", "\"residual\"", "\"rule_of_thumb_residual\""].to_vec();
    let pos: Vec<usize> =
        keys.iter().map(|k| text.find(k).unwrap_or_else(|| panic!("{k} missing in {text}"))).collect();
    assert!(pos.windows(2).all(|w| w[0] < w[1]), "{text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["phong"], 8.0);
    assert_eq!(v["incidence"], 30.0);
    assert!(v["blinn"].as_f64().unwrap() > 8.0);
    let bad = illum(&["fit", "--phong", "8", "--incidence", "95"], &d);
    assert!(!bad.status.success() && stderr(&bad).contains("incidence"), "{}", stderr(&bad));
}

#[test]
fn compare_exit_code_follows_max_rmse_and_json_has_the_metrics() {
    let d = tmpdir("compare");
    let mut a = Image::new(16, 12);
    for (k, p) in a.pixels.iter_mut().enumerate() {
        *p = Vec3::splat(k as f32 / 192.0);
    }
    let mut b = a.clone();
    for p in &mut b.pixels {
        *p += Vec3::splat(0.05);
    }
    image::save(&a, &d.join("a.exr"), 0.0, Tonemap::Clamp).unwrap();
    image::save(&b, &d.join("b.exr"), 0.0, Tonemap::Clamp).unwrap();
    image::save(&Image::new(8, 8), &d.join("small.exr"), 0.0, Tonemap::Clamp).unwrap();

    let same = illum(&["compare", "a.exr", "a.exr", "--max-rmse", "0", "--json"], &d);
    assert!(same.status.success(), "{}", stderr(&same));
    let v: serde_json::Value = serde_json::from_slice(&same.stdout).unwrap();
    assert_eq!(v["rmse"], 0.0);
    assert!(v["psnr"].is_null()); // PSNR = ∞
    assert_eq!(v["ssim"], 1.0);
    for k in ["rmse", "psnr", "max_abs", "mean_rel", "ssim"] {
        assert!(v.get(k).is_some(), "{k}");
    }

    let pass = illum(&["compare", "a.exr", "b.exr", "--max-rmse", "0.06", "--heatmap", "diff.png"], &d);
    assert!(pass.status.success(), "{}", stderr(&pass));
    let hm = image::load(&d.join("diff.png")).unwrap();
    assert!(hm.width > 16 && hm.height >= 12, "{}×{}", hm.width, hm.height); // image + scale bar
    let fail = illum(&["compare", "a.exr", "b.exr", "--max-rmse", "0.04"], &d);
    assert_eq!(fail.status.code(), Some(1));
    assert!(stderr(&fail).contains("FAIL: RMSE"), "{}", stderr(&fail));

    let sizes = illum(&["compare", "a.exr", "small.exr"], &d);
    assert_eq!(sizes.status.code(), Some(1));
    assert!(stderr(&sizes).contains("differ in size: A is 16×12, B is 8×8"), "{}", stderr(&sizes));
}

#[test]
fn lobe_writes_png_svg_and_csv() {
    let d = tmpdir("lobe");
    let o = illum(
        &[
            "lobe",
            "--model",
            "phong",
            "--model",
            "blinn-phong",
            "--shininess",
            "16",
            "--incidence",
            "30",
            "-o",
            "l.png",
            "--csv",
            "l.csv",
            "--samples",
            "19",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let png = image::load(&d.join("l.png")).unwrap();
    assert_eq!((png.width, png.height), (900, 560));
    let csv = std::fs::read_to_string(d.join("l.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "view_deg,phong_n16,blinn-phong_n16");
    assert_eq!(lines.len(), 20);
    let o = illum(&["lobe", "--convention", "lecture", "-o", "l.svg"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(d.join("l.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("Phong n=32"), "{}", &svg[..200.min(svg.len())]);
    let bad = illum(&["lobe", "--model", "fong"], &d);
    assert!(!bad.status.success() && stderr(&bad).contains("--model fong"));
}

#[test]
fn sheet_has_the_grid_size_and_render_set_overrides_apply() {
    let d = tmpdir("sheet");
    std::fs::write(d.join("s.toml"), SCENE).unwrap();
    let o = illum(
        &[
            "sheet",
            "s.toml",
            "--vary",
            "materials.0.shininess=4,64,256",
            "--vary",
            "material.0.model=phong,blinn-phong",
            "--cell-width",
            "16",
            "-o",
            "sheet.png",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let s = image::load(&d.join("sheet.png")).unwrap();
    // Cells 16×12 (the scene's 4:3); the width is set by the title line, 8 px padding and
    // labels of 16 px: height = 56 (title + column labels) + 2·12 + 8 + 8.
    assert_eq!(s.height, 56 + 24 + 16);
    assert!(s.width >= 3 * 16 + 2 * 8);

    let r =
        illum(&["render", "s.toml", "--set", "render.width=20", "--set", "materials.0.shininess=2", "-o", "r.png"], &d);
    assert!(r.status.success(), "{}", stderr(&r));
    assert_eq!(image::load(&d.join("r.png")).unwrap().width, 20);
    let bad = illum(&["render", "s.toml", "--set", "lights.3.power=1", "-o", "r.png"], &d);
    assert!(!bad.status.success());
    assert!(stderr(&bad).contains("index 3 is out of range: `light` has 1 entry"), "{}", stderr(&bad));
}

#[test]
fn a_gltf_renders_as_a_scene_and_loads_as_a_mesh_object() {
    let d = tmpdir("gltf");
    std::fs::write(d.join("tri.gltf"), GLTF).unwrap();
    let o = illum(&["render", "tri.gltf", "--width", "32", "--height", "24", "-o", "t.png"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("no KHR_lights_punctual lights"), "{}", stderr(&o));
    let img = image::load(&d.join("t.png")).unwrap();
    // The framing camera looks at the triangle: the centre pixel is lit.
    assert!(img.get(16, 12).max_element() > 0.0);
    let scene =
        SCENE.replace("[[light]]", "[[object]]\ntype = \"mesh\"\nfile = \"tri.gltf\"\nmaterial = \"m\"\n\n[[light]]");
    std::fs::write(d.join("m.toml"), scene).unwrap();
    let c = illum(&["check", "m.toml"], &d);
    assert!(c.status.success(), "{}", stderr(&c));
    assert!(String::from_utf8_lossy(&c.stdout).contains("1 triangles"), "{}", String::from_utf8_lossy(&c.stdout));
}
