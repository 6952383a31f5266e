// The lecture's illumination models: WGSL twins of crates/core/src/shading and
// crates/core/src/light (same names, same argument order, same equations).
//
// Symbol table (conventions of crates/core/src/shading/mod.rs, stated once there):
//   n        N, unit shading normal, turned to face the viewer (surfaces are two-sided)
//   l        L, unit vector from the surface towards the light
//   v        V, unit vector from the surface towards the eye
//   r        R = 2(N·L)N − L, the mirror direction of L about N
//   h        H = (V + L)/|V + L|, the half vector
//   shininess n, the Phong exponent (≥ 0)
//   e        E, irradiance on a surface facing the light, W/m²
//   e_a      E_a, global ambient irradiance per RGB channel, W/m²
//   c_a      C_a, colour of the ambient light;  c_light  C_light, colour of a light
//   s        S ∈ [0, 1], visibility of the light
//   a        A(x), ambient-occlusion factor (1 without AO)
//   *_f()    BRDF values f (1/sr), excluding the cosine; the caller multiplies by max(N·L, 0)
//   conv     CONV_PHYSICAL | CONV_LECTURE;  model  MODEL_*
// The structs GpuMaterial, GpuLight and the constants come from the generated prelude.

// x^y for x ≥ 0, as Rust's f32::powf on the values the models use (0^0 = 1, 0^y = 0).
// GPU pow() is exp2(y·log2 x); near x = 1 log2 loses relative precision, and for y = 10⁴ the
// lobe's value would drift by ~1e-3. There ln x = 2·atanh(s), s = (x − 1)/(x + 1) (x − 1 is
// exact in f32 by Sterbenz's lemma) is summed to s¹¹: for x ∈ [0.7, 1.43], |s| < 0.18 and the
// truncation error is < 1e-10 relative.
fn powf(x: f32, y: f32) -> f32 {
    // Branch-free (software rasterisers run both sides of a branch): both logarithms, one exp2.
    let s = (x - 1.0) / (x + 1.0);
    let s2 = s * s;
    let ln_near = 2.0 * s * (1.0 + s2 * (1.0 / 3.0 + s2 * (0.2 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0 + s2 / 11.0)))));
    let near = x > 0.7 && x < 1.43;
    // pow(x, y) = exp2(y·log2 x); near 1, exp(y·ln x) = exp2(y·ln x·log2 e).
    let r = exp2(select(y * log2(x), y * ln_near * LOG2_E, near));
    return select(select(r, 0.0, !(x > 0.0)), 1.0, y == 0.0);
}

// f_d = ρd/π (1/sr).
fn lambert_f(rho_d: vec3<f32>) -> vec3<f32> {
    return rho_d * FRAC_1_PI;
}

// R = 2(N·L)N − L. This module-scope declaration shadows WGSL's builtin reflect(I, N) =
// I − 2(N·I)N, which takes the incident direction (builtin reflect(−L, N) = R): the twin keeps
// Rust's name, argument order and meaning; the kernel test would catch the builtin's sign.
fn reflect(l: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    return 2.0 * dot(n, l) * n - l;
}

// max(V·R, 0)^n, the lecture's cosine lobe.
fn phong_lobe(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, shininess: f32) -> f32 {
    let r = reflect(l, n);
    let v_dot_r = clamp(dot(v, r), 0.0, 1.0);
    return powf(v_dot_r, shininess);
}

// (n+2)/(2π)·max(V·R, 0)^n (1/sr).
fn phong_f(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, shininess: f32) -> f32 {
    return (shininess + 2.0) / (2.0 * PI) * phong_lobe(n, l, v, shininess);
}

// max(N·H, 0)^n; 0 where V + L = 0 (H undefined).
fn blinn_phong_lobe(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, shininess: f32) -> f32 {
    let h = v + l;
    let len = length(h);
    if !(len > 1e-12) {
        return 0.0;
    }
    let n_dot_h = clamp(dot(n, h) / len, 0.0, 1.0);
    return powf(n_dot_h, shininess);
}

// (n+2)(n+4)/(8π(2^(−n/2) + n)) (1/sr): directional albedo exactly 1 at normal incidence.
fn blinn_phong_norm(shininess: f32) -> f32 {
    let n = shininess;
    return (n + 2.0) * (n + 4.0) / (8.0 * PI * (exp2(-n / 2.0) + n));
}

fn blinn_phong_f(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, shininess: f32) -> f32 {
    return blinn_phong_norm(shininess) * blinn_phong_lobe(n, l, v, shininess);
}

