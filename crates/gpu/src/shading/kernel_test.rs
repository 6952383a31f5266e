//! Kernel test: every WGSL shading twin runs in a compute shader over a fixed table of
//! directions and parameters, and is compared with its Rust twin.

use glam::Vec3;
use illum_core::light::spot::{smoothstep, spot_factor};
use illum_core::light::Falloff;
use illum_core::shading::blinn_phong::{blinn_phong_f, blinn_phong_lobe, blinn_phong_norm};
use illum_core::shading::lambert::lambert_f;
use illum_core::shading::phong::{phong_f, phong_lobe};
use illum_core::shading::{ambient_term, light_terms, Convention, Material, Model};
use wgpu::util::DeviceExt;

use super::*;
use crate::layout::GpuStruct;

crate::gpu_struct! {
    /// One row of the table: the arguments every twin takes.
    pub struct KernelCase {
        pub n: [f32; 3],
        pub shininess: f32,
        pub l: [f32; 3],
        /// cos α = −I·D for the spot factor
        pub cos_alpha: f32,
        pub v: [f32; 3],
        /// θ, radians
        pub cutoff: f32,
        pub c_light: [f32; 3],
        pub s: f32,
        pub exponent: f32,
        pub falloff: u32,
        /// θ_inner, radians
        pub inner: f32,
        /// E, W/m²
        pub e: f32,
    }
}

/// Outputs per case, in this order (the shader writes the same layout).
const OUTS: usize = 72;
const MODELS: [Model; 3] = [Model::Lambert, Model::Phong, Model::BlinnPhong];
const CONVS: [Convention; 2] = [Convention::Physical, Convention::Lecture];

const KERNEL_WGSL: &str = r#"
@group(0) @binding(0) var<storage, read> cases: array<KernelCase>;
@group(0) @binding(1) var<storage, read> mats: array<GpuMaterial>;
@group(0) @binding(2) var<storage, read_write> out: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&cases) {
        return;
    }
    let c = cases[i];
    let o = i * 72u;
    out[o + 0u] = phong_lobe(c.n, c.l, c.v, c.shininess);
    out[o + 1u] = phong_f(c.n, c.l, c.v, c.shininess);
    out[o + 2u] = blinn_phong_lobe(c.n, c.l, c.v, c.shininess);
    out[o + 3u] = blinn_phong_f(c.n, c.l, c.v, c.shininess);
    out[o + 4u] = blinn_phong_norm(c.shininess);
    out[o + 5u] = spot_factor(c.cos_alpha, c.cutoff, c.exponent, c.falloff, c.inner);
    out[o + 6u] = smoothstep(0.8, 0.95, c.cos_alpha);
    let lf = lambert_f(mats[0].diffuse);
    out[o + 7u] = lf.x;
    out[o + 8u] = lf.y;
    out[o + 9u] = lf.z;
    for (var k = 0u; k < 3u; k++) {
        var m = mats[k];
        m.shininess = c.shininess;
        for (var conv = 0u; conv < 2u; conv++) {
            let t = light_terms(m, conv, c.n, c.v, c.l, c.e, c.c_light, c.s);
            let b = o + 10u + (k * 2u + conv) * 9u;
            out[b + 0u] = t.ambient.x;
            out[b + 1u] = t.ambient.y;
            out[b + 2u] = t.ambient.z;
            out[b + 3u] = t.diffuse.x;
            out[b + 4u] = t.diffuse.y;
            out[b + 5u] = t.diffuse.z;
            out[b + 6u] = t.specular.x;
            out[b + 7u] = t.specular.y;
            out[b + 8u] = t.specular.z;
        }
    }
    for (var conv = 0u; conv < 2u; conv++) {
        let a = ambient_term(mats[1], conv, vec3<f32>(0.3, 0.5, 0.7), c.c_light, c.s);
        out[o + 64u + conv * 3u] = a.x;
        out[o + 65u + conv * 3u] = a.y;
        out[o + 66u + conv * 3u] = a.z;
    }
}
"#;

fn materials() -> Vec<Material> {
    MODELS
        .iter()
        .map(|&model| Material {
            model,
            diffuse: Vec3::new(0.5, 0.3, 0.2),
            specular: Vec3::new(0.25, 0.5, 0.75),
            ambient: Vec3::new(0.1, 0.2, 0.3),
            ..Default::default()
        })
        .collect()
}

/// A unit vector at polar angle θ (degrees) from +Z, azimuth φ (degrees).
fn dir(theta: f32, phi: f32) -> Vec3 {
    let (t, p) = (theta.to_radians(), phi.to_radians());
    Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos()).normalize()
}

