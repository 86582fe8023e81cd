//! The Python module (feature `python`; `pip install .` builds it with maturin as
//! `prism._prism`, which `python/prism/__init__.py` re-exports). It is a thin layer: the
//! CLI's checks, the render and the metrics are the library's; here are only the
//! conversions (NumPy arrays, dicts, exceptions) and the one device a process shares.
//!
//! Renders, traces and comparisons run with the GIL released: other Python threads go on,
//! and the render looks at Python's signals between dispatches, so Ctrl-C stops it after
//! the current pass and raises KeyboardInterrupt.

use crate::gpu::layout::{GpuRay, NONE};
use crate::output::{Channel, Layer, Samples};
use crate::render::aov::{self, Aov};
use crate::render::progressive::warm_up;
use crate::render::stop::StopRules;
use crate::render::{Gpu, GpuOptions, RenderOptions, RenderStats};
use crate::{Error, Prepared};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyDict, PyString, PyTuple};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

/// The name scene text's errors carry in place of a file.
const TEXT_NAME: &str = "<string>";

/// `prism::Error` as the exception of its class (`python/prism/_errors.py`), with the
/// message the CLI prints.
impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        let class = match &e {
            Error::Scene { .. } | Error::Asset { .. } => "SceneError",
            Error::Io { .. } | Error::Output { .. } => "FileError",
            Error::Usage(_) => "UsageError",
            Error::NoGpu(_) | Error::Gpu(_) => "GpuError",
            Error::Shader(_) => "PrismError",
        };
        Python::attach(|py| {
            let class = py
                .import("prism._errors")
                .and_then(|m| m.getattr(class))
                .and_then(|c| Ok(c.cast_into::<pyo3::types::PyType>()?));
            match class {
                Ok(class) => PyErr::from_type(class, e.to_string()),
                Err(import_failed) => import_failed,
            }
        })
    }
}

/// A warning of class `prism.PrismWarning`, from the caller's line.
fn warn(py: Python<'_>, message: &str) -> PyResult<()> {
    let class = py.import("prism._errors")?.getattr("PrismWarning")?;
    let message =
        std::ffi::CString::new(message.replace('\0', " ")).expect("NUL bytes were replaced");
    PyErr::warn(py, &class, &message, 1)
}

/// The process's device, opened on first use (the driver's start-up and pipeline
/// compilation are paid once) with the CLI's environment variables: PRISM_BACKEND,
/// PRISM_ADAPTER, PRISM_CACHE_DIR (default: the user cache folder). A failed open is not
/// remembered, so a later call tries again.
fn gpu() -> crate::Result<&'static Gpu> {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    static OPENING: Mutex<()> = Mutex::new(());
    if let Some(gpu) = GPU.get() {
        return Ok(gpu);
    }
    let _one_at_a_time = OPENING
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(gpu) = GPU.get() {
        return Ok(gpu);
    }
    let env = |name| std::env::var(name).ok().filter(|v| !v.is_empty());
    let options = GpuOptions {
        backend: env("PRISM_BACKEND"),
        adapter: env("PRISM_ADAPTER"),
        cache_dir: env("PRISM_CACHE_DIR")
            .map(PathBuf::from)
            .or_else(crate::render::device::default_cache_dir),
    };
    let gpu = Gpu::new(&options)?;
    Ok(GPU.get_or_init(|| gpu))
}

