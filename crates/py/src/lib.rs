//! Python bindings (`import illum`): the native module `illum._illum`, wrapped by the Python
//! package in `crates/py/python/illum/`. A scene is held as its TOML document (the single
//! source of truth, so every edit is validated by the same loader as files, with the same
//! file:line:key errors) plus the loaded [`illum_core::Scene`]. Renders release the GIL and stop
//! promptly on Ctrl-C.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use glam::Vec3;
use illum_core::scene::{load_str, to_toml, Engine, Format};
use illum_core::shading::{blinn_phong, lambert, phong, Convention};
use illum_cpu::render::RenderError;
use illum_cpu::{RenderOptions, World};
use numpy::{PyArray1, PyArray3, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

mod edit;

pyo3::create_exception!(
    _illum,
    SceneError,
    pyo3::exceptions::PyException,
    "A scene that does not load: the message names the file, line and key."
);

fn scene_err(e: illum_core::SceneError) -> PyErr {
    SceneError::new_err(e.to_string())
}

/// A scene: its TOML document and the scene loaded from it.
#[pyclass(module = "illum._illum")]
pub struct NativeScene {
    doc: toml::Table,
    name: String,
    base: Option<PathBuf>,
    scene: illum_core::Scene,
}

const EMPTY: &str = "[camera]\nposition = [0, 1, 5]\nlook_at = [0, 0, 0]\nfov = 45\n";

impl NativeScene {
    fn from_text(text: &str, name: &str, base: Option<PathBuf>) -> PyResult<NativeScene> {
        let scene = load_str(text, name, Format::Toml, base.as_deref()).map_err(scene_err)?;
        let doc: toml::Table =
            text.parse().map_err(|e: toml::de::Error| SceneError::new_err(format!("{name}: {e}")))?;
        Ok(NativeScene { doc, name: name.to_string(), base, scene })
    }

    /// Reloads the scene from the edited document; on error the previous state is kept.
    fn commit(&mut self, doc: toml::Table) -> PyResult<()> {
        let text = toml::to_string(&doc).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let scene = load_str(&text, &self.name, Format::Toml, self.base.as_deref())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        self.doc = doc;
        self.scene = scene;
        Ok(())
    }
}

#[pymethods]
impl NativeScene {
    #[new]
    fn new() -> PyResult<NativeScene> {
        NativeScene::from_text(EMPTY, "<python>", None)
    }

    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<NativeScene> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| SceneError::new_err(format!("{}: cannot read scene file: {e}", path.display())))?;
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
            // JSON: loaded through the JSON reader, then held as TOML.
            let s = illum_core::scene::load_file(&path).map_err(scene_err)?;
            return NativeScene::from_text(
                &to_toml(&s),
                &path.display().to_string(),
                path.parent().map(|p| p.to_path_buf()),
            );
        }
        NativeScene::from_text(&text, &path.display().to_string(), path.parent().map(|p| p.to_path_buf()))
    }

    #[staticmethod]
    fn demo(name: &str) -> PyResult<NativeScene> {
        let text = illum_core::demo::source(name).ok_or_else(|| {
            let names: Vec<_> = illum_core::demo::names().collect();
            PyValueError::new_err(format!("no built-in scene named {name:?} (available: {})", names.join(", ")))
        })?;
        NativeScene::from_text(text, &format!("<demo:{name}>"), None)
    }

    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>", base_dir = None))]
    fn from_toml(text: &str, name: &str, base_dir: Option<PathBuf>) -> PyResult<NativeScene> {
        NativeScene::from_text(text, name, base_dir)
    }

    /// The scene as a complete TOML scene file (every default written out).
    fn to_toml(&self) -> String {
        to_toml(&self.scene)
    }

    /// The value at a dotted path ("render.width", "material.0.shininess", "light.1.power"),
    /// defaults included.
    fn get<'py>(&self, py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyAny>> {
        let full: toml::Table =
            to_toml(&self.scene).parse().map_err(|e: toml::de::Error| PyRuntimeError::new_err(e.to_string()))?;
        let v = edit::get(&full, path).map_err(PyKeyError::new_err)?;
        edit::to_py(py, v)
    }

    /// Sets the value at a dotted path; the scene is reloaded and validated at once.
    fn set(&mut self, path: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut doc = self.doc.clone();
        edit::set(&mut doc, path, edit::from_py(value)?).map_err(PyKeyError::new_err)?;
        self.commit(doc)
    }

    /// Appends a table (given as a dict) to the array `key` ("material", "object", "light").
    fn append(&mut self, key: &str, table: &Bound<'_, PyDict>) -> PyResult<()> {
        let mut doc = self.doc.clone();
        let t = match edit::from_py(table.as_any())? {
            toml::Value::Table(t) => t,
            _ => return Err(PyValueError::new_err("expected a dict")),
        };
        let arr = doc.entry(key.to_string()).or_insert_with(|| toml::Value::Array(Vec::new()));
        match arr {
            toml::Value::Array(a) => a.push(toml::Value::Table(t)),
            _ => return Err(PyValueError::new_err(format!("{key} is not an array of tables"))),
        }
        self.commit(doc)
    }

    fn material_names(&self) -> Vec<String> {
        self.scene.materials[..self.scene.declared_materials].iter().map(|m| m.name.clone()).collect()
    }

    fn light_count(&self) -> usize {
        self.scene.lights.len()
    }

    fn object_count(&self) -> usize {
        self.scene.objects.len()
    }

    fn triangle_count(&self) -> usize {
        self.scene.triangle_count()
    }

    /// Renders to a float32 array (H, W, 3) of linear radiance, W/(m²·sr). The GIL is released;
    /// Ctrl-C (KeyboardInterrupt) stops the render within a pixel's work.
    #[pyo3(signature = (engine = None, samples = None, width = None, height = None, seed = None, threads = 0))]
    #[allow(clippy::too_many_arguments)]
    fn render_image<'py>(
        &self,
        py: Python<'py>,
        engine: Option<&str>,
        samples: Option<u32>,
        width: Option<u32>,
        height: Option<u32>,
        seed: Option<u64>,
        threads: usize,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let s = self.with_overrides(engine, samples, width, height, seed)?;
        let (w, h) = (s.render.width as usize, s.render.height as usize);
        let img = run_cancellable(py, move |cancel| {
            let world = World::new(&s);
            illum_cpu::render(&s, &world, &RenderOptions { threads, progress: None, cancel: Some(cancel) })
                .map(|o| o.image)
        })?;
        let flat: Vec<f32> = img.pixels.iter().flat_map(|p| p.to_array()).collect();
        let arr = PyArray1::from_vec(py, flat);
        arr.reshape([h, w, 3])
    }

    /// Renders the per-term layers: a dict name → float32 array, (H, W, 3) or (H, W) for the
    /// scalars (depth, shadow, ao), plus "beauty" = the sum of the additive layers.
    #[pyo3(signature = (engine = None, samples = None, width = None, height = None, seed = None, threads = 0))]
    #[allow(clippy::too_many_arguments)]
    fn render_layers<'py>(
        &self,
        py: Python<'py>,
        engine: Option<&str>,
        samples: Option<u32>,
        width: Option<u32>,
        height: Option<u32>,
        seed: Option<u64>,
        threads: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = self.with_overrides(engine, samples, width, height, seed)?;
        let (w, h) = (s.render.width as usize, s.render.height as usize);
        let lo = run_cancellable(py, move |cancel| {
            let world = World::new(&s);
            illum_cpu::layers::render_layers(
                &s,
                &world,
                &RenderOptions { threads, progress: None, cancel: Some(cancel) },
            )
        })?;
        let d = PyDict::new(py);
        let rgb = |img: &illum_core::image::Image| -> PyResult<Bound<'py, PyAny>> {
            let flat: Vec<f32> = img.pixels.iter().flat_map(|p| p.to_array()).collect();
            Ok(PyArray1::from_vec(py, flat).reshape([h, w, 3])?.into_any())
        };
        d.set_item("beauty", rgb(&lo.beauty)?)?;
        for l in &lo.layers {
            if l.scalar {
                let flat: Vec<f32> = l.image.pixels.iter().map(|p| p.x).collect();
                d.set_item(l.name, PyArray1::from_vec(py, flat).reshape([h, w])?)?;
            } else {
                d.set_item(l.name, rgb(&l.image)?)?;
            }
        }
        Ok(d)
    }
}

