//! `illum bench`: BVH build and ray-throughput benchmark, with the obvhs baseline measured on
//! the same triangles and rays in the same process.

use std::path::PathBuf;

use anyhow::Context;
use illum_cpu::bench::{self, BenchOptions};

#[derive(clap::Args)]
#[command(after_help = "Rays per second are measured over whole frames of the scene's own rays: one primary ray per \
pixel centre, one shadow ray per primary hit and light facing it, 16 cosine-distributed AO rays per primary hit \
(length ambient.occlusion_distance, or 1 when unlimited). Each figure is the median of --runs timed runs after a \
warm-up. obvhs (CWBVH) traces the same rays as a baseline; the ratio illum/obvhs is printed. Built with \
--features embree-baseline, Embree 3 does too, its frames timed in turn with illum's, round by round: the \
illum/Embree ratio of each round, median over the rounds (JSON: embree_paired), is steadier on a machine whose \
speed drifts than the ratio of two figures timed one after the other.\n\nillum runs on the widest instruction set the CPU has (baseline, avx2 or avx512; the report names it). ILLUM_SIMD=avx2 (or baseline) caps it, for every command: each renders the same bits.\n\nExamples:\n  \
illum bench                          # scenes/bench-bunny.toml, all cores\n  illum bench --threads 1 --json\n  \
illum bench --scene scenes/bench-sponza.toml\n  illum bench --threads 1 --split     # rays entering the mesh's box vs passing it\n  \
illum bench --embree-quality high    # Embree's spatial-split builder (default: medium, its own default)")]
pub struct Args {
    /// Scene to measure (default: scenes/bench-bunny.toml)
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Worker threads; 0 or absent = all cores
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Timed runs per figure (the median is reported; at least 5)
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// Skip the baselines (obvhs, and Embree where built with --features embree-baseline)
    #[arg(long)]
    no_baseline: bool,
    /// Measure a procedurally displaced sphere of about this many triangles instead of a scene
    /// file (e.g. 1000000)
    #[arg(long, conflicts_with = "scene")]
    procedural: Option<usize>,
    /// Print one JSON object instead of a table
    #[arg(long)]
    json: bool,
    /// Also time the rays that enter the mesh's bounding box apart from those that pass it by
    /// (illum and Embree on the same subsets; primary rays one at a time): where the per-ray
    /// cost goes
    #[arg(long)]
    split: bool,
    /// Embree's build quality (with --features embree-baseline): medium, its default (binned
    /// SAH, no splits), or high (its spatial-split builder; illum's build splits spatially)
    #[arg(long, value_enum, default_value_t = EmbreeQuality::Medium)]
    embree_quality: EmbreeQuality,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum EmbreeQuality {
    Medium,
    High,
}

impl EmbreeQuality {
    fn name(self) -> &'static str {
        match self {
            EmbreeQuality::Medium => "medium",
            EmbreeQuality::High => "high",
        }
    }
}

