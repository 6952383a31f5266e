//! Images of linear radiance, and their files: .png (exposure, tone map, sRGB, 8 bits) and
//! .exr (linear RGB f32, unscaled). Files are written to a temporary file in the same folder and
//! renamed into place, so a failed write never leaves a truncated or lost file behind.

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::tonemap::{srgb_decode, to_srgb8, Tonemap};

/// A W × H image of linear radiance, W/(m²·sr), rows from the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
}

impl Image {
    pub fn new(width: u32, height: u32) -> Image {
        Image { width, height, pixels: vec![Vec3::ZERO; width as usize * height as usize] }
    }
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize]
    }
    pub fn set(&mut self, x: u32, y: u32, v: Vec3) {
        self.pixels[(y * self.width + x) as usize] = v;
    }
    pub fn mean(&self) -> Vec3 {
        let s: glam::DVec3 = self.pixels.iter().map(|p| p.as_dvec3()).sum();
        (s / self.pixels.len().max(1) as f64).as_vec3()
    }
    /// 8-bit sRGB bytes (RGB, row-major), as written to PNG.
    pub fn to_srgb8(&self, exposure: f32, tonemap: Tonemap) -> Vec<u8> {
        self.pixels.iter().flat_map(|p| to_srgb8(*p, exposure, tonemap)).collect()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    Png,
    Exr,
}

pub fn file_kind(path: &Path) -> Result<FileKind, String> {
    match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
        Some("png") => Ok(FileKind::Png),
        Some("exr") => Ok(FileKind::Exr),
        other => Err(format!(
            "{}: unsupported output extension {} (use .png or .exr)",
            path.display(),
            other.map(|e| format!("\".{e}\"")).unwrap_or_else(|| "(none)".into())
        )),
    }
}

/// A temporary path beside `path`, unique to this process.
fn temp_beside(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "out".into());
    let ext = path.extension().map(|e| e.to_string_lossy().to_string()).unwrap_or_default();
    path.with_file_name(format!(".{name}.illum-tmp-{}.{ext}", std::process::id()))
}

/// Writes `write(tmp)` to a temporary file beside `path`, then renames it over `path`.
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    let tmp = temp_beside(path);
    let r = write(&tmp)
        .and_then(|_| std::fs::rename(&tmp, path).map_err(|e| format!("{}: cannot write: {e}", path.display())));
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

/// Writes the image: PNG through exposure, tone map and sRGB; EXR as linear f32 radiance.
pub fn save(img: &Image, path: &Path, exposure: f32, tonemap: Tonemap) -> Result<(), String> {
    let kind = file_kind(path)?;
    write_atomically(path, |tmp| match kind {
        FileKind::Png => {
            let bytes = img.to_srgb8(exposure, tonemap);
            ::image::save_buffer_with_format(
                tmp,
                &bytes,
                img.width,
                img.height,
                ::image::ExtendedColorType::Rgb8,
                ::image::ImageFormat::Png,
            )
            .map_err(|e| format!("{}: cannot write PNG: {e}", path.display()))
        }
        FileKind::Exr => {
            let w = img.width as usize;
            exr::prelude::write_rgb_file(tmp, w, img.height as usize, |x, y| {
                let p = img.pixels[y * w + x];
                (p.x, p.y, p.z)
            })
            .map_err(|e| format!("{}: cannot write EXR: {e}", path.display()))
        }
    })
}

/// Writes 8-bit sRGB bytes (RGB, row-major, `width`·`height`·3 of them) as a PNG, atomically.
/// For figures (plots, sheets, heat maps) that are already display-referred.
pub fn save_srgb8_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), String> {
    write_atomically(path, |tmp| {
        ::image::save_buffer_with_format(
            tmp,
            rgb,
            width,
            height,
            ::image::ExtendedColorType::Rgb8,
            ::image::ImageFormat::Png,
        )
        .map_err(|e| format!("{}: cannot write PNG: {e}", path.display()))
    })
}

/// Reads a PNG (decoded from sRGB to linear [0, 1]) or an EXR (linear radiance).
pub fn load(path: &Path) -> Result<Image, String> {
    match file_kind(path)? {
        FileKind::Png => {
            let img = ::image::open(path).map_err(|e| format!("{}: cannot read PNG: {e}", path.display()))?.to_rgb8();
            let (w, h) = img.dimensions();
            let pixels = img
                .pixels()
                .map(|p| {
                    Vec3::new(
                        srgb_decode(p[0] as f32 / 255.0),
                        srgb_decode(p[1] as f32 / 255.0),
                        srgb_decode(p[2] as f32 / 255.0),
                    )
                })
                .collect();
            Ok(Image { width: w, height: h, pixels })
        }
        FileKind::Exr => {
            check_exr_size(path)?;
            let img = exr::prelude::read_first_rgba_layer_from_file(
                path,
                |res, _| Image::new(res.width() as u32, res.height() as u32),
                |img: &mut Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                    img.set(pos.x() as u32, pos.y() as u32, Vec3::new(r, g, b))
                },
            )
            .map_err(|e| format!("{}: cannot read EXR: {e}", path.display()))?;
            Ok(img.layer_data.channel_data.pixels)
        }
    }
}

