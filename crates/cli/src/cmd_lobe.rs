//! `illum lobe`: polar plots of BRDF lobes in the plane of incidence — the lecture's cos^n
//! figures. The light direction L is fixed at --incidence θ_i from N (on the left); for every
//! view direction V(φ) = (sin φ, 0, cos φ), φ ∈ [−90°, 90°], the curve's radius is
//!   physical: f = ρd/π (lambert, ρd = 1), phong_f, blinn_phong_f — the normalised BRDFs, 1/sr;
//!   lecture:  N·L (lambert), (V·R)^n (phong), (N·H)^n (blinn-phong) — dimensionless lobes;
//! all from illum_core::shading (nothing is re-derived here). I (incident), N, R, and a sample
//! V with its half vector H are drawn and labelled.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use illum_core::glam::Vec3;
use illum_core::shading::blinn_phong::{blinn_phong_f, blinn_phong_lobe};
use illum_core::shading::lambert::lambert_f;
use illum_core::shading::phong::{phong_f, phong_lobe};
use illum_core::shading::{Convention, Model};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::font::TextBitmap;

#[derive(clap::Args)]
#[command(after_help = "Each --model pairs with the --shininess at the same position; a single --model or a single
--shininess applies to all of the others. The radius of each curve is the BRDF value for the view
direction at that angle (physical: f in 1/sr; lecture: the unnormalised lobe), the light fixed at
--incidence degrees from N on the left.

Examples:
  illum lobe --model phong --shininess 32 --incidence 45 -o lobe.png
  illum lobe --model phong --model blinn-phong --model blinn-phong --shininess 32 --shininess 32 --shininess 128 -o lobes.svg
  illum lobe --model phong --shininess 4 --shininess 16 --shininess 64 --convention lecture --csv lobes.csv")]
pub struct Args {
    /// Model of a curve: lambert, phong or blinn-phong (repeat for several curves)
    #[arg(long = "model", default_value = "phong")]
    models: Vec<String>,
    /// Exponent n of a curve (repeat for several curves)
    #[arg(long = "shininess", default_value = "32")]
    shininess: Vec<f32>,
    /// θ_i: angle of the light direction L from N, degrees (0 ≤ θ_i < 90)
    #[arg(long, default_value_t = 45.0)]
    incidence: f64,
    /// Angle of the sample view direction V drawn with its half vector H, degrees from N towards R
    /// (default: halfway between N and R, or 30 at normal incidence)
    #[arg(long, allow_hyphen_values = true)]
    view: Option<f64>,
    /// physical (normalised BRDFs, 1/sr) or lecture (unnormalised lobes)
    #[arg(long, default_value = "physical")]
    convention: String,
    /// Output plot: .png or .svg
    #[arg(short, long, default_value = "lobe.png")]
    output: PathBuf,
    /// Also write the sampled values as CSV: view angle (degrees, + towards R), one column per curve
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Plot width in pixels
    #[arg(long, default_value_t = 900, value_parser = clap::value_parser!(u32).range(200..=8192))]
    width: u32,
    /// Plot height in pixels
    #[arg(long, default_value_t = 560, value_parser = clap::value_parser!(u32).range(150..=8192))]
    height: u32,
    /// Number of view angles sampled over [−90°, 90°]
    #[arg(long, default_value_t = 1441, value_parser = clap::value_parser!(u32).range(3..=1000001))]
    samples: u32,
}

/// One curve: a model and its exponent.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    pub model: Model,
    pub shininess: f32,
}

impl Curve {
    pub fn label(&self) -> String {
        match self.model {
            Model::Lambert => "Lambert".into(),
            Model::Phong => format!("Phong n={}", self.shininess),
            Model::BlinnPhong => format!("Blinn-Phong n={}", self.shininess),
        }
    }
    fn column(&self) -> String {
        match self.model {
            Model::Lambert => "lambert".into(),
            m => format!("{}_n{}", m.name(), self.shininess),
        }
    }
}

