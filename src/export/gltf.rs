//! The sequence as one glTF 2.0 binary (`.glb`) that common viewers play.
//!
//! Layout: one mesh per time step (its own POSITION and NORMAL, shared TEXCOORD_0 and indices,
//! one material), one child node per time step under a root node, and one animation whose
//! channels switch the nodes on and off: each node's `scale` is `1` during its time step and `0`
//! otherwise (STEP interpolation), so exactly one mesh shows at a time. This avoids morph targets,
//! which viewers cap at about 256 per mesh. Frame 0 is visible in a static view.
//!
//! Coordinates are the capture's (metres for range images), x right, y down, z forward as in
//! OpenCV; the root node turns them 180 degrees about x into glTF's y-up frame, so the default
//! view looks at the sheet as the sensor did. UVs are `u = c/(C-1)`, `v = r/(R-1)` (glTF's origin
//! is the image's top left corner). The texture, when given, is an embedded PNG. Each node's
//! `extras` carries what the caller passes (drape: time step, frame, filled flag).

use crate::error::{DrapeError, Result};
use crate::grid::{vec3, Grid};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Options of the glTF export.
#[derive(Debug, Clone, PartialEq)]
pub struct GlbOptions {
    /// Time steps per second of the animation (default 25).
    pub fps: f64,
    /// A PNG image laid on the sheet with the grid's UVs.
    pub texture: Option<PathBuf>,
}

impl Default for GlbOptions {
    fn default() -> Self {
        GlbOptions {
            fps: 25.0,
            texture: None,
        }
    }
}

impl GlbOptions {
    /// Checks the frame rate: finite, in (0, 1000].
    pub fn validate(&self) -> Result<()> {
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 1000.0) {
            return Err(DrapeError::InvalidOption {
                field: "fps",
                message: format!("{} is not in (0, 1000] frames per second", self.fps),
            });
        }
        Ok(())
    }
}

/// One time step of the animation: its mesh and the JSON put in its node's `extras`.
#[derive(Debug, Clone)]
pub struct GlbFrame {
    /// The mesh.
    pub grid: Grid,
    /// Anything serde_json can hold (an object, for most viewers' inspectors).
    pub extras: Value,
}

/// Reads a PNG file for embedding; fails, naming the file, when it is not a readable PNG.
pub fn read_png(path: &Path) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).map_err(|e| DrapeError::io(path, e))?;
    let reader =
        image::ImageReader::with_format(std::io::Cursor::new(&bytes), image::ImageFormat::Png);
    match reader.into_dimensions() {
        Ok((w, h)) if w > 0 && h > 0 => Ok(bytes),
        Ok(_) => Err(DrapeError::format(path, None, "the PNG image is empty")),
        Err(e) => Err(DrapeError::format(
            path,
            None,
            format!("not a PNG image: {e}"),
        )),
    }
}

/// Writes the GLB of `frames` to `path` atomically; returns its size in bytes.
pub fn write_glb(path: &Path, frames: &[GlbFrame], fps: f64, png: Option<&[u8]>) -> Result<usize> {
    let bytes = glb_bytes(frames, fps, png).map_err(|m| DrapeError::format(path, None, m))?;
    crate::io::atomic::write_atomic(path, &bytes)?;
    Ok(bytes.len())
}

/// The binary chunk being built, with its buffer views and accessors.
#[derive(Default)]
struct Bin {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;

impl Bin {
    /// Appends `data` as a buffer view (4-byte aligned); returns its index.
    fn view(&mut self, data: &[u8], target: Option<u32>) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": self.bytes.len(), "byteLength": data.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bytes.extend_from_slice(data);
        self.views.push(v);
        self.views.len() - 1
    }

    /// The triangle indices of `grid` (accessor 0): unsigned short when the vertex indices fit.
    fn indices(&mut self, grid: &Grid) {
        let flat: Vec<usize> = grid.faces().into_iter().flatten().collect();
        let short = grid.len() <= u16::MAX as usize;
        let bytes: Vec<u8> = if short {
            flat.iter()
                .flat_map(|&v| (v as u16).to_le_bytes())
                .collect()
        } else {
            flat.iter()
                .flat_map(|&v| (v as u32).to_le_bytes())
                .collect()
        };
        let view = self.view(&bytes, Some(ELEMENT_ARRAY_BUFFER));
        let component = if short { 5123 } else { 5125 };
        self.accessors
            .push(json!({"bufferView": view, "componentType": component,
            "count": flat.len(), "type": "SCALAR"}));
    }

    /// A float accessor of `width`-component elements (`kind` "SCALAR", "VEC2", "VEC3") with
    /// min/max; returns its index.
    fn floats(&mut self, data: &[f32], width: usize, kind: &str, target: Option<u32>) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let (mut lo, mut hi) = (vec![f32::INFINITY; width], vec![f32::NEG_INFINITY; width]);
        for e in data.chunks_exact(width) {
            for k in 0..width {
                lo[k] = lo[k].min(e[k]);
                hi[k] = hi[k].max(e[k]);
            }
        }
        self.accessors.push(json!({
            "bufferView": view, "componentType": FLOAT, "count": data.len() / width,
            "type": kind, "min": lo, "max": hi,
        }));
        self.accessors.len() - 1
    }
}

/// Unit vertex normals (area-weighted face normals; `[0, 0, 1]` where they vanish), flat f32.
fn normals(grid: &Grid) -> Vec<f32> {
    let mut n = vec![[0.0; 3]; grid.len()];
    for f in grid.faces() {
        let [a, b, c] = f.map(|v| grid.positions[v]);
        let w = vec3::cross(vec3::sub(b, a), vec3::sub(c, a));
        for v in f {
            n[v] = vec3::add(n[v], w);
        }
    }
    n.iter()
        .flat_map(|v| {
            let u = vec3::normalize(*v);
            if vec3::norm(u) > 0.5 {
                u
            } else {
                [0.0, 0.0, 1.0]
            }
            .map(|x| x as f32)
        })
        .collect()
}