impl NativeScene {
    /// The loaded scene with a render call's overrides applied and checked.
    fn with_overrides(
        &self,
        engine: Option<&str>,
        samples: Option<u32>,
        width: Option<u32>,
        height: Option<u32>,
        seed: Option<u64>,
    ) -> PyResult<illum_core::Scene> {
        let mut s = self.scene.clone();
        if let Some(e) = engine {
            s.render.engine = Engine::parse(e)
                .ok_or_else(|| PyValueError::new_err(format!("unknown engine {e:?} (trace, path, raster)")))?;
            if s.render.engine == Engine::Path && s.render.convention == Convention::Lecture {
                return Err(PyValueError::new_err("engine \"path\" needs convention = \"physical\" (the lecture's unnormalised lobes do not conserve energy)"));
            }
        }
        for (v, name) in [(samples, "samples"), (width, "width"), (height, "height")] {
            if v == Some(0) {
                return Err(PyValueError::new_err(format!("{name} must be ≥ 1")));
            }
        }
        if width.is_some_and(|w| w > 16384) || height.is_some_and(|h| h > 16384) {
            return Err(PyValueError::new_err("width and height must be ≤ 16384"));
        }
        s.render.samples = samples.unwrap_or(s.render.samples);
        s.render.width = width.unwrap_or(s.render.width);
        s.render.height = height.unwrap_or(s.render.height);
        s.render.seed = seed.unwrap_or(s.render.seed);
        Ok(s)
    }
}

