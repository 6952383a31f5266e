//! Chi-squared goodness-of-fit tests of the lobe samplers against their pdfs (as pbrt's
//! `bsdfs_test.cpp` and Mitsuba's `chi2.py` do).
//!
//! Each test draws [`SAMPLES`] directions with a fixed seed and bins them in polar
//! coordinates (θ, φ) around N, over a window of the hemisphere that holds the lobe
//! ([`Window`]), plus one bin for everything else (outside the window, or rejected because
//! under the surface). The expected count of a bin is SAMPLES·∫_bin pdf dω, integrated by the
//! midpoint rule on SUB × SUB cells per bin; the remaining bin expects SAMPLES·(1 − Σ). Bins expecting fewer than 5 are pooled (the
//! usual validity rule of the χ² approximation). A bin that expects nothing but receives
//! samples fails at once.
//!
//! Significance: the family of [`TESTS`] tests (4 incidence angles × (1 Lambert + 4 Phong
//! exponents + 4 Blinn-Phong exponents)) has a family-wise false-failure rate of
//! [`FAMILY_ALPHA`] = 1 %; by the Šidák correction each test fails when its p-value is below
//! 1 − (1 − 0.01)^(1/36) ≈ 2.79e-4. The seeds are fixed, so the outcome is reproducible.

use glam::{Vec2, Vec3};

use super::basis;

pub const INCIDENCE_DEG: [f32; 4] = [0.0, 30.0, 60.0, 85.0];
pub const LOBE_EXPONENTS: [f32; 4] = [1.0, 10.0, 100.0, 1000.0];
/// Number of χ² tests in the family: 4 Lambert + 16 Phong + 16 Blinn-Phong.
pub const TESTS: u32 = 36;
/// Family-wise probability of a false failure.
pub const FAMILY_ALPHA: f64 = 0.01;
const SAMPLES: usize = 200_000;
const N_THETA: usize = 24;
const N_PHI: usize = 24;
const SUB: usize = 12;

/// Per-test p-value threshold, Šidák: 1 − (1 − α_family)^(1/m).
pub fn sidak_threshold() -> f64 {
    1.0 - (1.0 - FAMILY_ALPHA).powf(1.0 / TESTS as f64)
}

/// Angular radius of a cos^n lobe: k times the angle where cos^n α falls to 1e-6, at most π.
pub fn lobe_radius(exponent: f32, k: f64) -> f64 {
    let c = (1e-6f64.ln() / exponent.max(1e-3) as f64).exp();
    (k * c.acos()).min(std::f64::consts::PI)
}

/// SplitMix64 stream of uniforms in [0, 1) (tests only; the engines use PCG32).
struct TestRng(u64);

impl TestRng {
    fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 40) as f32 * (1.0 / 16_777_216.0)
    }
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 terms: ~1e-15 relative).
pub fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x)Γ(1 − x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Q(a, x) = Γ(a, x)/Γ(a), the regularized upper incomplete gamma function: the series for
/// P when x < a + 1, else Lentz's continued fraction for Q (Numerical Recipes §6.2).
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let ln_pre = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let (mut ap, mut del) = (a, 1.0 / a);
        let mut sum = del;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        1.0 - sum * ln_pre.exp()
    } else {
        const TINY: f64 = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < TINY {
                d = TINY;
            }
            c = b + an / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        ln_pre.exp() * h
    }
}

/// P(χ²_dof > x): the p-value of a χ² statistic x with `dof` degrees of freedom.
pub fn chi2_sf(x: f64, dof: f64) -> f64 {
    gamma_q(0.5 * dof, 0.5 * x)
}

/// The part of the hemisphere around N where a lobe has its weight, in the polar angle θ
/// from N and the azimuth φ of the frame `basis(N)` (radians). Everything outside it (and
/// every rejected sample) falls into one remaining bin.
#[derive(Debug, Clone, Copy)]
pub struct Window {
    pub theta: (f64, f64),
    pub phi: (f64, f64),
}

impl Window {
    pub const HEMISPHERE: Window =
        Window { theta: (0.0, std::f64::consts::FRAC_PI_2), phi: (0.0, 2.0 * std::f64::consts::PI) };

    /// The window around a lobe centred at polar angle `theta_c`, azimuth π (where R_v lies
    /// for V at azimuth 0), of angular radius `w`: the θ range is clipped to the hemisphere,
    /// so the horizon is a bin edge and the midpoint rule never straddles its discontinuity.
    pub fn around(theta_c: f64, w: f64) -> Window {
        use std::f64::consts::{FRAC_PI_2, PI};
        let lo = (theta_c - w).max(0.0);
        let hi = (theta_c + w).min(FRAC_PI_2);
        if lo <= 0.0 || w >= FRAC_PI_2 {
            return Window { theta: (0.0, hi), phi: (0.0, 2.0 * PI) };
        }
        let d = (1.2 * (w.sin() / theta_c.sin()).min(1.0).asin()).min(PI);
        Window { theta: (lo, hi), phi: (PI - d, PI + d) }
    }
}