/// The device, with the CLI's warning about an outdated software driver given once.
fn gpu_in(py: Python<'_>) -> PyResult<&'static Gpu> {
    static WARNED: AtomicBool = AtomicBool::new(false);
    let gpu = py.detach(gpu)?;
    if !WARNED.swap(true, Ordering::Relaxed)
        && let Some(warning) = crate::render::device::outdated_driver_warning(&gpu.info)
    {
        warn(py, &warning)?;
    }
    Ok(gpu)
}

/// `obj` as a C-contiguous f32 array (lists and float64 converted by NumPy), its data
/// copied out so it can cross into GIL-free code.
fn f32_array(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<(Vec<usize>, Vec<f32>)> {
    let kwargs = [("dtype", "float32")].into_py_dict(py)?;
    let array = py
        .import("numpy")?
        .call_method("ascontiguousarray", (obj,), Some(&kwargs))
        .map_err(|e| {
            PyTypeError::new_err(format!("{name}: not convertible to a float32 array ({e})"))
        })?
        .cast_into::<PyArrayDyn<f32>>()?;
    let read = array.readonly();
    let data = read
        .as_slice()
        .map_err(|e| PyValueError::new_err(format!("{name}: {e}")))?
        .to_vec();
    Ok((array.shape().to_vec(), data))
}

/// An H×W×3 array as pixels and its size, or a ValueError naming `name`'s shape.
fn image_array(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<(usize, usize, Vec<[f32; 3]>)> {
    let (shape, data) = f32_array(py, obj, name)?;
    match shape[..] {
        [h, w, 3] if h > 0 && w > 0 => {
            let pixels = data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
            Ok((w, h, pixels))
        }
        _ => Err(PyValueError::new_err(format!(
            "{name}: expected an image of shape (height, width, 3) with height, width ≥ 1, got {shape:?}"
        ))),
    }
}

/// Pixels (row by row) as an H×W×3 float32 array that owns the one flat copy made here.
fn image_to_numpy<'py>(
    py: Python<'py>,
    width: u32,
    height: u32,
    pixels: &[[f32; 3]],
) -> Bound<'py, PyArrayDyn<f32>> {
    let flat: Vec<f32> = pixels.iter().flatten().copied().collect();
    Array3::from_shape_vec((height as usize, width as usize, 3), flat)
        .expect("width × height pixels")
        .into_dyn()
        .into_pyarray(py)
}

/// Output layer names from a list of str or one comma-separated str.
fn aov_names(names: &Bound<'_, PyAny>) -> PyResult<Vec<Aov>> {
    let list: Vec<String> = match names.extract::<String>() {
        Ok(text) => vec![text],
        Err(_) => names.extract().map_err(|_| {
            PyTypeError::new_err("aovs: expected a list of layer names or a comma-separated str")
        })?,
    };
    Aov::parse_list(&list.join(",")).map_err(|e| PyValueError::new_err(format!("aovs: {e}")))
}

/// A layer as one array: H×W for one channel, H×W×C for more (uint32 for ids).
fn layer_to_numpy<'py>(
    py: Python<'py>,
    width: u32,
    height: u32,
    layer: &Layer,
) -> Bound<'py, PyAny> {
    let (w, h) = (width as usize, height as usize);
    let planes: Vec<Vec<f32>> = match &layer.channels[..] {
        [
            Channel {
                samples: Samples::U32(ids),
                ..
            },
        ] => {
            return Array2::from_shape_vec((h, w), ids.clone())
                .expect("one id per pixel")
                .into_pyarray(py)
                .into_any();
        }
        channels => channels
            .iter()
            .map(|c| match &c.samples {
                Samples::F32(v) => v.clone(),
                Samples::U32(v) => v.iter().map(|&x| x as f32).collect(),
            })
            .collect(),
    };
    if let [plane] = &planes[..] {
        return Array2::from_shape_vec((h, w), plane.clone())
            .expect("one value per pixel")
            .into_pyarray(py)
            .into_any();
    }
    let interleaved: Vec<f32> = (0..w * h)
        .flat_map(|i| planes.iter().map(move |p| p[i]))
        .collect();
    Array3::from_shape_vec((h, w, planes.len()), interleaved)
        .expect("a value per channel and pixel")
        .into_pyarray(py)
        .into_any()
}

/// Python's signal handlers run from a GIL-free render: Ctrl-C's KeyboardInterrupt.
// The closure stays: `Python::check_signals` has one lifetime, not the `for<'py>` that
// `attach` asks for, which clippy's suggestion misses.
#[allow(clippy::redundant_closure_for_method_calls)]
fn pending_signal() -> PyResult<()> {
    Python::attach(|py| py.check_signals())
}

/// A named choice (sampler, filter, metric) through the CLI's own parser.
fn parse_named<T: std::str::FromStr<Err = String>>(what: &str, value: &str) -> PyResult<T> {
    value
        .parse()
        .map_err(|e: String| PyValueError::new_err(format!("{what} {value:?}: {e}")))
}

/// A scene, validated, its BVH built and its buffers flattened: render it as often as
/// you like (`Scene.render`), or trace rays through it (`prism.trace`).
#[pyclass(frozen, module = "prism", name = "Scene")]
struct Scene {
    prepared: Prepared,
    /// The file it came from, or `<string>`.
    source: PathBuf,
}

