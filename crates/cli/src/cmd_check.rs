//! `illum check`: validate a scene and summarise it.

use std::path::PathBuf;

use illum_core::ambient;
use illum_core::scene::{AmbientIrradiance, Shape};

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.toml or .json); absent: the built-in `spheres` demo
    scene: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let s = crate::load_scene(a.scene.as_deref())?;
    let name = a.scene.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "<demo:spheres>".into());
    let count = |f: fn(&Shape) -> bool| s.objects.iter().filter(|o| f(&o.shape)).count();
    println!("{name}: ok");
    let r = &s.render;
    println!(
        "  render:    {}×{}, {} spp, engine {}, convention {}, max_depth {}, tonemap {}, exposure {:+} EV",
        r.width,
        r.height,
        r.samples,
        r.engine.name(),
        r.convention.name(),
        r.max_depth,
        r.tonemap.name(),
        r.exposure
    );
    println!(
        "  objects:   {} ({} spheres, {} planes, {} quads, {} meshes), {} triangles",
        s.objects.len(),
        count(|x| matches!(x, Shape::Sphere { .. })),
        count(|x| matches!(x, Shape::Plane { .. })),
        count(|x| matches!(x, Shape::Quad { .. })),
        count(|x| matches!(x, Shape::Mesh(_))),
        s.triangle_count()
    );
    println!("  materials: {}", s.materials.len());
    let lc = |t: &str| s.lights.iter().filter(|l| l.type_name() == t).count();
    let emits = |m: u32| s.materials.get(m as usize).is_some_and(|m| m.emission.max_element() > 0.0);
    let area = s
        .objects
        .iter()
        .filter(|o| match &o.shape {
            Shape::Mesh(m) => m.materials.iter().any(|&k| emits(k)),
            Shape::Plane { .. } => false,
            _ => emits(o.material),
        })
        .count();
    println!(
        "  lights:    {} ({} point, {} spot, {} directional), {} area lights (emissive objects)",
        s.lights.len(),
        lc("point"),
        lc("spot"),
        lc("directional"),
        area
    );
    match s.ambient.irradiance {
        AmbientIrradiance::Value(e) => println!("  ambient:   E_a = {e} W/m²"),
        AmbientIrradiance::Auto => {
            let est = ambient::estimate(&s).map_err(anyhow::Error::msg)?;
            println!(
                "  ambient:   auto: Φ_total = [{:.4}, {:.4}, {:.4}] W, A_total = {:.4}, ρ̄ = [{:.4}, {:.4}, {:.4}] → E_a = [{:.6}, {:.6}, {:.6}] W/m²",
                est.flux.x, est.flux.y, est.flux.z, est.area, est.rho.x, est.rho.y, est.rho.z, est.irradiance.x, est.irradiance.y, est.irradiance.z
            );
        }
    }
    if s.ambient.occlusion_samples > 0 {
        println!("  occlusion: {} rays, distance {}", s.ambient.occlusion_samples, s.ambient.occlusion_distance);
    }
    if let Some((lo, hi)) = s.finite_bounds() {
        println!("  bounds:    [{:.3}, {:.3}, {:.3}] – [{:.3}, {:.3}, {:.3}]", lo.x, lo.y, lo.z, hi.x, hi.y, hi.z);
    }
    Ok(())
}