fn default_scene() -> PathBuf {
    let here = PathBuf::from("scenes/bench-bunny.toml");
    if here.is_file() {
        return here;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes/bench-bunny.toml")
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let (path, scene) = match a.procedural {
        Some(n) => (PathBuf::from(format!("<displaced sphere, {n} triangles>")), bench::displaced_sphere_scene(n)),
        None => {
            let path = a.scene.clone().unwrap_or_else(default_scene);
            let scene = crate::load_scene(Some(&path))
                .with_context(|| format!("loading benchmark scene {}", path.display()))?;
            (path, scene)
        }
    };
    let opts = BenchOptions {
        threads: a.threads,
        runs: a.runs,
        ao_rays: 16,
        baseline: !a.no_baseline,
        split: a.split,
        embree_high_quality: a.embree_quality == EmbreeQuality::High,
    };
    let r = bench::run(&scene, &opts).map_err(anyhow::Error::msg)?;
    if a.json {
        let mut s = format!(
            "{{\"scene\": {:?}, \"triangles\": {}, \"build_s\": {:.6}, \"bvh_bytes_per_tri\": {:.2}, \"primary_mrays\": {:.3}, \"shadow_mrays\": {:.3}, \"ao_mrays\": {:.3}, \"render_s\": {:.6}, \"primary_single_mrays\": {:.3}, \"shadow_single_mrays\": {:.3}, \"ao_single_mrays\": {:.3}, \"threads\": {}, \"isa\": {:?}",
            path.display().to_string(),
            r.triangles,
            r.illum.build_s,
            r.bvh_bytes_per_tri,
            r.illum.primary_mrays,
            r.illum.shadow_mrays,
            r.illum.ao_mrays,
            r.render_s,
            r.primary_single_mrays,
            r.shadow_single_mrays,
            r.ao_single_mrays,
            r.threads,
            r.isa.name()
        );
        for (name, b) in [("obvhs", r.obvhs), ("embree", r.embree)] {
            if let Some(o) = b {
                s += &format!(
                    ", \"{name}\": {{\"build_s\": {:.6}, \"primary_mrays\": {:.3}, \"shadow_mrays\": {:.3}, \"ao_mrays\": {:.3}}}",
                    o.build_s, o.primary_mrays, o.shadow_mrays, o.ao_mrays
                );
            }
        }
        if r.embree.is_some() {
            s += &format!(", \"embree_quality\": \"{}\"", a.embree_quality.name());
        }
        s += &format!(", \"primary_hits_only_mrays\": {:.3}", r.primary_hits_only_mrays);
        if let Some(p) = r.embree_paired {
            s += &format!(
                ", \"embree_paired\": {{\"primary\": {:.4}, \"shadow\": {:.4}, \"ao\": {:.4}, \"primary_hits_only\": {:.4}}}",
                p.primary, p.shadow, p.ao, p.primary_hits_only
            );
        }
        if let Some(sp) = &r.split {
            let t = |t: &bench::Throughput| {
                format!(
                    "{{\"primary_mrays\": {}, \"shadow_mrays\": {}, \"ao_mrays\": {}}}",
                    num(t.primary_mrays),
                    num(t.shadow_mrays),
                    num(t.ao_mrays)
                )
            };
            s += &format!(
                ", \"split\": {{\"enter_rays\": [{}, {}, {}], \"pass_rays\": [{}, {}, {}], \"illum_enter\": {}, \"illum_pass\": {}",
                sp.enter.0,
                sp.enter.1,
                sp.enter.2,
                sp.pass.0,
                sp.pass.1,
                sp.pass.2,
                t(&sp.illum_enter),
                t(&sp.illum_pass)
            );
            if let (Some(e), Some(p)) = (&sp.embree_enter, &sp.embree_pass) {
                s += &format!(", \"embree_enter\": {}, \"embree_pass\": {}", t(e), t(p));
            }
            s += "}";
        }
        println!("{s}}}");
        return Ok(());
    }
    println!("{}: {} triangles, {} threads, {}", path.display(), r.triangles, r.threads, r.isa.name());
    println!("  BVH: {:.2} bytes/triangle, SAH cost {:.2}", r.bvh_bytes_per_tri, r.sah_cost);
    println!("  rays per frame: {} primary, {} shadow, {} AO", r.rays.0, r.rays.1, r.rays.2);
    let cell = |x: Option<f64>| x.map(|x| format!("{x:>10.3}")).unwrap_or_else(|| format!("{:>10}", "—"));
    let ratio = |a: f64, b: Option<f64>| b.map(|b| format!("{:>8.2}", a / b)).unwrap_or_else(|| format!("{:>8}", "—"));
    println!("  {:<16} {:>10} {:>10} {:>8} {:>10} {:>8}", "", "illum", "obvhs", "ratio", "embree", "ratio");
    // The Embree ratio of a ray row is the paired one where there is one (the last line).
    let row = |name: &str, f: fn(&bench::Throughput) -> f64, paired: Option<fn(&bench::Paired) -> f64>| {
        let a = f(&r.illum);
        let (o, e) = (r.obvhs.as_ref().map(f), r.embree.as_ref().map(f));
        let er = match (paired, &r.embree_paired) {
            (Some(g), Some(p)) => format!("{:>8.2}", g(p)),
            _ => ratio(a, e),
        };
        println!("  {name:<16} {a:>10.3} {} {} {} {er}", cell(o), ratio(a, o), cell(e));
    };
    row("build (s)", |t| t.build_s, None);
    row("primary Mrays/s", |t| t.primary_mrays, Some(|p| p.primary));
    println!(
        "  {:<16} {:>10.3} (single rays; the row above: a pixel block's rays together, up to {})",
        "primary, 1 ray",
        r.primary_single_mrays,
        illum_cpu::accel::PACKET
    );
    println!(
        "  {:<16} {:>10.3} (packets, distances and geometric normals: no hit point, shading normal or \
         material, as Embree's query)",
        "primary, t+Ng", r.primary_hits_only_mrays
    );
    row("shadow Mrays/s", |t| t.shadow_mrays, Some(|p| p.shadow));
    println!(
        "  {:<16} {:>10.3} (single rays; the row above: a pixel block's rays to one light together)",
        "shadow, 1 ray", r.shadow_single_mrays
    );
    row("AO Mrays/s", |t| t.ao_mrays, Some(|p| p.ao));
    println!(
        "  {:<16} {:>10.3} (single rays; the row above: a pixel block's rays of one octant together)",
        "AO, 1 ray", r.ao_single_mrays
    );
    println!(
        "  full render: {:.4} s ({}×{}, {} spp)",
        r.render_s, scene.render.width, scene.render.height, scene.render.samples
    );
    println!("  (ratios are illum/baseline: for build seconds lower is better, for rays/s higher is better)");
    if let Some(p) = r.embree_paired {
        println!(
            "  illum/embree rays timed frame by frame in turn ({} rounds, median of each round's ratio; the \
             ratio column above): primary {:.2} (t+Ng {:.2}), shadow {:.2}, AO {:.2}",
            opts.runs.max(5),
            p.primary,
            p.primary_hits_only,
            p.shadow,
            p.ao
        );
    }
    if let Some(sp) = &r.split {
        println!("  rays entering the mesh's box / passing it by (Mrays/s; primary one ray at a time):");
        println!(
            "  {:<22} {:>10} {:>10} {:>8} {:>10} {:>10} {:>8}",
            "", "enter", "embree", "ratio", "pass", "embree", "ratio"
        );
        // A class without rays has no figures (NaN): printed as "—".
        let mr = |x: Option<f64>| match x.filter(|x| x.is_finite()) {
            Some(x) => format!("{x:>10.3}"),
            None => format!("{:>10}", "—"),
        };
        let rt = |a: f64, b: Option<f64>| match b.map(|b| a / b).filter(|r| r.is_finite()) {
            Some(r) => format!("{r:>8.2}"),
            None => format!("{:>8}", "—"),
        };
        type Row = (&'static str, usize, usize, fn(&bench::Throughput) -> f64);
        let rows: [Row; 3] = [
            ("primary", sp.enter.0, sp.pass.0, |t| t.primary_mrays),
            ("shadow", sp.enter.1, sp.pass.1, |t| t.shadow_mrays),
            ("AO", sp.enter.2, sp.pass.2, |t| t.ao_mrays),
        ];
        for (name, ne, np, f) in rows {
            let (ie, ip) = (f(&sp.illum_enter), f(&sp.illum_pass));
            let (ee, ep) = (sp.embree_enter.as_ref().map(f), sp.embree_pass.as_ref().map(f));
            let label = format!("{name} ({:.0} % enter)", 100.0 * ne as f64 / (ne + np).max(1) as f64);
            println!(
                "  {label:<22} {} {} {} {} {} {}",
                mr(Some(ie)),
                mr(ee),
                rt(ie, ee),
                mr(Some(ip)),
                mr(ep),
                rt(ip, ep)
            );
        }
    }
    if r.embree.is_none() {
        println!("  (Embree: build with --features embree-baseline, needs libembree-dev)");
    } else {
        println!(
            "  (Embree's build quality: {}; --embree-quality high is its spatial-split builder)",
            a.embree_quality.name()
        );
    }
    Ok(())
}

/// A JSON number, or null where there is none (no rays in a class).
fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3}")
    } else {
        "null".into()
    }
}
