//! The CPU frame loop shared by the engines: 16×16 tiles over a rayon pool, each pixel's
//! samples drawn from (seed, pixel, sample), so the image is bit-identical on any thread count.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use glam::Vec3;
use illum_core::camera::CameraFrame;
use illum_core::image::Image;
use illum_core::scene::{Engine, Scene};
use rayon::prelude::*;

use crate::path::PathTracer;
use crate::sampling::{stratified_2d, Rng};
use crate::trace::Tracer;
use crate::world::World;

const TILE: u32 = 16; // pixels; small enough to balance 2–64 threads, large enough to amortise
/// Camera rays go out in BLOCK_W×BLOCK_H pixel blocks of a tile, one packet each (64 =
/// PACKET rays at one sample per pixel; 8×4 rather than 4×4 when packets were 32: the shadow
/// packets of the bigger block traced 7 % faster, measured on bench-bunny; 8×8 with packets
/// of 64, see `PACKET`).
pub const BLOCK_W: u32 = 8;
pub const BLOCK_H: u32 = 8;

#[derive(Default)]
pub struct RenderOptions<'a> {
    /// Worker threads; 0 = all cores.
    pub threads: usize,
    /// Called with (pixels done, pixels total) as tiles finish.
    pub progress: Option<&'a (dyn Fn(u64, u64) + Sync)>,
    /// Set to stop early; the render then returns `Err(Cancelled)`.
    pub cancel: Option<&'a AtomicBool>,
}

#[derive(Debug, Clone)]
pub struct RenderOutput {
    pub image: Image,
    /// Every ray cast: primary, shadow, mirror, occlusion.
    pub rays: u64,
    pub seconds: f64,
    pub threads: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub enum RenderError {
    /// Stopped by the cancel flag; carries the tiles finished so far (the rest black).
    Cancelled(Box<Image>),
    Unsupported(String),
    Threads(String),
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderError::Cancelled(_) => write!(f, "render cancelled"),
            RenderError::Unsupported(s) | RenderError::Threads(s) => write!(f, "{s}"),
        }
    }
}

impl std::error::Error for RenderError {}

/// Something that gives the radiance along a camera ray (an engine).
pub trait Integrator: Sync {
    /// Radiance W/(m²·sr) along the unit ray; adds the rays it cast to `rays`.
    fn radiance(&self, origin: Vec3, dir: Vec3, rng: &mut Rng, rays: &mut u64) -> Vec3;

    /// [`Integrator::radiance`] of up to [`crate::accel::PACKET`] camera rays from one
    /// origin (a pixel block), `rngs[i]` and `out[i]` for `dirs[i]`; each result must equal
    /// what `radiance` gives for that ray. Engines that trace the block as a packet override
    /// it.
    fn radiance_block(&self, origin: Vec3, dirs: &[Vec3], rngs: &mut [Rng], rays: &mut u64, out: &mut [Vec3]) {
        for ((d, rng), o) in dirs.iter().zip(rngs).zip(out) {
            *o = self.radiance(origin, *d, rng, rays);
        }
    }

    /// Whether the engine draws from a sample's random stream on this scene. Where it does
    /// not (and one sample per pixel needs no jitter), the frame loop skips seeding a stream
    /// per sample and hands every sample the same unused one.
    fn draws_random(&self) -> bool {
        true
    }
}

/// A per-sample closure of the frame loop.
pub(crate) type SampleFn<'a, T> = dyn Fn(Vec3, &[Vec3], &mut [Rng], &mut u64, &mut [T]) + Sync + 'a;

/// A [`SampleFn`] that casts one camera ray at a time.
pub(crate) fn per_ray<T>(
    f: impl Fn(Vec3, Vec3, &mut Rng, &mut u64) -> T + Sync,
) -> impl Fn(Vec3, &[Vec3], &mut [Rng], &mut u64, &mut [T]) + Sync {
    move |o, dirs, rngs, rays, out| {
        for ((d, rng), v) in dirs.iter().zip(rngs).zip(out) {
            *v = f(o, *d, rng, rays);
        }
    }
}

/// Renders the scene with the engine it names, on the CPU.
pub fn render(scene: &Scene, world: &World, opts: &RenderOptions) -> Result<RenderOutput, RenderError> {
    match scene.render.engine {
        Engine::Trace => {
            let tracer = Tracer::new(scene, world);
            render_with(scene, &tracer, opts)
        }
        Engine::Path => {
            let tracer = PathTracer::new(scene, world);
            render_with(scene, &tracer, opts)
        }
        e => Err(RenderError::Unsupported(format!(
            "engine \"{}\" is not available on the CPU in this version",
            e.name()
        ))),
    }
}

