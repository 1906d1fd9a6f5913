//! A small triangle rasteriser for one grid mesh: depth buffer, perspective-correct attributes.
//!
//! Triangles are clipped against the near plane `z = near` in camera coordinates (the part in
//! front is kept, split in two triangles when needed), projected with the pinhole, and filled at
//! pixel centres (integer coordinates, as in OpenCV). Texture coordinates and normals are
//! interpolated with perspective-correct weights (barycentrics divided by depth, renormalised),
//! and the nearest surface wins in the depth buffer. The result is a [`GBuffer`] that
//! [`crate::render::shade`] turns into colours.

use super::camera::Camera;
use crate::grid::vec3;

/// Closest depth at which surface is drawn, data units (metres for range images).
pub const DEFAULT_NEAR: f64 = 1e-3;

/// Tolerance of the inside test, in barycentric units: shared edges are covered by both
/// triangles (the depth buffer keeps one), so no pixel falls between two.
const EDGE_EPS: f64 = 1e-9;

/// A mesh to rasterise, in capture coordinates: `positions` and `normals` shape (N, 3), `uvs`
/// shape (N, 2), `faces` vertex index triples into them.
#[derive(Debug, Clone, Copy)]
pub struct MeshRef<'a> {
    /// Vertex positions, data units.
    pub positions: &'a [[f64; 3]],
    /// Unit vertex normals (any consistent orientation).
    pub normals: &'a [[f64; 3]],
    /// Texture coordinates per vertex, in [0, 1].
    pub uvs: &'a [[f64; 2]],
    /// Triangles.
    pub faces: &'a [[usize; 3]],
}

/// The nearest surface per pixel. Row-major, `height` rows of `width` pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct GBuffer {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Camera-frame depth z of the nearest surface, data units; `f32::INFINITY` where none.
    pub depth: Vec<f32>,
    /// Interpolated texture coordinates `(u, v)` (meaningful where `depth` is finite).
    pub uv: Vec<[f32; 2]>,
    /// Interpolated unit normal, camera frame.
    pub normal: Vec<[f32; 3]>,
}

impl GBuffer {
    /// An empty buffer (no surface anywhere).
    pub fn new(width: usize, height: usize) -> GBuffer {
        GBuffer {
            width,
            height,
            depth: vec![f32::INFINITY; width * height],
            uv: vec![[0.0; 2]; width * height],
            normal: vec![[0.0; 3]; width * height],
        }
    }

    /// True where some surface was drawn.
    pub fn covered(&self, i: usize) -> bool {
        self.depth[i].is_finite()
    }
}

/// A vertex in camera coordinates with its attributes.
#[derive(Debug, Clone, Copy)]
struct Vertex {
    p: [f64; 3],
    n: [f64; 3],
    t: [f64; 2],
}

impl Vertex {
    fn lerp(&self, o: &Vertex, s: f64) -> Vertex {
        let l = |a: f64, b: f64| a + (b - a) * s;
        Vertex {
            p: [
                l(self.p[0], o.p[0]),
                l(self.p[1], o.p[1]),
                l(self.p[2], o.p[2]),
            ],
            n: [
                l(self.n[0], o.n[0]),
                l(self.n[1], o.n[1]),
                l(self.n[2], o.n[2]),
            ],
            t: [l(self.t[0], o.t[0]), l(self.t[1], o.t[1])],
        }
    }
}

/// Rasterises `mesh` seen by `camera` into a new buffer of the camera's size; surface closer
/// than `near` (camera z, data units) is clipped away.
pub fn rasterise(camera: &Camera, mesh: MeshRef<'_>, near: f64) -> GBuffer {
    let mut buf = GBuffer::new(camera.intrinsics.width, camera.intrinsics.height);
    let verts: Vec<Vertex> = (0..mesh.positions.len())
        .map(|i| Vertex {
            p: camera.to_camera(mesh.positions[i]),
            n: camera.rotate(mesh.normals[i]),
            t: mesh.uvs[i],
        })
        .collect();
    for f in mesh.faces {
        let tri = f.map(|i| verts[i]);
        let mut poly = [tri[0]; 4];
        let n = clip_near(&tri, near, &mut poly);
        for k in 1..n.saturating_sub(1) {
            draw(&mut buf, camera, [poly[0], poly[k], poly[k + 1]]);
        }
    }
    buf
}

