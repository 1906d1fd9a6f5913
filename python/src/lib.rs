//! The Python module `drape`: a thin layer over the drape library (pyo3 + numpy).
//!
//! Keyword options are passed by name to `drape::Settings::set` (the CLI's long options with
//! underscores), so a new capture option needs no code here. Every call into drape releases the
//! GIL and runs under `catch_unwind`: a panic becomes a `RuntimeError`, never an abort.

use drape::synth::SynthKind;
use drape::{DrapeError, Grid, Settings};
use numpy::ndarray::{Array2, Array3, Array4};
use numpy::{
    PyArray2, PyArray3, PyArray4, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyFileExistsError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyTuple};
use serde_json::Value;
use std::borrow::Cow;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// Maps a drape error to the Python exception of its kind, with the CLI's message.
fn py_err(e: DrapeError) -> PyErr {
    let message = e.to_string();
    match e {
        DrapeError::Io { .. } | DrapeError::Format { .. } | DrapeError::Sequence { .. } => {
            PyOSError::new_err(message)
        }
        // FileExistsError, an OSError: the folder holds a sequence or capture already.
        DrapeError::FolderInUse { .. } => PyFileExistsError::new_err(message),
        DrapeError::InvalidOption { .. }
        | DrapeError::OptionValue { .. }
        | DrapeError::Input { .. } => PyValueError::new_err(message),
        _ => PyRuntimeError::new_err(message),
    }
}

/// Runs `f` without the GIL; a panic inside drape becomes a `RuntimeError`.
fn run<T: Send>(py: Python<'_>, f: impl FnOnce() -> drape::Result<T> + Send) -> PyResult<T> {
    let outcome = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    match outcome {
        Ok(r) => r.map_err(py_err),
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(PyRuntimeError::new_err(format!(
                "internal error in drape (please report): {what}"
            )))
        }
    }
}

/// A Python value as JSON: None, bool, int, float, str, or a list/tuple of those.
fn to_json(name: &str, v: &Bound<'_, PyAny>) -> PyResult<Value> {
    if v.is_none() {
        return Ok(Value::Null);
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(v.extract::<bool>()?));
    }
    if let Ok(i) = v.extract::<i64>() {
        return Ok(Value::from(i));
    }
    if let Ok(f) = v.extract::<f64>() {
        // JSON has no NaN or infinity (they would read as "not set"): refused, as by the CLI.
        if !f.is_finite() {
            return Err(PyValueError::new_err(format!(
                "invalid option {}: must be a finite number, got {f}",
                name.replace('_', "-")
            )));
        }
        return Ok(Value::from(f));
    }
    if let Ok(s) = v.extract::<String>() {
        return Ok(Value::String(s));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.extract()?;
        return items.iter().map(|x| to_json(name, x)).collect();
    }
    Err(PyValueError::new_err(format!(
        "invalid option {}: unsupported value {}",
        name.replace('_', "-"),
        v.repr()?
    )))
}

/// Keyword options as `(name, value)` pairs, in order.
fn pairs(options: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, Value)>> {
    let mut out = Vec::new();
    if let Some(d) = options {
        for (k, v) in d.iter() {
            let name: String = k.extract()?;
            let value = to_json(&name, &v)?;
            out.push((name, value));
        }
    }
    Ok(out)
}

fn settings(grid: (usize, usize), options: &[(String, Value)]) -> PyResult<Settings> {
    let pairs = options
        .iter()
        .map(|(name, value)| (name.as_str(), value.clone()));
    let mut s = Settings::from_pairs(pairs).map_err(py_err)?;
    s.fit.rows = grid.0;
    s.fit.cols = grid.1;
    Ok(s)
}

/// A JSON-serialisable value as a Python object (through the `json` module).
fn to_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// The elements of `a` in row-major order: borrowed when the array is C-contiguous, else
/// copied (a Fortran-ordered or strided array is read in its logical order).
fn contiguous<'a, T: numpy::Element + Copy>(a: &'a PyReadonlyArray2<'_, T>) -> Cow<'a, [T]> {
    match a.as_slice() {
        // `as_slice` also takes Fortran order (memory order): borrow C order only.
        Ok(s) if a.is_c_contiguous() => Cow::Borrowed(s),
        _ => Cow::Owned(a.as_array().iter().copied().collect()),
    }
}

