//! `illum render --engine raster` and `engine = "raster"` as a user meets them: a PNG/EXR like
//! the CPU engine's, or — where no GPU adapter exists — exit code 1 and a message that says so
//! (the test then prints SKIP). Needs the default `gpu` feature.
#![cfg(feature = "gpu")]

use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::TempDir;

fn illum(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_illum")).args(args).current_dir(dir).output().expect("run illum")
}

fn tmpdir(name: &str) -> TempDir {
    TempDir::new(&format!("cli-raster-{name}"))
}

const SCENE: &str = r#"[render]
width = 32
height = 24
engine = "raster"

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

/// True (after printing SKIP) where the binary reported that no adapter exists.
fn no_adapter(test: &str, out: &Output) -> bool {
    let err = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && err.contains("no GPU adapter found") {
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(!std::env::var("ILLUM_REQUIRE_GPU").is_ok_and(|v| v == "1"), "ILLUM_REQUIRE_GPU=1 but {err}");
        eprintln!("SKIP: {test}: {err}");
        return true;
    }
    false
}

#[test]
fn engine_raster_in_the_scene_file_renders_png_and_exr() {
    let dir = tmpdir("file");
    std::fs::write(dir.join("s.toml"), SCENE).unwrap();
    for out_name in ["r.png", "r.exr"] {
        let out = illum(&["render", "s.toml", "-o", out_name], &dir);
        if no_adapter("engine_raster_in_the_scene_file_renders_png_and_exr", &out) {
            return;
        }
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(String::from_utf8_lossy(&out.stderr).contains("raster"));
        assert!(std::fs::metadata(dir.join(out_name)).map(|m| m.len() > 0).unwrap_or(false));
    }
    // The EXR holds linear radiance: the sphere's centre pixel is lit, the corner is background.
    let img = illum_core::image::load(&dir.join("r.exr")).unwrap();
    assert!(img.get(16, 12).x > 0.0 && img.get(0, 0) == illum_core::glam::Vec3::ZERO);
}

#[test]
fn unsupported_sample_count_is_a_clear_error() {
    let dir = tmpdir("samples");
    std::fs::write(dir.join("s.toml"), SCENE).unwrap();
    let out = illum(&["render", "s.toml", "--samples", "3", "-o", "x.png"], &dir);
    if no_adapter("unsupported_sample_count_is_a_clear_error", &out) {
        return;
    }
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("samples = 3") && !err.contains("panicked"), "{err}");
    assert!(!dir.join("x.png").exists());
}

#[test]
fn raster_layers_write_the_additive_layers_that_sum_to_the_beauty() {
    let dir = tmpdir("layers");
    std::fs::write(dir.join("s.toml"), SCENE).unwrap();
    let out = illum(&["render", "s.toml", "--layers", "-o", "l.exr"], &dir);
    if no_adapter("raster_layers_write_the_additive_layers_that_sum_to_the_beauty", &out) {
        return;
    }
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (w, h, chans) = illum_core::image::load_exr_channels(&dir.join("l.exr")).unwrap();
    let ch = |n: &str| &chans.iter().find(|c| c.0 == n).unwrap_or_else(|| panic!("{n} missing")).1;
    for i in 0..(w * h) as usize {
        let sum: f32 =
            ["emission.R", "ambient.R", "diffuse.R", "specular.R", "mirror.R"].iter().map(|n| ch(n)[i]).sum();
        assert!((sum - ch("R")[i]).abs() <= 1e-6 * ch("R")[i].abs().max(1.0));
    }
    assert!(ch("diffuse.G").iter().any(|&v| v > 0.0), "the lit sphere is in the diffuse layer");
    let out = illum(&["render", "s.toml", "--layers", "-o", "l.png"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for n in ["emission", "ambient", "diffuse", "specular", "mirror", "terms"] {
        assert!(dir.join(format!("l.{n}.png")).is_file(), "l.{n}.png");
    }
}