/// Runs one χ² test and panics (naming it) if its p-value is below the Šidák threshold.
/// Directions are binned in [`N_THETA`] × [`N_PHI`] cells of `window` around N, plus one
/// bin for the rest of the sphere and the rejected samples.
pub fn chi2_lobe_test(
    name: &str,
    seed: u64,
    n: Vec3,
    window: Window,
    mut sample: impl FnMut(Vec2) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f64,
) {
    use std::f64::consts::PI;
    let (t, b) = basis(n);
    let Window { theta: (th0, th1), phi: (ph0, ph1) } = window;
    let (dth, dph) = ((th1 - th0) / N_THETA as f64, (ph1 - ph0) / N_PHI as f64);
    let nbins = N_THETA * N_PHI;
    let bin_of = |l: Vec3| -> usize {
        let (x, y, z) = (l.dot(t) as f64, l.dot(b) as f64, l.dot(n) as f64);
        let th = z.clamp(-1.0, 1.0).acos();
        let ph = y.atan2(x).rem_euclid(2.0 * PI);
        if th < th0 || th >= th1 || ph < ph0 || ph >= ph1 {
            return nbins;
        }
        let i = (((th - th0) / dth) as usize).min(N_THETA - 1);
        let j = (((ph - ph0) / dph) as usize).min(N_PHI - 1);
        i * N_PHI + j
    };
    let mut observed = vec![0.0f64; nbins + 1]; // last: outside the window, or rejected
    let mut rng = TestRng(seed.wrapping_mul(0x2545_f491_4f6c_dd1d) ^ 0x1234_5678);
    for _ in 0..SAMPLES {
        let u = Vec2::new(rng.next_f32(), rng.next_f32());
        match sample(u) {
            Some(l) => {
                assert!(l.is_finite() && (l.length() - 1.0).abs() < 1e-3, "{name}: sample {l} is not a unit vector");
                observed[bin_of(l)] += 1.0;
            }
            None => observed[nbins] += 1.0,
        }
    }
    let mut expected = vec![0.0f64; nbins + 1];
    for i in 0..N_THETA {
        for j in 0..N_PHI {
            let mut s = 0.0;
            for si in 0..SUB {
                let th = th0 + (i as f64 + (si as f64 + 0.5) / SUB as f64) * dth;
                let (st, ct) = th.sin_cos();
                for sj in 0..SUB {
                    let ph = ph0 + (j as f64 + (sj as f64 + 0.5) / SUB as f64) * dph;
                    let l = (t * (st * ph.cos()) as f32 + b * (st * ph.sin()) as f32 + n * ct as f32).normalize();
                    s += pdf(l) * st;
                }
            }
            expected[i * N_PHI + j] = s * dth * dph / (SUB * SUB) as f64 * SAMPLES as f64;
        }
    }
    let inside: f64 = expected[..nbins].iter().sum::<f64>() / SAMPLES as f64;
    assert!(inside < 1.0 + 5e-3, "{name}: the pdf integrates to {inside} > 1 over the window");
    expected[nbins] = ((1.0 - inside) * SAMPLES as f64).max(0.0);

    // Pool the bins that expect fewer than 5 samples, smallest first.
    let mut order: Vec<usize> = (0..=nbins).collect();
    order.sort_by(|&i, &j| expected[i].total_cmp(&expected[j]));
    let (mut chi2, mut dof) = (0.0f64, 0i64);
    let (mut pool_e, mut pool_o) = (0.0f64, 0.0f64);
    for &i in &order {
        let (e, o) = (expected[i], observed[i]);
        if e < 1e-9 * SAMPLES as f64 {
            // pbrt's rule: a bin the midpoint rule sees as empty may still hold a sliver of
            // the lobe (a ring cut by the horizon); more than 1e-5·SAMPLES there is a failure.
            assert!(
                o <= 1e-5 * SAMPLES as f64 || (i == nbins && o <= 1e-4 * SAMPLES as f64),
                "{name}: bin {i} expects {e} but received {o} samples"
            );
            pool_o += o;
            continue;
        }
        if pool_e < 5.0 || e < 5.0 {
            pool_e += e;
            pool_o += o;
            if pool_e >= 5.0 {
                chi2 += (pool_o - pool_e).powi(2) / pool_e;
                dof += 1;
                pool_e = 0.0;
                pool_o = 0.0;
            }
            continue;
        }
        chi2 += (o - e).powi(2) / e;
        dof += 1;
    }
    if pool_e > 0.0 {
        chi2 += (pool_o - pool_e).powi(2) / pool_e;
        dof += 1;
    }
    let dof = (dof - 1).max(1) as f64;
    let p = chi2_sf(chi2, dof);
    let threshold = sidak_threshold();
    assert!(p >= threshold, "{name}: χ² = {chi2:.1} with {dof} dof, p = {p:.3e} < {threshold:.3e} (Šidák threshold)");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_survival_function_matches_tabulated_values() {
        // Standard table values (critical points at p = 0.05 and 0.01) and the closed form
        // P(χ²₂ > x) = e^(−x/2); tolerance 1e-5 covers the 6-digit table entries.
        assert!((chi2_sf(3.841_459, 1.0) - 0.05).abs() < 1e-5);
        assert!((chi2_sf(18.307_04, 10.0) - 0.05).abs() < 1e-5);
        assert!((chi2_sf(6.634_897, 1.0) - 0.01).abs() < 1e-5);
        assert!((chi2_sf(124.3421, 100.0) - 0.05).abs() < 1e-5);
        assert!((chi2_sf(3.0, 2.0) - (-1.5f64).exp()).abs() < 1e-12);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((sidak_threshold() - 2.7914e-4).abs() < 1e-7, "{}", sidak_threshold());
    }
}
