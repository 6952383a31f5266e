//! `illum view`: the interactive viewer. A window (winit + egui/eframe on the same wgpu device
//! as the raster engine) showing the raster engine's image of the scene, tone-mapped on the GPU
//! exactly as a PNG render, with a side panel that edits every material, light, the ambient
//! light, the convention and the per-term toggles live; "render with trace" renders the current
//! view on the CPU into a second panel; the edited scene saves back to TOML.
//!
//! Mouse: left drag orbits about the look-at point, right or middle drag pans, the wheel
//! zooms. Keys (over the image): arrows orbit, Shift+arrows pan, W/S or +/− zoom, R resets
//! the camera, F12 takes a screenshot.

mod camera;
mod panel;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Instant;

use eframe::egui;
use eframe::egui_wgpu;
use illum_core::camera::Camera;
use illum_core::image::Image;
use illum_core::scene::Scene;

use crate::context::Gpu;
use crate::raster::{Raster, FLAGS_ALL};
use crate::tonemap::Tonemapper;

/// Width of the side panel, points.
pub const PANEL_WIDTH: f32 = 340.0;

/// How `illum view` starts and, for scripts and tests, when it stops.
#[derive(Debug, Clone, Default)]
pub struct ViewOptions {
    /// Size of the 3D view in pixels (default: the scene's `render.width` × `height`). The
    /// window opens that much wider than the side panel; resizing the window resizes the view.
    pub size: Option<(u32, u32)>,
    /// After `frames` frames: save a screenshot of the whole window here, then close.
    pub screenshot: Option<PathBuf>,
    /// Frames to run before the screenshot or exit (0 = run until the window is closed).
    pub frames: u32,
    /// Turn the camera a little every frame (to measure frame times while the view changes).
    pub orbit: bool,
    /// Where "save" writes the edited scene.
    pub save_to: PathBuf,
    /// A short name for the title bar.
    pub title: String,
}

/// What a run measured (printed by `illum view --frames N`).
#[derive(Debug, Clone, Default)]
pub struct ViewReport {
    pub adapter: String,
    pub view_width: u32,
    pub view_height: u32,
    /// Frames shown, and the mean time between them (s) after the first few.
    pub frames: u64,
    pub mean_frame_s: f64,
    /// Mean time of the raster engine's frame (draw + tone mapping, until the GPU is done), s.
    pub mean_raster_s: f64,
    pub screenshot: Option<PathBuf>,
}

/// Opens the viewer on `scene` and returns when its window closes.
pub fn run(scene: Scene, opts: ViewOptions) -> Result<ViewReport, String> {
    let (w, h) = opts.size.unwrap_or((scene.render.width, scene.render.height));
    let mut native = eframe::NativeOptions::default();
    native.renderer = eframe::Renderer::Wgpu;
    native.viewport = egui::ViewportBuilder::default()
        .with_inner_size([w as f32 + PANEL_WIDTH, h as f32])
        .with_title(format!("illum view — {}", opts.title));
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.device_descriptor = Arc::new(Gpu::device_descriptor);
    native.wgpu_options.wgpu_setup = egui_wgpu::WgpuSetup::CreateNew(setup);
    let report = Arc::new(Mutex::new(None::<Result<ViewReport, String>>));
    let out = report.clone();
    eframe::run_native(
        "illum view",
        native,
        Box::new(move |cc| {
            let rs = cc.wgpu_render_state.as_ref().ok_or("the window has no wgpu renderer")?;
            Ok(Box::new(App::new(rs, scene, opts, out)))
        }),
    )
    .map_err(|e| format!("cannot open the viewer window: {e}"))?;
    let result = report.lock().map_err(|e| e.to_string())?.take();
    result.unwrap_or_else(|| Err("the viewer closed before it drew a frame".into()))
}

/// A CPU render of the current view, running on other threads.
struct TraceJob {
    cancel: Arc<AtomicBool>,
    done: Arc<AtomicU64>,
    total: u64,
    rx: mpsc::Receiver<Result<(Image, f64, u64), String>>,
    exposure: f32,
    tonemap: illum_core::tonemap::Tonemap,
}

/// The finished CPU render, shown in the second panel.
struct TraceResult {
    texture: egui::TextureHandle,
    info: String,
    image: Image,
}

/// What the panel changed this frame.
#[derive(Default, Clone, Copy)]
pub(crate) struct Changes {
    /// Camera only: new per-frame constants.
    pub camera: bool,
    /// Materials, lights, ambient, convention, background: new buffers (or a rebuild).
    pub scene: bool,
    /// Image size, samples or SSAO parameters: a new raster engine.
    pub rebuild: bool,
    /// Term toggles or exposure: draw again.
    pub redraw: bool,
}

