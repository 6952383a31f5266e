//! `illum demo`: the built-in scenes.

use std::path::PathBuf;

use anyhow::{bail, Context};
use illum_core::demo;

#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  illum demo --list\n  illum demo spheres -o spheres.toml\n  illum render spheres.toml"
)]
pub struct Args {
    /// Name of the built-in scene (see --list)
    name: Option<String>,
    /// List the built-in scenes
    #[arg(long)]
    list: bool,
    /// Write the scene file here (default: print it on stdout)
    #[arg(short, long)]
    output: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.list || a.name.is_none() {
        for (name, about, _) in demo::DEMOS {
            println!("{name:10} {about}");
        }
        return Ok(());
    }
    let name = a.name.unwrap_or_default();
    let Some(text) = demo::source(&name) else {
        let names: Vec<_> = demo::names().collect();
        bail!("no built-in scene named \"{name}\" (available: {})", names.join(", "));
    };
    match a.output {
        Some(p) => {
            illum_core::image::write_atomically(&p, |tmp| std::fs::write(tmp, text).map_err(|e| e.to_string()))
                .map_err(anyhow::Error::msg)
                .with_context(|| format!("writing {}", p.display()))?;
            eprintln!("wrote {} (render it with: illum render {})", p.display(), p.display());
        }
        None => print!("{text}"),
    }
    Ok(())
}
