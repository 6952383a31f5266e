//! Image comparison metrics (`illum compare`): A is the reference, B the test image, both
//! linear RGB as [`crate::image::load`] gives them (EXR: radiance W/(m²·sr); PNG: sRGB decoded
//! to linear [0, 1]). Over all N = W·H·3 channel values a_k, b_k:
//! ```text
//! RMSE     = sqrt(Σ (a_k − b_k)² / N)
//! PSNR     = 20·log10(peak / RMSE)  dB,  peak = max(1, max_k a_k)   (+inf when RMSE = 0)
//! max_abs  = max_k |a_k − b_k|
//! mean_rel = Σ |a_k − b_k| / (|a_k| + ε) / N,  ε = 0.01 (keeps black pixels of A finite)
//! SSIM     = mean over pixels of (2μ_aμ_b + C1)(2σ_ab + C2) / ((μ_a² + μ_b² + C1)(σ_a² + σ_b² + C2))
//! ```
//! SSIM (Wang, Bovik, Sheikh, Simoncelli 2004) is computed on the luminance
//! Y = 0.2126 R + 0.7152 G + 0.0722 B with their constants: an 11×11 Gaussian window of σ = 1.5
//! pixels, C1 = (0.01·peak)², C2 = (0.03·peak)². The window is truncated and renormalised at
//! the image border, and the mean is taken over the pixels at least 5 from the border (the
//! "valid" region) when the image is at least 11×11, else over all pixels.

use glam::Vec3;

use crate::image::Image;

/// ε of the mean relative error (in the image's units): a black reference pixel counts
/// |b|/0.01, not ∞.
pub const REL_EPS: f32 = 0.01;
/// σ of the SSIM Gaussian window, pixels (Wang et al. 2004).
pub const SSIM_SIGMA: f64 = 1.5;
/// Half-width of the 11×11 SSIM window, pixels.
pub const SSIM_RADIUS: i64 = 5;
/// K1, K2 of SSIM (Wang et al. 2004): C1 = (K1·peak)², C2 = (K2·peak)².
pub const SSIM_K: (f64, f64) = (0.01, 0.03);

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    pub rmse: f64,
    /// dB; +inf for identical images.
    pub psnr: f64,
    pub max_abs: f64,
    pub mean_rel: f64,
    pub ssim: f64,
    /// The peak value used by PSNR and SSIM: max(1, max channel of A).
    pub peak: f64,
}

/// Rec. 709 luminance of linear RGB.
pub fn luminance(c: Vec3) -> f64 {
    0.2126 * c.x as f64 + 0.7152 * c.y as f64 + 0.0722 * c.z as f64
}

/// The metrics of B against reference A. Errors when the sizes differ.
pub fn compare(a: &Image, b: &Image) -> Result<Metrics, String> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(format!("the images differ in size: A is {}×{}, B is {}×{}", a.width, a.height, b.width, b.height));
    }
    if a.pixels.is_empty() {
        return Err("the images are empty".into());
    }
    let peak = a.pixels.iter().map(|p| p.max_element() as f64).fold(1.0f64, f64::max);
    let (mut se, mut max_abs, mut rel) = (0.0f64, 0.0f64, 0.0f64);
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        for (x, y) in pa.to_array().into_iter().zip(pb.to_array()) {
            let (x, y) = (x as f64, y as f64);
            let d = (x - y).abs();
            se += d * d;
            max_abs = max_abs.max(d);
            rel += d / (x.abs() + REL_EPS as f64);
        }
    }
    let n = (a.pixels.len() * 3) as f64;
    let rmse = (se / n).sqrt();
    let psnr = if rmse > 0.0 { 20.0 * (peak / rmse).log10() } else { f64::INFINITY };
    Ok(Metrics { rmse, psnr, max_abs, mean_rel: rel / n, ssim: ssim(a, b, peak), peak })
}

/// Mean SSIM of the luminances (see the module doc), for images of equal size.
pub fn ssim(a: &Image, b: &Image, peak: f64) -> f64 {
    let (w, h) = (a.width as usize, a.height as usize);
    let ya: Vec<f64> = a.pixels.iter().map(|&p| luminance(p)).collect();
    let yb: Vec<f64> = b.pixels.iter().map(|&p| luminance(p)).collect();
    let g: Vec<f64> =
        (-SSIM_RADIUS..=SSIM_RADIUS).map(|d| (-(d * d) as f64 / (2.0 * SSIM_SIGMA * SSIM_SIGMA)).exp()).collect();
    // Separable weighted sums of x, y, x², y², xy, with the weight sum for renormalisation.
    let fields = |i: usize| -> [f64; 6] {
        let (x, y) = (ya[i], yb[i]);
        [1.0, x, y, x * x, y * y, x * y]
    };
    let mut rows = vec![[0.0f64; 6]; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0.0; 6];
            for (k, &gk) in g.iter().enumerate() {
                let xx = x as i64 + k as i64 - SSIM_RADIUS;
                if xx < 0 || xx >= w as i64 {
                    continue;
                }
                for (s, f) in acc.iter_mut().zip(fields(y * w + xx as usize)) {
                    *s += gk * f;
                }
            }
            rows[y * w + x] = acc;
        }
    }
    let (c1, c2) = ((SSIM_K.0 * peak).powi(2), (SSIM_K.1 * peak).powi(2));
    let valid = w >= 11 && h >= 11;
    let r = SSIM_RADIUS as usize;
    let (mut sum, mut count) = (0.0, 0usize);
    for y in 0..h {
        for x in 0..w {
            if valid && (x < r || y < r || x + r >= w || y + r >= h) {
                continue;
            }
            let mut acc = [0.0; 6];
            for (k, &gk) in g.iter().enumerate() {
                let yy = y as i64 + k as i64 - SSIM_RADIUS;
                if yy < 0 || yy >= h as i64 {
                    continue;
                }
                for (s, f) in acc.iter_mut().zip(rows[yy as usize * w + x]) {
                    *s += gk * f;
                }
            }
            let wsum = acc[0];
            let (mx, my) = (acc[1] / wsum, acc[2] / wsum);
            let vx = acc[3] / wsum - mx * mx;
            let vy = acc[4] / wsum - my * my;
            let cxy = acc[5] / wsum - mx * my;
            sum += (2.0 * mx * my + c1) * (2.0 * cxy + c2) / ((mx * mx + my * my + c1) * (vx + vy + c2));
            count += 1;
        }
    }
    sum / count.max(1) as f64
}