fn mesh_array<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    grid: Option<&Grid>,
) -> Bound<'py, PyArray3<f64>> {
    let mut a = Array3::from_elem((rows, cols, 3), f64::NAN);
    if let Some(g) = grid {
        for (i, p) in g.positions.iter().enumerate() {
            for k in 0..3 {
                a[[i / cols, i % cols, k]] = p[k];
            }
        }
    }
    PyArray3::from_owned_array(py, a)
}

fn faces_array(py: Python<'_>, rows: usize, cols: usize) -> Bound<'_, PyArray2<i64>> {
    let faces = Grid::zeros(rows, cols).faces();
    let mut a = Array2::zeros((faces.len(), 3));
    for (i, f) in faces.iter().enumerate() {
        for k in 0..3 {
            a[[i, k]] = f[k] as i64;
        }
    }
    PyArray2::from_owned_array(py, a)
}

/// The triangles of a `rows x cols` grid mesh as an (F, 3) int64 array of vertex indices into
/// the vertices flattened to (rows * cols, 3), row-major (as in the OBJ files).
#[pyfunction]
fn faces(py: Python<'_>, rows: usize, cols: usize) -> Bound<'_, PyArray2<i64>> {
    faces_array(py, rows, cols)
}

/// A camera: image size in pixels, focal lengths and principal point in pixels.
#[pyclass(module = "drape", frozen, from_py_object)]
#[derive(Clone, Copy)]
struct Intrinsics {
    inner: drape::Intrinsics,
}

#[pymethods]
impl Intrinsics {
    #[new]
    fn new(width: usize, height: usize, fx: f64, fy: f64, cx: f64, cy: f64) -> Self {
        Intrinsics {
            inner: drape::Intrinsics {
                width,
                height,
                fx,
                fy,
                cx,
                cy,
            },
        }
    }

    /// Reads an Open3D `PinholeCameraIntrinsic` JSON file (a sequence's `intrinsics.json`).
    #[staticmethod]
    fn from_json(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = run(py, || drape::Intrinsics::load(&path))?;
        Ok(Intrinsics { inner })
    }

    #[getter]
    fn width(&self) -> usize {
        self.inner.width
    }
    #[getter]
    fn height(&self) -> usize {
        self.inner.height
    }
    #[getter]
    fn fx(&self) -> f64 {
        self.inner.fx
    }
    #[getter]
    fn fy(&self) -> f64 {
        self.inner.fy
    }
    #[getter]
    fn cx(&self) -> f64 {
        self.inner.cx
    }
    #[getter]
    fn cy(&self) -> f64 {
        self.inner.cy
    }

    fn __repr__(&self) -> String {
        let k = &self.inner;
        format!(
            "Intrinsics(width={}, height={}, fx={}, fy={}, cx={}, cy={})",
            k.width, k.height, k.fx, k.fy, k.cx, k.cy
        )
    }
}

/// The result of `drape.capture`.
#[pyclass(module = "drape", frozen)]
struct Capture {
    captured: drape::Captured,
    rows: usize,
    cols: usize,
}

#[pymethods]
impl Capture {
    /// Every frame's mesh, float64 of shape (frames, rows, cols, 3), metres for range images;
    /// NaN for a skipped frame.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray4<f64>> {
        let (r, c) = (self.rows, self.cols);
        let meshes = &self.captured.meshes;
        let mut a = Array4::from_elem((meshes.len(), r, c, 3), f64::NAN);
        for (f, m) in meshes.iter().enumerate() {
            if let Some(g) = m {
                for (i, p) in g.positions.iter().enumerate() {
                    for k in 0..3 {
                        a[[f, i / c, i % c, k]] = p[k];
                    }
                }
            }
        }
        PyArray4::from_owned_array(py, a)
    }

    /// Per frame: "fitted", "carried" or "skipped".
    #[getter]
    fn status(&self) -> Vec<String> {
        self.captured
            .statuses()
            .iter()
            .map(|s| format!("{s:?}").to_lowercase())
            .collect()
    }

    /// The report (the content of `report.json`) as a dict.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.captured.report)
    }

    /// The grid's triangles, (F, 3) int64 indices into `vertices[k].reshape(-1, 3)`.
    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        faces_array(py, self.rows, self.cols)
    }

    fn __len__(&self) -> usize {
        self.captured.meshes.len()
    }

    fn __repr__(&self) -> String {
        let t = &self.captured.report.totals;
        format!(
            "Capture({} frames: {} fitted, {} carried, {} skipped; grid {}x{})",
            t.frames, t.fitted, t.carried, t.skipped, self.rows, self.cols
        )
    }
}