/// Pairs --model and --shininess values (broadcasting a single one).
pub fn curves(models: &[String], shininess: &[f32]) -> anyhow::Result<Vec<Curve>> {
    let n = models.len().max(shininess.len());
    if !(models.len() == n || models.len() == 1) || !(shininess.len() == n || shininess.len() == 1) {
        bail!(
            "{} --model and {} --shininess values: give as many of each, or one of either",
            models.len(),
            shininess.len()
        );
    }
    (0..n)
        .map(|i| {
            let m = &models[i.min(models.len() - 1)];
            let s = shininess[i.min(shininess.len() - 1)];
            let model =
                Model::parse(m).with_context(|| format!("--model {m}: must be lambert, phong or blinn-phong"))?;
            if !(s.is_finite() && s >= 0.0) {
                bail!("--shininess {s}: must be a finite number ≥ 0");
            }
            Ok(Curve { model, shininess: s })
        })
        .collect()
}

/// The plotted value for light L and view V with N = +z (see the module doc).
pub fn value(c: &Curve, conv: Convention, l: Vec3, v: Vec3) -> f64 {
    let n = Vec3::Z;
    (match (conv, c.model) {
        (Convention::Physical, Model::Lambert) => lambert_f(Vec3::ONE).x,
        (Convention::Physical, Model::Phong) => phong_f(n, l, v, c.shininess),
        (Convention::Physical, Model::BlinnPhong) => blinn_phong_f(n, l, v, c.shininess),
        (Convention::Lecture, Model::Lambert) => n.dot(l).max(0.0),
        (Convention::Lecture, Model::Phong) => phong_lobe(n, l, v, c.shininess),
        (Convention::Lecture, Model::BlinnPhong) => blinn_phong_lobe(n, l, v, c.shininess),
    }) as f64
}

/// Unit vector at `deg` from N = +z in the plane of incidence (+ towards R, i.e. +x).
fn dir(deg: f64) -> Vec3 {
    let t = deg.to_radians();
    Vec3::new(t.sin() as f32, 0.0, t.cos() as f32)
}

/// Samples: (view angles in degrees, one column of values per curve).
pub fn sample(curves: &[Curve], conv: Convention, incidence: f64, n: u32) -> (Vec<f64>, Vec<Vec<f64>>) {
    let l = dir(-incidence);
    let angles: Vec<f64> = (0..n).map(|k| -90.0 + 180.0 * k as f64 / (n - 1) as f64).collect();
    let cols = curves.iter().map(|c| angles.iter().map(|&a| value(c, conv, l, dir(a))).collect()).collect();
    (angles, cols)
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(200, 40, 40),
    RGBColor(30, 90, 200),
    RGBColor(20, 150, 60),
    RGBColor(220, 130, 0),
    RGBColor(130, 50, 170),
    RGBColor(0, 150, 160),
];

struct Plot<'a> {
    curves: &'a [Curve],
    conv: Convention,
    incidence: f64,
    view: f64,
    angles: &'a [f64],
    cols: &'a [Vec<f64>],
}