/// Per-pixel error for the heat map: sqrt(mean over R, G, B of (a − b)²), same units as A.
pub fn error_map(a: &Image, b: &Image) -> Result<Vec<f32>, String> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(format!("the images differ in size: A is {}×{}, B is {}×{}", a.width, a.height, b.width, b.height));
    }
    Ok(a.pixels.iter().zip(&b.pixels).map(|(pa, pb)| ((*pa - *pb).length_squared() / 3.0).sqrt()).collect())
}

/// A perceptually ordered colour map (the "inferno" ramp, 6 stops, linear between them):
/// t ∈ [0, 1] → sRGB bytes.
pub fn colormap(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 6] = [
        [0.0, 0.0, 4.0],
        [66.0, 10.0, 104.0],
        [147.0, 38.0, 103.0],
        [221.0, 81.0, 58.0],
        [252.0, 165.0, 10.0],
        [252.0, 255.0, 164.0],
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) } * (STOPS.len() - 1) as f32;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f32;
    std::array::from_fn(|c| (STOPS[i][c] * (1.0 - f) + STOPS[i + 1][c] * f).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: u32, h: u32) -> Image {
        let mut img = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                img.set(x, y, Vec3::new(x as f32 / w as f32, y as f32 / h as f32, 0.25));
            }
        }
        img
    }

    #[test]
    fn identical_images_have_zero_rmse_infinite_psnr_and_ssim_one() {
        let a = ramp(32, 20);
        let m = compare(&a, &a).unwrap();
        assert_eq!(m.rmse, 0.0);
        assert_eq!(m.psnr, f64::INFINITY);
        assert_eq!(m.max_abs, 0.0);
        assert_eq!(m.mean_rel, 0.0);
        assert!((m.ssim - 1.0).abs() < 1e-12, "{}", m.ssim);
    }

    #[test]
    fn a_constant_offset_has_that_rmse_and_psnr() {
        // B = A + 0.1 on every channel: RMSE = max_abs = 0.1, PSNR = 20 log10(1/0.1) = 20 dB
        // (peak 1: A ≤ 1). Tolerance 1e-6: f32 storage of the pixels.
        let a = ramp(16, 16);
        let mut b = a.clone();
        for p in &mut b.pixels {
            *p += Vec3::splat(0.1);
        }
        let m = compare(&a, &b).unwrap();
        assert!((m.rmse - 0.1).abs() < 1e-6, "{}", m.rmse);
        assert!((m.max_abs - 0.1).abs() < 1e-6);
        assert!((m.psnr - 20.0).abs() < 1e-4, "{}", m.psnr);
        // A luminance offset lowers SSIM only through the mean term: still close to 1, below it.
        assert!(m.ssim < 1.0 && m.ssim > 0.9, "{}", m.ssim);
    }

    #[test]
    fn one_wrong_pixel_has_its_rmse_and_max() {
        // One channel off by 1 among 10·10·3 values: RMSE = sqrt(1/300).
        let a = Image::new(10, 10);
        let mut b = a.clone();
        b.pixels[37].y = 1.0;
        let m = compare(&a, &b).unwrap();
        assert!((m.rmse - (1.0f64 / 300.0).sqrt()).abs() < 1e-9);
        assert_eq!(m.max_abs, 1.0);
        assert!((m.mean_rel - 100.0 / 300.0).abs() < 1e-6, "{}", m.mean_rel); // 1/(0 + 0.01), one in 300
    }

    #[test]
    fn different_sizes_are_a_clear_error() {
        let e = compare(&Image::new(4, 3), &Image::new(3, 4)).unwrap_err();
        assert!(e.contains("differ in size") && e.contains("4×3") && e.contains("3×4"), "{e}");
    }

    #[test]
    fn colormap_runs_dark_to_light() {
        assert_eq!(colormap(0.0), [0, 0, 4]);
        assert_eq!(colormap(1.0), [252, 255, 164]);
        assert_eq!(colormap(f32::NAN), [0, 0, 4]);
    }
}
