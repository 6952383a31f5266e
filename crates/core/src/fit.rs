//! Phong → Blinn-Phong exponent fit: the lecture's "Approximating Phong" slide as a number.
//!
//! For a view direction V at incidence θ_v from N (in the x–z plane), the Blinn-Phong exponent
//! n_b that best matches the normalised Phong lobe of exponent n_p is the minimiser of
//! ```text
//! E(n_b) = ∫_{Ω+} [f_P(L; n_p) − f_B(L; n_b)]² · cos θ_l dω_L
//! f_P = (n_p+2)/(2π) · max(V·R, 0)^n_p                         (shading::phong::phong_f)
//! f_B = (n_b+2)(n_b+4)/(8π(2^(−n_b/2) + n_b)) · max(N·H, 0)^n_b   (shading::blinn_phong::blinn_phong_f)
//! ```
//! over the hemisphere Ω+ of light directions L (cos θ_l = N·L > 0): least squares, weighted by
//! cos θ_l. The residual reported is the relative L2 error
//! `r(n_b) = sqrt(E(n_b) / ∫ f_P² cos θ_l dω)` (dimensionless: 0 = identical lobes, 1 = as far
//! off as a zero lobe). The rule of thumb n_b = 4·n_p is reported with its residual r(4·n_p).
//!
//! Quadrature: midpoint rule in polar coordinates (α, φ) around the mirror direction R_v of V,
//! α ∈ [0, α_max] where both lobes still hold weight (cos^n α ≥ 1e-9 for the Phong lobe; twice
//! the half-vector angle for the Blinn-Phong lobe, since L moves about R_v twice as fast as H
//! about N); directions below the horizon contribute 0. The minimum is bracketed by a scan in
//! log n_b and refined by golden-section search to a relative 1e-5 in n_b.

use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::{Mutex, OnceLock};

use glam::Vec3;

use crate::shading::blinn_phong::blinn_phong_f;
use crate::shading::phong::phong_f;
use crate::shading::reflect;

/// The result of one fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// n_p, the Phong exponent fitted.
    pub phong: f64,
    /// θ_v, degrees from N.
    pub incidence_deg: f64,
    /// n_b, the best Blinn-Phong exponent.
    pub blinn: f64,
    /// r(n_b), relative L2 error (dimensionless).
    pub residual: f64,
    /// r(4·n_p), the rule of thumb's relative L2 error.
    pub rule_of_thumb_residual: f64,
}

const RINGS: usize = 400; // α cells; the lobes span ≥ ~40 cells at every exponent
const SPOKES: usize = 80; // φ cells over [0, π]
const LOBE_EPS: f64 = 1e-9; // cos^n α below this carries no weight (squared: 1e-18)

/// α at which cos^n α falls to LOBE_EPS (π for n < 1, where the lobe is wide).
fn lobe_angle(n: f64) -> f64 {
    if n < 1.0 {
        return PI;
    }
    (LOBE_EPS.ln() / n).exp().acos()
}

/// The view vector at incidence θ_v (radians) with N = +z.
pub fn view_at(theta_v: f64) -> Vec3 {
    Vec3::new(theta_v.sin() as f32, 0.0, theta_v.cos() as f32)
}

/// (E(n_b), ∫ f_P² cos θ_l dω) for one view angle, by the quadrature described above.
pub fn error_integrals(n_p: f64, n_b: f64, theta_v: f64) -> (f64, f64) {
    let n = Vec3::Z;
    let v = view_at(theta_v);
    let axis = reflect(v, n);
    let alpha_max = (1.2 * lobe_angle(n_p).max(2.0 * lobe_angle(n_b))).min(PI);
    // R_v lies in the plane of incidence (x–z), so b = +y is perpendicular to it and the
    // integrand is even in φ (the mirror y → −y): φ runs over [0, π] only, counted twice.
    let b = Vec3::Y;
    let t = b.cross(axis).normalize();
    let (da, dp) = (alpha_max / RINGS as f64, PI / SPOKES as f64);
    let (mut err, mut norm) = (0.0, 0.0);
    for i in 0..RINGS {
        let al = (i as f64 + 0.5) * da;
        let (sa, ca) = al.sin_cos();
        let (mut ring_e, mut ring_n) = (0.0, 0.0);
        for j in 0..SPOKES {
            let p = (j as f64 + 0.5) * dp;
            let l = (t * (sa * p.cos()) as f32 + b * (sa * p.sin()) as f32 + axis * ca as f32).normalize();
            let cos_l = n.dot(l) as f64;
            if cos_l <= 0.0 {
                continue;
            }
            let fp = phong_f(n, l, v, n_p as f32) as f64;
            let fb = blinn_phong_f(n, l, v, n_b as f32) as f64;
            ring_e += (fp - fb).powi(2) * cos_l;
            ring_n += fp * fp * cos_l;
        }
        err += ring_e * sa;
        norm += ring_n * sa;
    }
    (2.0 * err * da * dp, 2.0 * norm * da * dp)
}

