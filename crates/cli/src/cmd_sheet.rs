//! `illum sheet`: a grid of renders of one scene with one or two parameters varied — the
//! lecture's "Phong vs Blinn-Phong with varying shininess" figure as one command. The first
//! --vary runs along the columns, the second down the rows; each cell is the scene with the
//! --set overrides, then its column's and row's values, rendered by illum_cpu::render with the
//! engine the scene names and tone-mapped with its exposure and tone map. Labels are drawn in
//! the built-in bitmap font.

use std::path::PathBuf;

use anyhow::{bail, Context};
use illum_core::scene::set::{Assignment, SceneText};
use illum_cpu::{RenderOptions, World};

use crate::font;

#[derive(clap::Args)]
#[command(after_help = "PATH uses the syntax of --set (see `illum render --help`): materials.0.shininess,
lights.1.power, camera.fov, render.convention, …

Examples:
  illum sheet scene.toml --vary materials.0.shininess=4,16,64,256 --vary materials.0.model=phong,blinn-phong -o sheet.png
  illum sheet scene.toml --vary render.convention=physical,lecture --set lights.0.power=50 --cell-width 200")]
pub struct Args {
    /// Scene file (.toml or .json); absent: the built-in `spheres` demo
    scene: Option<PathBuf>,
    /// PATH=v1,v2,…: a parameter and its values (first --vary: columns; second: rows)
    #[arg(long, value_name = "PATH=V1,V2,…", required = true)]
    vary: Vec<String>,
    /// PATH=VALUE: an override applied to every cell before the varied values (repeatable)
    #[arg(long = "set", value_name = "PATH=VALUE")]
    sets: Vec<Assignment>,
    /// Output sheet (.png)
    #[arg(short, long, default_value = "sheet.png")]
    output: PathBuf,
    /// Width of one cell in pixels
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(8..=4096))]
    cell_width: u32,
    /// Height of one cell in pixels (default: the scene's aspect ratio)
    #[arg(long, value_parser = clap::value_parser!(u32).range(8..=4096))]
    cell_height: Option<u32>,
    /// Samples per pixel (default: the scene's)
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1048576))]
    samples: Option<u32>,
    /// Worker threads; 0 or absent = all cores
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// A varied parameter: its path and values.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    pub path: String,
    pub values: Vec<String>,
}

impl std::str::FromStr for Vary {
    type Err = String;
    fn from_str(s: &str) -> Result<Vary, String> {
        let a: Assignment = s.parse()?;
        let values: Vec<String> = a.value.split(',').map(|v| v.trim().to_string()).filter(|v| !v.is_empty()).collect();
        if values.is_empty() {
            return Err(format!("--vary {s}: no values (expected PATH=V1,V2,…)"));
        }
        Ok(Vary { path: a.path, values })
    }
}

impl Vary {
    /// "shininess = 4": the last key of the path and the value.
    pub fn label(&self, i: usize) -> String {
        let key = self.path.rsplit('.').next().unwrap_or(&self.path);
        format!("{key} = {}", self.values[i])
    }
}

const SCALE: u32 = 2; // label glyph scale: 16 px text
const PAD: u32 = 8; // px around labels and between cells

/// Where everything goes on the sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub width: u32,
    pub height: u32,
    /// Top-left corner of cell (column, row) is (x0 + c·(cell_w + PAD), y0 + r·(cell_h + PAD)).
    pub x0: u32,
    pub y0: u32,
    pub cell_w: u32,
    pub cell_h: u32,
    pub title_y: u32,
    /// Glyph scale of the column labels: 2, or 1 where a label would be wider than its cell.
    pub col_scale: u32,
}