/// Sutherland-Hodgman against `z >= near`: writes the kept polygon (0, 3 or 4 vertices) to
/// `out` and returns its vertex count.
fn clip_near(tri: &[Vertex; 3], near: f64, out: &mut [Vertex; 4]) -> usize {
    let mut n = 0;
    for i in 0..3 {
        let (a, b) = (&tri[i], &tri[(i + 1) % 3]);
        let (ina, inb) = (a.p[2] >= near, b.p[2] >= near);
        if ina {
            out[n] = *a;
            n += 1;
        }
        if ina != inb {
            out[n] = a.lerp(b, (near - a.p[2]) / (b.p[2] - a.p[2]));
            n += 1;
        }
    }
    n
}

/// Twice the signed area of the screen triangle (a, b, p).
#[inline]
fn edge(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// Fills one triangle lying entirely in front of the near plane.
fn draw(buf: &mut GBuffer, cam: &Camera, v: [Vertex; 3]) {
    let s = v.map(|v| {
        [
            cam.intrinsics.fx * v.p[0] / v.p[2] + cam.intrinsics.cx,
            cam.intrinsics.fy * v.p[1] / v.p[2] + cam.intrinsics.cy,
        ]
    });
    let w = v.map(|v| 1.0 / v.p[2]);
    let area = edge(s[0], s[1], s[2]);
    if !(area.abs() > 1e-12 && area.is_finite()) {
        return;
    }
    let lo = |k: usize| s[0][k].min(s[1][k]).min(s[2][k]).ceil().max(0.0);
    let hi = |k: usize, size: usize| {
        s[0][k]
            .max(s[1][k])
            .max(s[2][k])
            .floor()
            .min(size as f64 - 1.0)
    };
    let (x0, x1, y0, y1) = (lo(0), hi(0, buf.width), lo(1), hi(1, buf.height));
    if !(x0 <= x1 && y0 <= y1) {
        return;
    }
    let inv_area = 1.0 / area;
    for y in y0 as usize..=y1 as usize {
        for x in x0 as usize..=x1 as usize {
            let p = [x as f64, y as f64];
            let b0 = edge(s[1], s[2], p) * inv_area;
            let b1 = edge(s[2], s[0], p) * inv_area;
            let b2 = 1.0 - b0 - b1;
            if b0 < -EDGE_EPS || b1 < -EDGE_EPS || b2 < -EDGE_EPS {
                continue;
            }
            let inv_z = b0 * w[0] + b1 * w[1] + b2 * w[2];
            let z = 1.0 / inv_z;
            let i = y * buf.width + x;
            if z >= buf.depth[i] as f64 || z.is_nan() {
                continue;
            }
            let c = [b0 * w[0] * z, b1 * w[1] * z, b2 * w[2] * z];
            let t = |k: usize| c[0] * v[0].t[k] + c[1] * v[1].t[k] + c[2] * v[2].t[k];
            let n = |k: usize| c[0] * v[0].n[k] + c[1] * v[1].n[k] + c[2] * v[2].n[k];
            let normal = vec3::normalize([n(0), n(1), n(2)]);
            buf.depth[i] = z as f32;
            buf.uv[i] = [t(0) as f32, t(1) as f32];
            buf.normal[i] = normal.map(|x| x as f32);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::intrinsics::Intrinsics;

    fn camera() -> Camera {
        Camera::sensor(&Intrinsics {
            width: 80,
            height: 60,
            fx: 60.0,
            fy: 60.0,
            cx: 39.5,
            cy: 29.5,
        })
    }

    type Mesh = (Vec<[f64; 3]>, Vec<[f64; 2]>, Vec<[usize; 3]>);

    fn quad(z_left: f64, z_right: f64) -> Mesh {
        let p = vec![
            [-0.5 * z_left, -0.4 * z_left, z_left],
            [0.5 * z_right, -0.4 * z_right, z_right],
            [-0.5 * z_left, 0.4 * z_left, z_left],
            [0.5 * z_right, 0.4 * z_right, z_right],
        ];
        let t = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
        (p, t, vec![[0, 1, 3], [0, 3, 2]])
    }

    #[test]
    fn fills_without_gaps_and_interpolates_in_perspective() {
        let (p, t, f) = quad(1.0, 3.0);
        let n = vec![[0.0, 0.0, -1.0]; 4];
        let mesh = MeshRef {
            positions: &p,
            normals: &n,
            uvs: &t,
            faces: &f,
        };
        let buf = rasterise(&camera(), mesh, DEFAULT_NEAR);
        // The quad spans u in [9.5, 69.5] at every row, v in [5.5, 53.5] at the left edge.
        for y in 10..50 {
            for x in 10..=69 {
                assert!(buf.covered(y * 80 + x), "hole at {x},{y}");
            }
        }
        // Along the middle row, u = 0.5 where the 3D midpoint projects: the point halfway
        // between x = -0.5 (z 1) and x = 1.5 (z 3) is x = 0.5, z = 2, pixel 39.5 + 15 = 54.5.
        let row = 29;
        let us: Vec<f32> = (0..80).map(|x| buf.uv[row * 80 + x][0]).collect();
        let cross = (10..69).find(|&x| us[x] < 0.5 && us[x + 1] >= 0.5).unwrap();
        let exact = cross as f32 + (0.5 - us[cross]) / (us[cross + 1] - us[cross]);
        assert!((exact - 54.5).abs() < 0.3, "u = 0.5 at pixel {exact}");
        assert!((buf.depth[row * 80 + 10] - 1.0).abs() < 0.02);
    }

    #[test]
    fn clips_at_the_near_plane_and_keeps_the_nearest() {
        // A triangle crossing the camera plane: only its front part is drawn, no panic.
        let p = vec![[-1.0, -1.0, -1.0], [1.0, -1.0, 2.0], [0.0, 1.0, 2.0]];
        let n = vec![[0.0, 0.0, -1.0]; 3];
        let t = vec![[0.0; 2]; 3];
        let f = vec![[0, 1, 2]];
        let mesh = MeshRef {
            positions: &p,
            normals: &n,
            uvs: &t,
            faces: &f,
        };
        let buf = rasterise(&camera(), mesh, 0.01);
        assert!(buf
            .depth
            .iter()
            .filter(|d| d.is_finite())
            .all(|&d| d >= 0.01));
        assert!(buf.depth.iter().any(|d| d.is_finite()));
        // Entirely behind: nothing.
        let behind: Vec<[f64; 3]> = p.iter().map(|q| [q[0], q[1], -2.0]).collect();
        let mesh = MeshRef {
            positions: &behind,
            ..mesh
        };
        assert!(rasterise(&camera(), mesh, 0.01)
            .depth
            .iter()
            .all(|d| d.is_infinite()));
        // Two overlapping quads: the nearer one wins.
        let (mut p, mut t, mut f) = quad(1.0, 1.0);
        let (p2, t2, f2) = quad(2.0, 2.0);
        p.extend(p2.iter().map(|q| [q[0] * 0.5, q[1] * 0.5, q[2]]));
        t.extend(t2);
        f.extend(f2.iter().map(|tri| tri.map(|i| i + 4)));
        let n = vec![[0.0, 0.0, -1.0]; 8];
        let mesh = MeshRef {
            positions: &p,
            normals: &n,
            uvs: &t,
            faces: &f,
        };
        let buf = rasterise(&camera(), mesh, 0.01);
        assert!((buf.depth[29 * 80 + 40] - 1.0).abs() < 1e-5);
    }
}