/// r(n_b) = sqrt(E(n_b) / ∫ f_P² cos θ_l dω), dimensionless.
pub fn residual(n_p: f64, n_b: f64, incidence_deg: f64) -> f64 {
    let (e, z) = error_integrals(n_p, n_b, incidence_deg.to_radians());
    if z > 0.0 {
        (e / z).sqrt()
    } else {
        0.0
    }
}

/// Fits n_b for Phong exponent `n_p` ≥ 0 and view incidence `incidence_deg` ∈ [0, 90).
pub fn fit(n_p: f64, incidence_deg: f64) -> Result<Fit, String> {
    if !(n_p.is_finite() && (0.0..=1e5).contains(&n_p)) {
        return Err(format!("the Phong exponent must be in 0 ..= 100000, got {n_p}"));
    }
    if !(incidence_deg.is_finite() && (0.0..90.0).contains(&incidence_deg)) {
        return Err(format!("the incidence must be in 0 ..< 90 degrees, got {incidence_deg}"));
    }
    let r = |nb: f64| residual(n_p, nb, incidence_deg);
    // Scan ln n_b over [ln 1e-3, ln(64 n_p + 64)]: wide enough for every incidence < 90°.
    let (lo, hi) = (1e-3f64.ln(), (64.0 * n_p + 64.0).ln());
    const SCAN: usize = 48;
    let xs: Vec<f64> = (0..=SCAN).map(|k| lo + (hi - lo) * k as f64 / SCAN as f64).collect();
    let ys: Vec<f64> = xs.iter().map(|&x| r(x.exp())).collect();
    let k = (0..ys.len()).min_by(|&a, &b| ys[a].total_cmp(&ys[b])).unwrap_or(0);
    let (mut a, mut b) = (xs[k.saturating_sub(1)], xs[(k + 1).min(SCAN)]);
    // Golden section on ln n_b: the bracket shrinks by 0.618 per step, to 1e-5 relative in n_b.
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (r(c.exp()), r(d.exp()));
    while b - a > 1e-5 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = r(c.exp());
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = r(d.exp());
        }
    }
    let x = 0.5 * (a + b);
    let blinn = x.exp();
    Ok(Fit { phong: n_p, incidence_deg, blinn, residual: r(blinn), rule_of_thumb_residual: r(4.0 * n_p) })
}