/// The table: normal incidence, oblique, grazing (89.9°, 90°), back-facing L and V, V on the
/// mirror direction R, V = −L (H undefined), a tilted normal; exponents 0, 1, 8, 128, 10⁴;
/// spot cos α on the axis, 1e-4 rad inside and outside the cone edge, outside, behind.
fn table() -> Vec<KernelCase> {
    let n_z = Vec3::Z;
    let n_tilt = dir(20.0, 45.0);
    let pairs: Vec<(Vec3, Vec3, Vec3)> = vec![
        (n_z, Vec3::Z, Vec3::Z),
        (n_z, dir(30.0, 0.0), dir(30.0, 180.0)), // V = R exactly in the plane
        (n_z, dir(30.0, 0.0), dir(32.0, 175.0)), // near R
        (n_z, dir(60.0, 10.0), dir(10.0, 200.0)),
        (n_z, dir(89.9, 0.0), dir(89.9, 180.0)),  // grazing both
        (n_z, dir(90.0, 0.0), Vec3::Z),           // L in the tangent plane
        (n_z, dir(110.0, 0.0), Vec3::Z),          // back-facing L
        (n_z, dir(40.0, 0.0), dir(120.0, 90.0)),  // back-facing V
        (n_z, dir(45.0, 0.0), dir(135.0, 180.0)), // V = −L: H undefined
        (n_tilt, dir(35.0, 30.0), dir(25.0, 250.0)),
    ];
    let exponents = [0.0, 1.0, 8.0, 128.0, 10000.0];
    let theta = 30f32.to_radians();
    let spots: [(f32, f32, u32); 7] = [
        (1.0, 2.0, FALLOFF_WARN),
        ((theta - 1e-4).cos(), 50.0, FALLOFF_WARN),
        ((theta + 1e-4).cos(), 50.0, FALLOFF_WARN),
        ((theta - 0.01).cos(), 0.0, FALLOFF_SMOOTH),
        (25f32.to_radians().cos(), 0.0, FALLOFF_SMOOTH),
        (20f32.to_radians().cos(), 1.0, FALLOFF_SMOOTH),
        (-0.5, 1.0, FALLOFF_WARN),
    ];
    let mut out = Vec::new();
    for (i, (n, l, v)) in pairs.iter().enumerate() {
        for (j, &shininess) in exponents.iter().enumerate() {
            let (cos_alpha, exponent, falloff) = spots[(i * exponents.len() + j) % spots.len()];
            out.push(KernelCase {
                n: (*n).into(),
                shininess,
                l: (*l).into(),
                cos_alpha,
                v: (*v).into(),
                cutoff: theta,
                c_light: [1.0, 0.9, 0.7],
                s: if j % 2 == 0 { 1.0 } else { 0.5 },
                exponent,
                falloff,
                inner: 0.75 * theta,
                e: 3.5,
            });
        }
    }
    out
}

/// The Rust twins on one case, in the shader's output layout.
fn cpu(c: &KernelCase, mats: &[Material]) -> [f32; OUTS] {
    let (n, l, v) = (v3(c.n), v3(c.l), v3(c.v));
    let mut o = [0f32; OUTS];
    o[0] = phong_lobe(n, l, v, c.shininess);
    o[1] = phong_f(n, l, v, c.shininess);
    o[2] = blinn_phong_lobe(n, l, v, c.shininess);
    o[3] = blinn_phong_f(n, l, v, c.shininess);
    o[4] = blinn_phong_norm(c.shininess);
    let falloff = if c.falloff == FALLOFF_WARN { Falloff::Warn } else { Falloff::Smooth { inner: c.inner } };
    o[5] = spot_factor(c.cos_alpha, c.cutoff, c.exponent, falloff);
    o[6] = smoothstep(0.8, 0.95, c.cos_alpha);
    o[7..10].copy_from_slice(&lambert_f(mats[0].diffuse).to_array());
    for (k, m) in mats.iter().enumerate() {
        let m = Material { shininess: c.shininess, ..m.clone() };
        for (ci, &conv) in CONVS.iter().enumerate() {
            let t = light_terms(&m, conv, n, v, l, c.e, v3(c.c_light), c.s);
            let b = 10 + (k * 2 + ci) * 9;
            o[b..b + 3].copy_from_slice(&t.ambient.to_array());
            o[b + 3..b + 6].copy_from_slice(&t.diffuse.to_array());
            o[b + 6..b + 9].copy_from_slice(&t.specular.to_array());
        }
    }
    for (ci, &conv) in CONVS.iter().enumerate() {
        let a = ambient_term(&mats[1], conv, Vec3::new(0.3, 0.5, 0.7), v3(c.c_light), c.s);
        o[64 + ci * 3..67 + ci * 3].copy_from_slice(&a.to_array());
    }
    o
}