/// Captures the sequence folder `seq`; with `out`, writes the folder `drape capture` writes.
#[pyfunction]
#[pyo3(signature = (seq, out=None, *, grid=(15, 20), **options))]
fn capture(
    py: Python<'_>,
    seq: PathBuf,
    out: Option<PathBuf>,
    grid: (usize, usize),
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Capture> {
    // The preset first, so that weights given explicitly override it whatever their order (as
    // on the command line and in `Settings::from_pairs`).
    let (material, others): (Vec<_>, Vec<_>) = pairs(options)?
        .into_iter()
        .partition(|(name, _)| name.replace('_', "-") == "material");
    let mut c = drape::Capture::new(&seq).grid(grid.0, grid.1);
    for (name, value) in material.into_iter().chain(others) {
        c = c.option(&name, value);
    }
    let captured = run(py, move || match out {
        Some(out) => c.run(out),
        None => c.run_in_memory(),
    })?;
    let (rows, cols) = (captured.report.options.rows, captured.report.options.cols);
    Ok(Capture {
        captured,
        rows,
        cols,
    })
}

/// A live tracker: frames handed over one at a time.
#[pyclass(module = "drape")]
struct Tracker {
    inner: drape::Tracker,
}

#[pymethods]
impl Tracker {
    #[new]
    #[pyo3(signature = (intrinsics=None, *, grid=(15, 20), depth_scale=1000.0, **options))]
    fn new(
        intrinsics: Option<Intrinsics>,
        grid: (usize, usize),
        depth_scale: f64,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mut all = vec![("depth_scale".to_string(), Value::from(depth_scale))];
        all.extend(pairs(options)?);
        let s = settings(grid, &all)?;
        let inner = drape::Tracker::new(intrinsics.map(|k| k.inner), s).map_err(py_err)?;
        Ok(Tracker { inner })
    }

    /// Fits the next frame from a depth image (and its registered colour image, if given);
    /// returns the mesh, (rows, cols, 3) float64.
    #[pyo3(signature = (depth, mask=None, color=None))]
    fn track<'py>(
        &mut self,
        py: Python<'py>,
        depth: &Bound<'py, PyAny>,
        mask: Option<&Bound<'py, PyAny>>,
        color: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let k = self.inner.intrinsics().copied().ok_or_else(|| {
            PyValueError::new_err("depth images need the camera intrinsics: Tracker(intrinsics)")
        })?;
        let shape_ok = |what: &str, shape: &[usize]| {
            if shape == [k.height, k.width] {
                Ok(())
            } else {
                Err(PyValueError::new_err(format!(
                    "frame {}: the {what} has shape {:?}, the camera (height, width) = ({}, {})",
                    self.inner.frames(),
                    shape,
                    k.height,
                    k.width
                )))
            }
        };
        // C-ordered uint8 masks and depths are borrowed, not copied, while drape reads them with
        // the GIL released: the caller must not change them until `track` returns (numpy's
        // read-only borrow flags guard only against Rust code, not another Python thread).
        let mask_u8 = mask.and_then(|m| m.extract::<PyReadonlyArray2<'py, u8>>().ok());
        let mask: Option<Cow<'_, [u8]>> = match (mask, &mask_u8) {
            (None, _) => None,
            (Some(_), Some(a)) => {
                shape_ok("mask", a.shape())?;
                Some(contiguous(a))
            }
            (Some(m), None) => {
                if let Ok(a) = m.extract::<PyReadonlyArray2<'py, bool>>() {
                    shape_ok("mask", a.shape())?;
                    Some(Cow::Owned(
                        contiguous(&a).iter().map(|&b| b as u8).collect(),
                    ))
                } else {
                    return Err(PyValueError::new_err(
                        "the mask must be a 2D numpy array of bool or uint8",
                    ));
                }
            }
        };
        let color: Option<Vec<u8>> = match color {
            None => None,
            Some(c) => {
                if let Ok(a) = c.extract::<PyReadonlyArray3<'py, u8>>() {
                    let shape = a.shape();
                    shape_ok("colour image", &shape[..2])?;
                    if shape[2] != 3 {
                        return Err(PyValueError::new_err(format!(
                            "frame {}: the colour image has {} channels, 3 (RGB) needed",
                            self.inner.frames(),
                            shape[2]
                        )));
                    }
                    Some(a.as_array().iter().copied().collect())
                } else if let Ok(a) = c.extract::<PyReadonlyArray2<'py, u8>>() {
                    shape_ok("colour image", a.shape())?;
                    Some(a.as_array().iter().copied().collect())
                } else {
                    return Err(PyValueError::new_err(
                        "the colour image must be a uint8 numpy array, (height, width, 3) RGB or (height, width) grey",
                    ));
                }
            }
        };
        enum Depth<'a> {
            Raw(Cow<'a, [u16]>),
            F32(Cow<'a, [f32]>),
            F64(Cow<'a, [f64]>),
        }
        let raw = depth.extract::<PyReadonlyArray2<'py, u16>>().ok();
        let f32s = raw
            .is_none()
            .then(|| depth.extract::<PyReadonlyArray2<'py, f32>>().ok())
            .flatten();
        let f64s = (raw.is_none() && f32s.is_none())
            .then(|| depth.extract::<PyReadonlyArray2<'py, f64>>().ok())
            .flatten();
        let data = if let Some(a) = &raw {
            shape_ok("depth image", a.shape())?;
            Depth::Raw(contiguous(a))
        } else if let Some(a) = &f32s {
            shape_ok("depth image", a.shape())?;
            Depth::F32(contiguous(a))
        } else if let Some(a) = &f64s {
            shape_ok("depth image", a.shape())?;
            Depth::F64(contiguous(a))
        } else {
            return Err(PyValueError::new_err(
                "depth must be a 2D numpy array: uint16 in depth units, or float32/float64 in metres",
            ));
        };
        let tracker = &mut self.inner;
        let result = run(py, move || {
            let (m, c) = (mask.as_deref(), color.as_deref());
            match &data {
                Depth::Raw(d) => tracker.track_depth_with_color(d, m, c),
                Depth::F32(d) => tracker.track_depth_metres_with_color(d, m, c),
                Depth::F64(d) => tracker.track_depth_metres_with_color(d, m, c),
            }
        })?;
        let o = self.inner.settings().fit;
        Ok(mesh_array(py, o.rows, o.cols, result.grid.as_ref()))
    }

    /// Fits the next frame from an (N, 3) point cloud; `boundary`: N flags of the outer contour.
    /// Points with a NaN or infinite coordinate are dropped and counted.
    #[pyo3(signature = (points, boundary=None))]
    fn track_points<'py>(
        &mut self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        boundary: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        if points.shape().len() != 2 || points.shape()[1] != 3 {
            return Err(PyValueError::new_err(format!(
                "frame {}: points must have shape (N, 3), got {:?}",
                self.inner.frames(),
                points.shape()
            )));
        }
        let pts: Vec<[f64; 3]> = points
            .as_array()
            .rows()
            .into_iter()
            .map(|r| [r[0], r[1], r[2]])
            .collect();
        let flags: Option<Vec<bool>> = match boundary {
            None => None,
            Some(b) => Some(b.extract::<Vec<bool>>().map_err(|_| {
                PyValueError::new_err("boundary must be a 1D array or list of bool")
            })?),
        };
        let tracker = &mut self.inner;
        let result = run(py, move || tracker.track_points(&pts, flags.as_deref()))?;
        let o = self.inner.settings().fit;
        Ok(mesh_array(py, o.rows, o.cols, result.grid.as_ref()))
    }

    /// The last frame's summary (as in `report["frames"]`) as a dict; None before any frame.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.inner.summary().map(|s| to_py(py, s)).transpose()
    }

    /// Frames handed over so far.
    #[getter]
    fn frames(&self) -> usize {
        self.inner.frames()
    }

    /// The grid's triangles, (F, 3) int64 indices into `mesh.reshape(-1, 3)`.
    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        let o = self.inner.settings().fit;
        faces_array(py, o.rows, o.cols)
    }
}