// t²(3 − 2t), t = clamp((x − e0)/(e1 − e0), 0, 1). Shadows WGSL's builtin smoothstep, the same
// formula whose result is unspecified for e0 ≥ e1, so that the twin is exactly Rust's.
fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = clamp((x - e0) / (e1 - e0), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

// Warn's spot attenuation for cos α = −I·D (dimensionless), 0 outside the cone.
// cutoff θ and inner θ_inner in radians; falloff FALLOFF_WARN | FALLOFF_SMOOTH.
fn spot_factor(cos_alpha: f32, cutoff: f32, exponent: f32, falloff: u32, inner: f32) -> f32 {
    let cos_theta = cos(cutoff);
    if falloff == FALLOFF_WARN {
        // acos(−I·D) < θ ⇔ −I·D > cos θ.
        if cos_alpha > cos_theta {
            return powf(cos_alpha / cos_theta, exponent);
        }
        return 0.0;
    }
    return smoothstep(cos_theta, cos(inner), cos_alpha);
}

// What a light delivers at x (Rust: Light::sample). ok = false where it delivers nothing.
struct LightSample {
    l: vec3<f32>,
    // scene units; +inf (3.4e38) for directional lights
    distance: f32,
    // W/m²
    e: f32,
    ok: bool,
}

// E = Φ/(4πr²) (W/m²).
fn irradiance(power: f32, r: f32) -> f32 {
    return power / (4.0 * PI * r * r);
}

fn light_sample(light: GpuLight, x: vec3<f32>) -> LightSample {
    var out = LightSample(vec3<f32>(0.0), 0.0, 0.0, false);
    if light.kind == LIGHT_DIRECTIONAL {
        return LightSample(-light.direction, 3.4e38, light.power, true);
    }
    let to_light = light.position - x;
    let d = length(to_light);
    if !(d > 0.0) {
        return out;
    }
    let i = to_light / d;
    var k = 1.0;
    if light.kind == LIGHT_SPOT {
        k = spot_factor(-dot(i, light.direction), light.cutoff, light.exponent, light.falloff, light.inner);
        if k <= 0.0 {
            return out;
        }
    }
    var e = irradiance(light.power, d) * k;
    if light.range > 0.0 {
        // glTF's range window (Rust: Light::sample), E × clamp(1 − (d/range)⁴, 0, 1).
        let q = d / light.range;
        let q2 = q * q;
        let w = clamp(1.0 - q2 * q2, 0.0, 1.0);
        if !(w > 0.0) {
            return out;
        }
        e *= w;
    }
    return LightSample(i, d, e, true);
}

// Reflected radiance split by term, W/(m²·sr) (Rust: shading::Terms).
struct Terms {
    ambient: vec3<f32>,
    diffuse: vec3<f32>,
    specular: vec3<f32>,
}

// The cosine each model raises to the power n: clamp(V·R, 0, 1) (Phong) or clamp(N·H, 0, 1)
// (Blinn-Phong); ok = false where the lobe is 0 (Lambert; Blinn-Phong with V + L = 0). Both
// cosines are computed and one powf serves the model at hand: the same values as phong_lobe and
// blinn_phong_lobe, without a branch per model.
struct LobeCos {
    c: f32,
    ok: bool,
}

fn lobe_cos(model: u32, n: vec3<f32>, l: vec3<f32>, v: vec3<f32>) -> LobeCos {
    let is_phong = model == MODEL_PHONG;
    let h = v + l;
    let len = length(h);
    let c_phong = clamp(dot(v, reflect(l, n)), 0.0, 1.0);
    let c_blinn = clamp(dot(n, h) / len, 0.0, 1.0);
    return LobeCos(select(c_blinn, c_phong, is_phong), is_phong || (model == MODEL_BLINN_PHONG && len > 1e-12));
}

// The physical specular BRDF f_s without ρs (1/sr): phong_f or blinn_phong_f, 0 for Lambert.
fn specular_f(model: u32, n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, shininess: f32) -> f32 {
    let lc = lobe_cos(model, n, l, v);
    let norm = select(blinn_phong_norm(shininess), (shininess + 2.0) / (2.0 * PI), model == MODEL_PHONG);
    return select(0.0, norm * powf(lc.c, shininess), lc.ok);
}

// The lecture's unnormalised lobe spec_i (dimensionless), 0 where N·L ≤ 0.
fn specular_lobe(model: u32, n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, shininess: f32) -> f32 {
    let lc = lobe_cos(model, n, l, v);
    return select(0.0, powf(lc.c, shininess), lc.ok && dot(n, l) > 0.0);
}

// What light i adds: physical  S·C_light·E·max(N·L, 0)·[ρd/π + ρs·f_s];
// lecture  E·[C_amb·ρa + S·(C_diff·ρd·max(N·L, 0) + C_spec·C_light·ρs·spec)].
fn light_terms(m: GpuMaterial, conv: u32, n: vec3<f32>, v: vec3<f32>, l: vec3<f32>, e: f32, c_light: vec3<f32>, s: f32) -> Terms {
    let n_dot_l = max(dot(n, l), 0.0);
    let zero = vec3<f32>(0.0);
    if conv == CONV_PHYSICAL {
        if n_dot_l <= 0.0 || e <= 0.0 || s <= 0.0 {
            return Terms(zero, zero, zero);
        }
        let k = c_light * (s * e * n_dot_l);
        return Terms(zero, k * lambert_f(m.diffuse), k * m.specular * specular_f(m.model, n, l, v, m.shininess));
    }
    return Terms(
        m.ambient * e,
        m.diffuse * (e * s * n_dot_l),
        m.specular * c_light * (e * s * specular_lobe(m.model, n, l, v, m.shininess)),
    );
}

// The global ambient term: (ρa/π)·E_a·C_a·A (physical) or C_a·C_amb·ρa·E_a·A (lecture).
fn ambient_term(m: GpuMaterial, conv: u32, e_a: vec3<f32>, c_a: vec3<f32>, a: f32) -> vec3<f32> {
    if conv == CONV_PHYSICAL {
        return m.ambient * FRAC_1_PI * e_a * c_a * a;
    }
    return c_a * m.ambient * e_a * a;
}