/// Largest image side illum reads or writes (as for renders).
pub const MAX_SIDE: usize = 16384;

/// Refuses EXRs whose header declares an image larger than illum handles, before the reader
/// allocates (found by fuzzing: a header with absurd sizes made the reader run for minutes).
fn check_exr_size(path: &Path) -> Result<(), String> {
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| format!("{}: cannot read EXR: {e}", path.display()))?;
    for h in meta.headers.iter() {
        let s = h.layer_size;
        let blocks = h.chunk_count;
        if s.width() > MAX_SIDE || s.height() > MAX_SIDE || h.channels.list.len() > 1024 || blocks > MAX_SIDE * 64 {
            return Err(format!(
                "{}: EXR of {}×{} pixels, {} channels: larger than illum reads ({MAX_SIDE}×{MAX_SIDE})",
                path.display(),
                s.width(),
                s.height(),
                h.channels.list.len()
            ));
        }
    }
    Ok(())
}

/// One named layer of a multi-layer EXR: RGB (`<name>.R/G/B`) or a scalar (`<name>.Y`).
pub struct NamedLayer<'a> {
    pub name: &'a str,
    pub scalar: bool,
    pub image: &'a Image,
}

/// Writes one EXR part with the beauty as R, G, B and each layer as `<layer>.R/.G/.B` or
/// `<layer>.Y`, as Blender and Nuke name them (linear f32).
pub fn save_exr_layers(beauty: &Image, layers: &[NamedLayer], path: &Path) -> Result<(), String> {
    use exr::prelude::*;
    let (w, h) = (beauty.width as usize, beauty.height as usize);
    let chan = |name: String, img: &self::Image, c: usize| {
        AnyChannel::new(name.as_str(), FlatSamples::F32(img.pixels.iter().map(|p| p[c]).collect()))
    };
    let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    for (c, n) in ["R", "G", "B"].iter().enumerate() {
        list.push(chan(n.to_string(), beauty, c));
    }
    for l in layers {
        if l.image.width != beauty.width || l.image.height != beauty.height {
            return Err(format!("layer {} has a different size", l.name));
        }
        if l.scalar {
            list.push(chan(format!("{}.Y", l.name), l.image, 0));
        } else {
            for (c, n) in ["R", "G", "B"].iter().enumerate() {
                list.push(chan(format!("{}.{n}", l.name), l.image, c));
            }
        }
    }
    let layer = Layer::new((w, h), LayerAttributes::default(), Encoding::SMALL_LOSSLESS, AnyChannels::sort(list));
    write_atomically(path, |tmp| {
        exr::prelude::Image::from_layer(layer)
            .write()
            .to_file(tmp)
            .map_err(|e| format!("{}: cannot write EXR: {e}", path.display()))
    })
}

/// Reads every f32 channel of an EXR's first part by name (for tests and tools).
/// (width, height, [(channel name, samples)]) of an EXR's first part.
pub type ExrChannels = (u32, u32, Vec<(String, Vec<f32>)>);

pub fn load_exr_channels(path: &Path) -> Result<ExrChannels, String> {
    use exr::prelude::*;
    let img = read_all_flat_layers_from_file(path).map_err(|e| format!("{}: cannot read EXR: {e}", path.display()))?;
    let layer = img.layer_data.first().ok_or_else(|| format!("{}: no layers", path.display()))?;
    let size = layer.size;
    let chans = layer
        .channel_data
        .list
        .iter()
        .map(|c| {
            (
                c.name.to_string(),
                (0..c.sample_data.len()).map(|i| c.sample_data.value_by_flat_index(i).to_f32()).collect(),
            )
        })
        .collect();
    Ok((size.width() as u32, size.height() as u32, chans))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Found by fuzzing (fuzz/artifacts/image): a malformed header that hung the EXR reader.
    #[test]
    fn malformed_exr_is_an_error_quickly() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz-exr-timeout.exr");
        let t = std::time::Instant::now();
        assert!(load(&p).is_err());
        assert!(t.elapsed().as_secs_f64() < 2.0, "took {:?}", t.elapsed());
    }

    #[test]
    fn exr_round_trips_linear_radiance_exactly() {
        let dir = std::env::temp_dir().join(format!("illum-img-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut img = Image::new(3, 2);
        img.set(2, 1, Vec3::new(123.5, 1e-6, 7.0));
        let p = dir.join("a.exr");
        save(&img, &p, 3.0, Tonemap::Aces).unwrap();
        assert_eq!(load(&p).unwrap(), img);
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains("illum-tmp"))
            .collect();
        assert!(leftovers.is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
