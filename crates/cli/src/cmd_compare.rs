//! `illum compare A B`: image metrics of B against the reference A (illum_core::compare), an
//! optional colour-mapped error image with a scale bar, and a pass/fail exit code for scripts.

use std::path::PathBuf;

use anyhow::Context;
use illum_core::compare::{colormap, compare, error_map};
use illum_core::image;

use crate::font;

#[derive(clap::Args)]
#[command(
    after_help = "A is the reference, B the test image: EXR (linear radiance) or PNG (sRGB, decoded to linear [0, 1]),
of the same size. Over all W·H·3 channel values a, b:
  RMSE     = sqrt(mean (a − b)²)
  PSNR     = 20·log10(peak / RMSE) dB, peak = max(1, max a); ∞ for identical images (JSON: null)
  max_abs  = max |a − b|
  mean_rel = mean |a − b| / (|a| + 0.01)
  SSIM     = Wang et al. 2004 on the luminance Y = 0.2126 R + 0.7152 G + 0.0722 B: 11×11 Gaussian
             window σ = 1.5 px, C1 = (0.01·peak)², C2 = (0.03·peak)², mean over the pixels at least
             5 px from the border (all pixels for images smaller than 11×11)

Exit code: 0, or 1 when --max-rmse X is given and RMSE > X (or on an error).

Examples:
  illum compare ref.exr test.exr
  illum compare ref.png test.png --heatmap diff.png --max-rmse 0.01
  illum compare a.exr b.exr --json"
)]
pub struct Args {
    /// Reference image (.exr or .png)
    a: PathBuf,
    /// Test image (.exr or .png), same size as A
    b: PathBuf,
    /// Write a colour-mapped image of the per-pixel error sqrt(mean over RGB (a − b)²), with a scale bar
    #[arg(long, value_name = "FILE.png")]
    heatmap: Option<PathBuf>,
    /// Top of the heat map's scale (default: the largest per-pixel error)
    #[arg(long, value_name = "X")]
    heatmap_max: Option<f64>,
    /// Fail (exit code 1) when RMSE > X
    #[arg(long, value_name = "X")]
    max_rmse: Option<f64>,
    /// Print the metrics as one JSON object: {"rmse", "psnr", "max_abs", "mean_rel", "ssim"}
    #[arg(long)]
    json: bool,
}

const BAR_GAP: u32 = 12; // px between the image and the scale bar
const BAR_W: u32 = 20; // px
const LABEL_W: u32 = 88; // px: room for "1.234e-5" at scale 1

/// The heat map with its scale bar beside it, as (width, height, RGB8 bytes).
pub fn heatmap(err: &[f32], w: u32, h: u32, top: f64) -> (u32, u32, Vec<u8>) {
    let bar_h = h.max(40);
    let (ow, oh) = (w + BAR_GAP + BAR_W + 6 + LABEL_W, bar_h.max(h));
    let mut buf = vec![255u8; (ow * oh * 3) as usize];
    let top = if top > 0.0 && top.is_finite() { top } else { 1.0 };
    for y in 0..h {
        for x in 0..w {
            let c = colormap((err[(y * w + x) as usize] as f64 / top) as f32);
            let i = ((y * ow + x) * 3) as usize;
            buf[i..i + 3].copy_from_slice(&c);
        }
    }
    let x0 = w + BAR_GAP;
    for y in 0..bar_h {
        let t = 1.0 - y as f32 / (bar_h - 1).max(1) as f32;
        let c = colormap(t);
        for x in x0..x0 + BAR_W {
            let i = ((y * ow + x) * 3) as usize;
            buf[i..i + 3].copy_from_slice(&c);
        }
    }
    let lx = (x0 + BAR_W + 6) as i32;
    let label = |v: f64| {
        if v == 0.0 {
            "0".to_string()
        } else if (1e-2..1e3).contains(&v) {
            format!("{v:.4}")
        } else {
            format!("{v:.3e}")
        }
    };
    let black = [0, 0, 0];
    font::draw_text(&mut buf, (ow, oh), (lx, 0), &label(top), 1, black);
    font::draw_text(&mut buf, (ow, oh), (lx, (bar_h / 2) as i32 - 4), &label(top / 2.0), 1, black);
    font::draw_text(&mut buf, (ow, oh), (lx, bar_h as i32 - 8), "0", 1, black);
    (ow, oh, buf)
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let ia = image::load(&a.a).map_err(anyhow::Error::msg)?;
    let ib = image::load(&a.b).map_err(anyhow::Error::msg)?;
    let m = compare(&ia, &ib)
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("comparing {} with {}", a.a.display(), a.b.display()))?;
    if a.json {
        let psnr = if m.psnr.is_finite() { m.psnr.to_string() } else { "null".into() };
        println!(
            "{{\"rmse\": {}, \"psnr\": {psnr}, \"max_abs\": {}, \"mean_rel\": {}, \"ssim\": {}}}",
            m.rmse, m.max_abs, m.mean_rel, m.ssim
        );
    } else {
        println!("{} vs {} ({}×{}):", a.a.display(), a.b.display(), ia.width, ia.height);
        println!("  RMSE      {:.6e}", m.rmse);
        println!(
            "  PSNR      {} dB (peak {})",
            if m.psnr.is_finite() { format!("{:.3}", m.psnr) } else { "inf".into() },
            m.peak
        );
        println!("  max abs   {:.6e}", m.max_abs);
        println!("  mean rel  {:.6e}", m.mean_rel);
        println!("  SSIM      {:.6}", m.ssim);
    }
    if let Some(p) = &a.heatmap {
        let err = error_map(&ia, &ib).map_err(anyhow::Error::msg)?;
        let top = a.heatmap_max.unwrap_or_else(|| err.iter().copied().fold(0.0f32, f32::max) as f64);
        let (w, h, buf) = heatmap(&err, ia.width, ia.height, top);
        image::save_srgb8_png(p, w, h, &buf).map_err(anyhow::Error::msg)?;
        eprintln!("wrote {} (scale 0 … {top:.4e})", p.display());
    }
    if let Some(x) = a.max_rmse {
        if m.rmse > x || m.rmse.is_nan() {
            eprintln!("FAIL: RMSE {:.6e} > --max-rmse {x}", m.rmse);
            std::process::exit(1);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn heatmap_has_the_image_then_a_scale_bar_hot_at_the_top() {
        let err = vec![0.0, 0.5, 1.0, 0.25];
        let (w, h, buf) = super::heatmap(&err, 2, 2, 1.0);
        assert_eq!((w, h), (2 + 12 + 20 + 6 + 88, 40));
        let px = |x: u32, y: u32| &buf[((y * w + x) * 3) as usize..((y * w + x) * 3 + 3) as usize];
        assert_eq!(px(0, 0), illum_core::compare::colormap(0.0));
        assert_eq!(px(0, 1), illum_core::compare::colormap(1.0));
        assert_eq!(px(2 + 12, 0), illum_core::compare::colormap(1.0)); // top of the bar = max
        assert_eq!(px(2 + 12, 39), illum_core::compare::colormap(0.0));
    }
}
