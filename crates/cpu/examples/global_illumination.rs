//! Renders the `global` demo four ways at 512×512 (local only, + constant ambient, + auto
//! ambient with AO, path traced), prints each render time, writes 256×256 PNGs (2×2 box
//! filtered in linear radiance) for docs/global-illumination.md, and measures the relative
//! error of the auto-ambient term against the path tracer's mean indirect radiance.
//!
//! ```text
//! cargo run --release -p illum-cpu --example global_illumination -- docs/img [path spp]
//! ```

use std::path::PathBuf;

use glam::{DVec3, Vec3};
use illum_core::image::{save, Image};
use illum_core::scene::{AmbientIrradiance, Engine, Scene};
use illum_cpu::{render, RenderOptions, World};

fn run(name: &str, s: &Scene) -> Image {
    let w = World::new(s);
    let out = render(s, &w, &RenderOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
    eprintln!(
        "{name:<28} {}×{} {:>5} {:>4} spp: {:8.2} s  ({:.2} M rays/s, {} threads)",
        s.render.width,
        s.render.height,
        s.render.engine.name(),
        s.render.samples,
        out.seconds,
        out.rays as f64 / out.seconds / 1e6,
        out.threads
    );
    out.image
}

fn mean(img: &Image) -> DVec3 {
    let mut m = DVec3::ZERO;
    for y in 0..img.height {
        for x in 0..img.width {
            m += img.get(x, y).as_dvec3();
        }
    }
    m / (img.width as f64 * img.height as f64)
}

fn half(img: &Image) -> Image {
    let mut o = Image::new(img.width / 2, img.height / 2);
    for y in 0..o.height {
        for x in 0..o.width {
            let s = img.get(2 * x, 2 * y)
                + img.get(2 * x + 1, 2 * y)
                + img.get(2 * x, 2 * y + 1)
                + img.get(2 * x + 1, 2 * y + 1);
            o.set(x, y, s * 0.25);
        }
    }
    o
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = PathBuf::from(args.get(1).map(String::as_str).unwrap_or("docs/img"));
    let spp: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(256);
    std::fs::create_dir_all(&dir).expect("create output folder");
    let base = illum_core::demo::load("global").unwrap_or_else(|e| panic!("{e}"));
    let (ex, tm) = (base.render.exposure, base.render.tonemap);
    let write = |img: &Image, file: &str| save(&half(img), &dir.join(file), ex, tm).expect("write png");

    // 1. local only
    let mut local = base.clone();
    local.ambient.irradiance = AmbientIrradiance::Value(0.0);
    local.ambient.occlusion_samples = 0;
    let img_local = run("1 local only", &local);
    write(&img_local, "global-1-local.png");
    // 2. + constant ambient
    let mut constant = local.clone();
    constant.ambient.irradiance = AmbientIrradiance::Value(0.5);
    let img_const = run("2 + constant ambient 0.5", &constant);
    write(&img_const, "global-2-constant-ambient.png");
    // 3. + auto ambient with AO (the demo as shipped)
    let img_auto = run("3 + auto ambient, AO", &base);
    write(&img_auto, "global-3-auto-ambient-ao.png");
    // 4. path traced
    let mut path = base.clone();
    path.render.engine = Engine::Path;
    path.render.samples = spp;
    let img_path = run("4 path traced", &path);
    write(&img_path, "global-4-path.png");

    // The auto-ambient term alone, (ρa/π)·E_a·C_a without AO: the same trace with and without
    // it (no AO, so both consume the same random numbers and differ by the term exactly).
    let mut auto_no_ao = base.clone();
    auto_no_ao.ambient.occlusion_samples = 0;
    let amb = mean(&run("  auto ambient, no AO", &auto_no_ao)) - mean(&img_local);
    // Indirect radiance of the path tracer: all bounces minus direct light only.
    let mut deep = path.clone();
    deep.render.max_depth = 256; // Russian roulette ends the paths; no truncation bias left
    let full = mean(&run("  path, 256 bounces", &deep));
    let mut direct = path.clone();
    direct.render.max_depth = 1;
    let dir_mean = mean(&run("  path, direct only", &direct));
    let indirect = full - dir_mean;
    let rel = (amb - indirect) / indirect;
    let luma = |c: DVec3| 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z;
    let e_a: Vec3 = illum_core::ambient::irradiance(&base);
    println!("E_a (auto) = [{:.4}, {:.4}, {:.4}] W/m²", e_a.x, e_a.y, e_a.z);
    println!("mean auto-ambient radiance (ρa/π)·E_a  = [{:.5}, {:.5}, {:.5}]", amb.x, amb.y, amb.z);
    println!("mean path indirect radiance            = [{:.5}, {:.5}, {:.5}]", indirect.x, indirect.y, indirect.z);
    println!("relative error per channel             = [{:+.3}, {:+.3}, {:+.3}]", rel.x, rel.y, rel.z);
    println!("relative error of the luminance        = {:+.3}", (luma(amb) - luma(indirect)) / luma(indirect));
}
