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
            let named: Vec<NamedLayer> = layers.iter().map(|l| NamedLayer { name: l.name, scalar: l.scalar, image: &l.image }).collect();
            image::save_exr_layers(beauty, &named, out).map_err(anyhow::Error::msg)?;
        }
        FileKind::Png => {
            image::save(beauty, out, exposure, tonemap).map_err(anyhow::Error::msg)?;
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
