//! `illum render`: a scene to an image.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{bail, Context};
use illum_core::image;
use illum_core::scene::{Engine, Scene};
use illum_core::shading::Convention;
use illum_core::tonemap::Tonemap;
use illum_cpu::render::RenderError;
use illum_cpu::{RenderOptions, World};

#[derive(clap::Args)]
#[command(
    after_help = "Flags override the scene file's [render] table.\n\nExamples:\n  illum render                                  # built-in `spheres` demo → illum.png\n  illum render scene.toml -o out.exr            # linear radiance (W/(m²·sr)), unscaled\n  illum render scene.toml -o out.png --samples 16 --width 1920 --height 1080\n  illum render scene.toml --convention lecture --exposure -1 --tonemap aces\n  illum render scene.toml --set materials.0.shininess=64 --set lights.0.power=20\n  illum render model.glb -o model.png           # a glTF 2.0 file as a whole scene (docs/gltf.md)"
)]
pub struct Args {
    /// Scene file (.toml or .json), or a .gltf/.glb model rendered as a whole scene; absent: the built-in `spheres` demo
    scene: Option<PathBuf>,
    /// PATH=VALUE: edit the scene document before loading (repeatable), e.g. materials.0.shininess=64,
    /// lights.1.power=20, camera.fov=30, render.width=640; `material`/`materials`, `light`/`lights`,
    /// `object`/`objects` are the same arrays; VALUE is TOML (64, [1, 2, 3], true) or else a string
    #[arg(long = "set", value_name = "PATH=VALUE")]
    sets: Vec<illum_core::scene::set::Assignment>,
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
    /// Engine: trace (CPU ray tracer), path (CPU path tracer, physical convention only) or raster
    /// (GPU rasteriser, wgpu)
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
    /// On Ctrl-C, write the tiles finished so far (the rest black) instead of nothing
    #[arg(long)]
    partial: bool,
    /// Also write the per-term layers (emission, ambient, diffuse, specular, mirror, [indirect],
    /// albedo, normal, depth, [shadow, ao]) that sum to the beauty: one multi-layer EXR
    /// (`<layer>.R/G/B`, `<layer>.Y`), or with .png one PNG per layer beside the output
    #[arg(long)]
    layers: bool,
}

/// Set by the SIGINT handler; the frame loop polls it between pixels.
static CANCEL: AtomicBool = AtomicBool::new(false);

/// Exit status after SIGINT, as shells report it (128 + signal 2).
pub const EXIT_INTERRUPTED: i32 = 130;

/// MemAvailable from /proc/meminfo, bytes (None where unknown). `ILLUM_MAX_MEMORY` (bytes)
/// overrides it, to cap illum below what the machine has (and to test the refusal).
fn available_memory() -> Option<u64> {
    if let Some(v) = std::env::var("ILLUM_MAX_MEMORY").ok().and_then(|v| v.parse().ok()) {
        return Some(v);
    }
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Refuses a render whose frame buffers and BVH would not fit in memory, before allocating.
fn check_memory(scene: &Scene) -> anyhow::Result<()> {
    // ~80 bytes per triangle for the BVH and shading data (measured 74.5 B/tri on the bunny),
    // plus the scene's own copy of positions and indices (~40 B/tri).
    let need =
        illum_cpu::render::frame_bytes(scene.render.width, scene.render.height) + scene.triangle_count() as u64 * 120;
    if let Some(avail) = available_memory() {
        if need > avail {
            bail!(
                "this render needs about {:.1} GiB ({}×{} frame buffers and {} triangles) but only {:.1} GiB of memory is available; lower --width/--height",
                need as f64 / (1u64 << 30) as f64,
                scene.render.width,
                scene.render.height,
                scene.triangle_count(),
                avail as f64 / (1u64 << 30) as f64
            );
        }
    }
    Ok(())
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
            Some(Engine::Path) => Engine::Path,
            Some(Engine::Raster) => Engine::Raster,
            None => bail!("--engine {e}: unknown engine (available: trace, path, raster)"),
        };
    }
    if let Some(c) = &a.convention {
        r.convention =
            Convention::parse(c).with_context(|| format!("--convention {c}: must be physical or lecture"))?;
    }
    if r.engine == Engine::Path && r.convention == Convention::Lecture {
        bail!("--engine/--convention: {}", illum_core::scene::PATH_NEEDS_PHYSICAL);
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
    let mut scene = crate::load_scene_with(a.scene.as_deref(), &a.sets)?;
    apply_overrides(&mut scene, &a)?;
    check_memory(&scene)?;
    if scene.render.engine == Engine::Raster {
        return run_raster(&scene, &a);
    }
    let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::SeqCst));
    let t0 = Instant::now();
    let world = World::new(&scene);
    let build_s = t0.elapsed().as_secs_f64();

    let r = &scene.render;
    let work = r.width as u64 * r.height as u64 * r.samples as u64;
    let bar = (std::io::stderr().is_terminal() && work >= 2_000_000).then(|| {
        let b = indicatif::ProgressBar::new(r.width as u64 * r.height as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} rendering [{bar:40}] {percent:>3}%  {elapsed} (eta {eta})",
            )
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
    let opts = RenderOptions { threads: a.threads, progress: Some(&progress), cancel: Some(&CANCEL) };
    let result = if a.layers {
        illum_cpu::layers::render_layers(&scene, &world, &opts).map(|lo| {
            let layers = lo.layers.clone();
            (
                illum_cpu::RenderOutput { image: lo.beauty, rays: lo.rays, seconds: lo.seconds, threads: lo.threads },
                Some(layers),
            )
        })
    } else {
        illum_cpu::render(&scene, &world, &opts).map(|o| (o, None))
    };
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let (out, layers) = match result {
        Ok(out) => out,
        Err(RenderError::Cancelled(partial)) => {
            if a.partial {
                image::save(&partial, &a.output, r.exposure, r.tonemap).map_err(anyhow::Error::msg)?;
                eprintln!("interrupted: wrote a PARTIAL image (unfinished tiles are black) → {}", a.output.display());
            } else {
                eprintln!("interrupted: nothing written ({} left as it was)", a.output.display());
            }
            std::process::exit(EXIT_INTERRUPTED);
        }
        Err(e) => return Err(e.into()),
    };
    match &layers {
        Some(layers) => crate::layers_out::write(&out.image, layers, &a.output, r.exposure, r.tonemap)?,
        None => image::save(&out.image, &a.output, r.exposure, r.tonemap).map_err(anyhow::Error::msg)?,
    }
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
    if a.layers {
        let (beauty, layers, seconds, adapter) = illum_gpu::raster::render_layers(scene)?;
        let layers: Vec<illum_cpu::layers::LayerImage> = layers
            .into_iter()
            .map(|(name, image)| {
                let scalar = illum_gpu::raster::AUX_LAYERS.iter().any(|&(n, _, s)| n == name && s);
                illum_cpu::layers::LayerImage { name, scalar, image }
            })
            .collect();
        crate::layers_out::write(&beauty, &layers, &a.output, r.exposure, r.tonemap)?;
        eprintln!(
            "{}×{} raster ({}), {} samples, layers {}, on {adapter}: {seconds:.3} s → {}",
            r.width,
            r.height,
            r.convention.name(),
            r.samples,
            illum_gpu::raster::LAYERS.map(|(n, _)| n).join(" + ")
                + " (+ "
                + &illum_gpu::raster::AUX_LAYERS.map(|(n, _, _)| n).join(", ")
                + ")",
            a.output.display()
        );
        return Ok(());
    }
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
