//! Writing `--layers` output: one multi-layer EXR, or one PNG per layer beside a .png.

use std::path::{Path, PathBuf};

use anyhow::Context;
use illum_core::glam::Vec3;
use illum_core::image::{self, FileKind, Image, NamedLayer};
use illum_core::tonemap::Tonemap;
use illum_cpu::layers::LayerImage;

/// `out.png` → `out.<name>.png`.
pub fn beside(path: &Path, name: &str) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| "out".into());
    path.with_file_name(format!("{stem}.{name}.png"))
}

/// A layer as a viewable image: radiance layers through exposure and tone map like the beauty;
/// normals as (n + 1)/2; depth scaled to its finite maximum; albedo, shadow and AO as they are.
fn display(l: &LayerImage) -> (Image, bool) {
    let mut img = l.image.clone();
    match l.name {
        "normal" => img.pixels.iter_mut().for_each(|p| *p = (*p + Vec3::ONE) * 0.5),
        "depth" => {
            let max = img.pixels.iter().map(|p| p.x).filter(|d| d.is_finite()).fold(0.0f32, f32::max).max(1e-30);
            img.pixels.iter_mut().for_each(|p| *p = if p.x.is_finite() { Vec3::splat(p.x / max) } else { Vec3::ONE });
        }
        "albedo" | "shadow" | "ao" => {}
        _ => return (img, true),
    }
    (img, false)
}

pub fn write(beauty: &Image, layers: &[LayerImage], out: &Path, exposure: f32, tonemap: Tonemap) -> anyhow::Result<()> {
    match image::file_kind(out).map_err(anyhow::Error::msg)? {
        FileKind::Exr => {
            let named: Vec<NamedLayer> =
                layers.iter().map(|l| NamedLayer { name: l.name, scalar: l.scalar, image: &l.image }).collect();
            image::save_exr_layers(beauty, &named, out).map_err(anyhow::Error::msg)?;
        }
        FileKind::Png => {
            image::save(beauty, out, exposure, tonemap).map_err(anyhow::Error::msg)?;
            terms_sheet(layers, &beside(out, "terms"), exposure, tonemap)?;
            for l in layers {
                let (img, radiance) = display(l);
                let p = beside(out, l.name);
                let (e, t) = if radiance { (exposure, tonemap) } else { (0.0, Tonemap::Clamp) };
                // Auxiliary layers hold data, not radiance: written without the sRGB curve's
                // tone map but through the same 8-bit encoder.
                image::save(&img, &p, e, t).map_err(anyhow::Error::msg).with_context(|| format!("layer {}", l.name))?;
            }
        }
    }
    Ok(())
}

/// Panels at most this wide in the terms sheet (pixels); larger renders are box-filtered down.
const PANEL_MAX_W: u32 = 320;

/// The lecture's "Phong Illumination Model" figure from a render: Ambient + Diffuse +
/// Specular = their sum, side by side with labels, each through the same exposure and tone map.
pub fn terms_sheet(layers: &[LayerImage], path: &Path, exposure: f32, tonemap: Tonemap) -> anyhow::Result<()> {
    use crate::font::{draw_text, text_size};
    let get = |n: &str| layers.iter().find(|l| l.name == n).map(|l| &l.image);
    let (Some(a), Some(d), Some(sp)) = (get("ambient"), get("diffuse"), get("specular")) else {
        anyhow::bail!("the terms sheet needs the ambient, diffuse and specular layers");
    };
    let sum = Image {
        width: a.width,
        height: a.height,
        pixels: (0..a.pixels.len()).map(|i| a.pixels[i] + d.pixels[i] + sp.pixels[i]).collect(),
    };
    let k = a.width.div_ceil(PANEL_MAX_W).max(1);
    let (pw, ph) = (a.width / k, a.height / k);
    // Box-filter in linear radiance, then tone map: the panel shows what a smaller render would.
    let panel = |img: &Image| -> Vec<u8> {
        let mut small = Image::new(pw.max(1), ph.max(1));
        for y in 0..ph {
            for x in 0..pw {
                let mut acc = Vec3::ZERO;
                for dy in 0..k {
                    for dx in 0..k {
                        acc += img.get(x * k + dx, y * k + dy);
                    }
                }
                small.set(x, y, acc / (k * k) as f32);
            }
        }
        small.to_srgb8(exposure, tonemap)
    };
    let panels =
        [(panel(a), "Ambient"), (panel(d), "Diffuse"), (panel(sp), "Specular"), (panel(&sum), "Phong reflection")];
    let ops = ["+", "+", "="];
    let (gap, margin, label_h) = (48u32, 16u32, 40u32);
    let w = margin * 2 + 4 * pw + 3 * gap;
    let h = margin * 2 + ph + label_h;
    let mut buf = vec![24u8; (w * h * 3) as usize];
    for (i, (px, label)) in panels.iter().enumerate() {
        let x0 = margin + i as u32 * (pw + gap);
        for y in 0..ph {
            let src = (y * pw * 3) as usize;
            let dst = (((margin + y) * w + x0) * 3) as usize;
            buf[dst..dst + (pw * 3) as usize].copy_from_slice(&px[src..src + (pw * 3) as usize]);
        }
        let (tw, _) = text_size(label, 2);
        draw_text(
            &mut buf,
            (w, h),
            ((x0 + pw / 2) as i32 - tw as i32 / 2, (margin + ph + 12) as i32),
            label,
            2,
            [235, 235, 235],
        );
        if let Some(op) = ops.get(i) {
            let (ow, oh) = text_size(op, 4);
            let cx = (x0 + pw + gap / 2) as i32 - ow as i32 / 2;
            draw_text(&mut buf, (w, h), (cx, (margin + ph / 2) as i32 - oh as i32 / 2), op, 4, [235, 235, 235]);
        }
    }
    image::save_srgb8_png(path, w, h, &buf).map_err(anyhow::Error::msg)
}
