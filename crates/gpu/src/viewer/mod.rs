//! `illum view`: the interactive viewer. A window (winit + egui/eframe on the same wgpu device
//! as the raster engine) showing the raster engine's image of the scene, tone-mapped on the GPU
//! exactly as a PNG render, with a side panel that edits every material, light, the ambient
//! light, the convention and the per-term toggles live; "render with trace" renders the current
//! view on the CPU into a second panel; the edited scene saves back to TOML.
//!
//! Mouse: left drag orbits about the look-at point, right or middle drag pans, the wheel
//! zooms. Keys (over the image): arrows orbit, Shift+arrows pan, W/S or +/− zoom, R resets
//! the camera, F12 takes a screenshot.

mod blit;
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
    /// Draw a smaller image while the view changes when the full one is slower than
    /// `FRAME_BUDGET_S` (the full image follows once the changes settle).
    pub adaptive: bool,
    /// Start "render with trace" at once (a scripted screenshot then waits for it).
    pub trace: bool,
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
    /// The last raster time of the full view, s.
    pub full_raster_s: f64,
    /// Scale divisor of the interactive view (1 = it is the full view).
    pub interactive_scale: u32,
    pub screenshot: Option<PathBuf>,
    /// The last "render with trace": its seconds, and the raster view against it (when the
    /// view had not changed meanwhile).
    pub trace_s: Option<f64>,
    pub trace_vs_raster: Option<illum_core::compare::Metrics>,
}

/// Opens the viewer on `scene` and returns when its window closes.
pub fn run(scene: Scene, opts: ViewOptions) -> Result<ViewReport, String> {
    let (w, h) = opts.size.unwrap_or((scene.render.width, scene.render.height));
    let mut native = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        // Dithering would add ±1 to the bytes of the image, which are the PNG's.
        dithering: false,
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([w as f32 + PANEL_WIDTH, h as f32])
            .with_title(format!("illum view — {}", opts.title)),
        ..Default::default()
    };
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.device_descriptor = Arc::new(Gpu::device_descriptor);
    native.wgpu_options.wgpu_setup = egui_wgpu::WgpuSetup::CreateNew(setup);
    if let Ok(m) = std::env::var("ILLUM_PRESENT") {
        native.wgpu_options.surface.present_mode = match m.as_str() {
            "immediate" => wgpu::PresentMode::Immediate,
            "mailbox" => wgpu::PresentMode::Mailbox,
            "novsync" => wgpu::PresentMode::AutoNoVsync,
            _ => wgpu::PresentMode::AutoVsync,
        };
        native.wgpu_options.surface.desired_maximum_frame_latency = Some(1);
    }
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
    .map_err(|e| {
        format!(
            "cannot open the viewer window: {e} (illum view needs a display, X11 or Wayland, and a GPU \
             driver; on a headless machine run it under a virtual X server: xvfb-run illum view; \
             without a GPU install Mesa's lavapipe: apt-get install mesa-vulkan-drivers libvulkan1)"
        )
    })?;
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
    /// `App::version` when it started: the raster view is compared only if nothing changed.
    version: u64,
}

/// One raster engine with its tone mapper and the egui texture showing it.
struct View {
    raster: Raster<'static>,
    tone: Tonemapper,
    blit: blit::BlitTarget,
    size: (u32, u32),
    samples: u32,
    /// Changes not yet applied to this view.
    pending: Changes,
    /// Its last raster time, s.
    time: f64,
}

/// The raster time above which the view drops its resolution while it changes (s): with the
/// window's own drawing this keeps ≥ 30 frames per second.
pub const FRAME_BUDGET_S: f64 = 0.018;
/// The interactive view is at least 1/MAX_SCALE_DOWN of the full one per axis.
pub const MAX_SCALE_DOWN: u32 = 8;
/// Time without changes after which the full view is drawn again (s).
pub const SETTLE_S: f64 = 0.15;

