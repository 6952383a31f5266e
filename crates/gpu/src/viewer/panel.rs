//! The viewer's side panel: every field of the scene that shading reads, editable live.

use eframe::egui;
use glam::Vec3;
use illum_core::light::{Falloff, LightKind};
use illum_core::scene::AmbientIrradiance;
use illum_core::shading::{Convention, Model};
use illum_core::tonemap::Tonemap;

use super::App;
use crate::raster::{FLAG_AMBIENT, FLAG_DIFFUSE, FLAG_EMISSION, FLAG_MIRROR, FLAG_SHADOWS, FLAG_SPECULAR};

/// Three drag values (and, for colours, a picker); true when changed.
fn vec3_edit(
    ui: &mut egui::Ui,
    label: &str,
    v: &mut Vec3,
    speed: f64,
    range: Option<(f32, f32)>,
    colour: bool,
) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        ui.label(label);
        for c in [&mut v.x, &mut v.y, &mut v.z] {
            let mut d = egui::DragValue::new(c).speed(speed).max_decimals(4);
            if let Some((lo, hi)) = range {
                d = d.range(lo..=hi);
            }
            changed |= ui.add(d).changed();
        }
        if colour {
            // The picker edits linear values in [0, 1]; reflectances above 1 are not physical.
            let mut rgb = [v.x.clamp(0.0, 1.0), v.y.clamp(0.0, 1.0), v.z.clamp(0.0, 1.0)];
            if egui::color_picker::color_edit_button_rgb(ui, &mut rgb).changed() {
                *v = Vec3::from(rgb);
                changed = true;
            }
        }
    });
    changed
}

fn scalar(ui: &mut egui::Ui, label: &str, x: &mut f32, speed: f64, lo: f32, hi: f32) -> bool {
    ui.horizontal(|ui| {
        ui.label(label);
        ui.add(egui::DragValue::new(x).speed(speed).range(lo..=hi).max_decimals(4)).changed()
    })
    .inner
}

fn degrees(ui: &mut egui::Ui, label: &str, rad: &mut f32, lo: f32, hi: f32) -> bool {
    let mut d = rad.to_degrees();
    let changed = ui.add(egui::Slider::new(&mut d, lo..=hi).text(label).suffix("°").max_decimals(2)).changed();
    if changed {
        *rad = d.to_radians();
    }
    changed
}

fn direction(ui: &mut egui::Ui, label: &str, d: &mut Vec3) -> bool {
    let changed = vec3_edit(ui, label, d, 0.01, Some((-1.0, 1.0)), false);
    if changed {
        let n = d.normalize_or_zero();
        if n != Vec3::ZERO {
            *d = n;
        }
    }
    changed
}