/// The frame loop over any integrator.
pub fn render_with(
    scene: &Scene,
    integrator: &dyn Integrator,
    opts: &RenderOptions,
) -> Result<RenderOutput, RenderError> {
    let start = Instant::now();
    let sample = |o: Vec3, dirs: &[Vec3], rngs: &mut [Rng], rays: &mut u64, out: &mut [Vec3]| {
        integrator.radiance_block(o, dirs, rngs, rays, out);
        // A NaN or Inf never reaches a pixel: such a sample is dropped (counted as 0).
        for l in out.iter_mut().filter(|l| !l.is_finite()) {
            *l = Vec3::ZERO;
        }
    };
    let (w, h) = (scene.render.width, scene.render.height);
    let to_image = |px: Vec<Vec3>| Image { width: w, height: h, pixels: px };
    match frame_loop(scene, opts, &sample, integrator.draws_random())? {
        Frame::Done { pixels, rays, threads } => {
            Ok(RenderOutput { image: to_image(pixels), rays, seconds: start.elapsed().as_secs_f64(), threads })
        }
        Frame::Cancelled(pixels) => Err(RenderError::Cancelled(Box::new(to_image(pixels)))),
    }
}

/// What the frame loop produced: every pixel (image order), or the finished tiles.
pub(crate) enum Frame<T> {
    Done { pixels: Vec<T>, rays: u64, threads: usize },
    Cancelled(Vec<T>),
}

/// The tiled, parallel, reproducible loop over pixels and samples, for any per-sample value
/// (radiance, or radiance split into layers); the pixel is the mean of its samples.
/// `random`: whether `sample` draws from the per-sample streams (see
/// [`Integrator::draws_random`]).
pub(crate) fn frame_loop<T>(
    scene: &Scene,
    opts: &RenderOptions,
    sample: &SampleFn<T>,
    random: bool,
) -> Result<Frame<T>, RenderError>
where
    T: Copy + Default + Send + std::ops::AddAssign + std::ops::Mul<f32, Output = T>,
{
    let (w, h) = (scene.render.width, scene.render.height);
    let frame = scene.camera.frame(w, h);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| RenderError::Threads(e.to_string()))?;
    let threads = pool.current_num_threads();
    let tiles: Vec<(u32, u32)> =
        (0..h.div_ceil(TILE)).flat_map(|ty| (0..w.div_ceil(TILE)).map(move |tx| (tx, ty))).collect();
    let done = AtomicU64::new(0);
    let total = w as u64 * h as u64;
    let rays = AtomicU64::new(0);
    let cancelled = || opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    // Each tile writes its pixels straight into the image (the tiles are disjoint), while
    // they are still in cache, rather than the image being assembled from them afterwards
    // (a pass over the whole frame that cost 3 % of a bench-bunny frame).
    let n_px = w as usize * h as usize;
    let mut pixels: Vec<T> = Vec::with_capacity(n_px);
    let image = ImagePtr(pixels.as_mut_ptr());
    let image = &image;
    let results: Vec<bool> = pool.install(|| {
        tiles
            .par_iter()
            .map(|&(tx, ty)| {
                let mut local_rays = 0u64;
                let (x0, y0) = (tx * TILE, ty * TILE);
                let (tw, th) = (TILE.min(w - x0) as usize, TILE.min(h - y0) as usize);
                // SAFETY: the tile's pixels lie in the image's capacity (w·h) and no other tile
                // writes them. (The tile checks `cancelled` before each block, its first too.)
                let finished =
                    unsafe { render_tile(scene, &frame, sample, random, tx, ty, &mut local_rays, &cancelled, image) };
                if !finished {
                    // An unfinished tile is blank (whatever it wrote before the cancel).
                    for r in 0..th {
                        let start = (y0 as usize + r) * w as usize + x0 as usize;
                        for c in 0..tw {
                            // SAFETY: as above.
                            unsafe { image.0.add(start + c).write(T::default()) };
                        }
                    }
                    return false;
                }
                rays.fetch_add(local_rays, Ordering::Relaxed);
                let px = (tw * th) as u64;
                let n = done.fetch_add(px, Ordering::Relaxed) + px;
                if let Some(p) = opts.progress {
                    p(n, total);
                }
                true
            })
            .collect()
    });
    // SAFETY: every tile wrote all of its pixels (finished or not), and the tiles cover the
    // image.
    unsafe { pixels.set_len(n_px) };
    if !results.iter().all(|&done| done) {
        return Ok(Frame::Cancelled(pixels));
    }
    Ok(Frame::Done { pixels, rays: rays.into_inner(), threads })
}