#[pymethods]
impl Scene {
    /// Renders the scene as `prism render` does, each argument replacing the scene file's
    /// value (None keeps it). Returns (image, stats): image an H×W×3 float32 NumPy array
    /// of linear RGB (the mean of each pixel's samples, what an EXR output holds), stats
    /// a dict with the keys of `prism render --stats` plus `passes` and `samples_done`.
    ///
    /// aovs: output layers to render beside the image (names as `prism render --aov`:
    /// albedo, normal, depth, position, primitive, spp, variance; a list or a comma
    /// separated str). With them the result is (image, stats, layers), layers a dict of
    /// NumPy arrays by name: H×W×3 float32 for albedo, normal and position, H×W float32
    /// for depth, spp and variance, H×W uint32 for primitive (docs/scene-format.md,
    /// "Output layers", says what each holds).
    ///
    /// With target_error or time_limit and no spp, spp is a cap of 65536 as in the CLI.
    /// sampler: sobol, center, grid, random, jittered, poisson or adaptive; filter: box,
    /// tent or gaussian. Invalid values raise UsageError (a ValueError) with the CLI's
    /// message. The GIL is released while the GPU works; Ctrl-C stops the render after
    /// the current pass and raises KeyboardInterrupt.
    #[pyo3(signature = (spp=None, seed=None, sampler=None, target_error=None, time_limit=None, width=None, height=None, max_depth=None, *, filter=None, adaptive_threshold=None, aovs=None))]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        &self,
        py: Python<'py>,
        spp: Option<u32>,
        seed: Option<u32>,
        sampler: Option<&str>,
        target_error: Option<f64>,
        time_limit: Option<f64>,
        width: Option<u32>,
        height: Option<u32>,
        max_depth: Option<u32>,
        filter: Option<&str>,
        adaptive_threshold: Option<f64>,
        aovs: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let start = Instant::now();
        let prepared = &self.prepared;
        let mut options = RenderOptions::from_scene(&prepared.scene);
        let s = &mut options.settings;
        s.width = width.unwrap_or(s.width);
        s.height = height.unwrap_or(s.height);
        s.spp = spp.unwrap_or(s.spp);
        s.seed = seed.unwrap_or(s.seed);
        s.max_depth = max_depth.unwrap_or(s.max_depth);
        if let Some(name) = sampler {
            s.sampler = parse_named("sampler", name)?;
        }
        if let Some(name) = filter {
            s.filter = parse_named("filter", name)?;
        }
        if let Some(names) = aovs {
            options.aovs = aov_names(names)?;
        }
        StopRules {
            target_error,
            time_limit,
            adaptive_threshold,
            spp_given: spp.is_some(),
        }
        .apply(&mut options)?;
        options.validate()?;
        if let Some(message) = prepared.scene.chain_gain_error(options.settings.max_depth) {
            return Err(Error::Usage(message).into());
        }
        let gpu = gpu_in(py)?;
        let interrupt = Arc::new(AtomicBool::new(false));
        options.interrupt = Some(interrupt.clone());
        let mut signal: Option<PyErr> = None;
        let rendered = py.detach(|| -> crate::Result<_> {
            // As the CLI does: the first dispatch's compilation belongs to setup.
            warm_up(gpu, &prepared.scene, &prepared.gpu, &options)?;
            let setup_seconds = start.elapsed().as_secs_f64();
            let image = prepared.render(gpu, &options, &mut |_, _| {
                if signal.is_none()
                    && let Err(e) = pending_signal()
                {
                    signal = Some(e);
                    interrupt.store(true, Ordering::Relaxed);
                }
            })?;
            Ok((image, setup_seconds))
        });
        if let Some(e) = signal {
            return Err(e);
        }
        let (image, setup_seconds) = rendered?;
        if image.rays.nan_samples > 0 {
            warn(
                py,
                &format!(
                    "{} samples were NaN/Inf and left out of the image",
                    image.rays.nan_samples
                ),
            )?;
        }
        let stats = RenderStats::new(
            prepared,
            &options,
            &image,
            &self.source,
            Path::new(""),
            setup_seconds,
            gpu.adapter_name(),
        );
        let mut json = serde_json::to_value(&stats).expect("stats serialise");
        if let Some(map) = json.as_object_mut() {
            map.remove("output");
            map.insert("passes".into(), image.passes.into());
            map.insert("samples_done".into(), image.samples_done.into());
        }
        let stats = py
            .import("json")?
            .call_method1("loads", (json.to_string(),))?;
        let (w, h) = image.film_size();
        let beauty = image_to_numpy(py, w, h, &image.mean()).into_any();
        if aovs.is_none() {
            return PyTuple::new(py, [beauty, stats]);
        }
        let layers = PyDict::new(py);
        for &a in &options.aovs {
            let layer = aov::layer(&image, a, prepared.scene.render_origin)
                .expect("the render summed the layers it was asked for");
            layers.set_item(a.name(), layer_to_numpy(py, w, h, &layer))?;
        }
        PyTuple::new(py, [beauty, stats, layers.into_any()])
    }

    /// Image width in pixels, from the scene file.
    #[getter]
    fn width(&self) -> u32 {
        self.prepared.scene.render.width
    }

    /// Image height in pixels, from the scene file.
    #[getter]
    fn height(&self) -> u32 {
        self.prepared.scene.render.height
    }

    /// Samples per pixel, from the scene file.
    #[getter]
    fn spp(&self) -> u32 {
        self.prepared.scene.render.spp
    }

    /// The scene file, or `<string>` for scene text.
    #[getter]
    fn source(&self) -> String {
        self.source.display().to_string()
    }

    /// The loader's warnings (no lights, a missing MTL file...), also given as
    /// PrismWarning when the scene was loaded.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.prepared.scene.warnings.clone()
    }

    /// Triangles in the scene's meshes.
    #[getter]
    fn triangles(&self) -> usize {
        self.prepared.scene.triangle_count()
    }

    fn __repr__(&self) -> String {
        let s = &self.prepared.scene.render;
        format!(
            "<prism.Scene {} {}x{}, {} spp, {} triangles>",
            self.source.display(),
            s.width,
            s.height,
            s.spp,
            self.prepared.scene.triangle_count()
        )
    }
}