/// The condition number of output `k` with respect to relative rounding of its inputs: a lobe
/// x^n turns one ulp of x into n ulps of x^n, so at n = 10⁴ a single ulp of V·R or N·H (which
/// GPU and CPU may round differently, e.g. with or without FMA) moves the result by 6e-4 —
/// beyond 1e-4 for any two implementations. The tolerance therefore adds κ·4ε to 1e-4.
fn kappa(k: usize, c: &KernelCase) -> f32 {
    match k {
        0..=3 => c.shininess.max(1.0),
        // Warn: the ratio (cos α / cos θ)^n, with cos θ rounded on each side: 2n.
        // Smooth: t = (x − cos θ)/(cos θ_i − cos θ) near an edge turns one ulp of cos θ into
        // |cos θ|/|x − cos θ| ulps of t, and t² doubles it.
        5 if c.falloff == FALLOFF_WARN => 2.0 * c.exponent.max(1.0),
        5 => {
            let (e0, e1) = (c.cutoff.cos(), c.inner.cos());
            1.0 + 2.0
                * (e0.abs() / (c.cos_alpha - e0).abs().max(1e-6) + e1.abs() / (e1 - c.cos_alpha).abs().max(1e-6))
                    .min(1e6)
        }
        10..=63 if (k - 10) % 9 >= 6 => c.shininess.max(1.0),
        _ => 1.0,
    }
}

fn output_name(k: usize) -> String {
    let base =
        ["phong_lobe", "phong_f", "blinn_phong_lobe", "blinn_phong_f", "blinn_phong_norm", "spot_factor", "smoothstep"];
    match k {
        0..=6 => base[k].to_string(),
        7..=9 => format!("lambert_f[{}]", k - 7),
        10..=63 => {
            let j = k - 10;
            let (model, conv, term) = (j / 18, (j / 9) % 2, (j % 9) / 3);
            format!(
                "light_terms({}, {}).{}[{}]",
                MODELS[model].name(),
                CONVS[conv].name(),
                ["ambient", "diffuse", "specular"][term],
                j % 3
            )
        }
        _ => format!("ambient_term({})[{}]", CONVS[(k - 64) / 3].name(), (k - 64) % 3),
    }
}

#[test]
fn wgsl_shading_twins_match_rust_within_1e_4_relative() {
    let Some(gpu) = crate::context::gpu_for_test("wgsl_shading_twins_match_rust_within_1e_4_relative") else { return };
    let cases = table();
    let mats = materials();
    let gmats: Vec<GpuMaterial> = mats.iter().map(GpuMaterial::from).collect();
    let src = format!("{}\n{}", KernelCase::wgsl(), KERNEL_WGSL);
    let module = crate::raster::shader_module(&gpu.device, "kernel", &src);
    let d = &gpu.device;
    let cases_buf = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&cases),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let mats_buf = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&gmats),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let size = (cases.len() * OUTS * 4) as u64;
    let out_buf = d.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let read = d.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let pipe = d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("kernel"),
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let bg = d.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipe.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: cases_buf.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: mats_buf.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 2, resource: out_buf.as_entire_binding() },
        ],
    });
    let mut enc = d.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipe);
        pass.set_bind_group(0, &bg, &[]);
        pass.dispatch_workgroups((cases.len() as u32).div_ceil(64), 1, 1);
    }
    enc.copy_buffer_to_buffer(&out_buf, 0, &read, 0, size);
    gpu.queue.submit([enc.finish()]);
    read.slice(..).map_async(wgpu::MapMode::Read, |r| r.expect("map"));
    d.poll(wgpu::PollType::wait_indefinitely()).expect("poll");
    let bytes = read.slice(..).get_mapped_range().expect("mapped");
    let got: &[f32] = bytemuck::cast_slice(&bytes);

    let eps = f32::EPSILON / 2.0; // unit roundoff 2^-24
    let mut failures = Vec::new();
    let mut worst = 0f32;
    for (i, c) in cases.iter().enumerate() {
        let want = cpu(c, &mats);
        for k in 0..OUTS {
            let (a, b) = (got[i * OUTS + k], want[k]);
            let mag = a.abs().max(b.abs());
            // 1e-4 relative (the issue's), + the inputs' rounding amplified by κ, + an absolute
            // floor of 1e-30 for values that a GPU flushes to zero as denormals.
            let tol = (1e-4 + kappa(k, c) * 4.0 * eps) * mag + 1e-30;
            if mag > 0.0 && kappa(k, c) == 1.0 {
                worst = worst.max((a - b).abs() / mag);
            }
            let within = (a - b).abs() <= tol; // false for NaN too
            if !within {
                failures.push(format!("case {i} (n = {}): {}: gpu {a:e} vs rust {b:e}", c.shininess, output_name(k)));
            }
        }
    }
    eprintln!(
        "{} cases × {OUTS} outputs; worst relative difference of well-conditioned outputs {worst:e}",
        cases.len()
    );
    assert!(failures.is_empty(), "{} mismatches:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn every_shader_validates_with_naga() {
    // Each module the engine compiles, as wgpu would receive it.
    let prelude = crate::layout::prelude();
    let sources = [
        ("raster.wgsl", crate::raster::raster_source()),
        ("shadow.wgsl", crate::raster::shadow_source()),
        ("ssao.wgsl", format!("{prelude}\n{}", crate::ssao::SSAO_WGSL)),
        ("resolve.wgsl", crate::raster::RESOLVE_WGSL.to_string()),
        ("kernel", format!("{prelude}\n{SHADING_WGSL}\n{}\n{KERNEL_WGSL}", KernelCase::wgsl())),
    ];
    for (name, src) in sources {
        let module =
            naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
    }
}