/// The image being written by the tiles of the frame loop, each to its own pixels.
struct ImagePtr<T>(*mut T);

// SAFETY: the tiles write disjoint pixels of one allocation that outlives the loop.
unsafe impl<T: Send> Sync for ImagePtr<T> {}

/// Renders tile `(tx, ty)` into its pixels of `image` (a `w·h` image in row order): false if
/// cancelled before it finished (some of its pixels then unwritten). Each pixel is written
/// once, as its block is done, while it is in cache: no per-tile buffer is filled and copied
/// (at one sample a pixel, a pass that cost 2–3 % of a bench-bunny frame).
///
/// # Safety
/// `image` must point to the capacity of a `w·h` image whose tile `(tx, ty)` no other thread
/// writes meanwhile.
#[allow(clippy::too_many_arguments)]
unsafe fn render_tile<T>(
    scene: &Scene,
    frame: &CameraFrame,
    sample: &SampleFn<T>,
    random: bool,
    tx: u32,
    ty: u32,
    rays: &mut u64,
    cancelled: &dyn Fn() -> bool,
    image: &ImagePtr<T>,
) -> bool
where
    T: Copy + Default + std::ops::AddAssign + std::ops::Mul<f32, Output = T>,
{
    const P: usize = crate::accel::PACKET;
    let (w, h) = (scene.render.width, scene.render.height);
    let (x0, y0) = (tx * TILE, ty * TILE);
    let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
    let tw = x1 - x0;
    let spp = scene.render.samples.max(1);
    let seeded = random || spp > 1;
    let unused = Rng::new(0, 0, 0);
    // SAFETY (every write below): pixel (x, y) of this tile, inside the image (the caller's
    // contract).
    let put = |x: u32, y: u32, v: T| unsafe { image.0.add(y as usize * w as usize + x as usize).write(v) };
    // One BLOCK_W×BLOCK_H block of pixels at a time, its camera rays (pixel by pixel, sample by
    // sample) cast in packets. Each sample draws from its own (seed, pixel, sample) stream
    // and each pixel sums its samples in order, so the image is the same as ray by ray.
    // The pending packet: pixel slot, direction and sample stream of each ray (no
    // allocation per packet).
    let mut slot = [0usize; P];
    let mut dirs = [Vec3::Z; P];
    let mut rngs: [Rng; P] = std::array::from_fn(|_| unused.clone());
    let mut out = [T::default(); P];
    if spp == 1 {
        // One sample per pixel, exactly at the centres: a block is one packet, its directions
        // formed at once.
        for by in (y0..y1).step_by(BLOCK_H as usize) {
            for bx in (x0..x1).step_by(BLOCK_W as usize) {
                if cancelled() {
                    return false;
                }
                let d = block_directions(frame, bx, by);
                let mut n = 0;
                for y in by..(by + BLOCK_H).min(y1) {
                    for x in bx..(bx + BLOCK_W).min(x1) {
                        let j = ((y - by) * BLOCK_W + (x - bx)) as usize;
                        dirs[n] = Vec3::new(d[0][j], d[1][j], d[2][j]);
                        if seeded {
                            rngs[n] = Rng::new(scene.render.seed, y as u64 * w as u64 + x as u64, 0);
                        }
                        n += 1;
                    }
                }
                *rays += n as u64;
                sample(frame.origin, &dirs[..n], &mut rngs[..n], rays, &mut out[..n]);
                let mut j = 0;
                for y in by..(by + BLOCK_H).min(y1) {
                    for x in bx..(bx + BLOCK_W).min(x1) {
                        // The pixel's sum of its one sample, as with several (0 + v: the
                        // same bits, −0 included).
                        let mut sum = T::default();
                        sum += out[j];
                        put(x, y, sum);
                        j += 1;
                    }
                }
            }
        }
        return true;
    }
    let mut sums = vec![T::default(); (tw * (y1 - y0)) as usize];
    let mut n = 0usize;
    let mut flush =
        |n: &mut usize, slot: &[usize; P], dirs: &[Vec3; P], rngs: &mut [Rng; P], sums: &mut [T], rays: &mut u64| {
            *rays += *n as u64;
            sample(frame.origin, &dirs[..*n], &mut rngs[..*n], rays, &mut out[..*n]);
            for (&k, v) in slot[..*n].iter().zip(&out[..*n]) {
                sums[k] += *v;
            }
            *n = 0;
        };
    for by in (y0..y1).step_by(BLOCK_H as usize) {
        for bx in (x0..x1).step_by(BLOCK_W as usize) {
            if cancelled() {
                return false;
            }
            for y in by..(by + BLOCK_H).min(y1) {
                for x in bx..(bx + BLOCK_W).min(x1) {
                    let pixel = y as u64 * w as u64 + x as u64;
                    for s in 0..spp {
                        let mut rng =
                            if seeded { Rng::new(scene.render.seed, pixel, s as u64) } else { unused.clone() };
                        let seed = crate::sampling::mix64(pixel ^ scene.render.seed) as u32;
                        let off = stratified_2d(s, spp, seed, &mut rng);
                        dirs[n] = frame.direction(x as f32 + off.x, y as f32 + off.y);
                        rngs[n] = rng;
                        slot[n] = ((y - y0) * tw + (x - x0)) as usize;
                        n += 1;
                        if n == P {
                            flush(&mut n, &slot, &dirs, &mut rngs, &mut sums, rays);
                        }
                    }
                }
            }
            if n > 0 {
                flush(&mut n, &slot, &dirs, &mut rngs, &mut sums, rays);
            }
        }
    }
    let inv = 1.0 / spp as f32;
    for y in y0..y1 {
        for x in x0..x1 {
            put(x, y, sums[((y - y0) * tw + (x - x0)) as usize] * inv);
        }
    }
    true
}