/// Loads a scene: a file or scene text (TOML, docs/scene-format.md).
///
/// A `pathlib.Path` (any os.PathLike) is a file. A `str` is scene text if it holds a line
/// break, or if it holds `=` and names no existing file; otherwise it is a file. Relative
/// mesh and texture paths resolve against the file's folder, or the current folder for
/// text, whose errors name `<string>` as the file. Use `loads` to say which explicitly.
/// Raises SceneError (bad scene or asset), FileError (unreadable file).
#[pyfunction]
fn load(py: Python<'_>, source: &Bound<'_, PyAny>) -> PyResult<Scene> {
    if let Ok(text) = source.cast::<PyString>() {
        let text = text.to_str()?;
        let is_text =
            text.contains(['\n', '\r']) || (text.contains('=') && !Path::new(text).is_file());
        if is_text {
            return loads(py, text, None);
        }
        return load_file(py, PathBuf::from(text));
    }
    match source.extract::<PathBuf>() {
        Ok(path) => load_file(py, path),
        Err(_) => Err(PyTypeError::new_err(format!(
            "load: expected a str or os.PathLike, got {}",
            source.get_type().name()?
        ))),
    }
}

/// Loads scene text (TOML). Relative mesh and texture paths resolve against `base_dir`
/// (default: the current folder); errors name `<string>` as the file.
#[pyfunction]
#[pyo3(signature = (text, base_dir=None))]
fn loads(py: Python<'_>, text: &str, base_dir: Option<PathBuf>) -> PyResult<Scene> {
    let base = base_dir.unwrap_or_default();
    let scene = py.detach(|| crate::scene::parse_str(text, Path::new(TEXT_NAME), &base))?;
    prepared(py, scene, PathBuf::from(TEXT_NAME))
}

fn load_file(py: Python<'_>, path: PathBuf) -> PyResult<Scene> {
    let scene = py.detach(|| crate::scene::load(&path))?;
    prepared(py, scene, path)
}