pub(crate) fn controls(app: &mut App, ui: &mut egui::Ui) {
    let ctx = ui.ctx().clone();
    ui.heading("illum view");
    let (raster, frame) = app.timing();
    ui.label(format!(
        "{}×{} · raster {:.1} ms · frame {:.1} ms ({:.0} fps)",
        app.view_size.0,
        app.view_size.1,
        raster * 1e3,
        frame * 1e3,
        if frame > 0.0 { 1.0 / frame } else { 0.0 }
    ));
    ui.small(app.adapter_name().to_string());
    if ui.checkbox(&mut app.adaptive, "adaptive resolution while moving").changed() {
        app.changes.redraw = true;
    }
    if let Some((w, h)) = app.shown_size() {
        ui.small(format!("showing {w}×{h}; the full view takes {:.0} ms", app.full_time * 1e3));
    }
    if !app.status.is_empty() {
        ui.colored_label(egui::Color32::LIGHT_BLUE, &app.status);
    }
    ui.separator();

    // ---- the terms ---------------------------------------------------------------------
    ui.strong("Terms: ambient + diffuse + specular = Phong reflection");
    ui.horizontal_wrapped(|ui| {
        for (flag, name) in [
            (FLAG_AMBIENT, "ambient"),
            (FLAG_DIFFUSE, "diffuse"),
            (FLAG_SPECULAR, "specular"),
            (FLAG_MIRROR, "mirror"),
            (FLAG_EMISSION, "emission"),
            (FLAG_SHADOWS, "shadows"),
        ] {
            let mut on = app.terms & flag != 0;
            if ui.checkbox(&mut on, name).changed() {
                app.terms ^= flag;
                app.changes.redraw = true;
            }
        }
    });
    ui.small("the terms of the surface seen; mirror: all that mirrors show (the layers of --layers)");
    ui.horizontal(|ui| {
        ui.label("convention");
        let c = &mut app.scene.render.convention;
        let before = *c;
        ui.radio_value(c, Convention::Physical, "physical");
        ui.radio_value(c, Convention::Lecture, "lecture");
        if *c != before {
            app.changes.scene = true;
        }
    });

    // ---- image ---------------------------------------------------------------------------
    egui::CollapsingHeader::new("Image").default_open(false).show(ui, |ui| {
        let r = &mut app.scene.render;
        if ui.add(egui::Slider::new(&mut r.exposure, -8.0..=8.0).text("exposure (EV)")).changed() {
            app.changes.redraw = true;
        }
        egui::ComboBox::from_label("tone map").selected_text(r.tonemap.name()).show_ui(ui, |ui| {
            for t in [Tonemap::Clamp, Tonemap::Reinhard, Tonemap::Aces] {
                if ui.selectable_value(&mut r.tonemap, t, t.name()).changed() {
                    app.changes.redraw = true;
                }
            }
        });
        if ui.add(egui::Slider::new(&mut r.max_depth, 0..=8).text("mirror depth")).changed() {
            app.changes.scene = true;
        }
        if vec3_edit(ui, "background", &mut r.background, 0.005, Some((0.0, 1e6)), true) {
            app.changes.scene = true;
        }
        let counts = app.msaa_counts().to_vec();
        egui::ComboBox::from_label("multisampling").selected_text(format!("{}×", app.samples)).show_ui(ui, |ui| {
            for n in counts {
                if ui.selectable_value(&mut app.samples, n, format!("{n}×")).changed() {
                    app.changes.rebuild = true;
                }
            }
        });
    });

    // ---- camera ------------------------------------------------------------------------
    egui::CollapsingHeader::new("Camera").show(ui, |ui| {
        let c = &mut app.scene.camera;
        let mut ch = vec3_edit(ui, "position", &mut c.position, 0.02, None, false);
        ch |= vec3_edit(ui, "look at", &mut c.look_at, 0.02, None, false);
        ch |= ui.add(egui::Slider::new(&mut c.fov_deg, 5.0..=150.0).text("fov").suffix("°")).changed();
        if ui.button("reset (R)").clicked() {
            *c = app.initial_camera.clone();
            ch = true;
        }
        if ch {
            app.changes.camera = true;
        }
        ui.small("drag: orbit · right/middle drag: pan · wheel: zoom · arrows, Shift+arrows, W/S");
    });

    // ---- ambient -----------------------------------------------------------------------
    egui::CollapsingHeader::new("Ambient light").default_open(true).show(ui, |ui| {
        let a = &mut app.scene.ambient;
        let mut auto = matches!(a.irradiance, AmbientIrradiance::Auto);
        let mut ch = false;
        ui.horizontal(|ui| {
            if ui.checkbox(&mut auto, "auto E_a").changed() {
                a.irradiance = if auto { AmbientIrradiance::Auto } else { AmbientIrradiance::Value(0.1) };
                ch = true;
            }
            if let AmbientIrradiance::Value(e) = &mut a.irradiance {
                ui.label("E_a (W/m²)");
                ch |= ui.add(egui::DragValue::new(e).speed(0.005).range(0.0..=1e6).max_decimals(4)).changed();
            }
        });
        ch |= vec3_edit(ui, "C_a", &mut a.color, 0.005, Some((0.0, 1e3)), true);
        if ch {
            app.changes.scene = true;
        }
        let mut ssao = a.occlusion_samples > 0;
        if ui.checkbox(&mut ssao, "ambient occlusion (SSAO)").changed() {
            if ssao {
                a.occlusion_samples = app.ssao_samples;
                if !a.occlusion_distance.is_finite() {
                    a.occlusion_distance = 0.5;
                }
            } else {
                app.ssao_samples = a.occlusion_samples;
                a.occlusion_samples = 0;
            }
            app.changes.rebuild = true;
        }
        if a.occlusion_samples > 0 {
            let mut rb = ui.add(egui::Slider::new(&mut a.occlusion_samples, 1..=64).text("samples")).changed();
            let mut r = if a.occlusion_distance.is_finite() { a.occlusion_distance } else { 0.5 };
            if ui.add(egui::Slider::new(&mut r, 0.01..=10.0).logarithmic(true).text("radius")).changed() {
                a.occlusion_distance = r;
                rb = true;
            }
            if rb {
                app.changes.rebuild = true;
            }
        }
    });

    // ---- materials ---------------------------------------------------------------------
    egui::CollapsingHeader::new(format!("Materials ({})", app.scene.materials.len())).default_open(true).show(
        ui,
        |ui| {
            for (i, m) in app.scene.materials.iter_mut().enumerate() {
                let name = if m.name.is_empty() { format!("material {i}") } else { m.name.clone() };
                egui::CollapsingHeader::new(name).id_salt(("material", i)).show(ui, |ui| {
                    let mut ch = false;
                    egui::ComboBox::from_id_salt(("model", i)).selected_text(model_name(m.model)).show_ui(ui, |ui| {
                        for md in [Model::Lambert, Model::Phong, Model::BlinnPhong] {
                            ch |= ui.selectable_value(&mut m.model, md, model_name(md)).changed();
                        }
                    });
                    ch |= ui
                        .add(
                            egui::Slider::new(&mut m.shininess, 0.0..=10000.0)
                                .logarithmic(true)
                                .smallest_positive(1.0)
                                .text("shininess n"),
                        )
                        .changed();
                    ch |= vec3_edit(ui, "ρd·C_diff", &mut m.diffuse, 0.005, Some((0.0, 1.0)), true);
                    ch |= vec3_edit(ui, "ρs·C_spec", &mut m.specular, 0.005, Some((0.0, 1.0)), true);
                    ch |= vec3_edit(ui, "ρa·C_amb", &mut m.ambient, 0.005, Some((0.0, 1.0)), true);
                    ch |= vec3_edit(ui, "mirror", &mut m.mirror, 0.005, Some((0.0, 1.0)), true);
                    ch |= vec3_edit(ui, "emission", &mut m.emission, 0.05, Some((0.0, 1e6)), false);
                    if ch {
                        app.changes.scene = true;
                    }
                });
            }
        },
    );

    // ---- lights ------------------------------------------------------------------------
    egui::CollapsingHeader::new(format!("Lights ({})", app.scene.lights.len())).default_open(true).show(ui, |ui| {
        for (i, l) in app.scene.lights.iter_mut().enumerate() {
            egui::CollapsingHeader::new(format!("{} {i}", l.type_name())).id_salt(("light", i)).show(ui, |ui| {
                let mut ch = false;
                let mut kind = l.type_name();
                egui::ComboBox::from_id_salt(("kind", i)).selected_text(kind).show_ui(ui, |ui| {
                    for k in ["point", "spot", "directional"] {
                        ui.selectable_value(&mut kind, k, k);
                    }
                });
                if kind != l.type_name() {
                    l.kind = convert_light(&l.kind, kind);
                    ch = true;
                }
                match &mut l.kind {
                    LightKind::Point { position, power } => {
                        ch |= vec3_edit(ui, "position", position, 0.02, None, false);
                        ch |= scalar(ui, "power Φ (W)", power, 1.0, 0.0, 1e9);
                    }
                    LightKind::Directional { direction: d, irradiance } => {
                        ch |= direction(ui, "direction", d);
                        ch |= scalar(ui, "irradiance E (W/m²)", irradiance, 0.01, 0.0, 1e9);
                    }
                    LightKind::Spot { position, direction: d, cutoff, exponent, power, falloff } => {
                        ch |= vec3_edit(ui, "position", position, 0.02, None, false);
                        ch |= direction(ui, "direction", d);
                        ch |= scalar(ui, "power Φ (W)", power, 1.0, 0.0, 1e9);
                        ch |= degrees(ui, "cutoff θ", cutoff, 0.5, 89.5);
                        let warn = matches!(falloff, Falloff::Warn);
                        let mut pick = warn;
                        ui.horizontal(|ui| {
                            ui.label("falloff");
                            ui.radio_value(&mut pick, true, "warn");
                            ui.radio_value(&mut pick, false, "smooth");
                        });
                        if pick != warn {
                            *falloff = if pick { Falloff::Warn } else { Falloff::Smooth { inner: 0.8 * *cutoff } };
                            ch = true;
                        }
                        match falloff {
                            Falloff::Warn => {
                                ch |= ui
                                    .add(egui::Slider::new(exponent, 0.0..=1000.0).logarithmic(true).text("exponent n"))
                                    .changed();
                            }
                            Falloff::Smooth { inner } => {
                                let hi = cutoff.to_degrees() - 0.01;
                                ch |= degrees(ui, "inner θ_inner", inner, 0.0, hi);
                            }
                        }
                    }
                }
                ch |= vec3_edit(ui, "C_light", &mut l.color, 0.005, Some((0.0, 1e3)), true);
                ch |= ui.checkbox(&mut l.shadows, "casts shadows").changed();
                if ch {
                    app.changes.scene = true;
                }
            });
        }
    });

    // ---- actions -----------------------------------------------------------------------
    ui.separator();
    match app.trace_running() {
        Some(f) => {
            ui.add(egui::ProgressBar::new(f).text(format!("CPU trace {:.0} %", f * 100.0)));
            if ui.button("cancel CPU render").clicked() {
                app.cancel_trace();
            }
        }
        None => {
            if ui.button("render with trace (CPU)").clicked() {
                app.start_trace(&ctx);
            }
        }
    }
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut app.save_path).desired_width(190.0));
        if ui.button("save TOML").clicked() {
            app.save();
        }
    });
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut app.shot_path).desired_width(190.0));
        if ui.button("screenshot").clicked() {
            let p = std::path::PathBuf::from(&app.shot_path);
            app.screenshot(&ctx, p);
        }
    });
}

fn model_name(m: Model) -> &'static str {
    match m {
        Model::Lambert => "lambert",
        Model::Phong => "phong",
        Model::BlinnPhong => "blinn-phong",
    }
}

/// A light of another type at the same place, with comparable strength: a point light's power
/// Φ gives a directional light the irradiance it had at 1 unit (Φ/4π), and back.
fn convert_light(k: &LightKind, to: &str) -> LightKind {
    use std::f32::consts::PI;
    let (position, dir, power) = match *k {
        LightKind::Point { position, power } => (position, Vec3::NEG_Y, power),
        LightKind::Spot { position, direction, power, .. } => (position, direction, power),
        LightKind::Directional { direction, irradiance } => (-direction * 5.0, direction, irradiance * 4.0 * PI * 25.0),
    };
    match to {
        "point" => LightKind::Point { position, power },
        "spot" => LightKind::Spot {
            position,
            direction: dir,
            cutoff: 30f32.to_radians(),
            exponent: 1.0,
            power,
            falloff: Falloff::Smooth { inner: 24f32.to_radians() },
        },
        _ => LightKind::Directional {
            direction: dir,
            irradiance: power / (4.0 * PI * position.length_squared().max(1.0)),
        },
    }
}
