//! Reproducible randomness: every random number is a function of (seed, pixel, sample, …), so
//! the same seed gives the same image on 1 thread or on N.

use glam::{Vec2, Vec3};

/// PCG32 (O'Neill 2014, XSH-RR output): small, fast, statistically solid.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
    inc: u64,
}

/// SplitMix64 finaliser: a bijective 64-bit mix, to turn structured keys into seeds.
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    /// A stream for (seed, pixel, sample): distinct keys give independent-looking streams.
    pub fn new(seed: u64, pixel: u64, sample: u64) -> Rng {
        let a = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
        let b = mix64(a ^ pixel.wrapping_mul(0xd1b5_4a32_d192_ed03));
        let c = mix64(b ^ sample.wrapping_mul(0x8cb9_2ba7_2f3d_8dd7));
        let mut r = Rng { state: 0, inc: (mix64(c ^ 0x5851_f42d_4c95_7f2d) << 1) | 1 };
        r.next_u32();
        r.state = r.state.wrapping_add(c);
        r.next_u32();
        r
    }

    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1): 24 random bits, so 1.0 is never returned.
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    pub fn next_2d(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }
}

/// Kensler's hashed permutation of [0, n) ("Correlated Multi-Jittered Sampling", 2013):
/// element i of a random permutation chosen by `key`, without storing it.
pub fn permute(mut i: u32, n: u32, key: u32) -> u32 {
    if n <= 1 {
        return 0;
    }
    let mut w = n - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        i ^= key;
        i = i.wrapping_mul(0xe170_893d);
        i ^= key >> 16;
        i ^= (i & w) >> 4;
        i ^= key >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= key >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | (key >> 27));
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            break;
        }
    }
    (i.wrapping_add(key)) % n
}

/// Sample s of n stratified in [0, 1)²: jittered grid when n is a square, otherwise a Latin
/// hypercube (each of n rows and n columns holds one sample). `key` decorrelates pixels.
pub fn stratified_2d(s: u32, n: u32, key: u32, rng: &mut Rng) -> Vec2 {
    let k = (n as f64).sqrt() as u32;
    let j = rng.next_2d();
    if k * k == n {
        let (sx, sy) = (s % k, s / k);
        Vec2::new((sx as f32 + j.x) / k as f32, (sy as f32 + j.y) / k as f32)
    } else {
        let p = permute(s, n, key);
        Vec2::new((s as f32 + j.x) / n as f32, (p as f32 + j.y) / n as f32)
    }
}

/// An orthonormal basis (t, b) with t × b = n (Duff et al. 2017); lives in
/// `illum_core::shading` beside the lobe samplers that use it.
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    illum_core::shading::basis(n)
}

/// Cosine-weighted direction on the hemisphere around unit `n` (Malley's method):
/// pdf = cos θ / π per steradian ([`illum_core::shading::lambert::sample_lambert`]).
pub fn cosine_hemisphere(n: Vec3, u: Vec2) -> Vec3 {
    illum_core::shading::lambert::sample_lambert(n, u)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_permutation() {
        for n in [1u32, 2, 3, 7, 16, 33, 100] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let p = permute(i, n, 0x1234_5678);
                assert!(!seen[p as usize]);
                seen[p as usize] = true;
            }
        }
    }

    #[test]
    fn basis_is_orthonormal() {
        let mut rng = Rng::new(1, 2, 3);
        for _ in 0..1000 {
            let n = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, rng.next_f32() - 0.5).normalize();
            let (t, b) = basis(n);
            assert!(t.dot(n).abs() < 1e-5 && b.dot(n).abs() < 1e-5 && t.dot(b).abs() < 1e-5);
            assert!((t.length() - 1.0).abs() < 1e-5 && (b.length() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn cosine_hemisphere_mean_cosine_is_two_thirds() {
        // E[cos θ] under pdf cos θ/π is 2/3; 100k samples give a standard error ≈ 0.0007,
        // so 0.005 is > 7 standard errors.
        let mut rng = Rng::new(7, 0, 0);
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let m: f64 = (0..100_000).map(|_| cosine_hemisphere(n, rng.next_2d()).dot(n) as f64).sum::<f64>() / 1e5;
        assert!((m - 2.0 / 3.0).abs() < 5e-3, "{m}");
    }
}