/// The scene's BVH built (GIL released), its warnings given as PrismWarning.
fn prepared(py: Python<'_>, scene: crate::scene::Scene, source: PathBuf) -> PyResult<Scene> {
    for warning in &scene.warnings {
        warn(py, &format!("{}: {warning}", source.display()))?;
    }
    let prepared = py.detach(|| Prepared::new(scene));
    Ok(Scene { prepared, source })
}

/// Casts rays through the renderer's own traversal (closest hit, or any hit for shadow
/// queries). origins and directions: N×3 arrays (float32; float64 and lists converted)
/// in the scene file's world space; directions need not be unit length, t is in units of
/// the direction given. Hits count for t in (t_min, t_max); t_max None: no limit.
///
/// Returns a dict of NumPy arrays: `hit` (bool, N), `t` (float32, N; -1 for a miss, as
/// the GPU reports it), `prim` (uint32, N: shapes in scene order, then triangles;
/// 4294967295 for a miss), `uv` (float32, N×2: barycentrics b1, b2 for a triangle, the
/// surface's (u, v) for a shape) and `normal` (float32, N×3: the unit geometric normal,
/// world space). With any_hit, t and prim are those of some hit, not the closest.
#[pyfunction]
#[pyo3(signature = (scene, origins, directions, any_hit=false, t_min=0.0, t_max=None))]
fn trace<'py>(
    py: Python<'py>,
    scene: &Bound<'py, Scene>,
    origins: &Bound<'py, PyAny>,
    directions: &Bound<'py, PyAny>,
    any_hit: bool,
    t_min: f32,
    t_max: Option<f32>,
) -> PyResult<Bound<'py, PyDict>> {
    let t_max = t_max.unwrap_or(f32::MAX);
    let (o_shape, o) = f32_array(py, origins, "origins")?;
    let (d_shape, d) = f32_array(py, directions, "directions")?;
    for (name, shape) in [("origins", &o_shape), ("directions", &d_shape)] {
        if !matches!(shape[..], [_, 3]) {
            return Err(PyValueError::new_err(format!(
                "{name}: expected shape (N, 3), got {shape:?}"
            )));
        }
    }
    if o_shape[0] != d_shape[0] {
        return Err(PyValueError::new_err(format!(
            "origins and directions differ in length: {} and {}",
            o_shape[0], d_shape[0]
        )));
    }
    if !(t_min.is_finite() && t_min >= 0.0 && t_max > t_min) {
        return Err(PyValueError::new_err(format!(
            "t_min {t_min}, t_max {t_max}: expected 0 <= t_min < t_max with t_min finite"
        )));
    }
    let rays: Vec<GpuRay> = o
        .chunks_exact(3)
        .zip(d.chunks_exact(3))
        .map(|(o, d)| GpuRay {
            origin: [o[0], o[1], o[2]],
            t_min,
            direction: [d[0], d[1], d[2]],
            t_max,
        })
        .collect();
    let gpu = if rays.is_empty() {
        None
    } else {
        Some(gpu_in(py)?)
    };
    let prepared = &scene.get().prepared;
    let hits = match gpu {
        Some(gpu) => py.detach(|| prepared.trace(gpu, &rays, any_hit))?,
        None => Vec::new(),
    };
    let n = hits.len();
    let out = PyDict::new(py);
    let hit: Array1<bool> = hits.iter().map(|h| h.prim != NONE).collect();
    let t: Array1<f32> = hits.iter().map(|h| h.t).collect();
    let prim: Array1<u32> = hits.iter().map(|h| h.prim).collect();
    let uv = Array2::from_shape_vec((n, 2), hits.iter().flat_map(|h| h.uv).collect())
        .expect("two per hit");
    let normal = Array2::from_shape_vec((n, 3), hits.iter().flat_map(|h| h.normal).collect())
        .expect("three per hit");
    out.set_item("hit", hit.into_pyarray(py))?;
    out.set_item("t", t.into_pyarray(py))?;
    out.set_item("prim", prim.into_pyarray(py))?;
    out.set_item("uv", uv.into_pyarray(py))?;
    out.set_item("normal", normal.into_pyarray(py))?;
    Ok(out)
}

