//! `illum fit`: the Blinn-Phong exponent n_b whose normalised lobe best matches the normalised
//! Phong lobe of exponent n_p (least squares over the hemisphere of light directions, weighted
//! by cos θ_l, for one view direction), with the residual of the rule of thumb n_b = 4·n_p.
//! The mathematics is in illum_core::fit.

use anyhow::bail;
use illum_core::fit::{fit, Fit};

#[derive(clap::Args)]
#[command(
    long_about = "Fit the Blinn-Phong exponent n_b whose normalised lobe best matches the normalised Phong lobe of exponent n_p, for one view direction: the lecture's \"Approximating Phong\" slide as a number.",
    after_help = const_format_help()
)]
pub struct Args {
    /// n_p, the Phong exponent (0 ..= 100000)
    #[arg(long, required_unless_present = "table")]
    phong: Option<f64>,
    /// θ_v, the angle of the view direction from N, degrees (0 ≤ θ_v < 90)
    #[arg(long, default_value_t = 0.0)]
    incidence: f64,
    /// Print n_b for n_p = 1 … 1000 at incidences 0°, 15°, 30°, 45°, 60°, 75°
    #[arg(long)]
    table: bool,
    /// Print JSON: {"phong": n_p, "incidence": deg, "blinn": n_b, "residual": r, "rule_of_thumb_residual": r4}
    /// (with --table: an array of such objects)
    #[arg(long)]
    json: bool,
}

const fn const_format_help() -> &'static str {
    concat!(
        "Criterion: for the view direction V at --incidence θ_v degrees from N, n_b minimises\n",
        "  E(n_b) = ∫_{Ω+} [f_P(L) − f_B(L)]² · cos θ_l dω_L\n",
        "over the hemisphere Ω+ of light directions L (cos θ_l = N·L > 0), with the BRDFs without ρs\n",
        "  f_P = (n_p+2)/(2π) · max(V·R, 0)^n_p,  R = 2(N·L)N − L                (normalised Phong)\n",
        "  f_B = (n_b+2)(n_b+4)/(8π(2^(−n_b/2) + n_b)) · max(N·H, 0)^n_b,  H = (V+L)/|V+L|  (normalised Blinn-Phong)\n",
        "The residual is the relative L2 error r(n_b) = sqrt(E(n_b) / ∫_{Ω+} f_P² cos θ_l dω):\n",
        "0 = identical lobes, 1 = as far off as a zero lobe. The rule of thumb n_b = 4·n_p is printed\n",
        "with its residual r(4·n_p).\n\n",
        "A blinn-phong [[material]] with exponent_from = \"phong\" converts its shininess by this fit\n",
        "at θ_v = 0 (normal incidence).\n\n",
        "Examples:\n  illum fit --phong 32\n  illum fit --phong 32 --incidence 45 --json\n  illum fit --table"
    )
}

pub const TABLE_PHONG: [f64; 11] = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0, 256.0, 512.0, 1000.0];
pub const TABLE_INCIDENCE: [f64; 6] = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0];

/// One fit as the JSON object the issue names, keys in that order.
pub fn json(f: &Fit) -> String {
    format!(
        "{{\"phong\": {}, \"incidence\": {}, \"blinn\": {}, \"residual\": {}, \"rule_of_thumb_residual\": {}}}",
        f.phong,
        f.incidence_deg,
        (f.blinn * 1e4).round() / 1e4,
        round_sig(f.residual),
        round_sig(f.rule_of_thumb_residual)
    )
}

fn round_sig(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let k = 10f64.powi(5 - x.abs().log10().floor() as i32);
    (x * k).round() / k
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.table {
        let mut fits = Vec::new();
        for &np in &TABLE_PHONG {
            for &deg in &TABLE_INCIDENCE {
                fits.push(fit(np, deg).map_err(anyhow::Error::msg)?);
            }
        }
        if a.json {
            let items: Vec<String> = fits.iter().map(json).collect();
            println!("[\n  {}\n]", items.join(",\n  "));
            return Ok(());
        }
        println!("Best Blinn-Phong exponent n_b (least squares, cos θ_l-weighted; see --help), by Phong n_p and view incidence:");
        print!("{:>7}", "n_p");
        for d in TABLE_INCIDENCE {
            print!("{:>12}", format!("{d}°"));
        }
        println!("{:>14}", "n_b/n_p at 0°");
        for (i, np) in TABLE_PHONG.iter().enumerate() {
            print!("{np:>7}");
            for j in 0..TABLE_INCIDENCE.len() {
                print!("{:>12.2}", fits[i * TABLE_INCIDENCE.len() + j].blinn);
            }
            println!("{:>14.3}", fits[i * TABLE_INCIDENCE.len()].blinn / np);
        }
        println!("\nResidual r of the fit / of the rule of thumb n_b = 4·n_p:");
        print!("{:>7}", "n_p");
        for d in TABLE_INCIDENCE {
            print!("{:>16}", format!("{d}°"));
        }
        println!();
        for (i, np) in TABLE_PHONG.iter().enumerate() {
            print!("{np:>7}");
            for j in 0..TABLE_INCIDENCE.len() {
                let f = &fits[i * TABLE_INCIDENCE.len() + j];
                print!("{:>16}", format!("{:.4}/{:.4}", f.residual, f.rule_of_thumb_residual));
            }
            println!();
        }
        return Ok(());
    }
    let Some(np) = a.phong else { bail!("--phong N is required (or --table)") };
    let f = fit(np, a.incidence).map_err(|e| anyhow::anyhow!("--phong {np} --incidence {}: {e}", a.incidence))?;
    if a.json {
        println!("{}", json(&f));
    } else {
        println!("Phong n_p = {} at view incidence {}°:", f.phong, f.incidence_deg);
        println!(
            "  best Blinn-Phong exponent  n_b = {:.3}   (n_b/n_p = {:.3})   residual r = {:.5}",
            f.blinn,
            f.blinn / f.phong.max(1e-12),
            f.residual
        );
        println!(
            "  rule of thumb  n_b = 4·n_p = {:.3}                       residual r = {:.5}",
            4.0 * f.phong,
            f.rule_of_thumb_residual
        );
        println!("  (r: relative L2 error of the cos θ_l-weighted least squares over the light hemisphere; see illum fit --help)");
    }
    Ok(())
}