/// n_b for a material's `exponent_from = "phong"`: the fit at normal incidence (θ_v = 0),
/// cached per exponent (the fit costs ~0.1 s; a scene may name the same exponent many times).
pub fn blinn_from_phong(n_p: f32) -> Result<f32, String> {
    static CACHE: OnceLock<Mutex<HashMap<u32, f32>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(&nb) = cache.lock().ok().as_ref().and_then(|m| m.get(&n_p.to_bits())) {
        return Ok(nb);
    }
    let nb = fit(n_p as f64, 0.0)?.blinn as f32;
    if let Ok(mut m) = cache.lock() {
        m.insert(n_p.to_bits(), nb);
    }
    Ok(nb)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An independent E(n_b): a (θ, φ) grid around N over the hemisphere (not around R_v),
    /// with the lobes written out here from their equations (not through shading::).
    fn independent_error(n_p: f64, n_b: f64, theta_v: f64) -> f64 {
        let v = [theta_v.sin(), 0.0, theta_v.cos()];
        let norm_b = (n_b + 2.0) * (n_b + 4.0) / (8.0 * PI * ((-n_b / 2.0).exp2() + n_b));
        let (nt, np) = (1500, 600);
        let (dt, dp) = (PI / 2.0 / nt as f64, 2.0 * PI / np as f64);
        let mut sum = 0.0;
        for i in 0..nt {
            let th = (i as f64 + 0.5) * dt;
            let (st, ct) = th.sin_cos();
            for j in 0..np {
                let ph = (j as f64 + 0.5) * dp;
                let l = [st * ph.cos(), st * ph.sin(), ct];
                let r = [-l[0], -l[1], l[2]]; // 2(N·L)N − L with N = z
                let vr = (v[0] * r[0] + v[1] * r[1] + v[2] * r[2]).max(0.0);
                let h = [v[0] + l[0], v[1] + l[1], v[2] + l[2]];
                let hl = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
                let nh = (h[2] / hl).max(0.0);
                let fp = (n_p + 2.0) / (2.0 * PI) * vr.powf(n_p);
                let fb = norm_b * nh.powf(n_b);
                sum += (fp - fb).powi(2) * ct * st;
            }
        }
        sum * dt * dp
    }

    /// Ternary search of the independent E over ln n_b in [ln n_p, ln 16 n_p].
    fn independent_minimiser(n_p: f64, theta_v: f64) -> f64 {
        let (mut a, mut b) = ((n_p).ln(), (16.0 * n_p).ln());
        while b - a > 2e-3 {
            let (c, d) = (a + (b - a) / 3.0, b - (b - a) / 3.0);
            if independent_error(n_p, c.exp(), theta_v) < independent_error(n_p, d.exp(), theta_v) {
                b = d;
            } else {
                a = c;
            }
        }
        (0.5 * (a + b)).exp()
    }

    #[test]
    fn fit_matches_an_independent_minimisation() {
        // Tolerance 1 % in n_b: the error surface is flat near its minimum, so two quadratures
        // that agree on E to ~1e-4 place the minimum within a fraction of a percent.
        for (n_p, deg) in [(8.0, 0.0), (32.0, 0.0), (32.0, 45.0)] {
            let f = fit(n_p, deg).unwrap();
            let m = independent_minimiser(n_p, f64::to_radians(deg));
            assert!((f.blinn - m).abs() / m < 0.01, "n_p = {n_p}, θ = {deg}: fit {} vs independent {m}", f.blinn);
        }
    }

    #[test]
    fn residual_matches_the_independent_quadrature() {
        // Same quantity, two quadratures: relative 1e-3 on E.
        let (n_p, n_b, th) = (16.0, 60.0, 30f64.to_radians());
        let (e, _) = error_integrals(n_p, n_b, th);
        let e2 = independent_error(n_p, n_b, th);
        assert!((e - e2).abs() / e2 < 1e-3, "{e} vs {e2}");
    }

    #[test]
    fn normal_incidence_fit_is_near_the_rule_of_thumb_and_beats_it() {
        for n_p in [8.0, 32.0, 128.0] {
            let f = fit(n_p, 0.0).unwrap();
            assert!(f.blinn > 2.0 * n_p && f.blinn < 8.0 * n_p, "{f:?}");
            assert!(f.residual <= f.rule_of_thumb_residual + 1e-9, "{f:?}");
        }
    }

    /// The ```toml example of docs/study-tools.md loads, and its comment's n_b is the fit's.
    #[test]
    fn study_tools_doc_example_converts_as_it_says() {
        let doc = include_str!("../../../docs/study-tools.md");
        let block = doc.split("```toml\n").nth(1).and_then(|b| b.split("```").next()).unwrap();
        let s = crate::scene::load_str(block, "docs/study-tools.md", crate::scene::Format::Toml, None).unwrap();
        // The doc prints n_b to 2 decimals.
        assert!((s.materials[0].shininess - 130.44).abs() < 0.006, "{}", s.materials[0].shininess);
    }

    #[test]
    fn zero_exponent_lobes_are_identical() {
        // n = 0: both normalised lobes are the constant 1/π, whatever n_b → 0 gives.
        assert!(residual(0.0, 0.0, 30.0) < 1e-6);
    }

    #[test]
    fn bad_arguments_are_errors() {
        assert!(fit(-1.0, 0.0).is_err());
        assert!(fit(8.0, 90.0).is_err());
        assert!(fit(f64::NAN, 0.0).is_err());
    }
}
