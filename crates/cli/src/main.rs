//! `illum`: the command-line front end. Subcommands: render, check, demo, bench, and the study
//! tools lobe, fit, compare, sheet, and the interactive viewer view.

mod cmd_bench;
mod cmd_check;
mod cmd_compare;
mod cmd_demo;
mod cmd_fit;
mod cmd_lobe;
mod cmd_render;
mod cmd_sheet;
mod cmd_view;
mod font;
mod layers_out;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "illum",
    version,
    about = "A renderer of the classic illumination models, exact to the textbook",
    long_about = "illum renders the lecture's illumination models — Lambert, Phong, Blinn-Phong, ambient; \
point, directional and spot lights; colour, shadows and mirror reflection — in two conventions: \
`physical` (energy-normalised BRDFs, Φ in watts, E = Φ/4πr², radiance out) and `lecture` (the \
slides' equations term by term).\n\nQuick start:\n  illum render                      # the built-in `spheres` demo → illum.png\n  \
illum demo spheres -o my.toml     # write a built-in scene to edit\n  illum render my.toml -o out.exr   # linear radiance\n  \
illum check my.toml               # validate and summarise a scene\n  illum view my.toml                # interactive viewer (GPU), edit materials and lights live\n\nScene files are TOML (or JSON with the same schema); see docs/scene-format.md."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to an image (.png tone-mapped sRGB, .exr linear radiance)
    Render(cmd_render::Args),
    /// Validate a scene file and print a summary (objects, triangles, lights, ambient)
    Check(cmd_check::Args),
    /// List the built-in scenes, or write one out as a TOML file to edit
    Demo(cmd_demo::Args),
    /// Benchmark BVH build and ray throughput (primary, shadow, AO) against obvhs
    Bench(cmd_bench::Args),
    /// Plot BRDF lobes in the plane of incidence (polar plot, .png or .svg; --csv for the values)
    Lobe(cmd_lobe::Args),
    /// Fit the Blinn-Phong exponent that best matches a Phong lobe (least squares, cos-weighted)
    Fit(cmd_fit::Args),
    /// Compare two images: RMSE, PSNR, max abs, mean relative error, SSIM; heat map; pass/fail exit code
    Compare(cmd_compare::Args),
    /// Render a grid of variants of a scene (--vary PATH=V1,V2,…) with row and column labels
    Sheet(cmd_sheet::Args),
    /// Open the interactive viewer: the raster engine in a window, every material and light editable live
    View(cmd_view::Args),
}

fn main() {
    quiet_vulkan_device_select();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(a) => cmd_render::run(a),
        Command::Check(a) => cmd_check::run(a),
        Command::Demo(a) => cmd_demo::run(a),
        Command::Bench(a) => cmd_bench::run(a),
        Command::Lobe(a) => cmd_lobe::run(a),
        Command::Fit(a) => cmd_fit::run(a),
        Command::Compare(a) => cmd_compare::run(a),
        Command::Sheet(a) => cmd_sheet::run(a),
        Command::View(a) => cmd_view::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// Mesa's Vulkan device-select layer (installed with lavapipe) connects to a Wayland display to
/// order the GPUs, and on a headless machine prints "error: XDG_RUNTIME_DIR is invalid or not
/// set" for every render. Where no Wayland session can exist (no XDG_RUNTIME_DIR and no
/// WAYLAND_DISPLAY) it has nothing to choose by, so it is turned off (its documented
/// `NODEVICE_SELECT=1`), before any thread starts.
fn quiet_vulkan_device_select() {
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty());
    let runtime_ok = var("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
    if !runtime_ok && var("WAYLAND_DISPLAY").is_none() && var("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
}

/// Loads SCENE (a scene file, or a .gltf/.glb as a whole scene), or the built-in `spheres`
/// demo when SCENE is absent.
pub fn load_scene(path: Option<&std::path::Path>) -> anyhow::Result<illum_core::Scene> {
    load_scene_with(path, &[])
}

/// As [`load_scene`], with the `--set` overrides applied to the scene document.
pub fn load_scene_with(
    path: Option<&std::path::Path>,
    sets: &[illum_core::scene::set::Assignment],
) -> anyhow::Result<illum_core::Scene> {
    use illum_core::scene::set::SceneText;
    let scene = match path {
        Some(p) if illum_core::scene::gltf::is_gltf(p) => {
            if !sets.is_empty() {
                anyhow::bail!("{}: --set edits scene files; for a glTF use the render flags, or a scene file with type = \"mesh\", file = \"{}\"", p.display(), p.display());
            }
            illum_core::scene::gltf::load_scene(p)?
        }
        Some(p) => SceneText::read(p)?.load(sets)?,
        None => {
            SceneText::from_str(illum_core::demo::source("spheres").unwrap_or_default(), "<demo:spheres>").load(sets)?
        }
    };
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    Ok(scene)
}