impl Changes {
    fn any(&self) -> bool {
        self.camera || self.scene || self.rebuild || self.redraw
    }
}

pub(crate) struct App {
    gpu: &'static Gpu,
    render_state: egui_wgpu::RenderState,
    pub(crate) scene: Scene,
    pub(crate) initial_camera: Camera,
    raster: Option<Raster<'static>>,
    tone: Option<Tonemapper>,
    texture: Option<egui::TextureId>,
    pub(crate) view_size: (u32, u32),
    fixed_size: bool,
    pub(crate) samples: u32,
    /// FLAG_AMBIENT | FLAG_DIFFUSE | FLAG_SPECULAR | FLAG_SHADOWS, as toggled.
    pub(crate) terms: u32,
    /// The occlusion samples SSAO uses when switched on again.
    pub(crate) ssao_samples: u32,
    pub(crate) changes: Changes,
    raster_times: Vec<f64>,
    frame_times: Vec<f64>,
    last_frame: Option<Instant>,
    frames: u64,
    trace: Option<TraceJob>,
    trace_result: Option<TraceResult>,
    pub(crate) save_path: String,
    pub(crate) shot_path: String,
    pub(crate) status: String,
    pub(crate) error: Option<String>,
    opts: ViewOptions,
    report: Arc<Mutex<Option<Result<ViewReport, String>>>>,
    shot: Arc<Mutex<Option<Result<PathBuf, String>>>>,
    shot_requested: bool,
    closing: bool,
}

impl App {
    fn new(
        rs: &egui_wgpu::RenderState,
        scene: Scene,
        opts: ViewOptions,
        report: Arc<Mutex<Option<Result<ViewReport, String>>>>,
    ) -> App {
        // The window's device, shared with the raster engine, lives as long as the process.
        let gpu: &'static Gpu = Box::leak(Box::new(Gpu::from_parts(&rs.adapter, rs.device.clone(), rs.queue.clone())));
        let samples = if gpu.msaa_counts.contains(&scene.render.samples) { scene.render.samples } else { 1 };
        let view_size = opts.size.unwrap_or((scene.render.width, scene.render.height));
        let ssao_samples = if scene.ambient.occlusion_samples > 0 { scene.ambient.occlusion_samples } else { 16 };
        App {
            gpu,
            render_state: rs.clone(),
            initial_camera: scene.camera.clone(),
            scene,
            raster: None,
            tone: None,
            texture: None,
            view_size,
            fixed_size: opts.size.is_some(),
            samples,
            terms: FLAGS_ALL,
            ssao_samples,
            changes: Changes { rebuild: true, ..Default::default() },
            raster_times: Vec::new(),
            frame_times: Vec::new(),
            last_frame: None,
            frames: 0,
            trace: None,
            trace_result: None,
            save_path: opts.save_to.display().to_string(),
            shot_path: "illum-view.png".into(),
            status: String::new(),
            error: None,
            opts,
            report,
            shot: Arc::new(Mutex::new(None)),
            shot_requested: false,
            closing: false,
        }
    }

    pub(crate) fn adapter_name(&self) -> &str {
        &self.gpu.adapter_name
    }

    pub(crate) fn msaa_counts(&self) -> &[u32] {
        &self.gpu.msaa_counts
    }

    /// The scene as the raster engine draws it: the view's size and samples.
    fn render_scene(&self) -> Scene {
        let mut s = self.scene.clone();
        s.render.width = self.view_size.0;
        s.render.height = self.view_size.1;
        s.render.samples = self.samples;
        s
    }

    /// A new raster engine and tone mapper (size, samples or SSAO changed, or the first frame).
    fn rebuild(&mut self) {
        let scene = self.render_scene();
        match Raster::new(self.gpu, &scene) {
            Ok(mut r) => {
                let mut f = r.frame;
                f.flags = (f.flags & !FLAGS_ALL) | self.terms;
                r.update_frame(f);
                let tone = Tonemapper::new(&self.gpu.device, r.hdr_texture());
                let view = tone.display_view();
                let mut renderer = self.render_state.renderer.write();
                let id = match self.texture {
                    Some(id) => {
                        renderer.update_egui_texture_from_wgpu_texture(
                            &self.gpu.device,
                            &view,
                            wgpu::FilterMode::Linear,
                            id,
                        );
                        id
                    }
                    None => renderer.register_native_texture(&self.gpu.device, &view, wgpu::FilterMode::Linear),
                };
                self.texture = Some(id);
                self.raster = Some(r);
                self.tone = Some(tone);
                self.error = None;
            }
            Err(e) => {
                self.raster = None;
                self.error = Some(e.to_string());
            }
        }
    }

