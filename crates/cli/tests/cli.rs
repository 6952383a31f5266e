//! The `illum` binary as a user meets it: bad input gives a clear error naming file, line and
//! key with a non-zero exit code and no panic; good input renders.

use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::TempDir;

fn illum(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_illum")).args(args).current_dir(dir).output().expect("run illum")
}

fn tmpdir(name: &str) -> TempDir {
    TempDir::new(&format!("cli-{name}"))
}

const BASE: &str = r#"[render]
width = 32
height = 24

[camera]
position = [0, 1, 5]
look_at = [0, 0, 0]
fov = 45

[[material]]
name = "m"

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

/// (name, scene text, what stderr must contain)
fn bad_cases() -> Vec<(&'static str, String, &'static str)> {
    vec![
        ("malformed", "[render\nwidth = 3\n".to_string(), "malformed.toml:1: invalid TOML"),
        ("unknown-key", BASE.replace("power = 100", "power = 100\npowr = 3"), "unknown-key.toml:23: light[0].powr: unknown key (did you mean `power`?)"),
        ("typo-required", BASE.replace("power = 100", "pwer = 100"), "typo-required.toml:22: light[0].pwer: unknown key (did you mean `power`?)"),
        ("wrong-type", BASE.replace("radius = 1", "radius = \"big\""), "wrong-type.toml:16: object[0].radius: expected a number, got a string"),
        ("negative-power", BASE.replace("power = 100", "power = -5"), "negative-power.toml:22: light[0].power: must be ≥ 0 (watts), got -5"),
        ("zero-direction", format!("{BASE}\n[[light]]\ntype = \"directional\"\ndirection = [0, 0, 0]\nirradiance = 1\n"), "zero-direction.toml:26: light[1].direction: must be a non-zero direction"),
        ("cutoff-90", format!("{BASE}\n[[light]]\ntype = \"spot\"\nposition = [0, 3, 0]\ndirection = [0, -1, 0]\ncutoff = 90\npower = 1\n"), "cutoff-90.toml:28: light[1].cutoff: must be in 0 < cutoff < 90"),
        ("missing-mesh", format!("{BASE}\n[[object]]\ntype = \"mesh\"\nfile = \"nowhere.obj\"\n"), "missing-mesh.toml:26: object[1].file: mesh file not found"),
        ("nan", BASE.replace("radius = 1", "radius = nan"), "nan.toml:16: object[0].radius: must be a number, got NaN"),
        ("fov-180", BASE.replace("fov = 45", "fov = 180"), "fov-180.toml:8: camera.fov: must be in 0 < fov < 180"),
        ("bad-material", BASE.replace("material = \"m\"", "material = \"n\""), "bad-material.toml:17: object[0].material: no [[material]] is named \"n\""),
        ("bad-model", BASE.replace("name = \"m\"", "name = \"m\"\nmodel = \"fong\""), "bad-model.toml:12: material[0].model: must be one of"),
        ("width-zero", BASE.replace("width = 32", "width = 0"), "width-zero.toml:2: render.width: must be in 1 ..= 16384, got 0"),
    ]
}

#[test]
fn bad_input_is_a_clear_error_naming_file_line_and_key() {
    let dir = tmpdir("bad");
    for (name, text, want) in bad_cases() {
        let file = format!("{name}.toml");
        std::fs::write(dir.join(&file), text).unwrap();
        for cmd in ["render", "check"] {
            let out = illum(&[cmd, &file, "-o", "out.png"][..if cmd == "check" { 2 } else { 4 }], &dir);
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{name}: {cmd} succeeded");
            assert_eq!(out.status.code(), Some(1), "{name}: {err}");
            assert!(err.contains(want), "{name} ({cmd}): stderr\n{err}\nshould contain\n{want}");
            assert!(!err.contains("panicked"), "{name}: {err}");
        }
    }
    assert!(!dir.join("out.png").exists(), "a failed render wrote an image");
}

