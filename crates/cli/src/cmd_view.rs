//! `illum view`: the interactive viewer (the raster engine in a window, with live editing).

use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    long_about = "Opens a window showing the scene through the raster engine (GPU, wgpu), with a side panel \
that edits every material (model, shininess, reflectances), every light (type, position, direction, \
power, cone, falloff, colour, shadows), the ambient light (E_a, colour, SSAO on/off, radius), the \
convention (physical / lecture) and the per-term toggles, so that ambient + diffuse + specular = Phong \
can be watched live. The image is tone-mapped exactly as a PNG render (the scene's exposure and tone map).\n\n\
Mouse: left drag orbits about the look-at point, right or middle drag pans, the wheel zooms.\n\
Keys over the image: arrows orbit, Shift+arrows pan, W/S (or +/−) zoom, R resets the camera, F12 screenshot.\n\
Buttons: \"render with trace (CPU)\" renders the current view with the CPU ray tracer into a second panel; \
\"save TOML\" writes the edited scene (camera included); \"screenshot\" saves the window as PNG.\n\n\
Needs a display (X11 or Wayland) and a GPU driver; without a GPU, Mesa's software Vulkan (lavapipe: \
apt-get install mesa-vulkan-drivers libvulkan1) works.",
    after_help = "Examples:\n  illum view                                    # the built-in `spheres` demo\n  illum view scenes/bunny.toml --size 1280x720\n  illum view my.toml --set materials.1.shininess=200\n  illum view --frames 120 --orbit --json        # measure frame times while the camera turns\n  illum view --frames 30 --screenshot shot.png  # save a screenshot of the window, then close\n  illum view --trace --frames 30 --screenshot shot.png   # with the CPU render beside it"
)]
pub struct Args {
    /// Scene file (.toml or .json), or a .gltf/.glb; absent: the built-in `spheres` demo
    scene: Option<PathBuf>,
    /// PATH=VALUE: edit the scene document before loading (repeatable), as for `illum render`
    #[arg(long = "set", value_name = "PATH=VALUE")]
    sets: Vec<illum_core::scene::set::Assignment>,
    /// Size of the 3D view in pixels, WIDTHxHEIGHT (default: the scene's render.width × height)
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Where "save TOML" writes the edited scene (default: illum-view.toml)
    #[arg(long, default_value = "illum-view.toml")]
    save_to: PathBuf,
    /// Run this many frames, then close (with --screenshot: take it first); 0 = until closed
    #[arg(long, default_value_t = 0)]
    frames: u32,
    /// After --frames frames, save a screenshot of the whole window (PNG) and close
    #[arg(long, requires = "frames")]
    screenshot: Option<PathBuf>,
    /// Start "render with trace (CPU)" at once; with --screenshot the screenshot waits for it
    #[arg(long)]
    trace: bool,
    /// Turn the camera by 1° every frame (to measure frame times while the view changes)
    #[arg(long)]
    orbit: bool,
    /// Always draw the full resolution (by default the view drops to 1/2 … 1/8 of it per axis
    /// while the camera or the scene changes, when a full frame would take over 18 ms)
    #[arg(long)]
    full_res: bool,
    /// On close, print what was measured as one JSON object (adapter, view size, frames, times)
    #[arg(long)]
    json: bool,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X', '×']).ok_or_else(|| format!("{s:?}: expected WIDTHxHEIGHT, e.g. 1280x720"))?;
    let p = |t: &str| t.trim().parse::<u32>().ok().filter(|v| (16..=16384).contains(v));
    match (p(w), p(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("{s:?}: width and height must be whole numbers in 16..=16384")),
    }
}

#[cfg(feature = "gpu")]
pub fn run(a: Args) -> anyhow::Result<()> {
    let scene = crate::load_scene_with(a.scene.as_deref(), &a.sets)?;
    let title = a.scene.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "spheres (demo)".into());
    let opts = illum_gpu::viewer::ViewOptions {
        size: a.size,
        screenshot: a.screenshot,
        frames: a.frames,
        orbit: a.orbit,
        adaptive: !a.full_res,
        trace: a.trace,
        save_to: a.save_to,
        title,
    };
    let r = illum_gpu::viewer::run(scene, opts).map_err(|e| anyhow::anyhow!(e))?;
    if a.json {
        let v = serde_json::json!({
            "adapter": r.adapter,
            "view_width": r.view_width,
            "view_height": r.view_height,
            "frames": r.frames,
            "mean_frame_s": r.mean_frame_s,
            "mean_raster_s": r.mean_raster_s,
            "full_raster_s": r.full_raster_s,
            "interactive_scale": r.interactive_scale,
            "fps": if r.mean_frame_s > 0.0 { 1.0 / r.mean_frame_s } else { 0.0 },
            "screenshot": r.screenshot.map(|p| p.display().to_string()),
            "trace_s": r.trace_s,
            "trace_vs_raster": r.trace_vs_raster.map(|m| serde_json::json!({
                "rmse": m.rmse, "psnr_db": m.psnr, "ssim": m.ssim, "max_abs": m.max_abs
            })),
        });
        println!("{v}");
    } else if a.frames > 0 {
        eprintln!(
            "view: {}×{} on {}: {} frames, frame {:.1} ms ({:.1} fps), raster {:.1} ms (full view {:.1} ms, interactive 1/{})",
            r.view_width,
            r.view_height,
            r.adapter,
            r.frames,
            r.mean_frame_s * 1e3,
            if r.mean_frame_s > 0.0 { 1.0 / r.mean_frame_s } else { 0.0 },
            r.mean_raster_s * 1e3,
            r.full_raster_s * 1e3,
            r.interactive_scale
        );
        if let Some(p) = r.screenshot {
            eprintln!("screenshot: {}", p.display());
        }
        if let Some(m) = r.trace_vs_raster {
            eprintln!("raster vs trace: RMSE {:.3e}, PSNR {:.1} dB, SSIM {:.4}", m.rmse, m.psnr, m.ssim);
        }
    }
    Ok(())
}

#[cfg(not(feature = "gpu"))]
pub fn run(_a: Args) -> anyhow::Result<()> {
    anyhow::bail!("this illum was built without the `gpu` feature: `illum view` needs the raster engine")
}

#[cfg(test)]
mod tests {
    #[test]
    fn sizes_parse() {
        assert_eq!(super::parse_size("1280x720"), Ok((1280, 720)));
        assert_eq!(super::parse_size("640×480"), Ok((640, 480)));
        assert!(super::parse_size("1280").is_err());
        assert!(super::parse_size("0x10").is_err());
    }
}