/// Runs `f` on a worker thread without the GIL, waking every 20 ms to let Python deliver
/// signals; Ctrl-C sets the cancel flag (the render stops within a pixel's work) and raises
/// KeyboardInterrupt.
fn run_cancellable<T: Send + 'static>(
    py: Python<'_>,
    f: impl FnOnce(&AtomicBool) -> Result<T, RenderError> + Send + 'static,
) -> PyResult<T> {
    let cancel = Arc::new(AtomicBool::new(false));
    let c2 = cancel.clone();
    let worker = std::thread::spawn(move || f(&c2));
    loop {
        let done = py.detach(|| {
            let t = std::time::Instant::now();
            while !worker.is_finished() && t.elapsed().as_millis() < 20 {
                std::thread::sleep(std::time::Duration::from_millis(2));
            }
            worker.is_finished()
        });
        if done {
            break;
        }
        if let Err(e) = py.check_signals() {
            cancel.store(true, Ordering::SeqCst);
            let _ = py.detach(|| worker.join());
            return Err(e);
        }
    }
    match worker.join().map_err(|_| PyRuntimeError::new_err("the render thread panicked"))? {
        Ok(v) => Ok(v),
        Err(RenderError::Cancelled(_)) => Err(PyKeyboardInterrupt::new_err("render interrupted")),
        Err(e) => Err(PyValueError::new_err(e.to_string())),
    }
}

use pyo3::exceptions::PyKeyError;