/// Reads a grid mesh OBJ written by drape; returns (rows, cols, 3) float64.
#[pyfunction]
fn read_obj<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let g = run(py, || drape::io::obj::read_grid(&path))?;
    Ok(mesh_array(py, g.rows, g.cols, Some(&g)))
}

/// Reads a 16-bit depth PNG (a sequence's `depth/*.png`): (height, width) uint16, raw units.
#[pyfunction]
fn read_depth<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray2<u16>>> {
    let d = run(py, || drape::io::depth::DepthImage::read(&path))?;
    let a = Array2::from_shape_vec((d.height, d.width), d.data)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, a))
}

/// Reads a mask PNG (a sequence's `mask/*.png`): (height, width) bool, true = the sheet.
#[pyfunction]
fn read_mask<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray2<bool>>> {
    let (w, h, flags) = run(py, || {
        let bytes = std::fs::read(&path).map_err(|e| DrapeError::io(&path, e))?;
        drape::io::mask::decode_mask_png(&bytes).map_err(|m| DrapeError::format(&path, None, m))
    })?;
    let a = Array2::from_shape_vec((h, w), flags.iter().map(|&f| f != 0).collect())
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, a))
}

/// Reads a colour PNG (a sequence's `color/*.png`): (height, width, 3) uint8 RGB.
#[pyfunction]
fn read_color<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let c = run(py, || {
        let bytes = std::fs::read(&path).map_err(|e| DrapeError::io(&path, e))?;
        drape::io::color::decode_color_png(&bytes).map_err(|m| DrapeError::format(&path, None, m))
    })?;
    let a = Array3::from_shape_vec((c.height, c.width, 3), c.rgb)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(PyArray3::from_owned_array(py, a))
}