/// The camera directions through the centres of the pixels of the block at (x0, y0), lane
/// `r·BLOCK_W + c` for pixel (x0 + c, y0 + r), `[axis][lane]`: [`CameraFrame::direction`] at
/// the pixel centre bit for bit ([`CameraFrame::direction_lanes`]), eight square roots and
/// divisions to an instruction where the CPU has AVX2.
#[inline(always)]
fn block_directions(frame: &CameraFrame, x0: u32, y0: u32) -> [[f32; PACKET]; 3] {
    let xs: [f32; PACKET] = std::array::from_fn(|j| (x0 + j as u32 % BLOCK_W) as f32 + 0.5);
    let ys: [f32; PACKET] = std::array::from_fn(|j| (y0 + j as u32 / BLOCK_W) as f32 + 0.5);
    #[cfg(target_arch = "x86_64")]
    {
        /// # Safety
        /// The CPU must support AVX2.
        #[target_feature(enable = "avx2")]
        unsafe fn avx2(frame: &CameraFrame, xs: &[f32; PACKET], ys: &[f32; PACKET]) -> [[f32; PACKET]; 3] {
            frame.direction_lanes(xs, ys)
        }
        /// # Safety
        /// The CPU must support AVX2 and AVX-512 F, VL, BW and DQ.
        #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq")]
        unsafe fn avx512(frame: &CameraFrame, xs: &[f32; PACKET], ys: &[f32; PACKET]) -> [[f32; PACKET]; 3] {
            frame.direction_lanes(xs, ys)
        }
        match crate::accel::Isa::best() {
            // SAFETY: `Isa::best` names only what the CPU has.
            crate::accel::Isa::Avx512 => return unsafe { avx512(frame, &xs, &ys) },
            crate::accel::Isa::Avx2 => return unsafe { avx2(frame, &xs, &ys) },
            crate::accel::Isa::Baseline => {}
        }
    }
    frame.direction_lanes(&xs, &ys)
}

const PACKET: usize = crate::accel::PACKET;
const _: () = assert!((BLOCK_W * BLOCK_H) as usize == PACKET, "a block of camera rays is one packet");

/// Bytes the CPU frame loop needs for a W×H frame: the tile results and the image (f32 RGB
/// each) and the 8-bit copy a PNG writer makes.
pub fn frame_bytes(width: u32, height: u32) -> u64 {
    let px = width as u64 * height as u64;
    px * (12 + 12 + 3)
}