fn image_from_array(a: &PyReadonlyArray3<f32>) -> PyResult<illum_core::image::Image> {
    let shape = a.shape();
    if shape.len() != 3 || shape[2] != 3 {
        return Err(PyValueError::new_err(format!("expected an array of shape (H, W, 3), got {shape:?}")));
    }
    let (h, w) = (shape[0], shape[1]);
    let view = a.as_array();
    let mut img = illum_core::image::Image::new(w as u32, h as u32);
    for y in 0..h {
        for x in 0..w {
            img.set(x as u32, y as u32, Vec3::new(view[[y, x, 0]], view[[y, x, 1]], view[[y, x, 2]]));
        }
    }
    Ok(img)
}

/// Writes an (H, W, 3) float32 array of linear radiance: .png (exposure, tone map, sRGB) or
/// .exr (linear).
#[pyfunction]
#[pyo3(signature = (img, path, exposure = 0.0, tonemap = "clamp"))]
fn save(img: PyReadonlyArray3<f32>, path: PathBuf, exposure: f32, tonemap: &str) -> PyResult<()> {
    let tm = illum_core::tonemap::Tonemap::parse(tonemap)
        .ok_or_else(|| PyValueError::new_err(format!("tonemap must be clamp, reinhard or aces, got {tonemap:?}")))?;
    let im = image_from_array(&img)?;
    illum_core::image::save(&im, &path, exposure, tm).map_err(PyValueError::new_err)
}

/// Reads a .png (decoded to linear) or .exr (linear radiance) as float32 (H, W, 3).
#[pyfunction]
fn load_image<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let img = illum_core::image::load(&path).map_err(PyValueError::new_err)?;
    let flat: Vec<f32> = img.pixels.iter().flat_map(|p| p.to_array()).collect();
    PyArray1::from_vec(py, flat).reshape([img.height as usize, img.width as usize, 3])
}

fn rows(a: &PyReadonlyArray2<f64>, name: &str) -> PyResult<Vec<Vec3>> {
    let s = a.shape();
    if s[1] != 3 {
        return Err(PyValueError::new_err(format!("{name}: expected shape (N, 3), got {s:?}")));
    }
    let v = a.as_array();
    Ok((0..s[0]).map(|i| Vec3::new(v[[i, 0]] as f32, v[[i, 1]] as f32, v[[i, 2]] as f32)).collect())
}

/// One model's lobe over rows of (n, l, v): kind "f" (normalised, 1/sr, without ρ) or "lobe"
/// (the lecture's unnormalised cosine lobe).
#[pyfunction]
fn _brdf<'py>(
    py: Python<'py>,
    model: &str,
    kind: &str,
    n: PyReadonlyArray2<f64>,
    l: PyReadonlyArray2<f64>,
    v: PyReadonlyArray2<f64>,
    shininess: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if shininess.is_nan() || shininess < 0.0 || !shininess.is_finite() {
        return Err(PyValueError::new_err(format!("shininess must be a finite number ≥ 0, got {shininess}")));
    }
    let (n, l, v) = (rows(&n, "n")?, rows(&l, "l")?, rows(&v, "v")?);
    if n.len() != l.len() || n.len() != v.len() {
        return Err(PyValueError::new_err("n, l and v must have the same number of rows"));
    }
    let e = shininess as f32;
    let f: fn(Vec3, Vec3, Vec3, f32) -> f32 = match (model, kind) {
        ("phong", "f") => phong::phong_f,
        ("phong", "lobe") => phong::phong_lobe,
        ("blinn-phong", "f") => blinn_phong::blinn_phong_f,
        ("blinn-phong", "lobe") => blinn_phong::blinn_phong_lobe,
        ("lambert", _) => |_, _, _, _| lambert::lambert_f(Vec3::ONE).x,
        _ => return Err(PyValueError::new_err(format!("unknown model/kind {model:?}/{kind:?}"))),
    };
    let out: Vec<f64> = (0..n.len()).map(|i| f(n[i], l[i], v[i], e) as f64).collect();
    Ok(PyArray1::from_vec(py, out))
}