/// The finished CPU render, shown in the second panel.
struct TraceResult {
    texture: egui::TextureHandle,
    info: String,
    image: Image,
    seconds: f64,
    metrics: Option<illum_core::compare::Metrics>,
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
    blit: blit::BlitPipeline,
    pub(crate) scene: Scene,
    pub(crate) initial_camera: Camera,
    /// The view at full size and the scene's samples, and the smaller one drawn while the
    /// camera or the scene changes (adaptive resolution).
    full: Option<View>,
    fast: Option<View>,
    /// Which of the two the window shows now.
    showing_fast: bool,
    /// Scale divisor of the interactive view (1/k per axis, k ≤ MAX_SCALE_DOWN).
    pub(crate) fast_scale: u32,
    pub(crate) adaptive: bool,
    last_change: Instant,
    pub(crate) view_size: (u32, u32),
    fixed_size: bool,
    pub(crate) samples: u32,
    /// FLAG_AMBIENT | FLAG_DIFFUSE | FLAG_SPECULAR | FLAG_SHADOWS, as toggled.
    pub(crate) terms: u32,
    /// The occlusion samples SSAO uses when switched on again.
    pub(crate) ssao_samples: u32,
    pub(crate) changes: Changes,
    raster_times: Vec<f64>,
    pub(crate) full_time: f64,
    frame_times: Vec<f64>,
    last_frame: Option<Instant>,
    frames: u64,
    trace: Option<TraceJob>,
    trace_result: Option<TraceResult>,
    /// Counts the edits of the scene and camera.
    version: u64,
    pub(crate) save_path: String,
    pub(crate) shot_path: String,
    pub(crate) status: String,
    pub(crate) error: Option<String>,
    opts: ViewOptions,
    report: Arc<Mutex<Option<Result<ViewReport, String>>>>,
    shot: Arc<Mutex<Option<Result<PathBuf, String>>>>,
    shot_requested: bool,
    /// Frames of a scripted run (`--frames`), counted once any `--trace` render is done.
    script_frames: u64,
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
            blit: blit::BlitPipeline::new(&rs.device, rs.target_format),
            initial_camera: scene.camera.clone(),
            scene,
            full: None,
            fast: None,
            showing_fast: false,
            fast_scale: 1,
            adaptive: opts.adaptive,
            last_change: Instant::now(),
            view_size,
            fixed_size: opts.size.is_some(),
            samples,
            terms: FLAGS_ALL,
            ssao_samples,
            changes: Changes { rebuild: true, ..Default::default() },
            raster_times: Vec::new(),
            full_time: 0.0,
            frame_times: Vec::new(),
            last_frame: None,
            frames: 0,
            trace: None,
            trace_result: None,
            version: 0,
            save_path: opts.save_to.display().to_string(),
            shot_path: "illum-view.png".into(),
            status: String::new(),
            error: None,
            opts,
            report,
            shot: Arc::new(Mutex::new(None)),
            shot_requested: false,
            script_frames: 0,
            closing: false,
        }
    }

    pub(crate) fn adapter_name(&self) -> &str {
        &self.gpu.adapter_name
    }

    pub(crate) fn msaa_counts(&self) -> &[u32] {
        &self.gpu.msaa_counts
    }

    /// The scene as the raster engine draws it at `size` with `samples`.
    fn render_scene(&self, size: (u32, u32), samples: u32) -> Scene {
        let mut s = self.scene.clone();
        s.render.width = size.0;
        s.render.height = size.1;
        s.render.samples = samples;
        s
    }

    /// A raster engine, tone mapper and blit target at `size`.
    /// The interactive view (`fast`) keeps one shadow box per directional light, so its shadow
    /// maps stay while the camera moves; the full view has cascades.
    fn build_view(&self, size: (u32, u32), samples: u32, fast: bool) -> Result<View, String> {
        let scene = self.render_scene(size, samples);
        let mut raster = Raster::with_cascades(self.gpu, &scene, !fast).map_err(|e| e.to_string())?;
        let mut f = raster.frame;
        f.flags = (f.flags & !FLAGS_ALL) | self.terms;
        raster.update_frame(f);
        let tone = Tonemapper::new(&self.gpu.device, raster.hdr_texture());
        let blit = self.blit.target(&self.gpu.device, &tone.output);
        Ok(View { raster, tone, blit, size, samples, pending: Changes::default(), time: 0.0 })
    }

    /// Brings `which` view up to date with the scene and draws it; its raster time in s.
    fn draw_view(&mut self, fast: bool) -> Result<f64, String> {
        let (size, samples) = if fast {
            let k = self.fast_scale.max(1);
            (((self.view_size.0 / k).max(16), (self.view_size.1 / k).max(16)), 1)
        } else {
            (self.view_size, self.samples)
        };
        let slot = if fast { &mut self.fast } else { &mut self.full };
        let stale = match slot {
            Some(v) => v.pending.rebuild || v.size != size || v.samples != samples,
            None => true,
        };
        if stale {
            *slot = None;
            let v = self.build_view(size, samples, fast)?;
            if fast {
                self.fast = Some(v);
            } else {
                self.full = Some(v);
            }
        }
        let scene = if self.full.iter().chain(self.fast.iter()).any(|v| v.pending.scene) {
            Some(self.render_scene(size, samples))
        } else {
            None
        };
        let (terms, camera, exposure, tonemap) =
            (self.terms, self.scene.camera.clone(), self.scene.render.exposure, self.scene.render.tonemap);
        let v = if fast { self.fast.as_mut() } else { self.full.as_mut() }.ok_or("no view")?;
        if v.pending.scene {
            if !v.raster.update_scene(scene.as_ref().ok_or("no scene")?) {
                // Another number of lights or shadow layers, or another specialisation.
                let nv = self.build_view(size, samples, fast)?;
                if fast {
                    self.fast = Some(nv);
                } else {
                    self.full = Some(nv);
                }
            }
        } else if v.pending.camera {
            v.raster.set_camera(&camera);
        }
        let gpu = self.gpu;
        let v = if fast { self.fast.as_mut() } else { self.full.as_mut() }.ok_or("no view")?;
        v.pending = Changes::default();
        let mut f = v.raster.frame;
        f.flags = (f.flags & !FLAGS_ALL) | terms;
        if f.flags != v.raster.frame.flags {
            v.raster.update_frame(f);
        }
        let t0 = Instant::now();
        v.tone.set(&gpu.queue, exposure, tonemap);
        v.raster.draw();
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        v.tone.record(&mut enc);
        gpu.queue.submit([enc.finish()]);
        v.raster.wait().map_err(|e| e.to_string())?;
        v.time = t0.elapsed().as_secs_f64();
        Ok(v.time)
    }

    /// Applies this frame's changes and draws: while the view changes, the interactive view
    /// (when the full one takes longer than `FRAME_BUDGET_S`), else the full one.
    fn update_raster(&mut self, ctx: &egui::Context) {
        let c = std::mem::take(&mut self.changes);
        for v in [self.full.as_mut(), self.fast.as_mut()].into_iter().flatten() {
            v.pending.camera |= c.camera;
            v.pending.scene |= c.scene;
            v.pending.rebuild |= c.rebuild;
            v.pending.redraw |= c.redraw;
        }
        let now = Instant::now();
        let changed = c.any();
        if changed {
            self.last_change = now;
        }
        if c.camera || c.scene || c.rebuild {
            self.version += 1;
        }
        let full_needed = self.full.as_ref().is_none_or(|v| v.pending.any());
        let fast_ok = self.adaptive && self.full_time > FRAME_BUDGET_S;
        let settled = now.duration_since(self.last_change).as_secs_f64() > SETTLE_S;
        let draw_fast = fast_ok && changed && self.full.is_some();
        let result = if draw_fast {
            // Fragments scale with the area: the largest level whose estimate fits the budget.
            let level = (1..=MAX_SCALE_DOWN)
                .find(|k| self.full_time / (*k * *k) as f64 <= FRAME_BUDGET_S)
                .unwrap_or(MAX_SCALE_DOWN);
            if level != self.fast_scale {
                self.fast_scale = level;
            }
            self.showing_fast = true;
            self.draw_view(true)
        } else if full_needed && (settled || !fast_ok || self.full.is_none()) || (self.showing_fast && settled) {
            self.showing_fast = false;
            let r = self.draw_view(false);
            if let Ok(t) = r {
                self.full_time = t;
            }
            r
        } else {
            if self.showing_fast || full_needed {
                // Draw the full view once the changes have settled.
                ctx.request_repaint_after(std::time::Duration::from_secs_f64(SETTLE_S));
            }
            return;
        };
        match result {
            Ok(t) => {
                push_window(&mut self.raster_times, t);
                self.error = None;
            }
            Err(e) => self.error = Some(e),
        }
    }

    fn shown(&self) -> Option<&View> {
        if self.showing_fast {
            self.fast.as_ref().or(self.full.as_ref())
        } else {
            self.full.as_ref()
        }
    }

    pub(crate) fn shown_size(&self) -> Option<(u32, u32)> {
        self.shown().map(|v| v.size)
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
            version: self.version,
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
                let mut info = format!(
                    "trace engine (CPU): {}×{}, {:.2} s, {:.1} M rays",
                    image.width,
                    image.height,
                    seconds,
                    rays as f64 * 1e-6
                );
                // The twins side by side: the raster view of the same scene against it.
                let mut metrics = None;
                if job.version == self.version && self.terms == FLAGS_ALL {
                    if let Some(raster) = self.full.as_ref().and_then(|v| v.raster.read_back().ok()) {
                        if let Ok(m) = illum_core::compare::compare(&image, &raster) {
                            info += &format!(
                                "\nraster vs trace (linear radiance): RMSE {:.2e}, PSNR {:.1} dB, SSIM {:.4}",
                                m.rmse, m.psnr, m.ssim
                            );
                            metrics = Some(m);
                        }
                    }
                }
                self.trace_result = Some(TraceResult { texture, info, image, seconds, metrics });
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

    /// What this run measured.
    fn view_report(&self, screenshot: Option<PathBuf>) -> ViewReport {
        let (r, f) = self.timing();
        ViewReport {
            adapter: self.gpu.adapter_name.clone(),
            view_width: self.view_size.0,
            view_height: self.view_size.1,
            frames: self.frames,
            mean_frame_s: f,
            mean_raster_s: r,
            full_raster_s: self.full_time,
            interactive_scale: if self.adaptive && self.full_time > FRAME_BUDGET_S { self.fast_scale } else { 1 },
            screenshot,
            trace_s: self.trace_result.as_ref().map(|t| t.seconds),
            trace_vs_raster: self.trace_result.as_ref().and_then(|t| t.metrics),
        }
    }

    fn finish(&mut self, ctx: &egui::Context, shot: Option<Result<PathBuf, String>>) {
        let result = match shot {
            Some(Err(e)) => Err(e),
            other => Ok(self.view_report(other.and_then(|s| s.ok()))),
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
        if self.opts.trace && self.frames == 3 {
            self.start_trace(&ctx);
        }

        // The panel's background is the frame's clear colour (`clear_color`): a filled
        // rectangle of its size would cost a software rasteriser a textured, blended fragment
        // per pixel.
        let panel_frame = egui::Frame::side_top_panel(&ctx.global_style()).fill(egui::Color32::TRANSPARENT);
        egui::Panel::left("controls").resizable(false).exact_size(PANEL_WIDTH).frame(panel_frame).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| panel::controls(self, ui));
        });

        if let Some(res) = &self.trace_result {
            let mut open = true;
            let (tex, info) = (res.texture.id(), res.info.clone());
            let size = res.texture.size_vec2();
            egui::Window::new("render with trace")
                .open(&mut open)
                .default_pos(egui::pos2(PANEL_WIDTH + 16.0, 16.0))
                .default_width(size.x.min(640.0))
                .show(&ctx, |ui| {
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
                let want =
                    (((rect.width() * ppp).round() as u32).max(16), ((rect.height() * ppp).round() as u32).max(16));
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
            self.update_raster(&ctx);
            if let (Some(v), None) = (self.shown(), &self.error) {
                // The view at its pixel size, centred (scaled to fit if the window is smaller).
                let size = egui::vec2(self.view_size.0 as f32, self.view_size.1 as f32) / ppp;
                let scale = (rect.width() / size.x).min(rect.height() / size.y).min(1.0);
                let shown = egui::Rect::from_center_size(rect.center(), size * scale);
                let shown = egui::Rect::from_min_size((shown.min * ppp).round() / ppp, shown.size());
                ui.painter().add(self.blit.callback(&self.gpu.queue, &v.blit, shown, ppp));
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
        // Scripted runs count their frames after the CPU render they wait for (if any).
        let waiting_for_trace = self.opts.trace && (self.trace.is_some() || self.frames <= 3);
        if !waiting_for_trace {
            self.script_frames += 1;
        }
        if !self.closing && self.opts.frames > 0 && !waiting_for_trace {
            match (&self.opts.screenshot, shot) {
                (Some(_), Some(s)) if self.shot_requested => self.finish(&ctx, Some(s)),
                (Some(p), _) if self.script_frames >= self.opts.frames as u64 && !self.shot_requested => {
                    self.shot_requested = true;
                    let p = p.clone();
                    self.screenshot(&ctx, p);
                }
                (None, _) if self.script_frames >= self.opts.frames as u64 => self.finish(&ctx, None),
                _ => {}
            }
            ctx.request_repaint();
        }
        if self.opts.orbit || self.trace.is_some() {
            ctx.request_repaint();
        }
    }

    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn on_exit(&mut self) {
        if let Some(j) = &self.trace {
            j.cancel.store(true, Ordering::Relaxed);
        }
        if let Ok(mut rep) = self.report.lock() {
            if rep.is_none() {
                *rep = Some(Ok(self.view_report(None)));
            }
        }
    }
}
