//! x^n for the specular lobes: one function for a single point and for a block of points in
//! lanes, so that both give the same bits.
//!
//! libm's `powf` is a call per value that no compiler vectorises, and the lobes take one per
//! light per shading point. [`pow_lobe`] is straight-line f64 arithmetic with selects (no
//! branch, no table), which a loop over lanes compiles to vector instructions, and it is as
//! accurate as libm: log₂x from x's exponent and 2·atanh((m − 1)/(m + 1)) of its mantissa
//! m ∈ [√½, √2) (series to s¹⁹, |s| ≤ 0.172), y = n·log₂x, then 2^y from y's nearest integer
//! and e^(f·ln 2) of the rest f ∈ [−½, ½] (Taylor to f¹¹), both by Estrin's scheme. The f64
//! result is within a few 1e-14 of x^n relative (|y| ≤ 160), so rounding it to f32 gives the
//! correctly rounded x^n except within that distance of a halfway point (tested against
//! f64's `powf`).

/// x^n for x ∈ [0, 1] (or NaN) and finite n ≥ 0, as f32's `powf` defines it there: 1 where
/// n = 0 (NaN included), 0 where x = 0 < n, NaN where x is NaN and n ≠ 0; otherwise the
/// correctly rounded value but for the rare case above (never more than 1 ulp off). Inputs
/// outside the domain give some finite or infinite value, never a trap.
#[inline(always)]
pub fn pow_lobe(x: f32, n: f32) -> f32 {
    const LN2: f64 = std::f64::consts::LN_2;
    // Subnormal x (below 2^-126) scaled by 2^24, exactly.
    let tiny = x < f32::MIN_POSITIVE;
    let xs = if tiny { x * 16_777_216.0 } else { x };
    let b = xs.to_bits();
    let frac = b & 0x007F_FFFF;
    // Mantissas above √2 (0x3504F3) halved: m ∈ [√½, √2), the exponent one up.
    let big = frac > 0x0035_04F3;
    let e = (b >> 23) as i32 - 127 + i32::from(big) - if tiny { 24 } else { 0 };
    let m = f32::from_bits(frac | if big { 126 << 23 } else { 127 << 23 }) as f64;
    // ln m = 2·atanh(s), s = (m − 1)/(m + 1) (m − 1 exact).
    let s = (m - 1.0) / (m + 1.0);
    // The series by Estrin's scheme (short dependency chains for the one-point path).
    let z = s * s;
    let (z2, c) = (z * z, |k: i32| 2.0 / (2 * k + 1) as f64);
    let z4 = z2 * z2;
    let pair = |k: i32| c(k) + c(k + 1) * z;
    let p = (pair(0) + pair(2) * z2) + (pair(4) + pair(6) * z2) * z4 + pair(8) * (z4 * z4);
    let log2x = e as f64 + (p * s) * (1.0 / LN2);
    // y = n·log₂x within ±160 (2^±160 is far outside f32's range either way).
    let y = n as f64 * log2x;
    let y = if y < -160.0 { -160.0 } else { y };
    let y = if y > 160.0 { 160.0 } else { y };
    // k = y rounded to the nearest integer (1.5·2^52 added and taken away), f = y − k exact.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let t = y + ROUND;
    let k = t - ROUND;
    let g = (y - k) * LN2;
    // Taylor to g¹¹ (its remainder below 1e-14), by Estrin's scheme.
    const F: [f64; 12] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
    ];
    let g2 = g * g;
    let g4 = g2 * g2;
    let pair = |i: usize| F[i] + F[i + 1] * g;
    let q = (pair(0) + pair(2) * g2) + (pair(4) + pair(6) * g2) * g4 + (pair(8) + pair(10) * g2) * (g4 * g4);
    // 2^k from k's bits in t's mantissa (two's complement below 1.5·2^52).
    let ki = (t.to_bits() as i64).wrapping_sub(ROUND.to_bits() as i64);
    let scale = f64::from_bits((ki.wrapping_add(1023) as u64) << 52);
    let r = (q * scale) as f32;
    let r = if x == 0.0 { 0.0 } else { r };
    let r = if x.is_nan() { f32::NAN } else { r };
    if n == 0.0 {
        1.0
    } else {
        r
    }
}