#[test]
fn json_scenes_are_accepted_and_their_errors_name_the_key() {
    let dir = tmpdir("json");
    let good = r#"{"render": {"width": 8, "height": 8}, "camera": {"position": [0, 0, 5], "look_at": [0, 0, 0], "fov": 40},
        "material": [{"name": "m"}], "object": [{"type": "sphere", "radius": 1, "material": "m"}],
        "light": [{"type": "point", "position": [0, 0, 5], "power": 10}]}"#;
    std::fs::write(dir.join("s.json"), good).unwrap();
    let out = illum(&["render", "s.json", "-o", "s.png"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::write(dir.join("b.json"), good.replace("\"power\": 10", "\"power\": -1")).unwrap();
    let out = illum(&["check", "b.json"], &dir);
    assert!(String::from_utf8_lossy(&out.stderr).contains("b.json: light[0].power: must be ≥ 0"));
}

#[test]
fn failed_render_leaves_existing_output_untouched() {
    let dir = tmpdir("keep");
    std::fs::write(dir.join("out.png"), b"precious").unwrap();
    std::fs::write(dir.join("bad.toml"), BASE.replace("power = 100", "power = -1")).unwrap();
    let out = illum(&["render", "bad.toml", "-o", "out.png"], &dir);
    assert!(!out.status.success());
    assert_eq!(std::fs::read(dir.join("out.png")).unwrap(), b"precious");
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 2, "temporary files left behind: {names:?}");
}

#[test]
fn render_writes_png_and_exr_and_prints_one_summary_line() {
    let dir = tmpdir("render");
    std::fs::write(dir.join("s.toml"), BASE).unwrap();
    for out_name in ["a.png", "a.exr"] {
        let out =
            illum(&["render", "s.toml", "-o", out_name, "--width", "40", "--samples", "2", "--threads", "1"], &dir);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("40×24") && err.contains("rays/s"), "{err}");
        assert!(std::fs::metadata(dir.join(out_name)).unwrap().len() > 0);
    }
    let img = illum_core::image::load(&dir.join("a.png")).unwrap();
    assert_eq!((img.width, img.height), (40, 24));
}