impl Layout {
    pub fn new(cols: &Vary, rows: Option<&Vary>, cell_w: u32, cell_h: u32) -> Layout {
        let lh = font::CELL * SCALE;
        let row_label_w = rows
            .map(|r| (0..r.values.len()).map(|i| font::text_size(&r.label(i), SCALE).0).max().unwrap_or(0) + 2 * PAD)
            .unwrap_or(PAD);
        let nr = rows.map_or(1, |r| r.values.len()) as u32;
        let nc = cols.values.len() as u32;
        let title_y = PAD;
        let y0 = title_y + lh + PAD + lh + PAD; // title line, then the column labels
        let grid_w = nc * cell_w + (nc - 1) * PAD;
        let title_w = font::text_size(&title(cols, rows), SCALE).0 + 2 * PAD;
        let width = (row_label_w + grid_w + PAD).max(title_w);
        let widest = (0..cols.values.len()).map(|i| font::text_size(&cols.label(i), SCALE).0).max().unwrap_or(0);
        let col_scale = if widest <= cell_w { SCALE } else { 1 };
        Layout {
            width,
            height: y0 + nr * cell_h + (nr - 1) * PAD + PAD,
            x0: row_label_w,
            y0,
            cell_w,
            cell_h,
            title_y,
            col_scale,
        }
    }
    pub fn cell(&self, c: u32, r: u32) -> (u32, u32) {
        (self.x0 + c * (self.cell_w + PAD), self.y0 + r * (self.cell_h + PAD))
    }
    /// Top-left corner of the label above column c.
    pub fn col_label(&self, cols: &Vary, c: usize) -> (i32, i32) {
        let (x, _) = self.cell(c as u32, 0);
        let (tw, th) = font::text_size(&cols.label(c), self.col_scale);
        ((x + self.cell_w / 2) as i32 - tw as i32 / 2, (self.y0 - PAD - th) as i32)
    }
    /// Top-left corner of the label left of row r.
    pub fn row_label(&self, r: usize) -> (i32, i32) {
        let (_, y) = self.cell(0, r as u32);
        (PAD as i32, (y + self.cell_h / 2) as i32 - (font::CELL * SCALE / 2) as i32)
    }
}

pub fn title(cols: &Vary, rows: Option<&Vary>) -> String {
    match rows {
        Some(r) => format!("columns: {}   rows: {}", cols.path, r.path),
        None => format!("columns: {}", cols.path),
    }
}