    /// Applies this frame's changes and draws the raster image if anything changed.
    fn update_raster(&mut self) {
        let c = std::mem::take(&mut self.changes);
        if !c.any() && self.raster.is_some() {
            return;
        }
        if c.rebuild || self.raster.is_none() {
            self.rebuild();
        } else if c.scene {
            let scene = self.render_scene();
            let ok = self.raster.as_mut().is_some_and(|r| r.update_scene(&scene));
            if !ok {
                self.rebuild();
            }
        } else if c.camera {
            if let Some(r) = self.raster.as_mut() {
                r.set_camera(&self.scene.camera);
            }
        }
        let (Some(r), Some(tone)) = (self.raster.as_mut(), self.tone.as_ref()) else { return };
        let mut f = r.frame;
        f.flags = (f.flags & !FLAGS_ALL) | self.terms;
        if f.flags != r.frame.flags {
            r.update_frame(f);
        }
        let t0 = Instant::now();
        tone.set(&self.gpu.queue, self.scene.render.exposure, self.scene.render.tonemap);
        r.draw();
        let mut enc = self.gpu.device.create_command_encoder(&Default::default());
        tone.record(&mut enc);
        self.gpu.queue.submit([enc.finish()]);
        if let Err(e) = r.wait() {
            self.error = Some(e.to_string());
        }
        push_window(&mut self.raster_times, t0.elapsed().as_secs_f64());
    }

    pub(crate) fn timing(&self) -> (f64, f64) {
        (mean(&self.raster_times), mean(&self.frame_times))
    }

    pub(crate) fn trace_running(&self) -> Option<f32> {
        self.trace.as_ref().map(|j| j.done.load(Ordering::Relaxed) as f32 / j.total.max(1) as f32)
    }

    /// Starts the CPU `trace` engine on the current view (the scene's own samples per pixel).
    pub(crate) fn start_trace(&mut self, ctx: &egui::Context) {
        if let Some(j) = &self.trace {
            j.cancel.store(true, Ordering::Relaxed);
        }
        let mut scene = self.scene.clone();
        scene.render.width = self.view_size.0;
        scene.render.height = self.view_size.1;
        scene.render.engine = illum_core::scene::Engine::Trace;
        if self.terms != FLAGS_ALL {
            self.status = "the CPU render shows every term (the toggles are the raster view's)".into();
        }
        let cancel = Arc::new(AtomicBool::new(false));
        let done = Arc::new(AtomicU64::new(0));
        let total = scene.render.width as u64 * scene.render.height as u64;
        let (tx, rx) = mpsc::channel();
        let (c2, d2, ctx2) = (cancel.clone(), done.clone(), ctx.clone());
        std::thread::spawn(move || {
            let world = illum_cpu::World::new(&scene);
            let progress = |d: u64, _t: u64| {
                d2.store(d, Ordering::Relaxed);
                ctx2.request_repaint();
            };
            let opts = illum_cpu::render::RenderOptions { threads: 0, progress: Some(&progress), cancel: Some(&c2) };
            let r = illum_cpu::render(&scene, &world, &opts).map(|o| (o.image, o.seconds, o.rays));
            let _ = tx.send(r.map_err(|e| e.to_string()));
            ctx2.request_repaint();
        });
        self.trace = Some(TraceJob {
            cancel,
            done,
            total,
            rx,
            exposure: self.scene.render.exposure,
            tonemap: self.scene.render.tonemap,
        });
    }

    pub(crate) fn cancel_trace(&mut self) {
        if let Some(j) = self.trace.take() {
            j.cancel.store(true, Ordering::Relaxed);
            self.status = "CPU render cancelled".into();
        }
    }

    fn poll_trace(&mut self, ctx: &egui::Context) {
        let Some(job) = &self.trace else { return };
        match job.rx.try_recv() {
            Ok(Ok((image, seconds, rays))) => {
                let bytes = image.to_srgb8(job.exposure, job.tonemap);
                let ci = egui::ColorImage::from_rgb([image.width as usize, image.height as usize], &bytes);
                let texture = ctx.load_texture("trace", ci, egui::TextureOptions::LINEAR);
                let info = format!(
                    "trace engine (CPU): {}×{}, {:.2} s, {:.1} M rays",
                    image.width,
                    image.height,
                    seconds,
                    rays as f64 * 1e-6
                );
                self.trace_result = Some(TraceResult { texture, info, image });
                self.trace = None;
            }
            Ok(Err(e)) => {
                self.status = format!("CPU render: {e}");
                self.trace = None;
            }
            Err(mpsc::TryRecvError::Empty) => {}
            Err(mpsc::TryRecvError::Disconnected) => self.trace = None,
        }
    }

