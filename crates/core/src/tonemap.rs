//! Tone mapping: PNG = sRGB(tonemap(2^exposure · L)), 8 bits per channel.
//! EXR output is linear radiance and never passes through here.

use glam::Vec3;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tonemap {
    /// min(x, 1) per channel.
    Clamp,
    /// x / (1 + x) per channel (Reinhard et al. 2002, the simple global operator).
    Reinhard,
    /// Narkowicz's 2015 fit of the ACES filmic curve, clamped to [0, 1].
    Aces,
}

impl Tonemap {
    pub const NAMES: [&'static str; 3] = ["clamp", "reinhard", "aces"];
    pub fn parse(s: &str) -> Option<Tonemap> {
        match s {
            "clamp" => Some(Tonemap::Clamp),
            "reinhard" => Some(Tonemap::Reinhard),
            "aces" => Some(Tonemap::Aces),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Tonemap::Clamp => "clamp",
            Tonemap::Reinhard => "reinhard",
            Tonemap::Aces => "aces",
        }
    }

    /// Maps a linear value x ≥ 0 (already scaled by 2^exposure) into [0, 1].
    /// NaN maps to 0 and +inf to 1, so no pixel is ever undefined.
    pub fn apply(self, x: f32) -> f32 {
        if x.is_nan() {
            return 0.0;
        }
        let x = x.max(0.0);
        let y = match self {
            Tonemap::Clamp => x,
            Tonemap::Reinhard => {
                if x.is_infinite() {
                    1.0
                } else {
                    x / (1.0 + x)
                }
            }
            Tonemap::Aces => {
                if x > 1e4 {
                    // The rational fit tends to 2.51/2.43 > 1; it is clamped anyway.
                    1.0
                } else {
                    // Narkowicz 2015: (x(ax + b)) / (x(cx + d) + e).
                    let (a, b, c, d, e) = (2.51, 0.03, 2.43, 0.59, 0.14);
                    (x * (a * x + b)) / (x * (c * x + d) + e)
                }
            }
        };
        y.clamp(0.0, 1.0)
    }
}

/// The sRGB transfer function (IEC 61966-2-1) from linear [0, 1] to encoded [0, 1].
pub fn srgb_encode(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse sRGB transfer function.
pub fn srgb_decode(y: f32) -> f32 {
    if y <= 0.040_45 {
        y / 12.92
    } else {
        ((y + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear radiance → 8-bit sRGB, the PNG pipeline.
pub fn to_srgb8(l: Vec3, exposure: f32, tonemap: Tonemap) -> [u8; 3] {
    let s = exposure.exp2();
    let enc = |x: f32| (srgb_encode(tonemap.apply(x * s)) * 255.0 + 0.5).floor().clamp(0.0, 255.0) as u8;
    [enc(l.x), enc(l.y), enc(l.z)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tonemaps_are_monotonic_and_map_into_unit_interval() {
        for t in [Tonemap::Clamp, Tonemap::Reinhard, Tonemap::Aces] {
            let mut prev = 0.0;
            for i in 0..10_000 {
                let x = (i as f32 * 1e-3).powi(3);
                let y = t.apply(x);
                assert!((0.0..=1.0).contains(&y) && y >= prev, "{t:?} at {x}: {y} < {prev}");
                prev = y;
            }
            assert_eq!(t.apply(f32::INFINITY), 1.0);
            assert_eq!(t.apply(f32::NAN), 0.0);
        }
    }

    #[test]
    fn srgb_round_trips() {
        for i in 0..=100 {
            let x = i as f32 / 100.0;
            assert!((srgb_decode(srgb_encode(x)) - x).abs() < 1e-6);
        }
        assert_eq!(to_srgb8(Vec3::new(0.0, 1.0, 0.5), 0.0, Tonemap::Clamp), [0, 255, 188]);
    }
}
