//! SSAO against the trace engine's ray-traced AO on the same scene: the mean of A(x) over the
//! covered pixels. SSAO is a screen-space estimate (it sees only the depth buffer), so the test
//! states what it measures and bounds the difference of the means, not every pixel.

use glam::Vec3;
use illum_core::image::Image;
use illum_core::scene::{AmbientIrradiance, Scene};
use illum_cpu::{RenderOptions, World};

mod common;
use common::prepare;

/// A(x) per pixel: the image with AO over the image without (ambient light only), where hit.
fn ao(with: &Image, without: &Image) -> Vec<Option<f32>> {
    with.pixels.iter().zip(&without.pixels).map(|(a, b)| (b.x > 1e-6).then(|| a.x / b.x)).collect()
}

fn mean(a: &[Option<f32>]) -> f64 {
    let v: Vec<f64> = a.iter().flatten().map(|&x| x as f64).collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn ambient_only(s: &Scene, samples: u32, distance: f32) -> Scene {
    let mut s = prepare(s.clone(), 320, 180);
    s.lights.clear();
    s.render.background = Vec3::ZERO;
    s.ambient.irradiance = AmbientIrradiance::Value(1.0);
    s.ambient.occlusion_samples = samples;
    s.ambient.occlusion_distance = distance;
    s
}

#[test]
fn ssao_mean_is_close_to_ray_traced_ao_on_the_spheres_demo() {
    let Some(gpu) = illum_gpu::context::gpu_for_test("ssao_mean_is_close_to_ray_traced_ao_on_the_spheres_demo") else {
        return;
    };
    let base = illum_core::demo::load("spheres").expect("demo");
    let (on, off) = (ambient_only(&base, 64, 1.0), ambient_only(&base, 0, 1.0));
    let trace = |s: &Scene| illum_cpu::render(s, &World::new(s), &RenderOptions::default()).expect("trace").image;
    let raster = |s: &Scene| illum_gpu::Raster::new(&gpu, s).expect("raster").render().expect("render");
    let (a_cpu, a_gpu) = (ao(&trace(&on), &trace(&off)), ao(&raster(&on), &raster(&off)));
    let (m_cpu, m_gpu) = (mean(&a_cpu), mean(&a_gpu));
    if std::env::var("ILLUM_DUMP").is_ok() {
        let img = |a: &[Option<f32>]| Image {
            width: 320,
            height: 180,
            pixels: a.iter().map(|x| Vec3::splat(x.unwrap_or(0.0))).collect(),
        };
        let d = std::env::temp_dir();
        let _ =
            illum_core::image::save(&img(&a_cpu), &d.join("ao-trace.png"), 0.0, illum_core::tonemap::Tonemap::Clamp);
        let _ =
            illum_core::image::save(&img(&a_gpu), &d.join("ao-raster.png"), 0.0, illum_core::tonemap::Tonemap::Clamp);
    }
    eprintln!(
        "mean A(x), spheres demo, R = 1: ray-traced {m_cpu:.4}, SSAO {m_gpu:.4} (difference {:+.4})",
        m_gpu - m_cpu
    );
    // Both estimate the unoccluded fraction of the cosine-weighted hemisphere within R; SSAO
    // misses occluders hidden behind the visible surfaces and off screen. 0.05 bounds that on
    // this scene (floor and spheres, few hidden occluders).
    assert!((m_gpu - m_cpu).abs() < 0.05, "SSAO mean {m_gpu} vs ray-traced {m_cpu}");
}

/// The raster engine's auxiliary `ao` layer is the A(x) its SSAO applies to the ambient term
/// (the ratio of the ambient-only renders with and without occlusion), and its mean is close to
/// the trace engine's ray-traced `ao` layer, as above.
#[test]
fn raster_ao_layer_is_the_ssao_factor_and_close_to_the_traced_ao_layer() {
    let Some(gpu) =
        illum_gpu::context::gpu_for_test("raster_ao_layer_is_the_ssao_factor_and_close_to_the_traced_ao_layer")
    else {
        return;
    };
    let base = illum_core::demo::load("spheres").expect("demo");
    let (on, off) = (ambient_only(&base, 64, 1.0), ambient_only(&base, 0, 1.0));
    let (_, layers) = illum_gpu::Raster::for_layers(&gpu, &on).expect("raster").render_layers().expect("layers");
    let layer = layers.iter().find(|l| l.0 == "ao").expect("ao layer").1.clone();
    let raster = |s: &Scene| illum_gpu::Raster::new(&gpu, s).expect("raster").render().expect("render");
    let a_gpu = ao(&raster(&on), &raster(&off));
    let (mut n, mut ok) = (0usize, 0usize);
    for (a, l) in a_gpu.iter().zip(&layer.pixels) {
        if let Some(a) = a {
            n += 1;
            ok += ((a - l.x).abs() <= 1e-3) as usize;
        }
    }
    let frac = ok as f64 / n.max(1) as f64;
    let trace = illum_cpu::layers::render_layers(&on, &World::new(&on), &RenderOptions::default()).expect("trace");
    let t = &trace.layers.iter().find(|l| l.name == "ao").expect("trace ao").image;
    let hit: Vec<bool> = a_gpu.iter().map(Option::is_some).collect();
    let layer_mean = |img: &Image| {
        let v: Vec<f64> = img.pixels.iter().zip(&hit).filter(|(_, &h)| h).map(|(p, _)| p.x as f64).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let (m_gpu, m_cpu) = (layer_mean(&layer), layer_mean(t));
    eprintln!(
        "ao layer: {:.3} % of {n} pixels equal SSAO's A(x) within 1e-3; mean {m_gpu:.4} vs traced {m_cpu:.4}",
        100.0 * frac
    );
    assert!(n > 1000 && frac >= 0.99, "ao layer vs SSAO's A(x): {:.3} % of {n}", 100.0 * frac);
    assert!((m_gpu - m_cpu).abs() < 0.05, "ao layer mean {m_gpu} vs traced {m_cpu}");
    assert!(m_gpu < 0.999, "the scene must be occluded somewhere: mean {m_gpu}");
}
