//! `illum render`: a scene to an image.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use illum_core::image;
use illum_core::scene::{Engine, Scene};
use illum_core::shading::Convention;
use illum_core::tonemap::Tonemap;
use illum_cpu::{RenderOptions, World};

#[derive(clap::Args)]
#[command(after_help = "Flags override the scene file's [render] table.\n\nExamples:\n  illum render                                  # built-in `spheres` demo → illum.png\n  illum render scene.toml -o out.exr            # linear radiance (W/(m²·sr)), unscaled\n  illum render scene.toml -o out.png --samples 16 --width 1920 --height 1080\n  illum render scene.toml --convention lecture --exposure -1 --tonemap aces")]
pub struct Args {
    /// Scene file (.toml or .json); absent: the built-in `spheres` demo
    scene: Option<PathBuf>,
    /// Output image: .png (exposure, tone map, sRGB, 8-bit) or .exr (linear RGB f32 radiance)
    #[arg(short, long, default_value = "illum.png")]
    output: PathBuf,
    /// Image width in pixels (1..=16384)
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    width: Option<u32>,
    /// Image height in pixels (1..=16384)
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    height: Option<u32>,
    /// Samples per pixel: 1 = one ray through each pixel centre, >1 = stratified jitter
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1048576))]
    samples: Option<u32>,
    /// Engine: trace (CPU ray tracer) or raster (GPU rasteriser, wgpu)
    #[arg(long)]
    engine: Option<String>,
    /// Convention: physical (energy-normalised) or lecture (the slides' equations)
    #[arg(long)]
    convention: Option<String>,
    /// Exposure in EV: the PNG shows tonemap(2^exposure · L); EXR is never scaled
    #[arg(long, allow_hyphen_values = true)]
    exposure: Option<f32>,
    /// Tone map for PNG: clamp, reinhard or aces
    #[arg(long)]
    tonemap: Option<String>,
    /// Seed of all random sampling (the same seed gives the same image on any thread count)
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads; 0 or absent = all cores
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

fn apply_overrides(s: &mut Scene, a: &Args) -> anyhow::Result<()> {
    let r = &mut s.render;
    if let Some(w) = a.width {
        r.width = w;
    }
    if let Some(h) = a.height {
        r.height = h;
    }
    if let Some(n) = a.samples {
        r.samples = n;
    }
    if let Some(e) = &a.engine {
        r.engine = match Engine::parse(e) {
            Some(Engine::Trace) => Engine::Trace,
            Some(Engine::Raster) => Engine::Raster,
            Some(other) => bail!("--engine {}: not available in this version of illum (available: trace, raster)", other.name()),
            None => bail!("--engine {e}: unknown engine (available: trace, raster)"),
        };
    }
    if let Some(c) = &a.convention {
        r.convention = Convention::parse(c).with_context(|| format!("--convention {c}: must be physical or lecture"))?;
    }
    if let Some(x) = a.exposure {
        if !x.is_finite() || x.abs() > 64.0 {
            bail!("--exposure {x}: must be a finite number of EV in -64..=64");
        }
        r.exposure = x;
    }
    if let Some(t) = &a.tonemap {
        r.tonemap = Tonemap::parse(t).with_context(|| format!("--tonemap {t}: must be clamp, reinhard or aces"))?;
    }
    if let Some(seed) = a.seed {
        r.seed = seed;
    }
    Ok(())
}

pub fn run(a: Args) -> anyhow::Result<()> {
    image::file_kind(&a.output).map_err(anyhow::Error::msg)?;
    let mut scene = crate::load_scene(a.scene.as_deref())?;
    apply_overrides(&mut scene, &a)?;
    if scene.render.engine == Engine::Raster {
        return run_raster(&scene, &a);
    }
    let t0 = Instant::now();
    let world = World::new(&scene);
    let build_s = t0.elapsed().as_secs_f64();

    let r = &scene.render;
    let work = r.width as u64 * r.height as u64 * r.samples as u64;
    let bar = (std::io::stderr().is_terminal() && work >= 2_000_000).then(|| {
        let b = indicatif::ProgressBar::new(r.width as u64 * r.height as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} rendering [{bar:40}] {percent:>3}%  {elapsed} (eta {eta})")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b
    });
    let progress = |done: u64, _total: u64| {
        if let Some(b) = &bar {
            b.set_position(done);
        }
    };
    let opts = RenderOptions { threads: a.threads, progress: Some(&progress), cancel: None };
    let out = illum_cpu::render(&scene, &world, &opts)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    image::save(&out.image, &a.output, r.exposure, r.tonemap).map_err(anyhow::Error::msg)?;
    eprintln!(
        "{}×{} {} ({}), {} spp, {} threads: {:.3} s render (+{:.3} s BVH), {:.2} M rays/s → {}",
        r.width,
        r.height,
        r.engine.name(),
        r.convention.name(),
        r.samples,
        out.threads,
        out.seconds,
        build_s,
        out.rays as f64 / out.seconds.max(1e-9) / 1e6,
        a.output.display()
    );
    Ok(())
}

/// `--engine raster`: the GPU rasteriser, headless; the same image files as the CPU path.
#[cfg(feature = "gpu")]
fn run_raster(scene: &Scene, a: &Args) -> anyhow::Result<()> {
    let r = &scene.render;
    let out = illum_gpu::render(scene)?;
    image::save(&out.image, &a.output, r.exposure, r.tonemap).map_err(anyhow::Error::msg)?;
    eprintln!(
        "{}×{} raster ({}), {} samples, on {}: {:.3} s → {}",
        r.width,
        r.height,
        r.convention.name(),
        r.samples,
        out.adapter,
        out.seconds,
        a.output.display()
    );
    Ok(())
}

#[cfg(not(feature = "gpu"))]
fn run_raster(_: &Scene, _: &Args) -> anyhow::Result<()> {
    bail!("engine \"raster\": this illum was built without the `gpu` feature (rebuild with default features)")
}