/// The scale keyframes of time step `k` of `n`: visible during `[k/fps, (k+1)/fps)`, the last
/// one also at the end of the animation (for viewers that stop there rather than loop).
pub(super) fn visibility(k: usize, n: usize, fps: f64) -> (Vec<f32>, Vec<f32>) {
    let mut marks = vec![0, k, k + 1, n];
    marks.sort_unstable();
    marks.dedup();
    let times = marks.iter().map(|&m| (m as f64 / fps) as f32).collect();
    let on = |m: usize| m == k || (m == n && k + 1 == n);
    let scales = marks
        .iter()
        .flat_map(|&m| [if on(m) { 1.0f32 } else { 0.0 }; 3])
        .collect();
    (times, scales)
}

/// The GLB file of `frames` (all of one grid size) at `fps`; the error is a message.
pub fn glb_bytes(
    frames: &[GlbFrame],
    fps: f64,
    png: Option<&[u8]>,
) -> std::result::Result<Vec<u8>, String> {
    let first = frames.first().ok_or("no frame to write")?;
    let (rows, cols) = (first.grid.rows, first.grid.cols);
    if frames
        .iter()
        .any(|f| (f.grid.rows, f.grid.cols) != (rows, cols) || !f.grid.is_finite())
    {
        return Err("frames differ in grid size or hold non-finite coordinates".into());
    }
    let mut bin = Bin::default();
    bin.indices(&first.grid);
    let uv: Vec<f32> = first
        .grid
        .uvs()
        .iter()
        .flatten()
        .map(|&x| x as f32)
        .collect();
    let uv = bin.floats(&uv, 2, "VEC2", Some(ARRAY_BUFFER));
    let (mut meshes, mut nodes, mut channels, mut samplers) = (vec![], vec![], vec![], vec![]);
    let n = frames.len();
    for (k, f) in frames.iter().enumerate() {
        let p: Vec<f32> = f
            .grid
            .positions
            .iter()
            .flatten()
            .map(|&x| x as f32)
            .collect();
        let position = bin.floats(&p, 3, "VEC3", Some(ARRAY_BUFFER));
        let normal = bin.floats(&normals(&f.grid), 3, "VEC3", Some(ARRAY_BUFFER));
        meshes.push(json!({"name": format!("frame {k:06}"), "primitives": [{
            "attributes": {"POSITION": position, "NORMAL": normal, "TEXCOORD_0": uv},
            "indices": 0, "material": 0, "mode": 4}]}));
        let mut node = json!({"name": format!("frame {k:06}"), "mesh": k});
        if !f.extras.is_null() {
            node["extras"] = f.extras.clone();
        }
        if k > 0 {
            node["scale"] = json!([0.0, 0.0, 0.0]);
        }
        nodes.push(node);
        if n > 1 {
            let (times, scales) = visibility(k, n, fps);
            let input = bin.floats(&times, 1, "SCALAR", None);
            let output = bin.floats(&scales, 3, "VEC3", None);
            samplers.push(json!({"input": input, "output": output, "interpolation": "STEP"}));
            channels.push(json!({"sampler": k, "target": {"node": k + 1, "path": "scale"}}));
        }
    }
    let mut material = json!({"name": "sheet", "doubleSided": true,
        "pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 1.0}});
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": concat!("drape ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": "drape capture", "nodes": [0], "extras": {"fps": fps, "time_steps": n}}],
    });
    let mut all_nodes = vec![
        json!({"name": "drape sequence (OpenCV camera frame to glTF)",
        "rotation": [1.0, 0.0, 0.0, 0.0], "children": (1..=n).collect::<Vec<_>>()}),
    ];
    all_nodes.extend(nodes);
    if let Some(png) = png {
        let view = bin.view(png, None);
        doc["images"] = json!([{"bufferView": view, "mimeType": "image/png"}]);
        doc["samplers"] =
            json!([{"magFilter": 9729, "minFilter": 9729, "wrapS": 33071, "wrapT": 33071}]);
        doc["textures"] = json!([{"sampler": 0, "source": 0}]);
        material["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 0});
    }
    doc["nodes"] = Value::Array(all_nodes);
    doc["meshes"] = Value::Array(meshes);
    doc["materials"] = json!([material]);
    if n > 1 {
        doc["animations"] =
            json!([{"name": "capture", "channels": channels, "samplers": samplers}]);
    }
    container(doc, bin)
}

/// Packs the JSON document and the binary chunk into a GLB file (header, JSON chunk padded with
/// spaces, BIN chunk padded with zeros); sets the buffer's length and the views and accessors.
fn container(mut doc: Value, mut bin: Bin) -> std::result::Result<Vec<u8>, String> {
    while !bin.bytes.len().is_multiple_of(4) {
        bin.bytes.push(0);
    }
    doc["accessors"] = Value::Array(bin.accessors);
    doc["bufferViews"] = Value::Array(bin.views);
    doc["buffers"] = json!([{"byteLength": bin.bytes.len()}]);
    let mut text = serde_json::to_vec(&doc).map_err(|e| e.to_string())?;
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + bin.bytes.len();
    let total32 = u32::try_from(total)
        .map_err(|_| format!("{total} bytes exceed the 4 GiB of a GLB file"))?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin.bytes);
    Ok(out)
}