/// Lays the cells (RGB8, `cell_w`×`cell_h` each, row-major by row then column) out with labels.
pub fn compose(cols: &Vary, rows: Option<&Vary>, cell_w: u32, cell_h: u32, cells: &[Vec<u8>]) -> (Layout, Vec<u8>) {
    let lay = Layout::new(cols, rows, cell_w, cell_h);
    let mut buf = vec![255u8; (lay.width * lay.height * 3) as usize];
    let nc = cols.values.len();
    for (k, cell) in cells.iter().enumerate() {
        let (x0, y0) = lay.cell((k % nc) as u32, (k / nc) as u32);
        for y in 0..cell_h {
            let src = &cell[(y * cell_w * 3) as usize..((y + 1) * cell_w * 3) as usize];
            let o = (((y0 + y) * lay.width + x0) * 3) as usize;
            buf[o..o + src.len()].copy_from_slice(src);
        }
    }
    let black = [0, 0, 0];
    font::draw_text(
        &mut buf,
        (lay.width, lay.height),
        (PAD as i32, lay.title_y as i32),
        &title(cols, rows),
        SCALE,
        [90, 90, 90],
    );
    for c in 0..nc {
        let (x, y) = lay.col_label(cols, c);
        font::draw_text(&mut buf, (lay.width, lay.height), (x, y), &cols.label(c), lay.col_scale, black);
    }
    if let Some(rows) = rows {
        for r in 0..rows.values.len() {
            let (x, y) = lay.row_label(r);
            font::draw_text(&mut buf, (lay.width, lay.height), (x, y), &rows.label(r), SCALE, black);
        }
    }
    (lay, buf)
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let varies: Vec<Vary> =
        a.vary.iter().map(|s| s.parse()).collect::<Result<_, String>>().map_err(anyhow::Error::msg)?;
    if varies.len() > 2 {
        bail!("at most two --vary (columns, rows); got {}", varies.len());
    }
    if illum_core::image::file_kind(&a.output).map_err(anyhow::Error::msg)? != illum_core::image::FileKind::Png {
        bail!("{}: the sheet is written as .png", a.output.display());
    }
    let text = match &a.scene {
        Some(p) if illum_core::scene::gltf::is_gltf(p) => {
            bail!(
                "{}: `illum sheet` varies scene-file keys; put the glTF in a scene file (type = \"mesh\", file = …)",
                p.display()
            )
        }
        Some(p) => SceneText::read(p)?,
        None => SceneText::from_str(illum_core::demo::source("spheres").unwrap_or_default(), "<demo:spheres>"),
    };
    let cols = &varies[0];
    let rows = varies.get(1);
    let nr = rows.map_or(1, |r| r.values.len());
    let mut cells = Vec::new();
    let mut cell_h = a.cell_height;
    let t0 = std::time::Instant::now();
    for r in 0..nr {
        for c in 0..cols.values.len() {
            let mut sets = a.sets.clone();
            sets.push(Assignment { path: cols.path.clone(), value: cols.values[c].clone() });
            if let Some(rows) = rows {
                sets.push(Assignment { path: rows.path.clone(), value: rows.values[r].clone() });
            }
            let mut scene = text.load(&sets).with_context(|| {
                format!("cell ({}{})", cols.label(c), rows.map(|x| format!(", {}", x.label(r))).unwrap_or_default())
            })?;
            if r == 0 && c == 0 {
                for w in &scene.warnings {
                    eprintln!("warning: {w}");
                }
            }
            let ch = *cell_h.get_or_insert_with(|| {
                ((a.cell_width as f64 * scene.render.height as f64 / scene.render.width as f64).round() as u32)
                    .clamp(8, 4096)
            });
            scene.render.width = a.cell_width;
            scene.render.height = ch;
            if let Some(s) = a.samples {
                scene.render.samples = s;
            }
            let world = World::new(&scene);
            let out = illum_cpu::render(&scene, &world, &RenderOptions { threads: a.threads, ..Default::default() })?;
            cells.push(out.image.to_srgb8(scene.render.exposure, scene.render.tonemap));
        }
    }
    let ch = cell_h.unwrap_or(a.cell_width);
    let (lay, buf) = compose(cols, rows, a.cell_width, ch, &cells);
    illum_core::image::save_srgb8_png(&a.output, lay.width, lay.height, &buf).map_err(anyhow::Error::msg)?;
    eprintln!(
        "{}×{} cells of {}×{} in {:.2} s → {} ({}×{})",
        cols.values.len(),
        nr,
        a.cell_width,
        ch,
        t0.elapsed().as_secs_f64(),
        a.output.display(),
        lay.width,
        lay.height
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn varies() -> (Vary, Vary) {
        ("materials.0.shininess=4,16,64,256".parse().unwrap(), "materials.0.model=phong,blinn-phong".parse().unwrap())
    }

    #[test]
    fn labels_name_the_last_key_and_the_value() {
        let (c, r) = varies();
        assert_eq!(c.label(0), "shininess = 4");
        assert_eq!(c.label(3), "shininess = 256");
        assert_eq!(r.label(1), "model = blinn-phong");
        assert_eq!(title(&c, Some(&r)), "columns: materials.0.shininess   rows: materials.0.model");
        assert!("x=".parse::<Vary>().is_err());
    }

    #[test]
    fn sheet_is_the_grid_plus_label_margins_and_labels_are_inked() {
        let (c, r) = varies();
        let (cw, ch) = (40u32, 30u32);
        let cells = vec![vec![128u8; (cw * ch * 3) as usize]; 8];
        let (lay, buf) = compose(&c, Some(&r), cw, ch, &cells);
        // Row labels: "model = blinn-phong" = 19 glyphs · 16 px + 2·8 px padding.
        assert_eq!(lay.x0, 19 * 16 + 16);
        // Title line + column labels: 8 + 16 + 8 + 16 + 8.
        assert_eq!(lay.y0, 56);
        assert_eq!(lay.width, (lay.x0 + 4 * cw + 3 * PAD + PAD).max(font::text_size(&title(&c, Some(&r)), 2).0 + 16));
        assert_eq!(lay.height, 56 + 2 * ch + PAD + PAD);
        assert_eq!(buf.len(), (lay.width * lay.height * 3) as usize);
        // "shininess = 256" is 240 px at scale 2: wider than a 40 px cell, so scale 1.
        assert_eq!(lay.col_scale, 1);
        assert_eq!(Layout::new(&c, Some(&r), 256, 30).col_scale, 2);
        let px = |x: u32, y: u32| buf[((y * lay.width + x) * 3) as usize];
        // Cell (3, 1) holds its image; the gap between cells is white.
        let (x, y) = lay.cell(3, 1);
        assert_eq!(px(x + 1, y + 1), 128);
        assert_eq!(px(x - 1, y + 1), 255);
        // Each label has black ink inside its box, and the box of "shininess = 64" is centred on its column.
        let inked = |x0: i32, y0: i32, w: u32| {
            (0..w).any(|dx| (0..16).any(|dy| px((x0 + dx as i32) as u32, (y0 + dy) as u32) == 0))
        };
        for k in 0..4 {
            let (lx, ly) = lay.col_label(&c, k);
            assert!(inked(lx, ly, font::text_size(&c.label(k), 1).0), "column label {k}");
        }
        let (lx, _) = lay.col_label(&c, 2);
        let centre = lx + font::text_size(&c.label(2), 1).0 as i32 / 2;
        assert!((centre - (lay.cell(2, 0).0 + cw / 2) as i32).abs() <= 1);
        for k in 0..2 {
            let (lx, ly) = lay.row_label(k);
            assert!(inked(lx, ly, font::text_size(&r.label(k), 2).0), "row label {k}");
        }
    }
}
