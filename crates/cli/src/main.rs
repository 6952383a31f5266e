//! `illum`: the command-line front end. Subcommands: render, check, demo, bench.

mod cmd_bench;
mod cmd_check;
mod cmd_demo;
mod cmd_render;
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
illum check my.toml               # validate and summarise a scene\n\nScene files are TOML (or JSON with the same schema); see docs/scene-format.md."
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
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(a) => cmd_render::run(a),
        Command::Check(a) => cmd_check::run(a),
        Command::Demo(a) => cmd_demo::run(a),
        Command::Bench(a) => cmd_bench::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// Loads SCENE, or the named built-in demo when SCENE is absent.
pub fn load_scene(path: Option<&std::path::Path>) -> anyhow::Result<illum_core::Scene> {
    let scene = match path {
        Some(p) => illum_core::scene::load_file(p)?,
        None => illum_core::demo::load("spheres")?,
    };
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    Ok(scene)
}