    /// Saves the edited scene as TOML.
    pub(crate) fn save(&mut self) {
        let path = PathBuf::from(&self.save_path);
        let text = illum_core::scene::to_toml(&self.scene);
        let r = illum_core::image::write_atomically(&path, |tmp| {
            std::fs::write(tmp, &text).map_err(|e| format!("{}: {e}", path.display()))
        });
        self.status = match r {
            Ok(()) => format!("saved {}", path.display()),
            Err(e) => format!("cannot save: {e}"),
        };
    }

    /// Asks for a screenshot of the whole window (saved as PNG when it arrives).
    pub(crate) fn screenshot(&mut self, ctx: &egui::Context, path: PathBuf) {
        let slot = self.shot.clone();
        let ctx2 = ctx.clone();
        ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::ScreenshotCallback::new(move |img| {
            let [w, h] = img.size;
            let rgb: Vec<u8> = img.pixels.iter().flat_map(|c| [c.r(), c.g(), c.b()]).collect();
            let r = illum_core::image::save_srgb8_png(&path, w as u32, h as u32, &rgb).map(|_| path.clone());
            if let Ok(mut s) = slot.lock() {
                *s = Some(r);
            }
            ctx2.request_repaint();
        })));
        self.status = "taking a screenshot…".into();
    }

    fn finish(&mut self, ctx: &egui::Context, shot: Option<Result<PathBuf, String>>) {
        let (r, f) = self.timing();
        let result = match shot {
            Some(Err(e)) => Err(e),
            other => Ok(ViewReport {
                adapter: self.gpu.adapter_name.clone(),
                view_width: self.view_size.0,
                view_height: self.view_size.1,
                frames: self.frames,
                mean_frame_s: f,
                mean_raster_s: r,
                screenshot: other.and_then(|s| s.ok()),
            }),
        };
        if let Ok(mut rep) = self.report.lock() {
            *rep = Some(result);
        }
        self.closing = true;
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }

    /// Mouse and keys over the image.
    fn handle_input(&mut self, ctx: &egui::Context, response: &egui::Response) {
        let cam = &mut self.scene.camera;
        let h = response.rect.height().max(1.0);
        let before = cam.clone();
        if response.dragged_by(egui::PointerButton::Primary) {
            let d = response.drag_delta();
            camera::orbit(cam, d.x / h * std::f32::consts::PI, d.y / h * std::f32::consts::PI);
        }
        if response.dragged_by(egui::PointerButton::Secondary) || response.dragged_by(egui::PointerButton::Middle) {
            let d = response.drag_delta();
            camera::pan(cam, d.x / h, d.y / h);
        }
        if response.hovered() {
            let scroll = ctx.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                camera::zoom(cam, (-scroll * 0.002).exp());
            }
        }
        if !ctx.egui_wants_keyboard_input() {
            let step = 3f32.to_radians();
            ctx.input(|i| {
                let shift = i.modifiers.shift;
                let key = |k| i.key_down(k);
                let (mut dx, mut dy) = (0.0f32, 0.0f32);
                if key(egui::Key::ArrowLeft) {
                    dx -= 1.0;
                }
                if key(egui::Key::ArrowRight) {
                    dx += 1.0;
                }
                if key(egui::Key::ArrowUp) {
                    dy -= 1.0;
                }
                if key(egui::Key::ArrowDown) {
                    dy += 1.0;
                }
                if dx != 0.0 || dy != 0.0 {
                    if shift {
                        camera::pan(cam, dx * 0.02, dy * 0.02);
                    } else {
                        camera::orbit(cam, dx * step, dy * step);
                    }
                }
                if key(egui::Key::W) || key(egui::Key::Plus) || key(egui::Key::Equals) {
                    camera::zoom(cam, 0.97);
                }
                if key(egui::Key::S) || key(egui::Key::Minus) {
                    camera::zoom(cam, 1.0 / 0.97);
                }
            });
            if ctx.input(|i| i.key_pressed(egui::Key::R)) {
                *cam = self.initial_camera.clone();
            }
            if ctx.input(|i| i.key_pressed(egui::Key::F12)) {
                let p = PathBuf::from(&self.shot_path);
                self.screenshot(ctx, p);
            }
        }
        if self.scene.camera != before {
            self.changes.camera = true;
        }
    }
}