fn arrow<DB: DrawingBackend>(
    chart: &mut ChartContext<
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    from: (f64, f64),
    to: (f64, f64),
    colour: RGBColor,
    label: &str,
    label_at: (f64, f64),
    head: f64,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let style = ShapeStyle::from(colour).stroke_width(2);
    chart.draw_series(std::iter::once(PathElement::new(vec![from, to], style))).map_err(e)?;
    let (dx, dy) = (to.0 - from.0, to.1 - from.1);
    let len = (dx * dx + dy * dy).sqrt().max(1e-12);
    let (ux, uy) = (dx / len, dy / len);
    for s in [1.0f64, -1.0] {
        let a = s * 0.45; // radians: the head's half-angle
        let (hx, hy) = (ux * a.cos() - uy * a.sin(), ux * a.sin() + uy * a.cos());
        chart
            .draw_series(std::iter::once(PathElement::new(vec![to, (to.0 - head * hx, to.1 - head * hy)], style)))
            .map_err(e)?;
    }
    chart
        .draw_series(std::iter::once(Text::new(
            label.to_string(),
            label_at,
            ("sans-serif", 32).into_font().color(&colour),
        )))
        .map_err(e)?;
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, p: &Plot) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let unit = match p.conv {
        Convention::Physical => "normalised BRDF f (1/sr)",
        Convention::Lecture => "lecture lobe (unnormalised)",
    };
    let title = format!("BRDF lobes, plane of incidence, θ_i = {}°", p.incidence);
    let area = root.titled(&title, ("sans-serif", 32)).map_err(e)?;
    let rmax = p.cols.iter().flatten().copied().fold(0.0f64, f64::max).max(1e-12);
    let (w, h) = area.dim_in_pixel();
    let margin = 16u32;
    let (pw, ph) = ((w.saturating_sub(2 * margin)).max(1) as f64, (h.saturating_sub(2 * margin)).max(1) as f64);
    // Equal scale on both axes: x spans ±1.25 r_max; y from −0.12 r_max, as high as the aspect allows.
    let xr = 1.25 * rmax;
    let y_lo = -0.12 * rmax;
    let mut y_hi = y_lo + 2.0 * xr * ph / pw;
    let mut x_half = xr;
    if y_hi < 1.2 * rmax {
        y_hi = 1.2 * rmax;
        x_half = (y_hi - y_lo) * pw / ph / 2.0;
    }
    let mut chart =
        ChartBuilder::on(&area).margin(margin).build_cartesian_2d(-x_half..x_half, y_lo..y_hi).map_err(e)?;
    // Polar grid: rings at quarters of r_max, spokes every 15°.
    let grey = RGBColor(215, 215, 215);
    for k in 1..=4 {
        let r = rmax * k as f64 / 4.0;
        let ring: Vec<(f64, f64)> =
            (0..=180).map(|d| PI * d as f64 / 180.0).map(|t| (r * t.cos(), r * t.sin())).collect();
        chart.draw_series(std::iter::once(PathElement::new(ring, grey))).map_err(e)?;
        let txt = format!("{:.3}", r);
        chart
            .draw_series(std::iter::once(Text::new(
                txt,
                (r, -0.015 * rmax),
                ("sans-serif", 13).into_font().color(&RGBColor(120, 120, 120)),
            )))
            .map_err(e)?;
    }
    for d in (-90..=90).step_by(15) {
        let t = (d as f64).to_radians();
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), (rmax * t.sin(), rmax * t.cos())], grey)))
            .map_err(e)?;
    }
    // The surface.
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(-x_half, 0.0), (x_half, 0.0)],
            ShapeStyle::from(BLACK).stroke_width(2),
        )))
        .map_err(e)?;
    // Curves.
    for (i, (c, col)) in p.curves.iter().zip(p.cols).enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let pts = p.angles.iter().zip(col).map(|(&a, &r)| {
            let t = a.to_radians();
            (r * t.sin(), r * t.cos())
        });
        chart
            .draw_series(LineSeries::new(pts, ShapeStyle::from(colour).stroke_width(2)))
            .map_err(e)?
            .label(c.label())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], ShapeStyle::from(colour).stroke_width(2))
            });
    }
    // Vectors: I comes in from the light; N, R, V, H leave the surface point.
    let len = 1.08 * rmax;
    let head = 0.05 * rmax;
    let at = |deg: f64, r: f64| {
        let v = dir(deg);
        (r * v.x as f64, r * v.z as f64)
    };
    let dark = RGBColor(40, 40, 40);
    let l_end = at(-p.incidence, len);
    arrow(&mut chart, l_end, (0.0, 0.0), dark, "I", at(-p.incidence - 4.0, len * 1.02), head)?;
    arrow(&mut chart, (0.0, 0.0), (0.0, len), dark, "N", (0.02 * rmax, len * 1.05), head)?;
    arrow(&mut chart, (0.0, 0.0), at(p.incidence, len), dark, "R", at(p.incidence + 3.0, len * 1.04), head)?;
    let v = dir(p.view);
    let l = dir(-p.incidence);
    let hv = (v + l).normalize();
    let h_deg = (hv.x as f64).atan2(hv.z as f64).to_degrees();
    let teal = RGBColor(0, 120, 120);
    arrow(&mut chart, (0.0, 0.0), at(p.view, 0.8 * len), teal, "V", at(p.view + 3.0, 0.84 * len), head)?;
    arrow(&mut chart, (0.0, 0.0), at(h_deg, 0.6 * len), teal, "H", at(h_deg + 4.0, 0.64 * len), head)?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(e)?;
    let (_, rh) = root.dim_in_pixel();
    root.draw(&Text::new(
        format!("radius: {unit}"),
        (10, rh as i32 - 22),
        ("sans-serif", 18).into_font().color(&RGBColor(90, 90, 90)),
    ))
    .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