#[test]
fn bench_json_has_the_documented_keys() {
    // A tiny scene (a sphere and a mesh-free frame): the keys scripts compare runs by.
    let dir = tmpdir("bench");
    std::fs::write(dir.join("s.toml"), BASE).unwrap();
    let out = illum(&["bench", "--scene", "s.toml", "--threads", "1", "--runs", "5", "--json", "--no-baseline"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("{e}: {text}"));
    for key in [
        "triangles",
        "build_s",
        "bvh_bytes_per_tri",
        "primary_mrays",
        "shadow_mrays",
        "ao_mrays",
        "render_s",
        "threads",
        "primary_hits_only_mrays",
    ] {
        assert!(v.get(key).is_some_and(|x| x.is_number()), "{key} missing or not a number: {text}");
    }
    assert_eq!(v["threads"], 1, "{text}");
    assert!(v["primary_mrays"].as_f64().unwrap() > 0.0 && v["render_s"].as_f64().unwrap() > 0.0, "{text}");
}

#[test]
fn default_render_is_the_spheres_demo_to_illum_png() {
    let dir = tmpdir("default");
    let out = illum(&["render", "--width", "64", "--height", "36", "--samples", "1"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(dir.join("illum.png").is_file());
}

#[test]
fn demo_writes_a_scene_that_renders_and_checks() {
    let dir = tmpdir("demo");
    let list = illum(&["demo", "--list"], &dir);
    let text = String::from_utf8_lossy(&list.stdout);
    for name in ["spheres", "lecture", "cornell"] {
        assert!(text.contains(name), "{text}");
        let out = illum(&["demo", name, "-o", "d.toml"], &dir);
        assert!(out.status.success());
        let check = illum(&["check", "d.toml"], &dir);
        assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stderr));
        assert!(String::from_utf8_lossy(&check.stdout).contains("lights:"));
    }
    let out = illum(&["demo", "nope"], &dir);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn unknown_engine_is_refused_clearly() {
    // trace, path and raster are all implemented now: an unknown name is what is refused.
    let dir = tmpdir("engine");
    std::fs::write(dir.join("s.toml"), BASE.replace("height = 24", "height = 24\nengine = \"warp\"")).unwrap();
    let out = illum(&["render", "s.toml"], &dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(err.contains("s.toml:4: render.engine:"), "{err}");
}

#[test]
fn path_engine_renders_and_refuses_the_lecture_convention() {
    let dir = tmpdir("path");
    std::fs::write(dir.join("s.toml"), BASE).unwrap();
    let out = illum(&["render", "s.toml", "--engine", "path", "--samples", "2", "-o", "p.png"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(dir.join("p.png").exists());
    let out = illum(&["render", "s.toml", "--engine", "path", "--convention", "lecture"], &dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("physical"));
    std::fs::write(
        dir.join("l.toml"),
        BASE.replace("height = 24", "height = 24\nengine = \"path\"\nconvention = \"lecture\""),
    )
    .unwrap();
    let out = illum(&["render", "l.toml"], &dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(err.contains("l.toml:5: render.convention:") && err.contains("energy"), "{err}");
}

#[test]
fn render_that_does_not_fit_in_memory_is_refused_before_allocating() {
    let dir = tmpdir("mem");
    let out = Command::new(env!("CARGO_BIN_EXE_illum"))
        .args(["render", "--width", "4000", "--height", "4000", "-o", "m.png"])
        .env("ILLUM_MAX_MEMORY", "100000000")
        .current_dir(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("needs about") && err.contains("GiB"), "{err}");
    assert!(!dir.join("m.png").exists());
}

#[test]
fn sigint_stops_the_render_with_status_130_and_keeps_the_old_file() {
    let dir = tmpdir("sigint");
    std::fs::write(dir.join("out.png"), b"old").unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_illum"))
        .args(["render", "--width", "3000", "--height", "3000", "--samples", "64", "-o", "out.png"])
        .current_dir(&dir)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    let sent = std::time::Instant::now();
    Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    let status = child.wait().unwrap();
    // "Within a second": one pixel's work after the flag, plus process exit.
    assert!(sent.elapsed().as_secs_f64() < 1.0, "took {:?}", sent.elapsed());
    assert_eq!(status.code(), Some(130));
    assert_eq!(std::fs::read(dir.join("out.png")).unwrap(), b"old");
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn layers_exr_names_channels_as_blender_does_and_png_writes_one_file_per_layer() {
    let dir = tmpdir("layers");
    let out = illum(&["render", "--width", "40", "--height", "24", "--layers", "-o", "l.exr"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (w, h, chans) = illum_core::image::load_exr_channels(&dir.join("l.exr")).unwrap();
    assert_eq!((w, h), (40, 24));
    let names: Vec<&str> = chans.iter().map(|c| c.0.as_str()).collect();
    for n in
        ["R", "G", "B", "diffuse.R", "specular.G", "ambient.B", "mirror.R", "normal.B", "depth.Y", "shadow.Y", "ao.Y"]
    {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    // R = Σ additive layers' R, per pixel.
    let ch = |n: &str| &chans.iter().find(|c| c.0 == n).unwrap().1;
    for i in 0..(w * h) as usize {
        let sum: f32 =
            ["emission.R", "ambient.R", "diffuse.R", "specular.R", "mirror.R"].iter().map(|n| ch(n)[i]).sum();
        assert!((sum - ch("R")[i]).abs() <= 1e-6 * ch("R")[i].abs().max(1.0));
    }
    let out = illum(&["render", "--width", "40", "--height", "24", "--layers", "-o", "l.png"], &dir);
    assert!(out.status.success());
    for n in ["diffuse", "specular", "ambient", "normal", "depth", "ao", "terms"] {
        assert!(dir.join(format!("l.{n}.png")).is_file(), "l.{n}.png");
    }
}