fn push_window(v: &mut Vec<f64>, x: f64) {
    v.push(x);
    if v.len() > 120 {
        v.remove(0);
    }
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let now = Instant::now();
        if let Some(t) = self.last_frame {
            // The first frames include shader compilation: keep them out of the mean.
            if self.frames > 3 {
                push_window(&mut self.frame_times, (now - t).as_secs_f64());
            }
        }
        self.last_frame = Some(now);
        self.frames += 1;
        self.poll_trace(&ctx);

        egui::Panel::left("controls").resizable(true).default_size(PANEL_WIDTH).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| panel::controls(self, ui));
        });

        if let Some(res) = &self.trace_result {
            let mut open = true;
            let (tex, info) = (res.texture.id(), res.info.clone());
            let size = res.texture.size_vec2();
            egui::Window::new("render with trace").open(&mut open).default_width(size.x.min(640.0)).show(&ctx, |ui| {
                ui.label(info);
                let w = ui.available_width().min(size.x);
                ui.image(egui::load::SizedTexture::new(tex, egui::vec2(w, w * size.y / size.x)));
                if ui.button("save EXR (linear radiance)").clicked() {
                    let path = PathBuf::from("illum-view-trace.exr");
                    let r = illum_core::image::save(&res.image, &path, 0.0, illum_core::tonemap::Tonemap::Clamp);
                    self.status = match r {
                        Ok(()) => format!("saved {}", path.display()),
                        Err(e) => e,
                    };
                }
            });
            if !open {
                self.trace_result = None;
            }
        }

        egui::CentralPanel::default().frame(egui::Frame::NONE).show(ui, |ui| {
            let rect = ui.available_rect_before_wrap();
            let ppp = ctx.pixels_per_point();
            if !self.fixed_size {
                let want = (((rect.width() * ppp).round() as u32).max(16), ((rect.height() * ppp).round() as u32).max(16));
                if want != self.view_size {
                    self.view_size = want;
                    self.changes.rebuild = true;
                }
            }
            let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
            self.handle_input(&ctx, &response);
            if self.opts.orbit {
                camera::orbit(&mut self.scene.camera, 1f32.to_radians(), 0.0);
                self.changes.camera = true;
            }
            self.update_raster();
            if let (Some(id), None) = (self.texture, &self.error) {
                // The view at its pixel size, centred (scaled down to fit if the window is smaller).
                let size = egui::vec2(self.view_size.0 as f32, self.view_size.1 as f32) / ppp;
                let scale = (rect.width() / size.x).min(rect.height() / size.y).min(1.0);
                let shown = egui::Rect::from_center_size(rect.center(), size * scale);
                let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
                ui.painter().image(id, shown, uv, egui::Color32::WHITE);
            }
            if let Some(e) = &self.error {
                ui.painter().text(
                    rect.center(),
                    egui::Align2::CENTER_CENTER,
                    format!("raster engine: {e}"),
                    egui::FontId::proportional(16.0),
                    egui::Color32::LIGHT_RED,
                );
            }
        });

        // Scripted runs: screenshot after `frames`, then close; or just close.
        let shot = self.shot.lock().ok().and_then(|mut s| s.take());
        if let Some(s) = &shot {
            self.status = match s {
                Ok(p) => format!("saved {}", p.display()),
                Err(e) => format!("screenshot: {e}"),
            };
        }
        if !self.closing && self.opts.frames > 0 {
            match (&self.opts.screenshot, shot) {
                (Some(_), Some(s)) if self.shot_requested => self.finish(&ctx, Some(s)),
                (Some(p), _) if self.frames >= self.opts.frames as u64 && !self.shot_requested => {
                    self.shot_requested = true;
                    let p = p.clone();
                    self.screenshot(&ctx, p);
                }
                (None, _) if self.frames >= self.opts.frames as u64 => self.finish(&ctx, None),
                _ => {}
            }
            ctx.request_repaint();
        }
        if self.opts.orbit || self.trace.is_some() {
            ctx.request_repaint();
        }
    }

    fn on_exit(&mut self) {
        if let Some(j) = &self.trace {
            j.cancel.store(true, Ordering::Relaxed);
        }
        if let Ok(mut rep) = self.report.lock() {
            if rep.is_none() {
                let (r, f) = self.timing();
                *rep = Some(Ok(ViewReport {
                    adapter: self.gpu.adapter_name.clone(),
                    view_width: self.view_size.0,
                    view_height: self.view_size.1,
                    frames: self.frames,
                    mean_frame_s: f,
                    mean_raster_s: r,
                    screenshot: None,
                }));
            }
        }
    }
}