fn write_csv(path: &Path, curves: &[Curve], angles: &[f64], cols: &[Vec<f64>]) -> anyhow::Result<()> {
    let mut s = String::from("view_deg");
    for c in curves {
        s.push(',');
        s.push_str(&c.column());
    }
    s.push('\n');
    for (k, a) in angles.iter().enumerate() {
        s.push_str(&format!("{a}"));
        for col in cols {
            s.push_str(&format!(",{}", col[k]));
        }
        s.push('\n');
    }
    illum_core::image::write_atomically(path, |tmp| std::fs::write(tmp, &s).map_err(|e| e.to_string()))
        .map_err(anyhow::Error::msg)
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let curves = curves(&a.models, &a.shininess)?;
    let conv = Convention::parse(&a.convention)
        .with_context(|| format!("--convention {}: must be physical or lecture", a.convention))?;
    if !(a.incidence.is_finite() && (0.0..90.0).contains(&a.incidence)) {
        bail!("--incidence {}: must be in 0 ≤ θ_i < 90 (degrees)", a.incidence);
    }
    let view = a.view.unwrap_or(if a.incidence > 0.0 { a.incidence / 2.0 } else { 30.0 });
    if !(view.is_finite() && view.abs() < 90.0) {
        bail!("--view {view}: must be in −90 < angle < 90 (degrees)");
    }
    let ext = a.output.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).unwrap_or_default();
    if ext != "png" && ext != "svg" {
        bail!("{}: the plot is written as .png or .svg", a.output.display());
    }
    let (angles, cols) = sample(&curves, conv, a.incidence, a.samples);
    let plot = Plot { curves: &curves, conv, incidence: a.incidence, view, angles: &angles, cols: &cols };
    let size = (a.width, a.height);
    if ext == "png" {
        let mut buf = vec![255u8; (a.width * a.height * 3) as usize];
        {
            let root = TextBitmap(BitMapBackend::with_buffer(&mut buf, size)).into_drawing_area();
            draw(root, &plot).map_err(anyhow::Error::msg)?;
        }
        illum_core::image::save_srgb8_png(&a.output, a.width, a.height, &buf).map_err(anyhow::Error::msg)?;
    } else {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
            draw(root, &plot).map_err(anyhow::Error::msg)?;
        }
        illum_core::image::write_atomically(&a.output, |tmp| std::fs::write(tmp, &svg).map_err(|e| e.to_string()))
            .map_err(anyhow::Error::msg)?;
    }
    eprintln!("wrote {}", a.output.display());
    if let Some(p) = &a.csv {
        write_csv(p, &curves, &angles, &cols)?;
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_values_broadcast_and_mismatches_are_errors() {
        let c = curves(&["phong".into()], &[4.0, 16.0]).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c[1], Curve { model: Model::Phong, shininess: 16.0 });
        assert!(curves(&["phong".into(), "lambert".into()], &[1.0, 2.0, 3.0]).is_err());
        assert!(curves(&["fong".into()], &[1.0]).is_err());
    }

    #[test]
    fn phong_lobe_peaks_at_r_with_the_normalised_value() {
        // At V = R, (V·R)^n = 1: the physical value is (n+2)/(2π), the lecture value 1.
        let c = Curve { model: Model::Phong, shininess: 32.0 };
        let (angles, cols) = sample(std::slice::from_ref(&c), Convention::Physical, 45.0, 181);
        let k = angles.iter().position(|&a| (a - 45.0).abs() < 1e-9).unwrap();
        assert!((cols[0][k] - 34.0 / (2.0 * PI)).abs() < 1e-4, "{}", cols[0][k]);
        let (_, lec) = sample(&[c], Convention::Lecture, 45.0, 181);
        // f32 vectors: V·R = 1 − O(1e-7), and the 32nd power makes that ~1e-5.
        assert!((lec[0][k] - 1.0).abs() < 1e-4, "{}", lec[0][k]);
        let best = (0..angles.len()).max_by(|&a, &b| cols[0][a].total_cmp(&cols[0][b])).unwrap();
        assert_eq!(best, k);
    }
}