/// Writes a generated sequence with exact ground truth, as `drape synth KIND SEQ`: the same
/// option names (`drape::synth::named`), and a folder holding a sequence is refused unless
/// `force` is set.
#[pyfunction]
#[pyo3(signature = (kind, seq, frames=30, force=false, **options))]
fn synth(
    py: Python<'_>,
    kind: &str,
    seq: PathBuf,
    frames: usize,
    force: bool,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<()> {
    let kind: SynthKind =
        serde_json::from_value(Value::String(kind.to_lowercase())).map_err(|_| {
            PyValueError::new_err(format!(
                "unknown synth kind '{kind}' (flat, bend, wave, curl, isowave, blanket or roll)"
            ))
        })?;
    let options = pairs(options)?;
    let named = options.iter().map(|(n, v)| (n.as_str(), v.clone()));
    let pairs = std::iter::once(("frames", Value::from(frames))).chain(named);
    let opts = drape::synth::named::from_pairs(pairs).map_err(py_err)?;
    run(py, move || {
        // As `drape synth`: refused before the work, replaced only once generated.
        if !force {
            drape::synth::write::prepare_folder(&seq, false)?;
        }
        let generated = drape::synth::generate(kind, &opts)?;
        drape::synth::write::prepare_folder(&seq, force)?;
        drape::synth::write(&generated, &seq)
    })
}

/// Scores the capture in `out` against the ground truth of the generated sequence `seq`, as
/// `drape eval SEQ OUT`; returns the scores as a dict.
#[pyfunction]
fn evaluate<'py>(py: Python<'py>, seq: PathBuf, out: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let report = run(py, || {
        drape::eval::evaluate(&seq, &out, &drape::eval::EvalOptions::default())
    })?;
    to_py(py, &report)
}

/// drape: capture the time-varying 3D shape of a deforming sheet from range images or point
/// clouds.
#[pymodule(name = "drape")]
fn drape_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Intrinsics>()?;
    m.add_class::<Capture>()?;
    m.add_class::<Tracker>()?;
    m.add_function(wrap_pyfunction!(capture, m)?)?;
    m.add_function(wrap_pyfunction!(read_obj, m)?)?;
    m.add_function(wrap_pyfunction!(synth, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(faces, m)?)?;
    m.add_function(wrap_pyfunction!(read_depth, m)?)?;
    m.add_function(wrap_pyfunction!(read_mask, m)?)?;
    m.add_function(wrap_pyfunction!(read_color, m)?)?;
    Ok(())
}