/// The spot factor for cos α values: "warn" [(cos α)/cos θ]^n inside the cone, "smooth"
/// smoothstep(cos θ, cos θ_inner, cos α).
#[pyfunction]
#[pyo3(signature = (cos_alpha, cutoff, exponent = 0.0, falloff = "warn", inner = None))]
fn _spot_factor<'py>(
    py: Python<'py>,
    cos_alpha: Vec<f64>,
    cutoff: f64,
    exponent: f64,
    falloff: &str,
    inner: Option<f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if cutoff.is_nan() || cutoff <= 0.0 || cutoff >= 90.0 {
        return Err(PyValueError::new_err(format!("cutoff must be in 0 < cutoff < 90 degrees, got {cutoff}")));
    }
    let f = match falloff {
        "warn" => illum_core::light::Falloff::Warn,
        "smooth" => {
            let i = inner.unwrap_or(0.75 * cutoff);
            if !(0.0..cutoff).contains(&i) {
                return Err(PyValueError::new_err(format!("inner must be in 0 ..< cutoff, got {i}")));
            }
            illum_core::light::Falloff::Smooth { inner: i.to_radians() as f32 }
        }
        _ => return Err(PyValueError::new_err(format!("falloff must be \"warn\" or \"smooth\", got {falloff:?}"))),
    };
    let c = cutoff.to_radians() as f32;
    let out: Vec<f64> = cos_alpha
        .iter()
        .map(|&x| illum_core::light::spot::spot_factor(x as f32, c, exponent as f32, f) as f64)
        .collect();
    Ok(PyArray1::from_vec(py, out))
}

/// The Blinn-Phong exponent whose normalised lobe best matches the normalised Phong lobe of
/// exponent `phong` at view angle `incidence` (degrees): the cos θ_l-weighted least squares
/// over the hemisphere of light directions (docs/study-tools.md).
#[pyfunction]
#[pyo3(signature = (phong, incidence = 0.0))]
fn fit_blinn_exponent<'py>(py: Python<'py>, phong: f64, incidence: f64) -> PyResult<Bound<'py, PyDict>> {
    let f = illum_core::fit::fit(phong, incidence).map_err(PyValueError::new_err)?;
    let d = PyDict::new(py);
    d.set_item("phong", f.phong)?;
    d.set_item("incidence", f.incidence_deg)?;
    d.set_item("blinn", f.blinn)?;
    d.set_item("residual", f.residual)?;
    d.set_item("rule_of_thumb_residual", f.rule_of_thumb_residual)?;
    Ok(d)
}

/// Image metrics of `illum compare`: rmse, psnr, max_abs, mean_rel, ssim.
#[pyfunction]
fn compare<'py>(py: Python<'py>, a: PyReadonlyArray3<f32>, b: PyReadonlyArray3<f32>) -> PyResult<Bound<'py, PyDict>> {
    let m =
        illum_core::compare::compare(&image_from_array(&a)?, &image_from_array(&b)?).map_err(PyValueError::new_err)?;
    let d = PyDict::new(py);
    d.set_item("rmse", m.rmse)?;
    d.set_item("psnr", m.psnr)?;
    d.set_item("max_abs", m.max_abs)?;
    d.set_item("mean_rel", m.mean_rel)?;
    d.set_item("ssim", m.ssim)?;
    Ok(d)
}

/// Names of the built-in scenes.
#[pyfunction]
fn demos(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    PyList::new(py, illum_core::demo::names())
}

#[pymodule]
fn _illum(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeScene>()?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add_function(wrap_pyfunction!(save, m)?)?;
    m.add_function(wrap_pyfunction!(load_image, m)?)?;
    m.add_function(wrap_pyfunction!(_brdf, m)?)?;
    m.add_function(wrap_pyfunction!(_spot_factor, m)?)?;
    m.add_function(wrap_pyfunction!(demos, m)?)?;
    m.add_function(wrap_pyfunction!(fit_blinn_exponent, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add("CONVENTIONS", Convention::NAMES.to_vec())?;
    Ok(())
}