/// Compares two H×W×3 linear RGB images as `prism diff` compares two EXR files; `a` is
/// the reference. metric: "flip" (mean LDR FLIP in [0, 1] of the images shown as sRGB,
/// values clamped to [0, 1]; 0 = identical), "rmse" (over all channels) or "psnr" (dB,
/// peak 1.0; inf for identical images). Raises ValueError for shapes that differ and for
/// images holding NaN or Inf, which `prism diff` fails too.
#[pyfunction]
#[pyo3(signature = (a, b, metric="flip"))]
fn diff(py: Python<'_>, a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>, metric: &str) -> PyResult<f64> {
    use crate::metrics::Metric;
    let metric: Metric = parse_named("metric", metric)?;
    let (wa, ha, a) = image_array(py, a, "a")?;
    let (wb, hb, b) = image_array(py, b, "b")?;
    if (wa, ha) != (wb, hb) {
        return Err(PyValueError::new_err(format!(
            "images differ in size: a is {wa}x{ha}, b is {wb}x{hb} (width x height)"
        )));
    }
    for (name, pixels) in [("a", &a), ("b", &b)] {
        let bad = pixels.iter().filter(|p| !p.iter().all(|c| c.is_finite()));
        if let Some(count) = Some(bad.count()).filter(|&n| n > 0) {
            return Err(PyValueError::new_err(format!(
                "{name}: {count} pixels hold NaN or Inf; a broken image fails every comparison"
            )));
        }
    }
    Ok(py.detach(|| match metric {
        Metric::Rmse => crate::metrics::rmse(&a, &b),
        Metric::Psnr => crate::metrics::psnr(&a, &b, 1.0),
        Metric::Flip => {
            let display = crate::metrics::as_displayed;
            crate::metrics::mean_flip(&display(&a), &display(&b), wa, ha)
        }
    }))
}

/// Reads a PNG/JPEG (decoded from sRGB) or EXR (as stored) into an H×W×3 float32 array
/// of linear RGB: what `Scene.render` returns for the same image.
#[pyfunction]
fn read_image<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let (w, h, pixels) = py.detach(move || crate::output::read_image(&path))?;
    Ok(image_to_numpy(py, w, h, &pixels))
}

/// Every channel of an EXR (a layered one from `prism render --aov` included) as a dict
/// of H×W arrays by full channel name (`R`, `albedo.G`, `primitive.id`): float32, or
/// uint32 for UINT channels.
#[pyfunction]
fn read_channels<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let (w, h, channels) = py.detach(move || crate::output::read_exr_channels(&path))?;
    let (w, h) = (w as usize, h as usize);
    let out = PyDict::new(py);
    for (name, samples) in channels {
        let array = match samples {
            Samples::F32(v) => Array2::from_shape_vec((h, w), v)
                .expect("one value per pixel")
                .into_pyarray(py)
                .into_any(),
            Samples::U32(v) => Array2::from_shape_vec((h, w), v)
                .expect("one value per pixel")
                .into_pyarray(py)
                .into_any(),
        };
        out.set_item(name, array)?;
    }
    Ok(out)
}

/// Writes an H×W×3 linear RGB array as `prism render` writes its image: .exr keeps the
/// float values, .png stores them sRGB-encoded in 8 bits (clamped to [0, 1]).
#[pyfunction]
fn write_image(py: Python<'_>, path: PathBuf, image: &Bound<'_, PyAny>) -> PyResult<()> {
    let (w, h, pixels) = image_array(py, image, "image")?;
    py.detach(move || crate::output::write_image(&path, w as u32, h as u32, &pixels))
        .map_err(PyErr::from)
}

/// The adapter the module renders on, "name (backend, driver)", opening the device if
/// it is not open yet. Raises GpuError where there is none.
#[pyfunction]
fn device(py: Python<'_>) -> PyResult<String> {
    Ok(gpu_in(py)?.adapter_name())
}

/// prism's extension module; import `prism`, which re-exports it with the exceptions.
#[pymodule]
#[pyo3(name = "_prism")]
fn prism_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scene>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(loads, m)?)?;
    m.add_function(wrap_pyfunction!(trace, m)?)?;
    m.add_function(wrap_pyfunction!(diff, m)?)?;
    m.add_function(wrap_pyfunction!(read_image, m)?)?;
    m.add_function(wrap_pyfunction!(write_image, m)?)?;
    m.add_function(wrap_pyfunction!(read_channels, m)?)?;
    m.add_function(wrap_pyfunction!(device, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