/// [`pow_lobe`] of one value, for the scalar lobes: the same bits, without the arithmetic in
/// a lobe's commonest case, a cosine clamped to 0 (x = 0 < n gives +0 either way).
#[inline(always)]
pub fn pow_lobe_one(x: f32, n: f32) -> f32 {
    if x == 0.0 && n > 0.0 {
        0.0
    } else {
        pow_lobe(x, n)
    }
}

/// [`pow_lobe`] of every lane: `out[j] = pow_lobe(x[j], n[j])`, a loop that compiles to vector
/// instructions (f64 lanes).
#[inline(always)]
pub fn pow_lobe_lanes<const N: usize>(x: &[f32; N], n: &[f32; N], out: &mut [f32; N]) {
    for j in 0..N {
        out[j] = pow_lobe(x[j], n[j]);
    }
}

#[cfg(test)]
mod tests {
    use super::{pow_lobe, pow_lobe_one};

    /// The correctly rounded x^n (f64's `powf` rounded once to f32: its error, below 1e-16
    /// relative, decides a rounding only within that distance of a halfway point).
    fn reference(x: f32, n: f32) -> f32 {
        (x as f64).powf(n as f64) as f32
    }

    fn ulps(a: f32, b: f32) -> u32 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs() as u32
    }

    #[test]
    fn pow_lobe_is_the_correctly_rounded_power_on_the_lobes_domain() {
        let exponents =
            [1e-3, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 7.3, 10.0, 20.0, 32.0, 60.0, 100.0, 128.0, 1000.0, 1e4, 1e6];
        let (mut total, mut off) = (0u64, 0u64);
        for &n in &exponents {
            // Every f32 in [0.5, 1] at a stride, all of [1 − 2^-12, 1], and decades down to
            // subnormals.
            let mut xs: Vec<f32> = (0x3F00_0000u32..=0x3F80_0000).step_by(97).map(f32::from_bits).collect();
            xs.extend((0x3F7F_F000u32..=0x3F80_0000).map(f32::from_bits));
            xs.extend((1u32..0x3F00_0000).step_by(9973).map(f32::from_bits));
            for x in xs {
                let (got, want) = (pow_lobe(x, n), reference(x, n));
                assert_eq!(pow_lobe_one(x, n).to_bits(), got.to_bits(), "{x:e}^{n}: one value");
                total += 1;
                if got != want {
                    off += 1;
                    assert!(ulps(got, want) <= 1, "{x:e}^{n}: {got:e}, correctly rounded {want:e}");
                }
            }
        }
        // Off by one ulp only within ~1e-13 of a halfway point: a handful in millions at most.
        assert!(off * 100_000 < total, "{off} of {total} not correctly rounded");
    }

    #[test]
    fn pow_lobe_special_values_are_powf_s() {
        for n in [0.0f32, 0.5, 1.0, 60.0, 1e4] {
            for x in [0.0f32, 1.0, f32::NAN, f32::from_bits(1), f32::MIN_POSITIVE, 0.5] {
                let (got, want) = (pow_lobe(x, n), x.powf(n));
                assert_eq!(pow_lobe_one(x, n).to_bits(), got.to_bits(), "{x:e}^{n}: one value");
                assert!(
                    got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                    "{x:e}^{n}: {got:e} vs {want:e}"
                );
            }
        }
        // Exact powers of two and integer powers of exact values.
        assert_eq!(pow_lobe(0.5, 3.0), 0.125);
        assert_eq!(pow_lobe(0.25, 0.5), 0.5);
        assert_eq!(pow_lobe(0.75, 2.0), 0.5625);
    }
}
